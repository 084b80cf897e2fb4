"""Regenerate the sample bags in this folder, byte for byte, from their seeds.

    python bags/make_samples.py            # all runs
    python bags/make_samples.py NAME ...   # some runs
"""

import sys
from pathlib import Path

from roughtrac_ros.bag.samples import RUNS, write_run

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    wanted = set(sys.argv[1:])
    unknown = wanted - {r.name for r in RUNS}
    if unknown:
        sys.exit(f"make_samples: unknown runs {sorted(unknown)}")
    for run in RUNS:
        if not wanted or run.name in wanted:
            print(write_run(run, HERE))
