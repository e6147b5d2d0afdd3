"""Shared fixtures: both linking kernels, and shapes the topology tests reuse."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

from ropeplan.topology.linking import _numba_kernel, use_kernel

settings.register_profile(
    "ropeplan", max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
settings.load_profile("ropeplan")

KERNELS = ["numpy"] + (["numba"] if _numba_kernel() is not None else [])


@pytest.fixture(params=KERNELS)
def kernel(request: pytest.FixtureRequest):
    """Run the test once with each available linking kernel."""
    with use_kernel(request.param):
        yield request.param
