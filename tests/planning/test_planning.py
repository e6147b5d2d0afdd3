from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from ropeplan.planning import ArmIK, MotionConfig, execute_grasp, plan_motion
from ropeplan.planning.collision import CollisionChecker
from ropeplan.planning.failures import FailureKind
from ropeplan.planning.ik import planning_joints
from ropeplan.sim.robot import FINGER_BIT, ROBOT_BIT


def test_ik_reaches_a_reachable_rope_point(untangle_trial):
    w = untangle_trial.world
    target = w.rope_point(0.2)
    ik = ArmIK(w, "left")
    before = w.data.qpos.copy()
    result = ik.solve(w, target, np.random.default_rng(0))
    assert result.success
    assert 1 <= len(result.solutions) <= ik.config.n_solutions
    # the world itself is untouched; applying a solution puts the tool on the target
    np.testing.assert_array_equal(w.data.qpos, before)
    w.set_joint_positions(dict(zip(w.robot.gripper("left").arm_joints, result.solutions[0], strict=True)))
    assert np.linalg.norm(w.tool_position("left") - target) < ik.config.tolerance
    for a, b in zip(result.solutions, result.solutions[1:], strict=False):
        assert np.abs(a - b).max() > ik.config.min_separation
    w.restore(untangle_trial.initial)


def test_ik_reports_an_unreachable_point(untangle_trial):
    w = untangle_trial.world
    ik = ArmIK(w, "left")
    far = w.tool_position("left") + [0.0, 2.0, 0.0]
    result = ik.solve(w, far, np.random.default_rng(0))
    assert not result.success
    assert "no IK solution" in result.reason and "beyond the arm's reach" in result.reason
    assert result.solutions == ()
    # the arm (shoulder to tool, about 0.8 m) cannot reach 2 m further; where the tool is, it can
    assert 1.0 < ik.beyond_reach(w, far) < 2.0
    assert ik.beyond_reach(w, w.tool_position("left")) == 0.0


def test_motion_plan_is_collision_free_at_a_finer_resolution(untangle_trial):
    w = untangle_trial.world
    joints = planning_joints(w, "left", with_torso=False)
    ik = ArmIK(w, "left").solve(w, w.rope_point(0.2), np.random.default_rng(1))
    assert ik.success
    cfg = MotionConfig(resolution=0.02)
    # a path that grazes the rack between the planner's checks fails the finer one: execution then takes the next
    # solution, as here (which query grazes depends on OMPL's generator, global to the test process)
    plans = [(q, plan_motion(w, joints, q, config=cfg)) for q in ik.solutions]
    assert all(p.success or p.reason == "path collides at the finer check" for _, p in plans), [
        p.reason for _, p in plans
    ]
    goal, plan = next((q, p) for q, p in plans if p.success)
    np.testing.assert_allclose(plan.path[0], w.joint_positions(joints))
    np.testing.assert_allclose(plan.path[-1], goal, atol=1e-9)
    checker = CollisionChecker(w, joints, cfg.clearance)
    assert checker.path_valid(plan.path, resolution=0.002)  # 10x finer than the planner's checks


_PLAN_IN_A_FRESH_PROCESS = """
import json, sys, time
import numpy as np
from ropeplan.planning import ArmIK, plan_motion, seed_ompl
from ropeplan.planning import motion
from ropeplan.planning.ik import planning_joints
from ropeplan.sim.robot import FINGER_BIT, ROBOT_BIT
from ropeplan.sim import UntangleScene, make_trial

if sys.argv[1] == "slow":  # a checker 10x slower than MuJoCo's: a wall-clock limit would now stop earlier
    fast = motion.CollisionChecker.valid
    def valid(self, q):
        time.sleep(2e-4)
        return fast(self, q)
    motion.CollisionChecker.valid = valid
seed_ompl(3)
w = make_trial(UntangleScene(acceptance="any"), 0).world
joints = planning_joints(w, "left", with_torso=False)
ik = ArmIK(w, "left").solve(w, w.rope_point(0.2), np.random.default_rng(1))
cfg = motion.MotionConfig(max_checks=int(sys.argv[2]), time_limit=float(sys.argv[3]))
plan = plan_motion(w, joints, ik.solutions[0], config=cfg)
print(json.dumps({"success": plan.success, "reason": plan.reason, "checks": plan.checks, "path": plan.path.tolist()}))
"""


