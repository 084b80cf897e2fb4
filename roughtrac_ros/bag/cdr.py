"""Just the fields the graph reads, straight from little-endian CDR bytes.

rosbags deserialises every field of every message (an Odometry has 78 doubles of pose, twist and
covariance); the replay needs two of them. These readers follow the CDR layout — 4-byte
encapsulation header, each primitive aligned to its size from the end of that header — and are
checked against rosbags in the tests. Anything else (big-endian data, other types) goes to rosbags.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any

from ..graph.points import Cloud, cloud_of
from ..model.inertial import NO_ORIENTATION

LITTLE_ENDIAN_CDR = (b"\x00\x01", b"\x00\x03")  # CDR_LE, PL_CDR_LE
_I32 = struct.Struct("<i")
_U32 = struct.Struct("<I")
_F32x5 = struct.Struct("<5f")
_F64x2 = struct.Struct("<2d")
_F64 = struct.Struct("<d")
_HEAD = struct.Struct("<iII")  # std_msgs/Header: stamp sec, nanosec, frame_id length


PADDING = 8  # bytes a serializer may add after a message's last field (to an 8-byte boundary at most)


def _ends_at(data: bytes | memoryview, end: int) -> None:
    """A message's bytes must end where its layout does (but for padding): a longer or shorter one
    holds a damaged length field, and its other fields cannot be trusted."""
    if not end <= len(data) < end + PADDING:
        raise ValueError(f"{len(data)} bytes where its fields end at byte {end}: a length in it is damaged")


def _align(pos: int, size: int) -> int:
    return pos + (-pos % size)


def _string_end(buf: memoryview | bytes, pos: int) -> int:
    pos = _align(pos, 4)
    return int(pos + 4 + _U32.unpack_from(buf, pos)[0])


def _after_header(body: memoryview) -> int:
    """Offset just past std_msgs/Header (stamp sec, nanosec, frame_id); offsets count from after
    the 4-byte encapsulation header."""
    return _string_end(body, 8)


class Reading:
    """The fields of one message the graph reads, flat; ``stamp`` is the header stamp [s]."""

    __slots__ = ("stamp", "range", "min_range", "max_range", "vx", "vy", "name", "velocity", "effort", "fluid_pressure", "force_x",
                 "force", "orientation", "position", "cloud")
    stamp: float
    range: float
    min_range: float
    max_range: float
    vx: float
    vy: float
    name: list[str]
    velocity: list[float]
    effort: list[float]
    fluid_pressure: float
    force_x: float
    force: tuple[float, float, float]  # an IMU's specific force [m/s²]
    orientation: tuple[float, float, float, float] | None  # an IMU's or odometry's (x, y, z, w), None if an IMU gives none
    position: tuple[float, float, float]  # odometry's pose position [m]
    cloud: Cloud  # a PointCloud2's layout and bytes

    def __init__(self, stamp: float, **fields: Any) -> None:
        self.stamp = stamp
        for key, value in fields.items():
            setattr(self, key, value)


def _stamp(body: memoryview) -> float:
    return float(_I32.unpack_from(body, 0)[0] + _U32.unpack_from(body, 4)[0] * 1e-9)


_new = object.__new__


def read_range(data: bytes) -> Reading:
    """sensor_msgs/msg/Range: header stamp, min_range, max_range, range [m]."""
    # The hottest reader (hundreds of readings a second): the header inline, no keyword arguments.
    sec, nanosec, size = _HEAD.unpack_from(data, 4)
    pos = 16 + size + 1  # encapsulation 4, stamp 8, frame_id length 4 and bytes, radiation_type uint8
    pos += -(pos - 4) % 4
    _fov, low, high, value, _var = _F32x5.unpack_from(data, pos)
    _ends_at(data, pos + 20)
    r = _new(Reading)
    r.stamp, r.min_range, r.max_range, r.range = sec + nanosec * 1e-9, low, high, value
    return r


_F64x7 = struct.Struct("<7d")


def read_odometry(data: bytes) -> Reading:
    """nav_msgs/msg/Odometry: pose position [m] and orientation, twist.twist.linear x, y [m/s]."""
    body = memoryview(data)[4:]
    pos = _align(_string_end(body, _after_header(body)), 8)  # past child_frame_id
    px, py, pz, qx, qy, qz, qw = _F64x7.unpack_from(body, pos)
    pos += 8 * (7 + 36)  # pose (position, orientation) and its covariance
    vx, vy = _F64x2.unpack_from(body, pos)
    _ends_at(body, pos + 8 * (6 + 36))  # twist (linear, angular) and its covariance
    return Reading(_stamp(body), vx=vx, vy=vy, position=(px, py, pz), orientation=(qx, qy, qz, qw))


def read_point_cloud(data: bytes) -> Reading:
    """sensor_msgs/msg/PointCloud2: its layout and a view of its data (graph/points.py decodes it)."""
    body = memoryview(data)[4:]
    pos = _align(_after_header(body), 4)
    height, width, count = struct.unpack_from("<3I", body, pos)
    pos += 12
    fields = []
    for _ in range(count):
        end = _string_end(body, pos)
        name = bytes(body[_align(pos, 4) + 4:end - 1]).decode()
        offset = _U32.unpack_from(body, _align(end, 4))[0]
        datatype = body[_align(end, 4) + 4]
        pos = _align(_align(end, 4) + 5, 4)
        n = _U32.unpack_from(body, pos)[0]
        pos += 4
        fields.append((name, int(offset), int(datatype), int(n)))
    big = bool(body[pos])
    pos = _align(pos + 1, 4)
    point_step, row_step, size = struct.unpack_from("<3I", body, pos)
    pos += 12
    _ends_at(body, pos + size + 1)  # the data, then is_dense
    cloud = Cloud(tuple(fields), int(height), int(width), int(point_step), int(row_step), big, body[pos:pos + size])
    return Reading(_stamp(body), cloud=cloud)


def _doubles(body: memoryview, pos: int) -> tuple[list[float], int]:
    pos = _align(pos, 4)
    count = _U32.unpack_from(body, pos)[0]
    pos = _align(pos + 4, 8) if count else pos + 4
    return list(struct.unpack_from(f"<{count}d", body, pos)), pos + 8 * count


def read_joint_state(data: bytes) -> Reading:
    """sensor_msgs/msg/JointState: name, velocity [rad/s], effort [N·m]."""
    body = memoryview(data)[4:]
    pos = _align(_after_header(body), 4)
    count = _U32.unpack_from(body, pos)[0]
    pos += 4
    names = []
    for _ in range(count):
        pos = _align(pos, 4)
        size = _U32.unpack_from(body, pos)[0]
        names.append(bytes(body[pos + 4:pos + 3 + size]).decode())
        pos += 4 + size
    _position, pos = _doubles(body, pos)
    velocity, pos = _doubles(body, pos)
    effort, pos = _doubles(body, pos)
    _ends_at(body, pos)
    return Reading(_stamp(body), name=names, velocity=velocity, effort=effort)


def read_fluid_pressure(data: bytes) -> Reading:
    """sensor_msgs/msg/FluidPressure: fluid_pressure [Pa]."""
    body = memoryview(data)[4:]
    pos = _align(_after_header(body), 8)
    pressure, _var = _F64x2.unpack_from(body, pos)
    _ends_at(body, pos + 16)
    return Reading(_stamp(body), fluid_pressure=pressure)


def read_wrench_stamped(data: bytes) -> Reading:
    """geometry_msgs/msg/WrenchStamped: wrench.force.x [N]."""
    sec, nanosec, size = _HEAD.unpack_from(data, 4)
    pos = 16 + size  # past the header, in the buffer's own offsets (the body starts at 4)
    pos += -(pos - 4) % 8
    (force_x,) = _F64.unpack_from(data, pos)
    _ends_at(data, pos + 8 * 6)  # force and torque
    r = _new(Reading)
    r.stamp, r.force_x = sec + nanosec * 1e-9, force_x
    return r


_F64x37 = struct.Struct("<37d")


def read_imu(data: bytes) -> Reading:
    """sensor_msgs/msg/Imu: orientation (when given), linear_acceleration [m/s²]."""
    sec, nanosec, size = _HEAD.unpack_from(data, 4)
    pos = 16 + size
    pos += -(pos - 4) % 8
    d = _F64x37.unpack_from(data, pos)  # orientation 4, its covariance 9, angular velocity 3 + 9, acceleration 3 + 9
    _ends_at(data, pos + 8 * 37)
    r = _new(Reading)
    r.stamp = sec + nanosec * 1e-9
    r.orientation = None if d[4] == NO_ORIENTATION else (d[0], d[1], d[2], d[3])
    r.force = (d[25], d[26], d[27])
    return r


def flat(topic: str, msg: Any) -> Reading:
    """A Reading from a fully deserialised message (the slow path) of one of the graph's inputs."""
    if isinstance(msg, Reading):
        return msg
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    if topic == "range":
        return Reading(stamp, min_range=msg.min_range, max_range=msg.max_range, range=msg.range)
    if topic == "odom":
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        return Reading(stamp, vx=msg.twist.twist.linear.x, vy=msg.twist.twist.linear.y, position=(p.x, p.y, p.z),
                       orientation=(q.x, q.y, q.z, q.w))
    if topic == "points":
        return Reading(stamp, cloud=cloud_of(msg))
    if topic == "joint_states":
        return Reading(stamp, name=list(msg.name), velocity=list(msg.velocity), effort=list(msg.effort))
    if topic == "drawbar":
        return Reading(stamp, force_x=msg.wrench.force.x)
    if topic == "imu":
        q, a = msg.orientation, msg.linear_acceleration
        given = float(msg.orientation_covariance[0]) != NO_ORIENTATION
        return Reading(stamp, orientation=(q.x, q.y, q.z, q.w) if given else None, force=(a.x, a.y, a.z))
    return Reading(stamp, fluid_pressure=msg.fluid_pressure)


READERS: dict[str, Callable[[bytes], Any]] = {
    "sensor_msgs/msg/Range": read_range,
    "nav_msgs/msg/Odometry": read_odometry,
    "sensor_msgs/msg/JointState": read_joint_state,
    "sensor_msgs/msg/FluidPressure": read_fluid_pressure,
    "geometry_msgs/msg/WrenchStamped": read_wrench_stamped,
    "sensor_msgs/msg/Imu": read_imu,
    "sensor_msgs/msg/PointCloud2": read_point_cloud,
}


def fast_reader(msgtype: str, data: bytes | memoryview) -> Callable[[bytes], Any] | None:
    """The fast reader of ``msgtype`` if the data is little-endian CDR, else None."""
    reader = READERS.get(msgtype)
    return reader if reader is not None and bytes(data[:2]) in LITTLE_ENDIAN_CDR else None
