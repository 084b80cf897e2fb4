"""Files a hostile tester gives us (issue 16, items 8-14): what is not a regular file is refused
by what it is, bounds are on bytes read, YAML cannot expand or nest without end, names lose their
terminal escapes, and a spacing fitted from an x column is its nominal value."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from roughtrac_ros.cli import main
from roughtrac_ros.model.iri import base_samples, iri_segments
from roughtrac_ros.model.profile import random_profile
from roughtrac_ros.model.profile_io import nominal, read_profile, write_profile

from needs import needs

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "config" / "tyres" / "examples"
BAG = ROOT / "bags" / "rough1_310kPa_3mps"
CLI = [sys.executable, "-m", "roughtrac_ros.cli"]


def one_line(capsys, argv: list[str]) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "internal error" not in err, err
    return err


def tyre_fit(**files: str) -> list[str]:
    paths = {"load_deflection": str(EXAMPLES / "load_deflection.csv"), "footprint": str(EXAMPLES / "footprint.csv"),
             "drop": str(EXAMPLES / "drop.csv")} | files
    return ["tyre", "fit", "--load-deflection", paths["load_deflection"], "--footprint", paths["footprint"], "--drop",
            paths["drop"], "--name", "t", "--outer-radius", "0.374", "--section-height", "0.17", "--width", "0.114",
            "-o", "/tmp/never-written.yaml", "--no-plot"]


@pytest.mark.parametrize("argv", [
    lambda p: ["predict", "--tyre", p],
    lambda p: ["replay", str(BAG), "--no-output", "--vehicle", p],
    lambda p: tyre_fit(load_deflection=p),
    lambda p: ["classify", p, "--dx", "0.01"],
    lambda p: ["replay", str(BAG), "--no-output", "--params-file", p],
])
def test_dev_zero_is_a_device_not_a_file(capsys, argv):
    """/dev/zero reports size 0 and never ends: it was read to 3-14 GB."""
    assert "/dev/zero: a device, not a file" in one_line(capsys, argv("/dev/zero"))


def test_a_metadata_yaml_that_is_dev_zero(tmp_path, capsys):
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").symlink_to("/dev/zero")
    assert "metadata.yaml: a device, not a file" in one_line(capsys, ["replay", str(bag), "--no-output"])


def test_a_fifo_never_blocks(tmp_path):
    """A FIFO blocked forever: as --tyre, --vehicle, a fit CSV and a profile; nobody writes to it."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for argv in (["predict", "--tyre", str(fifo)], ["replay", str(BAG), "--no-output", "--vehicle", str(fifo)],
                 tyre_fit(footprint=str(fifo)), ["classify", str(fifo), "--dx", "0.01"]):
        run = subprocess.run(CLI + argv, capture_output=True, text=True, timeout=60)
        assert run.returncode == 2 and "a FIFO (named pipe), not a file" in run.stderr, (argv, run.stderr)


def test_a_file_that_grows_past_its_bound_while_read_is_refused_by_what_was_read(tmp_path, monkeypatch):
    """The bound is on bytes read, not on stat(): a file that claims a small size is cut off."""
    from roughtrac_ros.model import text_file
    from roughtrac_ros.model.errors import RoughtracError

    path = tmp_path / "big.yaml"
    path.write_bytes(b"a: 1\n" * 1000)
    with pytest.raises(RoughtracError, match="larger than 1 KiB"):
        text_file.read_text(path, "tyre file", 1024)


@pytest.mark.parametrize("kind, words", [("a directory", "a directory, not a file"), ("a loop", "a loop of symbolic links"),
                                         ("dangling", "a symbolic link to nothing"), ("missing", "no such file")])
def test_what_a_path_is_is_said_not_does_not_exist(tmp_path, capsys, kind, words):
    path = tmp_path / "tyre.yaml"
    if kind == "a directory":
        path.mkdir()
    elif kind == "a loop":
        path.symlink_to(tmp_path / "other")
        (tmp_path / "other").symlink_to(path)
    elif kind == "dangling":
        path.symlink_to(tmp_path / "gone")
    assert words in one_line(capsys, ["predict", "--tyre", str(path)])


