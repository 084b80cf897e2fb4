"""Shared test set-up: hypothesis profile, and DDS isolation for every test process."""

from __future__ import annotations

import contextlib
import os

from hypothesis import HealthCheck, settings

settings.register_profile("roughtrac", deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("roughtrac")

# Never the default domain: this test process reserves a free domain id for its whole life
# (domain_coordinator holds a port per id, so parallel runs never share one), and discovery
# stays on this host. Subprocesses started by the tests inherit both.
_DOMAIN = contextlib.ExitStack()
try:
    from domain_coordinator import domain_id

    os.environ["ROS_DOMAIN_ID"] = str(_DOMAIN.enter_context(domain_id()))
except ImportError:  # no ROS wheels: the ROS tests skip themselves
    pass
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
