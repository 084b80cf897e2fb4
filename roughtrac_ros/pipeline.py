"""The graph's four stages as plain functions on frames (no ROS): what each node, and the
offline replay, does to a frame. profile → envelope → response → traction.

The profile frame is laid on Ω_k = f_k/V of the band grid, so that after enveloping and the
speed change of variables (eqs. 2.3-2.4) the response lands exactly on the band's f_k and
the efficiency estimator integrates without interpolating.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frames import Frame, new_header, state_frame, table_frame
from .model import iso8608
from .model.envelope import Envelope
from .model.errors import RoughtracError, positive
from .model.profile import profile_rms
from .model.psd import fit_power_law, spatial_psd
from .model.response import FrequencyBand, trapezoid_weights, vertical_gain_sq
from .model.road import PowerLawRoad, RandomRoad, Road, SineRoad, SmoothRoad, TabulatedRoad
from .model.traction import OperatingPoint, Prediction, traction_from_response
from .model.tyre import Tyre

RESONANCE_BAND = 0.15  # |V/λ − f_n| / f_n inside which we warn of vertical resonance


LINE_EXCESS = 10.0  # a Welch bin this many times above the fit is a periodic component
LINE_HALF_WIDTH = 3  # bins either side of its peak that hold its power (Hann main lobe and leakage)


@dataclass(frozen=True)
class RoadInfo:
    """What the profile stage knows about the road: a broadband PSD plus spectral lines."""

    road: SmoothRoad | RandomRoad  # a sine's line is in ``lines``: the road itself is smooth
    go: float = 0.0
    n: float = 0.0
    gd_n0: float = 0.0
    iso_class: int = -1
    rms: float = 0.0
    measured: tuple[float, float] = (0.0, 0.0)
    dominant_wavelength: float = 0.0
    lines: tuple[tuple[float, float], ...] = ()  # (Ω [c/m], variance [m²]) of periodic components

    def header_fields(self) -> dict[str, float]:
        """Road fields of a frame header."""
        return {"road_go": self.go, "road_n": self.n, "gd_n0": self.gd_n0, "iso_class": self.iso_class,
                "profile_rms": self.rms, "measured_low": self.measured[0], "measured_high": self.measured[1],
                "dominant_wavelength": self.dominant_wavelength}


def analytic_road_info(road: Road) -> RoadInfo:
    """RoadInfo of a road given by its parameters."""
    if isinstance(road, PowerLawRoad):
        gd = iso8608.gd_of_power_law(road.go, road.n)
        return RoadInfo(road, go=road.go, n=road.n, gd_n0=gd, iso_class=iso8608.CLASSES.index(iso8608.classify(gd)))
    if isinstance(road, SineRoad):
        return RoadInfo(SmoothRoad(), rms=road.amplitude / np.sqrt(2.0), dominant_wavelength=road.wavelength,
                        lines=((1.0 / road.wavelength, road.amplitude**2 / 2.0),))
    return RoadInfo(road)


def measured_road_info(heights: np.ndarray, dx: float, fit_band: tuple[float, float] | None = None,
                       spacing: float | None = None) -> RoadInfo:
    """Welch PSD of a profile window, its fit and class; the fit extends the PSD outside the measured band.

    A bin more than LINE_EXCESS above the fit is taken as a periodic component (a sine or a
    washboard): its power over the main lobe becomes one spectral line and the broadband part
    is interpolated across the gap, so the line keeps its variance wherever the band grid falls.
    """
    segment = max(64, heights.size // 4)
    omega, psd = spatial_psd(heights, dx, segment=segment)
    lo = 2.0 / (segment * dx)
    # Up to a fifth of the sampling rate of what was really measured (resampled grids add nothing).
    hi = min(0.2 / max(dx, spacing or 0.0), 10.0)
    band = fit_band if fit_band and fit_band[0] > 0 else (lo, hi)
    if not band[0] < band[1]:
        raise RoughtracError(f"profile window too short for a fit band ({band[0]:g} ≥ {band[1]:g} c/m)")
    keep = (omega >= band[0]) & (omega <= band[1])
    om, ps = omega[keep], psd[keep]
    fit = fit_power_law(om, ps, band)
    lines: tuple[tuple[float, float], ...] = ()
    excess = ps / fit(om)
    if excess.size and np.max(excess) > LINE_EXCESS:
        peak = int(np.argmax(excess))
        sel = slice(max(peak - LINE_HALF_WIDTH, 0), peak + LINE_HALF_WIDTH + 1)
        step = omega[1] - omega[0]
        variance = float(np.sum(np.maximum(ps[sel] - fit(om[sel]), 0.0)) * step)
        centre = float(np.sum(om[sel] * ps[sel]) / np.sum(ps[sel]))
        lines = ((centre, variance),)
        mask = np.ones(om.size, dtype=bool)
        mask[sel] = False
        om, ps = om[mask], ps[mask]
        fit = fit_power_law(om, ps, band)  # the continuum without the line
    gd = iso8608.gd_n0(om, ps, band)
    road = TabulatedRoad(om, ps, fit=fit, label="measured window")
    return RoadInfo(road, go=fit.go, n=fit.n, gd_n0=gd, iso_class=iso8608.CLASSES.index(iso8608.classify(gd)),
                    rms=profile_rms(heights), measured=band,
                    dominant_wavelength=1.0 / lines[0][0] if lines else 0.0, lines=lines)


def add_line(grid: np.ndarray, psd: np.ndarray, line: float, variance: float) -> tuple[np.ndarray, np.ndarray]:
    """Insert a spectral line at Ω0 into a PSD table so its trapezoid integral gains ``variance``."""
    if line <= grid[0] or line >= grid[-1]:
        return grid, psd  # outside the band: nothing the band can see
    i = int(np.searchsorted(grid, line))
    if grid[i] != line:
        grid = np.insert(grid, i, line)
        psd = np.insert(psd, i, np.interp(line, grid[[i - 1, i + 1]], psd[[i - 1, i]]))
    psd = psd.copy()
    psd[i] += variance / trapezoid_weights(grid)[i]
    return grid, psd


def profile_frame(info: RoadInfo, speed: float, band: FrequencyBand, stamp: tuple[int, int], sequence: int) -> Frame:
    """Stage 1: S_y1(Ω) on Ω_k = f_k / V, with the window's stamp and sequence (eqs. 2.3, 2.6)."""
    speed = float(positive("speed", speed, "m/s"))
    omega = band.grid() / speed
    road = info.road
    psd = np.zeros_like(omega) if isinstance(road, SmoothRoad) else road.spatial_psd(omega)
    for line, variance in info.lines:
        omega, psd = add_line(omega, psd, line, variance)
    header = new_header(stamp_sec=stamp[0], stamp_nanosec=stamp[1], sequence=sequence, speed=speed, **info.header_fields())
    return table_frame("profile_psd", header, omega, psd_y1=psd)


