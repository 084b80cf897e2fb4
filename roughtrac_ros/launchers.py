"""Console scripts of the nodes: each checks for ROS 2 first, so that without the ROS extra a user
reads what to install (one line, exit 2) instead of a ModuleNotFoundError traceback."""

from __future__ import annotations

import importlib
import sys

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


def profile_publisher() -> int:
    """``profile_publisher``."""
    return _launch("profile_publisher")


def enveloping_filter() -> int:
    """``enveloping_filter``."""
    return _launch("enveloping_filter")


def tyre_response() -> int:
    """``tyre_response``."""
    return _launch("tyre_response")


def efficiency_estimator() -> int:
    """``efficiency_estimator``."""
    return _launch("efficiency_estimator")


def vehicle_efficiency() -> int:
    """``vehicle_efficiency``."""
    return _launch("vehicle_efficiency")


def preview_estimator() -> int:
    """``preview_estimator``."""
    return _launch("preview_estimator")
