"""Bags in and out: reading rosbag2 bags (MCAP or sqlite3) with every integrity check we can
make, and writing bags that appear only when complete, with checksums.

Reading trusts nothing a bag claims without checking it against the others:

* metadata.yaml's files exist, each once; its topic types agree with the storage's own
  (MCAP channel and schema records, the sqlite3 ``topics`` table);
* every MCAP checksum present (chunk, data section, summary) holds;
* the messages read per topic equal the counts in metadata.yaml and in the MCAP statistics;
* no message is an exact duplicate of another (same topic, log time and bytes);
* log times lie within the span metadata.yaml claims, and a sqlite3 file's are integers and not
  negative (ROS time never is);
* in a sqlite3 file (no checksums), a log time that goes back from the message written before it
  on its topic goes back with its header stamp: a log time alone moved back is damage;
* each message's header stamp advances with its log time (within ``STAMP_SLACK``), so a damaged
  stamp or log time is found even where the storage has no checksum.

Log times need not differ, nor increase in the order messages were written: rosbag2 guarantees
neither. Its recorder logs the receive time, or the node's clock under use_sim_time, so a coarse
or simulated clock gives equal times and a clock set back (a simulation reset, a looped replay's
/clock) gives earlier ones; its writer keeps the bag's span as the min and max of what it wrote,
and both its sqlite3 and MCAP readers play in (log time, write order). So do we, for either storage.

A storage that cannot prove its integrity (sqlite3, an MCAP file without CRCs) is named in
``BagReader.unproven``: its damage may pass every check, and the replay says so.

A bag that fails any of these is an error naming the fault, never a replay of what was left.
"""

from __future__ import annotations

import functools
import heapq
import os
import sqlite3
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..model.errors import RoughtracError
from ..outputs import OutputError, OutputKind, Staged, checked_target

STORAGES = {"mcap": "MCAP", "sqlite3": "SQLITE3"}
INPUT_TYPES = {
    "range": "sensor_msgs/msg/Range",
    "odom": "nav_msgs/msg/Odometry",
    "joint_states": "sensor_msgs/msg/JointState",
    "tyre_pressure": "sensor_msgs/msg/FluidPressure",
    "drawbar": "geometry_msgs/msg/WrenchStamped",
    "imu": "sensor_msgs/msg/Imu",
    "points": "sensor_msgs/msg/PointCloud2",
}


class BagError(RoughtracError):
    """A bag that cannot be used; the message names the bag and the fault."""


@functools.lru_cache(maxsize=1)
def typestore() -> Any:
    """The rosbags typestore of ROS 2 Jazzy's standard messages (built once: it generates code)."""
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise BagError("bags need the rosbags library: pip install 'roughtrac_ros[bags]'") from exc
    return get_typestore(Stores.ROS2_JAZZY)


NUMPY_DTYPES = {"float64": "f8", "float32": "f4", "int8": "i1", "uint8": "u1", "int16": "i2", "uint16": "u2",
                "int32": "i4", "uint32": "u4", "int64": "i8", "uint64": "u8"}


def build(store: Any, msgtype: str, **fields: Any) -> Any:
    """A rosbags message of ``msgtype`` with every field not given at its zero value (rosbags
    classes require all fields; nested messages are built the same way)."""
    from rosbags.interfaces import Nodetype

    _, defs = store.fielddefs[msgtype]
    values = {}
    for name, (kind, detail) in defs:
        if name in fields:
            values[name] = fields[name]
        elif kind == Nodetype.NAME:
            values[name] = build(store, detail)
        elif kind == Nodetype.BASE:
            values[name] = "" if detail[0] == "string" else (False if detail[0] == "bool" else 0)
        else:
            (inner_kind, inner), size = detail
            if inner_kind == Nodetype.BASE and inner[0] in NUMPY_DTYPES:
                import numpy as np

                values[name] = np.zeros(size if kind == Nodetype.ARRAY else 0, dtype=NUMPY_DTYPES[inner[0]])
            else:
                values[name] = [] if kind == Nodetype.SEQUENCE else [build(store, inner) for _ in range(size)]
    return store.types[msgtype](**values)


