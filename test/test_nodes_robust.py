"""The nodes against what a running vehicle stack (or a hostile publisher) sends them: inputs
outside the parameters' limits, parameter sets that would break a node later, huge frames, a
rig without a profile sensor; and the live IRI of the ranger's profile."""

from __future__ import annotations

import math
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")  # every test here runs nodes, so the module skips as one
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure, JointState, Range
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from roughtrac_ros.graph import frames
from roughtrac_ros.graph.config import defaults
from roughtrac_ros.graph.profile import ProfileConfig, ProfileStage
from roughtrac_ros.model import iso8608
from roughtrac_ros.model.profile import random_profile
from roughtrac_ros.nodes.common import FRAME_QOS
from roughtrac_ros.nodes.efficiency_estimator import EfficiencyEstimator
from roughtrac_ros.nodes.enveloping_filter import EnvelopingFilter
from roughtrac_ros.nodes.profile_publisher import ProfilePublisher
from roughtrac_ros.nodes.tyre_response import TyreResponse

from ros_helpers import Graph, Probe, SingleThreadedExecutor  # skips the module without rclpy

NODES = (ProfilePublisher, EnvelopingFilter, TyreResponse, EfficiencyEstimator)


@pytest.fixture(params=["lean", "stock"])
def graph(request):
    g = Graph() if request.param == "lean" else Graph(SingleThreadedExecutor)
    yield g
    g.close()


def start(graph, nodes=NODES, **params):
    made = {cls.__name__: graph.add(cls, **{k: v for k, v in params.items() if k in cls.PARAMETERS}) for cls in nodes}
    probe = Probe(graph.context)
    graph.nodes.append(probe)
    graph.executor.add_node(probe)
    for topic in ("traction/state", "roughness/iri", "traction/measured_state"):
        probe.listen(Float64MultiArray, topic, FRAME_QOS)
    probe.listen(Float64, "traction/measured_eta_n", FRAME_QOS)
    probe.listen(DiagnosticArray, "/diagnostics")
    return made, probe


def status(probe, node: str) -> list:
    return [s for m in probe.received["/diagnostics"] for s in m.status if s.name.endswith("/" + node)]


def publisher(graph, probe, msg_type, topic):
    pub = probe.publisher(msg_type, topic, 10)
    graph.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    return pub


def odom(speed: float, stamp: float = 0.0) -> Odometry:
    msg = Odometry()
    msg.twist.twist.linear.x = speed
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int((stamp % 1) * 1e9)
    return msg


# ------------------------------------------------------------------------- parameters
def test_an_integer_is_a_double_at_start_and_when_set(graph):
    nodes, probe = start(graph, speed=5, inflation_pressure=137900, slip=0)  # as `-p speed:=5` gives them
    assert nodes["ProfilePublisher"].get_parameter("speed").value == 5.0
    assert nodes["EnvelopingFilter"].get_parameter("inflation_pressure").type_ == Parameter.Type.DOUBLE
    result = nodes["EfficiencyEstimator"].set_parameters([Parameter("slip", value=1)])[0]
    assert not result.successful and "0.9" in result.reason  # 1 is a double now, and outside the slip's limits
    assert nodes["EfficiencyEstimator"].set_parameters([Parameter("torque", value=300)])[0].successful
    assert nodes["EfficiencyEstimator"].get_parameter("torque").value == 300.0


