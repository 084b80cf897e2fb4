"""One verdict name (model/validity.py verdict_name): every place that turns a frame header's
validity code into a word, a count, a colour or a page's class gives the same name for each level
and for NaN (unjudged), walked here caller by caller on a real vehicle replay whose states are
given every code in turn (issue 26, item 21)."""

from __future__ import annotations

import dataclasses
import io
import math
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from roughtrac_ros.graph import frames
from roughtrac_ros.graph.config import defaults
from roughtrac_ros.graph.errors import FrameError
from roughtrac_ros.model import validity

from needs import needs

ROOT = Path(__file__).resolve().parents[1]
NAN = math.nan
# The codes a header carries and, written out by hand (not from LEVELS), the word each must read as.
CODES = (0.0, 1.0, 2.0, NAN)
WORDS = ("ok", "caution", "invalid", "unjudged")


def _coded(frame: frames.Frame, code: float) -> frames.Frame:
    return dataclasses.replace(frame, header=frame.header.replace(validity=code))


def _cycle(n: int) -> list[float]:
    return [CODES[i % len(CODES)] for i in range(n)]


def _words(n: int) -> list[str]:
    return [WORDS[i % len(WORDS)] for i in range(n)]


def _counts(n: int) -> dict[str, int]:
    words = _words(n)
    return {w: words.count(w) for w in WORDS}


@pytest.fixture(scope="module")
def replayed():
    """The four-wheel sample bag replayed as config/vehicle.yaml, every state (the vehicle's and
    each wheel's) given the codes 0, 1, 2, NaN in turn."""
    from roughtrac_ros.bag.replay import replay_vehicle
    from roughtrac_ros.graph.vehicle import load_vehicle

    v = replay_vehicle(ROOT / "bags" / "four_wheel_classC", None, defaults(), load_vehicle(ROOT / "config" / "vehicle.yaml"),
                       progress=False)
    for wheel in v.wheels.values():
        for e, code in zip(wheel.estimates, _cycle(len(wheel.estimates))):
            e.state = _coded(e.state, code)
    coded = []
    for (ns, state, table), code in zip(v.vehicle, _cycle(len(v.vehicle))):
        column = np.zeros(len(table.labels))
        column[0] = code  # the first wheel is the worst, as the vehicle's code says; the others ok
        coded.append((ns, _coded(state, code), dataclasses.replace(table, values=table.values | {"validity": column})))
    v.vehicle = coded
    return v


def _data_verdicts(page: str, table: str = "windows") -> list[str]:
    section = page[page.index(f'<table class="{table}">'):]
    return re.findall(r'data-verdict="([^"]*)"', section[:section.index("</table>")])


# ------------------------------------------------------------------------------ the home
def test_the_one_home_names_every_code_and_refuses_a_code_no_verdict_has():
    assert [validity.verdict_name(c) for c in CODES] == list(WORDS)
    assert validity.NAMES == WORDS and validity.LEVELS == WORDS[:3]
    for bad in (3.0, -1.0, 0.5, math.inf, -math.inf, 1e300):
        with pytest.raises(ValueError, match="validity code"):
            validity.verdict_name(bad)  # -1 was LEVELS[-1], "invalid"; 3 an IndexError
    assert validity.verdict_counts([0.0, 2.0, NAN, 2.0]) == {"ok": 1, "caution": 0, "invalid": 2, "unjudged": 1}
    assert validity.counts_text({"ok": 1, "caution": 0, "invalid": 2, "unjudged": 0}) == "1 ok, 0 caution, 2 invalid"
    assert validity.counts_text({"ok": 1, "caution": 0, "invalid": 2, "unjudged": 3}) == "1 ok, 0 caution, 2 invalid, 3 unjudged"


