"""The ``roughtrac`` command line: predictions, sweeps, profile classification, simulation.

Every bad argument or file ends in one line ``roughtrac: error: …`` and exit status 2;
no traceback reaches a user (set ROUGHTRAC_DEBUG=1 to see one).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .model import iso8608
from .model.envelope import Envelope, fit_exponential, measured_gain
from .model.errors import RoughtracError
from .model.profile import load_profile, profile_rms
from .model.psd import fit_power_law, spatial_psd
from .model.response import FrequencyBand
from .model.road import PowerLawRoad, Road, SineRoad, SmoothRoad
from .model.sweep import KINDS, THESIS_PRESSURES, THESIS_ROADS, parse_road, road_label, sweep
from .model.traction import OperatingPoint, Prediction, predict
from .model.tyre import Tyre

PROG = "roughtrac"
EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line."""

    def error(self, message: str) -> None:  # noqa: D102 - argparse API
        raise RoughtracError(message)


# --------------------------------------------------------------------------- shared options
def _add_operating_point(p: argparse.ArgumentParser, with_road: bool = True) -> None:
    op = p.add_argument_group("operating point (SI units)")
    op.add_argument("--pressure", type=float, default=137.9e3, help="inflation pressure [Pa] (default 137900)")
    op.add_argument("--speed", type=float, default=5.0, help="travel speed V [m/s] (default 5)")
    op.add_argument("--slip", type=float, default=0.2, help="wheel slip in [0, 1) (default 0.2)")
    op.add_argument("--torque", type=float, default=None, help="drive torque [N·m] (default: torque-slip model)")
    if with_road:
        road = p.add_argument_group("road (one of)").add_mutually_exclusive_group()
        road.add_argument("--road", metavar="CLASS", help="ISO 8608 class A..H (geometric mean, n = 2)")
        road.add_argument("--go", type=float, help="roughness Go [m³] of S = Go·Ω^-n (with --n)")
        road.add_argument("--sine", type=float, nargs=2, metavar=("AMPLITUDE", "WAVELENGTH"), help="sine road h [m] (half p-p), λ [m]")
        road.add_argument("--smooth", action="store_true", help="flat smooth road")
        p.add_argument("--n", type=float, default=2.0, help="slope n with --go (default 2)")
    _add_model_options(p)


def _add_model_options(p: argparse.ArgumentParser) -> None:
    env = p.add_argument_group("tyre and envelope")
    env.add_argument("--envelope", choices=("rect", "exp", "none"), default="rect", help="enveloping filter (default rect)")
    env.add_argument("--exp-a", type=float, default=None, help="exponential envelope a [c/m] (default Table 7.3)")
    env.add_argument("--exp-b", type=float, default=None, help="exponential envelope b (default Table 7.3)")
    env.add_argument("--mass", type=float, default=None, help="mass on the wheel [kg] (default 200)")
    env.add_argument("--radius", type=float, default=None, help="undeflected tyre radius r_o [m] (default 0.374)")
    env.add_argument("--section-height", type=float, default=None, help="section height H [m] (default 0.17)")
    env.add_argument("--stiffness", type=float, default=None, help="vertical stiffness k_T [N/m] (default eq. 6.2)")
    env.add_argument("--damping-ratio", type=float, default=None, help="damping ratio ζ (default eq. 6.4)")
    env.add_argument("--contact-coefficient", type=float, default=None, help="contact-length coefficient q [m/N^0.5] (default eq. 6.3)")
    env.add_argument("--recovery-constant", type=float, default=None, help="A in ξ = 1 − exp(−A·D/H): 7 radial, 15 bias")
    env.add_argument("--band", type=float, nargs=2, default=(0.1, 20.0), metavar=("LOW", "HIGH"), help="frequency band [Hz] (default 0.1 20)")
    env.add_argument("--bins", type=int, default=200, help="quadrature points over the band (default 200)")