@pytest.mark.parametrize("args,exit_code,words", [
    (["-p", "speed:=5"], 0, ""),
    (["-p", "speed:=fast"], 2, "parameter speed must be a double"),
    (["-p", "speed:=1e9"], 2, "speed = 1000000000.0 is outside"),
    (["-p", "sped:=5"], 0, "'sped' is not a roughtrac parameter: ignored (did you mean 'speed'?)"),
])
def test_ros_parameters_as_users_write_them(args, exit_code, words):
    proc = subprocess.Popen([sys.executable, "-m", "roughtrac_ros.nodes.profile_publisher", "--ros-args", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=6)
    except subprocess.TimeoutExpired:  # still running: it started; stop it as a user would
        proc.send_signal(2)
        out, err = proc.communicate(timeout=15)
    assert proc.returncode == exit_code, err
    if exit_code == 2:
        assert err.strip().count("\n") == 0 and err.startswith("roughtrac: error:") and words in err and "Traceback" not in err
    elif words:
        assert words in out + err


def test_a_parameter_set_the_live_inputs_would_break_is_refused(graph):
    nodes, probe = start(graph, road_class="C")
    pub = publisher(graph, probe, FluidPressure, "tyre_pressure")
    pub.publish(FluidPressure(fluid_pressure=20e3))  # a soft tyre, read live
    graph.spin_until(lambda: nodes["EnvelopingFilter"].stage.current_pressure(nodes["EnvelopingFilter"].now())[1] == "topic", 5.0)
    # 800 kg is fine at the fallback 137.9 kPa, but flattens the tyre at the 20 kPa it runs at.
    result = nodes["EnvelopingFilter"].set_parameters([Parameter("tyre_mass", value=800.0)])[0]
    assert not result.successful and "20.0 kPa" in result.reason and "flat" in result.reason
    result = nodes["EfficiencyEstimator"].set_parameters([Parameter("advice_pressure_min", value=400e3)])[0]
    assert not result.successful and "advice_pressure_min" in result.reason


def test_a_run_time_set_is_checked_as_a_whole_set(graph):
    """band_low:=30 then band_high:=0.05 each returned success on the nodes that do not build a
    band themselves; at start-up the same pair exits 2. Every node now checks the whole set."""
    nodes, _ = start(graph, road_class="C")
    for node in nodes.values():
        if "band_low" not in node.PARAMETERS:
            continue
        result = node.set_parameters([Parameter("band_low", value=30.0)])[0]
        assert not result.successful and "band_low (30 Hz) must be below band_high (20 Hz)" in result.reason, node
        result = node.set_parameters([Parameter("band_high", value=0.05)])[0]
        assert not result.successful and "must be below band_high (0.05 Hz)" in result.reason, node
        assert (node.p["band_low"], node.p["band_high"]) == (0.1, 20.0)  # nothing accepted is lost
        both = node.set_parameters_atomically([Parameter("band_low", value=0.5), Parameter("band_high", value=10.0)])
        assert both.successful and (node.p["band_low"], node.p["band_high"]) == (0.5, 10.0)


def test_diagnostics_period_is_applied_and_a_failing_diagnostic_is_reported_not_fatal(graph):
    nodes, probe = start(graph, road_class="C")
    node = nodes["TyreResponse"]
    assert node.set_parameters([Parameter("diagnostics_period", value=0.1)])[0].successful
    probe.received["/diagnostics"].clear()
    graph.spin_for(1.2)
    assert len(status(probe, "tyre_response")) >= 7  # ten a second now, not one

    def broken():
        raise ZeroDivisionError("a fault while gathering diagnostics")

    node.diagnostic_values = broken
    probe.received["/diagnostics"].clear()
    probe.received["traction/state"].clear()
    graph.spin_until(lambda: len(status(probe, "tyre_response")) >= 2 and len(probe.received["traction/state"]) >= 2, 5.0)
    last = status(probe, "tyre_response")[-1]
    assert last.level == DiagnosticStatus.ERROR and "ZeroDivisionError" in last.message
    assert len(probe.received["traction/state"]) >= 2  # the node lives on


# ------------------------------------------------------------------------- topic inputs
def test_inputs_outside_the_parameters_limits_are_rejected_and_counted(graph):
    nodes, probe = start(graph, road_class="C")
    pubs = {t: publisher(graph, probe, m, t) for t, m in (("odom", Odometry), ("tyre_pressure", FluidPressure),
                                                          ("joint_states", JointState), ("drawbar", WrenchStamped))}
    pubs["odom"].publish(odom(1.2e308))  # used to kill the profile publisher (int(inf))
    pubs["odom"].publish(odom(1e9))  # used to give η_n −6.9e11
    pubs["tyre_pressure"].publish(FluidPressure(fluid_pressure=1.0))  # used to give η_n −51.7
    pubs["joint_states"].publish(JointState(name=["wheel"], velocity=[1e300], effort=[300.0]))
    wrench = WrenchStamped()
    wrench.wrench.force.x = 1e30
    pubs["drawbar"].publish(wrench)
    assert graph.spin_until(lambda: nodes["ProfilePublisher"].rejected["odom"] == 2 and nodes["EfficiencyEstimator"].rejected["odom"] == 2
                            and nodes["EnvelopingFilter"].rejected["tyre_pressure"] == 1
                            and nodes["EfficiencyEstimator"].rejected["joint_states"] == 1
                            and nodes["EfficiencyEstimator"].rejected["drawbar"] == 1, 5.0)
    probe.received["traction/state"].clear()
    graph.spin_until(lambda: len(probe.received["traction/state"]) >= 2, 5.0)
    state = frames.decode(probe.received["traction/state"][-1], "traction_state")
    assert state.values["speed"] == 5.0 and state.values["inflation_pressure"] == 137.9e3
    assert 0.0 < state.values["eta_n"] < 1.0


def test_a_huge_odom_for_a_second_does_not_freeze_the_file_source(graph, tmp_path):
    profile = tmp_path / "road.npy"
    np.save(profile, random_profile(60.0, 0.01, iso8608.go_of_class("D"), 2.0, seed=1))
    nodes, probe = start(graph, nodes=(ProfilePublisher,), source="file", profile_file=str(profile), profile_dx=0.01,
                         publish_rate=20.0)
    pub = publisher(graph, probe, Odometry, "odom")
    for _ in range(10):
        pub.publish(odom(1e300))
        graph.spin_for(0.1)
    node = nodes["ProfilePublisher"]
    before = node.stage.cursor
    graph.spin_for(0.5)
    assert math.isfinite(node.stage.cursor) and node.stage.cursor != before  # still driving on


def test_a_frame_larger_than_any_layout_allows_is_refused_unread(graph):
    nodes, probe = start(graph, road_class="C")
    pub = probe.publisher(Float64MultiArray, "roughness/response_psd", FRAME_QOS)
    graph.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="frequency [Hz]", size=333_333, stride=999_999),
                      MultiArrayDimension(label="x", size=3, stride=3)]
    msg.layout.data_offset = 20
    msg.data = np.zeros(1_000_019).tolist()  # a well-formed-looking 1e6-double frame
    pub.publish(msg)
    assert graph.spin_until(lambda: nodes["EfficiencyEstimator"].rejected["response_psd"] == 1, 10.0)
    assert "exceed what a frame may hold" in nodes["EfficiencyEstimator"].last_rejection
    probe.received["traction/state"].clear()
    assert graph.spin_until(lambda: len(probe.received["traction/state"]) >= 2, 5.0)  # and the chain flows on


