"""roughtrac's executors against rclpy's contract: what stock rclpy executors do, ours do too."""

from __future__ import annotations

import threading
import time

import pytest

pytest.importorskip("rclpy")  # every test here runs nodes, so the module skips as one
from rcl_interfaces.srv import SetParameters
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Int32

from roughtrac_ros.nodes.executor import LeanExecutor, PoolExecutor

from ros_helpers import rclpy  # skips the module without rclpy


def pool(**kwargs):
    return PoolExecutor(num_threads=2, **kwargs)


class CountingLean(LeanExecutor):
    """A LeanExecutor that counts its rcl waits."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.waits = 0

    def _wait(self, *args):
        self.waits += 1
        return super()._wait(*args)


@pytest.fixture()
def ctx():
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


def spin_until(executor, condition, timeout=5.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end and not condition():
        executor.spin_once(timeout_sec=0.02)
    return condition()


def test_messages_and_timers_without_spurious_wake_ups(ctx):
    ex = CountingLean(context=ctx)
    node = rclpy.create_node("lean_sub", context=ctx)
    src = rclpy.create_node("lean_src", context=ctx)
    got: list[int] = []
    node.create_subscription(Int32, "numbers", lambda m: got.append(m.data), 10)
    pub = src.create_publisher(Int32, "numbers", 10)
    for n in (node, src):
        ex.add_node(n)
    assert spin_until(ex, lambda: pub.get_subscription_count() == 1)
    spin_until(ex, lambda: False, timeout=0.1)
    for i in range(30):
        pub.publish(Int32(data=i))
        assert spin_until(ex, lambda i=i: got[-1:] == [i])
        # Nothing is pending after a callback: one wait, and it times out. rclpy 7.1's executor
        # wakes itself from every callback, so its first wait here would return at once.
        before = ex.waits
        ex.spin_once(timeout_sec=0.005)
        assert ex.waits - before == 1
    assert got == list(range(30))
    ticks: list[float] = []
    node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
    spin_until(ex, lambda: len(ticks) >= 20)
    assert len(ticks) >= 20 and 0.005 < (ticks[-1] - ticks[0]) / (len(ticks) - 1) < 0.05
    ex.shutdown()
    node.destroy_node()
    src.destroy_node()


@pytest.mark.parametrize("executor", [LeanExecutor, pool])  # PoolExecutor: rclpy's wait, our pool
def test_entities_created_and_destroyed_while_spinning(ctx, executor):
    ex = executor(context=ctx)
    node = rclpy.create_node("lean_changes", context=ctx)
    ex.add_node(node)
    fired: list[str] = []

    def once() -> None:
        fired.append("once")
        node.destroy_timer(timer)  # from its own callback: the executor must stop waiting on it
        node.create_timer(0.01, lambda: fired.append("new"))  # and start waiting on this one

    timer = node.create_timer(0.01, once)
    assert spin_until(ex, lambda: fired.count("new") >= 3)
    assert fired.count("once") == 1
    guard_calls: list[int] = []
    guard = node.create_guard_condition(lambda: guard_calls.append(1))
    guard.trigger()
    assert spin_until(ex, lambda: guard_calls == [1])
    spin_until(ex, lambda: False, timeout=0.1)
    assert guard_calls == [1]  # once per trigger
    ex.remove_node(node)
    spin_until(ex, lambda: False, timeout=0.05)  # a callback already handed to a pool may still finish
    count = fired.count("new")
    spin_until(ex, lambda: False, timeout=0.1)
    assert fired.count("new") == count  # a removed node's timers are no longer run
    ex.shutdown()
    node.destroy_node()


@pytest.mark.parametrize("executor", [LeanExecutor, pool, SingleThreadedExecutor])
def test_parameter_services_and_coroutine_callbacks(ctx, executor):
    """A service call from inside an async callback: the request, its response and the callback's
    resumption all go through the executor (the stock path serves the task in progress)."""
    ex = executor(context=ctx)
    server = rclpy.create_node("lean_server", context=ctx, parameter_overrides=[Parameter("gain", value=1.0)])
    server.declare_parameter("gain", 1.0)
    caller = rclpy.create_node("lean_caller", context=ctx)
    # its own group: the timer's task holds the node's default (mutually exclusive) group while it awaits
    client = caller.create_client(SetParameters, "/lean_server/set_parameters", callback_group=ReentrantCallbackGroup())
    for n in (server, caller):
        ex.add_node(n)
    results: list[bool] = []
    sent = []

    async def set_gain() -> None:
        sent.append(1)
        request = SetParameters.Request(parameters=[Parameter("gain", value=2.5).to_parameter_msg()])
        response = await client.call_async(request)
        results.append(response.results[0].successful)

    assert spin_until(ex, client.service_is_ready)
    timer = caller.create_timer(0.05, set_gain)
    assert spin_until(ex, lambda: len(results) >= 2)
    timer.cancel()  # and every 2.5 sent answered: a late one landed after the 3.0 below on a loaded machine
    assert spin_until(ex, lambda: len(results) == len(sent))
    assert all(results) and server.get_parameter("gain").value == 2.5
    future = client.call_async(SetParameters.Request(parameters=[Parameter("gain", value=3.0).to_parameter_msg()]))
    ex.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.done() and server.get_parameter("gain").value == 3.0
    ex.shutdown()
    server.destroy_node()
    caller.destroy_node()


def test_spin_ends_on_shutdown_of_the_executor_or_the_context(ctx):
    ex = LeanExecutor(context=ctx)
    node = rclpy.create_node("lean_stop", context=ctx)
    ex.add_node(node)
    threading.Timer(0.2, ex.shutdown).start()
    ex.spin()  # returns: executor shut down from another thread
    ex2 = LeanExecutor(context=ctx)
    ex2.add_node(node)
    threading.Timer(0.2, ctx.try_shutdown).start()
    with pytest.raises(ExternalShutdownException):
        while True:
            ex2.spin_once()
    node.destroy_node()
