"""Damaged bags never replay "successfully": each of these exited 0 before (issue 13), and each
is now one line and exit 2, or an error from the reader naming the fault."""

from __future__ import annotations

import functools
import shutil
import sqlite3
import zlib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

pytest.importorskip("rosbags")

from roughtrac_ros.bag.io import BagError, BagReader
from roughtrac_ros.bag.mcap import McapFile
from roughtrac_ros.bag.replay import replay_offline
from roughtrac_ros.cli import main
from roughtrac_ros.graph.config import defaults

BAGS = Path(__file__).resolve().parents[1] / "bags"
SQLITE = "flat_34kPa_3mps"
MCAP = "rough1_310kPa_3mps"


def copy(tmp_path: Path, name: str) -> Path:
    return Path(shutil.copytree(BAGS / name, tmp_path / name))


def sqlite_edited(tmp_path: Path, statement: str) -> Path:
    """A copy of the sqlite3 sample with one SQL statement run on its storage."""
    bag = copy(tmp_path, SQLITE)
    db = sqlite3.connect(next(bag.glob("*.db3")))
    db.execute(statement)
    db.commit()
    db.close()
    return bag


def ranges_deleted(tmp_path: Path) -> Path:
    return sqlite_edited(tmp_path, "DELETE FROM messages WHERE topic_id = (SELECT id FROM topics WHERE name = '/range')")


def type_changed_in_storage(tmp_path: Path) -> Path:
    return sqlite_edited(tmp_path, "UPDATE topics SET type = 'std_msgs/msg/Float32' WHERE name = '/range'")


def all_duplicated(tmp_path: Path) -> Path:
    bag = sqlite_edited(tmp_path, "INSERT INTO messages (topic_id, timestamp, data) SELECT topic_id, timestamp, data FROM messages")
    meta = bag / "metadata.yaml"  # even with metadata.yaml's counts doubled to match
    text = meta.read_text()
    for count in sorted({int(c) for c in __import__("re").findall(r"message_count: (\d+)", text)}, reverse=True):
        text = text.replace(f"message_count: {count}\n", f"message_count: {2 * count}\n")
    meta.write_text(text)
    return bag


def file_listed_twice(tmp_path: Path) -> Path:
    bag = copy(tmp_path, MCAP)
    meta = bag / "metadata.yaml"
    name = next(bag.glob("*.mcap")).name
    meta.write_text(meta.read_text().replace(f"relative_file_paths:\n  - {name}\n", f"relative_file_paths:\n  - {name}\n  - {name}\n"))
    assert meta.read_text().count(f"- {name}") == 2
    return bag


