"""A MultiThreadedExecutor that does not starve its own thread pool.

rclpy 7.1.x (the Jazzy wheels on PyPI) re-yields a callback that has been handed to the pool
but has not started yet; the spin thread then loops re-submitting it instead of waiting, holding
the GIL, and a composed graph drops to a few frames per second (ros2/rclpy#1452, fixed upstream
in ros2/rclpy#1547, not yet in these wheels). Here a handler already in the pool is not
submitted again; the spin thread waits for it to begin instead.
"""

from __future__ import annotations

import threading
from concurrent.futures import Future
from typing import Any, Callable

from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    MultiThreadedExecutor,
    ShutdownException,
    TimeoutException,
)

START_WAIT = 0.002  # s the spin thread yields to a queued handler before looking again


class PoolExecutor(MultiThreadedExecutor):
    """MultiThreadedExecutor with each ready handler submitted to the pool once."""

    def __init__(self, num_threads: int | None = None, **kwargs: Any) -> None:
        super().__init__(num_threads=num_threads, **kwargs)
        self._queued: dict[Any, threading.Event] = {}
        self._queued_lock = threading.Lock()
        self._running: list[Future] = []

    def _spin_once_impl(self, timeout_sec: Any = None, wait_condition: Callable[[], bool] = lambda: False) -> None:
        try:
            handler, _, _ = self.wait_for_ready_callbacks(timeout_sec, None, wait_condition)
        except (ExternalShutdownException, ShutdownException, TimeoutException, ConditionReachedException):
            return
        with self._queued_lock:
            started = self._queued.get(handler)
            if started is None:
                started = self._queued[handler] = threading.Event()
                self._running.append(self._executor.submit(self._run, handler, started))
                started = None
        if started is not None:
            started.wait(START_WAIT)  # already in the pool: let a worker pick it up
        self._reap()

    def _run(self, handler: Any, started: threading.Event) -> None:
        started.set()
        try:
            handler()
        finally:
            with self._queued_lock:
                self._queued.pop(handler, None)
        # rclpy's task keeps a callback's exception; fetch it so it surfaces here (re-raised in the
        # spinning thread by _reap, as rclpy's own executor does) — unless the context is going down,
        # when a callback that meets a destroyed publisher is the shutdown, not a fault.
        exc = handler.exception() if hasattr(handler, "exception") else None
        if exc is not None and self.context.ok():
            raise exc

    def _reap(self) -> None:
        done = [f for f in self._running if f.done()]
        for future in done:
            self._running.remove(future)
            future.result()  # a callback's exception surfaces in the spinning thread, as in rclpy
