"""Bags: sample runs, offline replay against the model, output bags, bad bags, CDR fast path."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from roughtrac_ros.bag import cdr
from roughtrac_ros.bag.io import INPUT_TYPES, BagReader, BagWriter, build, typestore
from roughtrac_ros.bag.mcap import McapFile
from roughtrac_ros.bag.replay import replay_offline
from roughtrac_ros.bag.samples import RUNS, SURFACES, write_run
from roughtrac_ros.cli import main
from roughtrac_ros.graph import frames
from roughtrac_ros.graph.chain import WheelChain
from roughtrac_ros.graph.config import defaults
from roughtrac_ros.model import OperatingPoint, predict

from needs import needs

BAGS = Path(__file__).resolve().parents[1] / "bags"
# Scatter of 20 m windows (stated in bags/README.md): the mean of a run within 0.012 of
# `roughtrac predict` at its operating point, every window within 0.05.
MEAN_TOL, WINDOW_TOL = 0.012, 0.05


def leaves(value: object, path: str = "") -> list[tuple[str, object]]:
    """Every field of a decoded message as (dotted path, value): numbers, strings and arrays."""
    if hasattr(value, "__dataclass_fields__"):
        return [leaf for name in value.__dataclass_fields__ for leaf in leaves(getattr(value, name), f"{path}.{name}")]
    if isinstance(value, (list, tuple)):
        return [leaf for i, v in enumerate(value) for leaf in leaves(v, f"{path}[{i}]")]
    return [(path, value)]


def decoded(bag: Path) -> list[tuple[str, int, list[tuple[str, object]]]]:
    """A bag as (topic, log time, fields) in log-time order, every message fully decoded."""
    with BagReader(bag, {}) as reader:
        return [(m.topic, m.time_ns, leaves(m.msg)) for m in reader.messages(fast=False)]


def _same_bytes(a: Path, b: Path) -> bool:
    files = sorted(p.name for p in a.iterdir())
    return files == sorted(p.name for p in b.iterdir()) and all((a / f).read_bytes() == (b / f).read_bytes() for f in files)


# Floating-point results may differ in the last bit between machines (numpy's vector paths in
# the profile generators), so regenerated doubles agree to this relative tolerance, not bytes.
REGEN_RTOL = 1e-12


@needs("rosbags")
@pytest.mark.parametrize("name", ["rough1_34kPa_3mps", "flat_34kPa_3mps"])  # one MCAP, one sqlite3
def test_samples_regenerate_from_their_seeds(tmp_path, name):
    run = next(r for r in RUNS if r.name == name)
    bag = write_run(run, tmp_path)
    if _same_bytes(bag, BAGS / name):
        return  # the same bytes are the same values (the machine that made the samples, say)
    assert agree(decoded(bag), decoded(BAGS / name))


def agree(made: list, kept: list) -> bool:
    """Topics and log times equal, every other field equal, doubles within REGEN_RTOL."""
    assert [(t, ns) for t, ns, _ in made] == [(t, ns) for t, ns, _ in kept]  # topics and log times exactly
    for (topic, ns, ours), (_, _, theirs) in zip(made, kept):
        assert [p for p, _ in ours] == [p for p, _ in theirs], (topic, ns)
        for (path, a), (_, b) in zip(ours, theirs):
            if isinstance(a, np.ndarray) or isinstance(a, float):
                a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
                assert a.shape == b.shape, (topic, ns, path)
                assert np.allclose(a, b, rtol=REGEN_RTOL, atol=0.0), (topic, ns, path, a, b)
            else:
                assert a == b, (topic, ns, path)
    return True


@needs("rosbags")
def test_regenerated_values_agree_to_the_last_bits_and_no_further(tmp_path):
    """The comparison a machine with other floating-point results takes: a speed (a double) 1e-14
    off, a last bit, agrees; one 1e-9 off does not, nor does a message at another log time."""
    def bag(name: str, scale: float, shift: int = 0) -> Path:
        store = typestore()
        with BagWriter(tmp_path / name) as writer:
            for i in range(20):
                msg = build(store, INPUT_TYPES["odom"])
                msg.twist.twist.linear.x = (3.0 + 0.01 * i) * (scale if i == 7 else 1.0)
                writer.write("/odom", INPUT_TYPES["odom"], 1_000_000 * i + (shift if i == 3 else 0), msg)
        return tmp_path / name

    ref = decoded(bag("ref", 1.0))
    assert agree(decoded(bag("bit", 1.0 + 1e-14)), ref)
    with pytest.raises(AssertionError):
        agree(decoded(bag("far", 1.0 + 1e-9)), ref)
    with pytest.raises(AssertionError):
        agree(decoded(bag("late", 1.0, shift=1)), ref)


@pytest.fixture(scope="module")
def replays(sample_replay):
    return {run.name: sample_replay(run.name) for run in RUNS}


def test_samples_are_small_documented_and_in_both_storages():
    total = sum(f.stat().st_size for f in BAGS.rglob("*") if f.is_file())
    lidar = sum(f.stat().st_size for f in (BAGS / "lidar_classC_5mps").rglob("*") if f.is_file())
    assert total - lidar < 14 * 2**20
    assert lidar < 20 * 2**20  # 80 clouds of 32 768 points: a real lidar's size and rate, 8 s of it
    readme = (BAGS / "README.md").read_text()
    for run in RUNS:
        assert (BAGS / run.name / "metadata.yaml").exists() and run.name in readme
    assert {run.storage for run in RUNS} == {"mcap", "sqlite3"}
    assert {run.surface for run in RUNS} >= {"flat", "rough1", "rough2", "sine", "classE"}
    assert len({seg.pressure for run in RUNS for seg in run.segments}) >= 2


def test_sample_bags_hold_the_vehicle_topics():
    with BagReader(BAGS / "rough2_310kPa_3mps") as bag:
        # a rig's bag: its ranger hangs at a fixed height, so it has no imu, and no lidar
        assert {c.topic: c.msgtype for c in bag.connections.values()} == {f"/{t}": m for t, m in INPUT_TYPES.items()
                                                                           if t not in ("imu", "points")}
        assert 37.0 < bag.duration_s <= 38.0


@needs("rosbags")
def test_the_bags_readme_table_is_what_the_replays_give(replays):
    """Every row of bags/README.md's table: messages, η_n mean and range, class and verdicts."""
    rows = {}
    for line in (BAGS / "README.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if line.startswith("| `") and len(cells) == 10:
            rows[cells[0].strip("`")] = cells
    assert set(rows) == {run.name for run in RUNS}
    for run in RUNS:
        r, cells = replays[run.name], rows[run.name]
        eta = np.array([e.eta_n for e in r.estimates])
        summary = r.summary()
        counts = summary["validity"]
        assert int(cells[6]) == r.messages
        assert cells[7] == f"{eta.mean():.4f} ({eta.min():.4f}..{eta.max():.4f}), class {summary['road_class']}"
        assert cells[8] == f"{counts['ok']}/{counts['caution']}/{counts['invalid']}"
        want = " → ".join(f"{predict(SURFACES[run.surface], OperatingPoint(seg.pressure, seg.speed, seg.slip)).eta_n:.4f}"
                          for seg in run.segments)
        assert cells[9] == want


@needs("rosbags")
@pytest.mark.parametrize("run", [r for r in RUNS if len(r.segments) == 1], ids=lambda r: r.name)
def test_replay_matches_predict_within_the_stated_scatter(replays, run):
    seg = run.segments[0]
    ref = predict(SURFACES[run.surface], OperatingPoint(seg.pressure, seg.speed, seg.slip)).eta_n
    eta = np.array([e.eta_n for e in replays[run.name].estimates])
    assert eta.size >= 4
    assert abs(eta.mean() - ref) <= MEAN_TOL
    assert np.all(np.abs(eta - ref) <= WINDOW_TOL)
    for e in replays[run.name].estimates:  # the operating point came from the bag's vehicle topics
        assert e.state.values["speed"] == pytest.approx(seg.speed, rel=0.03)
        assert e.state.values["inflation_pressure"] == pytest.approx(seg.pressure, abs=1500.0)  # 5σ of the gauge
        assert e.state.values["slip"] == pytest.approx(seg.slip, abs=0.02)


@needs("rosbags")
def test_mid_run_change_shows_within_one_window(replays):
    run = next(r for r in RUNS if r.name == "change_classD")
    first, second = run.segments
    t_change = 1.7e9 + first.duration
    est = replays[run.name].estimates
    after = [e for e in est if e.time > t_change]
    before = [e for e in est if e.time <= t_change]
    assert before and after
    new_op = predict(SURFACES[run.surface], OperatingPoint(second.pressure, second.speed, second.slip)).eta_n
    old_op = predict(SURFACES[run.surface], OperatingPoint(first.pressure, first.speed, first.slip)).eta_n
    assert abs(np.mean([e.eta_n for e in before]) - old_op) <= MEAN_TOL
    nxt = after[0]  # the first window completed after the change already works at the new point
    assert nxt.state.values["speed"] == pytest.approx(second.speed, rel=0.03)
    assert nxt.state.values["inflation_pressure"] == pytest.approx(second.pressure, abs=1500.0)
    window_time = defaults()["window_length"] / second.speed
    settled = [e for e in after if e.time > t_change + window_time]
    assert settled and all(abs(e.eta_n - new_op) <= WINDOW_TOL for e in settled)


@needs("rosbags")
def test_output_bag_holds_frames_stamped_with_input_time(tmp_path):
    out = tmp_path / "out"
    result = replay_offline(BAGS / "sine_34kPa_3mps", out, defaults())
    assert result.output == out and not list(tmp_path.glob(".*partial*"))
    with BagReader(out, expected={}) as bag:
        assert {c.topic for c in bag.connections.values()} == {
            "/roughness/profile_psd", "/roughness/enveloped_psd", "/roughness/response_psd", "/traction/state",
            "/traction/eta_n", "/traction/measured_state", "/traction/measured_dbp_psd", "/traction/measured_eta_n",
            "/traction/advice", "/roughness/iri"}
        assert next(out.glob("*.mcap"))  # MCAP, for Foxglove and PlotJuggler
        states = [(m.time_ns, m.msg) for m in bag.messages() if m.topic == "traction/state"]
        etas = [m.msg.data for m in bag.messages() if m.topic == "traction/eta_n"]
    assert len(states) == len(result.estimates) == len(etas)
    for (time_ns, msg), est, eta in zip(states, result.estimates, etas):
        decoded = frames.decode(msg, "traction_state")
        assert time_ns == est.time_ns
        assert decoded.values["eta_n"] == est.eta_n == eta


@needs("rosbags")
def test_a_crash_leaves_no_half_bag(tmp_path, monkeypatch):
    def boom(self, *a, **k):
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(WheelChain, "_downstream", boom)
    with pytest.raises(RuntimeError):
        replay_offline(BAGS / "flat_310kPa_3mps", tmp_path / "out", defaults())
    assert list(tmp_path.iterdir()) == []


@needs("rosbags")
def test_cli_replay_summary(tmp_path, capsys):
    code = main(["replay", str(BAGS / "rough2_34kPa_3mps"), "-o", str(tmp_path / "r"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["road_class"] == "E" and out["windows"] == 19
    assert (tmp_path / "r" / "metadata.yaml").exists()
    code = main(["replay", str(BAGS / "rough2_34kPa_3mps"), "-o", str(tmp_path / "r")])
    assert code == 2 and "exists" in capsys.readouterr().err  # never clobbers without --overwrite


@needs("rosbags")
def test_replay_takes_parameters_like_the_nodes(capsys):
    main(["replay", str(BAGS / "rough2_34kPa_3mps"), "--no-output", "--json", "-p", "envelope:=none"])
    none = json.loads(capsys.readouterr().out)["eta_n_mean"]
    main(["replay", str(BAGS / "rough2_34kPa_3mps"), "--no-output", "--json"])
    rect = json.loads(capsys.readouterr().out)["eta_n_mean"]
    assert none < rect  # without the tyre's enveloping the road looks rougher


# ------------------------------------------------------------------------------- bad bags
def _bag_with(tmp_path: Path, name: str, topics: dict[str, str], count: int = 3) -> Path:
    store = typestore()
    with BagWriter(tmp_path / name) as w:
        for topic, msgtype in topics.items():
            w.connection(topic, msgtype)
            for i in range(count):
                w.write(topic, msgtype, 10**9 + i, build(store, msgtype))
    return tmp_path / name


def _text_file(tmp_path: Path) -> Path:
    path = tmp_path / "x.bag"
    path.write_text("hello")
    return path


def _plain_dir(tmp_path: Path) -> Path:
    (tmp_path / "d").mkdir()
    return tmp_path / "d"


def _truncated(tmp_path: Path) -> Path:
    bag = tmp_path / "trunc"
    shutil.copytree(BAGS / "rough1_310kPa_3mps", bag)
    f = next(bag.glob("*.mcap"))
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    return bag


def _corrupt(tmp_path: Path) -> Path:
    bag = tmp_path / "corrupt"
    shutil.copytree(BAGS / "rough1_310kPa_3mps", bag)
    f = next(bag.glob("*.mcap"))
    data = bytearray(f.read_bytes())
    data[2000:60000] = b"\xff" * 58000  # overwrite records and their lengths
    f.write_bytes(bytes(data))
    return bag


BAD = {
    "missing": (lambda tmp: tmp / "nope", "does not exist"),
    "unknown storage": (_text_file, "unknown storage"),
    "no metadata": (_plain_dir, "without metadata.yaml"),
    "truncated": (_truncated, "truncated or corrupt"),
    "corrupt": (_corrupt, "data section CRC mismatch"),
    "wrong type": (lambda tmp: _bag_with(tmp, "wt", {"range": "std_msgs/msg/String"}), "has type std_msgs/msg/String"),
    "absent topic": (lambda tmp: _bag_with(tmp, "at", {"odom": "nav_msgs/msg/Odometry"}), "has no range topic"),
    "empty": (lambda tmp: _bag_with(tmp, "em", {"range": "sensor_msgs/msg/Range"}, count=0), "empty"),
}


@needs("rosbags")
@pytest.mark.parametrize("case", list(BAD))
def test_bad_bags_one_line_and_exit_2(tmp_path, capsys, case):
    make, words = BAD[case]
    path = make(tmp_path)
    code = main(["replay", str(path), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("roughtrac: error:") and words in err
    assert not (tmp_path / "out").exists() and not list(tmp_path.glob(".out.partial"))


# ------------------------------------------------------------------------------- CDR fast path
@needs("rosbags")
def test_fast_readers_agree_with_rosbags_on_the_samples():
    checked = set()
    for name in ("change_classD", "body_classC_10mps", "lidar_classC_5mps"):
        with BagReader(BAGS / name) as bag:
            for con, _, raw in bag.raw():
                if con.msgtype not in cdr.READERS:
                    continue
                topic = con.topic.lstrip("/")
                fast, full = cdr.READERS[con.msgtype](raw), cdr.flat(topic, bag.deserialize(raw, con.msgtype))
                for slot in cdr.Reading.__slots__:
                    assert getattr(fast, slot, None) == getattr(full, slot, None), (topic, slot)
                checked.add(topic)
    assert checked == {"range", "odom", "joint_states", "tyre_pressure", "drawbar", "imu", "points"}


from hypothesis import given
from hypothesis import strategies as st

names = st.text(alphabet="abcdefgh_/", min_size=0, max_size=13)


@needs("rosbags")
@given(names, names, st.lists(st.tuples(names, st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), max_size=4),
       st.floats(0.0, 10.0, width=32), st.floats(-50.0, 50.0))
def test_fast_readers_follow_cdr_alignment(frame_id, child, joints, value, vx):
    store = typestore()
    time_t = build(store, "builtin_interfaces/msg/Time", sec=12, nanosec=34)
    header = build(store, "std_msgs/msg/Header", stamp=time_t, frame_id=frame_id)
    rng = build(store, "sensor_msgs/msg/Range", header=header, range=value, min_range=0.01, max_range=20.0)
    got = cdr.read_range(store.serialize_cdr(rng, "sensor_msgs/msg/Range"))
    assert (got.range, got.stamp) == (np.float32(value), 12 + 34e-9)
    odom = build(store, "nav_msgs/msg/Odometry", header=header, child_frame_id=child)
    odom.twist.twist.linear.x = vx
    assert cdr.read_odometry(store.serialize_cdr(odom, "nav_msgs/msg/Odometry")).vx == vx
    js = build(store, "sensor_msgs/msg/JointState", header=header, name=[j[0] for j in joints],
               position=np.zeros(len(joints)), velocity=np.array([j[1] for j in joints]), effort=np.array([j[2] for j in joints]))
    got = cdr.read_joint_state(store.serialize_cdr(js, "sensor_msgs/msg/JointState"))
    assert got.name == [j[0] for j in joints] and got.velocity == [j[1] for j in joints] and got.effort == [j[2] for j in joints]
    imu = build(store, "sensor_msgs/msg/Imu", header=header, orientation_covariance=np.full(9, -1.0 if value > 5 else 0.1))
    imu.orientation.y, imu.orientation.w, imu.linear_acceleration.x, imu.linear_acceleration.z = vx / 100, 1.0, vx, value
    got = cdr.read_imu(store.serialize_cdr(imu, "sensor_msgs/msg/Imu"))
    assert got.force == (vx, 0.0, value) and got.stamp == 12 + 34e-9
    assert got.orientation == (None if value > 5 else (0.0, vx / 100, 0.0, 1.0))


def test_big_endian_data_goes_to_rosbags():
    assert cdr.fast_reader("sensor_msgs/msg/Range", b"\x00\x00\x00\x00") is None
    assert cdr.fast_reader("std_msgs/msg/String", b"\x00\x01\x00\x00") is None


@needs("rosbags")
def test_chunks_that_overlap_in_time_still_read_in_time_order(tmp_path):
    """No writer we know makes them, but MCAP allows chunks whose times overlap: messages come out
    in log-time order across chunks, equal times in the order they were written."""
    def cdr_string(text: str) -> bytes:
        raw = text.encode() + b"\0"
        return b"\x00\x01\x00\x00" + len(raw).to_bytes(4, "little") + raw

    pad = "x" * 600  # ~2400 messages of 600 bytes: rosbags closes a chunk at 1 MiB, so three chunks
    times = [2 * k for k in range(1200)] + [2 * k + 1 for k in range(1200)]  # the second half falls between the first's
    times[1300] = times[1299] = 2 * 700  # and two of them at a time the first half has too
    with BagWriter(tmp_path / "overlap.mcap", "mcap") as writer:
        for k, t in enumerate(times):
            writer.write_raw("/text", "std_msgs/msg/String", 1_000_000 + t, cdr_string(f"{k} {pad}"))
    with McapFile(tmp_path / "overlap.mcap") as mcap:
        spans = [(c.start_time, c.end_time) for c in mcap.chunks()]
    assert len(spans) >= 2 and any(b[0] < a[1] for a, b in zip(spans, spans[1:]))  # they do overlap
    with BagReader(tmp_path / "overlap.mcap", {"text": None}) as reader:
        got = [(t, int(bytes(raw[8:]).split(b" ")[0])) for _, t, raw in reader.raw()]
    assert [t for t, _ in got] == sorted(1_000_000 + t for t in times)
    at_1400 = [k for t, k in got if t == 1_000_000 + 1400]
    assert at_1400 == [700, 1299, 1300]  # equal times: in the order written


@needs("rosbags")
def test_a_held_profile_frame_replays_to_the_same_numbers(replays):
    """input_margin holds each window before the wheel's chain takes it: later, not different
    (this replay once failed with a KeyError, the held frame arriving without its profile)."""
    name = "rough1_34kPa_3mps"
    held = replay_offline(BAGS / name, None, defaults() | {"input_margin": 0.5})
    plain = replays[name].estimates
    assert [e.state.values for e in held.estimates] == [e.state.values for e in plain]
    assert all(h.time > p.time for h, p in zip(held.estimates, plain))  # each came 0.5 s of bag time later
    assert all(h.profile.header.sequence == h.state.header.sequence for h in held.estimates)
