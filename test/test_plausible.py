"""Physically impossible states are refused and counted, never published (issue 16, item 4):
the hostile tester's three cases, each checked at the stage every node and replay shares."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roughtrac_ros.graph import frames
from roughtrac_ros.graph.config import defaults
from roughtrac_ros.graph.efficiency import EfficiencyStage
from roughtrac_ros.graph.profile import ProfileConfig, ProfileStage, analytic_road_info, profile_frame
from roughtrac_ros.graph.tyre import EnvelopeStage, ResponseStage, TyreConfig, enveloped_frame, response_frame
from roughtrac_ros.model import OperatingPoint, PowerLawRoad, predict
from roughtrac_ros.model.errors import RoughtracError
from roughtrac_ros.model.plausible import MAX_RMS_HEIGHT, check_efficiency, check_rms_height
from roughtrac_ros.model.response import FrequencyBand


def _response(go: float) -> frames.Frame:
    """A response frame of the analytic road S = Go·Ω^-2 at the defaults (V 5 m/s, 310 kPa)."""
    values = defaults()
    config = TyreConfig.build(values)
    band = FrequencyBand(values["band_low"], values["band_high"], int(values["band_bins"]))
    profile = profile_frame(analytic_road_info(PowerLawRoad(go, 2.0)), 5.0, band, (1, 0), 0)
    return response_frame(enveloped_frame(profile, config.tyre, config.envelope, 310.3e3), config.tyre)


def test_the_rms_check_is_parseval():
    """White noise of density S over a band B has variance S·B: refused exactly past (1 m)²."""
    axis = np.linspace(0.0, 4.0, 401)
    check_rms_height(axis, np.full(axis.size, 0.99 * MAX_RMS_HEIGHT**2 / 4.0), "white")
    with pytest.raises(RoughtracError, match="RMS height of 1.01 m"):
        check_rms_height(axis, np.full(axis.size, 1.0201 * MAX_RMS_HEIGHT**2 / 4.0), "white")


def test_a_hostile_but_finite_response_frame_is_refused_not_published():
    """Finite PSD columns of 1e12 m²/Hz once made traction/eta_n publish −1.4e16."""
    stage = EfficiencyStage(TyreConfig.build(defaults()))
    honest = _response(4e-6)
    pred, state = stage.process(honest, 1.0)
    assert pred.eta_n == pytest.approx(predict(PowerLawRoad(4e-6, 2.0), OperatingPoint(310.3e3, 5.0, defaults()["slip"])).eta_n,
                                       rel=1e-6)
    hostile = frames.Frame(honest.layout, honest.header, honest.axis,
                           {"psd_z": honest.column("psd_z") * 1e15, "psd_y1": honest.column("psd_y1")})
    with pytest.raises(RoughtracError, match="RMS height"):
        stage.process(hostile, 2.0)


@pytest.mark.parametrize("scale", [1e9, 1e15])
def test_hostile_profile_and_enveloped_frames_are_refused_at_the_first_stage(scale):
    values = defaults()
    honest = _response(4e-6)
    config = TyreConfig.build(values)
    band = FrequencyBand(values["band_low"], values["band_high"], int(values["band_bins"]))
    profile = profile_frame(analytic_road_info(PowerLawRoad(4e-6, 2.0)), 5.0, band, (1, 0), 0)
    assert honest.rows.size
    loud = frames.Frame(profile.layout, profile.header, profile.axis, {"psd_y1": profile.column("psd_y1") * scale})
    with pytest.raises(RoughtracError, match="RMS height"):
        EnvelopeStage(config).process(loud, 1.0)
    enveloped = enveloped_frame(profile, config.tyre, config.envelope, 310.3e3)
    loud = frames.Frame(enveloped.layout, enveloped.header, enveloped.axis,
                        {k: v * scale for k, v in enveloped.values.items()})
    with pytest.raises(RoughtracError, match="RMS height"):
        ResponseStage(config).process(loud)


def test_efficiency_above_one_is_refused():
    check_efficiency(0.9, 0.8, "ok")
    for eta, eta_n in ((1.01, 0.5), (0.5, 12.05), (-1.4e16, -1.4e16), (math.nan, 0.5)):
        with pytest.raises(RoughtracError, match="physically impossible"):
            check_efficiency(eta, eta_n, "state")


def test_a_measured_speed_the_wheel_cannot_give_is_refused_and_counted():
    """odom 50 m/s (inside its limit) with the wheel at 10.4 rad/s once published a measured
    η_n of 12.05: ground speed 13× the rim speed."""
    values = defaults() | {"measured_window": 4.0}
    warned: list[str] = []
    stage = EfficiencyStage(TyreConfig.build(values), warn=warned.append)
    t = np.arange(0.0, 6.0, 0.01)
    rng = np.random.default_rng(1)
    for ti in t:
        stage.on_drawbar(900.0 + 20.0 * rng.standard_normal(), ti, ti)
        stage.on_odom(50.0, ti, ti)
        stage.on_joints(["wheel"], [10.4], [330.0], ti, ti)
    assert stage.measure(5.9, (0.1, 20.0)).eta_n > 1.0  # what would have gone out
    assert stage.measured_frames(6.0) == [] and stage.measured_refused == 1
    assert "not published" in warned[-1]
    stage2 = EfficiencyStage(TyreConfig.build(values))  # the same wheel at a speed it can give
    for ti in t:
        stage2.on_drawbar(900.0 + 20.0 * rng.standard_normal(), ti, ti)
        stage2.on_odom(3.5, ti, ti)
        stage2.on_joints(["wheel"], [10.4], [330.0], ti, ti)
    (name, frame), *_ = stage2.measured_frames(6.0)
    assert name == "measured_state" and 0.0 < frame.field("eta_n") < 1.0 and stage2.measured_refused == 0


def test_a_ranger_reading_inside_an_absurd_max_range_is_no_height():
    stage = ProfileStage(ProfileConfig.build(defaults() | {"source": "range"}))
    stage.on_odom(3.0, 0.0, 0.0)
    assert stage.on_range(0.0, 1e30, 0.0, 1e31, 0.0) == [] and stage.dropped_readings == 1
    assert stage.on_range(0.01, 0.5, 0.0, 1e31, 0.01) == [] and stage.dropped_readings == 1  # a real reading is kept


def test_a_reading_that_arrives_after_its_frame_was_computed_is_counted_and_said():
    """Live equals offline only if a frame's inputs are there when it is evaluated; under load
    (run --vehicle --processes on a busy machine) they were not, and the states differed from
    offline with no word. Such a reading is now counted and said."""
    from roughtrac_ros.graph.timing import Freshness

    said: list[str] = []
    pressure = Freshness("tyre_pressure", "inflation_pressure", said.append)
    pressure.update(137.9e3, now=1.0, stamp=1.0)
    assert pressure.get(now=1.6, timeout=0.5, fallback=0.0, at=1.5) == (137.9e3, "topic")  # the frame at 1.5 s
    pressure.update(140.0e3, now=1.7, stamp=1.2)  # stamped before the frame, arrived after it was computed
    assert pressure.late == 1 and "arrived after the frame at 1.500 s was computed without it" in said[-1]
    pressure.update(141.0e3, now=1.8, stamp=1.6)  # after the frame: in time for the next one
    assert pressure.late == 1 and len(said) == 1
    pressure.update(137.9e3, now=0.1, stamp=0.1)  # a replay loop: time went back, nothing is late
    pressure.update(137.9e3, now=0.2, stamp=0.2)
    assert pressure.late == 1


def test_lost_ranger_readings_are_counted_from_the_gaps_in_their_stamps():
    """A steady 250 Hz ranger: jitter of ±20 % is no loss; three readings missing are three."""
    from roughtrac_ros.graph.timing import ReadingGaps

    said: list[str] = []
    gaps = ReadingGaps("range", said.append)
    rng = np.random.default_rng(2)
    stamps = list(np.arange(0.0, 2.0, 0.004) + rng.uniform(-0.0008, 0.0008, 500))
    for t in stamps[:200] + stamps[203:]:  # readings 200, 201 and 202 never arrive
        gaps.see(float(t))
    assert gaps.lost == 3 and len(said) == 1 and "3 reading(s) lost before t = 0.8" in said[0]
    gaps.see(0.0)  # a replay loop: the rate is learnt again, nothing counted
    for t in np.arange(0.004, 0.5, 0.004):
        gaps.see(float(t))
    assert gaps.lost == 3
