"""Shared fixtures: the env id (importing qcsac registers it) and a hypothesis profile
sized for a 2-core CI machine."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
from hypothesis import HealthCheck, settings

import qcsac
from qcsac.demos import DemoDataset

ENV_ID = qcsac.ENV_ID

settings.register_profile(
    "ci",
    max_examples=int(os.environ.get("QCSAC_HYPOTHESIS_EXAMPLES", "60")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("ci")


def assert_same_dataset(a: DemoDataset, b: DemoDataset) -> None:
    """Every field equal, arrays bit for bit and of the same dtype (a lossless round trip)."""
    for f in dataclasses.fields(DemoDataset):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype, f.name
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name