@dataclass
class Message:
    """One message of a bag: topic, type, log time [ns] and the deserialised message."""

    topic: str
    msgtype: str
    time_ns: int
    msg: Any


@dataclass
class Connection:
    """A topic of a bag: its name as stored, message type and the message count the bag claims."""

    id: int
    topic: str
    msgtype: str
    msgcount: int


def topic_key(name: str) -> str:
    """A topic as roughtrac names it: ros2 bag records '/range', our nodes subscribe 'range'."""
    return name.lstrip("/")


def _why(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _storage_hint(path: Path) -> str:
    if path.is_dir():
        return "rosbag2 directory" if (path / "metadata.yaml").exists() else "a directory without metadata.yaml"
    return {".mcap": "MCAP file", ".db3": "sqlite3 file"}.get(path.suffix, f"unknown storage '{path.suffix or path.name}'")


@dataclass
class _Layout:
    """What a bag claims: its storage files, per-topic types and counts, and its time span."""

    storage: str
    files: list[Path]
    topics: dict[str, tuple[str, int | None]]  # stored topic name → (type, message count or None if unknown)
    compression: str = ""  # '' or 'message' (zstd per message)
    start_ns: int = 0
    end_ns: int = 0
    claimed: int | None = None  # total message count of metadata.yaml
    made_by: str = ""  # custom_data's roughtrac_output: the roughtrac command that wrote the bag, if one did


METADATA_MAX = 4 << 20  # bytes: metadata.yaml of a bag with thousands of topics and files is well under this
OUTPUT_KEY = "roughtrac_output"  # custom_data key: which roughtrac command wrote the bag


def _metadata(bag: Path) -> dict[str, Any]:
    """metadata.yaml's ``rosbag2_bagfile_information``, read with the bounds of model.text_file."""
    from ..model.text_file import parse_yaml, read_text

    meta_path = bag / "metadata.yaml"
    try:
        doc = parse_yaml(read_text(meta_path, "metadata.yaml", METADATA_MAX), "metadata.yaml", meta_path)
    except RoughtracError as exc:
        raise BagError(f"bag {bag}: {exc}") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"bag {bag}: metadata.yaml has no rosbag2_bagfile_information mapping")
    return info


def _metadata_layout(bag: Path) -> _Layout:
    meta = _metadata(bag)
    try:
        storage = str(meta["storage_identifier"])
        names = [str(n) for n in meta["relative_file_paths"]]
        topics: dict[str, tuple[str, int | None]] = {
            str(t["topic_metadata"]["name"]): (str(t["topic_metadata"]["type"]), int(t["message_count"]))
            for t in meta["topics_with_message_count"] or []}
        start = int(meta["starting_time"]["nanoseconds_since_epoch"])
        duration = int(meta["duration"]["nanoseconds"])
        claimed = int(meta["message_count"])
        mode = str(meta.get("compression_mode") or "").lower()
        fmt = str(meta.get("compression_format") or "").lower()
        custom = meta.get("custom_data") or {}
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise BagError(f"bag {bag}: metadata.yaml is incomplete: {_why(exc)}") from None
    if storage not in STORAGES:
        raise BagError(f"bag {bag}: unknown storage {storage!r} in metadata.yaml (expected mcap or sqlite3)")
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise BagError(f"bag {bag}: metadata.yaml lists {', '.join(dupes)} more than once: every message would be read twice")
    if mode not in ("", "none", "message"):
        raise BagError(f"bag {bag}: compression mode {mode!r} is not supported here; decompress the bag first")
    if mode == "message" and fmt != "zstd":
        raise BagError(f"bag {bag}: metadata.yaml says compression mode message with format {fmt or 'none'!r}: "
                       "only zstd per message is supported")
    files = []
    for name in names:
        if Path(name).name != name:
            raise BagError(f"bag {bag}: metadata.yaml names {name!r}, which is not a file of the bag folder")
        if not (bag / name).is_file():
            raise BagError(f"bag {bag}: its storage file {name} is missing")
        files.append(bag / name)
    if not files:
        raise BagError(f"bag {bag} is empty (metadata.yaml lists no storage file)")
    made_by = str(custom.get(OUTPUT_KEY, "")) if isinstance(custom, dict) else ""
    return _Layout(storage, files, topics, "message" if mode == "message" else "", start, start + duration, claimed, made_by)


