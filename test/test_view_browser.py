"""The cab page in a real browser: ``roughtrac run --view`` fed a sample bag live, the page open in
headless Chromium, read through the DevTools protocol: the numbers it shows are the states the
graph published, it follows each within 1 s, it holds for 60 s without its heap growing, and its
banner comes when the source stops."""

from __future__ import annotations

import asyncio
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ros_helpers = pytest.importorskip("ros_helpers")
websockets = pytest.importorskip("websockets")
pytest.importorskip("foxglove")
pytest.importorskip("rosbags")

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "roughtrac_ros.cli"]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
BAG = ROOT / "bags" / "rough1_34kPa_3mps"  # 38 s at 3 m/s: a window every 1.7 s, each with an ok verdict
SCREENSHOT = ROOT / "docs" / "cab.png"  # written when ROUGHTRAC_SCREENSHOT=1 (README "Watching it live")

pytestmark = [pytest.mark.slow, pytest.mark.realtime,
              pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium: apt-get install chromium (CI's .ci/run does)")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class DevTools:
    """One page of a headless Chromium, driven over the DevTools protocol."""

    def __init__(self, port: int) -> None:
        for _ in range(100):
            try:
                pages = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json", timeout=1).read())
                self.url = next(p["webSocketDebuggerUrl"] for p in pages if p["type"] == "page")
                break
            except (OSError, StopIteration):
                time.sleep(0.1)
        else:
            raise AssertionError("chromium's DevTools did not come up")
        self.loop = asyncio.new_event_loop()
        self.ws = self.loop.run_until_complete(websockets.connect(self.url, max_size=2**26))
        self.next_id = 0

    def call(self, method: str, **params):
        async def go():
            self.next_id += 1
            await self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
            while True:
                reply = json.loads(await self.ws.recv())
                if reply.get("id") == self.next_id:
                    return reply.get("result", {})
        return self.loop.run_until_complete(go())

    def js(self, expression: str):
        return self.call("Runtime.evaluate", expression=expression, returnByValue=True)["result"].get("value")

    def heap(self) -> float:
        self.call("HeapProfiler.collectGarbage")
        return float(self.call("Runtime.getHeapUsage")["usedSize"])

    def close(self) -> None:
        self.loop.run_until_complete(self.ws.close())
        self.loop.close()


def test_the_cab_page_shows_the_published_states_live_and_says_when_they_stop(tmp_path):
    from std_msgs.msg import Float64MultiArray

    from roughtrac_ros.graph import frames
    from roughtrac_ros.nodes.common import FRAME_QOS

    http, debug = _free_port(), _free_port()
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    graph = subprocess.Popen(CLI + ["run", "--quiet", "--view", "--port", "0", "--http-port", str(http), "--ros-args",
                                    "-p", "use_sim_time:=true", "-p", "source:=range", "-p", "view_stale_after:=3.0"],
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    replay = browser = None
    probe_graph = ros_helpers.Graph()
    published: list[tuple[float, float]] = []  # (received [s, monotonic], η_n)
    try:
        probe = ros_helpers.Probe(probe_graph.context)
        probe_graph.nodes.append(probe)
        probe_graph.executor.add_node(probe)
        probe.create_subscription(Float64MultiArray, "traction/state",
                                  lambda m: published.append((time.monotonic(), frames.decode(m, "traction_state").field("eta_n"))),
                                  FRAME_QOS)
        replay = subprocess.Popen(CLI + ["replay", str(BAG), "--live", "--loop", "--wait", "15"], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        browser = subprocess.Popen([CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu", f"--remote-debugging-port={debug}",
                                    f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1100,800",
                                    "--js-flags=--expose-gc", f"http://127.0.0.1:{http}/"],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        page = DevTools(debug)
        assert probe_graph.spin_until(lambda: len(published) >= 3, 60.0), "the graph published no traction/state"
        start = time.monotonic()
        page.call("Page.reload")
        delays, shown, heaps = [], [], []
        while time.monotonic() - start < 60.0:
            before = len(published)
            probe_graph.spin_for(0.1)
            if len(published) > before:  # a new state: how long until the page shows it
                t_new, eta = published[-1]
                while time.monotonic() - t_new < 2.0:
                    value = page.js("document.getElementById('eta').dataset.value")
                    if value and float(value) == eta:
                        delays.append(time.monotonic() - t_new)
                        break
                    probe_graph.spin_for(0.05)
                else:
                    delays.append(float("inf"))
            value = page.js("document.getElementById('eta').dataset.value")
            if value:
                shown.append(float(value))
            if not heaps and time.monotonic() - start > 10.0 or heaps and time.monotonic() - start > 10.0 * (len(heaps) + 1):
                heaps.append(page.heap())
        etas = {e for _, e in published}
        assert shown and all(v in etas for v in shown)  # every number the page showed is a published state's
        assert len(delays) >= 20 and max(delays) < 1.0, delays  # each state on the page within 1 s
        assert page.js("document.getElementById('banner').className") == ""
        assert heaps[-1] < heaps[0] * 1.25 + 256e3, heaps  # no growth over the minute, beyond noise
        updates = int(page.js("document.body.dataset.updates"))
        assert updates >= 100  # two a second, kept up
        shot = page.call("Page.captureScreenshot", format="png")["data"]
        import base64

        (tmp_path / "cab.png").write_bytes(base64.b64decode(shot))
        if os.environ.get("ROUGHTRAC_SCREENSHOT") == "1":
            SCREENSHOT.write_bytes(base64.b64decode(shot))
        replay.send_signal(signal.SIGINT)  # the source stops
        replay.wait(timeout=20)
        stopped = time.monotonic()
        while time.monotonic() - stopped < 10.0 and "inputs stale" not in (page.js("document.getElementById('banner').textContent") or ""):
            time.sleep(0.2)
        banner = page.js("document.getElementById('banner').textContent")
        assert "inputs stale" in banner and time.monotonic() - stopped < 3.0 + 2.0, banner
        page.close()
    finally:
        for proc in (browser, replay, graph):
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    proc.kill()
        probe_graph.close()
    assert graph.returncode == 0, graph.stdout.read() if graph.stdout else ""
