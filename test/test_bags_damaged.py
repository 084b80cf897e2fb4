"""Damaged bags never replay "successfully": each of these exited 0 before (issue 13), and each
is now one line and exit 2, or an error from the reader naming the fault."""

from __future__ import annotations

import shutil
import sqlite3
import zlib
from pathlib import Path

import pytest

pytest.importorskip("rosbags")

from roughtrac_ros.bag.io import BagError, BagReader  # noqa: E402
from roughtrac_ros.bag.mcap import McapFile  # noqa: E402
from roughtrac_ros.bag.replay import replay_offline  # noqa: E402
from roughtrac_ros.cli import main  # noqa: E402
from roughtrac_ros.parameters import defaults  # noqa: E402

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


DAMAGE = {
    "range messages deleted from the storage": (ranges_deleted, "read 0 range messages where the bag records"),
    "the range type changed in the storage": (type_changed_in_storage, "its storage says std_msgs/msg/Float32"),
    "every message duplicated": (all_duplicated, "appears twice"),
    "a file listed twice in metadata.yaml": (file_listed_twice, "lists"),
    "one bit flipped in an MCAP chunk": (bit_flipped, "corrupt"),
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
