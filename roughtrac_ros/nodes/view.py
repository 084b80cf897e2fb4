"""roughtrac_view: the graph's outputs, live, for people. Every frame topic under the node's
namespace (a vehicle's wheels' and tracks' too, found as they appear), ``/diagnostics`` among
them, becomes a JSON channel with named fields on a Foxglove WebSocket server (port
``view_port``), stamped with the frame's own stamp; and one page for the cab is served over HTTP
(``view_http_port``). Both bind to ``view_bind`` (localhost by default) and are read-only.
The logic is roughtrac_ros.graph.view; the servers are roughtrac_ros.live_view.
"""

from __future__ import annotations

if __name__ == "__main__":  # run with python -m: take SIGINT/SIGTERM before the heavy imports (shutdown.py)
    from roughtrac_ros.nodes.shutdown import install_stop_handlers

    install_stop_handlers()

import math
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.executors import ExternalShutdownException, ShutdownException
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from ..graph import frames, view
from ..graph.view import CabView, StateJson
from ..live_view import CabServer, FoxgloveChannels
from .common import DIAGNOSTICS_QOS, OK, NodeLogic, RateMeter, node_classes
from .executor import LeanExecutor
from .params import COMMON, VIEW

FLOAT_ARRAY = "std_msgs/msg/Float64MultiArray"
DISCOVERY_PERIOD = 1.0  # s between looks for new frame topics
RENDER_PERIOD = 0.1  # s between renders of the cab page's state: it polls at 2 Hz and must follow a state within 1 s


class ViewStage:
    """The cab page's state and the checks each estimator's /diagnostics gives (no ROS). Only the
    view's own thread touches it; the page's server reads ``page.data``, an immutable bytes object."""

    def __init__(self, values: dict[str, Any]) -> None:
        self.cab = CabView(stale_after=values["view_stale_after"])
        self.checks: dict[str, dict[str, str]] = {}  # namespace → the verdict's checks
        self.page = StateJson()

    def apply(self, values: dict[str, Any]) -> None:
        """Adopt new parameters (the servers' ports are read at start)."""
        self.cab.stale_after = values["view_stale_after"]