STAMP_SLACK = 0.5  # s: a header stamp may drift this far from its log time between two messages of a topic


class _Storage:
    """One storage file: its own topic table and its messages in log-time order."""

    counts: dict[str, int] | None = None  # per-topic counts the storage itself records

    @property
    def unproven(self) -> str:
        """What no checksum of the storage covers ('' if every byte is covered)."""
        return ""

    def topic_types(self) -> dict[str, str]:
        raise NotImplementedError

    def messages(self, topics: set[str]) -> Iterator[tuple[int, str, bytes | memoryview]]:
        """(log time [ns], stored topic, data) of ``topics``."""
        raise NotImplementedError

    def close(self) -> None:
        pass


class _Sqlite(_Storage):
    def __init__(self, path: Path, compressed: bool = False) -> None:
        self.path, self._compressed = path, compressed
        try:
            self.db = sqlite3.connect(f"file:{path}?mode=ro&immutable=1", uri=True)
            self._topics = {int(i): (str(n), str(t)) for i, n, t in self.db.execute("SELECT id, name, type FROM topics")}
            self.counts = {self._topics[int(i)][0]: int(c) for i, c in
                           self.db.execute("SELECT topic_id, count(*) FROM messages GROUP BY topic_id") if int(i) in self._topics}
            self._check_log_times()
        except sqlite3.Error as exc:
            raise BagError(f"sqlite3 file {path} cannot be read (truncated or corrupt?): {_why(exc)}") from exc
        except BaseException:
            self.db.close()
            raise

    @property
    def unproven(self) -> str:
        return f"sqlite3 file {self.path.name} has no checksums"

    def _name(self, topic_id: int) -> str:
        return topic_key(self._topics.get(int(topic_id), (f"topic id {topic_id}", ""))[0])

    def _check_log_times(self) -> None:
        """Log times are integers ≥ 0, and one that goes back on its topic goes back with its stamp."""
        db, where = self.db, f"sqlite3 file {self.path}"
        row = db.execute("SELECT id, topic_id, typeof(timestamp) FROM messages WHERE typeof(timestamp) != 'integer' LIMIT 1").fetchone()
        if row is not None:
            raise BagError(f"{where}: message {row[0]} ({self._name(row[1])}) has its log time stored as {row[2]}, "
                           "not an integer of nanoseconds: the file is damaged")
        row = db.execute("SELECT id, topic_id, timestamp FROM messages WHERE timestamp < 0 LIMIT 1").fetchone()
        if row is not None:
            raise BagError(f"{where}: message {row[0]} ({self._name(row[1])}) has a negative log time ({row[2]} ns): the file is damaged")
        # Rows whose log time is earlier than the row written before them on their topic: legal where
        # the clock was set back (the header stamps went back too), rare, so only these are decoded.
        steps = db.execute("SELECT id, topic_id, timestamp, previous_id, previous FROM (SELECT id, topic_id, timestamp, "
                           "LAG(id) OVER w AS previous_id, LAG(timestamp) OVER w AS previous FROM messages "
                           "WINDOW w AS (PARTITION BY topic_id ORDER BY id)) WHERE timestamp < previous").fetchall()
        for row_id, topic_id, stamp_ns, previous_id, previous_ns in steps:
            msgtype = self._topics.get(int(topic_id), ("", ""))[1]
            now, before = (self._header_stamp(msgtype, i) for i in (row_id, previous_id))
            if now is not None and before is not None and now >= before:
                raise BagError(f"{where}: message {row_id} ({self._name(topic_id)}) is logged at {stamp_ns} ns, "
                               f"{(previous_ns - stamp_ns) * 1e-9:.9g} s before the message written before it on that topic, "
                               f"though its header stamp is {now - before:+.6f} s from that one's: the clock did not go back, "
                               "the log time is damaged")

    def _header_stamp(self, msgtype: str, row_id: int) -> float | None:
        """Header stamp [s] of message ``row_id``, None if it has none or does not decode (the
        replay then names that fault itself)."""
        from .cdr import fast_reader

        data = self.db.execute("SELECT data FROM messages WHERE id = ?", (row_id,)).fetchone()[0]
        try:
            raw = _zstd_decompress(data) if self._compressed else bytes(data)
            reader = fast_reader(msgtype, raw)
            stamp = _header_stamp(reader(raw) if reader is not None else typestore().deserialize_cdr(raw, msgtype))
        except Exception:
            return None
        return stamp or None

    def topic_types(self) -> dict[str, str]:
        return dict(self._topics.values())

    def messages(self, topics: set[str]) -> Iterator[tuple[int, str, bytes | memoryview]]:
        ids = [i for i, (name, _) in self._topics.items() if name in topics]
        if not ids:
            return
        query = f"SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({','.join('?' * len(ids))}) ORDER BY timestamp, id"
        try:
            for topic_id, stamp, data in self.db.execute(query, ids):
                if type(stamp) is not int or topic_id not in self._topics or not isinstance(data, bytes):
                    # The checks at opening passed, so the file's pages read differently now: damaged.
                    raise BagError(f"sqlite3 file {self.path} is corrupt: a message row reads as topic {topic_id!r}, "
                                   f"log time {type(stamp).__name__}, data {type(data).__name__}")
                yield stamp, self._topics[topic_id][0], data
        except sqlite3.Error as exc:
            raise BagError(f"sqlite3 file {self.path} is corrupt: {_why(exc)}") from exc

    def close(self) -> None:
        self.db.close()


