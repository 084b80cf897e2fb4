"""The CLI against hostile and broken input: one line ``roughtrac: error: …`` and exit 2, never a
traceback, a NaN printed as a result, a numpy warning or gigabytes of memory; and a fuzzer that
drives ``main`` with random arguments and files."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from roughtrac_ros.cli import main


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code: int, out: str, err: str, words: str) -> None:
    assert code == 2, (out, err)
    assert err.count("\n") == 1 and err.startswith("roughtrac: error:"), err
    assert words in err, err
    assert "Traceback" not in err and "Warning" not in err


@pytest.fixture()
def files(tmp_path):
    np.save(tmp_path / "empty.npy", np.array([]))
    np.save(tmp_path / "empty2.npy", np.zeros((0, 2)))
    (tmp_path / "wide.csv").write_text("1" * 200_000 + "\n" + "\n".join(["0.1"] * 20) + "\n")
    np.save(tmp_path / "huge.npy", 1e154 * np.random.default_rng(0).standard_normal(1000))
    np.savetxt(tmp_path / "ok.csv", np.random.default_rng(1).standard_normal(2000) * 0.01)
    return tmp_path


CASES = [
    (["classify", "{d}/empty.npy", "--dx", "0.01"], "holds no heights"),
    (["classify", "{d}/empty2.npy", "--dx", "0.01"], "holds no heights"),
    (["classify", "{d}/wide.csv", "--dx", "0.01"], "200000 characters long"),
    (["profile", "{d}/p.csv", "--seed", "-1"], "--seed must be in [0, 4294967295]"),
    (["classify", "{d}/huge.npy", "--dx", "0.01", "--fit-band", "1e-9", "1e3"], "not a road height"),
    (["predict", "--mass", "1e-308"], "--mass must be in [0.1, 100000] kg"),
    (["sweep", "slip", "--road", "sine:1e300:1e-300", "--out", "{d}/s"], "sine amplitude must be in (0, 1] m"),
    (["classify", "{d}/ok.csv", "--dx", "0.01", "--plot", "{d}/psd.xyz"], "unsupported format 'xyz'"),
    (["predict", "--bins", "100000000"], "--bins must be in [2, 20000]"),
    (["sweep", "roughness", "--points", "100000000"], "--points must be in [3, 10000]"),
    (["simulate", "--duration", "40000"], "at most"),
    (["predict", "--slip", "0.999"], "--slip must be in [0, 0.9]"),
    (["predict", "--speed", "nan"], "--speed must be finite"),
    (["predict", "--pressure", "inf"], "--pressure must be finite"),
    (["sweep", "speed", "--points", "5000", "--bins", "5000", "--out", "{d}/s"], "holds in memory at once"),
    (["profile", "{d}/p.csv", "--length", "1e6", "--dx", "1e-5"], "heights, over the"),
    (["iri", "{d}/ok.csv", "--dx", "0.5"], "0.25 m or finer"),
]


@pytest.mark.parametrize("argv,words", CASES, ids=[c[0][0] + ":" + c[1][:24] for c in CASES])
def test_hostile_input_is_one_line_and_exit_2(capsys, files, argv, words):
    one_line_error(*run(capsys, *[a.format(d=files) for a in argv]), words)


def test_no_numpy_warning_reaches_the_user_even_when_numbers_overflow():
    """A subprocess, so that pytest's own warning capture does not hide what a user would see."""
    proc = subprocess.run([sys.executable, "-m", "roughtrac_ros.cli", "predict", "--go", "1", "--n", "0.5", "--speed", "100",
                           "--band", "0.001", "10000"], capture_output=True, text=True)
    assert "RuntimeWarning" not in proc.stderr and "Traceback" not in proc.stderr
    assert proc.returncode in (0, 2) and (proc.returncode == 0 or proc.stderr.count("\n") == 1)
    if proc.returncode == 0:
        assert not re.search(r"\b(nan|inf)\b", proc.stdout)


def test_a_closed_pipe_is_no_error(tmp_path):
    proc = subprocess.run(f"{sys.executable} -m roughtrac_ros.cli sweep slip --json --no-plot --out {tmp_path / 'sweep'} "
                          f"--overwrite --points 400 | head -c 10", shell=True, capture_output=True, text=True)
    assert "Broken pipe" not in proc.stderr and "Traceback" not in proc.stderr and "Error" not in proc.stderr


@pytest.mark.parametrize("module,argv", [
    ("roughtrac_ros.cli", ["record", "odom", "-o", "x"]),
    ("roughtrac_ros.cli", ["run", "--duration", "1"]),
    ("roughtrac_ros.launchers", None),
])
def test_without_the_ros_extra_ros_commands_say_what_to_install(module, argv, tmp_path):
    blocker = "import sys; sys.modules['rclpy'] = None\n"  # as if the ROS 2 wheels were not installed
    if argv is None:
        code = blocker + "from roughtrac_ros.launchers import profile_publisher; sys.exit(profile_publisher())"
    else:
        code = blocker + f"from roughtrac_ros.cli import main; sys.exit(main({argv!r}))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "pip install 'roughtrac_ros[ros]'" in proc.stderr and "ModuleNotFoundError" not in proc.stderr


