"""colcon builds the ament_python package and its console scripts run from the install space."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
COLCON = Path(sys.executable).parent / "colcon"
pytestmark = pytest.mark.skipif(not COLCON.exists(), reason="colcon-common-extensions not installed")

IGNORE = shutil.ignore_patterns(".venv", ".git", "build", "install", "log", "__pycache__", "*.egg-info", ".pytest_cache", ".hypothesis")


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp("colcon_ws")
    shutil.copytree(REPO, ws / "src" / "roughtrac_ros", ignore=IGNORE)
    proc = subprocess.run([str(COLCON), "build", "--event-handlers", "console_direct-"], cwd=ws, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return ws


def _in_install_space(ws: Path, command: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "AMENT_PREFIX_PATH")}
    script = f". {ws}/install/setup.sh && cd / && {command}"
    return subprocess.run(["sh", "-c", script], capture_output=True, text=True, env=env, timeout=120)


def test_package_is_indexed_and_ships_its_files(workspace):
    share = workspace / "install" / "roughtrac_ros" / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "roughtrac_ros").exists()
    assert (share / "roughtrac_ros" / "package.xml").exists()
    scripts = workspace / "install" / "roughtrac_ros" / "lib" / "roughtrac_ros"
    for name in ("roughtrac", "profile_publisher", "enveloping_filter", "tyre_response", "efficiency_estimator", "vehicle_efficiency"):
        assert (scripts / name).exists(), name


def test_console_script_runs_from_install_space(workspace):
    exe = workspace / "install" / "roughtrac_ros" / "lib" / "roughtrac_ros" / "roughtrac"
    proc = _in_install_space(workspace, f"{exe} predict --json")
    assert proc.returncode == 0, proc.stderr
    assert 0.0 < json.loads(proc.stdout)["eta_n"] < 1.0
    where = _in_install_space(workspace, f"{sys.executable} -c 'import roughtrac_ros; print(roughtrac_ros.__file__)'")
    assert where.stdout.strip().startswith(str(workspace / "install")), where.stdout + where.stderr


# ------------------------------------------------------------------------ the launch file
class _Recorded:
    """A stand-in for a launch action: keeps what it was built with."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Configuration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context.launch_configurations[self.name]


def _launch_module(share: Path):
    """launch/roughtrac.launch.py imported with stand-ins for launch, launch_ros and the package
    index (none of them is installed here; an apt-installed ROS has the real ones)."""
    import importlib.util
    import types

    stubs = {
        "launch": types.SimpleNamespace(LaunchDescription=_Recorded),
        "launch.actions": types.SimpleNamespace(DeclareLaunchArgument=_Recorded, GroupAction=_Recorded, OpaqueFunction=_Recorded),
        "launch.substitutions": types.SimpleNamespace(LaunchConfiguration=_Configuration),
        "launch_ros": types.SimpleNamespace(),
        "launch_ros.actions": types.SimpleNamespace(Node=_Recorded, PushRosNamespace=_Recorded),
        "ament_index_python.packages": types.SimpleNamespace(get_package_share_directory=lambda name: str(share)),
    }
    saved = {name: sys.modules.get(name) for name in stubs}
    sys.modules.update(stubs)
    try:
        spec = importlib.util.spec_from_file_location("roughtrac_launch", share / "launch" / "roughtrac.launch.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module, stubs
    finally:
        for name, old in saved.items():
            if old is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = old


def test_the_launch_file_names_what_the_install_space_holds(workspace):
    import types

    share = workspace / "install" / "roughtrac_ros" / "share" / "roughtrac_ros"
    scripts = workspace / "install" / "roughtrac_ros" / "lib" / "roughtrac_ros"
    module, _ = _launch_module(share)
    description = module.generate_launch_description()
    actions = description.args[0]
    declared = {a.args[0]: a.kwargs["default_value"] for a in actions if "default_value" in a.kwargs}
    assert set(declared) == {"params_file", "vehicle_file", "namespace", "use_sim_time", "managed"}
    assert Path(declared["params_file"]).is_file()  # the package's config/roughtrac.yaml, installed
    opaque = next(a for a in actions if "function" in a.kwargs)

    def nodes(**launch):
        context = types.SimpleNamespace(launch_configurations=declared | launch)
        return opaque.kwargs["function"](context)

    single = nodes()
    assert [n.kwargs["executable"] for n in single] == ["profile_publisher", "enveloping_filter", "tyre_response", "efficiency_estimator"]
    vehicle = nodes(vehicle_file=str(share / "config" / "vehicle.yaml"), use_sim_time="true", managed="true")
    assert len(vehicle) == 2 + 3 * 4 + 1
    for node in single + vehicle:
        assert (scripts / node.kwargs["executable"]).is_file(), node.kwargs["executable"]
        for params in node.kwargs["parameters"]:
            if isinstance(params, str):
                assert Path(params).is_file()
            elif "tyre_file" in params:
                assert Path(params["tyre_file"]).is_file()  # the tyre files ship in share/config/tyres
    rear = next(n for n in vehicle if n.kwargs["namespace"] == "rear_right" and n.kwargs["executable"] == "enveloping_filter")
    assert ("roughness/profile_psd", "/right/roughness/profile_psd") in rear.kwargs["remappings"]
    assert rear.kwargs["arguments"] == ["--managed"] and {"use_sim_time": True} in rear.kwargs["parameters"]
    (group,) = nodes(namespace="machine1")
    assert group.args[0][0].args == ("machine1",) and len(group.args[0]) == 5


def test_the_vehicle_node_runs_from_the_install_space(workspace):
    exe = workspace / "install" / "roughtrac_ros" / "lib" / "roughtrac_ros" / "vehicle_efficiency"
    proc = _in_install_space(workspace, f"{exe} --ros-args -p wheels:=[] 2>&1; echo rc=$?")
    assert "rc=2" in proc.stdout and "names of its driven wheels" in proc.stdout, proc.stdout