def _plan_in_a_fresh_process(speed: str, max_checks: int, time_limit: float) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", _PLAN_IN_A_FRESH_PROCESS, speed, str(max_checks), str(time_limit)],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_motion_planning_stops_at_a_budget_of_checks_not_of_seconds():
    # the same seed plans the same path on a fast and on a 10x slower checker
    fast = _plan_in_a_fresh_process("fast", 60_000, 60.0)
    slow = _plan_in_a_fresh_process("slow", 60_000, 60.0)
    assert fast["success"], fast["reason"]
    assert slow == fast
    assert 0 < fast["checks"] < 60_000
    # a budget too small for the query: no path, after about the budgeted checks (an RRTConnect iteration can
    # take a few more before the condition is evaluated again)
    starved = _plan_in_a_fresh_process("fast", 20, 60.0)
    assert not starved["success"] and starved["reason"].startswith("no path")
    assert 20 <= starved["checks"] < 200


def test_a_seeded_motion_plan_does_not_depend_on_what_was_planned_before(untangle_trial):
    """``plan_motion(..., seed=s)`` restarts OMPL's generator from s: the same query gives the same path after
    another seed's plan, and another seed gives another path (RRTConnect's samples differ)."""
    w = untangle_trial.world
    joints = planning_joints(w, "left", with_torso=False)
    ik = ArmIK(w, "left").solve(w, w.rope_point(0.2), np.random.default_rng(1))
    assert ik.success
    goal = ik.solutions[0]
    first = plan_motion(w, joints, goal, seed=7)
    other = plan_motion(w, joints, goal, seed=8)
    plan_motion(w, joints, goal)  # the process's own sequence moves on
    again = plan_motion(w, joints, goal, seed=7)
    assert first.success and other.success
    np.testing.assert_array_equal(again.path, first.path)
    assert again.checks == first.checks
    assert other.path.shape != first.path.shape or not np.array_equal(other.path, first.path)
    with pytest.raises(ValueError, match=r"seed: expected an integer in \[0, 2\*\*64 - 2\]"):
        plan_motion(w, joints, goal, seed=-1)


def test_motion_config_rejects_impossible_values():
    with pytest.raises(ValueError, match="max_checks: expected a positive count, got 0"):
        MotionConfig(max_checks=0)
    with pytest.raises(ValueError, match="time_limit: expected a positive value"):
        MotionConfig(time_limit=float("nan"))
    with pytest.raises(ValueError, match="clearance"):
        MotionConfig(clearance=-0.01)


def test_motion_plan_reports_a_goal_in_collision(untangle_trial):
    w = untangle_trial.world
    joints = planning_joints(w, "left", with_torso=False)
    checker = CollisionChecker(w, joints, 0.005)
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


def test_one_query_plans_to_whichever_of_several_goals_it_connects(untangle_trial):
    w = untangle_trial.world
    joints = planning_joints(w, "left", with_torso=False)
    cfg = MotionConfig()
    checker = CollisionChecker(w, joints, cfg.clearance)
    rng = np.random.default_rng(0)
    bad = next(q for q in (rng.uniform(checker.low, checker.high) for _ in range(500)) if not checker.valid(q))
    ik = ArmIK(w, "left").solve(w, w.rope_point(0.2), np.random.default_rng(1))
    assert ik.success
    # a goal in collision is dropped before planning; the plan ends at one of the valid goals, named by its index
    goals = np.array([bad, *ik.solutions])
    plan = plan_motion(w, joints, goals, config=cfg)
    assert plan.success, plan.reason
    assert 1 <= plan.goal < len(goals)
    np.testing.assert_allclose(plan.path[-1], goals[plan.goal], atol=1e-9)
    np.testing.assert_allclose(plan.path[0], w.joint_positions(joints))
    assert checker.path_valid(plan.path, resolution=0.002)
    # no valid goal at all: every one is named
    none = plan_motion(w, joints, np.array([bad, bad]), config=cfg)
    assert not none.success
    assert none.reason.startswith("no valid goal of 2: goal configuration in collision")
    with pytest.raises(ValueError, match=r"goal: expected a finite \(7,\) joint vector or \(m, 7\) vectors"):
        plan_motion(w, joints, np.zeros((0, len(joints))))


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
    out = execute_grasp(w, "left", 0.05, rng=np.random.default_rng(0))  # by the wall, 4 cm out of the arm's reach
    assert not out.success
    assert out.reason.startswith(("IK failed", "no motion plan"))
    # typed: the kind says which, the message is the failure's text (what the trial record keeps)
    assert out.failure is not None and out.failure.kind in (FailureKind.IK_FAILED, FailureKind.NO_MOTION_PLAN)
    assert str(out.failure) == out.reason and out.reason.startswith(out.failure.head)
    assert w.grasp_locs()["left"] is None