class _Mcap(_Storage):
    def __init__(self, path: Path) -> None:
        from .mcap import McapError, McapFile

        self.path = path
        try:
            self.file = McapFile(path)
        except (McapError, OSError) as exc:
            raise BagError(f"MCAP file {path} cannot be read (truncated or corrupt?): {exc}") from exc
        stats = self.file.channel_counts
        if stats is not None:
            self.counts = {}
            for cid, n in stats.items():
                channel = self.file.channels.get(cid)
                if channel is not None:
                    self.counts[channel.topic] = self.counts.get(channel.topic, 0) + n

    def topic_types(self) -> dict[str, str]:
        return self.file.topic_types()

    def messages(self, topics: set[str]) -> Iterator[tuple[int, str, bytes | memoryview]]:
        from .mcap import McapError

        try:
            self.file.verify_data_crc()
            # Chunks come in order of their first message, so a message held back is final once a
            # chunk starting after it begins: memory holds about one chunk, and overlapping chunks
            # (which no writer we know makes) still come out in time order. Equal log times play
            # in write order, which is the chunk's place in the file, not its place in time: a
            # writer given rows out of time order writes a later chunk that starts earlier.
            held: list[tuple[int, tuple[int, int], str, bytes | memoryview]] = []  # sorted by (time, write order)
            names: dict[int, str] = {}
            for chunk in self.file.chunks():
                i = 0
                while i < len(held) and held[i][0] < chunk.start_time:
                    t, _, topic, data = held[i]
                    yield t, topic, data
                    i += 1
                batch: list[tuple[int, tuple[int, int], str, bytes | memoryview]] = []
                for k, (c, t, d) in enumerate(self.file.messages(chunk)):
                    name = names.get(c)
                    if name is None:
                        name = names[c] = self._topic(c)
                    if name in topics:
                        batch.append((t, (chunk.offset, k), name, d))
                batch.sort(key=lambda m: m[0])  # stable: equal stamps keep their record order
                # Chunks that overlap in time merge with what is held, by (time, write order).
                held = batch if i == len(held) else sorted(held[i:] + batch, key=lambda m: (m[0], m[1]))
            for t, _, topic, data in held:
                yield t, topic, data
        except McapError as exc:
            raise BagError(f"MCAP file {self.path} is truncated or corrupt: {exc}") from exc

    def _topic(self, channel_id: int) -> str:
        channel = self.file.channels.get(channel_id)
        if channel is None:
            raise BagError(f"MCAP file {self.path}: a message names channel {channel_id}, which the file never defines")
        return channel.topic

    @property
    def unproven(self) -> str:
        why = self.file.unproven
        return f"MCAP file {self.path.name} has {why}" if why else ""

    def close(self) -> None:
        self.file.close()