@pytest.mark.parametrize("code", [3.0, -1.0, 1.5, math.inf])
def test_a_frame_whose_validity_is_no_code_is_refused_when_decoded(code):
    from test_frames import wire

    frame = frames.state_frame("traction_state", frames.new_header(validity=0.0),
                               **{c.name: 0.5 for c in frames.layout("traction_state").columns})
    msg = wire(frame)
    msg.data[frames.HEADER_FIELDS.index("validity")] = code
    with pytest.raises(FrameError, match=r"traction_state: (validity code|header validity is inf)"):
        frames.decode(msg, "traction_state")  # a reader met it: the view's verdict_name raised in its callback
    with pytest.raises(FrameError, match=r"traction_state: (validity code|header validity is inf)"):
        frames.state_frame("traction_state", frame.header.replace(validity=code), **frame.values)  # nor written
    for good, word in zip(CODES, WORDS):
        msg.data[frames.HEADER_FIELDS.index("validity")] = good
        assert validity.verdict_name(frames.decode(msg, "traction_state").header.validity) == word


# ------------------------------------------------------------------------------ the replay summaries and the console
@needs("rosbags")
def test_the_summaries_count_every_verdict_and_nan_as_unjudged(replayed):
    wheel = replayed.wheels["front_left"]
    s = wheel.summary()  # raised on NaN: LEVELS[int(nan)]
    assert s["validity"] == _counts(len(wheel.estimates))
    assert len(s["invalid_windows"]) == _counts(len(wheel.estimates))["invalid"]
    valid = [e.eta_n for e, w in zip(wheel.estimates, _words(len(wheel.estimates))) if w != "invalid"]
    assert s["eta_n_mean_valid"] == pytest.approx(np.mean(valid))
    assert replayed.summary()["validity"] == _counts(len(replayed.vehicle))  # NaN was left out of every count


# ------------------------------------------------------------------------------ the reports
@needs("rosbags")
def test_the_single_wheel_report_names_every_window_and_draws_nan_unmarked(replayed):
    from roughtrac_ros import report

    wheel = replayed.wheels["front_left"]
    assert _data_verdicts(report._windows_table(wheel)) == _words(len(wheel.estimates))  # raised on NaN
    assert report.eta_plot(wheel).startswith("data:image/png")  # int(nan) raised here too


@needs("rosbags")
def test_the_vehicle_report_shows_an_unjudged_state_as_unjudged_not_ok(replayed):
    """The vehicle page's windows table showed a state without a verdict (NaN) as "ok"."""
    from roughtrac_ros import report

    # The wheels' own windows all judged (caution): only the vehicle's states carry a NaN.
    wheels = {n: dataclasses.replace(w, estimates=[dataclasses.replace(e, state=_coded(e.state, 1.0)) for e in w.estimates])
              for n, w in replayed.wheels.items()}
    page = report.render_vehicle("four_wheel_classC", dataclasses.replace(replayed, wheels=wheels), defaults())
    assert _data_verdicts(page) == _words(len(replayed.vehicle))
    counts = _counts(len(replayed.vehicle))
    assert (f"{counts['ok']} ok, {counts['caution']} caution, {counts['invalid']} invalid, {counts['unjudged']} unjudged windows"
            in page)


# ------------------------------------------------------------------------------ the fleet's rows
@needs("rosbags")
def test_the_fleet_rows_name_every_verdict(replayed):
    from roughtrac_ros.fleet.rows import summary_row, vehicle_rows, window_rows

    wheel = replayed.wheels["front_left"]
    rows = window_rows(wheel, "bag", "truck", "front_left", [])
    assert [r["validity"] for r in rows] == _words(len(rows))
    assert [r["validity"] for r in vehicle_rows(replayed, "bag", "truck")] == _words(len(replayed.vehicle))
    assert summary_row(rows, "bag", "truck", 0, 1.0, 1.0, [])["invalid_share"] == pytest.approx(_counts(len(rows))["invalid"] / len(rows))


