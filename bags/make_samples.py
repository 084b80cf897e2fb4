"""Regenerate the sample bags in this folder, byte for byte, from their seeds.

    python bags/make_samples.py            # all runs
    python bags/make_samples.py NAME ...   # some runs
"""

import sys
from pathlib import Path

from roughtrac_ros.bag.body_samples import BODY_RUNS, write_body_run
from roughtrac_ros.bag.lidar_samples import LIDAR_RUN, write_lidar_run
from roughtrac_ros.bag.samples import RUNS, VEHICLE_RUN, write_run, write_vehicle_run

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    wanted = set(sys.argv[1:])
    unknown = wanted - {r.name for r in RUNS} - {VEHICLE_RUN.name} - {r.name for r in BODY_RUNS} - {LIDAR_RUN.name}
    if unknown:
        sys.exit(f"make_samples: unknown runs {sorted(unknown)}")
    for run in RUNS:
        if not wanted or run.name in wanted:
            print(write_run(run, HERE))
    if not wanted or VEHICLE_RUN.name in wanted:
        print(write_vehicle_run(VEHICLE_RUN, HERE))
    for body in BODY_RUNS:
        if not wanted or body.name in wanted:
            print(write_body_run(body, HERE))
    if not wanted or LIDAR_RUN.name in wanted:
        print(write_lidar_run(LIDAR_RUN, HERE))
