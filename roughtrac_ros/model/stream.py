"""Live profile from a downward ranger: (time, height, speed) samples → distance grid → windows.

The thesis measured profiles with an ultrasonic detector moving over the board (ch. 6); a
vehicle's ranger does the same while it drives. Distance is the integral of the odometry speed
between samples, heights are resampled onto a uniform distance grid, and overlapping windows of
fixed length are handed out for a Welch PSD each. Pure numpy: the node only feeds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import RoughtracError, in_range, positive


@dataclass(frozen=True)
class Window:
    """Heights [m] on a uniform grid of spacing ``dx`` [m], stamped with its newest sample's time [s]."""

    heights: np.ndarray
    dx: float
    stamp: float
    speed: float  # mean speed over the window [m/s]
    spacing: float  # mean distance between the raw samples [m]: what the ranger really resolved
    # Distance [m] at the window's end: the profiles since the stream began, end to end (the length
    # of a gap between them is not known).
    travelled: float = 0.0


class ProfileStream:
    """Accumulates ranger samples and yields sliding windows of ``length`` metres."""

    MAX_GAP = 0.5  # s without samples (or time running backwards) starts a fresh profile
    MAX_GAP_STEPS = 20  # grid steps of distance between two samples beyond which we do not interpolate

    def __init__(self, dx: float, length: float, overlap: float = 0.75) -> None:
        positive("grid spacing dx", dx, "m")
        positive("window length", length, "m")
        in_range("window overlap", overlap, 0.0, 1.0)
        if length / dx < 64:
            raise RoughtracError(f"window of {length:g} m at dx {dx:g} m has fewer than 64 samples")
        self.dx, self.length, self.overlap = float(dx), float(length), float(overlap)
        self.resets = 0
        self.before = 0.0  # distance of the profiles before the current one [m]
        self._x: list[float] = []
        self._clear()

    def _clear(self) -> None:
        self.before += self._x[-1] if self._x else 0.0
        self._t: list[float] = []
        self._x = []
        self._h: list[float] = []
        self._v: list[float] = []
        self._next_end = self.length
        self._next_grid = 0  # index of the next grid height to hand out (take_grid)
        self._grid: list[float] = []

    def restart(self) -> None:
        """Start a fresh profile now (the heights after this do not continue the ones before)."""
        if self._t:
            self.resets += 1
            self._clear()

    @property
    def grid_waiting(self) -> int:
        """How many grid heights take_grid would hand out now."""
        return len(self._grid)

    def take_grid(self) -> np.ndarray:
        """The grid heights [m] reached since the last call, in order (for a continuous consumer
        such as the IRI); after a reset, the new profile's from its start."""
        out = np.array(self._grid, dtype=float)
        self._grid.clear()
        return out

    def _emit_grid(self) -> None:
        """Interpolate the grid points the newest sample has passed."""
        if len(self._x) < 2:
            return
        x1 = self._x[-1]
        last = math.floor(x1 / self.dx + 1e-9)
        if last < self._next_grid:
            return
        # Every point before the previous sample was handed out already: the new ones lie between
        # the last two samples. A sample's few points in plain floats, the arithmetic of np.interp
        # (the windows' interpolation) step for step, since this runs for every reading.
        x0, h0, h1 = self._x[-2], self._h[-2], self._h[-1]
        slope = (h1 - h0) / (x1 - x0)
        for k in range(self._next_grid, last + 1):
            p = k * self.dx
            if p >= x1:
                self._grid.append(h1)
            elif p <= x0:
                self._grid.append(h0)
            else:
                value = slope * (p - x0) + h0
                if value != value:
                    value = slope * (p - x1) + h1
                    if value != value and h0 == h1:
                        value = h0
                self._grid.append(value)
        self._next_grid = last + 1

    def add(self, t: float, height: float, speed: float) -> Window | None:
        """Take one sample (time [s], height [m], speed [m/s]); return a window when one completes."""
        if self._t and (t <= self._t[-1] - 1e-9 or t - self._t[-1] > self.MAX_GAP):
            self.resets += 1
            self._clear()
        x = self._x[-1] + max(speed, 0.0) * (t - self._t[-1]) if self._t else 0.0
        if self._t and t - self._t[-1] <= 1e-12:
            return None  # a repeated stamp carries no new distance
        if self._t and x - self._x[-1] > self.MAX_GAP_STEPS * self.dx:
            # lost readings: a straight line across the hole would look like a smooth road
            self.resets += 1
            self._clear()
            x = 0.0
        self._t.append(t)
        self._x.append(x)
        self._h.append(height)
        self._v.append(speed)
        self._emit_grid()
        if x < self._next_end:
            return None
        return self._cut(x)

    def _cut(self, end: float) -> Window:
        x = np.asarray(self._x)
        start = end - self.length
        grid = start + np.arange(int(round(self.length / self.dx))) * self.dx
        heights = np.interp(grid, x, np.asarray(self._h))
        inside = x >= start
        spacing = float(np.mean(np.diff(x[inside]))) if np.count_nonzero(inside) > 1 else self.dx
        window = Window(heights=heights, dx=self.dx, stamp=self._t[-1], speed=float(np.mean(self._v)), spacing=spacing,
                        travelled=self.before + end)
        self._next_end = end + self.length * (1.0 - self.overlap)
        keep = int(np.searchsorted(x, self._next_end - self.length)) - 1  # keep one sample before the next start
        if keep > 0:
            del self._t[:keep], self._x[:keep], self._h[:keep], self._v[:keep]
        return window
