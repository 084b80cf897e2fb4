"""A sensor_msgs/PointCloud2's x, y, z, decoded with numpy from the raw buffer (no per-point
Python): any ordered or unordered cloud whose x, y, z fields are FLOAT32 or FLOAT64, in either
byte order, with any other fields and padding between them. Points without a return (NaN or inf,
as ordered clouds mark them) are dropped and counted."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import FrameError

FLOAT32, FLOAT64 = 7, 8  # sensor_msgs/PointField datatypes
MAX_POINTS = 4_000_000  # a cloud of more is refused before it is decoded


@dataclass(frozen=True)
class Cloud:
    """What a sensor_msgs/PointCloud2 says of its points: fields (name, offset, datatype, count),
    rows × columns, bytes per point and per row, byte order, and the points' bytes."""

    fields: tuple[tuple[str, int, int, int], ...]
    height: int
    width: int
    point_step: int
    row_step: int
    is_bigendian: bool
    data: bytes | memoryview


def cloud_of(msg: Any) -> Cloud:
    """The Cloud of a full PointCloud2 message (rclpy's or rosbags'), its data viewed, not copied."""
    raw = msg.data
    data = raw if isinstance(raw, (bytes, memoryview)) else memoryview(raw).cast("B")
    return Cloud(tuple((f.name, int(f.offset), int(f.datatype), int(f.count)) for f in msg.fields), int(msg.height),
                 int(msg.width), int(msg.point_step), int(msg.row_step), bool(msg.is_bigendian), data)


@dataclass(frozen=True)
class Points:
    """Returns [m] in the sensor's frame, one row (x, y, z) each, and how many points had none."""

    xyz: np.ndarray
    without_return: int


def decode_xyz(cloud: Cloud) -> Points:
    """The cloud's finite (x, y, z) [m], or FrameError naming what is wrong with its layout."""
    names = [f[0] for f in cloud.fields]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise FrameError(f"point cloud names field {', '.join(repeated)} more than once: which one is the return is unknown")
    named = {f[0]: f for f in cloud.fields}
    missing = [axis for axis in "xyz" if axis not in named]
    if missing:
        raise FrameError(f"point cloud has no {', '.join(missing)} field (it has: {', '.join(named) or 'none'})")
    count = cloud.height * cloud.width
    if count > MAX_POINTS:
        raise FrameError(f"point cloud of {count} points is over {MAX_POINTS}")
    order = ">" if cloud.is_bigendian else "<"
    formats, offsets, sizes = [], [], []
    for axis in "xyz":
        _, offset, datatype, n = named[axis]
        if datatype not in (FLOAT32, FLOAT64) or n != 1:
            raise FrameError(f"point cloud field {axis} is datatype {datatype} × {n}; expected one FLOAT32 or FLOAT64")
        size = 4 if datatype == FLOAT32 else 8
        if offset + size > cloud.point_step:
            raise FrameError(f"point cloud field {axis} at byte {offset} does not fit in point_step {cloud.point_step}")
        formats.append(f"{order}u{size}")  # read as bits: a byte-swapped signalling NaN must not reach a float cast
        sizes.append(size)
        offsets.append(offset)
    if cloud.row_step < cloud.width * cloud.point_step or len(cloud.data) < cloud.height * cloud.row_step:
        raise FrameError(f"point cloud data of {len(cloud.data)} bytes does not hold {cloud.height} rows of "
                         f"{cloud.width} points ({cloud.point_step} bytes each, rows of {cloud.row_step})")
    dtype = np.dtype({"names": ["x", "y", "z"], "formats": formats, "offsets": offsets, "itemsize": cloud.point_step})
    raw = np.frombuffer(cloud.data, dtype=np.uint8, count=cloud.height * cloud.row_step)
    rows = raw.reshape(cloud.height, cloud.row_step)[:, :cloud.width * cloud.point_step]
    structured = np.ascontiguousarray(rows).view(dtype).reshape(-1)
    columns, finite = [], np.ones(count, dtype=bool)
    for axis, size in zip("xyz", sizes):
        bits = structured[axis].astype(f"=u{size}")
        exponent = np.uint32(0x7F800000) if size == 4 else np.uint64(0x7FF0000000000000)
        finite &= (bits & exponent) != exponent  # all exponent bits set: NaN (no return) or inf
        columns.append(bits)
    kept = [c[finite].view(f"=f{size}").astype(np.float64) for c, size in zip(columns, sizes)]
    return Points(np.column_stack(kept), int(count - np.count_nonzero(finite)))
