"""The road ahead from a lidar (README "Sensors"): returns placed on the wheel track's distance
grid by the vehicle's pose, and the heights of a stretch ahead from them.

A return x_s in the sensor's frame is x_b = R_m x_s + t_m in the base frame (the lidar's
extrinsics, constant) and P = p + R x_b in the odometry frame (the vehicle's pose: position p, orientation R).
Its distance along the path is s = s_v + (P − p)·h, with s_v the odometer and h the heading (the
base's x axis, levelled); its offset across is (P − p)·l, l the heading turned left; its height
is P_z. So the vehicle's own bounce and pitch, when the pose holds them, leave the road's heights
alone, and the returns of many scans land on one grid. The path ahead is taken as straight along
the heading: the preview of a bend is of the road the vehicle is pointing at.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import RoughtracError, positive
from .geometry import quaternion_matrix, rpy_matrix

GROW = 4096  # bins added to a track's grid at a time


@dataclass(frozen=True)
class LidarExtrinsics:
    """The lidar's frame on the base: translation [m] and rotation (roll, pitch, yaw) [rad]."""

    translation: tuple[float, float, float]
    rotation: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not all(math.isfinite(c) for c in self.translation + self.rotation):
            raise RoughtracError(f"lidar extrinsics {self.translation!r}, {self.rotation!r} must be finite")

    @property
    def matrix(self) -> np.ndarray:
        """R_m."""
        return rpy_matrix(*self.rotation)


@dataclass(frozen=True)
class Pose:
    """The base in the odometry frame at a scan, and the odometer s_v [m] then."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    odometer: float


@dataclass
class Placed:
    """What scans gave a track: returns kept, and those refused by range or outside its band."""

    kept: int = 0
    out_of_range: int = 0
    outside_band: int = 0

    def add(self, other: Placed) -> None:
        """Count ``other``'s returns too."""
        self.kept += other.kept
        self.out_of_range += other.out_of_range
        self.outside_band += other.outside_band


class TrackMap:
    """One wheel track's returns on a grid of ``dx`` [m] along the path: per bin, the sum and the
    count of the heights that fell in it (the mean is the bin's height)."""

    def __init__(self, dx: float, lateral: float, half_width: float) -> None:
        self.dx = float(positive("preview grid dx", dx, "m"))
        self.lateral = float(lateral)
        self.half_width = float(positive("preview track half width", half_width, "m"))
        self.origin = 0  # the grid's first bin, in bins from s = 0
        self.sums = np.zeros(GROW)
        self.counts = np.zeros(GROW, dtype=np.int64)

    def place(self, xyz: np.ndarray, extrinsics: LidarExtrinsics, pose: Pose, ranges: tuple[float, float]) -> Placed:
        """Add one scan's returns (sensor frame, rows x, y, z [m]) seen from ``pose``; only those
        within ``ranges`` [m] of the sensor count (range gating)."""
        out = Placed()
        distance = np.sqrt(np.einsum("ij,ij->i", xyz, xyz))
        gated = (distance >= ranges[0]) & (distance <= ranges[1])
        out.out_of_range = int(xyz.shape[0] - np.count_nonzero(gated))
        body = xyz[gated] @ extrinsics.matrix.T + np.asarray(extrinsics.translation)
        r = quaternion_matrix(pose.orientation)
        rel = body @ r.T  # P − p
        level = float(np.hypot(r[0, 0], r[1, 0]))
        if level < 1e-6:
            raise RoughtracError("the vehicle's pose points its x axis straight up or down: no heading")
        hx, hy = r[0, 0] / level, r[1, 0] / level
        forward = rel[:, 0] * hx + rel[:, 1] * hy
        across = rel[:, 1] * hx - rel[:, 0] * hy
        inside = (np.abs(across - self.lateral) <= self.half_width) & (forward >= 0.0)
        out.outside_band = int(np.count_nonzero(~inside))
        bins = np.floor((pose.odometer + forward[inside]) / self.dx).astype(np.int64) - self.origin
        z = rel[inside, 2] + pose.position[2]
        ok = bins >= 0
        bins, z = bins[ok], z[ok]
        out.kept = int(bins.size)
        if bins.size:
            self._grow(int(bins.max()) + 1)
            self.sums += np.bincount(bins, weights=z, minlength=self.sums.size)
            self.counts += np.bincount(bins, minlength=self.counts.size)
        return out

    def _grow(self, size: int) -> None:
        if size > self.sums.size:
            extra = GROW * math.ceil((size - self.sums.size) / GROW)
            self.sums = np.concatenate([self.sums, np.zeros(extra)])
            self.counts = np.concatenate([self.counts, np.zeros(extra, dtype=np.int64)])

    def forget_before(self, s: float) -> None:
        """Drop the bins behind ``s`` [m] (the vehicle has passed them)."""
        drop = int(math.floor(s / self.dx)) - self.origin
        if drop > GROW:
            self.sums, self.counts = self.sums[drop:], self.counts[drop:]
            self.origin += drop

    def profile(self, start: float, end: float, max_gap: float) -> tuple[np.ndarray | None, int, float]:
        """(heights [m] every dx from ``start`` to ``end`` [m], empty bins, longest run of them [m]):
        empty bins (occluded, or between sparse returns) are interpolated across, an empty end
        takes its nearest height; heights is None when a run longer than ``max_gap`` [m] leaves
        the stretch unknown."""
        first = int(math.floor(start / self.dx)) - self.origin
        count = int(round((end - start) / self.dx))
        if first < 0:
            return None, count, end - start  # already forgotten
        self._grow(first + count)
        sums, counts = self.sums[first:first + count], self.counts[first:first + count]
        filled = counts > 0
        empty = int(count - np.count_nonzero(filled))
        longest = _longest_run(~filled) * self.dx
        if longest > max_gap or not filled.any():
            return None, empty, longest
        x = np.arange(count)
        return np.interp(x, x[filled], sums[filled] / counts[filled]), empty, longest


def _longest_run(mask: np.ndarray) -> int:
    """The longest run of True in ``mask``."""
    if not mask.any():
        return 0
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return int((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).max())
