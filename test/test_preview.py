"""The lidar's preview of the road ahead (graph/points.py, model/preview.py, graph/preview.py):
the cloud decoder against the arrays it was made of, the placement against a known road, and a
synthetic lidar's previews against the wheel's later drive-over."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from roughtrac_ros.graph.config import defaults
from roughtrac_ros.graph.errors import FrameError
from roughtrac_ros.graph.points import FLOAT32, FLOAT64, Cloud, decode_xyz
from roughtrac_ros.graph.preview import PreviewConfig, PreviewStage
from roughtrac_ros.model.geometry import rpy_matrix
from roughtrac_ros.model.preview import Mount, Pose, TrackMap


def _pack(xyz: np.ndarray, rows: int, kinds: tuple[int, int, int], order: str, pad: int, row_pad: int,
          shuffle: bool) -> Cloud:
    """A cloud of ``xyz`` laid out as a driver might: x, y, z of the given kinds (and an intensity
    between them), ``pad`` bytes at each point's end, ``row_pad`` at each row's."""
    names = ["x", "y", "z", "intensity"]
    kinds_all = list(kinds) + [FLOAT32]
    order_of = [3, 0, 1, 2] if shuffle else [0, 1, 2, 3]  # the byte order of the fields in a point
    offsets, pos = {}, 0
    for i in order_of:
        size = 4 if kinds_all[i] == FLOAT32 else 8
        pos += -pos % size
        offsets[names[i]] = pos
        pos += size
    step = pos + pad
    width = xyz.shape[0] // rows
    row_step = step * width + row_pad
    buf = bytearray(rows * row_step)
    for k in range(xyz.shape[0]):
        r, c = divmod(k, width)
        base = r * row_step + c * step
        for i, name in enumerate(names):
            kind = kinds_all[i]
            value = xyz[k, i] if i < 3 else 7.0
            dt = np.dtype(f"{order}f{4 if kind == FLOAT32 else 8}")
            buf[base + offsets[name]: base + offsets[name] + dt.itemsize] = np.array(value, dtype=dt).tobytes()
    fields = tuple((n, offsets[n], kinds_all[i], 1) for i, n in enumerate(names))
    return Cloud(fields, rows, width, step, row_step, order == ">", bytes(buf))


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 4), st.integers(1, 12), st.tuples(*[st.sampled_from([FLOAT32, FLOAT64])] * 3),
       st.sampled_from(["<", ">"]), st.integers(0, 9), st.integers(0, 13), st.booleans(), st.integers(0, 2**31 - 1))
def test_the_decoder_reads_any_layout_of_x_y_z(rows, width, kinds, order, pad, row_pad, shuffle, seed):
    rng = np.random.default_rng(seed)
    xyz = rng.normal(0.0, 20.0, (rows * width, 3)).astype(np.float32).astype(np.float64)
    holes = rng.random(xyz.shape[0]) < 0.2
    xyz[holes, rng.integers(0, 3)] = np.nan  # no return, as an ordered cloud marks it
    got = decode_xyz(_pack(xyz, rows, kinds, order, pad, row_pad, shuffle))
    assert got.without_return == int(holes.sum())
    assert np.array_equal(got.xyz, xyz[~holes])


def test_a_cloud_the_decoder_cannot_read_is_one_clear_error():
    xyz = np.zeros((4, 3))
    good = _pack(xyz, 1, (FLOAT32, FLOAT32, FLOAT32), "<", 0, 0, False)
    with pytest.raises(FrameError, match="no z field"):
        decode_xyz(Cloud(good.fields[:2], 1, 4, good.point_step, good.row_step, False, good.data))
    with pytest.raises(FrameError, match="datatype 2"):
        decode_xyz(Cloud((("x", 0, 2, 1),) + good.fields[1:], 1, 4, good.point_step, good.row_step, False, good.data))
    with pytest.raises(FrameError, match="does not hold 1 rows of 4 points"):
        decode_xyz(Cloud(good.fields, 1, 4, good.point_step, good.row_step, False, good.data[:-1]))


def test_returns_land_on_the_track_at_their_road_distance_whatever_the_pose_and_mount():
    """A road known in the odometry frame, seen from a vehicle heading 30° and pitched, by a lidar
    mounted pitched down and rolled: each bin's height is the road's at that distance."""
    def road(s):
        return 0.05 * np.sin(2 * np.pi * s / 3.0) + 0.01 * s
    heading, odometer = math.radians(30.0), 40.0
    p = np.array([100.0, -20.0, 0.3])
    h, left = np.array([math.cos(heading), math.sin(heading), 0.0]), np.array([-math.sin(heading), math.cos(heading), 0.0])
    s = np.linspace(2.0, 20.0, 5000)
    world = p + s[:, None] * h + 0.1 * np.sin(s)[:, None] * left  # within the track's band
    world[:, 2] = road(odometer + s)
    pose_r = rpy_matrix(0.0, 0.02, heading)  # a vehicle pitched 0.02 rad nose down, heading 30°
    q = _quaternion(pose_r)
    mount = Mount((1.2, 0.1, 1.6), (0.05, 0.3, -0.1))
    base = (world - p) @ pose_r  # R^T (P − p)
    sensor = (base - np.array(mount.translation)) @ mount.matrix
    track = TrackMap(0.05, 0.0, 0.25)
    placed = track.place(sensor, mount, Pose(tuple(p), q, odometer), (0.5, 100.0))
    assert placed.kept == 5000 and placed.outside_band == 0
    heights, empty, _ = track.profile(odometer + 3.0, odometer + 19.0, 0.2)
    centres = odometer + 3.0 + (np.arange(heights.size) + 0.5) * 0.05
    # Pitch moves a return along the path (its forward distance is in the pitched base's x): the
    # road's slope over that shift is all that is left.
    assert empty == 0 and np.max(np.abs(heights - road(centres))) < 3e-3


def _quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(r).as_quat()
    return float(x), float(y), float(z), float(w)


def test_range_gating_the_band_and_a_hole_are_counted():
    track = TrackMap(0.05, 0.0, 0.25)
    mount = Mount((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    s = np.concatenate([np.linspace(0.5, 10.0, 2000), np.linspace(13.0, 20.0, 1000)])  # no returns from 10 to 13 m
    xyz = np.column_stack([s, np.zeros_like(s), np.full_like(s, -1.0)])
    wide = np.array([[5.0, 2.0, -1.0]])
    placed = track.place(np.vstack([xyz, wide]), mount, Pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 0.0), (1.0, 60.0))
    assert placed.out_of_range == int(np.count_nonzero(np.hypot(s, 1.0) < 1.0)) and placed.outside_band == 1
    heights, empty, longest = track.profile(2.0, 20.0, 1.0)
    assert heights is None and longest == pytest.approx(3.0, abs=0.1)  # occluded: no preview


def test_a_cloud_without_odometry_is_counted_and_said():
    lines: list[str] = []
    stage = PreviewStage(PreviewConfig.build(defaults()), lines.append)
    cloud = _pack(np.array([[5.0, 0.0, -1.0]] * 4), 1, (FLOAT32,) * 3, "<", 0, 0, False)
    assert stage.on_points(10.0, cloud) == []
    assert stage.values()["clouds_without_pose"] == 1 and "no odometry" in lines[0]


def test_the_preview_parameters_are_checked_as_a_set():
    from roughtrac_ros.graph.config import check_set
    from roughtrac_ros.model.errors import RoughtracError

    with pytest.raises(RoughtracError, match="preview_near .* must be below preview_far"):
        check_set(defaults() | {"preview_near": 30.0})
    with pytest.raises(RoughtracError, match="fewer than 64"):
        PreviewConfig.build(defaults() | {"preview_dx": 0.5})


# ------------------------------------------------------------------------------- the synthetic lidar
from roughtrac_ros.bag.lidar_samples import LIDAR_RUN, Lidar, LidarRun, make_scene, scan, write_lidar_run
from roughtrac_ros.bag.replay import replay_offline

from needs import needs  # the tests that read or write bags need rosbags

BAGS = Path(__file__).resolve().parents[1] / "bags"
MOUNTED = {"points_x": Lidar().mount[0], "points_y": Lidar().mount[1], "points_z": Lidar().mount[2]}


def test_the_synthetic_lidar_sees_the_scene():
    """Its returns lie on the scene (within its range noise), rings below the horizon only."""
    lidar = Lidar()
    scene = make_scene("C", 200.0, 3)
    pts = scan(scene, lidar, (20.0, 0.0), np.random.default_rng(1)).astype(float)
    ok = np.isfinite(pts).all(axis=1)
    assert 10_000 < np.count_nonzero(ok) < pts.shape[0] == len(lidar.rings) * lidar.azimuths
    world = pts[ok] + np.array([20.0 + lidar.mount[0], lidar.mount[1], lidar.mount[2]])
    near = np.hypot(pts[ok, 0], pts[ok, 1]) < 30.0
    off = world[near, 2] - scene.at(world[near, 0], world[near, 1])
    assert np.percentile(np.abs(off), 95) < 3 * lidar.noise


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """A 30 s drive at 5 m/s over class C with a sine patch, replayed: every preview checked."""
    run = LidarRun("lidar_drive", "C", 5.0, 30.0, seed=7)
    bag = write_lidar_run(run, tmp_path_factory.mktemp("lidar"))
    return replay_offline(bag, None, defaults() | MOUNTED, progress=False)


@needs("rosbags")
def test_the_preview_equals_the_drive_over_within_its_tolerances(drive):
    """Each preview against the ranger's window of the same stretch when the wheel got there:
    |Δη_n| ≤ 0.025 each and ≤ 0.008 on average, the same class in 4 of 5, Gd(n0) within ×1.6 at
    the median. The preview resolves only the waves its returns' spacing allows (≈ 4 c/m here);
    its fit carries the rest, so a road that is no power law above that reads differently."""
    p = drive.summary()["preview"]
    assert p["previews_occluded"] == 0 and p["clouds_without_pose"] == 0 and p["previews_checked"] >= 20
    errors = np.array([c.error for c in drive.checks])
    assert np.max(np.abs(errors)) <= 0.025 and np.mean(np.abs(errors)) <= 0.008
    assert p["class_agreement"] >= 0.8 and 1 / 1.6 <= p["gd_ratio_median"] <= 1.6
    # The sine patch (60-100 m, 8 mm at 1.5 m) costs traction, and the preview sees it coming.
    patch = [c for c in drive.checks if 75.0 <= c.distance <= 105.0]
    plain = [c for c in drive.checks if c.distance <= 65.0 or c.distance >= 125.0]
    for side in ("preview_eta_n", "actual_eta_n"):
        assert np.mean([getattr(c, side) for c in patch]) < np.mean([getattr(c, side) for c in plain]) - 0.003


@needs("rosbags")
def test_the_sample_bag_carries_a_lidar_at_its_real_size_and_rate():
    from roughtrac_ros.bag.io import BagReader

    with BagReader(BAGS / LIDAR_RUN.name) as bag:
        con = next(c for c in bag.connections.values() if c.topic == "/points")
        assert con.msgtype == "sensor_msgs/msg/PointCloud2" and con.msgcount == 80  # 10 Hz over 8 s
        _, _, raw = next(m for m in bag.raw() if m[0].topic == "/points")
    from roughtrac_ros.bag.cdr import read_point_cloud

    cloud = read_point_cloud(bytes(raw)).cloud
    assert cloud.height * cloud.width == 32 * 1024  # ≈ 30 000 points a cloud
    r = replay_offline(BAGS / LIDAR_RUN.name, None, defaults() | MOUNTED, progress=False)
    p = r.summary()["preview"]
    assert p["clouds"] == 80 and p["previews_checked"] >= 2 and p["eta_n_error_max"] <= 0.025


def test_the_node_previews_what_the_offline_replay_previews():
    """preview_estimator in-process over DDS, fed the sample bag's clouds and odometry: its
    roughness/preview_psd frames are the replay's, bit for bit; a traction/state of the stretch
    it previewed is checked in /diagnostics."""
    ros_helpers = pytest.importorskip("ros_helpers")
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import PointCloud2
    from std_msgs.msg import Float64MultiArray

    from roughtrac_ros.bag.io import BagReader
    from roughtrac_ros.bag.replay import Chain
    from roughtrac_ros.graph import frames
    from roughtrac_ros.nodes.codec import encode
    from roughtrac_ros.nodes.common import FRAME_QOS
    from roughtrac_ros.nodes.preview_estimator import PreviewEstimator

    chain = Chain(defaults() | MOUNTED)
    want, actual = [], []
    graph = ros_helpers.Graph()
    try:
        node = graph.add(PreviewEstimator, **MOUNTED)
        probe = ros_helpers.Probe(graph.context)
        graph.nodes.append(probe)
        graph.executor.add_node(probe)
        probe.listen(Float64MultiArray, "roughness/preview_psd", FRAME_QOS)
        pubs = {"points": probe.publisher(PointCloud2, "points", 50), "odom": probe.publisher(Odometry, "odom", 50)}
        state_pub = probe.publisher(Float64MultiArray, "traction/state", FRAME_QOS)
        assert graph.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values())
                                and state_pub.get_subscription_count() > 0, 5.0)
        with BagReader(BAGS / LIDAR_RUN.name, {t: None for t in Chain.TOPICS}) as bag:
            for con, time_ns, raw in bag.raw():
                key = con.topic.lstrip("/")
                for t, frame in chain.feed(key, bag.deserialize(raw, con.msgtype), time_ns * 1e-9):
                    if t == "roughness/preview_psd":
                        want.append(frame)
                    elif t == "traction/state":
                        actual.append(frame)
                if key in pubs:
                    pubs[key].publish(deserialize_message(bytes(raw), PointCloud2 if key == "points" else Odometry))
                    graph.drain(4)
        assert graph.spin_until(lambda: len(probe.received["roughness/preview_psd"]) >= len(want), 10.0)
        got = [frames.decode(m, "profile_psd") for m in probe.received["roughness/preview_psd"]]
        from dataclasses import astuple

        assert len(want) == 7 and len(got) == 7
        assert all(np.array_equal(astuple(g.header), astuple(w.header), equal_nan=True) for g, w in zip(got, want))
        assert all(np.array_equal(g.axis, w.axis) and np.array_equal(g.values["psd_y1"], w.values["psd_y1"])
                   for g, w in zip(got, want))
        for frame in actual:
            state_pub.publish(encode(frame))
        graph.spin_until(lambda: node.stage.stage.checks, 5.0)
        level, message, values = node.diagnostic_values()
        assert values["previews_checked"] >= 1 and "checked" in message
    finally:
        graph.close()


@needs("rosbags")
def test_the_report_and_the_replay_line_show_the_preview_against_the_drive_over(tmp_path, capsys):
    from roughtrac_ros.cli import main

    args = ["-p", "points_x:=1.0", "-p", "points_z:=1.8"]
    assert main(["replay", str(BAGS / LIDAR_RUN.name), "--no-output", "--no-progress", *args]) == 0
    assert "lidar preview: 80 clouds, 7 stretches previewed, 0 occluded; 2 driven over" in capsys.readouterr().out
    out = tmp_path / "r.html"
    assert main(["report", str(BAGS / LIDAR_RUN.name), "-o", str(out), *args]) == 0
    page = out.read_text()
    assert 'data-plot="preview"' in page and "7 previews, 2 driven over" in page
