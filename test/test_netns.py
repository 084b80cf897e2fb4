"""The graph across hosts: the profile publisher in one network namespace, the other nodes in a
second, joined by a veth pair; η_n flows over real DDS (multicast discovery, UDP) between them."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from netns_helpers import Hosts, namespaces_unavailable

pytest.importorskip("rclpy")
pytest.importorskip("rosbags")

from roughtrac_ros.bag.io import BagReader
from roughtrac_ros.graph import frames
from roughtrac_ros.model import OperatingPoint, PowerLawRoad, predict

WHY = namespaces_unavailable()
pytestmark = [pytest.mark.realtime, pytest.mark.skipif(bool(WHY), reason=f"network namespaces unavailable: {WHY}")]
PY = sys.executable


def _stop(procs: list[subprocess.Popen[str]]) -> list[int]:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(timeout=20))
        except subprocess.TimeoutExpired:
            p.kill()
            codes.append(-999)
    return codes


def test_eta_n_flows_from_one_host_to_another(tmp_path: Path) -> None:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")  # each namespace is its own small world
    params = ["-p", "road_class:=C", "-p", "publish_rate:=5.0", "-p", "speed:=4.0", "-p", "slip:=0.15"]
    hosts = Hosts()
    procs: list[subprocess.Popen[str]] = []
    try:
        procs.append(hosts.run(hosts.a, [PY, "-m", "roughtrac_ros.nodes.profile_publisher", "--ros-args", *params], env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT))
        for node in ("enveloping_filter", "tyre_response", "efficiency_estimator"):
            procs.append(hosts.run(hosts.b, [PY, "-m", f"roughtrac_ros.nodes.{node}", "--ros-args", *params], env,
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT))
        record = hosts.run(hosts.b, [PY, "-m", "roughtrac_ros.cli", "record", "traction/state", "-o", str(tmp_path / "rec"),
                                     "--wait", "30", "--duration", "6"], env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        out, err = record.communicate(timeout=90)
        assert record.returncode == 0, err
    finally:
        codes = _stop(procs)
        hosts.close()
    assert codes == [0, 0, 0, 0], [p.stdout.read() if p.stdout else "" for p in procs]
    with BagReader(tmp_path / "rec", expected={"traction/state": None}) as bag:
        states = [frames.decode(m.msg, "traction_state") for m in bag.messages()]
    assert len(states) >= 10  # 6 s at 5 windows/s, all of which crossed the veth
    ref = predict(PowerLawRoad.from_class("C"), OperatingPoint(137.9e3, 4.0, 0.15))
    for s in states:
        assert s.values["eta_n"] == pytest.approx(ref.eta_n, rel=1e-12)
