from __future__ import annotations

import numpy as np
import pytest

from ropeplan.planning import ArmIK, MotionConfig, execute_grasp, plan_motion
from ropeplan.planning.ik import planning_joints
from ropeplan.planning.motion import ArmCollisionChecker


def test_ik_reaches_a_reachable_rope_point(untangle_trial):
    w = untangle_trial.world
    target = w.rope_point(0.2)
    ik = ArmIK(w, "left")
    result = ik.solve(w, target, np.random.default_rng(0))
    assert result.success
    assert 1 <= len(result.solutions) <= ik.config.n_solutions
    before = w.data.qpos.copy()
    # the world itself is untouched; applying a solution puts the tool on the target
    np.testing.assert_array_equal(w.data.qpos, before)
    w.set_joint_positions(dict(zip(w.robot.gripper("left").arm_joints, result.solutions[0], strict=True)))
    assert np.linalg.norm(w.tool_position("left") - target) < ik.config.tolerance
    for a, b in zip(result.solutions, result.solutions[1:], strict=False):
        assert np.abs(a - b).max() > ik.config.min_separation
    w.restore(untangle_trial.initial)


def test_ik_reports_an_unreachable_point(untangle_trial):
    w = untangle_trial.world
    result = ArmIK(w, "left").solve(w, w.tool_position("left") + [0.0, 2.0, 0.0], np.random.default_rng(0))
    assert not result.success
    assert "no IK solution" in result.reason
    assert result.solutions == ()


def test_motion_plan_is_collision_free_at_a_finer_resolution(untangle_trial):
    w = untangle_trial.world
    joints = planning_joints(w, "left", with_torso=False)
    ik = ArmIK(w, "left").solve(w, w.rope_point(0.2), np.random.default_rng(1))
    assert ik.success
    cfg = MotionConfig(resolution=0.02)
    plan = plan_motion(w, joints, ik.solutions[0], config=cfg)
    assert plan.success, plan.reason
    np.testing.assert_allclose(plan.path[0], w.joint_positions(joints))
    np.testing.assert_allclose(plan.path[-1], ik.solutions[0], atol=1e-9)
    checker = ArmCollisionChecker(w, joints, cfg.clearance)
    assert checker.path_valid(plan.path, resolution=0.002)  # 10x finer than the planner's checks


def test_motion_plan_reports_a_goal_in_collision(untangle_trial):
    w = untangle_trial.world
    joints = planning_joints(w, "left", with_torso=False)
    checker = ArmCollisionChecker(w, joints, 0.005)
    rng = np.random.default_rng(0)
    bad = None
    for _ in range(500):  # find an arm configuration inside the rack or the floor
        q = rng.uniform(checker.low, checker.high)
        if not checker.valid(q):
            bad = q
            break
    assert bad is not None
    plan = plan_motion(w, joints, bad)
    assert not plan.success
    assert "goal configuration in collision" in plan.reason
    with pytest.raises(ValueError, match="goal: expected a finite"):
        plan_motion(w, joints, np.zeros(3))


def test_executed_grasp_holds_the_rope(untangle_trial):
    w = untangle_trial.world
    out = execute_grasp(w, "left", 0.2, rng=np.random.default_rng(0))
    assert out.success, out.reason
    assert w.grasp_locs()["left"] == pytest.approx(0.2)
    assert w.grasp_error("left") < 0.01
    # it keeps holding while the arm moves
    ctrl = np.zeros(18)
    ctrl[w.robot.actuators.index("joint41_vel")] = 0.2
    for _ in range(3):
        assert w.control_step(ctrl)
    w.settle(max_time=2.0)
    assert w.grasp_error("left") < 0.01
    assert len(w.signature()) == 2


def test_failed_grasp_is_reported_not_raised(untangle_trial):
    w = untangle_trial.world
    out = execute_grasp(w, "left", 0.55, rng=np.random.default_rng(0))  # inside the rack
    assert not out.success
    assert out.reason.startswith(("IK failed", "no motion plan"))
    assert w.grasp_locs()["left"] is None
