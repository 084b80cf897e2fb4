"""Measured efficiency (Appendix F) and advice (what to change), against independent references."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from roughtrac_ros.cli import main
from roughtrac_ros.graph.config import defaults
from roughtrac_ros.graph.efficiency import EfficiencyStage
from roughtrac_ros.graph.tyre import TyreConfig
from roughtrac_ros.model import OperatingPoint, PowerLawRoad, SineRoad, Tyre, predict
from roughtrac_ros.model.advice import PRESSURE_POINTS, SLIPS, advise
from roughtrac_ros.model.measured import dbp_psd, measured_traction
from roughtrac_ros.model.traction import efficiencies
from roughtrac_ros.model.validity import assess, nonlinear_std

from appendix_f import INCONSISTENT_ETA, INCONSISTENT_IDENTITY, ROLLING_RADIUS, runs

CONSISTENT = [r for r in runs() if r.row not in INCONSISTENT_IDENTITY | INCONSISTENT_ETA]
RATE, SECONDS, TONE = 100.0, 20.0, 1.3  # Hz, s, Hz: 26 whole periods, so the sine's σ is exact


def signals(run):
    """A row's signals: DBP with its mean and σ, constant ω and T, V = r_r ω (1 − s)."""
    t = np.arange(int(RATE * SECONDS)) / RATE
    dbp = run.dbp + run.dbp_std * math.sqrt(2.0) * np.sin(2 * math.pi * TONE * t)
    speed = ROLLING_RADIUS[run.pressure_kpa] * run.omega * (1.0 - run.slip)
    return t, dbp, np.full(t.size, speed), np.full(t.size, run.torque), np.full(t.size, run.omega)


@pytest.mark.parametrize("run", CONSISTENT[::4], ids=lambda r: r.row)
def test_measured_traction_recovers_a_signal_built_from_each_rows_mean_and_spread(run):
    """A round trip, not a check against the thesis: the signal is built from the row's own mean
    and σ (a tone and noise, test setup above), so this tests measured_traction's band-limited σ
    from the PSD (eq. 5.8 over 0.1-20 Hz) and its η, η_n arithmetic against the printed ones."""
    t, dbp, v, torque, omega = signals(run)
    m = measured_traction(dbp, v, torque, omega, ROLLING_RADIUS[run.pressure_kpa], t, (0.1, 20.0))
    assert m.dbp_mean == pytest.approx(run.dbp, rel=1e-9)
    assert m.dbp_std == pytest.approx(run.dbp_std, rel=0.01)  # σ from the PSD over the band, as G.2
    assert m.slip == pytest.approx(run.slip, abs=1e-12)
    assert m.eta == pytest.approx(run.eta, rel=0.01)
    assert m.eta_n == pytest.approx(run.eta_n, rel=0.02)


@pytest.mark.parametrize("run", CONSISTENT[::5], ids=lambda r: r.row)
def test_the_node_stage_measures_the_same(run):
    """The efficiency estimator's stage, fed message by message, gives the row's η and η_n."""
    values = defaults() | {"measured_window": SECONDS, "inflation_pressure": run.pressure_kpa * 1e3,
                           "tyre_mass": 1640.0 / 9.81}
    stage = EfficiencyStage(TyreConfig.build(values))
    t, dbp, v, torque, omega = signals(run)
    for i in range(t.size):
        stage.on_drawbar(dbp[i], t[i] + 1.0, t[i] + 1.0)
        stage.on_odom(v[i], t[i] + 1.0, t[i] + 1.0)
        stage.on_joints(["wheel"], [omega[i]], [torque[i]], t[i] + 1.0, t[i] + 1.0)
    m = stage.measure(t[-1] + 1.0, (0.1, 20.0))
    assert m.eta == pytest.approx(run.eta, rel=0.01) and m.eta_n == pytest.approx(run.eta_n, rel=0.02)


