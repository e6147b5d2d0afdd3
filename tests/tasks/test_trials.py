"""Whole trials of Algorithm 1 (slow: tens of seconds each; the cheapest solved trials of each scene)."""

from __future__ import annotations

import pytest

from ropeplan.planning import seed_ompl
from ropeplan.sim import make_trial
from ropeplan.tasks.point_reaching import METHODS, point_reaching
from ropeplan.tasks.threading import THREADING_METHODS, threading


@pytest.mark.slow
def test_untangle_trial_3_succeeds_with_the_signature_method():
    seed_ompl(3)
    trial = make_trial("untangle", 3)
    record = point_reaching(trial.world, method=METHODS["signature"], seed=3)
    assert record.success, record.reason
    assert record.distances[-1] < trial.scene.goal_radius


@pytest.mark.slow
def test_pulling_trial_0_succeeds_with_the_signature_method():
    # the head starts out of reach: grasp as far down as possible, pull, regrasp nearer the head (the paper's story)
    seed_ompl(0)
    trial = make_trial("pulling", 0)
    record = point_reaching(trial.world, method=METHODS["signature"], seed=0)
    assert record.success, record.reason
    assert len(record.grasps) >= 3
    assert record.grasps[-1]["right"] is not None or record.grasps[-1]["left"] is not None


@pytest.mark.slow
def test_threading_trial_0_succeeds_with_the_signature_method():
    # about two minutes: three fixtures threaded by hand-overs, each accepted only with its subgoal's signature
    trial = make_trial("threading", 0)
    record = threading(trial.world, method=THREADING_METHODS["signature"], seed=0)
    assert record.success, record.reason
    assert [m["fixture"] for m in record.milestones] == ["loop1", "loop2", "loop3"]
    assert record.signatures[-1] == [[1, 1, 1]]
    assert trial.world.signature() == trial.scene.subgoals()[-1]
    assert record.distances[-1] < trial.scene.goal_radius
