"""SIGINT and SIGTERM as a request to stop, served in the spinning thread.

rclpy's own handlers shut the context down from a thread of their own; the spinning thread then
destroys its nodes while that shutdown is still running, which crashed (SIGSEGV in
destroy_service, destroy_subscription) or hung in destroy_node about once in a hundred stops
(stress rounds in the closing note). We install ours instead: a signal only sets a flag, the
spin loop sees it within one wait, and the nodes are destroyed before the context is shut down,
in one thread. No ROS import at module level: the console scripts install the handlers before
they import rclpy, so a signal during start-up is a clean stop too.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from typing import Any

STOP = threading.Event()
WAIT = 0.1  # s: the longest a stop request waits for the executor to look at it
TEARDOWN = 10.0  # s a teardown may take before the process leaves without it


def _request_stop(signum: int, frame: Any) -> None:
    STOP.set()


def install_stop_handlers() -> None:
    """SIGINT and SIGTERM set STOP (the main thread only; idempotent)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _request_stop)
        signal.signal(signal.SIGTERM, _request_stop)


def stop_requested() -> bool:
    """True once SIGINT or SIGTERM arrived."""
    return STOP.is_set()


def spin_until_stopped(executor: Any, duration: float | None = None) -> None:
    """Spin ``executor`` until a stop is requested, the context shuts down or ``duration`` [s] passes."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    end = None if duration is None else time.monotonic() + duration
    try:
        while not STOP.is_set() and executor.context.ok() and (end is None or time.monotonic() < end):
            executor.spin_once(timeout_sec=WAIT)
    except ExternalShutdownException:
        pass
    except Exception:
        if rclpy.ok() and not STOP.is_set():
            raise


def teardown_watchdog(seconds: float = TEARDOWN) -> threading.Timer:
    """Start a clock on the teardown: if destroying the nodes and the context hangs (in stress runs
    of start and stop, once in about 1 400 processes: inside rcl's node destruction, the
    middleware's threads and ours waiting on each other), leave with status 0 all the same.
    Everything the process produced is out by then; the operating system frees the rest. Cancel it
    when the teardown returns."""

    def leave() -> None:
        print(f"roughtrac: warning: the middleware's teardown did not finish within {seconds:g} s: exiting without it",
              file=sys.stderr, flush=True)
        os._exit(0)

    timer = threading.Timer(seconds, leave)
    timer.daemon = True
    timer.start()
    return timer