class BagReader:
    """Opens a rosbag2 bag (directory, or a single .mcap / .db3 file) and reads the topics asked for
    (``expected``: topic → type, or None for any type; topics match with or without a leading '/';
    an empty mapping reads every topic; by default the graph's five inputs)."""

    def __init__(self, path: str | Path, expected: dict[str, str | None] | None = None) -> None:
        self.path = Path(path)
        self.expected: dict[str, str | None] = dict(expected if expected is not None else INPUT_TYPES)
        if not self.path.exists():
            if os.path.lexists(self.path):
                raise BagError(f"bag {self.path} is a symbolic link to nothing, or a loop of them")
            raise BagError(f"bag {self.path} does not exist")
        if not (self.path.is_dir() or self.path.is_file()):
            raise BagError(f"bag {self.path} is neither a folder nor a file (a FIFO or device?)")
        hint = _storage_hint(self.path)
        if self.path.is_dir():
            if not (self.path / "metadata.yaml").exists():
                raise BagError(f"bag {self.path} cannot be read ({hint})")
            self.layout = _metadata_layout(self.path)
        elif self.path.suffix in (".mcap", ".db3"):
            self.layout = _Layout("mcap" if self.path.suffix == ".mcap" else "sqlite3", [self.path], {})
        else:
            raise BagError(f"bag {self.path} cannot be read ({hint})")
        self._storages: list[_Storage] = []
        try:
            for f in self.layout.files:
                self._storages.append(_Mcap(f) if self.layout.storage == "mcap" else _Sqlite(f, self.layout.compression == "message"))
            self._reconcile()
        except BaseException:
            self.close()
            raise
        self.connections = {topic_key(c.topic): c for c in self._connections}
        if not self.expected:
            self.expected = {t: None for t in self.connections}
        if not self.connections or sum(c.msgcount for c in self._connections) == 0:
            self.close()
            raise BagError(f"bag {self.path} is empty")
        for topic, msgtype in self.expected.items():
            con = self.connections.get(topic)
            if con is not None and msgtype is not None and con.msgtype != msgtype:
                self.close()
                raise BagError(f"bag {self.path}: topic {topic} has type {con.msgtype}, expected {msgtype}")

    def _reconcile(self) -> None:
        """Build the connections, checking metadata.yaml against each storage's own records."""
        stored_types: dict[str, str] = {}
        stored_counts: dict[str, int] | None = {}
        for storage in self._storages:
            for topic, msgtype in storage.topic_types().items():
                if stored_types.setdefault(topic, msgtype) != msgtype:
                    raise BagError(f"bag {self.path}: topic {topic} has type {stored_types[topic]} in one file and {msgtype} in another")
            if storage.counts is None or stored_counts is None:
                stored_counts = None
            else:
                for topic, n in storage.counts.items():
                    stored_counts[topic] = stored_counts.get(topic, 0) + n
        claimed = self.layout.topics
        for topic, (msgtype, _) in claimed.items():
            got = stored_types.get(topic)
            if got is not None and got != msgtype:
                raise BagError(f"bag {self.path}: metadata.yaml says topic {topic} is {msgtype}, its storage says {got}")
        self.start_ns, end_ns = self.layout.start_ns, self.layout.end_ns
        self._connections = []
        for i, topic in enumerate(sorted(set(claimed) | set(stored_types))):
            msgtype = claimed[topic][0] if topic in claimed else stored_types[topic]
            count = claimed[topic][1] if topic in claimed else (stored_counts or {}).get(topic)
            self._connections.append(Connection(i, topic, msgtype, -1 if count is None else int(count)))
        self._stored_counts = stored_counts
        self._end_ns = end_ns

    # ---------------------------------------------------------------- what the bag claims
    @property
    def duration_s(self) -> float:
        """Span of log times [s] (as the bag claims it; from the messages for a single file)."""
        return max(self._end_ns - self.start_ns, 0) / 1e9

    @property
    def unproven(self) -> str:
        """Why this bag's integrity cannot be proven by checksums ('' if it can): its damage may
        pass every check here, so a replay of it says so."""
        return "; ".join(sorted({s.unproven for s in self._storages if s.unproven}))

    @property
    def message_count(self) -> int:
        """Messages on the topics this reader reads."""
        return sum(max(c.msgcount, 0) for t, c in self.connections.items() if t in self.expected)

    def require(self, topics: Sequence[str]) -> None:
        """Raise naming every topic of ``topics`` the bag lacks."""
        missing = [t for t in topics if t not in self.connections]
        if missing:
            have = ", ".join(sorted(self.connections)) or "none"
            raise BagError(f"bag {self.path} has no {', '.join(missing)} topic (it has: {have})")

    # ---------------------------------------------------------------- messages
    def raw(self) -> Iterator[tuple[Connection, int, bytes | memoryview]]:
        """(connection, log time [ns], CDR bytes) of the expected topics, in log-time order; at the
        end the counts read are checked against what the bag claims."""
        wanted = {c.topic: c for k, c in self.connections.items() if k in self.expected}
        streams = [s.messages(set(wanted)) for s in self._storages]
        merged: Iterator[tuple[int, str, bytes | memoryview]] = streams[0] if len(streams) == 1 else heapq.merge(*streams, key=lambda m: m[0])
        read = {t: 0 for t in wanted}
        first = last = None
        same_time: list[tuple[str, bytes | memoryview]] = []  # the messages at the current log time
        decompress = _zstd_decompress if self.layout.compression == "message" else None
        claimed = (self.layout.start_ns, self.layout.end_ns) if self.layout.topics else None  # metadata.yaml's span
        for time_ns, topic, data in merged:
            if claimed is not None and not claimed[0] <= time_ns <= claimed[1]:
                raise BagError(f"bag {self.path}: a {topic_key(topic)} message is logged at {time_ns} ns, outside the span "
                               f"{claimed[0]}..{claimed[1]} ns that metadata.yaml records: the bag is damaged")
            if time_ns != last:
                same_time.clear()
                last = time_ns
                first = time_ns if first is None else first
            elif any(t == topic and d == data for t, d in same_time):
                raise BagError(f"bag {self.path}: a {topic_key(topic)} message at {time_ns} ns appears twice "
                               "(same topic, time and bytes): the bag is damaged")
            same_time.append((topic, data))
            read[topic] += 1
            if decompress is not None:
                try:
                    data = decompress(data)
                except Exception as exc:
                    raise BagError(f"bag {self.path}: a {topic_key(topic)} message at {time_ns} ns does not decompress, "
                                   f"though metadata.yaml says every message is zstd-compressed: {_why(exc)}") from None
            yield wanted[topic], time_ns, data
        for topic, con in wanted.items():
            expected_counts = [n for n in (con.msgcount if con.msgcount >= 0 else None,
                                           None if self._stored_counts is None else self._stored_counts.get(topic, 0)) if n is not None]
            for n in expected_counts:
                if read[topic] != n:
                    raise BagError(f"bag {self.path}: read {read[topic]} {topic_key(topic)} messages where the bag records {n}: "
                                   "messages are missing or the bag is damaged")
        if first is not None and not self.layout.topics:
            self._end_ns = max(self._end_ns, last or 0)
            self.start_ns = min(self.start_ns or first, first)

    def deserialize(self, data: bytes | memoryview, msgtype: str) -> Any:
        """A full rosbags message from CDR bytes."""
        return typestore().deserialize_cdr(bytes(data), msgtype)

    def messages(self, fast: bool = True) -> Iterator[Message]:
        """Deserialised messages of the expected topics, in log-time order (``fast``: only the fields
        the graph reads, for the types bag.cdr knows; the others fully by rosbags)."""
        for topic, msgtype, time_ns, msg in self.decoded(fast):
            yield Message(topic, msgtype, time_ns, msg)

    def decoded(self, fast: bool = True) -> Iterator[tuple[str, str, int, Any]]:
        """(topic, type, log time [ns], message) tuples: messages() without the wrapper, for hot loops."""
        from .cdr import READERS, fast_reader

        readers: dict[int, tuple[Callable[[Any], Any] | None, str]] = {}
        stamps: dict[int, tuple[int, float]] = {}  # connection → the last (log time [ns], header stamp [s]) with a stamp
        for con, time_ns, raw in self.raw():
            known = readers.get(con.id)
            if known is None:
                known = readers[con.id] = (fast_reader(con.msgtype, raw) if fast and con.msgtype in READERS else None,
                                           topic_key(con.topic))
            reader, key = known
            try:
                msg = reader(raw) if reader is not None else self.deserialize(raw, con.msgtype)
            except Exception as exc:
                raise BagError(f"bag {self.path}: a {key} message at {time_ns} ns does not decode: {_why(exc)}") from exc
            stamp = _header_stamp(msg)
            if stamp:  # 0: a driver that stamps nothing
                before = stamps.get(con.id)
                if before is not None and abs((stamp - before[1]) - (time_ns - before[0]) * 1e-9) > STAMP_SLACK:
                    raise BagError(f"bag {self.path}: a {key} message logged at {time_ns} ns has header stamp {stamp:.9f} s, "
                                   f"{stamp - before[1]:+.6g} s from the one before where log time moved "
                                   f"{(time_ns - before[0]) * 1e-9:+.6g} s: a stamp or log time is damaged")
                stamps[con.id] = (time_ns, stamp)
            yield key, con.msgtype, time_ns, msg

    def close(self) -> None:
        """Release the files."""
        for storage in getattr(self, "_storages", []):
            try:
                storage.close()
            except Exception:
                pass

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _header_stamp(msg: Any) -> float:
    """A message's header stamp [s] (a cdr.Reading's, or a full message's), 0.0 if it has none."""
    stamp = getattr(msg, "stamp", None)
    if isinstance(stamp, float):
        return stamp
    header = getattr(msg, "header", None)
    return float(header.stamp.sec + header.stamp.nanosec * 1e-9) if header is not None else 0.0


