"""Shared fixtures: the env id (importing qcsac registers it) and a hypothesis profile
sized for a 2-core CI machine."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

import qcsac

ENV_ID = qcsac.ENV_ID

settings.register_profile(
    "ci",
    max_examples=int(os.environ.get("QCSAC_HYPOTHESIS_EXAMPLES", "60")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("ci")
