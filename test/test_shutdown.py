"""Promised stops, tested as processes (issue 16, item 25): the teardown watchdog's two clocks,
and a signal that arrives while a node is still starting."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from needs import needs

WATCHED = """
import ctypes, sys, time
from roughtrac_ros.nodes.shutdown import teardown_watchdog
watchdog = teardown_watchdog({seconds})
print("tearing down", flush=True)
{hang}
print("teardown returned", flush=True)
"""


def _run(hang: str, seconds: float = 0.5) -> tuple[subprocess.CompletedProcess[str], float]:
    start = time.monotonic()
    run = subprocess.run([sys.executable, "-c", WATCHED.format(seconds=seconds, hang=hang)], capture_output=True, text=True,
                         timeout=60)
    return run, time.monotonic() - start


def test_a_teardown_that_hangs_ends_with_status_0_when_its_time_is_up():
    run, took = _run("time.sleep(30)")  # releases the GIL, as most of the middleware's waits do
    assert run.returncode == 0 and "teardown returned" not in run.stdout
    assert "did not finish within 0.5 s: exiting without it" in run.stderr
    assert took < 10.0


def test_a_teardown_that_hangs_holding_the_gil_ends_from_faulthandlers_thread():
    """rcl's node destruction once hung inside a C call that held Python's lock, which stops the
    timer's thread too: faulthandler's own thread ends it HUNG seconds later, with status 1 and
    the stack of where it hung."""
    run, took = _run("ctypes.PyDLL(None).sleep(30)")  # a C call made without releasing the GIL
    assert run.returncode == 1 and "teardown returned" not in run.stdout
    assert "Timeout" in run.stderr and "<string>" in run.stderr  # faulthandler's dump names the line
    assert took < 20.0


def test_a_teardown_that_returns_cancels_the_watchdog():
    run, _ = _run("time.sleep(0.1); watchdog.cancel(); time.sleep(1.0)")
    assert run.returncode == 0 and "teardown returned" in run.stdout and run.stderr == ""


def _catches(pid: int, sig: int) -> bool:
    """Whether process ``pid`` has a handler for ``sig`` installed (Linux: SigCgt in /proc)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), 16)
    return bool(caught >> (sig - 1) & 1)


@needs("rclpy")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("delay", [0.0, 0.3])
def test_a_signal_during_start_up_is_a_clean_stop(sig, delay):
    """Once the handlers are in (the first lines the module runs, before rclpy imports): a signal
    while rclpy imports (at once) or while the node is being built (0.3 s on) is exit 0, no
    traceback. (Before the interpreter runs any line, the signal's default action is all there is.)"""
    proc = subprocess.Popen([sys.executable, "-m", "roughtrac_ros.nodes.tyre_response"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    # SIGTERM's bit: Python sets its own SIGINT handler before `site` runs; only our code (which
    # installs both at once) catches SIGTERM.
    deadline = time.monotonic() + 20.0
    while not _catches(proc.pid, signal.SIGTERM) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.002)
    assert _catches(proc.pid, signal.SIGTERM), "the node never installed its handlers"
    time.sleep(delay)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
