"""Time-domain check of the frequency-domain prediction (docs/MODEL.md §5; thesis eqs. 3.1, 4.19, 4.30).

A random profile of known PSD is rolled over at constant speed: the rectangular envelope is a
moving average over the contact length (eq. 3.1), the 1-DOF base-excited tyre (eq. 4.30) is
integrated in time, and DBP(t) is evaluated from the *nonlinear* eq. 4.19. No transfer
function or PSD of the prediction path is used, so agreement is an independent check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from .errors import RoughtracError, positive
from .profile import random_profile, sine_profile
from .response import FrequencyBand
from .road import PowerLawRoad, SineRoad
from .traction import OperatingPoint, drawbar_coefficients, wheel_speed
from .tyre import Tyre, TyreState

SETTLE = 10.0  # s discarded while the start-up transient decays (ζω_n·10 s ≫ 1)


@dataclass(frozen=True)
class Simulation:
    """Time series of one run and their statistics."""

    t: np.ndarray  # s
    y1: np.ndarray  # road height under the contact centre, m
    y2: np.ndarray  # enveloped (filtered) profile, m
    z: np.ndarray  # y2 − y3, m
    zdot: np.ndarray  # m/s
    dbp: np.ndarray  # nonlinear eq. 4.19, N
    dbp_linear: np.ndarray  # equivalent-linear eq. 4.21, N
    load: np.ndarray  # contact load mg + c_T ż + k_T z of eq. 4.18, N (negative: the wheel would lift off)
    torque: float  # N·m
    omega: float  # rad/s
    speed: float  # m/s

    @property
    def zdot_ms(self) -> float:
        """E[ż²] [m²/s²] over the run."""
        return float(np.mean(self.zdot**2))

    @property
    def dbp_mean(self) -> float:
        """Mean of the nonlinear DBP(t) [N]."""
        return float(np.mean(self.dbp))

    @property
    def dbp_std(self) -> float:
        """Standard deviation of the nonlinear DBP(t) [N]."""
        return float(np.std(self.dbp))

    @property
    def dbp_linear_std(self) -> float:
        """Standard deviation of ε2 ż + ε3 z [N], the part the PSD path predicts."""
        return float(np.std(self.dbp_linear))

    @property
    def lift_off_fraction(self) -> float:
        """Share [1] of the samples whose contact load is negative."""
        return float(np.mean(self.load < 0.0))

    @property
    def eta_n(self) -> float:
        """Nominal tractive efficiency of the run (eq. 4.36)."""
        return (self.dbp_mean - self.dbp_std) * self.speed / (self.torque * self.omega)


def moving_average(y1: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean of the piecewise-linear y1 over ``window`` intervals, and its slope per interval.

    Returns (y2, Δy2/Δsample) for the windows starting at each sample: the average over
    [x, x + 2d] of a profile and its derivative (y1(x + 2d) − y1(x))/2d (eq. 3.1).
    """
    csum = np.concatenate(([0.0], np.cumsum(0.5 * (y1[1:] + y1[:-1]))))
    y2 = (csum[window:] - csum[:-window]) / window
    slope = (y1[window:] - y1[:-window]) / window
    return y2, slope


def simulation_samples(op: OperatingPoint, tyre: Tyre, duration: float) -> float:
    """Samples [1] a simulation of ``duration`` [s] at ``op`` holds (32 per contact length)."""
    state = tyre.at(float(op.pressure))
    dx = 2.0 * float(state.half_contact) / 32
    return (float(op.speed) * (duration + SETTLE) + 4.0 * float(state.half_contact)) / dx


def simulate(
    road: PowerLawRoad | SineRoad,
    op: OperatingPoint,
    tyre: Tyre | None = None,
    duration: float = 600.0,
    seed: int = 0,
    band: FrequencyBand | None = None,
    samples_per_contact: int = 32,
) -> Simulation:
    """Roll the tyre over ``road``: a random profile of its PSD band-limited to ``band`` at the speed,
    or its sine wave (with a seeded random phase)."""
    tyre = tyre or Tyre()
    band = band or FrequencyBand()
    positive("duration", duration, "s")
    speed = float(positive("speed", op.speed, "m/s"))
    state: TyreState = tyre.at(float(op.pressure))
    half = float(state.half_contact)
    dx = 2.0 * half / samples_per_contact
    length = speed * (duration + SETTLE) + 4.0 * half
    if length / dx > 5e7:
        raise RoughtracError(f"simulation of {length:.0f} m at {dx:.2g} m steps is too long; shorten the duration")
    if isinstance(road, SineRoad):
        phase = float(np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi))
        y1 = sine_profile(length, dx, road.amplitude, road.wavelength, phase=phase)
    else:
        y1 = random_profile(length, dx, road.go, road.n, seed=seed, band=(band.low / speed, band.high / speed))
    y2, slope = moving_average(y1, samples_per_contact)
    dt = dx / speed
    y2dot = slope / dt
    y3, y3dot = _base_excited(state, y2, y2dot, dt)
    z, zdot = y2 - y3, y2dot - y3dot
    keep = slice(int(SETTLE / dt), None)
    torque = float(op.drive_torque())
    omega = float(wheel_speed(speed, state.rolling_radius, float(op.slip)))
    coeff = drawbar_coefficients(torque, omega, speed, state)
    c, k, q, ro = float(state.damping), float(state.stiffness), float(state.contact_coefficient), state.outer_radius
    load = c * zdot + k * z + state.load  # N of eq. 4.18
    dbp = torque / ro * (1.0 + (q / ro) ** 2 * load / 8.0) - float(state.recovery) * c / speed * (
        zdot**2 + (q * omega) ** 2 * load / 12.0
    )  # eq. 4.19, first line
    linear = float(coeff.eps2) * zdot + float(coeff.eps3) * z  # eq. 4.27
    t = np.arange(y2.size) * dt
    return Simulation(
        t=t[keep],
        y1=y1[: y2.size][keep],
        y2=y2[keep],
        z=z[keep],
        zdot=zdot[keep],
        dbp=dbp[keep],
        dbp_linear=linear[keep],
        load=load[keep],
        torque=torque,
        omega=omega,
        speed=speed,
    )


def _base_excited(state: TyreState, y2: np.ndarray, y2dot: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Axle motion y3, ẏ3 of m ÿ3 + c(ẏ3 − ẏ2) + k(y3 − y2) = 0 (eq. 4.30), inputs linear between samples."""
    m, c, k = state.mass, float(state.damping), float(state.stiffness)
    a = np.array([[0.0, 1.0], [-k / m, -c / m]])
    b = np.array([[0.0, 0.0], [k / m, c / m]])
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, np.eye(2), np.zeros((2, 2))), dt, method="foh")
    outputs = np.zeros((2, y2.size))
    for i, u in enumerate((y2, y2dot)):
        num, den = signal.ss2tf(ad, bd, cd, dd, input=i)
        for j in range(2):
            outputs[j] += signal.lfilter(num[j], den, u)
    return outputs[0], outputs[1]