def _zstd_decompress(data: bytes | memoryview) -> bytes:
    try:
        from compression import zstd  # Python 3.14
    except ImportError:
        from backports import zstd
    return bytes(zstd.decompress(bytes(data)))


# ------------------------------------------------------------------------------------ writing
def made_by(path: Path) -> str:
    """The roughtrac command that wrote the bag at ``path`` (its custom_data's roughtrac_output:
    'replay', 'record', 'sample'), or '' for a bag that roughtrac did not write or that has
    anything else in its folder (so --overwrite never deletes a user's bag or a stranger's file)."""
    if path.is_symlink():
        return ""
    if path.is_file():
        return _mcap_made_by(path) if path.suffix == ".mcap" else ""
    if not path.is_dir() or not (path / "metadata.yaml").is_file():
        return ""
    try:
        layout = _metadata_layout(path)
    except BagError:
        return ""
    allowed = {f.name for f in layout.files} | {"metadata.yaml"}
    if not all(p.name in allowed and p.is_file() and not p.is_symlink() for p in path.iterdir()):
        return ""
    if layout.storage == "mcap" and any(_mcap_made_by(f) != layout.made_by for f in layout.files):
        return ""  # a file swapped into the folder is not ours
    return layout.made_by


def _mcap_made_by(path: Path) -> str:
    from ..model.text_file import parse_yaml
    from .mcap import McapError, McapFile

    try:
        with McapFile(path) as mcap:
            text = mcap.metadata("rosbag2").get("serialized_metadata", "")
        doc = parse_yaml(text, "MCAP metadata", path) or {}
        # rosbag2 serialises the bag information itself here, without metadata.yaml's outer key.
        custom = doc.get("rosbag2_bagfile_information", doc).get("custom_data") or {}
    except (McapError, OSError, RoughtracError, AttributeError, ValueError):
        return ""
    return str(custom.get(OUTPUT_KEY, "")) if isinstance(custom, dict) else ""


