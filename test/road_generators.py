"""Road profiles of a known ISO 8608 displacement PSD, made independently of roughtrac's own
random_profile, as public generators make them (ISO 8608 Annex-style sums of cosines and inverse
FFTs). Each takes (length [m], dx [m], Gd(n0) [m³], band [c/m], seed) and returns heights [m].
A sampled profile cannot carry frequencies above its Nyquist 1/(2 dx); like a profiler's
anti-alias filter, every generator stops there."""

from __future__ import annotations

import numpy as np

N0 = 0.1  # c/m


def displacement_psd(n: np.ndarray, gd: float, w: float = 2.0) -> np.ndarray:
    """Gd(n) = Gd(n0)·(n/n0)^-w [m³] (ISO 8608:2016)."""
    return gd * (n / N0) ** (-w)


def _top(band: tuple[float, float], dx: float) -> float:
    return min(band[1], 0.5 / dx)


def cosine_sum(length: float, dx: float, gd: float, band: tuple[float, float], seed: int, w: float = 2.0) -> np.ndarray:
    """Σ √(2 Gd(n_i) Δn) cos(2π n_i x + φ_i): one cosine per Δn = 1/L slot at a random frequency
    inside it (not on the FFT grid) and a random phase, evaluated directly."""
    rng = np.random.default_rng(seed)
    dn = 1.0 / length
    slots = np.arange(band[0], _top(band, dx), dn)
    n = slots + rng.uniform(0.0, dn, slots.size)
    n = n[n <= _top(band, dx)]
    amplitude = np.sqrt(2.0 * displacement_psd(n, gd, w) * dn)
    phase = rng.uniform(0.0, 2.0 * np.pi, n.size)
    count = int(round(length / dx))
    # The same sum, evaluated as Re Σ a e^{iφ} e^{2πi n x}, with x = (block start + j dx): a matrix
    # product of (blocks × cosines)·(cosines × samples in a block): tens of times faster than a
    # cosine per (n, x) pair (18 s for 1000 m at 1 cm), and equal to it within 1e-12 of the RMS.
    block = 1024
    starts = np.arange(0, count, block) * dx
    within = np.exp(2j * np.pi * n[:, None] * (np.arange(block) * dx)[None, :])
    head = amplitude * np.exp(1j * phase) * np.exp(2j * np.pi * starts[:, None] * n[None, :])
    return (head @ within).real.ravel()[:count]


def inverse_fft(length: float, dx: float, gd: float, band: tuple[float, float], seed: int, w: float = 2.0) -> np.ndarray:
    """The inverse real FFT of amplitudes √(Gd(n_k)·Δn/2) with random phases, zero outside the band."""
    rng = np.random.default_rng(seed)
    count = int(round(length / dx))
    n = np.fft.rfftfreq(count, dx)
    inside = (n >= band[0]) & (n <= _top(band, dx)) & (n > 0)
    spectrum = np.zeros(n.size, dtype=complex)
    spectrum[inside] = np.sqrt(displacement_psd(n[inside], gd, w) * n[1] / 2.0) * np.exp(2j * np.pi * rng.random(np.count_nonzero(inside)))
    return np.fft.irfft(spectrum * count, n=count)


def shaped_noise(length: float, dx: float, gd: float, band: tuple[float, float], seed: int, w: float = 2.0) -> np.ndarray:
    """White Gaussian noise filtered by √(Gd(n)/(2 dx)): a Gaussian road, random amplitudes too."""
    rng = np.random.default_rng(seed)
    count = int(round(length / dx))
    n = np.fft.rfftfreq(count, dx)
    inside = (n >= band[0]) & (n <= _top(band, dx)) & (n > 0)
    gain = np.zeros(n.size)
    gain[inside] = np.sqrt(displacement_psd(n[inside], gd, w) / (2.0 * dx))  # unit white noise has PSD 2·dx
    return np.fft.irfft(np.fft.rfft(rng.standard_normal(count)) * gain, n=count)
