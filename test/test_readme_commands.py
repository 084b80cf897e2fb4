"""The README's two commands as a new user meets them on a fresh clone (issue 26, items 13-16):
`make test` installs nothing and the tests write nothing under the user's home; `make run`
shows a vehicle's wheel on its suspension with verdicts that are ok on ordinary driving, headed
by a line saying what a verdict means; a vehicle graph that gets no input says what it waits for."""

from __future__ import annotations

import collections
import os
import pwd
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from needs import needs

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
MAKE = shutil.which("make")
needs_make = pytest.mark.skipif(MAKE is None, reason="make is not installed")


def dry_run(target: str, tmp_path: Path) -> list[str]:
    """The commands `make TARGET` runs once .venv is set up (make -n, with a venv already stamped)."""
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    (venv / ".installed").touch()  # newer than setup.py: the set-up step is done
    out = subprocess.run([MAKE or "make", "-n", "--no-print-directory", "-C", str(ROOT), target, f"VENV={venv}"],
                         capture_output=True, text=True, timeout=60, check=True).stdout
    return [line.replace(str(venv), "VENV") for line in out.replace("\\\n", " ").splitlines() if line.strip()]


def readme_commands() -> list[str]:
    """The commands of the README's "Two commands" block."""
    block = README.split("## Two commands", 1)[1].split("```sh", 1)[1].split("```", 1)[0]
    return [line.split("#", 1)[0].strip() for line in block.strip().splitlines()]


# ----------------------------------------------------------------------- item 13: nothing installed
def test_the_readme_names_make_run_and_make_test():
    assert readme_commands() == ["make run", "make test"]


@needs_make
def test_make_test_runs_only_the_venvs_tools(tmp_path):
    """No apt-get, sudo or script that could install anything: ruff, mypy and pytest of .venv."""
    commands = dry_run("test", tmp_path)
    assert commands and all(c.startswith("VENV/bin/") for c in commands), commands
    assert [shlex.split(c)[0].rsplit("/", 1)[1] for c in commands] == ["ruff", "mypy", "python"]
    assert "-m pytest" in commands[-1]


def test_ci_installs_chromium_then_runs_the_readmes_test_command():
    lines = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()
             if line.strip() and not line.lstrip().startswith("#")]
    assert lines[-1] == readme_commands()[1]  # CI runs what a user runs
    install = next(i for i, line in enumerate(lines) if "apt-get install" in line and "chromium" in line)
    assert install < len(lines) - 1 and not (ROOT / ".ci" / "chromium").exists()


@pytest.mark.parametrize("target", [
    pytest.param("test/test_report.py::test_page_renders_in_headless_chromium", marks=needs("rosbags")),
    pytest.param("test/test_view_browser.py", marks=needs("rclpy", "websockets", "foxglove", "rosbags"))])
def test_a_browser_test_without_chromium_says_how_to_enable_it(tmp_path, target):
    empty = tmp_path / "bin"
    empty.mkdir()
    env = os.environ | {"PATH": str(empty), "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider", "-p", "no:xdist", target],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    skipped = [line for line in run.stdout.splitlines() if line.startswith("SKIPPED")]
    assert run.returncode == 0 and skipped, run.stdout[-2000:] + run.stderr[-2000:]
    assert all("apt-get install chromium" in line for line in skipped), skipped


# ------------------------------------------------------------------------ item 14: nothing under $HOME
def test_the_test_environment_points_every_writer_outside_the_home():
    home = Path(pwd.getpwuid(os.getuid()).pw_dir).resolve()
    for name in ("HOME", "ROS_HOME", "ROS_LOG_DIR", "MPLCONFIGDIR", "XDG_CONFIG_HOME", "XDG_CACHE_HOME", "DASK_CONFIG"):
        place = Path(os.environ[name]).resolve()
        assert place.is_dir() and home not in (place, *place.parents), (name, place)