def test_dbp_psd_peaks_at_the_tone_and_integrates_to_the_variance():
    run = CONSISTENT[0]
    t, dbp, *_ = signals(run)
    f, s = dbp_psd(t, dbp)
    assert f[np.argmax(s)] == pytest.approx(TONE, abs=f[1])
    assert np.sum(s) * f[1] == pytest.approx(run.dbp_std**2, rel=0.05)


def test_measured_rejects_a_standstill():
    with pytest.raises(Exception, match="positive mean speed"):
        measured_traction(np.ones(10), np.zeros(10), np.ones(10), np.ones(10), 0.36)


# ---------------------------------------------------------------------------------- advice
def _valid(road, op):
    """η_n at ``op``, or −inf where the scalar verdict is invalid (an independent brute force)."""
    p = predict(road, op)
    return -np.inf if assess(p).verdict == "invalid" else float(p.eta_n)


def test_advice_equals_a_brute_force_search_over_valid_points():
    road, op = PowerLawRoad(5e-6, 1.8), OperatingPoint(137.9e3, 4.0, 0.2)
    a = advise(road, op, (80e3, 310.3e3))
    slip_eta = [_valid(road, OperatingPoint(137.9e3, 4.0, float(s))) for s in SLIPS]
    pressures = np.linspace(80e3, 310.3e3, PRESSURE_POINTS)
    p_eta = [_valid(road, OperatingPoint(float(p), 4.0, 0.2)) for p in pressures]
    skipped = int(np.sum(np.isinf(slip_eta)) + np.sum(np.isinf(p_eta)))
    assert 0 < skipped < len(SLIPS) + len(pressures) and a.invalid_points == skipped  # a case with both kinds
    assert a.optimum_slip == pytest.approx(float(SLIPS[int(np.argmax(slip_eta))]))
    assert a.best_pressure == pytest.approx(float(pressures[int(np.argmax(p_eta))]))
    assert a.eta_n_gain == pytest.approx(max(p_eta) - predict(road, op).eta_n, abs=1e-12)
    # What is recommended is valid, and the unrestricted optimum it skipped was not.
    assert assess(predict(road, OperatingPoint(a.best_pressure, 4.0, 0.2))).verdict != "invalid"
    unrestricted = predict(road, OperatingPoint(pressures, 4.0, 0.2)).eta_n
    assert assess(predict(road, OperatingPoint(float(pressures[int(np.argmax(unrestricted))]), 4.0, 0.2))).verdict == "invalid"


def test_no_advice_where_every_point_is_invalid(capsys):
    a = advise(PowerLawRoad(5e-5, 1.8), OperatingPoint(137.9e3, 4.0, 0.2), (80e3, 310.3e3))
    assert (a.optimum_slip, a.best_pressure, a.eta_n_gain) == (None, None, None)
    assert a.invalid_points == len(SLIPS) + PRESSURE_POINTS
    assert main(["advise", "--go", "5e-5", "--n", "1.8", "--pressure", "137900", "--speed", "4"]) == 0
    out = capsys.readouterr().out
    assert out.count("none valid") == 3 and "warning: invalid: the wheel lifts off" in out
    main(["advise", "--go", "5e-5", "--n", "1.8", "--pressure", "137900", "--speed", "4", "--json"])
    got = json.loads(capsys.readouterr().out)
    assert got["optimum_slip"] is None and got["best_pressure"] is None and got["validity"]["verdict"] == "invalid"


