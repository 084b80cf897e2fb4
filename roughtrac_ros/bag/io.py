"""Opening bags with clear errors, and writing bags that appear only when complete."""

from __future__ import annotations

import functools
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence

from ..model.errors import RoughtracError

STORAGES = {"mcap": "MCAP", "sqlite3": "SQLITE3"}
INPUT_TYPES = {
    "range": "sensor_msgs/msg/Range",
    "odom": "nav_msgs/msg/Odometry",
    "joint_states": "sensor_msgs/msg/JointState",
    "tyre_pressure": "sensor_msgs/msg/FluidPressure",
    "drawbar": "geometry_msgs/msg/WrenchStamped",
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


def topic_key(name: str) -> str:
    """A topic as roughtrac names it: ros2 bag records '/range', our nodes subscribe 'range'."""
    return name.lstrip("/")


class BagReader:
    """Opens a rosbag2 bag (directory, or a single .mcap / .db3 file) and reads the topics asked for
    (``expected``: topic → type, or None for any type; topics match with or without a leading '/')."""

    def __init__(self, path: str | Path, expected: dict[str, str | None] | None = None) -> None:
        self.path = Path(path)
        self.expected = expected if expected is not None else INPUT_TYPES
        if not self.path.exists():
            raise BagError(f"bag {self.path} does not exist")
        self._store = typestore()
        from rosbags.highlevel import AnyReader

        try:
            self._reader = AnyReader([self.path], default_typestore=self._store)
            self._reader.open()
        except Exception as exc:  # rosbags raises several types for unreadable files
            hint = _storage_hint(self.path)
            damaged = "; truncated or corrupt?" if hint in ("rosbag2 directory", "MCAP file", "sqlite3 file") else ""
            raise BagError(f"bag {self.path} cannot be read ({hint}{damaged}): {_why(exc)}") from exc
        self.connections = {topic_key(c.topic): c for c in self._reader.connections}
        if not self.connections or self._reader.message_count == 0:
            self.close()
            raise BagError(f"bag {self.path} is empty")
        for topic, msgtype in self.expected.items():
            con = self.connections.get(topic)
            if con is not None and msgtype is not None and con.msgtype != msgtype:
                self.close()
                raise BagError(f"bag {self.path}: topic {topic} has type {con.msgtype}, expected {msgtype}")

    @property
    def start_ns(self) -> int:
        """Log time of the first message [ns]."""
        return self._reader.start_time

    @property
    def duration_s(self) -> float:
        """Span of log times [s]."""
        return max(self._reader.end_time - self._reader.start_time, 0) / 1e9

    @property
    def message_count(self) -> int:
        """Messages on the topics this reader reads."""
        return sum(c.msgcount for t, c in self.connections.items() if t in self.expected)

    def require(self, topics: Sequence[str]) -> None:
        """Raise naming every topic of ``topics`` the bag lacks."""
        missing = [t for t in topics if t not in self.connections]
        if missing:
            have = ", ".join(sorted(self.connections)) or "none"
            raise BagError(f"bag {self.path} has no {', '.join(missing)} topic (it has: {have})")

    def raw(self) -> Iterator[tuple[Any, int, bytes]]:
        """(connection, log time [ns], CDR bytes) of the expected topics, in log-time order."""
        cons = [c for t, c in self.connections.items() if t in self.expected]
        try:
            yield from self._reader.messages(connections=cons)
        except Exception as exc:
            raise BagError(f"bag {self.path} is truncated or corrupt: {_why(exc)}") from exc

    def messages(self, fast: bool = True) -> Iterator[Message]:
        """Deserialised messages of the expected topics, in log-time order (``fast``: only the fields
        the graph reads, for the types bag.cdr knows; the others fully by rosbags)."""
        for topic, msgtype, time_ns, msg in self.decoded(fast):
            yield Message(topic, msgtype, time_ns, msg)

    def decoded(self, fast: bool = True) -> Iterator[tuple[str, str, int, Any]]:
        """(topic, type, log time [ns], message) tuples: messages() without the wrapper, for hot loops."""
        from .cdr import READERS, fast_reader

        readers: dict[tuple[int, str], Any] = {}  # per connection: (topic, fast reader or None)
        for con, time_ns, raw in self.raw():
            key = (con.id, con.topic)
            entry = readers.get(key)
            if entry is None:
                reader = fast_reader(con.msgtype, raw) if fast and con.msgtype in READERS else None
                entry = readers[key] = (topic_key(con.topic), reader)
            topic, reader = entry
            try:
                msg = reader(raw) if reader is not None else self._reader.deserialize(raw, con.msgtype)
            except Exception as exc:
                raise BagError(f"bag {self.path}: a {topic} message at {time_ns} ns does not decode: {_why(exc)}") from exc
            yield topic, con.msgtype, time_ns, msg

    def close(self) -> None:
        """Release the files."""
        try:
            self._reader.close()
        except Exception:  # noqa: BLE001 - closing a half-opened reader must not mask the real error
            pass

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _why(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _storage_hint(path: Path) -> str:
    if path.is_dir():
        return "rosbag2 directory" if (path / "metadata.yaml").exists() else "a directory without metadata.yaml"
    return {".mcap": "MCAP file", ".db3": "sqlite3 file"}.get(path.suffix, f"unknown storage '{path.suffix or path.name}'")


class BagWriter:
    """A rosbag2 writer that builds the bag under a hidden temporary name and renames it when closed
    cleanly, so a crash never leaves a half bag that looks whole."""

    def __init__(self, path: str | Path, storage: str = "mcap", overwrite: bool = False) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        if storage not in STORAGES:
            raise BagError(f"unknown storage {storage!r}: expected one of {', '.join(STORAGES)}")
        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise BagError(f"output {self.path} exists; remove it or pass --overwrite")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # The bag is built under its own name inside a hidden directory, so every name written
        # into it is final, and moved into place only when complete.
        self.staging = self.path.parent / f".{self.path.name}.partial"
        shutil.rmtree(self.staging, ignore_errors=True)
        self.staging.mkdir()
        self.tmp = self.staging / self.path.name
        self.store = typestore()
        self._writer = Writer(self.tmp, version=9, storage_plugin=getattr(StoragePlugin, STORAGES[storage]))
        self._writer.open()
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

    def write_raw(self, topic: str, msgtype: str, time_ns: int, data: bytes) -> None:
        """Write CDR bytes."""
        self._writer.write(self.connection(topic, msgtype), int(time_ns), data)
        self.count += 1

    def write(self, topic: str, msgtype: str, time_ns: int, msg: Any) -> None:
        """Serialise a rosbags message object and write it."""
        self.write_raw(topic, msgtype, time_ns, self.store.serialize_cdr(msg, msgtype))

    def close(self) -> Path:
        """Finish the bag and give it its name."""
        self._writer.close()
        if self.path.exists():
            shutil.rmtree(self.path) if self.path.is_dir() else self.path.unlink()
        os.replace(self.tmp, self.path)
        self.staging.rmdir()
        return self.path

    def abort(self) -> None:
        """Drop the partial bag."""
        try:
            self._writer.close()
        except Exception:  # noqa: BLE001 - we are discarding it anyway
            pass
        shutil.rmtree(self.staging, ignore_errors=True)

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, exc_type: type | None, *rest: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