def test_what_the_tests_start_writes_nothing_under_home(tmp_path):
    """ROS logging, matplotlib's font cache and Dask's config, in a subprocess that inherits the
    tests' environment, with HOME at an empty folder: nothing appears in it."""
    home = tmp_path / "home"
    home.mkdir()
    script = textwrap.dedent(f"""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        figure = plt.figure()
        figure.text(0.5, 0.5, "η_n")
        figure.savefig({str(tmp_path / "figure.png")!r})
        import os
        try:
            import dask.config
            import distributed
        except ImportError:
            pass
        else:
            dask.config.ensure_file(source=os.path.join(os.path.dirname(distributed.__file__), "distributed.yaml"))
        try:
            import rclpy
        except ImportError:
            pass
        else:
            rclpy.init()
            node = rclpy.create_node("home_probe")
            node.get_logger().info("a line for the log file")
            node.destroy_node()
            rclpy.shutdown()
    """)
    run = subprocess.run([sys.executable, "-c", script], env=os.environ | {"HOME": str(home)}, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert sorted(str(p.relative_to(home)) for p in home.rglob("*")) == []


# --------------------------------------------------------------------- item 15: make run, as a user meets it
def make_run_argv(tmp_path: Path) -> list[str]:
    """The arguments `make run` gives `roughtrac` (after the program)."""
    (command,) = dry_run("run", tmp_path)
    argv = shlex.split(command)
    assert argv[0] == "VENV/bin/roughtrac", command
    return argv[1:]


def make_run_values(argv: list[str]) -> tuple[str, dict[str, object]]:
    """(wheel, every parameter) of make run's graph, as its nodes take them: defaults, the params
    file, -p, then the vehicle file's wheel (the nodes' parameter overrides)."""
    from roughtrac_ros.graph.config import defaults, load_params_file, parse_assignment
    from roughtrac_ros.graph.vehicle import load_vehicle, lone_wheel_values

    assert "--vehicle" in argv and "--wheel" in argv, argv
    vehicle, wheel = argv[argv.index("--vehicle") + 1], argv[argv.index("--wheel") + 1]
    ros = argv[argv.index("--ros-args") + 1:]
    values = defaults()
    for flag, arg in zip(ros[:-1], ros[1:]):
        if flag == "--params-file":
            values |= load_params_file(ROOT / arg)
        elif flag == "-p":
            name, value = parse_assignment(arg)
            values[name] = value
    values["profile_file"] = str(ROOT / str(values["profile_file"]))
    return wheel, values | lone_wheel_values(load_vehicle(ROOT / vehicle), wheel, vehicle)


@needs_make
def test_make_run_is_a_vehicles_wheel_on_its_suspension_and_ok_on_ordinary_driving(tmp_path):
    """Every window of one pass over the sample road, through the stages the nodes run: none
    invalid, 95 % ok (today: 114 of 120 invalid, the thesis's rig hopping off the class D road)."""
    from roughtrac_ros.graph.chain import WheelChain
    from roughtrac_ros.graph.profile import ProfileConfig, ProfileStage

    wheel, values = make_run_values(make_run_argv(tmp_path))
    assert float(values["sprung_mass"]) > 0.0 and values["source"] == "file"  # a quarter car, on the sample road
    config = ProfileConfig.build(values)
    assert config.profile is not None
    heights, dx = config.profile
    stage, chain = ProfileStage(config), WheelChain(values)
    rate, speed = float(values["publish_rate"]), float(values["speed"])
    windows = int(heights.size * dx / (speed / rate))  # one pass over the road
    verdicts: collections.Counter[str] = collections.Counter()
    for k in range(windows):
        t = k / rate
        chain.on_profile(stage.on_tick((int(t), int(round((t % 1.0) * 1e9))), t), t)
        assert chain.efficiency.last is not None
        verdicts[chain.efficiency.last.validity.verdict] += 1
    assert sum(verdicts.values()) == windows >= 100
    assert verdicts["invalid"] == 0 and verdicts["ok"] >= 0.95 * windows, (wheel, dict(verdicts))


@needs_make
@needs("rclpy")
def test_make_run_says_what_runs_and_what_a_verdict_means_before_its_lines(tmp_path):
    argv = make_run_argv(tmp_path)
    if "--duration" in argv:
        argv[argv.index("--duration") + 1] = "8"
    env = os.environ | {"PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    run = subprocess.run([sys.executable, "-m", "roughtrac_ros.cli", *argv], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=180)
    assert run.returncode == 0, run.stderr[-3000:]
    lines = run.stdout.splitlines()
    wheel = argv[argv.index("--wheel") + 1]
    assert lines[0].startswith(f"roughtrac: wheel {wheel} of ") and "on its suspension" in lines[0], lines[:2]
    assert all(word in lines[1] for word in ("verdict ok", "caution", "invalid", "Validity")), lines[:2]
    states = [line for line in lines[2:] if line.startswith(f"[{wheel}] seq")]
    assert states and len(states) == len(lines) - 2, lines
    assert all(re.search(r"\[(ok|caution)\]$", line) for line in states), states


# ------------------------------------------------------------------ item 16: PATH, waiting, the bags
def test_the_readme_says_how_to_put_the_venvs_roughtrac_on_path():
    two = README.split("## Two commands", 1)[1].split("\n## ", 1)[0]
    assert ". .venv/bin/activate" in two and ".venv/bin/roughtrac" in two


def test_the_readme_counts_the_bags_there_are():
    bags = sorted(p.parent.name for p in (ROOT / "bags").glob("*/metadata.yaml"))
    said = re.search(r"`bags/` holds (\d+) recordings: ([^.]*)\.", README.replace("\n", " "))
    assert said, "README 'Bags' does not say how many recordings bags/ holds"
    from roughtrac_ros.bag.body_samples import BODY_RUNS
    from roughtrac_ros.bag.samples import RUNS

    parts = [int(n) for n in re.findall(r"(?<![\w.])(\d+) (?=simulated|four-wheel|runs|lidar)", said.group(2))]
    assert int(said.group(1)) == len(bags) == sum(parts), (said.group(0), bags)
    assert parts == [len(RUNS), 1, len(BODY_RUNS), 1], parts  # single-wheel, four-wheel, body, lidar (make_samples.py)


@needs("rclpy", "nav_msgs", "sensor_msgs", "rosgraph_msgs")
def test_a_vehicle_graph_without_input_says_what_it_waits_for(capsys):
    """`roughtrac run --vehicle` fed nothing printed nothing; its monitor now says, after a grace
    period, which inputs have no publisher, and says it again when that changes."""
    import functools

    ros_helpers = pytest.importorskip("ros_helpers")
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Range
    from std_msgs.msg import Float64MultiArray

    from roughtrac_ros.graph.vehicle import load_vehicle, vehicle_inputs
    from roughtrac_ros.nodes.common import FRAME_QOS
    from roughtrac_ros.nodes.graph import VehicleMonitor

    inputs = vehicle_inputs(load_vehicle(ROOT / "config" / "vehicle.yaml"))
    assert inputs == ["/left/range", "/right/range", "/odom"]
    said: list[str] = []

    def warned(text: str) -> bool:
        said.extend(capsys.readouterr().err.splitlines())
        return any(text in line for line in said)

    graph = ros_helpers.Graph()
    try:
        graph.add(functools.partial(VehicleMonitor, None, 1.0, 1.0, inputs, 0.3, ("front_left", "rear_right"), ("left",)),
                  use_sim_time=True)
        assert graph.spin_until(lambda: warned("nothing publishes"), 10.0)
        assert said == ["roughtrac: warning: no vehicle state after 0 s: nothing publishes /left/range, /right/range, "
                        "/odom, /clock yet (a state needs every track's ranger, /odom for the distance and, on "
                        "use_sim_time, /clock: start the vehicle's drivers or `roughtrac replay BAG --live`)"], said
        graph.spin_for(1.0)
        assert not warned("/odom, /clock") or len(said) == 1  # said once while nothing changes
        probe = ros_helpers.Probe(graph.context)
        graph.nodes.append(probe)
        probe.publisher(Odometry, "/odom")
        assert graph.spin_until(lambda: warned("nothing publishes /left/range, /right/range, /clock yet"), 10.0), said
        assert len(said) == 2, said
        for name in ("/left/range", "/right/range", "/clock"):
            probe.publisher(Range if "range" in name else Clock, name)
        assert graph.spin_until(lambda: warned("its inputs published: no profile window yet from track left ("), 10.0), said
        probe.publisher(Float64MultiArray, "/left/roughness/profile_psd", FRAME_QOS).publish(Float64MultiArray())
        assert graph.spin_until(lambda: warned("its inputs published: no state yet from front_left, rear_right ("), 10.0), said
        probe.publisher(Float64MultiArray, "/front_left/traction/state", FRAME_QOS).publish(Float64MultiArray())
        assert graph.spin_until(lambda: warned("its inputs published: no state yet from rear_right ("), 10.0), said
        assert len(said) == 5, said
    finally:
        graph.close()
