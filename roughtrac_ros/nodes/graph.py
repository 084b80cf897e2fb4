"""``roughtrac run``: the four nodes in one process on a multi-threaded executor, and a console
monitor printing the live η_n."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

import rclpy
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from .. import frames
from ..model.errors import RoughtracError
from ..pipeline import iso_letter
from .common import FRAME_QOS, init_context, topic
from .shutdown import spin_until_stopped, teardown_watchdog
from .efficiency_estimator import EfficiencyEstimator, ManagedEfficiencyEstimator
from .enveloping_filter import EnvelopingFilter, ManagedEnvelopingFilter
from .executor import PoolExecutor
from .profile_publisher import ManagedProfilePublisher, ProfilePublisher
from .tyre_response import ManagedTyreResponse, TyreResponse

NODES = (ProfilePublisher, EnvelopingFilter, TyreResponse, EfficiencyEstimator)
MANAGED = (ManagedProfilePublisher, ManagedEnvelopingFilter, ManagedTyreResponse, ManagedEfficiencyEstimator)


class TractionMonitor(Node):
    """Prints traction/state as one line per ``period`` seconds."""

    def __init__(self, out: TextIO, period: float) -> None:
        super().__init__("traction_monitor")
        self.out, self.period, self._last = out, period, -1e9
        self.received = 0
        self.create_subscription(Float64MultiArray, topic("traction_state"), self._on_state, FRAME_QOS)

    def _on_state(self, msg: Float64MultiArray) -> None:
        try:
            state = frames.decode(msg, "traction_state")
        except frames.FrameError as exc:
            self.get_logger().warn(f"unreadable traction/state: {exc}", throttle_duration_sec=5.0)
            return
        self.received += 1
        now = time.monotonic()
        if now - self._last < self.period:
            return
        self._last = now
        v, h = state.field, state.header
        print(
            f"[{self.get_namespace().rstrip('/') or '/'}] seq {int(h['sequence']):5d}  class {iso_letter(v('iso_class'))}  "
            f"V {v('speed'):5.2f} m/s  slip {v('slip'):.3f}  p {v('inflation_pressure') / 1e3:6.1f} kPa  "
            f"E[DBP] {v('dbp_mean'):7.1f} N  σ {v('dbp_std'):6.2f} N  η {v('eta'):.4f}  η_n {v('eta_n'):.4f}",
            file=self.out, flush=True,
        )


def run_graph(ros_args: list[str], duration: float | None = None, monitor: bool = True, period: float = 1.0,
              managed: bool = False) -> int:
    """Spin the composed graph until SIGINT/SIGTERM or ``duration`` seconds; 0 on a clean stop.
    ``managed``: the lifecycle nodes, left unconfigured for the vehicle's lifecycle manager."""
    init_context(["roughtrac"] + ros_args)
    executor = PoolExecutor(num_threads=2)  # one per core: more threads only contend for the GIL
    nodes: list[Node] = []
    try:
        nodes = [cls() for cls in (MANAGED if managed else NODES)]
        if monitor:
            nodes.append(TractionMonitor(sys.stdout, period))
        for node in nodes:
            executor.add_node(node)
        spin_until_stopped(executor, duration)
    except RoughtracError as exc:
        print(f"roughtrac: error: {exc}", file=sys.stderr, flush=True)
        return 2
    finally:
        watchdog = teardown_watchdog()
        # Detach the nodes before the executor stops, so no pending callback meets a destroyed node.
        for node in nodes:
            executor.remove_node(node)
        _drain(executor, 2.0)
        executor.shutdown(timeout_sec=2.0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        watchdog.cancel()
    return 0


def _drain(executor: MultiThreadedExecutor, timeout: float) -> None:
    """Let handlers already handed to the thread pool finish before shutdown() destroys the guard
    condition they trigger (rclpy 7.1: shutdown() does not wait, and a late handler raises
    "cannot use Destroyable"). Uses the executor's private pool and work tracker when present."""
    tracker = getattr(executor, "_work_tracker", None)
    if tracker is not None:
        tracker.wait(timeout)
    pool = getattr(executor, "_executor", None)
    if pool is not None:
        pool.shutdown(wait=True)


def cmd_run(args: Any) -> int:
    """``roughtrac run`` (arguments parsed by the CLI)."""
    return run_graph(args.ros_args, duration=args.duration, monitor=not args.quiet, period=args.print_period,
                     managed=args.managed)
