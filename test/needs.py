"""What a test needs beyond the core install (numpy, scipy, matplotlib, PyYAML), said per test.

A module-level ``pytest.importorskip`` in the middle of a file skips every test of the file, the
ROS-free ones above it too (issue 26, item 20). A test that needs ROS 2, rosbags or an extra is
marked ``@needs("rosbags")`` instead, so the rest of its file still runs where that is missing.
Only a file whose every test needs a module skips as one, with ``importorskip`` at its top.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

import pytest


def missing(*modules: str) -> list[str]:
    """Those of ``modules`` (dotted names) that are not installed."""
    out = []
    for name in modules:
        try:
            found = importlib.util.find_spec(name) is not None
        except ModuleNotFoundError:  # a dotted name whose parent package is missing
            found = False
        if not found:
            out.append(name)
    return out


def needs(*modules: str) -> pytest.MarkDecorator:
    """Skip the marked test (or class, or the file as ``pytestmark``) unless all ``modules`` are installed."""
    gone = missing(*modules)
    return pytest.mark.skipif(bool(gone), reason=f"needs {', '.join(gone)}, not installed")


def optional(module: str, *needing: str) -> ModuleType | None:
    """``module`` imported, or None when it or one of ``needing`` is not installed (its users are marked with needs)."""
    return None if missing(module, *needing) else importlib.import_module(module)
