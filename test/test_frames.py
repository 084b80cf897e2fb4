"""The frame codec of msg_defs/frames.yaml: round trips, and every malformed frame named."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from roughtrac_ros.graph import frames
from roughtrac_ros.graph.errors import FrameError
from roughtrac_ros.graph.frames import decode, new_header, state_frame, table_frame, to_arrays

TABLES = ["profile_psd", "enveloped_psd", "response_psd"]


def wire(frame):
    """A duck-typed Float64MultiArray (no ROS needed) carrying ``frame``."""
    dims, offset, data = to_arrays(frame)
    return SimpleNamespace(layout=SimpleNamespace(dim=[SimpleNamespace(label=a, size=b, stride=c) for a, b, c in dims],
                                                  data_offset=offset), data=list(data))


def columns(name):
    return [c.name for c in frames.layout(name).columns]


def test_definitions_are_consistent():
    defs = frames.definitions()
    assert len({lay.id for lay in defs.layouts.values()}) == len(defs.layouts)
    assert all(not lay.topic.startswith("/") for lay in defs.layouts.values())  # relative: namespaces work
    assert defs.header[:2] == ("layout_id", "format_version")
    assert frames.layout("profile_psd").axis.label == "spatial_frequency [c/m]"
    assert frames.layout("response_psd").axis.label == "frequency [Hz]"


headers = st.fixed_dictionaries({
    "stamp_sec": st.integers(0, 2**31), "stamp_nanosec": st.integers(0, 999_999_999), "sequence": st.integers(0, 2**40),
    "speed": st.floats(0.01, 100), "inflation_pressure": st.floats(0, 1e6),
    "torque": st.one_of(st.just(math.nan), st.floats(0, 1e4)), "iso_class": st.integers(-1, 7),
})


@st.composite
def tables(draw):
    n = draw(st.integers(2, 300))
    steps = draw(st.lists(st.floats(1e-6, 10.0), min_size=n, max_size=n))
    axis = np.cumsum(steps)
    psd = np.array(draw(st.lists(st.floats(0.0, 1e3), min_size=n, max_size=n)))
    return axis, psd


@given(st.sampled_from(TABLES), headers, tables())
def test_table_round_trip(name, header, table):
    axis, psd = table
    values = {col: psd[::-1] if i % 2 else psd for i, col in enumerate(columns(name))}  # columns kept apart
    frame = table_frame(name, new_header(**header), axis, **values)
    back = decode(wire(frame), name)
    np.testing.assert_array_equal(back.axis, axis)
    for col, psd_col in values.items():
        np.testing.assert_array_equal(back.values[col], psd_col)
    for value, got in zip(frame.header.as_tuple(), back.header.as_tuple()):
        assert (math.isnan(value) and math.isnan(got)) or got == value


@given(headers, st.lists(st.floats(-1e6, 1e6), min_size=11, max_size=11))
def test_state_round_trip(header, values):
    names = [c.name for c in frames.layout("traction_state").columns]
    frame = state_frame("traction_state", new_header(**header), **dict(zip(names, values)))
    back = decode(wire(frame), "traction_state")
    assert [back.values[n] for n in names] == values


def test_the_typed_header_is_the_header_of_msg_defs():
    """frames.Header is written by hand for the type checker; the YAML is the definition: same
    fields, same order, the nullable ones NaN by default, and a file that differs is refused."""
    defs = frames.definitions()
    assert frames.HEADER_FIELDS == defs.header
    assert {n for n in defs.header if math.isnan(getattr(frames.Header(), n))} == defs.nullable
    with pytest.raises(frames.FrameError, match="unknown header fields"):
        frames.new_header(sequence=1, no_such_field=2.0)


def test_a_msg_defs_header_that_differs_from_the_typed_one_is_refused(tmp_path, monkeypatch):
    text = frames.definitions_path().read_text().replace("{name: distance,", "{name: distance_m,")
    (tmp_path / "frames.yaml").write_text(text)
    monkeypatch.setattr(frames, "definitions_path", lambda: tmp_path / "frames.yaml")
    frames.definitions.cache_clear()
    try:
        with pytest.raises(frames.FrameError, match="distance_m"):
            frames.definitions()
    finally:
        monkeypatch.undo()
        frames.definitions.cache_clear()


def test_real_float64multiarray_round_trip():
    pytest.importorskip("std_msgs")
    from roughtrac_ros.nodes.codec import encode

    frame = table_frame("profile_psd", new_header(speed=5.0, sequence=7), np.array([0.1, 0.2, 0.4]), psd_y1=np.array([1.0, 0.5, 0.0]))
    msg = encode(frame)
    assert msg.layout.data_offset == len(frames.definitions().header)
    assert msg.layout.dim[0].label == "spatial_frequency [c/m]" and msg.layout.dim[1].label.endswith("psd_y1 [m^3]")
    back = decode(msg, "profile_psd")
    assert back.header.sequence == 7 and back.values["psd_y1"].tolist() == [1.0, 0.5, 0.0]


def good():
    return wire(table_frame("profile_psd", new_header(speed=5.0), np.array([0.1, 0.2, 0.4]), psd_y1=np.array([1.0, 0.5, 0.2])))


def _set(msg, index, value):
    msg.data[index] = value
    return msg


H = len(frames.definitions().header)
CASES = {
    "layout_id": lambda m: _set(m, 0, 3.0),
    "format_version": lambda m: _set(m, 1, 9.0),
    "not strictly increasing": lambda m: _set(m, H + 2, 0.05),
    "negative PSD": lambda m: _set(m, H + 3, -1.0),
    "psd_y1 has a non-finite": lambda m: _set(m, H + 1, math.nan),
    "axis has a non-finite": lambda m: _set(m, H + 0, math.inf),
    "header speed": lambda m: _set(m, frames.definitions().header.index("speed"), math.nan),
    "data has": lambda m: setattr(m, "data", m.data[:-1]) or m,
    "data_offset": lambda m: setattr(m.layout, "data_offset", 3) or m,
    "dim labels": lambda m: setattr(m.layout.dim[0], "label", "x") or m,
    "expected 2 dims": lambda m: setattr(m.layout, "dim", m.layout.dim[:1]) or m,
    "size/stride": lambda m: setattr(m.layout.dim[1], "stride", 3) or m,
    "stamp_nanosec": lambda m: _set(m, 3, 2e9),
    "not a Float64MultiArray": lambda m: SimpleNamespace(data=[1.0]),
}


@pytest.mark.parametrize("words", list(CASES))
def test_malformed_frames_are_named(words):
    with pytest.raises(FrameError, match=words):
        decode(CASES[words](good()), "profile_psd")


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=60), st.integers(-5, 40),
       st.lists(st.tuples(st.text(max_size=30), st.integers(-3, 50), st.integers(-3, 200)), max_size=3))
def test_decoder_never_crashes(data, offset, dims):
    msg = SimpleNamespace(layout=SimpleNamespace(dim=[SimpleNamespace(label=a, size=b, stride=c) for a, b, c in dims],
                                                 data_offset=offset), data=data)
    for name in TABLES + ["traction_state"]:
        try:
            frame = decode(msg, name)
        except FrameError:
            continue
        assert frame.layout == name  # anything accepted is a valid frame


def test_frames_validate_on_build():
    with pytest.raises(FrameError, match="negative"):
        table_frame("response_psd", new_header(), np.array([1.0, 2.0]), psd_z=np.array([0.0, -1e-9]), psd_y1=np.ones(2))
    with pytest.raises(FrameError, match=r"columns \['psd_z'\] given, the layout has \['psd_z', 'psd_y1'\]"):
        table_frame("response_psd", new_header(), np.array([1.0, 2.0]), psd_z=np.ones(2))
    with pytest.raises(FrameError, match="unknown frame layout"):
        frames.layout("nope")