def test_measured_efficiency_without_any_profile_sensor(graph):
    """A rig with a load cell and no ranger: the estimator alone measures on its timer."""
    nodes, probe = start(graph, nodes=(EfficiencyEstimator,), measured_rate=5.0, measured_window=1.0)
    pubs = {t: publisher(graph, probe, m, t) for t, m in (("odom", Odometry), ("joint_states", JointState), ("drawbar", WrenchStamped))}
    node = nodes["EfficiencyEstimator"]
    end = time.monotonic() + 2.5
    while time.monotonic() < end:
        now = node.now()
        pubs["odom"].publish(odom(1.0, now))
        js = JointState(name=["wheel"], velocity=[3.5], effort=[300.0])
        js.header.stamp = node.get_clock().now().to_msg()
        pubs["joint_states"].publish(js)
        wrench = WrenchStamped()
        wrench.header.stamp = js.header.stamp
        wrench.wrench.force.x = 800.0 + 10.0 * math.sin(now)
        pubs["drawbar"].publish(wrench)
        graph.spin_for(0.02)
    got = [frames.decode(m, "measured_state") for m in probe.received["traction/measured_state"]]
    assert len(got) >= 5 and not probe.received["traction/state"]
    m = got[-1].values
    assert m["eta"] == pytest.approx(m["dbp_mean"] * 1.0 / (300.0 * 3.5), rel=0.02)  # eq. 4.35 on what was sent
    assert math.isnan(m["predicted_eta_n"])  # no prediction to compare with: said, not made up
    assert probe.received["traction/measured_eta_n"]


