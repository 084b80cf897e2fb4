"""Spatial and temporal power spectral densities of road profiles (thesis ch. 2, 5; app. A).

Every PSD here is one-sided: S(Ω) in m³ (m² per c/m) over spatial frequency Ω [c/m],
S(f) in m²/Hz over temporal frequency f [Hz].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from .errors import RoughtracError, positive
from .profile import check_heights
from .spectrum import welch


@dataclass(frozen=True)
class PowerLawFit:
    """S(Ω) = Go·Ω^-n fitted over ``band`` [c/m] (eq. 2.6)."""

    go: float  # m³ at Ω = 1 c/m
    n: float  # slope
    band: tuple[float, float]  # c/m
    points: int

    def __call__(self, omega: np.ndarray) -> np.ndarray:
        """The fitted PSD [m³] at ``omega`` [c/m]."""
        return self.go * np.asarray(omega, dtype=float) ** (-self.n)


def spatial_psd(
    heights: np.ndarray,
    dx: float,
    segment: int | None = None,
    overlap: float = 0.5,
    detrend: str | bool = "linear",
) -> tuple[np.ndarray, np.ndarray]:
    """Welch estimate (Hann, density, one-sided) of a profile: (Ω [c/m], S [m³]).

    ``segment`` is the samples per segment (default: an eighth of the profile, at least 64,
    so about fifteen half-overlapping averages as the thesis averaged ten or more repeats).
    """
    h = check_heights(heights)
    positive("sample spacing dx", dx, "m")
    if not 0.0 <= overlap < 1.0:
        raise RoughtracError(f"segment overlap must be in [0, 1), got {overlap:g}")
    if segment is None:
        segment = min(h.size, max(64, h.size // 8))
    if not 8 <= segment <= h.size:
        raise RoughtracError(f"segment length must be 8..{h.size} samples, got {segment}")
    omega, psd = welch(h, 1.0 / dx, segment, int(overlap * segment), "hann", detrend if detrend else False)
    return omega, psd


def band_mask(omega: np.ndarray, band: tuple[float, float]) -> np.ndarray:
    """Boolean mask of ``omega`` inside the closed band [c/m], excluding Ω = 0."""
    lo, hi = band
    if not 0.0 < lo < hi:
        raise RoughtracError(f"band must satisfy 0 < low < high, got {lo:g}..{hi:g}")
    return (omega >= lo) & (omega <= hi) & (omega > 0.0)


def log_bands(omega: np.ndarray, psd: np.ndarray, band: tuple[float, float], per_decade: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Mean PSD in log-spaced bands over ``band`` [c/m]: (geometric centre Ω, mean S).

    Averaging before taking logs keeps the fit unbiased: the log of a noisy single Welch
    point is biased low (E[ln χ²] < ln E[χ²]), which would bias Go low by ~10 %.
    """
    omega = np.asarray(omega, dtype=float)
    psd = np.asarray(psd, dtype=float)
    mask = band_mask(omega, band)
    edges = np.logspace(np.log10(band[0]), np.log10(band[1]), max(2, int(np.ceil(per_decade * np.log10(band[1] / band[0])))) + 1)
    which = np.digitize(omega[mask], edges) - 1
    centres, means = [], []
    for i in range(edges.size - 1):
        sel = which == i
        if np.any(sel):
            centres.append(np.exp(np.mean(np.log(omega[mask][sel]))))
            means.append(np.mean(psd[mask][sel]))
    return np.asarray(centres), np.asarray(means)


def fit_power_law(omega: np.ndarray, psd: np.ndarray, band: tuple[float, float]) -> PowerLawFit:
    """Least-squares fit of log S = log Go − n·log Ω over ``band`` (eq. 2.6), on 1/10-decade band means."""
    x, y = log_bands(omega, psd, band)
    keep = y > 0.0
    if keep.sum() < 3:
        raise RoughtracError(f"fewer than 3 positive PSD bands in {band[0]:g}..{band[1]:g} c/m")
    slope, intercept = np.polyfit(np.log10(x[keep]), np.log10(y[keep]), 1)
    return PowerLawFit(go=float(10.0**intercept), n=float(-slope), band=(float(band[0]), float(band[1])), points=int(keep.sum()))


def band_variance(omega: np.ndarray, psd: np.ndarray) -> float:
    """∫ S dΩ [m²] by the rectangle rule of a uniform Welch grid (Parseval's side)."""
    omega = np.asarray(omega, dtype=float)
    step = omega[1] - omega[0] if omega.size > 1 else 0.0
    return float(np.sum(psd) * step)


def temporal_psd(omega: np.ndarray, spatial: np.ndarray, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Spatial PSD at speed V [m/s] as (f [Hz], S(f) [m²/Hz]): f = V·Ω, S(f) = S(Ω)/V."""
    positive("speed", speed, "m/s")
    return np.asarray(omega) * speed, np.asarray(spatial) / speed  # eqs. 2.3, 2.4


def power_law_temporal(go: float, n: float, speed: float | np.ndarray, f: np.ndarray) -> np.ndarray:
    """S_y1(f) = Go·V^(n−1)·f^(−n) [m²/Hz] (eq. 5.5)."""
    return go * np.asarray(speed) ** (n - 1.0) * np.asarray(f) ** (-n)
