"""Time-domain check of the quarter car's closed forms (docs/MODEL.md §8): a road height series is
driven through the equations of motion of quarter_car.py integrated in time (scipy's lsim of the
state-space system), with no transfer function or PSD of the prediction path."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from .errors import RoughtracError
from .quarter_car import QuarterCar

SETTLE = 20.0  # s dropped while the start-up transient decays


@dataclass(frozen=True)
class Ride:
    """Time series of one run [s, m/s², N, m]."""

    t: np.ndarray
    body_acceleration: np.ndarray
    crew_acceleration: np.ndarray
    dynamic_load: np.ndarray
    tyre_deflection: np.ndarray
    body_height: np.ndarray  # z_s [m] from its static position


def drive(car: QuarterCar, tyre_stiffness: float, tyre_damping: float, road: np.ndarray, dt: float) -> Ride:
    """The quarter car over road heights ``road`` [m] sampled every ``dt`` [s] (ẏ2 by central
    differences of the heights)."""
    if dt <= 0.0 or road.ndim != 1 or road.size * dt <= 2 * SETTLE:
        raise RoughtracError(f"a run needs a 1-D road longer than {2 * SETTLE:g} s and dt > 0")
    m, c, k = car.matrices(tyre_stiffness, tyre_damping)
    n = m.shape[0]
    m_inv = np.linalg.inv(m)
    # x = (positions, velocities); input u = (y2, ẏ2) enters the wheel's row through the tyre.
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-m_inv @ k, -m_inv @ c]])
    b_force = np.zeros((n, 2))
    b_force[1] = (tyre_stiffness, tyre_damping)
    b = np.vstack([np.zeros((n, 2)), m_inv @ b_force])
    t = np.arange(road.size) * dt
    slope = np.gradient(road, dt)
    crew = 2 if car.seat is not None else 0
    # outputs: body and crew accelerations (rows of ẍ), the tyre's deflection y2 − z_u, the body's height z_s
    cmat = np.vstack([a[n + 0], a[n + crew], -np.eye(2 * n)[1], np.eye(2 * n)[0]])
    dmat = np.vstack([b[n + 0], b[n + crew], (1.0, 0.0), (0.0, 0.0)])
    _, y, _ = signal.lsim(signal.StateSpace(a, b, cmat, dmat), np.column_stack([road, slope]), t)
    keep = t >= SETTLE
    deflection = y[keep, 2]
    deflection_rate = np.gradient(deflection, dt)
    load = tyre_stiffness * deflection + tyre_damping * deflection_rate
    return Ride(t[keep], y[keep, 0], y[keep, 1], load, deflection, y[keep, 3])
