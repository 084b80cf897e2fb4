"""The suite where ROS 2 and the extras are missing (issue 26, item 20): a test that needs them says
so itself (test/needs.py), so the ROS-free tests of its file still run there. A file skips as a
whole only from its top, when every test of it needs the module."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
# What the core install (numpy, scipy, matplotlib, PyYAML) lacks: ROS 2 and its messages, and the extras.
ABSENT = ("rclpy", "rosbags", "pyarrow", "distributed", "dask", "cryptography", "websockets", "foxglove", "duckdb",
          "domain_coordinator", "ament_index_python", "builtin_interfaces", "rosgraph_msgs", "rcl_interfaces")
HIDE = f"""
import importlib.abc, sys
class Absent(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        top = name.split(".")[0]
        if top in {ABSENT!r} or top.endswith(("_msgs", "_srvs")):
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None
sys.meta_path.insert(0, Absent())
import pytest
sys.exit(pytest.main(["--collect-only", "-q", "-p", "no:cacheprovider", {str(HERE)!r}]))
"""


def _module_level_skips(path: Path) -> list[tuple[int, bool]]:
    """(line, after a def) of each module-level ``pytest.importorskip`` of a test file."""
    out, defined = [], False
    for node in ast.parse(path.read_text(), str(path)).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defined = True
        value = node.value if isinstance(node, (ast.Expr, ast.Assign)) else None
        if (isinstance(value, ast.Call) and isinstance(value.func, ast.Attribute) and value.func.attr == "importorskip"
                and isinstance(value.func.value, ast.Name) and value.func.value.id == "pytest"):
            out.append((node.lineno, defined))
    return out


def test_no_file_skips_as_a_whole_from_its_middle():
    """An importorskip below a test or helper skips the tests above it too: they say what they need instead."""
    late = [f"{p.name}:{line}" for p in sorted(HERE.glob("*.py")) for line, after in _module_level_skips(p) if after]
    assert not late, late


def test_without_ros_and_the_extras_the_suite_collects_without_errors():
    run = subprocess.run([sys.executable, "-c", HIDE], capture_output=True, text=True, cwd=HERE.parent, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert "error" not in run.stdout.splitlines()[-1], run.stdout[-3000:]
    # the ROS-free tests of files that hold ROS or bag tests too are there
    collected = {line.split("::")[0] for line in run.stdout.splitlines() if "::" in line}
    for name in ("test_frames", "test_inertial", "test_preview", "test_view", "test_shutdown", "test_vehicle", "test_bags",
                 "test_outputs", "test_fleet"):
        assert f"test/{name}.py" in collected, name
