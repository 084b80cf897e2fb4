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
    for name in ("roughtrac", "profile_publisher", "enveloping_filter", "tyre_response", "efficiency_estimator"):
        assert (scripts / name).exists(), name


def test_console_script_runs_from_install_space(workspace):
    exe = workspace / "install" / "roughtrac_ros" / "lib" / "roughtrac_ros" / "roughtrac"
    proc = _in_install_space(workspace, f"{exe} predict --json")
    assert proc.returncode == 0, proc.stderr
    assert 0.0 < json.loads(proc.stdout)["eta_n"] < 1.0
    where = _in_install_space(workspace, f"{sys.executable} -c 'import roughtrac_ros; print(roughtrac_ros.__file__)'")
    assert where.stdout.strip().startswith(str(workspace / "install")), where.stdout + where.stderr
