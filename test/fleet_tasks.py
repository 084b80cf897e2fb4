"""A batch task for the Dask tests, importable by `dask worker` processes (the tests put this
folder on their PYTHONPATH): it kills its own worker process once, in the middle of a bag."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from roughtrac_ros.fleet.batch import process_bag

VICTIM = "sine_310kPa_3mps"


def dies_once(bag: str, out: str, *args: Any, **kwargs: Any) -> dict[str, Any]:
    """process_bag, except that the first attempt at VICTIM ends its worker process outright."""
    marker = Path(os.environ["ROUGHTRAC_TEST_KILL_MARKER"])
    if Path(bag).name == VICTIM and not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(1)  # no clean-up, no reply: as a worker host that loses power
    return process_bag(bag, out, *args, **kwargs)