def test_advice_moves_the_right_way():
    """Rougher roads and softer tyres want more slip; a soft tyre has most to gain (where valid)."""
    ladder = [PowerLawRoad(go, n) for go, n in ((6e-7, 1.5), (2e-6, 1.6), (5e-6, 1.8), (1e-5, 1.8), (2e-5, 1.8))]
    at = {(i, p): advise(road, OperatingPoint(p, 2.0, 0.2), (80e3, 310.3e3))
          for i, road in enumerate(ladder) for p in (137.9e3, 34.5e3)}
    for p in (137.9e3, 34.5e3):
        slips = [at[(i, p)].optimum_slip for i in range(len(ladder)) if at[(i, p)].optimum_slip is not None]
        assert len(slips) >= 3 and slips == sorted(slips) and slips[-1] > slips[0]  # rougher: more slip
    for i in range(len(ladder)):
        soft, stiff = at[(i, 34.5e3)], at[(i, 137.9e3)]
        if stiff.optimum_slip is not None:
            assert soft.optimum_slip >= stiff.optimum_slip  # softer: at least as much slip
            assert soft.eta_n_gain > 0.1 > stiff.eta_n_gain  # a soft tyre has most to gain
        assert soft.resonance_speed_band is None  # no periodic component


def test_resonance_band_brackets_the_sine_resonance():
    a = advise(SineRoad(0.01, 0.8), OperatingPoint(137.9e3, 3.0, 0.2), (80e3, 310.3e3))
    v_res = 0.8 * float(Tyre().at(137.9e3).natural_frequency)
    low, high = a.resonance_speed_band
    assert low < v_res < high
    v = np.linspace(0.5, 8.0, 751)
    eta = predict(SineRoad(0.01, 0.8), OperatingPoint(137.9e3, v, 0.2)).eta_n
    steepest = v[np.argmin(np.gradient(eta, v))]
    assert low <= steepest <= high  # the sharp drop of Fig. 7.5.1 is inside the band


def test_cli_advise_json(capsys):
    code = main(["advise", "--road", "B", "--pressure", "34500", "--json"])
    got = json.loads(capsys.readouterr().out)
    assert code == 0
    for key in ("optimum_slip", "best_pressure", "eta_n_gain", "resonance_speed_band"):
        assert key in got
    assert 0.02 <= got["optimum_slip"] <= 0.10 and got["resonance_speed_band"] is None
    main(["advise", "--sine", "0.01", "0.8", "--json"])
    band = json.loads(capsys.readouterr().out)["resonance_speed_band"]
    assert isinstance(band, list) and len(band) == 2 and band[0] < band[1]


def test_cli_advise_rejects_a_bad_range(capsys):
    assert main(["advise", "--pressure-range", "300000", "100000"]) == 2
    assert "low < high" in capsys.readouterr().err


# ------------------------------------------------------------------------ on the sample bags
@pytest.fixture(scope="module")
def replays(sample_replay):
    pytest.importorskip("rosbags")
    from roughtrac_ros.bag.samples import RUNS

    return {run: sample_replay(run.name) for run in RUNS if len(run.segments) == 1}


def test_measured_and_predicted_agree_on_the_sample_bags(replays):
    """Stated agreement: the measured η_n of a run lies between the prediction with the quadratic
    damping term (validity.nonlinear_std) and the thesis's linearised one, within 0.015."""
    from roughtrac_ros.bag.samples import SURFACES

    for run, result in replays.items():
        seg = run.segments[0]
        p = predict(SURFACES[run.surface], OperatingPoint(seg.pressure, seg.speed, seg.slip))
        state = Tyre().at(seg.pressure)
        sigma = float(nonlinear_std(p.dbp_std, p.zdot_ms, float(state.recovery * state.damping / seg.speed)))
        shift = p.eta_n - float(efficiencies(p.dbp_mean, sigma, p.speed, p.torque, p.omega)[1])
        predicted = np.mean([e.eta_n for e in result.estimates])
        measured = np.mean([m.values["eta_n"] for m in result.measured])
        assert predicted - shift - 0.015 <= measured <= predicted + 0.015, run.name


