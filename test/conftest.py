"""Shared test set-up: hypothesis profile and DDS isolation for every test process."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

settings.register_profile("roughtrac", deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("roughtrac")

# Never the default domain: each test process takes a free domain id (see test/dds.py) and
# discovery stays on this host, so parallel runs and other DDS users never cross-talk.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