def test_a_params_file_name_nobody_declares_is_warned_about(capsys, tmp_path):
    bags = __import__("pathlib").Path(__file__).resolve().parents[1] / "bags"
    pytest.importorskip("rosbags")
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    sped: 5\n    speed: 4\n")
    code, out, err = run(capsys, "replay", str(bags / "rough1_310kPa_3mps"), "--no-output", "--json", "--params-file", str(params))
    assert code == 0 and "'sped' is not a roughtrac parameter" in err and "did you mean 'speed'" in err
    params.write_text("/**:\n  ros__parameters:\n    speed: fast\n")
    one_line_error(*run(capsys, "replay", str(bags / "rough1_310kPa_3mps"), "--no-output", "--params-file", str(params)),
                   "parameter speed must be a double")


# ------------------------------------------------------------------------- fuzz
# Edge cases, and numbers near the limits, so that many commands get past parsing and compute.
NUMBERS = (st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12)).map(str)
           | st.sampled_from(["0", "-0", "1e308", "-1e308", "1e-320", "nan", "inf", "", "x", "1,5", "0x10", "5.", ".5"])
           | st.floats(1e-6, 2e6).map(lambda v: f"{v:.6g}")
           | st.sampled_from(["0.001", "0.05", "0.2", "0.9", "1", "3", "20", "137900", "34500", "310300", "1e-5", "0.0035"]))
OPTIONS = {
    "predict": ["--pressure", "--speed", "--slip", "--torque", "--mass", "--radius", "--section-height", "--stiffness",
                "--damping-ratio", "--contact-coefficient", "--recovery-constant", "--go", "--n", "--bins", "--exp-a", "--exp-b"],
    "advise": ["--pressure", "--speed", "--slip", "--go", "--n", "--mass"],
    "classify": ["--dx", "--segment"],
    "iri": ["--dx", "--segment"],
    "profile": ["--length", "--dx", "--seed", "--go", "--n"],
    "sweep": ["--points", "--speed", "--slip", "--bins"],
}
PRINTED_NUMBER = re.compile(r"(?<![A-Za-z_])(nan|inf|NaN|Infinity)(?![A-Za-z_])")


@st.composite
def command_lines(draw):
    command = draw(st.sampled_from(sorted(OPTIONS)))
    argv = [command]
    if command == "sweep":
        argv += [draw(st.sampled_from(["slip", "speed", "pressure", "roughness", "bumps"])), "--no-plot"]
    if command in ("classify", "iri", "profile"):
        argv.append("{file}")
    for option in draw(st.lists(st.sampled_from(OPTIONS[command]), max_size=4, unique=True)):
        argv += [option, draw(NUMBERS)]
    if command in ("predict", "advise", "sweep") and draw(st.booleans()):
        argv += ["--sine", draw(NUMBERS), draw(NUMBERS)] if command != "sweep" else ["--road", f"sine:{draw(NUMBERS)}:{draw(NUMBERS)}"]
    if command != "profile":
        argv.append("--json")
    return argv


FILE_CONTENTS = st.one_of(
    st.binary(max_size=300),
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=60).map(
        lambda v: "\n".join(repr(x) for x in v).encode()),
    st.lists(st.tuples(st.floats(-10, 1e3), st.floats(-1e6, 1e6)), max_size=40).map(
        lambda v: "\n".join(f"{a},{b}" for a, b in v).encode()),
)


@settings(max_examples=int(__import__("os").environ.get("ROUGHTRAC_FUZZ_EXAMPLES", "150")), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(command_lines(), FILE_CONTENTS)
def test_fuzzed_command_lines_exit_0_or_2_and_print_no_non_finite_number(capsys, tmp_path, argv, content):
    path = tmp_path / "input.csv"
    path.write_bytes(content)
    argv = [a.replace("{file}", str(path)) for a in argv]
    if argv[0] == "sweep":
        argv += ["--out", str(tmp_path / "sweep"), "--overwrite"]
    if argv[0] == "profile":
        argv[1] = str(tmp_path / "out.csv")
        argv.append("--overwrite")
    code = main(argv)
    out, err = capsys.readouterr()
    assert code in (0, 2), (argv, err)
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("roughtrac: error:"), (argv, err)
    else:
        assert not PRINTED_NUMBER.search(out), (argv, out)
        if "--json" in argv:
            json.loads(out, parse_constant=lambda c: (_ for _ in ()).throw(AssertionError(f"{c} in JSON")))
    assert "Traceback" not in err and "internal error" not in err, (argv, err)



def test_a_params_file_given_to_ros_is_read_as_ours_before_rcl_takes_its_last_key(tmp_path):
    """rcl keeps the second of two `speed:` keys without a word; run (and every node's main) now
    refuses the file in one line before ROS starts, as replay --params-file does."""
    pytest.importorskip("rclpy")
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    speed: 2.0\n    slip: 0.1\n    speed: 3.0\n")
    proc = subprocess.run([sys.executable, "-m", "roughtrac_ros.cli", "run", "--duration", "1", "--ros-args", "--params-file",
                           str(params)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "key 'speed' at line 5 is given twice in one mapping (first at line 3)" in proc.stderr