# ------------------------------------------------------------------------------ the live view and the cab page
@needs("rosbags")
def test_the_view_and_the_cab_page_name_every_verdict_and_colour_only_the_levels(replayed):
    from roughtrac_ros.graph.view import CabView, message, schema

    cab_html = (ROOT / "roughtrac_ros" / "cab.html").read_text()
    js = re.search(r"const LEVELS = (\[[^\]]*\]);", cab_html)
    assert js is not None and tuple(re.findall(r'"([^"]+)"', js.group(1))) == validity.LEVELS  # the page's copy
    for level in validity.LEVELS:
        assert re.search(rf"\.{level} \{{ color: #[0-9a-f]{{6}}; \}}", cab_html), level  # each level has its colour
    assert set(schema("traction_state")["properties"]["verdict"]["enum"]) == set(WORDS)
    wheel = replayed.wheels["front_left"]
    for e, word in zip(wheel.estimates, _words(len(wheel.estimates))):
        assert message("traction_state", e.state)["verdict"] == word
        cab = CabView()
        cab.on_frame("front_left/traction/state", e.state, 0.0)
        assert cab.snapshot(0.0)["verdict"] == word and cab.snapshot(0.0)["wheels"][0]["verdict"] == word
    for (_, state, _), word in zip(replayed.vehicle, _words(len(replayed.vehicle))):
        cab = CabView()
        cab.on_frame("vehicle/state", state, 0.0)
        assert cab.snapshot(0.0)["verdict"] == word
        assert (cab.snapshot(0.0)["banner"] != "") is (word == "invalid")


# ------------------------------------------------------------------------------ the nodes' lines and diagnostics
@needs("rosbags", "rclpy")
def test_the_run_lines_and_the_vehicle_diagnostics_name_every_verdict(replayed):
    from test_frames import wire

    from roughtrac_ros.nodes.common import ERROR, OK, WARN
    from roughtrac_ros.nodes.graph import TractionMonitor, VehicleMonitor
    from roughtrac_ros.nodes.vehicle_efficiency import VehicleEfficiencyLogic

    out = io.StringIO()
    node = SimpleNamespace(out=out, period=0.0, _last=-1e9, received=0, label="/",
                           get_logger=lambda: pytest.fail("a state was refused"))
    wheel = replayed.wheels["front_left"]
    for e in wheel.estimates:
        TractionMonitor._on_state(node, wire(e.state))  # type: ignore[arg-type]
    assert re.findall(r"\[(\w+)\]$", out.getvalue(), re.M) == _words(len(wheel.estimates))

    out = io.StringIO()
    monitor = SimpleNamespace(out=out, period=0.0, _last=-1e9, received=0, _states={}, _tables={},
                              gaps=SimpleNamespace(see=lambda t: ""), get_logger=lambda: pytest.fail("a state was refused"))
    for _, state, table in replayed.vehicle:
        VehicleMonitor._on(monitor, "vehicle_state", wire(state))  # type: ignore[arg-type]
        VehicleMonitor._on(monitor, "vehicle_wheels", wire(table))  # type: ignore[arg-type]
    assert re.findall(r"\[(\w+)\]  \|", out.getvalue()) == _words(len(replayed.vehicle))

    levels = {"ok": OK, "caution": WARN, "invalid": ERROR, "unjudged": OK}
    first = replayed.vehicle[0][2].labels[0]
    for (_, state, table), word in zip(replayed.vehicle, _words(len(replayed.vehicle))):
        stage = SimpleNamespace(wheels=tuple(table.labels), skipped=0, last=(state, table))
        node = SimpleNamespace(stage=stage, windows=SimpleNamespace(count=1, rate=1.0))
        level, text, _ = VehicleEfficiencyLogic.diagnostic_values(node)  # type: ignore[arg-type]
        assert level == levels[word], (word, text)
        if word in ("caution", "invalid"):
            assert text.endswith(f"at {first}")
        else:
            assert text.endswith(f"({word})")  # NaN read "unknown" here, "unjudged" on the run line
