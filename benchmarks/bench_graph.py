"""Node-graph benchmark: latency, frame rate, CPU at live load and RSS, each beside a bare rclpy
baseline measured in the same run on this machine (``make bench-graph``).

* End-to-end latency (profile window stamped → traction/state received, wall clock) and lost
  frames at RATE frames/s: the four nodes as four processes and composed (``roughtrac run``),
  against a bare rclpy four-hop relay of the same message size, as four processes and composed.
  This machine's tail latency swings by tens of per cent from one minute to the next, so each
  configuration runs ROUNDS times, interleaved with its baseline, and the ratio is of the medians.
  A last configuration has every window a new road (a generated profile: one Welch PSD and one
  fresh advice per frame), where the analytic road repeats one PSD.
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
SECONDS = 8.0
WARMUP = 4.0  # s: start-up and discovery of four processes, not measured
ROUNDS = 5  # the median of five p99s: one or two rounds hit by the machine's other load do not decide it
PY = sys.executable
VIEW_PORT = 18765  # the view's Foxglove port in the latency rounds (its cab page: the next one)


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

    def __init__(self, topic: str) -> None:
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
        self.arrival: list[float] = []
        self.recording = False
        self.node.create_subscription(Float64MultiArray, topic, self._on, FRAME_QOS)

    def _on(self, msg) -> None:
        now = time.time_ns()
        if not self.recording:
            return
        d = msg.data
        stamp = int(d[2]) * 1_000_000_000 + int(d[3])  # stamp_sec, stamp_nanosec: a frame's and the relay's
        self.latency.append((now - stamp) / 1e6)
        self.sequence.append(int(d[4]))
        self.arrival.append(now / 1e9)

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
                # sustained: frames over the time from the first to the last, so a late start is not a low rate
                "rate": (seq.size - 1) / (self.arrival[-1] - self.arrival[0]) if seq.size > 1 else 0.0,
                "lost": expected - len(set(seq.tolist())), "received": seq.size}


def measure(procs_args: list[list[str]], topic: str, rss: bool = False) -> dict[str, float]:
    procs = [spawn(a) for a in procs_args]
    sink = Sink(topic)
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


def cpu_under_load(subscriber_args: list[str], seconds: float = 10.0, load_mode: str = "load") -> float:
    """Share of a core [1] the subscriber process uses under the live load (``load_mode`` of bare_ros.py)."""
    sub = spawn(subscriber_args)
    time.sleep(3.0)  # start-up and discovery are not the live load
    load = spawn([PY, str(HERE / "bare_ros.py"), load_mode, str(seconds + 2.0)])
    time.sleep(1.0)
    start = cpu_seconds(sub.pid)
    time.sleep(seconds)
    used = cpu_seconds(sub.pid) - start
    load.wait(timeout=30)
    stop([sub])
    return used / seconds


class ViewClient:
    """Watches the live view as people would: a Foxglove client subscribed to every channel, and the
    cab page's state fetched twice a second (so the view's cost is measured at work, not idle)."""

    def __init__(self, ws_port: int, http_port: int) -> None:
        import threading

        self.ws_port, self.http_port = ws_port, http_port
        self.messages = self.pages = 0
        self.running = True
        self.threads = [threading.Thread(target=self._foxglove, daemon=True), threading.Thread(target=self._page, daemon=True)]
        for t in self.threads:
            t.start()

    def _foxglove(self) -> None:
        import asyncio
        import json

        import websockets

        async def go() -> None:
            while self.running:
                try:
                    async with websockets.connect(f"ws://127.0.0.1:{self.ws_port}", subprotocols=["foxglove.sdk.v1"]) as ws:
                        while self.running:
                            raw = await asyncio.wait_for(ws.recv(), 1.0)
                            if isinstance(raw, str) and json.loads(raw)["op"] == "advertise":
                                subs = [{"id": c["id"], "channelId": c["id"]} for c in json.loads(raw)["channels"]]
                                await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                            elif not isinstance(raw, str):
                                self.messages += 1
                except (OSError, asyncio.TimeoutError, websockets.WebSocketException):
                    await asyncio.sleep(0.2)

        asyncio.run(go())

    def _page(self) -> None:
        import urllib.request

        while self.running:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{self.http_port}/state.json", timeout=1).read()
                self.pages += 1
            except OSError:
                pass
            time.sleep(0.5)

    def close(self) -> None:
        self.running = False
        for t in self.threads:
            t.join(3.0)


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def view_cost(seconds: float = 10.0) -> tuple[float, float, int, int]:
    """(CPU of the composed graph at 10 states/s with the view watched, without the view) [share of a
    core], and what the watcher received (Foxglove messages, page fetches)."""
    params = ["-p", "road_class:=D", "-p", "publish_rate:=10.0"]
    used = []
    client = None
    for view in (True, False):
        ws, http = free_port(), free_port()
        extra = ["--view", "--port", str(ws), "--http-port", str(http)] if view else []
        proc = spawn([PY, "-m", "roughtrac_ros.cli", "run", "--quiet", *extra, "--ros-args", *params])
        time.sleep(WARMUP)
        if view:
            client = ViewClient(ws, http)
            time.sleep(1.0)
        start = cpu_seconds(proc.pid)
        time.sleep(seconds)
        used.append((cpu_seconds(proc.pid) - start) / seconds)
        if view and client is not None:
            client.close()
        stop([proc])
    assert client is not None
    return used[0], used[1], client.messages, client.pages


def configurations() -> dict[str, tuple[list[list[str]], str]]:
    """name → (process command lines, the topic whose stamps the sink takes)."""
    bare = [PY, str(HERE / "bare_ros.py"), "relay-graph"]
    nodes = ("enveloping_filter", "tyre_response", "efficiency_estimator", "profile_publisher")
    run = [PY, "-m", "roughtrac_ros.cli", "run", "--quiet", "--ros-args"]
    changing = GRAPH_PARAMS + ["-p", "synthetic_mode:=profile"]
    return {
        "bare relay, 4 processes": ([bare + [r, str(RATE)] for r in ("relay1", "relay2", "relay3", "source")], "hop3"),
        "roughtrac, 4 processes": ([node_args(n, GRAPH_PARAMS) for n in nodes], "traction/state"),
        "bare relay, composed": ([bare + ["composed", str(RATE)]], "hop3"),
        "roughtrac, composed (run)": ([run + GRAPH_PARAMS], "traction/state"),
        "roughtrac, 4 processes, new road per frame": ([node_args(n, changing) for n in nodes], "traction/state"),
        "roughtrac, composed (run) + view": ([run[:-1] + ["--view", "--port", str(VIEW_PORT), "--http-port", str(VIEW_PORT + 1),
                                                         "--ros-args"] + GRAPH_PARAMS], "traction/state"),
    }


def main() -> int:
    from domain_coordinator import domain_id

    rounds: dict[str, list[dict[str, float]]] = {}
    with contextlib.ExitStack() as stack:
        os.environ["ROS_DOMAIN_ID"] = str(stack.enter_context(domain_id()))
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        for _ in range(ROUNDS):
            for name, (args, topic_name) in configurations().items():
                watch = ViewClient(VIEW_PORT, VIEW_PORT + 1) if name.endswith("+ view") else None
                rounds.setdefault(name, []).append(measure(args, topic_name, rss=name.endswith("(run)")))
                if watch is not None:
                    watch.close()
        stock = measure([[PY, str(HERE / "bare_ros.py"), "relay-graph", "composed-stock", str(RATE)]], "hop3")
        cpu_bare = cpu_under_load([PY, str(HERE / "bare_ros.py"), "subscriber"])
        cpu_ours = cpu_under_load(node_args("profile_publisher", ["-p", "source:=range", "-p", "grid_dx:=0.005"]))
        view_on, view_off, view_messages, view_pages = view_cost()
        cloud_bare = cpu_under_load([PY, str(HERE / "bare_ros.py"), "cloud-subscriber"], load_mode="cloud-load")
        cloud_ours = cpu_under_load(node_args("preview_estimator", ["-p", "points_x:=1.0", "-p", "points_z:=1.8"]),
                                    load_mode="cloud-load")

    def median(name: str, key: str) -> float:
        return float(np.median([r[key] for r in rounds[name]]))

    print(f"roughtrac node-graph benchmark ({RATE:g} frames/s for {SECONDS:g} s after {WARMUP:g} s warm-up, "
          f"{ROUNDS} interleaved rounds; this machine, this run)")
    print(f"  {'':44}{'p50 ms':>8}{'p99 ms':>8}   {'p99 of each round':<20}{'frames/s':>9}{'lost':>6}")
    for name, rs in rounds.items():
        each = " ".join(f"{r['p99']:.2f}" for r in rs)
        print(f"  {name:44}{median(name, 'p50'):8.2f}{median(name, 'p99'):8.2f}   {each:<20}"
              f"{min(r['rate'] for r in rs):9.1f}{sum(r['lost'] for r in rs):6d}")
    print(f"  {'bare relay, composed, rclpy executor':44}{stock['p50']:8.2f}{stock['p99']:8.2f}   {'(one round)':<20}"
          f"{stock['rate']:9.1f}{stock['lost']:6d}")
    print("  (composed runs use roughtrac's PoolExecutor, 2 threads; rclpy 7.1's own MultiThreadedExecutor")
    print("   is shown for comparison: it starves its pool, ros2/rclpy#1452)")
    for ours, base in (("roughtrac, 4 processes", "bare relay, 4 processes"), ("roughtrac, composed (run)", "bare relay, composed"),
                       ("roughtrac, 4 processes, new road per frame", "bare relay, 4 processes")):
        ratio = median(ours, "p99") / median(base, "p99")
        per_round = " ".join(f"{o['p99'] / b['p99']:.2f}" for o, b in zip(rounds[ours], rounds[base]))
        verdict = f"aim ≤ 1.5×: {'met' if ratio <= 1.5 else 'MISSED'}" if "new road" not in ours else \
            "not the aim's case: a live ranger makes a window every 0.1-10 s, not every 10 ms"
        print(f"  p99 {ours} / {base}: {ratio:.2f}× (rounds: {per_round}; {verdict})")
    ours_runs = [r for name, rs in rounds.items() if name.startswith("roughtrac") for r in rs]
    lost = sum(r["lost"] for r in ours_runs)
    slow = sorted({name for name, rs in rounds.items() if name.startswith("roughtrac") for r in rs if r["rate"] < 0.98 * RATE})
    print(f"  frames lost by roughtrac at {RATE:g} frames/s: {lost}; sustained rate below {RATE:g}/s: {slow or 'none'} "
          f"(aim 0 lost at full rate: {'met' if lost == 0 and not slow else 'MISSED'})")
    ratio = cpu_ours / cpu_bare
    print(f"  CPU at 1 kHz range + 50 Hz odom/joint_states: profile_publisher {cpu_ours * 100:.1f} % of a core, "
          f"bare subscriber {cpu_bare * 100:.1f} %: {ratio:.2f}× (aim ≤ 1.3×: {'met' if ratio <= 1.3 else 'MISSED'})")
    print(f"  CPU at 10 Hz lidar clouds of 32 768 points + 20 Hz odom: preview_estimator {cloud_ours * 100:.1f} % of a core "
          f"(decoding, placing, a preview and its η_n every 5 m), bare subscriber taking the same clouds "
          f"{cloud_bare * 100:.1f} %: {cloud_ours / cloud_bare:.2f}×")
    share = view_on - view_off
    print(f"  the live view at 10 states/s, watched by a Foxglove client on every channel ({view_messages} messages) and the "
          f"cab page ({view_pages} fetches): composed graph {view_on * 100:.1f} % of a core with it, {view_off * 100:.1f} % "
          f"without: the view {share * 100:.1f} % (aim ≤ 10 %: {'met' if share <= 0.10 else 'MISSED'})")
    ratio = median("roughtrac, composed (run) + view", "p99") / median("bare relay, composed", "p99")
    print(f"  p99 roughtrac, composed (run) + view (watched) / bare relay, composed: {ratio:.2f}× "
          f"(aim ≤ 1.5×: {'met' if ratio <= 1.5 else 'MISSED'})")
    rss = max(r["rss_mb"] for r in rounds["roughtrac, composed (run)"])
    print(f"  RSS of the composed graph: {rss:.0f} MB, the largest of the rounds (aim < 160 MB: {'met' if rss < 160 else 'MISSED'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