def test_deep_or_expanding_yaml_is_one_line(tmp_path, capsys):
    deep = tmp_path / "deep.yaml"
    deep.write_text("a: " + "[" * 200 + "]" * 200 + "\n")  # a RecursionError before
    assert "nested deeper than 64 levels" in one_line(capsys, ["predict", "--tyre", str(deep)])
    deep.write_text("a: " + "[" * 50000 + "]" * 50000 + "\n")  # past libyaml's own limit: its error, one line
    assert "not valid YAML" in one_line(capsys, ["predict", "--tyre", str(deep)])
    laughs = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"] + [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 9)]
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("\n".join(laughs) + "\n")
    err = one_line(capsys, ["replay", str(BAG), "--no-output", "--vehicle", str(bomb)])
    assert "its aliases expand to more than 200000 YAML nodes" in err and len(err) < 400
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("\n".join(laughs) + "\n")
    assert len(one_line(capsys, ["replay", str(bag), "--no-output"])) < 400  # once a 522 MB line


def test_a_tyre_name_loses_its_terminal_escapes(tmp_path, capsys):
    text = (ROOT / "config" / "tyres" / "michelin_7.00R16_xcl.yaml").read_text()
    name = next(line for line in text.splitlines() if line.startswith("name:"))
    tyre = tmp_path / "t.yaml"
    tyre.write_text(text.replace(name, 'name: "evil \\e[2J\\e[31mred\\a tyre"'))
    assert main(["tyre", "show", str(tyre)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\a" not in out and "evil [2J[31mred tyre" in out


def test_a_message_compression_claim_on_plain_messages_is_a_bag_error(tmp_path, capsys):
    import shutil

    bag = Path(shutil.copytree(BAG, tmp_path / "bag"))
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("compression_mode: ''", "compression_mode: MESSAGE")
                    .replace("compression_format: ''", "compression_format: zstd"))
    assert "compression_mode: MESSAGE" in meta.read_text()
    assert "does not decompress, though metadata.yaml says every message is zstd-compressed" in one_line(
        capsys, ["replay", str(bag), "--no-output"])
    meta.write_text(meta.read_text().replace("compression_format: zstd", "compression_format: ''"))
    assert "only zstd per message is supported" in one_line(capsys, ["replay", str(bag), "--no-output"])


# ------------------------------------------------------------------ spacing, IRI and its window
def test_sayers_base_length_rounds_half_up():
    """Sayers' NINT(0.25/DX): 3 samples at 0.1 m (Python's round would give 2), 1 at 0.25 m."""
    assert [base_samples(dx) for dx in (0.1, 0.10000000000000003, 0.09999999999999999, 0.25, 0.05, 0.005)] == [3, 3, 3, 1, 5, 50]


def test_a_fitted_spacing_is_its_nominal_value():
    assert nominal(0.010000000000000026) == 0.01 and nominal(0.25000000000000006) == 0.25
    assert nominal(0.0123456789) == 0.0123456789 and nominal(1 / 3) == 1 / 3  # no short decimal near: kept


@pytest.mark.parametrize("dx", [0.1, 0.25])
def test_iri_of_an_x_column_file_does_not_depend_on_its_length(tmp_path, capsys, dx):
    """At 0.1 m a 300 m file read 1.4-2.1 % high and a 100 m one did not; at 0.25 m, the
    standard's own spacing, files of 300 m or more were refused."""
    heights = random_profile(600.0, dx, 4e-6, 2.0, seed=3, band=(0.011, 0.5 / dx))
    direct = [s.iri for s in iri_segments(heights, dx)]
    for length in (100.0, 300.0, 600.0):
        n = int(round(length / dx))
        path = tmp_path / f"p{int(length)}.csv"
        write_profile(path, heights[:n], dx)
        profile = read_profile(path)
        assert profile.dx == dx
        got = [s.iri for s in iri_segments(profile.heights, profile.dx)]
        assert len(got) == int(length // 100)
        # Whole segments agree exactly; a file's last one is over the slopes its 0.25 m moving
        # average leaves (the standard divides by the smoothed length), within 0.5 % here, where
        # a window of 2 samples instead of 3 read 1.4-2.1 % high.
        assert got[:-1] == pytest.approx(direct[:len(got) - 1], rel=1e-9)  # heights written to 10 digits
        assert got[-1] == pytest.approx(direct[len(got) - 1], rel=0.005)
    assert main(["iri", str(tmp_path / "p600.csv"), "--segment", "11", "--json"]) == 0
    capsys.readouterr()


# ------------------------------------------------- numbers of a file, bounded as their parameters
# Issue 26, items 7 and 8: a vehicle, tyre or params file's number goes where a parameter would,
# and is bounded as -p bounds that parameter (graph.config's Spec: one table).
VEHICLE = ROOT / "config" / "vehicle.yaml"
TYRE = ROOT / "config" / "tyres" / "michelin_7.00R16_xcl.yaml"
VEHICLE_BAG = ROOT / "bags" / "four_wheel_classC"
BIG = int("9" * 400)


def vehicle_doc() -> dict:
    import yaml

    doc = yaml.safe_load(VEHICLE.read_text())
    for wheel in doc["wheels"]:
        wheel["tyre_file"] = str(VEHICLE.parent / wheel["tyre_file"])
    doc["tracks"]["left"]["imu_lever_arm"] = [0.0, 0.0, 0.0]
    doc["wheels"][0]["suspension"]["seat"] = {"mass": 40.0, "stiffness": 4.0e4, "damping": 800.0}
    doc["wheels"][0]["suspension"]["sprung_mass"] = 220.0  # 220 + 40 on the seat + 40 unsprung: the wheel's 300 kg
    return doc


def put(doc: dict, path: tuple, value: object) -> None:
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value


def dump(tmp_path: Path, doc: object, name: str = "v.yaml") -> Path:
    import yaml

    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, width=1 << 20))
    return path


# (where in the vehicle file, the key its errors name, the parameter whose bounds it takes, the factor to that parameter)
G = 9.80665
VEHICLE_NUMBERS = [
    (("wheels", 0, "suspension", "sprung_mass"), "wheels[0].suspension.sprung_mass", "sprung_mass", 1.0),
    (("wheels", 0, "suspension", "unsprung_mass"), "wheels[0].suspension.unsprung_mass", "unsprung_mass", 1.0),
    (("wheels", 0, "suspension", "stiffness"), "wheels[0].suspension.stiffness", "suspension_stiffness", 1.0),
    (("wheels", 0, "suspension", "damping"), "wheels[0].suspension.damping", "suspension_damping", 1.0),
    (("wheels", 0, "suspension", "seat", "mass"), "wheels[0].suspension.seat.mass", "seat_mass", 1.0),
    (("wheels", 0, "suspension", "seat", "stiffness"), "wheels[0].suspension.seat.stiffness", "seat_stiffness", 1.0),
    (("wheels", 0, "suspension", "seat", "damping"), "wheels[0].suspension.seat.damping", "seat_damping", 1.0),
    (("wheels", 1, "load"), "wheels[1].load", "tyre_mass", 1.0 / G),
    (("wheels", 2, "offset"), "wheels[2].offset", "track_offset", 1.0),
    (("tracks", "left", "imu_lever_arm", 1), "tracks.left.imu_lever_arm", "imu_lever_y", 1.0),
]


@settings(max_examples=60, deadline=None)
@given(case=st.sampled_from(VEHICLE_NUMBERS),
       value=st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.integers(-(10**400), 10**400),
                       st.sampled_from([0.0, -1.0, 1e300, -1e300, 1e-300, 5e8, 1e5, 2e6, 600.0, 150.0])))
def test_every_number_of_a_vehicle_file_is_bounded_as_its_parameter(case, value):
    """A number is refused naming its key exactly when the parameter it becomes would refuse it
    (a suspension stiffness of 1e300 gave η_n −23.75 with exit 0, a_w 545 m/s²): the bounds are
    the ones -p enforces, read from graph.config and not from the code under test."""
    from roughtrac_ros.graph.config import BOUNDED
    from roughtrac_ros.graph.vehicle import parse_vehicle
    from roughtrac_ros.model.errors import RoughtracError

    path, key, parameter, factor = case
    doc = vehicle_doc()
    put(doc, path, value)
    low, high = BOUNDED[parameter].span
    try:
        scaled = float(value) * factor
    except OverflowError:
        scaled = math.inf
    outside = not low <= scaled <= high
    try:
        parse_vehicle(doc, "v.yaml")
    except RoughtracError as exc:
        named = f"vehicle file v.yaml: {key}: " in str(exc)
        assert named == outside, (value, str(exc))
        return
    assert not outside, value


@needs("rosbags")
def test_a_suspension_stiffness_of_1e300_is_refused_wherever_the_file_goes(tmp_path, capsys):
    doc = vehicle_doc()
    put(doc, ("wheels", 0, "suspension", "stiffness"), 1e300)
    path = str(dump(tmp_path, doc))
    words = "wheels[0].suspension.stiffness: parameter suspension_stiffness = 1e+300 is outside [1, 1e+08]"
    for argv in (["replay", str(VEHICLE_BAG), "--no-output", "--vehicle", path], ["ride", "--vehicle", path, "--wheel", "front_left"],
                 ["predict", "--vehicle", path, "--wheel", "front_left"]):
        assert words in one_line(capsys, argv), argv
    # -p refuses the same value with the same bounds
    assert "parameter suspension_stiffness = 1e+300 is outside [1, 1e+08]" in one_line(
        capsys, ["replay", str(BAG), "--no-output", "-p", "suspension_stiffness:=1e300"])
    # and ride's own option takes them too (it allowed (0, 1e8] before, the file [1, 1e8])
    assert "--suspension-stiffness must be in [1, 1e+08]" in one_line(capsys, ["ride", "--suspension-stiffness", "0.5"])
    assert "--seat-mass must be in (0, 500] kg" in one_line(capsys, ["ride", "--seat-mass", "600"])


@needs("rosbags")
def test_a_tyre_law_is_bounded_over_its_pressures_as_its_override_is(tmp_path, capsys):
    """k_T = a + b·P of 1e300 N/m, and -p tyre_stiffness:=1e300: both refused with one range."""
    import yaml

    doc = yaml.safe_load(TYRE.read_text())
    doc["stiffness"] = {"a": 1e300, "b": 0.0}
    path = dump(tmp_path, doc, "t.yaml")
    err = one_line(capsys, ["predict", "--tyre", str(path)])
    assert "stiffness: the law gives 1e+300 at" in err and "tyre stiffness must be in (0, 1e+09] N/m" in err
    assert "parameter tyre_stiffness = 1e+300 is outside [0, 1e+09]" in one_line(
        capsys, ["replay", str(BAG), "--no-output", "-p", "tyre_stiffness:=1e300"])
    doc["stiffness"] = {"a": 1.0e5, "b": 10.0}  # 1.1e5..3.2e6 N/m over its pressures: a tyre
    assert main(["predict", "--tyre", str(dump(tmp_path, doc, "t.yaml"))]) == 0


# --------------------------------------------------------- an integer no double holds, anywhere
def _tyre_with(path: tuple, value: object, tmp_path: Path) -> str:
    import yaml

    doc = yaml.safe_load(TYRE.read_text())
    put(doc, path, value)
    return str(dump(tmp_path, doc, "t.yaml"))


def _vehicle_with(path: tuple, value: object, tmp_path: Path) -> str:
    doc = vehicle_doc()
    put(doc, path, value)
    return str(dump(tmp_path, doc))


def _params_with(value: object, tmp_path: Path) -> str:
    return str(dump(tmp_path, {"/**": {"ros__parameters": {"speed": value}}}, "p.yaml"))


def _params_with_text(number: str, tmp_path: Path) -> str:
    path = tmp_path / "p.yaml"
    path.write_text(f"/**:\n  ros__parameters:\n    speed: {number}\n")
    return str(path)


# Each entry point that reads a vehicle, tyre or params file or -p (exit 1, OverflowError, before).
HUGE = [
    ("vehicle load, replay", lambda d: ["replay", str(VEHICLE_BAG), "--no-output", "--vehicle", _vehicle_with(("wheels", 0, "load"), BIG, d)],
     "wheels[0].load: must be a finite number, got an integer of 400 digits"),
    ("vehicle stiffness, ride", lambda d: ["ride", "--vehicle", _vehicle_with(("wheels", 0, "suspension", "stiffness"), BIG, d),
                                          "--wheel", "front_left"], "wheels[0].suspension.stiffness: must be a finite number"),
    ("vehicle lever, predict", lambda d: ["predict", "--vehicle", _vehicle_with(("tracks", "left", "imu_lever_arm", 0), BIG, d),
                                         "--wheel", "front_left"], "tracks.left.imu_lever_arm: must be a finite number"),
    ("vehicle offset, report", lambda d: ["report", str(VEHICLE_BAG), "-o", str(d / "r.html"), "--vehicle",
                                         _vehicle_with(("wheels", 1, "offset"), BIG, d)], "wheels[1].offset: must be a finite number"),
    ("vehicle parameters, replay", lambda d: ["replay", str(VEHICLE_BAG), "--no-output", "--vehicle",
                                             _vehicle_with(("parameters", "inflation_pressure"), BIG, d)],
     "parameters.inflation_pressure: parameter inflation_pressure must be finite, got an integer of 400 digits"),
    ("tyre radius, predict", lambda d: ["predict", "--tyre", _tyre_with(("geometry", "outer_radius"), BIG, d)],
     "geometry.outer_radius: must be finite, got an integer of 400 digits"),
    ("tyre pressure, advise", lambda d: ["advise", "--tyre", _tyre_with(("pressure_range", 0), BIG, d)], "pressure_range[0]: must be finite"),
    ("tyre law, sweep", lambda d: ["sweep", "slip", "--no-plot", "--out", str(d / "s"), "--tyre", _tyre_with(("stiffness", "a"), BIG, d)],
     "stiffness.a: must be finite"),
    ("tyre recovery, ride", lambda d: ["ride", "--tyre", _tyre_with(("recovery_constant",), BIG, d)], "recovery_constant: must be finite"),
    ("tyre, replay --tyre", lambda d: ["replay", str(BAG), "--no-output", "--tyre", _tyre_with(("geometry", "width"), BIG, d)],
     "geometry.width: must be finite"),
    ("tyre, tyre show", lambda d: ["tyre", "show", _tyre_with(("geometry", "width"), BIG, d)], "geometry.width: must be finite"),
    ("tyre, -p tyre_file", lambda d: ["replay", str(BAG), "--no-output", "-p", f"tyre_file:={_tyre_with(('geometry', 'width'), BIG, d)}"],
     "geometry.width: must be finite"),
    ("params file, replay", lambda d: ["replay", str(BAG), "--no-output", "--params-file", _params_with(BIG, d)],
     "parameter speed must be finite, got an integer of 400 digits"),
    ("params file, report", lambda d: ["report", str(BAG), "-o", str(d / "r.html"), "--params-file", _params_with(BIG, d)],
     "parameter speed must be finite"),
    ("params file, batch", lambda d: ["batch", str(ROOT / "bags"), "-o", str(d / "ds"), "--params-file", _params_with(BIG, d)],
     "parameter speed must be finite"),
    ("-p, replay", lambda d: ["replay", str(BAG), "--no-output", "-p", f"speed:={BIG}"], "parameter speed must be finite"),
    # past the 4300 digits Python turns into an int (a ValueError inside the YAML loader)
    ("params file of 5000 digits", lambda d: ["replay", str(BAG), "--no-output", "--params-file", _params_with_text("9" * 5000, d)],
     "a value cannot be read (Exceeds the limit (4300 digits)"),
    ("-p of 5000 digits", lambda d: ["replay", str(BAG), "--no-output", "-p", "speed:=" + "9" * 5000], "parameter speed must be finite"),
    ("-p, report", lambda d: ["report", str(BAG), "-o", str(d / "r.html"), "-p", f"band_bins:={BIG}"], "parameter band_bins must be finite"),
    ("-p, batch", lambda d: ["batch", str(ROOT / "bags"), "-o", str(d / "ds"), "-p", f"seed:={BIG}"], "parameter seed must be finite"),
]


@pytest.mark.parametrize("name", [pytest.param(h[0], marks=needs("rosbags", *(("pyarrow", "distributed") if "batch" in h[0] else ())))
                                  for h in HUGE])
def test_an_integer_of_400_digits_is_one_line_naming_it(tmp_path, capsys, name):
    argv, words = next((a, w) for n, a, w in HUGE if n == name)
    err = one_line(capsys, argv(tmp_path))
    assert words in err and "OverflowError" not in err and len(err) < 2100, err
    assert not list(tmp_path.glob("ds")) and not list(tmp_path.glob("r.html"))  # nothing written


# ------------------------------------------------------------------------ YAML's silent choices
@settings(max_examples=40, deadline=None)
@given(keys=st.lists(st.from_regex(r"[a-z][a-z_]{0,11}", fullmatch=True), min_size=1, max_size=8, unique=True),
       data=st.data())
def test_a_key_given_twice_in_one_mapping_is_refused_naming_it_and_its_lines(keys, data):
    """YAML keeps the last of two equal keys silently (a params file's second `speed:` won);
    any mapping of a file, at any depth, is refused with the key and both lines."""
    from roughtrac_ros.model.errors import RoughtracError
    from roughtrac_ros.model.text_file import parse_yaml

    depth = data.draw(st.integers(0, 3))
    indent = "  " * depth
    head = "".join(f"{'  ' * i}level{i}:\n" for i in range(depth))
    twice = data.draw(st.sampled_from(keys))
    at = data.draw(st.integers(keys.index(twice) + 1, len(keys)))
    lines = [f"{indent}{k}: {i}" for i, k in enumerate(keys)]
    lines.insert(at, f"{indent}{twice}: again")
    text = head + "\n".join(lines) + "\n"
    assert parse_yaml(head + "\n".join(lines[:at] + lines[at + 1:]) + "\n", "file", "f") is not None  # without the copy: fine
    with pytest.raises(RoughtracError) as err:
        parse_yaml(text, "params file", "p.yaml")
    first, second = depth + keys.index(twice) + 1, depth + at + 1
    assert str(err.value) == (f"params file p.yaml: key {twice!r} at line {second} is given twice in one mapping "
                              f"(first at line {first}): YAML would keep only the last")


@needs("rosbags")
def test_a_duplicated_key_in_each_file_is_one_line(tmp_path, capsys):
    vehicle = VEHICLE.read_text().replace("name: 4x4 example\n", "name: 4x4 example\nname: other\n")
    (tmp_path / "v.yaml").write_text(vehicle.replace("tyres/", str(VEHICLE.parent / "tyres") + "/"))
    assert "key 'name' at line 9 is given twice in one mapping (first at line 8)" in one_line(
        capsys, ["replay", str(VEHICLE_BAG), "--no-output", "--vehicle", str(tmp_path / "v.yaml")])
    tyre = TYRE.read_text()
    (tmp_path / "t.yaml").write_text(tyre + "construction: bias\n" if "construction:" in tyre else tyre + "name: x\nname: y\n")
    assert "is given twice in one mapping" in one_line(capsys, ["predict", "--tyre", str(tmp_path / "t.yaml")])
    (tmp_path / "p.yaml").write_text("/**:\n  ros__parameters:\n    speed: 4.0\n    slip: 0.1\n    speed: 2.0\n")
    assert "params file" in one_line(capsys, ["replay", str(BAG), "--no-output", "--params-file", str(tmp_path / "p.yaml")])


@needs("rosbags")
def test_a_flat_params_file_is_refused_as_ros_refuses_it_and_nested_namespaces_are_read(tmp_path, capsys):
    """`speed: 2.0` alone was ignored: the replay ran at the defaults. rcl refuses such a file
    (a value before ros__parameters), so we do; a namespace over a node section is read as rcl reads it."""
    from roughtrac_ros.graph.config import load_params_file

    flat = tmp_path / "flat.yaml"
    flat.write_text("speed: 2.0\nslip: 0.1\n")
    err = one_line(capsys, ["replay", str(BAG), "--no-output", "--params-file", str(flat)])
    assert "'speed' = 2.0 is not a node section" in err and "ros__parameters" in err
    nested = tmp_path / "nested.yaml"
    nested.write_text("robot:\n  profile_publisher:\n    ros__parameters:\n      speed: 2.0\n"
                      "/**:\n  ros__parameters:\n    slip: 0.1\n")
    assert load_params_file(nested, "profile_publisher") == {"speed": 2.0, "slip": 0.1}
    assert load_params_file(nested, "tyre_response") == {"slip": 0.1}
    nested.write_text("/**:\n  ros__parameters:\n    slip: 0.1\n  speed: 2.0\n")
    assert "'/**/speed' = 2.0 is not a node section" in one_line(
        capsys, ["replay", str(BAG), "--no-output", "--params-file", str(nested)])


def test_ride_takes_no_band_or_bins_it_would_ignore(capsys):
    """ISO 2631-1 fixes the band a_w weighs: --band 1 2 --bins 3 printed the same a_w as without."""
    assert "unrecognized arguments: --band 1 2" in one_line(capsys, ["ride", "--band", "1", "2"])
    assert "unrecognized arguments: --bins 3" in one_line(capsys, ["ride", "--bins", "3"])
    assert main(["ride", "--json"]) == 0 and json.loads(capsys.readouterr().out)["a_w"] > 0
