"""Each worker process of ``roughtrac batch``'s local cluster starts with this (a Dask preload)."""

from __future__ import annotations

import signal


def dask_setup(worker: object) -> None:
    """Ignore SIGINT: a terminal's Ctrl-C reaches the whole process group, workers included, and
    a worker then died in a KeyboardInterrupt traceback of its own; the batch stops its workers
    itself, closing the cluster (its SIGTERM is untouched)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
