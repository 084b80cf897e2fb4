"""Launch-free ROS test helpers: a private rclpy context, spinning until a condition, probes."""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: F401 (re-exported for tests)
from rclpy.node import Node
from rclpy.parameter import Parameter

from roughtrac_ros.nodes.executor import LeanExecutor


class Graph:
    """Nodes on one executor in a private context: the one our nodes spin on alone, or another."""

    def __init__(self, executor: type = LeanExecutor) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = executor(context=self.context)
        self.nodes: list[Node] = []

    def add(self, factory: Callable[..., Node], **overrides: Any) -> Node:
        """Create a node with parameter overrides in this context and spin it here."""
        params = [Parameter(k, value=v) for k, v in overrides.items()]
        node = factory(context=self.context, parameter_overrides=params)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, condition: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``condition()`` holds; False on timeout."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return condition()

    def spin_for(self, seconds: float) -> None:
        """Spin for a while."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def drain(self, callbacks: int) -> None:
        """Run up to ``callbacks`` ready callbacks (spin_once runs one at a time)."""
        for _ in range(callbacks):
            self.executor.spin_once(timeout_sec=0.0)

    def close(self) -> None:
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


class Probe(Node):
    """Subscribes to topics and keeps what arrives; publishes what a test injects."""

    def __init__(self, context: Any, namespace: str = "") -> None:
        super().__init__("probe", context=context, namespace=namespace)
        self.received: dict[str, list[Any]] = defaultdict(list)
        self._pubs: dict[str, Any] = {}

    def listen(self, msg_type: Any, topic: str, qos: Any = 10) -> None:
        self.create_subscription(msg_type, topic, lambda m, t=topic: self.received[t].append(m), qos)

    def publisher(self, msg_type: Any, topic: str, qos: Any = 10) -> Any:
        if topic not in self._pubs:
            self._pubs[topic] = self.create_publisher(msg_type, topic, qos)
        return self._pubs[topic]


def stamped(msg: Any, when: float) -> Any:
    """``msg`` with its header stamped ``when`` [s], to the nearest nanosecond."""
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(when), int(round((when % 1) * 1e9))
    return msg


def ranger_and_imu_events(seconds: int, range_hz: int = 250, imu_hz: int = 200) -> list[tuple[float, str]]:
    """The times [s] of a ranger's ("range") and an IMU's ("imu") readings over ``seconds``, in time order."""
    return sorted([(k / range_hz, "range") for k in range(range_hz * seconds)] + [(k / imu_hz, "imu") for k in range(imu_hz * seconds)])
