"""A tyre's pressure laws fitted to its own tests, as the thesis calibrated its tyre (§6.3).

* static load–deflection at several pressures: N = k_T(P)·D (eq. 6.1) with k_T = a + b·P
  (eq. 6.2), fitted at once to every point as N = a·D + b·(P·D);
* footprint length against load: 2d = q(P)·√N with q = c·log10 P + d (eq. 6.3), fitted as
  2d = c·(√N·log10 P) + d·√N;
* drop tests (free vibration after release): per pressure, the logarithmic decrement δ of the
  successive peaks gives ζ = δ/√(4π² + δ²) and the period f_d, so f_n = f_d/√(1 − ζ²)
  (Fig. 6.3.8); then ζ = e·log10 P + f (eq. 6.4) by least squares over the pressures.

Each fit is ordinary least squares, with the coefficients' standard errors from the residual
variance and 95 % confidence intervals from Student's t; residuals are kept for the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import RoughtracError

CONFIDENCE = 0.95


@dataclass(frozen=True)
class LinearFit:
    """y = X·β by least squares: β, standard errors, 95 % intervals, residuals."""

    names: tuple[str, ...]
    coefficients: np.ndarray
    standard_errors: np.ndarray
    residuals: np.ndarray
    dof: int

    @property
    def intervals(self) -> np.ndarray:
        """95 % confidence intervals, one (low, high) row per coefficient."""
        from scipy.stats import t

        half = t.ppf(0.5 + CONFIDENCE / 2.0, self.dof) * self.standard_errors
        return np.column_stack((self.coefficients - half, self.coefficients + half))

    @property
    def rms(self) -> float:
        """RMS of the residuals [units of y]."""
        return float(np.sqrt(np.mean(self.residuals**2)))

    def report(self) -> dict[str, object]:
        """What the tyre file records of this fit."""
        return {"points": int(self.residuals.size), "residual_rms": self.rms,
                **{n: {"value": float(v), "standard_error": float(s), "ci95": [float(lo), float(hi)]}
                   for n, v, s, (lo, hi) in zip(self.names, self.coefficients, self.standard_errors, self.intervals)}}


def least_squares(design: np.ndarray, y: np.ndarray, names: tuple[str, ...], what: str) -> LinearFit:
    """Ordinary least squares of ``y`` on the columns of ``design``."""
    n, k = design.shape
    if n <= k:
        raise RoughtracError(f"{what}: {n} points cannot fit {k} coefficients with any confidence (need more than {k})")
    beta, _, rank, _ = np.linalg.lstsq(design, y, rcond=None)
    if rank < k:
        raise RoughtracError(f"{what}: the points do not determine the coefficients (all at one pressure?)")
    residuals = y - design @ beta
    dof = n - k
    sigma2 = float(residuals @ residuals) / dof
    covariance = sigma2 * np.linalg.inv(design.T @ design)
    return LinearFit(names, beta, np.sqrt(np.diag(covariance)), residuals, dof)


def fit_stiffness(pressure: np.ndarray, load: np.ndarray, deflection: np.ndarray) -> LinearFit:
    """a [N/m] and b [N/m/Pa] of k_T = a + b·P from static tests N = k_T(P)·D (eqs. 6.1-6.2)."""
    p, n, d = (np.asarray(x, dtype=float) for x in (pressure, load, deflection))
    return least_squares(np.column_stack((d, p * d)), n, ("a", "b"), "load-deflection")


def fit_contact(pressure: np.ndarray, load: np.ndarray, length: np.ndarray) -> LinearFit:
    """c and d [m/N^0.5] of q = c·log10 P + d from footprint lengths 2d = q(P)·√N (eq. 6.3)."""
    p, n, length_ = (np.asarray(x, dtype=float) for x in (pressure, load, length))
    root = np.sqrt(n)
    return least_squares(np.column_stack((root * np.log10(p), root)), length_, ("c", "d"), "footprint")


@dataclass(frozen=True)
class Decay:
    """One free-vibration record: its peaks and what they give."""

    pressure: float  # Pa
    damping_ratio: float  # ζ
    damped_frequency: float  # f_d, Hz
    peaks: np.ndarray  # the successive swings h_j (peak to trough) used, m
    decrement: float  # δ per period
    decrement_error: float  # its standard error

    @property
    def natural_frequency(self) -> float:
        """f_n = f_d/√(1 − ζ²) [Hz]."""
        return self.damped_frequency / math.sqrt(1.0 - self.damping_ratio**2)


def decay_of(t: np.ndarray, x: np.ndarray, pressure: float, floor: float = 0.05) -> Decay:
    """ζ and f_d of one drop-test record (time [s], displacement [m] about any offset).

    The record's median is about its rest position; its dominant period (its spectrum's peak)
    sets how far apart zero crossings about it must be,
    so that noise about zero adds none. Between two crossings lies one extremum; a parabola
    fitted by least squares to the samples about it (a twelfth of a period either side) gives its
    time and height with the noise averaged down. Successive extrema differ by h_j, which falls
    by e^(−δ/2) per half period whatever the rest position, so ln h_j against j by least squares
    has slope −δ/2 (the log decrement of Fig. 6.3.8, over half periods); the extrema times give
    the period. Differences below ``floor`` × the first are left out (noise dominates them)."""
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    where = f"drop test at {pressure / 1e3:g} kPa"
    if t.size < 20 or t.size != x.size or np.any(np.diff(t) <= 0.0) or not np.all(np.isfinite(x)):
        raise RoughtracError(f"{where}: time must increase over at least 20 samples, one finite displacement each")
    dt = float(np.median(np.diff(t)))
    x = x - np.median(x)  # about the rest position, roughly (a decaying swing is symmetric about it): only crossings use it
    spectrum = np.abs(np.fft.rfft(x - x.mean()))  # no taper: the decay is at the start, where one would vanish
    spectrum[0] = 0.0
    per_period = x.size / max(int(np.argmax(spectrum)), 1)  # samples
    sign = np.signbit(x)
    crossings: list[int] = []
    for change in np.flatnonzero(sign[1:] != sign[:-1]) + 1:
        if not crossings or int(change) - crossings[-1] >= 0.3 * per_period:
            crossings.append(int(change))
    bounds = [0, *crossings]  # the swing after the last crossing is cut off by the record's end: not used
    half = max(1, int(per_period / 12))
    times, values = [], []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        if hi - lo < 3:
            continue
        i = lo + int(np.argmax(np.abs(x[lo:hi])))
        if (i == lo and lo > 0) or i == hi - 1:
            continue  # at a segment's edge: not a turning point (the release at t = 0 is one)
        a, b = max(i - half, 0), min(i + half + 1, int(x.size))
        if b - a < 3:
            continue
        u = t[a:b] - t[i]
        c2, c1, c0 = np.polyfit(u, x[a:b], 2)
        at = -c1 / (2.0 * c2) if c2 != 0.0 and abs(c1 / (2.0 * c2)) < half * dt else 0.0
        times.append(t[i] + at)
        values.append(c0 + c1 * at + c2 * at * at)
    h = np.abs(np.diff(values))
    if h.size == 0:
        raise RoughtracError(f"{where}: no oscillation found")
    keep = np.flatnonzero(h < floor * h[0])
    n = int(keep[0]) if keep.size else h.size
    if n < 3:
        raise RoughtracError(f"{where}: fewer than 3 half periods above {floor:.0%} of the first swing; "
                             "record longer, or with less noise")
    j = np.arange(n, dtype=float)
    fit = least_squares(np.column_stack((np.ones_like(j), -j)), np.log(h[:n]), ("ln_h0", "half_delta"), where)
    delta, err = 2.0 * float(fit.coefficients[1]), 2.0 * float(fit.standard_errors[1])
    if delta <= 0.0:
        raise RoughtracError(f"{where}: the swings do not decay")
    period = 2.0 * float(np.polyfit(np.arange(n + 1, dtype=float), np.asarray(times[: n + 1]), 1)[0])
    return Decay(pressure, delta / math.sqrt(4.0 * math.pi**2 + delta**2), 1.0 / period, h[:n], delta, err)


@dataclass(frozen=True)
class DampingFit:
    """ζ = e·log10 P + f over the drop tests, and the tests themselves."""

    fit: LinearFit
    decays: list[Decay] = field(default_factory=list)


def fit_damping(records: dict[float, tuple[np.ndarray, np.ndarray]]) -> DampingFit:
    """e and f of ζ = e·log10 P + f (eq. 6.4) from drop-test records {P [Pa]: (t [s], x [m])}."""
    decays = [decay_of(t, x, p) for p, (t, x) in sorted(records.items())]
    if len(decays) < 3:
        raise RoughtracError(f"drop tests: {len(decays)} pressures cannot fit ζ = e·log10 P + f with any confidence "
                             "(need 3 or more)")
    p = np.array([d.pressure for d in decays])
    zeta = np.array([d.damping_ratio for d in decays])
    return DampingFit(least_squares(np.column_stack((np.log10(p), np.ones_like(p))), zeta, ("e", "f"), "drop tests"), decays)
