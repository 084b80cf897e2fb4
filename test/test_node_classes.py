"""The nodes' shared tail, made once (nodes/common.py node_classes): every node module's plain
class, lifecycle class and console script come from the one factory, and are what the hand-written
copies were (issue 26, item 21)."""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

from needs import needs

ROOT = Path(__file__).resolve().parents[1]
NODE_MODULES = ("efficiency_estimator", "enveloping_filter", "preview_estimator", "profile_publisher", "tyre_response",
                "vehicle_efficiency", "view")
RUNNERS = {"RoughtracNode", "ManagedRoughtracNode", "spin_main"}


def test_no_node_module_writes_its_own_tail():
    """Only nodes/common.py names the runners; a module that subclasses one again, or writes a
    main around spin_main, has its own copy of the tail."""
    for path in sorted((ROOT / "roughtrac_ros" / "nodes").glob("*.py")):
        if path.name == "common.py":
            continue
        tree = ast.parse(path.read_text())
        named = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} | {
            a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
        assert not named & RUNNERS, (path.name, named & RUNNERS)
    launchers = ast.parse((ROOT / "roughtrac_ros" / "launchers.py").read_text())
    bodies = [f for f in launchers.body if isinstance(f, ast.FunctionDef) and f.name != "_launch"]
    assert [f.name for f in bodies] == ["_script"]  # one factory, not a function per node


@needs("rclpy")
@pytest.mark.parametrize("module", NODE_MODULES)
def test_each_node_module_has_its_plain_and_lifecycle_class_and_main_from_the_factory(module, monkeypatch):
    from roughtrac_ros.nodes import common

    mod = importlib.import_module(f"roughtrac_ros.nodes.{module}")
    logic = next(v for k, v in vars(mod).items() if k.endswith("Logic") and isinstance(v, type) and v.__module__ == mod.__name__)
    name = logic.__name__.removesuffix("Logic")
    plain, managed = getattr(mod, name), getattr(mod, f"Managed{name}")
    assert plain.__mro__[1:3] == (logic, common.RoughtracNode) and managed.__mro__[1:3] == (logic, common.ManagedRoughtracNode)
    for cls, qualname in ((plain, name), (managed, f"Managed{name}")):
        assert (cls.__name__, cls.__qualname__, cls.__module__) == (qualname, qualname, mod.__name__)
    assert plain.__doc__ == "The plain node." and managed.__doc__ == "The lifecycle node."
    assert mod.main.__doc__ == f"Console script ``{logic.NAME}`` (``--managed`` for the lifecycle node)."
    calls = []
    monkeypatch.setattr(common, "spin_main", lambda p, m, args: calls.append((p, m, args)) or 7)
    assert mod.main(["x", "--managed"]) == 7 and mod.main() == 7
    assert calls == [(plain, managed, ["x", "--managed"]), (plain, managed, None)]


def test_every_console_script_of_setup_is_a_launcher_of_its_node():
    from roughtrac_ros import launchers

    setup_nodes = re.search(r"NODES = (\([^)]*\))", (ROOT / "setup.py").read_text())
    assert setup_nodes is not None and ast.literal_eval(setup_nodes.group(1)) == launchers.NODES
    for node in launchers.NODES:
        script = getattr(launchers, node)
        assert (script.__name__, script.__doc__) == (node, f"``{node}``.")
        assert importlib.util.find_spec(f"roughtrac_ros.nodes.{node}") is not None
