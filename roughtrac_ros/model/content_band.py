"""The band a profile really holds (ISO 8608:2016 fits only there; README "Roads").

Real profiles are band-limited: a generator synthesises only its band, a profiler high-passes the
long waves and low-passes before sampling, a sensor adds a white noise floor. Outside the band a
Welch PSD holds window leakage or noise, and a line fitted through it misreads the road by
decades. Each band of a profile's PSD is tested four ways:

* **leakage**: the Hann estimate against a Blackman-Harris one (sidelobes -92 dB against -31 dB).
  Real content reads the same through any window; where the two differ by more than 3×, the Hann
  estimate holds another band's leakage, not content here.
* **noise floor**: when the top octave below Nyquist is flat (a road keeps falling with n), its
  median is a white floor, and a band within 10× of it is not road.
* **filter roll-off**: end bands more than 3 standard errors below the straight line of the others:
  an anti-alias or smoothing filter at the high end, a long-wave (high-pass) filter at the low end.
* **resolution**: the two lowest bins of a segment (DC and its neighbour) are never content.

The content band is the longest run of bands that pass every test; what cut it, on each side, is
reported in words.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import RoughtracError
from .octave import Bands, band_means
from .spectrum import welch

LEAKAGE_RATIO = 3.0  # Hann/Blackman-Harris disagreement beyond which a band is leakage
FLOOR_MARGIN = 10.0  # a band must stand this far above a noise floor to count as road
FLAT_SLOPE = 0.5  # |slope| of a flat top octave: a white floor, not a road
SIGNIFICANT = 3.0  # standard errors below the road's line at which an end band is a filter's, not road
FIRST_BIN = 2  # bins below this (DC and its neighbour) hold the detrend and the window's main lobe


@dataclass(frozen=True)
class Spectrum:
    """A profile's Welch PSD (Hann) and what it took: segment, averages, degrees of freedom per bin."""

    omega: np.ndarray  # c/m
    psd: np.ndarray  # m³
    check: np.ndarray  # the Blackman-Harris estimate on the same bins
    segment: int  # samples
    segments: int
    dx: float  # m
    dof_per_bin: float

    @property
    def segment_length(self) -> float:
        """Length of one Welch segment [m]."""
        return self.segment * self.dx


