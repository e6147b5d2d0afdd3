"""End-to-end runs of the reaching skill (slow: tens of seconds each)."""

from __future__ import annotations

import pytest

from ropeplan.control import MPPIConfig
from ropeplan.sim import UntangleScene, make_trial
from ropeplan.tasks.reach import ReachConfig, reach


@pytest.mark.slow
def test_mppi_brings_the_tip_to_the_port_when_the_cable_is_free():
    # Untangle with the cable routed in front of the rack (no loop through it): MPPI alone reaches the goal.
    trial = make_trial(UntangleScene(route_levels=(0,)), 0)
    result = reach(trial.world, config=ReachConfig(max_steps=150, mppi=MPPIConfig(samples=32, seed=0)))
    assert result.success, (result.reason, result.distance)
    assert result.distance < trial.scene.goal_radius
