"""Offline replay throughput against the bare rosbags read-and-deserialise of the same bags, and
against real time, in the same run on this machine (``make bench``)."""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from roughtrac_ros.bag.io import INPUT_TYPES, BagReader
from roughtrac_ros.bag.replay import Chain, replay_offline
from roughtrac_ros.bag.samples import RUNS
from roughtrac_ros.parameters import defaults

BAGS = [Path(__file__).resolve().parents[1] / "bags" / run.name for run in RUNS]
TOPICS = {t: INPUT_TYPES[t] for t in Chain.TOPICS}  # the topics the graph consumes, on both sides
REPEATS = 3


def bare() -> int:
    """rosbags alone: open, read and fully deserialise every message the replay takes."""
    count = 0
    for bag in BAGS:
        with BagReader(bag, TOPICS) as reader:
            for _ in reader.messages(fast=False):
                count += 1
    return count


def ours() -> tuple[int, float]:
    """The offline replay, output bag included."""
    count, seconds = 0, 0.0
    out = Path("/tmp") / "roughtrac-bench-replay"
    for bag in BAGS:
        result = replay_offline(bag, out, defaults(), progress=False, overwrite=True)
        count += result.messages
        seconds += result.bag_seconds
    return count, seconds


def timed(fn) -> tuple[float, object]:
    start = time.perf_counter()
    value = fn()
    return time.perf_counter() - start, value


def main() -> int:
    bare()
    ours()  # warm-up: rosbags builds its message classes and (de)serialisers on first use
    bare_t, ours_t = [], []
    for _ in range(REPEATS):
        t, n_bare = timed(bare)
        bare_t.append(t)
        t, (n_ours, bag_seconds) = timed(ours)
        ours_t.append(t)
    tb, to = statistics.median(bare_t), statistics.median(ours_t)
    rate_bare, rate_ours = n_bare / tb, n_ours / to
    print(f"roughtrac bag benchmark: {len(BAGS)} sample bags, {n_ours} messages, {bag_seconds:.0f} s of driving "
          f"(median of {REPEATS}; this machine, this run)")
    print(f"  bare rosbags read + deserialise : {rate_bare:10,.0f} msg/s")
    print(f"  roughtrac replay (offline, MCAP) : {rate_ours:10,.0f} msg/s  = {rate_ours / rate_bare:.2f}× bare "
          f"(aim ≥ 0.5×: {'met' if rate_ours >= 0.5 * rate_bare else 'MISSED'})")
    factor = bag_seconds / to
    print(f"  real-time factor                 : {factor:10,.0f}×  (aim ≥ 200×: {'met' if factor >= 200 else 'MISSED'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