def bit_flipped(tmp_path: Path) -> Path:
    bag = copy(tmp_path, MCAP)
    f = next(bag.glob("*.mcap"))
    with McapFile(f) as mcap:
        middle = mcap.chunk_offsets[len(mcap.chunk_offsets) // 2][1]
    data = bytearray(f.read_bytes())
    data[middle + 200] ^= 0x10  # one bit inside a chunk's compressed records
    f.write_bytes(bytes(data))
    return bag


def _sealed_again(f: Path, data: bytearray, data_crc: bool) -> None:
    """Write ``data`` to ``f`` with its data-section CRC recomputed (or zeroed), so that only the
    finer checks (a chunk's CRC, the summary's) stand between a damaged byte and a replay."""
    import struct

    footer_at = len(data) - 8 - 9 - 20
    summary_start = struct.unpack_from("<Q", data, footer_at + 9)[0]
    data_end = summary_start - 9 - 4
    struct.pack_into("<I", data, data_end + 9, zlib.crc32(bytes(data[:data_end])) if data_crc else 0)
    f.write_bytes(bytes(data))


def chunk_flipped_behind_a_valid_data_crc(tmp_path: Path) -> Path:
    """One bit of a chunk's compressed records flipped, the file's data CRC then made to agree:
    the chunk's own CRC (of its uncompressed records) or its decompression must catch it."""
    bag = copy(tmp_path, MCAP)
    f = next(bag.glob("*.mcap"))
    with McapFile(f) as mcap:
        middle = mcap.chunk_offsets[len(mcap.chunk_offsets) // 2][1]
    data = bytearray(f.read_bytes())
    data[middle + 9 + 8 + 8 + 8 + 4 + 4 + 4 + 8 + 300] ^= 0x01
    _sealed_again(f, data, data_crc=False)
    return bag


def summary_flipped(tmp_path: Path) -> Path:
    """One bit of a channel's topic name in the summary: only the footer's summary CRC covers it."""
    bag = copy(tmp_path, MCAP)
    f = next(bag.glob("*.mcap"))
    data = bytearray(f.read_bytes())
    at = data.rindex(b"/range")
    data[at + 1] ^= 0x20  # '/range' → '/Range'
    f.write_bytes(bytes(data))
    return bag


def log_time_jumps_back(tmp_path: Path) -> Path:
    # The hostile tester's case: 4 windows instead of 19, exit 0.
    return sqlite_edited(tmp_path, "UPDATE messages SET timestamp = timestamp - 10000000000 WHERE id > 8000")


def log_time_negative(tmp_path: Path) -> Path:
    return sqlite_edited(tmp_path, "UPDATE messages SET timestamp = -timestamp WHERE id = 3000")


def log_time_as_text(tmp_path: Path) -> Path:
    return sqlite_edited(tmp_path, "UPDATE messages SET timestamp = 'soon' WHERE id = 3000")


def log_time_bit_flipped(tmp_path: Path) -> Path:
    return sqlite_edited(tmp_path, f"UPDATE messages SET timestamp = timestamp + {1 << 40} WHERE id = 3000")  # a bit that was 0


def last_log_time_bit_flipped(tmp_path: Path) -> Path:
    """The newest message of a topic moved later: its order holds, the span of metadata.yaml does not."""
    return sqlite_edited(tmp_path, f"UPDATE messages SET timestamp = timestamp + {1 << 40} WHERE id = (SELECT max(id) FROM messages)")


def header_stamp_flipped(tmp_path: Path) -> Path:
    """A bit of one range message's header stamp (sec), which sqlite3 cannot checksum."""
    bag = copy(tmp_path, SQLITE)
    db = sqlite3.connect(next(bag.glob("*.db3")))
    row_id, data = db.execute("SELECT id, data FROM messages WHERE topic_id = (SELECT id FROM topics WHERE name = '/range') "
                              "LIMIT 1 OFFSET 500").fetchone()
    raw = bytearray(data)
    raw[4] ^= 0x04  # stamp.sec + 4 s
    db.execute("UPDATE messages SET data = ? WHERE id = ?", (bytes(raw), row_id))
    db.commit()
    db.close()
    return bag


def cdr_length_damaged(tmp_path: Path) -> Path:
    """A range message with 12 bytes past its last field (a damaged length, to a reader)."""
    bag = copy(tmp_path, SQLITE)
    db = sqlite3.connect(next(bag.glob("*.db3")))
    row_id, data = db.execute("SELECT id, data FROM messages WHERE topic_id = (SELECT id FROM topics WHERE name = '/range') "
                              "LIMIT 1 OFFSET 10").fetchone()
    db.execute("UPDATE messages SET data = ? WHERE id = ?", (bytes(data) + bytes(12), row_id))
    db.commit()
    db.close()
    return bag


def db3_truncated(tmp_path: Path) -> Path:
    bag = copy(tmp_path, SQLITE)
    f = next(bag.glob("*.db3"))
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    return bag


def db3_malformed(tmp_path: Path) -> Path:
    bag = copy(tmp_path, SQLITE)
    f = next(bag.glob("*.db3"))
    f.write_bytes(b"SQLite format 3\x00" + bytes(range(256)) * 64)
    return bag


def db3_missing(tmp_path: Path) -> Path:
    bag = copy(tmp_path, SQLITE)
    next(bag.glob("*.db3")).unlink()
    return bag


DAMAGE = {
    "range messages deleted from the storage": (ranges_deleted, "read 0 range messages where the bag records"),
    "the range type changed in the storage": (type_changed_in_storage, "its storage says std_msgs/msg/Float32"),
    "every message duplicated": (all_duplicated, "appears twice (same topic, time and bytes)"),
    "a file listed twice in metadata.yaml": (file_listed_twice, "lists"),
    "one bit flipped in an MCAP chunk": (bit_flipped, "data section CRC mismatch"),
    "a chunk damaged behind a valid data CRC": (chunk_flipped_behind_a_valid_data_crc, "chunk at byte"),
    "a bit flipped in the MCAP summary": (summary_flipped, "summary CRC mismatch"),
    "sqlite3 log time jumps 10 s back": (log_time_jumps_back, "9.98 s before the message written before it"),
    "sqlite3 log time negative": (log_time_negative, "negative log time"),
    "sqlite3 log time stored as text": (log_time_as_text, "stored as text"),
    "sqlite3 log time bit 40 flipped": (log_time_bit_flipped, "the clock did not go back, the log time is damaged"),
    "sqlite3 newest log time bit 40 flipped": (last_log_time_bit_flipped, "outside the span"),
    "a header stamp bit flipped": (header_stamp_flipped, "a stamp or log time is damaged"),
    "a CDR message longer than its fields": (cdr_length_damaged, "a length in it is damaged"),
    "a truncated .db3": (db3_truncated, "cannot be read (truncated or corrupt?)"),
    "a malformed .db3": (db3_malformed, "cannot be read (truncated or corrupt?)"),
    "a missing .db3": (db3_missing, "its storage file flat_34kPa_3mps.db3 is missing"),
}


@pytest.mark.parametrize("case", list(DAMAGE))
def test_damaged_bags_are_one_line_and_exit_2(tmp_path, capsys, case):
    make, words = DAMAGE[case]
    bag = make(tmp_path)
    code = main(["replay", str(bag), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("roughtrac: error:") and words in err, err
    assert not (tmp_path / "out").exists() and not list(tmp_path.glob(".out.*"))  # nothing half-written


def test_a_replay_without_a_window_is_an_error(tmp_path):
    bag = sqlite_edited(tmp_path, "DELETE FROM messages WHERE topic_id = (SELECT id FROM topics WHERE name = '/range') AND "
                                  "timestamp > (SELECT MIN(timestamp) + 2000000000 FROM messages)")  # 2 s of ranger: 6 m, no 20 m window
    meta = bag / "metadata.yaml"
    kept = sqlite3.connect(next(bag.glob("*.db3"))).execute(
        "SELECT count(*) FROM messages WHERE topic_id = (SELECT id FROM topics WHERE name = '/range')").fetchone()[0]
    text = meta.read_text()
    meta.write_text(text.replace("message_count: 9500\n    topic_metadata:\n      name: /range",
                                 f"message_count: {kept}\n    topic_metadata:\n      name: /range"))
    with pytest.raises(BagError, match="no profile window completed"):
        replay_offline(bag, None, defaults())


def test_every_bag_we_write_carries_crcs_and_the_samples_do(tmp_path):
    out = replay_offline(BAGS / MCAP, tmp_path / "out", defaults()).output
    for path in [next(out.glob("*.mcap")), next((BAGS / MCAP).glob("*.mcap"))]:
        with McapFile(path) as mcap:
            assert mcap.data_crc != 0
            for chunk in mcap.chunks():
                raw = mcap.buf[chunk.offset + 9 + 24:chunk.offset + 9 + 28]
                assert int.from_bytes(raw, "little") == zlib.crc32(chunk.records) != 0


def test_the_counts_of_a_clean_bag_agree(tmp_path):
    with BagReader(BAGS / SQLITE) as bag:
        read = sum(1 for _ in bag.raw())
        assert read == bag.message_count > 0


def test_a_storage_that_cannot_prove_its_integrity_says_so(tmp_path, capsys):
    """sqlite3 has no checksums and rosbags leaves an MCAP's CRCs 0: both replays warn, in the
    summary (and so in batch rows) and on the console; our sealed MCAP samples do not."""
    with BagReader(BAGS / SQLITE) as bag:
        assert "has no checksums" in bag.unproven
    with BagReader(BAGS / MCAP) as bag:
        assert bag.unproven == ""
    from rosbags.rosbag2 import Writer

    bag = copy(tmp_path, MCAP)
    f = next(bag.glob("*.mcap"))
    _sealed_again(f, bytearray(f.read_bytes()), data_crc=False)  # as rosbags leaves it: no data CRC
    with BagReader(bag) as reader:
        assert "no CRC of its data section" in reader.unproven
    assert Writer  # the writer whose zeros this mimics
    result = replay_offline(BAGS / SQLITE, None, defaults())
    assert "has no checksums" in result.summary()["integrity_warning"]
    assert main(["replay", str(BAGS / SQLITE), "--no-output"]) == 0
    assert "warning: bag integrity cannot be proven: sqlite3 file" in capsys.readouterr().err
    assert replay_offline(BAGS / MCAP, None, defaults()).summary()["integrity_warning"] == ""


# sqlite3 has no checksums: a log time changed by less than a topic's period keeps every order
# and stays inside the claimed span, so nothing can tell it from the original. Such a change
# moves the replay's numbers by at most this much (measured: 6e-7 over 150 random changes).
UNDETECTABLE_ETA_N = 1e-5


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(row=st.integers(min_value=1, max_value=13300), bit=st.integers(min_value=0, max_value=62), sign=st.sampled_from([-1, 1]))
def test_damaged_sqlite3_log_time_is_refused_or_changes_nothing_that_matters(tmp_path, row, bit, sign):
    """One message's log time moved by ±2^bit ns: the replay is an error naming the damage, or
    it gives the clean bag's windows and measured updates with η_n within UNDETECTABLE_ETA_N;
    never exit 0 with other numbers."""
    import tempfile

    folder = Path(tempfile.mkdtemp(dir=tmp_path))
    bag = Path(shutil.copytree(BAGS / SQLITE, folder / SQLITE))
    db = sqlite3.connect(next(bag.glob("*.db3")))
    db.execute(f"UPDATE messages SET timestamp = timestamp + ({sign * (1 << bit)}) WHERE id = ?", (row,))
    db.commit()
    db.close()
    try:
        result = replay_offline(bag, None, defaults())
    except BagError as exc:
        assert "damaged" in str(exc), exc
        return
    clean = _clean()
    assert len(result.estimates) == len(clean.estimates) and len(result.measured) == len(clean.measured)
    assert max(abs(a.eta_n - b.eta_n) for a, b in zip(result.estimates, clean.estimates)) <= UNDETECTABLE_ETA_N
    assert [f.field("iso_class") for f in (e.state for e in result.estimates)] == [e.state.field("iso_class") for e in clean.estimates]


@functools.lru_cache(maxsize=1)
def _clean() -> Any:
    return replay_offline(BAGS / SQLITE, None, defaults())


# ---------------------------------------------------------------- what rosbag2 writes is no damage
# rosbag2 logs the receive time, or under use_sim_time the node's clock, and orders nothing it
# writes: equal log times on a topic (a coarse or simulated clock) and rows written out of
# log-time order are its bags, played in (log time, write order) by its readers and by ours.


def rewritten(tmp_path: Path, storage: str, log_time: Any = lambda t: t, order: Any = None, name: str = "bag") -> Path:
    """The sqlite3 sample written again by rosbags' Writer into ``storage``, each log time mapped by
    ``log_time`` and the rows written in ``order`` (indices of the sample's log-time order)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from roughtrac_ros.bag.io import typestore

    with BagReader(BAGS / SQLITE, {}) as reader:
        rows = [(con.topic, con.msgtype, t, bytes(data)) for con, t, data in reader.raw()]
    writer = Writer(tmp_path / name, version=9, storage_plugin=getattr(StoragePlugin, storage.upper()))
    writer.open()
    connections: dict[str, Any] = {}
    for i in (range(len(rows)) if order is None else order):
        topic, msgtype, t, data = rows[i]
        if topic not in connections:
            connections[topic] = writer.add_connection(topic, msgtype, typestore=typestore())
        writer.write(connections[topic], log_time(t), data)
    writer.close()
    return tmp_path / name


def outcome(result: Any) -> dict[str, Any]:
    """What a replay found, without the clocks it was timed by and the storage's own warning."""
    kept = ("windows", "messages", "measured_updates", "iri_segments", "classes", "validity", "rejected",
            "out_of_range_readings", "range_readings_lost", "profiler")
    summary = result.summary()
    return {k: summary[k] for k in kept} | {"eta_n": [e.eta_n for e in result.estimates],
                                            "measured": [m.field("eta_n") for m in result.measured]}


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_bag_logged_by_a_100_hz_clock_replays_as_the_same_bag_with_distinct_times(tmp_path, storage):
    """The ranger's 250 Hz under a 100 Hz clock: two or three readings share each log time (the
    sqlite3 one was refused as damaged); the replay is that of the bag with distinct times."""
    coarse = rewritten(tmp_path, storage, log_time=lambda t: t // 10_000_000 * 10_000_000, name="coarse")
    with BagReader(coarse) as reader:
        times = [t for con, t, _ in reader.raw() if con.topic == "/range"]
    assert len(times) == 9500 and len(set(times)) == 3800 and times == sorted(times)  # 38 s of 10 ms ticks
    distinct = replay_offline(rewritten(tmp_path, storage, name="distinct"), None, defaults())
    assert outcome(distinct) == outcome(_clean())
    assert outcome(replay_offline(coarse, None, defaults())) == outcome(distinct)
    assert main(["replay", str(coarse), "--no-output"]) == 0


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(storage=st.sampled_from(["sqlite3", "mcap"]), seed=st.integers(0, 2**32 - 1))
@example(storage="mcap", seed=429109)  # a tick split over two chunks whose start times are out of file order
def test_rows_written_out_of_log_time_order_replay_in_log_time_order(tmp_path, storage, seed):
    """rosbag2's writer takes rows in any order (its API, a clock set back): with their stamps
    going back with them they are no damage, and replay as the bag written in order (the rows of
    one log time keep their order, which is the order they play in)."""
    import itertools
    import random
    import tempfile

    with BagReader(BAGS / SQLITE, {}) as reader:
        times = [t for _, t, _ in reader.raw()]
    ticks = [list(i for i, _ in group) for _, group in itertools.groupby(enumerate(times), key=lambda it: it[1])]
    random.Random(seed).shuffle(ticks)
    shuffled = rewritten(Path(tempfile.mkdtemp(dir=tmp_path)), storage, order=[i for tick in ticks for i in tick])
    assert outcome(replay_offline(shuffled, None, defaults())) == outcome(_clean())


def test_a_log_time_alone_moved_back_is_still_damage(tmp_path):
    """The line the order check draws: a range reading's log time set 6 ms back (past its two
    predecessors) while its header stamp stays is refused; the same with its stamp set back
    with it (a clock set back) is not."""
    import struct

    def moved_back(folder: Path, stamp_too: bool) -> Path:
        bag = copy(folder, SQLITE)
        db = sqlite3.connect(next(bag.glob("*.db3")))
        row_id, data = db.execute("SELECT id, data FROM messages WHERE topic_id = (SELECT id FROM topics WHERE name = '/range') "
                                  "LIMIT 1 OFFSET 500").fetchone()
        raw = bytearray(data)
        if stamp_too:  # the header's stamp (sec, nanosec after the 4-byte CDR header) set back with it
            sec, nanosec = struct.unpack_from("<iI", raw, 4)
            struct.pack_into("<iI", raw, 4, *divmod(sec * 1_000_000_000 + nanosec - 6_000_000, 1_000_000_000))
        db.execute("UPDATE messages SET timestamp = timestamp - 6000000, data = ? WHERE id = ?", (bytes(raw), row_id))
        db.commit()
        db.close()
        return bag

    with pytest.raises(BagError, match=r"is logged at 1700000001994000000 ns, 0.002 s before the message written before it "
                                       r"on that topic, though its header stamp is \+0.004000 s from that one's: the clock did not go back"):
        BagReader(moved_back(tmp_path / "alone", stamp_too=False))
    with BagReader(moved_back(tmp_path / "with_stamp", stamp_too=True)) as reader:
        stamps = [m.msg.stamp for m in reader.messages() if m.topic == "range"]
    assert len(stamps) == 9500 and stamps == sorted(stamps) and 1700000001.994 in [round(s, 3) for s in stamps]


# ---------------------------------------------------------------- the sensor an error blames
BODY = "body_classC_5mps"  # a ranger on a sprung body, with the body's imu


def imu_glitched(tmp_path: Path, accel_z: float) -> Path:
    """The body sample with every imu reading's vertical acceleration set to ``accel_z``."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from roughtrac_ros.bag.io import typestore

    store = typestore()
    writer = Writer(tmp_path / "imu_glitched", version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connections: dict[str, Any] = {}
    with BagReader(BAGS / BODY, {}) as reader:
        for con, t, data in reader.raw():
            if con.topic not in connections:
                connections[con.topic] = writer.add_connection(con.topic, con.msgtype, typestore=store)
            if con.topic.endswith("imu"):
                msg = store.deserialize_cdr(bytes(data), con.msgtype)
                msg.linear_acceleration.z = accel_z
                data = store.serialize_cdr(msg, con.msgtype)
            writer.write(connections[con.topic], t, bytes(data))
    writer.close()
    return tmp_path / "imu_glitched"


def test_windows_lost_to_the_imus_readings_name_the_imu_not_the_ranger(tmp_path, capsys):
    """The ranger's 7500 readings were fine; every imu sample read 1e100 m/s², so each is saturated
    and restarts the inertial profile (none is integrated), and no window completes. The error
    said the range readings did not cover a window."""
    bag = imu_glitched(tmp_path, 1e100)
    assert main(["replay", str(bag), "--no-output"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "range readings" not in err and "no traction estimate" in err, err
    assert "no profile window completed on the imu" in err and "samples were saturated" in err, err
    assert "check the imu topic" in err and "use_imu false" in err, err


def test_the_no_window_reason_names_the_sensor_at_fault():
    """The reason alone, for each sensor it can blame (so that it holds whatever the imu's own checks refuse)."""
    from collections import Counter

    from roughtrac_ros.bag.replay import _why_no_window

    inertial = [{"readings_inertial": 900, "readings_settling": 100, "imu_saturated": 12}]
    fixed = [{"readings_inertial": 0, "readings_settling": 0}]
    imu = _why_no_window(Counter({"profile_psd": 3, "imu": 2}), inertial, 20.0, "its range readings")
    assert imu.startswith("3 profile windows completed") and "1000 readings on the imu" in imu and "12 samples saturated, 2 dropped" in imu
    ranger = _why_no_window(Counter({"profile_psd": 3}), fixed, 20.0, "its range readings")
    assert "imu" not in ranger and "the ranger's heights are no road's" in ranger
    broken = _why_no_window(Counter(), [{"readings_inertial": 0, "readings_settling": 40, "imu_saturated": 7}], 20.0,
                            "its range readings")
    assert "range readings" not in broken and "7 of its samples were saturated" in broken
    short = _why_no_window(Counter(), fixed, 20.0, "its range readings")
    assert short.startswith("its range readings do not cover one window_length (20 m)")
    assert "front_left" in _why_no_window(Counter({"front_left/response_psd": 4}), inertial, 20.0, "its rangers' readings")
