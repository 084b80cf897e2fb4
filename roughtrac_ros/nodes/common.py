"""What every roughtrac node shares: declared and validated parameters, QoS, bad-frame
accounting, stale inputs, /diagnostics, and a clean main()."""

from __future__ import annotations

import collections
import time
from typing import Any, Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..frames import FrameError, layout
from ..model.errors import RoughtracError
from .executor import LeanExecutor
from .params import Spec, descriptor

# Frames: reliable so that no window is lost between stages; depth 10 absorbs a burst of a
# second at 10 Hz without holding stale frames for long; volatile (late joiners want new data).
FRAME_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
# Sensor inputs: best effort and volatile like the sensor-data profile, but deeper than its 5:
# the measured efficiency needs every drawbar and wheel reading, and a busy executor (a window's
# PSD, an advice update) must not make the middleware drop them. Deepest for a 1 kHz ranger.
SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
RANGE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
DIAGNOSTICS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
WARN_EVERY = 5.0  # s between repeated warnings of the same kind
# rclpy gives every publisher and subscription two QoS event handlers, and its executors walk
# every handler on every wake-up: for a four-stage graph that was ~40 % of the CPU per frame.
# We go without them: a peer with incompatible QoS is still warned on its own side, and our
# sensor subscriptions are best effort, which every publisher matches.
NO_PUB_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)
NO_SUB_EVENTS = SubscriptionEventCallbacks(use_default_callbacks=False)

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def stamp_of(msg: Any) -> float:
    """Header stamp [s] of a message (0 if unstamped)."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def topic(name: str) -> str:
    """The relative topic of a frame layout, from msg_defs."""
    return layout(name).topic


class RateMeter:
    """Message rate [Hz] over the last ``span`` arrivals (steady clock)."""

    def __init__(self, span: int = 20) -> None:
        self._times: collections.deque[float] = collections.deque(maxlen=span)
        self.count = 0

    def tick(self) -> None:
        """Record one arrival."""
        self._times.append(time.monotonic())
        self.count += 1

    @property
    def rate(self) -> float:
        """Recent rate [Hz], 0 if fewer than two arrivals or none for 5 s."""
        if len(self._times) < 2 or time.monotonic() - self._times[-1] > 5.0:
            return 0.0
        return (len(self._times) - 1) / max(self._times[-1] - self._times[0], 1e-9)


class RoughtracNode(Node):
    """A node whose parameters come from a spec table and are validated before every set."""

    PARAMETERS: dict[str, Spec] = {}

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.p: dict[str, Any] = {}
        for pname, spec in self.PARAMETERS.items():
            value = self.declare_parameter(pname, spec.default, descriptor(spec, pname)).value
            self.p[pname] = value
        problem, built = self.validate(dict(self.p))
        if problem:
            raise RoughtracError(f"{self.get_name()}: invalid parameters: {problem}")
        self._adopt(dict(self.p), built)
        self.add_on_set_parameters_callback(self._on_set)
        self.rejected: collections.Counter[str] = collections.Counter()
        self.last_rejection = ""
        self._diagnostics = self.publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        # Diagnostics report on the process, so they tick on a steady clock: on use_sim_time a replay
        # loop moves ROS time backwards and a ROS-time timer would stall until it caught up.
        self._diag_timer = self.create_timer(self.p["diagnostics_period"], self.publish_diagnostics,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ---------------------------------------------------------------- parameters
    def validate(self, values: dict[str, Any]) -> tuple[str, dict[str, Any]]:
        """('', objects built from ``values``) or (why they are unusable, {})."""
        for pname, spec in self.PARAMETERS.items():
            if spec.choices is not None and values[pname] not in spec.choices:
                return f"{pname} = {values[pname]!r} is not one of {', '.join(repr(c) for c in spec.choices)}", {}
        try:
            return "", self.build(values)
        except (RoughtracError, OSError) as exc:
            return str(exc), {}

    def build(self, values: dict[str, Any]) -> dict[str, Any]:
        """Construct, without side effects, the model objects ``values`` describe (as attributes to set)."""
        return {}

    stage: Any = None

    def make_stage(self, config: Any) -> Any:
        """The node's stage (roughtrac_ros.stages) for a built config; None for a node without one."""
        return None

    def configured(self) -> None:
        """After new parameters: create the stage the first time, then hand it each new config."""
        if self.stage is None:
            self.stage = self.make_stage(self._config)
        else:
            self.stage.apply(self._config)

    def _adopt(self, values: dict[str, Any], built: dict[str, Any]) -> None:
        self.p = values
        for name, obj in built.items():
            setattr(self, name, obj)
        self.configured()

    def _on_set(self, params: list) -> SetParametersResult:
        candidate = dict(self.p)
        for param in params:
            if param.name in candidate:
                candidate[param.name] = param.value
        reason, built = self.validate(candidate)
        if reason:
            self.get_logger().warn(f"parameter change refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        self._adopt(candidate, built)
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------------- helpers
    def publisher(self, msg_type: Any, name: str, qos: QoSProfile = FRAME_QOS) -> Any:
        """A publisher without rclpy's per-entity QoS event handlers (see NO_PUB_EVENTS)."""
        return self.create_publisher(msg_type, name, qos, event_callbacks=NO_PUB_EVENTS)

    def subscription(self, msg_type: Any, name: str, callback: Callable[[Any], None], qos: QoSProfile = FRAME_QOS) -> Any:
        """A guarded subscription (bad messages are counted, not fatal) without event handlers."""
        what = name.rsplit("/", 1)[-1]  # counted as e.g. "profile_psd", "odom"
        return self.create_subscription(msg_type, name, self.guarded(what, callback), qos, event_callbacks=NO_SUB_EVENTS)

    def now(self) -> float:
        """Node clock [s] (ROS time: follows /clock with use_sim_time)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def reject(self, what: str, exc: Exception) -> None:
        """Count a dropped input and warn (rate-limited); the node carries on."""
        self.rejected[what] += 1
        self.last_rejection = f"{what}: {exc}"
        self.get_logger().warn(f"dropped {what} (#{self.rejected[what]}): {exc}", throttle_duration_sec=WARN_EVERY)

    def guarded(self, what: str, callback: Callable[[Any], None]) -> Callable[[Any], None]:
        """Wrap a subscription callback so a bad message is rejected, never fatal."""

        def run(msg: Any) -> None:
            try:
                callback(msg)
            except (FrameError, RoughtracError, ValueError, TypeError) as exc:
                self.reject(what, exc)

        return run

    # ---------------------------------------------------------------- diagnostics
    def diagnostic_values(self) -> tuple[int, str, dict[str, Any]]:
        """(level, message, key/values) for /diagnostics; subclasses extend."""
        return OK, "running", {}

    def publish_diagnostics(self) -> None:
        """One DiagnosticStatus named after the fully qualified node name."""
        level, message, values = self.diagnostic_values()
        total = sum(self.rejected.values())
        values = values | {"rejected_messages": total} | {f"rejected_{k}": v for k, v in self.rejected.items()}
        if self.last_rejection:
            values["last_rejection"] = self.last_rejection
        status = DiagnosticStatus(level=level, name=f"roughtrac: {self.get_fully_qualified_name()}", message=message,
                                  hardware_id=self.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=_fmt(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(msg)


def worst(*levels: int | bytes) -> bytes:
    """The most severe of DiagnosticStatus levels (bytes in rclpy)."""
    as_int = [lv[0] if isinstance(lv, (bytes, bytearray)) else int(lv) for lv in levels]
    return bytes([max(as_int)])


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def spin_main(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Run one node until SIGINT/SIGTERM; exit status 0 on a clean stop, 2 on bad parameters."""
    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        rclpy.spin(node, executor=LeanExecutor())
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RoughtracError as exc:
        print(f"roughtrac: error: {exc}", flush=True)
        return 2
    except Exception:
        if rclpy.ok():
            raise
        # A signal shut the context down while a callback was publishing: that is the shutdown.
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
