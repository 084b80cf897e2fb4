"""The layers, as the README draws them: ``model/`` (physics) under ``graph/`` (the nodes' logic)
under everything that speaks ROS, bags or a command line. Neither of the two lower layers may
import upwards, not even inside a function: the nodes, the CLI and the replay share them.

What is "upwards" is read from the tree, not listed by hand (issue 26, item 19): every module and
package of roughtrac_ros beside the two lower layers is above them, and outside roughtrac_ros the
lower layers may import only the standard library and the numerical libraries every install has,
so a new upper module, or any ROS package however named, is caught without editing this file."""

from __future__ import annotations

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "roughtrac_ros"
LOWER = ("model", "graph")  # bottom first: each may import only itself and what is below it
LIBRARIES = ("numpy", "scipy", "yaml")  # of setup.py's install_requires, what the lower layers may use


def upper(package: Path) -> tuple[str, ...]:
    """Every module and package directly in ``package`` but the lower layers, as dotted names."""
    names = tuple(f"{package.name}.{m.name}" for m in pkgutil.iter_modules([str(package)]) if m.name not in LOWER)
    assert names, f"no module found in {package}"
    return names


def forbidden(layer: str, package: Path) -> tuple[str, ...]:
    """The roughtrac_ros modules ``layer`` may not import: the upper ones and the lower layers above it."""
    return upper(package) + tuple(f"{package.name}.{name}" for name in LOWER[LOWER.index(layer) + 1:])


def outside(module: str) -> bool:
    """Whether ``module`` is neither roughtrac_ros's, the standard library's nor one of LIBRARIES."""
    top = module.split(".")[0]
    return top not in (PACKAGE.name, *LIBRARIES) and top not in sys.stdlib_module_names


def imports(path: Path) -> list[tuple[int, str]]:
    """Every module ``path`` imports (at any depth), as absolute dotted names, with its line."""
    package = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            # `from . import x` may import a module x: name it, so a submodule is seen too
            out += [(node.lineno, f"{module}.{alias.name}") for alias in node.names] + [(node.lineno, module)]
    return out


def violations(layer: str) -> list[str]:
    """The imports of ``layer``'s modules that reach a layer above it, or outside the package's core."""
    found = []
    bad = forbidden(layer, PACKAGE)
    for path in sorted((PACKAGE / layer).rglob("*.py")):
        for line, module in imports(path):
            if outside(module) or any(module == b or module.startswith(b + ".") for b in bad):
                found.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports {module}")
    return found


@pytest.mark.parametrize("layer", LOWER)
def test_a_lower_layer_never_imports_an_upper_one(layer):
    assert (PACKAGE / layer / "__init__.py").exists()
    assert not violations(layer), "\n".join(violations(layer))


def test_the_upper_modules_are_the_trees():
    """The ones a hand-kept list had missed are there, and no lower layer is."""
    found = upper(PACKAGE)
    for name in ("nodes", "cli", "bag", "fleet", "live_view", "launchers", "extras", "keystore", "outputs"):
        assert f"roughtrac_ros.{name}" in found, name
    assert not {"roughtrac_ros.model", "roughtrac_ros.graph"} & set(found)


def test_the_walk_sees_an_import_inside_a_function_and_a_relative_one(tmp_path, monkeypatch):
    """The check can fail: a module of the graph layer that imports the nodes is named."""
    fake = tmp_path / "roughtrac_ros"
    (fake / "graph").mkdir(parents=True)
    (fake / "nodes").mkdir()
    (fake / "nodes" / "__init__.py").write_text("")
    (fake / "graph" / "bad.py").write_text("def f():\n    from ..nodes import common\n    import rclpy.node\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", fake)
    assert violations("graph") == ["roughtrac_ros/graph/bad.py:2 imports roughtrac_ros.nodes.common",
                                   "roughtrac_ros/graph/bad.py:2 imports roughtrac_ros.nodes",
                                   "roughtrac_ros/graph/bad.py:3 imports rclpy.node"]


def test_a_new_upper_module_and_any_ros_package_are_caught_unlisted(tmp_path, monkeypatch):
    """Names no list here holds: a module added beside the layers, and ROS packages of any name."""
    fake = tmp_path / "roughtrac_ros"
    for layer in LOWER:
        (fake / layer).mkdir(parents=True)
        (fake / layer / "__init__.py").write_text("")
    (fake / "dashboard.py").write_text("")
    (fake / "graph" / "new.py").write_text("import math\nimport numpy\nfrom ..dashboard import serve\n"
                                          "from ..model import road\n")
    (fake / "model" / "road.py").write_text("import yaml\nfrom scipy import signal\n\n\ndef f():\n"
                                           "    import geometry_msgs.msg\n    from tf2_ros import Buffer\n"
                                           "    from ..graph import new\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", fake)
    assert violations("graph") == ["roughtrac_ros/graph/new.py:3 imports roughtrac_ros.dashboard.serve",
                                   "roughtrac_ros/graph/new.py:3 imports roughtrac_ros.dashboard"]
    assert violations("model") == ["roughtrac_ros/model/road.py:6 imports geometry_msgs.msg",
                                   "roughtrac_ros/model/road.py:7 imports tf2_ros.Buffer",
                                   "roughtrac_ros/model/road.py:7 imports tf2_ros",
                                   "roughtrac_ros/model/road.py:8 imports roughtrac_ros.graph.new",
                                   "roughtrac_ros/model/road.py:8 imports roughtrac_ros.graph"]


def test_importing_every_graph_and_model_module_loads_no_ros():
    """The same at run time: what the lower layers import, transitively, is roughtrac_ros's lower
    layers, the standard library, LIBRARIES and their private extension modules (``_name``)."""
    modules = [".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__")
               for layer in LOWER for p in sorted((PACKAGE / layer).rglob("*.py"))]
    code = ("import sys\nbefore = set(sys.modules)\n" + "".join(f"import {m}\n" for m in modules)
            + "print('\\n'.join(sorted(set(sys.modules) - before)))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert "roughtrac_ros.model.road" in loaded  # the list is what it says
    tops = {m.split(".")[0] for m in loaded if outside(m)}
    assert not {t for t in tops if not t.startswith("_") and t != "cython_runtime"}
    above = upper(PACKAGE)
    assert not [m for m in loaded if any(m == a or m.startswith(a + ".") for a in above)]
