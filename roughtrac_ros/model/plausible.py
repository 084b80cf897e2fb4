"""Bounds past which a number describes no road and no tyre: a damaged or hostile input, never
something to publish. Every check raises RoughtracError naming the quantity; a stage counts the
frame or reading it refuses and keeps running.

The bounds are wide on purpose; the validity verdict judges what is merely outside the model:
* a road PSD whose band holds more than ``MAX_RMS_HEIGHT`` of RMS height (Parseval: the
  variance is the integral of the one-sided PSD, eq. 2.6's S over its band) is metres of
  relief under a wheel, not roughness;
* tractive efficiency η = E[DBP]·V/(T·ω) (eq. 4.35) of a driven wheel cannot exceed 1 − s ≤ 1,
  and neither can η_n (eq. 4.36), whose pull is smaller still; a magnitude past
  ``MAX_EFFICIENCY`` below zero would need pull fluctuations many times the wheel's gross
  traction T/r;
* a measured slip below −1 is a ground speed more than twice the wheel's rim speed: the odometry
  and the wheel speed cannot both be right;
* a profile's heights whose RMS about their mean is over ``MAX_RMS_HEIGHT`` are the same
  metres of relief, found before any PSD is taken of them (an IRI segment has none);
* a ranger reading beyond ``MAX_RANGE`` is no ground under a vehicle, whatever limits the
  message itself claims.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import RoughtracError

MAX_RMS_HEIGHT = 1.0  # m
MAX_EFFICIENCY = 10.0  # |η|, |η_n| below zero
MIN_MEASURED_SLIP = -1.0
MAX_RANGE = 100.0  # m


def check_rms_height(axis: np.ndarray, psd: np.ndarray, what: str) -> None:
    """Refuse a height PSD [m³ on c/m, or m²/Hz on Hz] whose integral implies over MAX_RMS_HEIGHT."""
    if axis.size < 2:
        return
    variance = float(np.sum(0.5 * (psd[1:] + psd[:-1]) * np.diff(axis)))  # trapezoid, Parseval
    if not variance <= MAX_RMS_HEIGHT ** 2:
        rms = math.sqrt(variance) if variance >= 0.0 else float("nan")
        raise RoughtracError(f"{what} implies an RMS height of {rms:.3g} m over its band, over the "
                             f"{MAX_RMS_HEIGHT:g} m of any road: a damaged or hostile frame")


def check_height_spread(heights: np.ndarray, what: str) -> None:
    """Refuse profile heights [m] whose RMS about their mean is over MAX_RMS_HEIGHT (or not finite)."""
    if heights.size < 2:
        return
    with np.errstate(all="ignore"):  # a glitch's 1e100 squared is inf, and refused below as such
        spread = float(np.std(heights))
    if not spread <= MAX_RMS_HEIGHT:
        raise RoughtracError(f"{what} vary by an RMS of {spread:.3g} m, over the {MAX_RMS_HEIGHT:g} m of any road: "
                             "a damaged or hostile input")


def check_efficiency(eta: float, eta_n: float, what: str) -> None:
    """Refuse η or η_n above 1, below −MAX_EFFICIENCY, or not finite."""
    for name, value in (("η", eta), ("η_n", eta_n)):
        if not -MAX_EFFICIENCY <= value <= 1.0:
            raise RoughtracError(f"{what}: {name} = {value:.6g} is physically impossible (a driven wheel gives at most "
                                 f"1 − s ≤ 1): not published")


def check_measured_slip(slip: float, what: str) -> None:
    """Refuse a measured slip below MIN_MEASURED_SLIP (the speed and the wheel speed disagree)."""
    if not slip >= MIN_MEASURED_SLIP:
        raise RoughtracError(f"{what}: slip {slip:.6g} means a ground speed over twice the wheel's rim speed: "
                             "odom and joint_states cannot both be right; not published")


def plausible_range(value: float) -> bool:
    """Whether a ranger reading [m] can be a distance to the ground under a vehicle."""
    return 0.0 <= value <= MAX_RANGE