def _tyre(args: argparse.Namespace) -> Tyre:
    overrides = {
        "mass": args.mass,
        "outer_radius": args.radius,
        "section_height": args.section_height,
        "stiffness": args.stiffness,
        "damping_ratio": args.damping_ratio,
        "contact_coefficient": args.contact_coefficient,
        "recovery_constant": args.recovery_constant,
    }
    return Tyre().with_overrides(**overrides)


def _envelope(args: argparse.Namespace) -> Envelope:
    return Envelope(args.envelope, a=args.exp_a, b=args.exp_b)


def _band(args: argparse.Namespace) -> FrequencyBand:
    return FrequencyBand(low=args.band[0], high=args.band[1], bins=args.bins)


def _road(args: argparse.Namespace) -> Road:
    if args.smooth:
        return SmoothRoad()
    if args.sine is not None:
        return SineRoad(*args.sine)
    if args.go is not None:
        return PowerLawRoad(args.go, args.n)
    if args.road is not None:
        return PowerLawRoad.from_class(args.road)
    return PowerLawRoad(4e-6, 2.0, label="thesis G.3 (Go 4e-6, n 2)")  # the program's case


def _op(args: argparse.Namespace) -> OperatingPoint:
    return OperatingPoint(pressure=args.pressure, speed=args.speed, slip=args.slip, torque=args.torque)


def _emit(args: argparse.Namespace, payload: dict, rows: list[tuple[str, str, str]]) -> None:
    if args.json:
        print(json.dumps(payload, indent=2, sort_keys=True))
        return
    width = max(len(r[0]) for r in rows)
    for name, value, unit in rows:
        print(f"{name:<{width}}  {value:>14}  {unit}")


# --------------------------------------------------------------------------- predict
PREDICTION_ROWS = (
    ("eta_n", "nominal tractive efficiency η_n", "", "{:.4f}"),
    ("eta", "tractive efficiency η", "", "{:.4f}"),
    ("dbp_mean", "mean drawbar pull E[DBP]", "N", "{:.1f}"),
    ("dbp_std", "drawbar pull spread σ_DBP", "N", "{:.2f}"),
    ("zdot_ms", "E[ż²]", "m²/s²", "{:.4g}"),
    ("omega", "wheel speed ω", "rad/s", "{:.3f}"),
    ("torque", "drive torque T", "N·m", "{:.1f}"),
    ("natural_frequency", "tyre natural frequency f_n", "Hz", "{:.3f}"),
    ("rolling_radius", "rolling radius r_r", "m", "{:.4f}"),
)


def prediction_rows(result: Prediction) -> list[tuple[str, str, str]]:
    """Table rows of a scalar prediction."""
    d = result.as_dict()
    return [(label, fmt.format(d[key]), unit) for key, label, unit, fmt in PREDICTION_ROWS]


def cmd_predict(args: argparse.Namespace) -> int:
    road = _road(args)
    result = predict(road, _op(args), _tyre(args), _envelope(args), _band(args))
    payload = result.as_dict() | {"road": road_label(road), "envelope": args.envelope}
    rows = [("road", road_label(road), ""), ("envelope", args.envelope, "")] + prediction_rows(result)
    _emit(args, payload, rows)
    return 0


# --------------------------------------------------------------------------- advise
def cmd_advise(args: argparse.Namespace) -> int:
    from .model.advice import advise

    road = _road(args)
    result = advise(road, _op(args), tuple(args.pressure_range), _tyre(args), _envelope(args), _band(args))
    payload = result.as_dict() | {"road": road_label(road), "pressure": args.pressure, "speed": args.speed, "slip": args.slip}
    band = result.resonance_speed_band
    rows = [
        ("road", road_label(road), ""),
        ("optimum slip", f"{result.optimum_slip:.3f}", f"(η_n {result.eta_n_at_optimum_slip:.4f})"),
        ("best pressure in range", f"{result.best_pressure / 1e3:.1f}", f"kPa (η_n {result.eta_n_at_best_pressure:.4f})"),
        ("η_n now", f"{result.eta_n_now:.4f}", ""),
        ("η_n gain at best pressure", f"{result.eta_n_gain:+.4f}", ""),
        ("resonance speed band", "none" if band is None else f"{band[0]:.2f}..{band[1]:.2f}",
         "m/s" if band else "(no periodic component)"),
    ]
    _emit(args, payload, rows)
    return 0


