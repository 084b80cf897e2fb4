"""Road height profiles on a uniform distance grid: generation, loading, RMS (thesis ch. 2, app. A)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from scipy import signal

from .errors import RoughtracError, positive


def detrended(heights: np.ndarray) -> np.ndarray:
    """Heights [m] with their least-squares line removed (app. B.3)."""
    return signal.detrend(np.asarray(heights, dtype=float), type="linear")


def profile_rms(heights: np.ndarray, detrend: bool = True) -> float:
    """RMS height [m] of a profile, about its linear trend unless ``detrend`` is False."""
    h = check_heights(heights)
    h = detrended(h) if detrend else h - h.mean()
    return float(np.sqrt(np.mean(h * h)))


def check_heights(heights: object, name: str = "profile") -> np.ndarray:
    """Return a 1-D float array of at least 8 finite heights, or raise naming the problem."""
    try:
        h = np.asarray(heights, dtype=float)
    except (TypeError, ValueError) as exc:
        raise RoughtracError(f"{name} is not numeric") from exc
    if h.ndim != 1:
        raise RoughtracError(f"{name} must be one column of heights, got shape {h.shape}")
    if h.size < 8:
        raise RoughtracError(f"{name} needs at least 8 heights, got {h.size}")
    bad = np.flatnonzero(~np.isfinite(h))
    if bad.size:
        raise RoughtracError(f"{name} has a non-finite height at sample {bad[0]}")
    return h


def random_profile(
    length: float,
    dx: float,
    go: float,
    n: float,
    seed: int | None = 0,
    band: tuple[float, float] | None = None,
) -> np.ndarray:
    """Gaussian random heights [m] whose one-sided PSD is Go·Ω^-n [m³] inside ``band`` [c/m].

    Spectral synthesis: each FFT bin gets a complex Gaussian coefficient whose mean power is
    S(Ω_k)·ΔΩ, so the variance is ∫ S dΩ over the band (eq. 2.6, Parseval). Outside ``band``
    (default: from the lowest resolvable frequency to Nyquist) the spectrum is zero.
    """
    positive("profile length", length, "m")
    positive("sample spacing dx", dx, "m")
    positive("roughness Go", go, "m³")
    count = int(round(length / dx))
    if count < 8:
        raise RoughtracError(f"profile of {length:g} m at dx {dx:g} m has fewer than 8 samples")
    omega = np.fft.rfftfreq(count, d=dx)
    d_omega = omega[1]
    lo, hi = band if band is not None else (d_omega, omega[-1])
    if not 0.0 < lo < hi:
        raise RoughtracError(f"profile band must satisfy 0 < low < high, got {lo:g}..{hi:g} c/m")
    inside = (omega >= lo) & (omega <= hi) & (omega > 0.0)
    psd = np.zeros_like(omega)
    psd[inside] = go * omega[inside] ** (-n)  # eq. 2.6
    rng = np.random.default_rng(seed)
    # irfft(N·c) puts a cosine of amplitude 2|c_k| in bin k, whose variance 2|c_k|² must be
    # S(Ω_k)·ΔΩ: so E|c_k|² = S·ΔΩ/2, i.e. each of the two Gaussian parts has variance S·ΔΩ/4.
    coeff = (rng.standard_normal(omega.size) + 1j * rng.standard_normal(omega.size)) * np.sqrt(psd * d_omega / 4.0)
    if count % 2 == 0:
        # The Nyquist bin is real and appears once: its variance c² must be S·ΔΩ.
        coeff[-1] = rng.standard_normal() * np.sqrt(psd[-1] * d_omega)
    return np.fft.irfft(coeff * count, n=count)


def sine_profile(length: float, dx: float, amplitude: float, wavelength: float, phase: float = 0.0) -> np.ndarray:
    """Heights [m] of h·sin(2πx/λ + phase) with h half the peak-to-peak amplitude (eq. D.2.2)."""
    positive("profile length", length, "m")
    positive("sample spacing dx", dx, "m")
    positive("sine amplitude", amplitude, "m")
    positive("sine wavelength", wavelength, "m")
    x = np.arange(int(round(length / dx))) * dx
    return amplitude * np.sin(2.0 * np.pi * x / wavelength + phase)


def load_profile(path: str | Path, dx: float | None = None) -> tuple[np.ndarray, float]:
    """Read heights [m] from a CSV (one column, or x,y columns) or NPY file; return (heights, dx [m])."""
    path = Path(path)
    if not path.is_file():
        raise RoughtracError(f"profile file {path} does not exist")
    if path.suffix.lower() == ".npy":
        try:
            data = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise RoughtracError(f"profile file {path} is not a readable NPY array: {exc}") from exc
        if data.dtype.kind not in "fiu":
            raise RoughtracError(f"profile file {path} holds {data.dtype} values, not numbers")
    else:
        data = _read_csv(path)
    data = np.asarray(data, dtype=float)
    if data.ndim == 2 and data.shape[1] == 1:
        data = data[:, 0]
    if data.ndim == 2 and data.shape[1] == 2:
        x, heights = data[:, 0], data[:, 1]
        step = np.diff(x)
        if step.size == 0 or np.any(step <= 0) or np.ptp(step) > 1e-6 * abs(step.mean()):
            raise RoughtracError(f"profile file {path}: the x column must be uniformly increasing")
        if dx is not None and abs(dx - step.mean()) > 1e-6 * dx:
            raise RoughtracError(f"profile file {path}: --dx {dx:g} m disagrees with the x column ({step.mean():g} m)")
        dx = float(step.mean())
    elif data.ndim == 1:
        heights = data
    else:
        raise RoughtracError(f"profile file {path} must have one column (heights) or two (x, height), got {data.shape}")
    if dx is None:
        raise RoughtracError(f"profile file {path} has no x column: give the sample spacing with --dx")
    positive("sample spacing dx", dx, "m")
    return check_heights(heights, f"profile file {path}"), float(dx)


def _read_csv(path: Path) -> list[list[float]]:
    rows: list[list[float]] = []
    width = None
    try:
        with path.open(newline="") as handle:
            for number, row in enumerate(csv.reader(handle), start=1):
                cells = [c.strip() for c in row if c.strip() != ""]
                if not cells or cells[0].startswith("#"):
                    continue
                try:
                    values = [float(c) for c in cells]
                except ValueError:
                    if not rows and number == 1:
                        continue  # a header line
                    raise RoughtracError(f"profile file {path} line {number}: non-numeric value in {row!r}") from None
                if width is None:
                    width = len(values)
                elif len(values) != width:
                    raise RoughtracError(
                        f"profile file {path} line {number}: {len(values)} columns where earlier lines have {width}"
                    )
                rows.append(values)
    except UnicodeDecodeError as exc:
        raise RoughtracError(f"profile file {path} is not text: {exc}") from exc
    if not rows:
        raise RoughtracError(f"profile file {path} holds no heights")
    return rows