def enveloped_frame(frame: Frame, tyre: Tyre, envelope: Envelope, pressure: float) -> Frame:
    """Stage 2: S_y2 = |H_E(Ω)|²·S_y1 at inflation pressure [Pa] (eqs. 3.2, 3.6)."""
    state = tyre.at(pressure)
    gain = envelope.gain(frame.rows, state.half_contact, state.pressure)
    header = frame.with_header(inflation_pressure=pressure)
    psd_y1 = frame.column("psd_y1")
    return table_frame("enveloped_psd", header, frame.rows, psd_y2=gain**2 * psd_y1, psd_y1=psd_y1)


def response_frame(frame: Frame, tyre: Tyre) -> Frame:
    """Stage 3: S_z(f) = |H_z/y2|²·S_y2(f), f = VΩ, S(f) = S(Ω)/V (eqs. 2.3-2.4, 4.33); S_y1(Ω) rides along."""
    speed = float(positive("frame speed", frame.header["speed"], "m/s"))
    state = tyre.at(float(positive("frame inflation pressure", frame.header["inflation_pressure"], "Pa")))
    f = frame.rows * speed
    s_z = vertical_gain_sq(f, state.natural_frequency, state.damping_ratio) * frame.column("psd_y2") / speed
    return table_frame("response_psd", dict(frame.header), f, psd_z=s_z, psd_y1=frame.column("psd_y1"))


def traction(frame: Frame, tyre: Tyre, slip: float, torque: float | None) -> tuple[Prediction, Frame]:
    """Stage 4: E[DBP], σ_DBP, η, η_n from the response PSD at the frame's speed and pressure."""
    speed, pressure = frame.header["speed"], frame.header["inflation_pressure"]
    op = OperatingPoint(pressure=pressure, speed=speed, slip=slip, torque=torque)
    state = tyre.at(pressure)
    f = frame.rows
    pred = traction_from_response(f, frame.column("psd_z"), trapezoid_weights(f), state, op)
    header = frame.with_header(slip=slip, torque=float("nan") if torque is None else torque)
    out = state_frame(
        "traction_state", header, eta_n=float(pred.eta_n), eta=float(pred.eta), dbp_mean=float(pred.dbp_mean),
        dbp_std=float(pred.dbp_std), zdot_ms=float(pred.zdot_ms), speed=speed, slip=slip, torque=float(pred.torque),
        omega=float(pred.omega),
        inflation_pressure=pressure, iso_class=frame.header["iso_class"],
    )
    return pred, out


def resonance_ratio(header: dict[str, float], tyre: Tyre) -> float | None:
    """V/λ over f_n for a road with a dominant wavelength, else None."""
    wavelength, pressure = header["dominant_wavelength"], header["inflation_pressure"]
    if wavelength <= 0.0 or pressure <= 0.0:
        return None
    return float(header["speed"] / wavelength / tyre.at(pressure).natural_frequency)


def near_resonance(ratio: float | None) -> bool:
    """True when the excitation V/λ lies within RESONANCE_BAND of the natural frequency."""
    return ratio is not None and abs(ratio - 1.0) <= RESONANCE_BAND


def iso_letter(index: float) -> str:
    """Class letter of a header's iso_class index ('-' if not classified)."""
    i = int(index)
    return iso8608.CLASSES[i] if 0 <= i < len(iso8608.CLASSES) else "-"


__all__ = ["RoadInfo", "analytic_road_info", "measured_road_info", "profile_frame", "enveloped_frame",
           "response_frame", "traction", "resonance_ratio", "near_resonance", "iso_letter", "add_line"]