class ViewLogic(NodeLogic[ViewStage, dict[str, Any]]):
    """Serves the graph's outputs to Foxglove and to the cab page."""

    NAME = "roughtrac_view"
    PARAMETERS = VIEW | COMMON

    def build(self, values: dict[str, Any]) -> dict[str, Any]:
        return {"_config": dict(values)}

    def make_stage(self, config: dict[str, Any]) -> ViewStage:
        return ViewStage(config)

    def create_interfaces(self) -> None:
        self.messages_in = RateMeter()
        self.subscribed: set[str] = set()
        self.psd_sent: dict[str, float] = {}  # topic → when its last PSD went out [s, monotonic]
        self.psd_skipped = 0
        self.foxglove = FoxgloveChannels(self.p["view_bind"], self.p["view_port"])
        self.foxglove.open("/diagnostics", view.DIAGNOSTICS_SCHEMA)
        self.cab_server = CabServer(self.p["view_bind"], self.p["view_http_port"], self._page)
        self.get_logger().info(f"Foxglove on ws://{self.p['view_bind']}:{self.foxglove.port}, "
                               f"the cab page on http://{self.p['view_bind']}:{self.cab_server.port}/")
        self.subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, DIAGNOSTICS_QOS)
        self._discover()
        self.timer(DISCOVERY_PERIOD, self._discover, "topic discovery")
        # Wall time: a replay's paused clock must still turn the page stale.
        self.timer(RENDER_PERIOD, self._render, "cab page", clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _release(self) -> None:
        super()._release()
        for server in ("foxglove", "cab_server"):
            if getattr(self, server, None) is not None:
                getattr(self, server).close()
                setattr(self, server, None)

    def _page(self) -> bytes:
        """The newest state.json (the page server's thread; one attribute read, no lock)."""
        stage = self._stage
        return stage.page.data if stage is not None else b"{}"

    def _render(self) -> None:
        self.stage.page.render(self.stage.cab, time.monotonic())

    def _discover(self) -> None:
        """Subscribe to each frame topic under this namespace not yet taken."""
        namespace = self.get_namespace().rstrip("/")
        for name, types in self.get_topic_names_and_types():
            if name in self.subscribed or FLOAT_ARRAY not in types or not name.startswith(namespace + "/"):
                continue
            layout = view.layout_of(name)
            if layout is None:
                continue
            self.subscribed.add(name)
            if self.foxglove is not None:
                self.foxglove.open_frame(name)  # advertised now: a client's first message is the topic's next
            self.subscription(Float64MultiArray, name, self._taker(name, layout))

    def _taker(self, topic: str, layout: str) -> Callable[[Float64MultiArray], None]:
        def take(msg: Float64MultiArray) -> None:
            self._on_frame(topic, layout, msg)

        return take

    def _on_frame(self, topic: str, layout: str, msg: Float64MultiArray) -> None:
        self.messages_in.tick()
        if layout in view.PSD_LAYOUTS:
            now = time.monotonic()
            if now - self.psd_sent.get(topic, -math.inf) < 1.0 / self.p["view_psd_rate"]:
                self.psd_skipped += 1
                return  # the cab page shows no PSD; Foxglove gets view_psd_rate of them
            self.psd_sent[topic] = now
        frame = frames.decode(msg, view.PSD_ALIAS.get(layout, layout))
        relative = topic[len(self.get_namespace().rstrip("/")) + 1:]
        owner = relative.rsplit("/", 2)[0] if relative.count("/") >= 2 else ""
        stamp = int(frame.header.stamp_sec) * 1_000_000_000 + int(frame.header.stamp_nanosec)
        if self.foxglove is not None:
            self.foxglove.log_frame(topic, frame, stamp, self.stage.checks.get(owner))
        self.stage.cab.on_frame(relative, frame, time.monotonic())  # wall time: a replay's paused clock is still stale

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        statuses = []
        for s in msg.status:
            values = {kv.key: kv.value for kv in s.values}
            level = int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level)
            statuses.append((s.name, level, s.message, values))
            node = s.name.removeprefix("roughtrac: ")
            if node.endswith("/efficiency_estimator"):
                owner = node.removesuffix("/efficiency_estimator").strip("/")
                self.stage.checks[owner] = {k: v for k, v in values.items() if k.startswith("check_")}
                if owner in ("", *self.stage.cab.wheels):
                    self.stage.cab.on_reasons(s.message if level >= 2 else "")
        stamp = (int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))
        if self.foxglove is not None:
            self.foxglove.log("/diagnostics", view.DIAGNOSTICS_SCHEMA, view.diagnostics_message(stamp, statuses),
                              stamp[0] * 1_000_000_000 + stamp[1])

    def diagnostic_values(self) -> tuple[Any, str, dict[str, Any]]:
        values = {"topics": len(self.subscribed), "messages_in": self.messages_in.count, "message_rate_hz": self.messages_in.rate,
                  "psd_frames_not_sent": self.psd_skipped,
                  "foxglove_port": self.foxglove.port if self.foxglove is not None else 0,
                  "foxglove_subscriptions": self.foxglove.subscriptions.count if self.foxglove is not None else 0,
                  "cab_port": self.cab_server.port if self.cab_server is not None else 0}
        if self.cab_server is not None:
            page = self.cab_server.counts
            values |= {"cab_served": page.served, "cab_refused": self.cab_server.refused, "cab_dropped": page.dropped,
                       "cab_too_large": page.too_large}
        if self.foxglove is not None:
            gate = self.foxglove.gate.counts
            values |= {"foxglove_clients": gate.clients, "foxglove_refused": self.foxglove.gate.refused,
                       "foxglove_left": gate.left, "foxglove_too_slow": gate.too_slow,
                       "foxglove_too_large": gate.too_large, "foxglove_client_errors": self.foxglove.client_errors.count}
        return OK, f"serving {len(self.subscribed)} topic(s)", values


class ViewThread:
    """A view node on an executor and a thread of its own, beside a graph: the graph's executor
    never runs a view callback, so a viewer can slow the view, never the graph."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.executor = LeanExecutor()
        self.executor.add_node(node)
        self.thread = threading.Thread(target=self._spin, name="roughtrac-view", daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except (ExternalShutdownException, ShutdownException):
            pass  # the process is stopping

    def close(self, timeout: float = 2.0) -> None:
        """Stop spinning and destroy the node (before rclpy shuts down)."""
        self.executor.remove_node(self.node)
        self.executor.shutdown(timeout_sec=timeout)
        self.thread.join(timeout)
        self.node.destroy_node()


View, ManagedView, main = node_classes(ViewLogic)


if __name__ == "__main__":
    sys.exit(main())
