"""Road commands: ``classify``, ``iri``, ``profile`` and ``fit-envelope``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ..model.errors import RoughtracError
from ..model.profile import profile_rms
from ..model.profile_io import load_profile
from ..model.road import PowerLawRoad, SineRoad
from ..outputs import Staged, checked_target, file_starts_with
from .common import SEED, add_overwrite, add_road_options, emit, number, plot_path

PROFILE_SAMPLES = 2e7  # heights `profile` writes at most (about 1 GB while it generates them)


def default_band(omega: np.ndarray, dx: float, segment_length: float) -> tuple[float, float]:
    """Fit band [c/m]: above two segment bins and below a quarter of Nyquist, capped at 0.011-10 c/m."""
    lo = max(2.0 / segment_length, 0.011)
    hi = min(0.25 / dx, 10.0)
    if not lo < hi:
        raise RoughtracError(f"the profile is too short or too coarse for a fit band ({lo:g} ≥ {hi:g} c/m)")
    return lo, hi


def classify_profile(heights: np.ndarray, dx: float, band: tuple[float, float] | None = None, segment: int | None = None) -> dict[str, Any]:
    """Welch PSD, Go/n fit, Gd(n0), ISO class and RMS of a profile (the ``classify`` result)."""
    from ..model import iso8608
    from ..model.psd import fit_power_law, spatial_psd

    omega, psd = spatial_psd(heights, dx, segment=segment)
    seg = segment or min(heights.size, max(64, heights.size // 8))
    band = (band[0], band[1]) if band else default_band(omega, dx, seg * dx)
    fit = fit_power_law(omega, psd, band)
    gd = iso8608.gd_n0(omega, psd, band)
    return {"iso_class": iso8608.classify(gd), "gd_n0": gd, "go": fit.go, "n": fit.n, "rms": profile_rms(heights),
            "band": list(band), "samples": int(heights.size), "dx": dx, "length": float(heights.size * dx),
            "_omega": omega, "_psd": psd, "_fit": fit}


def cmd_classify(args: argparse.Namespace) -> int:
    """``roughtrac classify PROFILE``."""
    heights, dx = load_profile(args.profile, args.dx)
    result = classify_profile(heights, dx, args.fit_band, args.segment)
    public = {k: v for k, v in result.items() if not k.startswith("_")}
    if args.plot:
        from ..plots import psd_figure

        fit = result["_fit"]
        line_x = np.logspace(np.log10(fit.band[0]), np.log10(fit.band[1]), 50)
        target = checked_target(args.plot, "plot", args.overwrite, file_starts_with(b"roughtrac"))
        staged = Staged(target, "plot", args.overwrite, file_starts_with(b"roughtrac"), folder=False)
        try:
            psd_figure(result["_omega"], result["_psd"], (line_x, fit(line_x)), staged.path,
                       f"{Path(args.profile).name}: ISO class {result['iso_class']}, Go {fit.go:.3g} m³, n {fit.n:.2f}",
                       fmt=target.suffix.lstrip(".").lower())
            public["plot"] = str(staged.commit())
        finally:
            staged.discard()
    rows = [
        ("ISO 8608 class", public["iso_class"], ""),
        ("Gd(n0 = 0.1 c/m)", f"{public['gd_n0']:.4g}", "m³"),
        ("roughness Go", f"{public['go']:.4g}", "m³"),
        ("slope n", f"{public['n']:.3f}", ""),
        ("RMS height", f"{public['rms'] * 1e3:.3f}", "mm"),
        ("fit band", f"{public['band'][0]:.3g}..{public['band'][1]:.3g}", "c/m"),
        ("samples × dx", f"{public['samples']} × {dx:g}", "m"),
    ]
    emit(args, public, rows)
    return 0


def cmd_fit_envelope(args: argparse.Namespace) -> int:
    """``roughtrac fit-envelope ORIGINAL FILTERED``: exponential a, b of eq. 3.6 from eq. 7.1."""
    from ..model.envelope import fit_exponential, measured_gain

    original, dx = load_profile(args.original, args.dx)
    filtered, dx2 = load_profile(args.filtered, dx)
    if abs(dx2 - dx) > 1e-9 * dx:
        raise RoughtracError(f"the two profiles have different spacings ({dx:g} and {dx2:g} m)")
    omega, gain = measured_gain(original, filtered, dx, segment=args.segment)
    fit = fit_exponential(omega, gain, (args.fit_band[0], args.fit_band[1]))
    payload = {"a": fit.a, "b": fit.b, "rms_log_error": fit.rms_log_error, "points": fit.points, "band": list(args.fit_band)}
    rows = [("a", f"{fit.a:.4g}", "c/m"), ("b", f"{fit.b:.4g}", ""),
            ("RMS error of ln|H_E|", f"{fit.rms_log_error:.3g}", ""), ("points in band", str(fit.points), "")]
    emit(args, payload, rows)
    return 0


def cmd_profile(args: argparse.Namespace) -> int:
    """``roughtrac profile OUT``: a height profile (x, height) of a road."""
    from ..model.profile import random_profile, sine_profile
    from ..model.profile_io import write_profile
    from ..model.sweep import road_label
    from .model import road_of

    road = road_of(args)
    count = args.length / args.dx
    if count > PROFILE_SAMPLES:
        raise RoughtracError(f"a {args.length:g} m profile at dx {args.dx:g} m is {count:.3g} heights, over the "
                             f"{PROFILE_SAMPLES:.0e} this command writes: a shorter profile or a coarser dx")
    target = checked_target(args.out, "profile", args.overwrite, file_starts_with(b"x_m,height_m", b"\x93NUMPY"))
    if isinstance(road, SineRoad):
        heights = sine_profile(args.length, args.dx, road.amplitude, road.wavelength)
    elif isinstance(road, PowerLawRoad):
        band = (max(1.0 / args.length, 0.005), 0.5 / args.dx)
        heights = random_profile(args.length, args.dx, road.go, road.n, seed=args.seed, band=band)
    else:
        heights = np.zeros(int(round(args.length / args.dx)))
    staged = Staged(target, "profile", args.overwrite, file_starts_with(b"x_m,height_m", b"\x93NUMPY"), folder=False)
    try:
        write_profile(staged.path, heights, args.dx, npy=target.suffix.lower() == ".npy")
        out = staged.commit()
    finally:
        staged.discard()
    print(f"wrote {out}: {heights.size} heights over {heights.size * args.dx:g} m, {road_label(road)}")
    return 0


def register(sub: Any) -> None:
    """Add the road commands to the ``roughtrac`` sub-parsers."""
    p = sub.add_parser("classify", help="Go, n, Gd(n0), ISO 8608 class and RMS of a height profile")
    p.add_argument("profile", help="CSV (heights, or x,height) or NPY file, heights in m")
    p.add_argument("--dx", type=number("--dx", 0.0, 10.0, "m", low_open=True), default=None,
                   help="sample spacing [m] (required without an x column)")
    p.add_argument("--fit-band", type=number("--fit-band", 0.0, 1e4, "c/m", low_open=True), nargs=2, metavar=("LOW", "HIGH"),
                   help="fit band [c/m]")
    p.add_argument("--segment", type=number("--segment", 8, 1e9, integer=True), default=None, help="Welch segment length [samples]")
    p.add_argument("--plot", type=plot_path, metavar="FILE", help="draw the PSD over the ISO class bands (.png, .pdf or .svg)")
    add_overwrite(p, "plot")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_classify)

    p = sub.add_parser("fit-envelope", help="exponential enveloping constants from a road and its axle trajectory (eq. 7.1)")
    p.add_argument("original", help="original profile y1 (CSV or NPY)")
    p.add_argument("filtered", help="filtered profile y2 on the same grid")
    p.add_argument("--dx", type=number("--dx", 0.0, 10.0, "m", low_open=True), default=None, help="sample spacing [m]")
    p.add_argument("--fit-band", type=number("--fit-band", 0.0, 1e4, "c/m", low_open=True), nargs=2, default=(0.3, 8.0),
                   metavar=("LOW", "HIGH"), help="band [c/m] (default 0.3 8)")
    p.add_argument("--segment", type=number("--segment", 8, 1e9, integer=True), default=None, help="Welch segment length [samples]")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_fit_envelope)

    p = sub.add_parser("profile", help="write a height profile (x, height) of a road as CSV or NPY")
    p.add_argument("out", help="output file (.csv or .npy)")
    add_road_options(p)
    p.add_argument("--length", type=number("--length", 0.0, 1e6, "m", low_open=True), default=200.0, help="profile length [m] (default 200)")
    p.add_argument("--dx", type=number("--dx", 1e-5, 10.0, "m"), default=0.01, help="sample spacing [m] (default 0.01)")
    p.add_argument("--seed", type=SEED, default=0, help="random seed (0..2^32-1)")
    add_overwrite(p, "profile")
    p.set_defaults(func=cmd_profile)