def segment_for(samples: int) -> int:
    """Welch segment [samples]: a quarter of a long profile (seven half-overlapping averages), a
    single 1024-sample periodogram for a short one (the thesis's lab records), never more than all."""
    return min(samples, max(samples // 4, 1024))


def profile_spectrum(heights: np.ndarray, dx: float, segment: int | None = None) -> Spectrum:
    """Hann and Blackman-Harris Welch PSDs of a profile (linear detrend per segment, 50 % overlap)."""
    seg = segment or segment_for(heights.size)
    if not 16 <= seg <= heights.size:
        raise RoughtracError(f"segment length must be 16..{heights.size} samples, got {seg}")
    omega, hann = welch(heights, 1.0 / dx, seg, seg // 2, "hann", "linear")
    _, bh = welch(heights, 1.0 / dx, seg, seg // 2, "blackmanharris", "linear")
    count = (heights.size - seg // 2) // (seg - seg // 2) if seg < heights.size else 1
    # Half-overlapping Hann segments are 17 % correlated: about 0.9 of their nominal 2 per average.
    dof = 2.0 * count * (0.9 if count > 1 else 1.0)
    return Spectrum(omega, hann, bh, seg, count, dx, dof)


class NoContent(RoughtracError):
    """No band of a profile's PSD holds road: all of it is leakage, noise or a filter's."""


@dataclass(frozen=True)
class ContentBand:
    """The band a profile holds [c/m], its band means, and why it is narrower than resolvable."""

    low: float
    high: float
    bands: Bands  # the bands inside low..high
    all_bands: Bands  # every band with bins (for plots and reports)
    content: np.ndarray  # per band of all_bands: True where it passed every test
    reasons: tuple[str, ...]


def content_band(spectrum: Spectrum, kind: str = "third", ceiling: float | None = None,
                 exclude: np.ndarray | None = None) -> ContentBand:
    """The longest run of bands that hold road, not leakage, noise or a filter's roll-off;
    ``ceiling`` [c/m] caps it (e.g. the Nyquist frequency of the raw samples of a resampled profile);
    ``exclude`` masks bins out of the band means (a periodic component's main lobe)."""
    keep = np.arange(spectrum.omega.size) >= FIRST_BIN
    if ceiling is not None:
        keep &= spectrum.omega <= ceiling
    if exclude is not None:
        keep &= ~exclude
    omega, psd = spectrum.omega[keep], spectrum.psd[keep]
    if omega.size < 2:
        raise RoughtracError("the profile is too short or too coarse: fewer than 2 usable PSD bins")
    bands = band_means(omega, psd, spectrum.dof_per_bin, kind)
    check = band_means(omega, spectrum.check[keep], spectrum.dof_per_bin, kind).mean
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where((bands.mean > 0) & (check > 0), bands.mean / check, 0.0)
    leak = ~(np.abs(np.log(np.where(ratio > 0, ratio, 1e-300))) < np.log(LEAKAGE_RATIO))
    floor_level = _noise_floor(omega, psd, float(omega[-1]))
    floor = bands.mean < FLOOR_MARGIN * floor_level if floor_level > 0 else np.zeros(len(bands), dtype=bool)
    good = ~(leak | floor) & (bands.mean > 0)
    run = _longest_run(good)
    if run is None:
        raise NoContent("no band of the profile's PSD holds road content (all leakage or noise)")
    roll_off, high_pass = _filtered_ends(bands, run)
    reasons_at = [("window leakage (the profile holds nothing there)", leak), ("the noise floor", floor),
                  ("the road's spectrum ends: a cut-off or a filter's roll-off (the PSD falls away below the road's line)", roll_off),
                  ("a long-wave (high-pass) filter (the PSD falls away below the road's line)", high_pass)]
    good &= ~(roll_off | high_pass)
    run = _longest_run(good)
    if run is None:
        raise NoContent("no band of the profile's PSD holds road content (all leakage, noise or filter)")
    i, j = run
    reasons: list[str] = []
    resolved_low = FIRST_BIN / spectrum.segment_length
    if i > 0:
        why = next((text for text, flags in reasons_at if flags[i - 1]), "a gap in the content")
        reasons.append(f"below {bands.low[i]:.3g} c/m: {why}")
    else:
        reasons.append(f"below {bands.low[i]:.3g} c/m: not resolved by {spectrum.segment_length:.3g} m segments "
                       f"(longest wavelength {1 / resolved_low:.3g} m)")
    if j < len(bands) - 1:
        why = next((text for text, flags in reasons_at if flags[j + 1]), "a gap in the content")
        reasons.append(f"above {bands.high[j]:.3g} c/m: {why}")
    else:
        top = "the raw samples' Nyquist frequency" if ceiling is not None and ceiling < spectrum.omega[-1] else \
            f"Nyquist ({spectrum.omega[-1]:.3g} c/m at {spectrum.dx:g} m spacing)"
        reasons.append(f"above {min(bands.high[j], omega[-1]):.3g} c/m: {top}")
    inside = np.zeros(len(bands), dtype=bool)
    inside[i:j + 1] = True
    return ContentBand(float(bands.low[i]), float(min(bands.high[j], omega[-1])), bands.select(inside), bands, good,
                       tuple(reasons))


def _noise_floor(omega: np.ndarray, psd: np.ndarray, nyquist: float) -> float:
    """The median PSD of the top octave if that octave is flat (a white floor), else 0."""
    top = omega >= nyquist / 2.0
    if np.count_nonzero(top) < 8:
        return 0.0
    x, y = np.log(omega[top]), np.log(np.maximum(psd[top], 1e-300))
    slope = np.polyfit(x, y, 1)[0]
    return float(np.median(psd[top])) if abs(slope) < FLAT_SLOPE else 0.0


def _filtered_ends(bands: Bands, run: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(roll-off, high-pass) flags: end bands of ``run`` that lie significantly (SIGNIFICANT standard
    errors) below the straight line of the bands between them, trimmed one at a time, the worst
    end first, refitting after each: a trimmed end no longer tilts the line that judges the rest."""
    from .octave import ROAD_SCATTER, free_line

    roll_off = np.zeros(len(bands), dtype=bool)
    high_pass = np.zeros(len(bands), dtype=bool)
    i, j = run
    error = np.sqrt(2.0 / bands.dof + ROAD_SCATTER**2)
    while j - i >= 4:
        core = np.zeros(len(bands), dtype=bool)
        core[i:j + 1] = True
        level, slope = free_line(bands.select(core), 1.0)
        z = (np.log(np.maximum(bands.mean, 1e-300)) - (np.log(level) - slope * np.log(bands.centre))) / error
        if min(z[i], z[j]) >= -SIGNIFICANT:
            break
        if z[i] < z[j]:
            high_pass[i] = True
            i += 1
        else:
            roll_off[j] = True
            j -= 1
    return roll_off, high_pass


def _longest_run(flags: np.ndarray) -> tuple[int, int] | None:
    best: tuple[int, int] | None = None
    start = None
    for k, ok in enumerate(list(flags) + [False]):
        if ok and start is None:
            start = k
        elif not ok and start is not None:
            if best is None or k - start > best[1] - best[0] + 1:
                best = (start, k - 1)
            start = None
    return best