# --------------------------------------------------------------------------- sweep
SWEEP_DEFAULT_ROADS = {
    "slip": list(THESIS_ROADS),  # Fig. 5.3.2
    "speed": ["sine:0.01:0.8"],  # Fig. 7.5.1 (0.02 m p-p, 0.8 m)
    "pressure": list(THESIS_ROADS),  # Fig. 7.5.6
    "roughness": ["4e-6:2"],  # Fig. 7.5.8 (Go along x, n = 2)
}
SWEEP_TITLES = {
    "slip": "η_n against slip (cf. Fig. 5.3.2)",
    "speed": "η_n against speed (cf. Figs. 7.5.1, 7.5.5)",
    "pressure": "η_n against inflation pressure (cf. Fig. 7.5.6)",
    "roughness": "η_n against roughness Go (cf. Fig. 7.5.8)",
}


def cmd_sweep(args: argparse.Namespace) -> int:
    specs = args.road or SWEEP_DEFAULT_ROADS[args.kind]
    roads = [parse_road(s) for s in specs]
    pressures = args.pressures or list(THESIS_PRESSURES)
    curves = sweep(args.kind, roads, pressures, speed=args.speed, slip=args.slip, points=args.points,
                   tyre=_tyre(args), envelope=_envelope(args), band=_band(args))
    prefix = Path(args.out or f"roughtrac-sweep-{args.kind}")
    prefix.parent.mkdir(parents=True, exist_ok=True)
    csv_path, png_path = prefix.with_suffix(".csv"), prefix.with_suffix(".png")
    with csv_path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["curve", "pressure_pa", "road", args.kind, "eta_n", "eta", "dbp_mean_n", "dbp_std_n"])
        for c in curves:
            for i in range(c.x.size):
                writer.writerow([c.label, f"{c.pressure:g}", c.road, f"{c.x[i]:.6g}", f"{c.eta_n[i]:.6f}",
                                 f"{c.eta[i]:.6f}", f"{c.dbp_mean[i]:.3f}", f"{c.dbp_std[i]:.3f}"])
    if not args.no_plot:
        from .plots import sweep_figure

        fixed = {"slip": f"V = {args.speed:g} m/s", "speed": f"slip {args.slip:g}",
                 "pressure": f"V = {args.speed:g} m/s, slip {args.slip:g}",
                 "roughness": f"V = {args.speed:g} m/s, slip {args.slip:g}"}[args.kind]
        sweep_figure(args.kind, curves, png_path, f"{SWEEP_TITLES[args.kind]}; {fixed}")
    payload = {
        "kind": args.kind,
        "csv": str(csv_path),
        "png": None if args.no_plot else str(png_path),
        "curves": [{"label": c.label, "optimum": c.optimum, "eta_n_max": float(np.max(c.eta_n)),
                    "eta_n_min": float(np.min(c.eta_n))} for c in curves],
    }
    if args.json:
        print(json.dumps(payload, indent=2))
        return 0
    print(f"wrote {csv_path}" + ("" if args.no_plot else f" and {png_path}"))
    for c in curves:
        best = c.optimum
        where = f"optimum {args.kind} {best[0]:.4g} → η_n {best[1]:.4f}" if best else "no interior optimum"
        print(f"  {c.label:<40} η_n {np.min(c.eta_n):.4f}..{np.max(c.eta_n):.4f}  {where}")
    return 0


# --------------------------------------------------------------------------- classify
def default_band(omega: np.ndarray, dx: float, segment_length: float) -> tuple[float, float]:
    """Fit band [c/m]: above two segment bins and below a quarter of Nyquist, capped at 0.011-10 c/m."""
    lo = max(2.0 / segment_length, 0.011)
    hi = min(0.25 / dx, 10.0)
    if not lo < hi:
        raise RoughtracError(f"the profile is too short or too coarse for a fit band ({lo:g} ≥ {hi:g} c/m)")
    return lo, hi