def test_advice_on_the_bags_moves_the_right_way(replays):
    by_name = {run.name: result for run, result in replays.items()}

    def last(name, key):
        return by_name[name].estimates[-1].advice.values[key]

    assert last("rough2_34kPa_3mps", "optimum_slip") > last("flat_34kPa_3mps", "optimum_slip")  # rougher: more slip
    assert last("flat_34kPa_3mps", "optimum_slip") >= last("flat_310kPa_3mps", "optimum_slip")  # softer: more
    assert last("flat_34kPa_3mps", "eta_n_gain") > 0.1 > last("flat_310kPa_3mps", "eta_n_gain")
    assert last("sine_34kPa_3mps", "resonance_speed_low") > 0 and last("flat_34kPa_3mps", "resonance_speed_low") == 0
    # Where the wheel hops at every slip and pressure of the sweeps, nothing is recommended.
    for name in ("rough2_310kPa_3mps", "rough2_138kPa_5mps", "classE_138kPa_5mps"):
        est = by_name[name].estimates[-1]
        assert est.state.header.validity == 2 and est.advice.values["invalid_points"] == len(SLIPS) + PRESSURE_POINTS
        assert all(np.isnan(est.advice.values[k]) for k in ("optimum_slip", "best_pressure", "eta_n_gain"))
    # On the sine at 34.5 kPa the wheel keeps contact, but from 80 kPa up it hops: a slip, no pressure.
    sine = by_name["sine_34kPa_3mps"].estimates[-1].advice.values
    assert 0.0 < sine["optimum_slip"] < 0.6 and np.isnan(sine["best_pressure"]) and sine["invalid_points"] >= PRESSURE_POINTS


def _response_chain(values):
    """Profile → enveloped → response frames of the stages, for an analytic class B road (valid advice at 4 m/s)."""
    from roughtrac_ros.graph.profile import ProfileConfig, ProfileStage
    from roughtrac_ros.graph.tyre import EnvelopeStage, ResponseStage

    profile = ProfileStage(ProfileConfig.build(values | {"source": "synthetic", "road_class": "B"}))
    tyre = TyreConfig.build(values)
    frame = profile.on_tick((100, 0), 100.0)
    return frame, ResponseStage(tyre).process(EnvelopeStage(tyre).process(frame, 100.0))


def test_stage_advice_from_the_response_frame_equals_advise_on_the_road():
    """The response frame carries S_y1: the estimator's advice is the advice on the profile frame's road."""
    from roughtrac_ros.model.advice import road_of_frame

    values = defaults() | {"speed": 4.0, "slip": 0.2}
    profile, response = _response_chain(values)
    stage = EfficiencyStage(TyreConfig.build(values))
    stage.process(response, 100.0)
    got = stage.advise(response, 0.2, None)
    road, band = road_of_frame(profile.axis, profile.values["psd_y1"], profile.header.road_go, profile.header.road_n, 4.0)
    want = advise(road, OperatingPoint(values["inflation_pressure"], 4.0, 0.2), (values["advice_pressure_min"], values["advice_pressure_max"]),
                  stage.config.tyre, stage.config.envelope, band)
    assert got.optimum_slip == want.optimum_slip and got.best_pressure == want.best_pressure
    assert got.eta_n_gain == pytest.approx(want.eta_n_gain, abs=1e-12)


def test_stage_advice_is_recomputed_exactly_when_its_inputs_change():
    from roughtrac_ros.graph import frames

    values = defaults() | {"speed": 4.0, "slip": 0.2}
    _, response = _response_chain(values)
    stage = EfficiencyStage(TyreConfig.build(values))
    first = stage.advise(response, 0.2, None)
    assert stage.advise(response, 0.2, None) is first  # the same road and operating point: kept
    assert stage.advise(response, 0.05, None) is not first  # another slip
    rougher = frames.table_frame("response_psd", response.header, response.axis, psd_z=response.values["psd_z"],
                                 psd_y1=4.0 * response.values["psd_y1"])
    a = stage.advise(rougher, 0.2, None)
    assert a is not first and a.optimum_slip >= first.optimum_slip  # a rougher road: at least as much slip
    stage.advise(response, 0.2, None)
    stage.apply(TyreConfig.build(values | {"advice_pressure_max": 200e3}))  # a parameter set: a new config
    assert stage.advise(response, 0.2, None).best_pressure <= 200e3
