"""Node-graph benchmark: latency, frame rate, CPU at live load and RSS, each beside a bare rclpy
baseline measured in the same run on this machine (``make bench-graph``).

* End-to-end latency (profile window stamped → traction/state received, wall clock) and lost
  frames at RATE frames/s: the four nodes as four processes and composed (``roughtrac run``),
  against a bare rclpy four-hop relay of the same message size, as four processes and composed.
* CPU of profile_publisher (source ``range``) under 1 kHz ``range`` + 50 Hz ``odom`` and
  ``joint_states``, against a bare rclpy subscriber taking the same messages.
* RSS of the composed graph.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
RATE = 100.0  # frames/s
SECONDS = 12.0
WARMUP = 4.0
PY = sys.executable


def clock_ticks() -> int:
    return os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / clock_ticks()


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def spawn(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=REPO)


def stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()


def node_args(node: str, extra: list[str]) -> list[str]:
    return [PY, "-m", f"roughtrac_ros.nodes.{node}", "--ros-args"] + extra


GRAPH_PARAMS = ["-p", "road_class:=D", "-p", f"publish_rate:={RATE}", "-p", "diagnostics_period:=1.0"]


class Sink:
    """Collects latency [ms] and sequence numbers of frames on one topic."""

    def __init__(self, topic: str, roughtrac: bool) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import Float64MultiArray

        from roughtrac_ros.nodes.common import FRAME_QOS

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("bench_sink", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.latency: list[float] = []
        self.sequence: list[int] = []
        self.recording = False
        self.roughtrac = roughtrac
        self.node.create_subscription(Float64MultiArray, topic, self._on, FRAME_QOS)

    def _on(self, msg) -> None:
        now = time.time_ns()
        if not self.recording:
            return
        d = msg.data
        off = msg.layout.data_offset if self.roughtrac else 0
        del off
        stamp = int(d[2]) * 1_000_000_000 + int(d[3])  # stamp_sec, stamp_nanosec in both layouts
        self.latency.append((now - stamp) / 1e6)
        self.sequence.append(int(d[4]))

    def run(self, seconds: float, record: bool) -> None:
        self.recording = record
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def summary(self) -> dict[str, float]:
        lat = np.asarray(self.latency)
        seq = np.asarray(self.sequence)
        expected = int(seq.max() - seq.min() + 1) if seq.size else 0
        return {"p50": float(np.percentile(lat, 50)) if lat.size else float("nan"),
                "p99": float(np.percentile(lat, 99)) if lat.size else float("nan"),
                "rate": seq.size / SECONDS, "lost": expected - len(set(seq.tolist())), "received": seq.size}


def measure(procs_args: list[list[str]], topic: str, roughtrac: bool, rss: bool = False) -> dict[str, float]:
    procs = [spawn(a) for a in procs_args]
    sink = Sink(topic, roughtrac)
    try:
        sink.run(WARMUP, record=False)
        sink.run(SECONDS, record=True)
        result = sink.summary()
        if rss:
            result["rss_mb"] = rss_mb(procs[0].pid)
    finally:
        sink.close()
        stop(procs)
    return result


def cpu_under_load(subscriber_args: list[str], seconds: float = 10.0) -> tuple[float, int]:
    sub = spawn(subscriber_args)
    time.sleep(3.0)  # start-up and discovery are not the live load
    load = spawn([PY, str(HERE / "bare_ros.py"), "load", str(seconds + 2.0)])
    time.sleep(1.0)
    start = cpu_seconds(sub.pid)
    time.sleep(seconds)
    used = cpu_seconds(sub.pid) - start
    load.wait(timeout=30)
    stop([sub])
    return used / seconds, 0


def main() -> int:
    from domain_coordinator import domain_id

    with contextlib.ExitStack() as stack:
        os.environ["ROS_DOMAIN_ID"] = str(stack.enter_context(domain_id()))
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        bare = [PY, str(HERE / "bare_ros.py"), "relay-graph"]
        results = {
            "bare relay, 4 processes": measure([bare + [r, str(RATE)] for r in ("relay1", "relay2", "relay3", "source")], "hop3", False),
            "bare relay, composed": measure([bare + ["composed", str(RATE)]], "hop3", False),
            "bare relay, composed, stock executor": measure([bare + ["composed-stock", str(RATE)]], "hop3", False),
            "roughtrac, 4 processes": measure([node_args(n, GRAPH_PARAMS) for n in
                                                ("enveloping_filter", "tyre_response", "efficiency_estimator", "profile_publisher")],
                                               "traction/state", True),
            "roughtrac, composed (run)": measure([[PY, "-m", "roughtrac_ros.cli", "run", "--quiet", "--ros-args"] + GRAPH_PARAMS],
                                                  "traction/state", True, rss=True),
        }
        cpu_bare, _ = cpu_under_load([PY, str(HERE / "bare_ros.py"), "subscriber"])
        cpu_ours, _ = cpu_under_load(node_args("profile_publisher", ["-p", "source:=range", "-p", "grid_dx:=0.005"]))

    print(f"roughtrac node-graph benchmark ({RATE:g} frames/s for {SECONDS:g} s after {WARMUP:g} s warm-up; this machine, this run)")
    print(f"  {'':38}{'p50 ms':>9}{'p99 ms':>9}{'frames/s':>10}{'lost':>6}")
    for name, r in results.items():
        print(f"  {name:38}{r['p50']:9.2f}{r['p99']:9.2f}{r['rate']:10.1f}{r['lost']:6d}")
    print("  (composed runs use roughtrac's PoolExecutor, 2 threads; rclpy 7.1's own MultiThreadedExecutor")
    print("   is shown for comparison: it starves its pool, ros2/rclpy#1452)")
    for ours, base in (("roughtrac, 4 processes", "bare relay, 4 processes"), ("roughtrac, composed (run)", "bare relay, composed")):
        ratio = results[ours]["p99"] / results[base]["p99"]
        print(f"  p99 {ours} / {base}: {ratio:.2f}× (aim ≤ 1.5×: {'met' if ratio <= 1.5 else 'MISSED'})")
    lost = sum(results[k]["lost"] for k in results if k.startswith("roughtrac"))
    slow = [k for k in results if k.startswith("roughtrac") and results[k]["rate"] < 0.98 * RATE]
    print(f"  frames lost by roughtrac at {RATE:g} frames/s: {lost}; sustained rate below {RATE:g}/s: {slow or 'none'} "
          f"(aim 0 lost at full rate: {'met' if lost == 0 and not slow else 'MISSED'})")
    ratio = cpu_ours / cpu_bare
    print(f"  CPU at 1 kHz range + 50 Hz odom/joint_states: profile_publisher {cpu_ours * 100:.1f} % of a core, "
          f"bare subscriber {cpu_bare * 100:.1f} %: {ratio:.2f}× (aim ≤ 1.3×: {'met' if ratio <= 1.3 else 'MISSED'})")
    rss = results["roughtrac, composed (run)"]["rss_mb"]
    print(f"  RSS of the composed graph: {rss:.0f} MB (aim < 160 MB: {'met' if rss < 160 else 'MISSED'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