def classify_profile(heights: np.ndarray, dx: float, band: tuple[float, float] | None = None, segment: int | None = None) -> dict:
    """Welch PSD, Go/n fit, Gd(n0), ISO class and RMS of a profile (the ``classify`` result)."""
    omega, psd = spatial_psd(heights, dx, segment=segment)
    seg = segment or min(heights.size, max(64, heights.size // 8))
    band = tuple(band) if band else default_band(omega, dx, seg * dx)
    fit = fit_power_law(omega, psd, band)
    gd = iso8608.gd_n0(omega, psd, band)
    return {
        "iso_class": iso8608.classify(gd),
        "gd_n0": gd,
        "go": fit.go,
        "n": fit.n,
        "rms": profile_rms(heights),
        "band": list(band),
        "samples": int(heights.size),
        "dx": dx,
        "length": float(heights.size * dx),
        "_omega": omega,
        "_psd": psd,
        "_fit": fit,
    }


def cmd_classify(args: argparse.Namespace) -> int:
    heights, dx = load_profile(args.profile, args.dx)
    result = classify_profile(heights, dx, args.fit_band, args.segment)
    public = {k: v for k, v in result.items() if not k.startswith("_")}
    if args.plot:
        from .plots import psd_figure

        fit = result["_fit"]
        line_x = np.logspace(np.log10(fit.band[0]), np.log10(fit.band[1]), 50)
        out = Path(args.plot)
        psd_figure(result["_omega"], result["_psd"], (line_x, fit(line_x)), out,
                   f"{Path(args.profile).name}: ISO class {result['iso_class']}, Go {fit.go:.3g} m³, n {fit.n:.2f}")
        public["plot"] = str(out)
    rows = [
        ("ISO 8608 class", public["iso_class"], ""),
        ("Gd(n0 = 0.1 c/m)", f"{public['gd_n0']:.4g}", "m³"),
        ("roughness Go", f"{public['go']:.4g}", "m³"),
        ("slope n", f"{public['n']:.3f}", ""),
        ("RMS height", f"{public['rms'] * 1e3:.3f}", "mm"),
        ("fit band", f"{public['band'][0]:.3g}..{public['band'][1]:.3g}", "c/m"),
        ("samples × dx", f"{public['samples']} × {dx:g}", "m"),
    ]
    _emit(args, public, rows)
    return 0


# --------------------------------------------------------------------------- fit-envelope
def cmd_fit_envelope(args: argparse.Namespace) -> int:
    original, dx = load_profile(args.original, args.dx)
    filtered, dx2 = load_profile(args.filtered, dx)
    if abs(dx2 - dx) > 1e-9 * dx:
        raise RoughtracError(f"the two profiles have different spacings ({dx:g} and {dx2:g} m)")
    omega, gain = measured_gain(original, filtered, dx, segment=args.segment)
    fit = fit_exponential(omega, gain, tuple(args.fit_band))
    payload = {"a": fit.a, "b": fit.b, "rms_log_error": fit.rms_log_error, "points": fit.points, "band": list(args.fit_band)}
    rows = [("a", f"{fit.a:.4g}", "c/m"), ("b", f"{fit.b:.4g}", ""),
            ("RMS error of ln|H_E|", f"{fit.rms_log_error:.3g}", ""), ("points in band", str(fit.points), "")]
    _emit(args, payload, rows)
    return 0


# --------------------------------------------------------------------------- simulate
def cmd_simulate(args: argparse.Namespace) -> int:
    from .model.simulate import nonlinear_std, simulate
    from .model.traction import drawbar_coefficients, wheel_speed

    road = _road(args)
    if not isinstance(road, PowerLawRoad):
        raise RoughtracError("simulate needs a random road: give --road CLASS or --go GO --n N")
    if args.envelope != "rect":
        raise RoughtracError("simulate models the rectangular envelope (moving average); use --envelope rect")
    op, tyre, band = _op(args), _tyre(args), _band(args)
    sim = simulate(road, op, tyre, duration=args.duration, seed=args.seed, band=band)
    pred = predict(road, op, tyre, _envelope(args), band)
    state = tyre.at(args.pressure)
    coeff = drawbar_coefficients(sim.torque, wheel_speed(args.speed, state.rolling_radius, args.slip), args.speed, state)
    pred_nl = float(nonlinear_std(pred.dbp_std, pred.zdot_ms, coeff.damping_loss))
    payload = {
        "prediction": pred.as_dict(),
        "simulation": {"dbp_mean": sim.dbp_mean, "dbp_std": sim.dbp_std, "dbp_linear_std": sim.dbp_linear_std,
                       "zdot_ms": sim.zdot_ms, "eta_n": sim.eta_n, "duration": args.duration, "seed": args.seed},
        "dbp_std_with_quadratic_term": pred_nl,
    }
    if args.json:
        print(json.dumps(payload, indent=2))
        return 0
    print(f"road {road_label(road)}, {args.pressure:g} Pa, {args.speed:g} m/s, slip {args.slip:g}, {args.duration:g} s")
    print(f"{'':<34}{'prediction':>14}{'simulation':>14}{'ratio':>9}")
    for name, a, b in (
        ("E[DBP] [N]", pred.dbp_mean, sim.dbp_mean),
        ("σ of ε2ż + ε3z [N] (linearised)", pred.dbp_std, sim.dbp_linear_std),
        ("σ of eq. 4.19 [N] (nonlinear)", pred_nl, sim.dbp_std),
        ("E[ż²] [m²/s²]", pred.zdot_ms, sim.zdot_ms),
        ("η_n", pred.eta_n, sim.eta_n),
    ):
        print(f"{name:<34}{a:>14.5g}{b:>14.5g}{b / a:>9.4f}")
    return 0


# --------------------------------------------------------------------------- profile
def cmd_profile(args: argparse.Namespace) -> int:
    from .model.profile import random_profile, sine_profile

    road = _road(args)
    if isinstance(road, SineRoad):
        heights = sine_profile(args.length, args.dx, road.amplitude, road.wavelength)
    elif isinstance(road, PowerLawRoad):
        band = (max(1.0 / args.length, 0.005), 0.5 / args.dx)
        heights = random_profile(args.length, args.dx, road.go, road.n, seed=args.seed, band=band)
    else:
        heights = np.zeros(int(round(args.length / args.dx)))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    table = np.column_stack([np.arange(heights.size) * args.dx, heights])
    if out.suffix.lower() == ".npy":
        np.save(out, table)
    else:
        np.savetxt(out, table, delimiter=",", header="x_m,height_m", comments="", fmt="%.6g")
    print(f"wrote {out}: {heights.size} heights over {heights.size * args.dx:g} m, {road_label(road)}")
    return 0


# --------------------------------------------------------------------------- replay
def replay_values(args: argparse.Namespace) -> dict:
    """Parameters for a replay: defaults, then the params file, then -p assignments."""
    from .parameters import defaults, load_params_file, parse_assignment

    values = defaults()
    if args.params_file:
        values |= load_params_file(args.params_file)
    for text in args.param:
        name, value = parse_assignment(text)
        values[name] = value
    return values


def cmd_replay(args: argparse.Namespace) -> int:
    if args.live:
        return _lazy("roughtrac_ros.cli_ros", "cmd_replay_live")(args)
    from .bag.replay import replay_offline

    values = replay_values(args)
    out = None if args.no_output else Path(args.out or f"{Path(args.bag).name.rstrip('/')}-roughtrac")
    result = replay_offline(args.bag, out, values, progress=False if args.no_progress else None, overwrite=args.overwrite)
    s = result.summary()
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    if not s["windows"]:
        print(f"{args.bag}: no profile window completed ({s['messages']} messages)")
        return 0
    print(f"{args.bag}: {s['windows']} windows over {s['bag_seconds']:.1f} s of bag, road class {s['road_class']} "
          f"({', '.join(f'{k} {v}' for k, v in sorted(s['classes'].items()))})")
    print(f"  η_n mean {s['eta_n_mean']:.4f}, range {s['eta_n_min']:.4f}..{s['eta_n_max']:.4f}")
    print(f"  {s['messages']} messages in {s['wall_seconds']:.2f} s: {s['real_time_factor']:.0f}× real time"
          + (f"; dropped: {s['rejected']}" if s["rejected"] else "") + f"; out-of-range readings {s['out_of_range_readings']}")
    if "output" in s:
        print(f"  wrote {s['output']}")
    return 0


# --------------------------------------------------------------------------- report
def cmd_report(args: argparse.Namespace) -> int:
    from .report import write_report

    out = write_report(args.bag, args.out or f"{Path(args.bag).name.rstrip('/')}-report.html", replay_values(args))
    print(f"wrote {out}")
    return 0


# --------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    """The full ``roughtrac`` argument parser."""
    parser = _Parser(prog=PROG, description="Rough-terrain tractive efficiency of a pneumatic tyre (McGill thesis model).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("predict", help="E[DBP], σ_DBP, η and η_n at one operating point")
    _add_operating_point(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_predict)

    p = sub.add_parser("advise", help="optimum slip, best pressure in a range, resonance speed band")
    _add_operating_point(p)
    p.add_argument("--pressure-range", type=float, nargs=2, default=(80e3, 310.3e3), metavar=("LOW", "HIGH"),
                   help="pressures [Pa] the advice may choose from (default 80000 310300)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_advise)

    p = sub.add_parser("sweep", help="the thesis's curves as CSV and PNG")
    p.add_argument("kind", choices=KINDS)
    p.add_argument("--road", action="append", metavar="SPEC",
                   help="road: smooth, A..H, very-good, average, very-poor, GO:N, sine:H:LAMBDA (repeatable)")
    p.add_argument("--pressures", type=float, nargs="+", metavar="PA", help="one line per pressure [Pa] (default 310300 137900 34500)")
    p.add_argument("--speed", type=float, default=5.0, help="fixed speed [m/s] where not swept (default 5)")
    p.add_argument("--slip", type=float, default=0.2, help="fixed slip where not swept (default 0.2)")
    p.add_argument("--points", type=int, default=64, help="points along the swept axis (default 64)")
    p.add_argument("--out", help="output prefix for .csv and .png (default roughtrac-sweep-KIND)")
    p.add_argument("--no-plot", action="store_true", help="write the CSV only")
    p.add_argument("--json", action="store_true")
    _add_model_options(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("classify", help="Go, n, Gd(n0), ISO 8608 class and RMS of a height profile")
    p.add_argument("profile", help="CSV (heights, or x,height) or NPY file, heights in m")
    p.add_argument("--dx", type=float, default=None, help="sample spacing [m] (required without an x column)")
    p.add_argument("--fit-band", type=float, nargs=2, metavar=("LOW", "HIGH"), help="fit band [c/m]")
    p.add_argument("--segment", type=int, default=None, help="Welch segment length [samples]")
    p.add_argument("--plot", metavar="PNG", help="draw the PSD over the ISO class bands")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_classify)

    p = sub.add_parser("fit-envelope", help="exponential enveloping constants from a road and its axle trajectory (eq. 7.1)")
    p.add_argument("original", help="original profile y1 (CSV or NPY)")
    p.add_argument("filtered", help="filtered profile y2 on the same grid")
    p.add_argument("--dx", type=float, default=None, help="sample spacing [m]")
    p.add_argument("--fit-band", type=float, nargs=2, default=(0.3, 8.0), metavar=("LOW", "HIGH"), help="band [c/m] (default 0.3 8)")
    p.add_argument("--segment", type=int, default=None, help="Welch segment length [samples]")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_fit_envelope)

    p = sub.add_parser("simulate", help="time-domain run beside the frequency-domain prediction")
    _add_operating_point(p)
    p.add_argument("--duration", type=float, default=300.0, help="simulated time [s] (default 300)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("profile", help="write a height profile (x, height) of a road as CSV or NPY")
    p.add_argument("out", help="output file (.csv or .npy)")
    road = p.add_argument_group("road (one of)").add_mutually_exclusive_group()
    road.add_argument("--road", metavar="CLASS", help="ISO 8608 class A..H (geometric mean, n = 2)")
    road.add_argument("--go", type=float, help="roughness Go [m³] (with --n)")
    road.add_argument("--sine", type=float, nargs=2, metavar=("AMPLITUDE", "WAVELENGTH"), help="sine road h, λ [m]")
    road.add_argument("--smooth", action="store_true")
    p.add_argument("--n", type=float, default=2.0)
    p.add_argument("--length", type=float, default=200.0, help="profile length [m] (default 200)")
    p.add_argument("--dx", type=float, default=0.01, help="sample spacing [m] (default 0.01)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_profile)

    p = sub.add_parser("replay", help="run the graph's chain over a bag (offline), or publish it over DDS (--live)")
    p.add_argument("bag", help="rosbag2 bag (directory, .mcap or .db3)")
    p.add_argument("-o", "--out", help="output bag (MCAP) of PSD frames and traction estimates (default: BAG-roughtrac)")
    p.add_argument("--no-output", action="store_true", help="write no output bag, print the summary only")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output bag")
    p.add_argument("--params-file", help="ROS 2 parameter YAML, as the nodes take it")
    p.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE", help="set a parameter (repeatable)")
    p.add_argument("--live", action="store_true", help="publish the bag over DDS with /clock, for the node graph on use_sim_time")
    p.add_argument("--rate", type=float, default=1.0, help="with --live: speed factor over recorded time (default 1)")
    p.add_argument("--loop", action="store_true", help="with --live: start again at the end")
    p.add_argument("--wait", type=float, default=3.0, help="with --live: seconds to wait for a subscriber on every topic (default 3)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("report", help="a replay as one self-contained HTML page with plots")
    p.add_argument("bag", help="rosbag2 bag")
    p.add_argument("-o", "--out", help="output HTML (default BAG-report.html)")
    p.add_argument("--params-file", help="ROS 2 parameter YAML, as the nodes take it")
    p.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE", help="set a parameter (repeatable)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("record", help="subscribe to topics and write a rosbag2 (MCAP) bag until SIGINT")
    p.add_argument("topics", nargs="+", help="topics to record")
    p.add_argument("-o", "--out", required=True, help="output bag")
    p.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.add_argument("--wait", type=float, default=5.0, help="seconds to wait for the topics to appear (default 5)")
    p.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=_lazy("roughtrac_ros.cli_ros", "cmd_record"))

    p = sub.add_parser("run", help="the four nodes in one process, printing live η_n (ROS args after --ros-args)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds (default: until SIGINT/SIGTERM)")
    p.add_argument("--print-period", type=float, default=1.0, help="seconds between printed η_n lines (default 1)")
    p.add_argument("--quiet", action="store_true", help="do not print η_n")
    p.set_defaults(func=_lazy("roughtrac_ros.nodes.graph", "cmd_run"))
    return parser


def _lazy(module: str, name: str) -> Callable[[argparse.Namespace], int]:
    """A command whose module (and so rclpy) is imported only when it runs."""

    def call(args: argparse.Namespace) -> int:
        import importlib

        try:
            target = importlib.import_module(module)
        except ImportError as exc:
            raise RoughtracError(f"this command needs the ROS 2 wheels (pip install 'roughtrac_ros[ros]'): {exc}") from exc
        return getattr(target, name)(args)

    return call


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Split ``argv`` at ``--ros-args``: (ours, the ROS arguments from --ros-args on)."""
    argv = list(argv)
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``roughtrac`` console script."""
    try:
        ours, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
        args = build_parser().parse_args(ours)
        args.ros_args = ros_args
        if ros_args and args.command not in ("run", "record") and not getattr(args, "live", False):
            raise RoughtracError(f"--ros-args is for run, record and replay --live, not {args.command!r}")
        return int(args.func(args) or 0)
    except RoughtracError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        print(f"{PROG}: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # the last guard: a user never sees a traceback
        if os.environ.get("ROUGHTRAC_DEBUG"):
            raise
        print(f"{PROG}: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
