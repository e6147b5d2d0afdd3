"""Typed failures: a kind to branch on, and the message the records keep, counted by its head."""

from __future__ import annotations

from ropeplan.planning.failures import Failure, FailureKind
from ropeplan.planning.grasp_cost import CandidateResult, CandidateStatus, GraspTerm
from ropeplan.planning.plan_grasp import GraspPlan
from ropeplan.planning.strategies import GraspCandidate, Strategy
from ropeplan.tasks.record import regrasp_summary


def _result(failure: Failure | None, reason: str = "ok") -> CandidateResult:
    candidate = GraspCandidate({"left": Strategy.GRASP}, {"left": 0.5})
    return CandidateResult(
        candidate, failure is None, str(failure) if failure else reason, None, None, 1.0, failure=failure
    )


def test_a_failure_reads_as_the_message_records_have_always_kept():
    stalled = Failure(FailureKind.TRACKING_STALLED, "tracking stalled at waypoint 4 of 12", " (3.2 deg off)")
    assert str(stalled) == "tracking stalled at waypoint 4 of 12 (3.2 deg off)"
    arm = Failure(FailureKind.IK_FAILED, "IK failed", ": closest 0.090 m")
    whole = Failure(FailureKind.NO_MOTION_PLAN, "no motion plan to any of 2 whole-body IK solutions", " (a; b)")
    both = arm.then(whole)  # the arm's attempt names the kind, the whole-body one follows
    assert both.kind is FailureKind.IK_FAILED and both.head == "IK failed"
    assert str(both) == "IK failed: closest 0.090 m; no motion plan to any of 2 whole-body IK solutions (a; b)"
    assert str(Failure.unstable("qacc 1e12 at body 3")) == "unstable: qacc 1e12 at body 3"


def test_a_plans_outcomes_are_counted_by_kind_head_as_in_the_records():
    plan = GraspPlan(
        best=None,
        results=(
            _result(Failure(FailureKind.IK_FAILED, "IK failed", ": closest 0.2 m")),
            _result(Failure(FailureKind.IK_FAILED, "IK failed", ": closest 0.1 m")),
            _result(Failure(FailureKind.TRACKING_STALLED, "tracking stalled at waypoint 4 of 12", " (3.0 deg off)")),
            _result(None),
            _result(None, "unchanged"),
        ),
    )
    summary = regrasp_summary(7, plan)
    assert summary["outcomes"] == {"IK failed": 2, "tracking stalled at waypoint 4 of 12": 1, "ok": 1, "unchanged": 1}
    assert summary["iteration"] == 7 and summary["candidates"] == 5 and summary["best_cost"] is None


def test_a_candidate_that_was_not_simulated_is_kept_as_strict_json():
    import json
    import math

    skipped = CandidateResult(
        GraspCandidate({"left": Strategy.GRASP}, {"left": 0.3}),
        False,
        CandidateStatus.NOT_SIMULATED,
        None,
        None,
        0.0,
        {GraspTerm.NOT_SIMULATED: math.inf},
    )
    ok = CandidateResult(
        GraspCandidate({"left": Strategy.GRASP}, {"left": 0.5}), True, "ok", None, None, 1.0, {GraspTerm.GEODESIC: 0.25}
    )
    summary = regrasp_summary(3, GraspPlan(best=ok, results=(skipped, ok)))
    text = json.dumps(summary, allow_nan=False)  # raises on Infinity or NaN
    first, second = json.loads(text)["results"]
    assert first["status"] == "not simulated" and first["cost"] is None and first["terms"] == {"not_simulated": None}
    assert second["cost"] == 0.25 and second["terms"] == {"geodesic": 0.25} and second["chosen"]


def test_a_reach_move_needs_a_gripper_that_holds_the_rope(untangle_trial):
    import numpy as np
    import pytest

    from ropeplan.planning.execution import reach_towards

    world = untangle_trial.world
    assert world.grasp_locs() == {"left": None, "right": 1.0}
    with pytest.raises(ValueError, match="gripper: 'left' holds no rope to move"):
        reach_towards(world, "left", np.zeros(3), rng=np.random.default_rng(0))
    # a target beyond every reach fails as IK, and the world is not moved
    before = world.data.qpos.copy()
    out = reach_towards(world, "right", np.array([0.0, -5.0, 0.5]), rng=np.random.default_rng(0))
    assert not out.success and out.failure is not None and out.failure.kind is FailureKind.IK_FAILED
    np.testing.assert_array_equal(world.data.qpos, before)
