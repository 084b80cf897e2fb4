"""The frame conventions every sensor is read with (REP 103: x forward, y left, z up; REP 145: an
IMU at rest reads +g along z): quaternions, fixed rotations and standard gravity, in one place.

A quaternion is (x, y, z, w), as geometry_msgs/Quaternion; its rotation matrix R takes a vector
from the rotated (body) frame to the reference (world) frame.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import RoughtracError

STANDARD_GRAVITY = 9.80665  # m/s² (CGPM 1901): what an IMU at rest reads along z up. model/tyre.py keeps the thesis's 9.81.

Quaternion = tuple[float, float, float, float]  # (x, y, z, w), as geometry_msgs/Quaternion
Rows = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


def unit_quaternion(q: Quaternion) -> Quaternion | None:
    """``q`` normalised, or None when it is no rotation (all zero, or not finite)."""
    norm = math.sqrt(sum(float(c) * float(c) for c in q))
    if not math.isfinite(norm) or norm < 1e-6:
        return None
    return (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)


def rotation_rows(q: Quaternion) -> Rows:
    """The rows of the rotation matrix of unit quaternion ``q`` (plain floats: an IMU's sample rate
    pays no numpy call for it)."""
    x, y, z, w = q
    return ((1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)),
            (2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)),
            (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)))


def quaternion_matrix(q: Quaternion) -> np.ndarray:
    """The rotation matrix of quaternion ``q`` (normalised here), or RoughtracError when it is no rotation."""
    unit = unit_quaternion(q)
    if unit is None:
        raise RoughtracError(f"orientation {q!r} is no rotation")
    return np.array(rotation_rows(unit))


def world_z(q: Quaternion | None, v: tuple[float, float, float]) -> float:
    """The world z (up) component of body vector ``v`` rotated by unit quaternion ``q`` (identity if None)."""
    if q is None:
        return float(v[2])
    row = rotation_rows(q)[2]
    return row[0] * v[0] + row[1] * v[1] + row[2] * v[2]


def heading(q: Quaternion) -> float:
    """The yaw [rad] of the body's x axis, levelled, in the world frame."""
    unit = unit_quaternion(q)
    if unit is None:
        raise RoughtracError(f"orientation {q!r} is no rotation")
    r = rotation_rows(unit)
    return math.atan2(r[1][0], r[0][0])


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) [rad], as REP 103 and tf give a fixed transform."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])
