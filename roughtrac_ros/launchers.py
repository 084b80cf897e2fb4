"""Console scripts of the nodes: each checks for ROS 2 first, so that without the ROS extra a user
reads what to install (one line, exit 2) instead of a ModuleNotFoundError traceback."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable

NODES = ("profile_publisher", "enveloping_filter", "tyre_response", "efficiency_estimator", "vehicle_efficiency",
         "preview_estimator")


def _launch(node: str) -> int:
    from .nodes.shutdown import install_stop_handlers

    install_stop_handlers()  # first: a SIGTERM while rclpy imports is a clean stop, not a kill
    from .cli.ros import require_ros
    from .model.errors import RoughtracError

    try:
        require_ros(node)
    except RoughtracError as exc:
        print(f"roughtrac: error: {exc}", file=sys.stderr)
        return 2
    return int(importlib.import_module(f"roughtrac_ros.nodes.{node}").main() or 0)


def _script(node: str) -> Callable[[], int]:
    """The console script ``node`` (setup.py names it ``launchers:<node>``)."""

    def script() -> int:
        return _launch(node)

    script.__name__ = script.__qualname__ = node
    script.__doc__ = f"``{node}``."
    return script


profile_publisher = _script("profile_publisher")
enveloping_filter = _script("enveloping_filter")
tyre_response = _script("tyre_response")
efficiency_estimator = _script("efficiency_estimator")
vehicle_efficiency = _script("vehicle_efficiency")
preview_estimator = _script("preview_estimator")