# ------------------------------------------------------------------------- live IRI
@pytest.mark.realtime  # a reading lost to a busy core moves the segment's IRI past the tolerance
def test_the_ranger_profile_publishes_its_iri_per_segment(graph):
    # One 25 m segment (not the default 100 m): the same check on a quarter of the readings
    dx, speed, rate, segment = 0.005, 5.0, 400.0, 25.0
    heights = random_profile(segment + 12.0, dx, iso8608.go_of_class("D"), 2.0, seed=11, band=(0.01, 20.0))
    nodes, probe = start(graph, source="range", grid_dx=0.0125, window_length=20.0, iri_segment=segment)
    range_pub = probe.publisher(Range, "range", 100)
    odom_pub = probe.publisher(Odometry, "odom", 10)
    graph.spin_until(lambda: range_pub.get_subscription_count() > 0 and odom_pub.get_subscription_count() > 0, 5.0)
    offline = ProfileStage(ProfileConfig.build(defaults() | {"source": "range", "grid_dx": 0.0125, "window_length": 20.0,
                                                         "iri_segment": segment}))
    t = np.arange(0.0, heights.size * dx / speed, 1.0 / rate)
    samples = np.interp(t * speed, np.arange(heights.size) * dx, heights)
    offline_iri = []
    for i, h in enumerate(samples):
        exact = 1000.0 + t[i]
        stamp = int(exact) + int((exact % 1) * 1e9) * 1e-9  # as the node reads the header back
        if i % 20 == 0:
            odom_pub.publish(odom(speed, exact))
            offline.on_odom(speed, stamp, stamp)
        msg = Range(min_range=0.05, max_range=2.0, range=float(0.5 - h))
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(exact), int((exact % 1) * 1e9)
        range_pub.publish(msg)
        offline_iri += [f for name, f in offline.on_range(stamp, float(np.float32(0.5 - h)), 0.05, 2.0, stamp) if name == "iri"]
        if i % 40 == 0:
            graph.drain(80)
    assert graph.spin_until(lambda: probe.received["roughness/iri"], 5.0)
    live = [frames.decode(m, "iri") for m in probe.received["roughness/iri"]]
    assert len(live) == len(offline_iri) == 1
    # The node runs the replay's code; a best-effort reading lost in this fast in-process drive may
    # move the last digits (bit-for-bit equality over DDS: test_bags_live).
    assert live[0].values["iri"] == pytest.approx(offline_iri[0].values["iri"], rel=1e-3)
    assert live[0].values["start"] == 0.0 and live[0].values["end"] == pytest.approx(segment)
    assert 5.0 < live[0].values["iri"] < 40.0  # class D: IRI in the tens of m/km
    graph.spin_until(lambda: any(kv.key == "iri_m_per_km" for s in status(probe, "profile_publisher") for kv in s.values), 3.0)
    values = {kv.key: kv.value for kv in status(probe, "profile_publisher")[-1].values}
    assert float(values["iri_m_per_km"]) == pytest.approx(live[0].values["iri"], rel=1e-5)