def test_goal_reach_tells_a_trap_of_reach_from_a_trap_of_the_rope(untangle_trial):
    from ropeplan.planning.ik import goal_reach

    world = untangle_trial.world
    scene = world.scene
    assert world.grasp_locs() == {"left": None, "right": 1.0}
    # Untangle's goal (by the port on the rack's top) is within the right arm's and torso's reach from the start
    here = goal_reach(world, scene.goal_point, keypoint_loc=scene.keypoint_loc, radius=scene.goal_radius)
    assert here.reachable and set(here.closest) == {"right"} and here.closest["right"] < 0.005
    assert here.slack == {"right": pytest.approx(scene.goal_radius)}  # the right gripper holds the keypoint itself
    # 3 m behind the robot (its base is at the origin, the rack at y = 0.76) nothing can reach, by at least 1 m
    before = world.data.qpos.copy()
    away = goal_reach(world, (0.0, -3.0, 0.5), keypoint_loc=scene.keypoint_loc, radius=scene.goal_radius)
    assert not away.reachable and away.closest["right"] > 1.0
    assert np.array_equal(world.data.qpos, before)  # the check moves nothing


def _reference_valid(checker: CollisionChecker, world, q: np.ndarray) -> bool:
    """The check done the long way: every robot geom may touch every robot and obstacle geom (the planning model),
    then the checker's pair mask and least distances decide. The checker leaves the geoms that cannot be in a
    checked pair out of its collision pass; its answers must be these."""
    import mujoco

    from ropeplan.planning.collision import planning_model

    model = planning_model(world.model)
    model.geom_margin[:] = 0.0
    model.geom_gap[:] = 0.0
    robot = np.flatnonzero(world.model.geom_contype & (ROBOT_BIT | FINGER_BIT))
    model.geom_margin[robot] = checker.clearance
    data = mujoco.MjData(model)
    data.qpos[:] = world.data.qpos
    data.qpos[checker.qadr] = q
    if np.any(q < checker.low) or np.any(q > checker.high):
        return False
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    for c in data.contact[: data.ncon]:
        a, b = c.geom
        if checker.mask[a, b] and c.dist < checker.minimum[a, b]:
            return False
    return True


@pytest.mark.parametrize("with_torso", [False, True], ids=["arm", "torso-and-both-arms"])
def test_checker_answers_as_the_check_over_every_robot_pair(untangle_trial, with_torso):
    w = untangle_trial.world
    if with_torso:
        joints = (*w.robot.torso_joints, *w.robot.gripper("left").arm_joints, *w.robot.gripper("right").arm_joints)
    else:
        joints = planning_joints(w, "left", with_torso=False)
    checker = CollisionChecker(w, joints, 0.002)
    rng = np.random.default_rng(1)
    start = w.data.qpos[checker.qadr].copy()
    answers = []
    for scale in (0.05, 0.3, 1.0):  # near the start (mostly clear), farther (into the rack, the floor, the robot)
        for _ in range(150):
            q = np.clip(start + rng.normal(0.0, scale, len(start)), checker.low - 0.02, checker.high + 0.02)
            answer = checker.valid(q)
            assert checker.valid(q.tolist()) == answer  # the OMPL callback passes a list of floats
            answers.append((answer, _reference_valid(checker, w, q)))
    assert [a for a, _ in answers] == [b for _, b in answers]
    clear = sum(a for a, _ in answers)
    assert 0 < clear < len(answers)  # both answers occur, so the comparison means something