@functools.cache
def bag_kind(command: str) -> OutputKind:
    """The output kind of a bag written by roughtrac's ``command`` ('replay', 'record', 'sample')."""
    return OutputKind(f"{command} bag", folder=True, proof=lambda p: made_by(p) == command)


class BagWriter:
    """A rosbag2 writer that builds the bag under a fresh hidden name and moves it into place when
    closed cleanly (see roughtrac_ros.outputs): a crash never leaves a half bag that looks whole,
    and nothing that is not an earlier bag is ever replaced. MCAP bags get their CRCs; a name
    ending in '.mcap' gives one MCAP file instead of a folder."""

    def __init__(self, path: str | Path, storage: str = "mcap", overwrite: bool = False, compress: bool = False,
                 command: str = "replay", inputs: Sequence[str | Path] = ()) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

        if storage not in STORAGES:
            raise BagError(f"unknown storage {storage!r}: expected one of {', '.join(STORAGES)}")
        kind = bag_kind(command)
        self.path = checked_target(path, kind, overwrite, inputs)
        self.single_file = self.path.suffix == ".mcap"
        if self.single_file and storage != "mcap":
            raise OutputError(f"output {self.path} ends in .mcap but the storage is {storage}")
        self.storage = storage
        self.staged = Staged(self.path, kind, overwrite)
        # Inside the staging folder the bag has its final name, so every name written into it is final.
        name = self.path.stem if self.single_file else self.path.name
        self.tmp = self.staged.path / name
        self.store = typestore()
        try:
            self._writer = Writer(self.tmp, version=9, storage_plugin=getattr(StoragePlugin, STORAGES[storage]))
            if compress and storage == "mcap":
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            self._writer.set_custom_data(OUTPUT_KEY, command)
            self._writer.open()
        except BaseException:
            self.staged.discard()
            raise
        self._connections: dict[str, Any] = {}
        self.count = 0

    def connection(self, topic: str, msgtype: str) -> Any:
        """The connection of ``topic`` (created on first use)."""
        con = self._connections.get(topic)
        if con is None:
            if msgtype not in self.store.types:
                raise BagError(f"cannot write {topic}: message type {msgtype} is unknown to the ROS 2 Jazzy typestore")
            con = self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=self.store)
        return con

    def write_raw(self, topic: str, msgtype: str, time_ns: int, data: bytes | memoryview) -> None:
        """Write CDR bytes."""
        self._writer.write(self.connection(topic, msgtype), int(time_ns), data)
        self.count += 1

    def write(self, topic: str, msgtype: str, time_ns: int, msg: Any) -> None:
        """Serialise a rosbags message object and write it."""
        self.write_raw(topic, msgtype, time_ns, self.store.serialize_cdr(msg, msgtype))

    def close(self) -> Path:
        """Finish the bag (CRCs included) and give it its name."""
        from .mcap import seal

        try:
            self._writer.close()
            if self.storage == "mcap":
                for f in self.tmp.glob("*.mcap"):
                    seal(f)
            built = next(self.tmp.glob("*.mcap")) if self.single_file else self.tmp
            return self.staged.commit(built)
        finally:
            self.staged.discard()

    def abort(self) -> None:
        """Drop the partial bag."""
        try:
            self._writer.close()
        except Exception:
            pass
        self.staged.discard()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type | None, *rest: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
