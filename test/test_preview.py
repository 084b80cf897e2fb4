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
from roughtrac_ros.model.preview import LidarExtrinsics, Pose, TrackMap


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
    with pytest.raises(FrameError, match=r"^point cloud names field z more than once: which one is the return is unknown$"):
        decode_xyz(Cloud(good.fields + (("z", 0, FLOAT32, 1),), 1, 4, good.point_step, good.row_step, False, good.data))


@settings(max_examples=60, deadline=None)
@given(st.binary(min_size=12 * 16, max_size=12 * 16), st.booleans(), st.sampled_from([FLOAT32, FLOAT64]))
def test_any_bytes_decode_without_a_numpy_warning_into_their_finite_values(data, big, kind):
    """Any bit pattern, either byte order (a wrong is_bigendian swaps every float, and a swapped
    NaN can be signalling): no RuntimeWarning, and the finite points are struct's reading of them."""
    import struct
    import warnings

    size = 4 if kind == FLOAT32 else 8
    step = 3 * size
    n = len(data) // step
    cloud = Cloud((("x", 0, kind, 1), ("y", size, kind, 1), ("z", 2 * size, kind, 1)), 1, n, step, n * step, big, data)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = decode_xyz(cloud)
    fmt = (">" if big else "<") + ("fff" if kind == FLOAT32 else "ddd")
    want = [p for p in (struct.unpack_from(fmt, data, k * step) for k in range(n)) if all(math.isfinite(c) for c in p)]
    assert got.without_return == n - len(want)
    assert np.array_equal(got.xyz, np.array(want, dtype=float).reshape(-1, 3))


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
    mount = LidarExtrinsics((1.2, 0.1, 1.6), (0.05, 0.3, -0.1))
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
    mount = LidarExtrinsics((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    s = np.concatenate([np.linspace(0.5, 10.0, 2000), np.linspace(13.0, 20.0, 1000)])  # no returns from 10 to 13 m
    xyz = np.column_stack([s, np.zeros_like(s), np.full_like(s, -1.0)])
    wide = np.array([[5.0, 2.0, -1.0]])
    placed = track.place(np.vstack([xyz, wide]), mount, Pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 0.0), (1.0, 60.0))
    assert placed.out_of_range == int(np.count_nonzero(np.hypot(s, 1.0) < 1.0)) and placed.outside_band == 1
    heights, empty, longest = track.profile(2.0, 20.0, 1.0)
    assert heights is None and longest == pytest.approx(3.0, abs=0.1)  # occluded: no preview


def test_the_range_gate_counts_and_excludes_returns_outside_it():
    """Returns nearer than points_min_range (the vehicle itself) and farther than points_max_range
    are counted and reach no bin, whatever their height; those inside are kept."""
    track = TrackMap(0.05, 0.0, 0.25)
    mount = LidarExtrinsics((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    inside = np.column_stack([np.linspace(3.0, 30.0, 900), np.zeros(900), np.full(900, -1.0)])  # 3.2..30 m away
    near = np.column_stack([np.linspace(0.2, 1.2, 50), np.zeros(50), np.full(50, 0.5)])  # 0.54..1.3 m: under 1.5 m
    far = np.column_stack([np.linspace(41.0, 60.0, 70), np.zeros(70), np.full(70, 5.0)])  # beyond 40 m
    gate = (1.5, 40.0)
    placed = track.place(np.vstack([near, inside, far]), mount, Pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 0.0), gate)
    assert np.all(np.linalg.norm(near, axis=1) < gate[0]) and np.all(np.linalg.norm(far, axis=1) > gate[1])
    assert placed.out_of_range == 120 and placed.kept == 900 and placed.outside_band == 0
    assert int(track.counts.sum()) == 900
    heights, empty, _ = track.profile(3.0, 30.0, 0.2)
    assert heights is not None and np.allclose(heights, 0.0)  # every kept return is the road at z 0; none at 1.5 m or 6 m


def _swapped_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """A wrong order, Rx(roll) Ry(pitch) Rz(yaw): the mistake the mount's test must catch."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("XYZ", [roll, pitch, yaw]).as_matrix()


def _mount_error(mount_rotation: tuple[float, float, float]) -> float:
    """The largest distance [m] between where TrackMap puts a lidar's returns and where an
    independent rotation (scipy's, extrinsic x then y then z as REP 103's fixed roll, pitch, yaw)
    says they are: known road points seen through the mount, placed back by the code."""
    from scipy.spatial.transform import Rotation

    mount = LidarExtrinsics((1.0, 0.2, 1.8), mount_rotation)
    r = Rotation.from_euler("xyz", mount_rotation)  # extrinsic: roll about x, then pitch about y, then yaw about z
    s = np.linspace(4.0, 20.0, 400)
    road = np.column_stack([s, 0.05 * np.sin(s), 0.02 * np.sin(2.0 * s)])  # base frame, on the track
    sensor = r.inv().apply(road - np.array(mount.translation))
    track = TrackMap(0.05, 0.0, 0.25)
    placed = track.place(sensor, mount, Pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 0.0), (0.5, 100.0))
    if placed.kept < 350:
        return math.inf
    heights, _, _ = track.profile(4.5, 19.5, 1.0)
    if heights is None:
        return math.inf
    centres = 4.5 + (np.arange(heights.size) + 0.5) * 0.05
    return float(np.max(np.abs(heights - 0.02 * np.sin(2.0 * centres))))


def test_the_lidar_mount_rotation_is_rep103_roll_pitch_yaw_by_an_independent_reference(monkeypatch):
    """rpy_matrix against hand-worked rotations of known points and scipy's Rotation; the mount's
    placement against scipy's; and a swapped order (Rx Ry Rz) fails that same check."""
    from scipy.spatial.transform import Rotation

    from roughtrac_ros.model import preview

    half = math.pi / 2
    # Hand-worked: roll 90° takes y to z; pitch 90° takes z to x; yaw 90° takes x to y.
    assert rpy_matrix(half, 0.0, 0.0) @ np.array([0.0, 1.0, 0.0]) == pytest.approx([0.0, 0.0, 1.0], abs=1e-15)
    assert rpy_matrix(0.0, half, 0.0) @ np.array([0.0, 0.0, 1.0]) == pytest.approx([1.0, 0.0, 0.0], abs=1e-15)
    assert rpy_matrix(0.0, 0.0, half) @ np.array([1.0, 0.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0], abs=1e-15)
    # Roll first, then yaw (fixed axes): y goes to z under the roll, and the yaw leaves z where it is;
    # yaw first would take y to −x, and the roll would leave it there.
    assert rpy_matrix(half, 0.0, half) @ np.array([0.0, 1.0, 0.0]) == pytest.approx([0.0, 0.0, 1.0], abs=1e-15)
    for angles in [(0.05, 0.3, -0.1), (-0.4, 0.2, 1.1), (1.0, -0.7, 2.5)]:
        assert np.allclose(rpy_matrix(*angles), Rotation.from_euler("xyz", angles).as_matrix(), atol=1e-14)
    mounts = [(0.0, 0.15, 0.0), (0.05, 0.3, -0.1), (-0.04, 0.25, 0.08)]
    assert max(_mount_error(m) for m in mounts) < 2e-3  # the bins' 5 cm of road slope, no more
    monkeypatch.setattr(preview, "rpy_matrix", _swapped_rpy)
    assert max(_mount_error(m) for m in mounts) > 1e-2  # the wrong order misplaces the returns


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
MOUNTED = {"points_x": Lidar().position[0], "points_y": Lidar().position[1], "points_z": Lidar().position[2]}


def test_the_synthetic_lidar_sees_the_scene():
    """Its returns lie on the scene (within its range noise), rings below the horizon only."""
    lidar = Lidar()
    scene = make_scene("C", 200.0, 3)
    pts = scan(scene, lidar, (20.0, 0.0), np.random.default_rng(1)).astype(float)
    ok = np.isfinite(pts).all(axis=1)
    assert 10_000 < np.count_nonzero(ok) < pts.shape[0] == len(lidar.rings) * lidar.azimuths
    world = pts[ok] + np.array([20.0 + lidar.position[0], lidar.position[1], lidar.position[2]])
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


def _hostile(case: str, cloud: Cloud, rng: np.random.Generator) -> Cloud:
    """The sample's cloud as a broken driver sends it."""
    from dataclasses import replace

    if case == "is_bigendian false":
        return replace(cloud, is_bigendian=not cloud.is_bigendian)
    if case == "z twice":
        return replace(cloud, fields=cloud.fields + (("z", cloud.fields[0][1], FLOAT32, 1),))
    floats = np.frombuffer(bytes(cloud.data), dtype="<f4").copy().reshape(cloud.height * cloud.width, -1)
    low = rng.random(floats.shape[0]) < 0.01  # 1 % of the returns 50 m low (multipath through a puddle)
    floats[low, 2] -= 50.0
    return replace(cloud, data=floats.tobytes())


HOSTILE = ("is_bigendian false", "z twice", "returns 50 m low")


def _rms(frame) -> float:
    psd = frame.column("psd_y1")
    return float(np.sqrt(np.sum(0.5 * (psd[1:] + psd[:-1]) * np.diff(frame.rows))))


@needs("rosbags")
@pytest.mark.parametrize("case", HOSTILE)
def test_a_broken_lidar_reaches_no_preview(case):
    """The replay's chain over the sample bag with each cloud broken: no roughness/preview_psd over
    the 1 m RMS of any road is published (today's 2.4–3.9 m frames), and each refusal is counted;
    a cloud naming z twice is refused whole, as one bad message."""
    from roughtrac_ros.bag.io import INPUT_TYPES, BagReader
    from roughtrac_ros.bag.replay import Chain

    rng = np.random.default_rng(5)
    chain = Chain(defaults() | MOUNTED)
    previews = []
    with BagReader(BAGS / LIDAR_RUN.name, {t: INPUT_TYPES[t] for t in Chain.TOPICS}) as bag:
        for topic, _, time_ns, msg in bag.decoded():
            if topic == "points":
                msg.cloud = _hostile(case, msg.cloud, rng)
            previews += [f for t, f in chain.feed(topic, msg, time_ns * 1e-9) if t == "roughness/preview_psd"]
    assert all(_rms(f) <= 1.0 for f in previews), [round(_rms(f), 2) for f in previews]
    values = chain.preview.stage.values()
    if case == "z twice":
        assert chain.rejected["points"] == 80 and values["clouds"] == 0
    else:
        assert values["previews_implausible"] >= 3 and values["previews"] == len(previews)


@needs("rosbags")
def test_the_live_node_ignores_the_lidar_when_told_and_publishes_no_broken_preview():
    """Two preview_estimators over DDS fed the sample bag: one with use_points:=false receives no
    cloud and publishes no preview (it previewed all 7 before); one fed the clouds with a false
    is_bigendian publishes no frame over 1 m RMS, and says so in /diagnostics (WARN)."""
    ros_helpers = pytest.importorskip("ros_helpers")
    from nav_msgs.msg import Odometry
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import PointCloud2
    from std_msgs.msg import Float64MultiArray

    from roughtrac_ros.bag.io import BagReader
    from roughtrac_ros.graph import frames
    from roughtrac_ros.nodes.common import FRAME_QOS, WARN
    from roughtrac_ros.nodes.preview_estimator import PreviewEstimator

    graph = ros_helpers.Graph()
    try:
        nodes = {}
        for ns, use in (("off", False), ("broken", True)):
            params = [Parameter(k, value=v) for k, v in (MOUNTED | {"use_points": use}).items()]
            nodes[ns] = PreviewEstimator(context=graph.context, parameter_overrides=params, namespace=ns)
            graph.nodes.append(nodes[ns])
            graph.executor.add_node(nodes[ns])
        probe = ros_helpers.Probe(graph.context)
        graph.nodes.append(probe)
        graph.executor.add_node(probe)
        pubs = {}
        for ns in nodes:
            probe.listen(Float64MultiArray, f"/{ns}/roughness/preview_psd", FRAME_QOS)
            pubs[ns] = {"points": probe.publisher(PointCloud2, f"/{ns}/points", 50), "odom": probe.publisher(Odometry, f"/{ns}/odom", 50)}
        assert graph.spin_until(lambda: pubs["broken"]["points"].get_subscription_count() > 0
                                and all(p["odom"].get_subscription_count() > 0 for p in pubs.values()), 5.0)
        graph.spin_for(0.3)
        assert pubs["off"]["points"].get_subscription_count() == 0  # not even subscribed
        with BagReader(BAGS / LIDAR_RUN.name, {"points": None, "odom": None}) as bag:
            for con, _, raw in bag.raw():
                key = con.topic.lstrip("/")
                for ns in nodes:
                    msg = deserialize_message(bytes(raw), PointCloud2 if key == "points" else Odometry)
                    if key == "points" and ns == "broken":
                        msg.is_bigendian = not msg.is_bigendian
                    pubs[ns][key].publish(msg)
                graph.drain(8)
        graph.spin_until(lambda: nodes["broken"].stage.stage.clouds == 80, 10.0)  # best effort: a loaded machine may drop some
        graph.spin_for(0.5)
        broken = [frames.decode(m, "profile_psd") for m in probe.received["/broken/roughness/preview_psd"]]
        assert all(_rms(f) <= 1.0 for f in broken), [round(_rms(f), 2) for f in broken]
        level, message, values = nodes["broken"].diagnostic_values()
        assert values["previews_implausible"] >= 1 and level == WARN and "no road" in message
        assert probe.received["/off/roughness/preview_psd"] == [] and nodes["off"].stage.stage.clouds == 0
        level, message, values = nodes["off"].diagnostic_values()
        assert message == "use_points is false: the lidar is ignored" and values["use_points"] is False
        nodes["off"].set_parameters([Parameter("use_points", value=True)])  # at run time: the lidar is taken again
        assert graph.spin_until(lambda: pubs["off"]["points"].get_subscription_count() > 0, 5.0)
    finally:
        graph.close()
