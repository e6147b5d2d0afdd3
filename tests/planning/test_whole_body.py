"""Whole-body grasp changes: IK over the torso and both arms, constrained motion that keeps the holding tool in
place, robot self-collision."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ropeplan.planning import seed_ompl
from ropeplan.planning.collision import CollisionChecker, RobotParts
from ropeplan.planning.execution import ExecutionConfig, execute_grasp, release
from ropeplan.planning.hold import HoldTolerance, ToolPose
from ropeplan.planning.ik import ArmIK, WholeBodyIK
from ropeplan.planning.motion import MotionConfig, plan_motion
from ropeplan.sim import make_trial
from ropeplan.sim.world import Snapshot

# Threading seed 10 at its first hand-over (the tip through fixture 1, the right gripper holding the cable at loc
# 0.955), recorded from the trial run as `ropeplan run threading --seed 10 --method signature-paper` runs it on
# MuJoCo 4.1.0. In that trial the left arm alone missed every hand-over target by 9-21 cm, and no hand-over ever
# happened.
HANDOVER = Path(__file__).parent.parent / "data" / "threading_seed10_handover.npz"


@pytest.fixture(scope="module")
def handover():
    seed_ompl(10)
    world = make_trial("threading", 10).world
    data = np.load(HANDOVER)
    start = Snapshot(state=data["state"], eq_data=data["eq_data"], instability=None)
    world.restore(start)
    assert world.grasp_locs() == {"left": None, "right": pytest.approx(float(data["right_loc"]))}
    return world, start


def test_the_free_arm_alone_cannot_reach_the_handover(handover):
    world, start = handover
    world.restore(start)
    release(world, "left")
    result = ArmIK(world, "left").solve(world, world.rope_point(1.0), np.random.default_rng(0))
    assert not result.success
    assert "closest 0.0" in result.reason or "closest 0.1" in result.reason  # cm away, not a rounding miss


def test_whole_body_ik_reaches_the_tip_and_keeps_the_holding_tool(handover):
    world, start = handover
    world.restore(start)
    release(world, "left")
    held = ToolPose.of(world, "right")
    before = world.data.qpos.copy()
    ik = WholeBodyIK(world, "left", ("right",))
    target = world.rope_point(1.0)
    result = ik.solve(world, target, np.random.default_rng(0))
    assert result.success, result.reason
    np.testing.assert_array_equal(world.data.qpos, before)  # the world is not moved by the solver
    assert set(ik.joints) == {*world.robot.torso_joints, *(j for g in world.robot.grippers for j in g.arm_joints)}
    checker = CollisionChecker(world, ik.joints, 0.0)
    for q in result.solutions:
        world.set_joint_positions(dict(zip(ik.joints, q, strict=True)))
        assert np.linalg.norm(world.tool_position("left") - target) < ik.config.tolerance
        p, a = held.error(world.tool_position("right"), ToolPose.of(world, "right").rotation)
        assert p <= ik.config.hold_accuracy and a <= ik.config.hold_angle
        assert checker.closest(q)[0] >= 0.0  # clear of obstacles and of itself
        world.restore(start)
        release(world, "left")


@pytest.mark.parametrize("together", [False, True], ids=["each-goal", "all-goals"])
def test_constrained_plan_keeps_the_held_tool_between_waypoints(handover, together):
    world, start = handover
    world.restore(start)
    release(world, "left")
    ik = WholeBodyIK(world, "left", ("right",))
    result = ik.solve(world, world.rope_point(1.0), np.random.default_rng(0))
    cfg = MotionConfig()
    if together:  # one constrained query to every solution (MotionConfig.all_goals)
        plan = plan_motion(world, ik.joints, np.array(result.solutions), config=cfg, hold=("right",))
        assert plan.success, plan.reason
        # the path ends at the solution it reached, projected onto the constraint first (0.2 mrad here; the two
        # solutions are 0.6 rad apart)
        np.testing.assert_allclose(plan.path[-1], result.solutions[plan.goal], atol=1e-3)
    else:
        plans = [plan_motion(world, ik.joints, q, config=cfg, hold=("right",)) for q in result.solutions]
        plan = next(p for p in plans if p.success)
    held = ToolPose.of(world, "right")
    # an independent check at 10x the planner's re-check resolution, every state of the straight segments
    checker = CollisionChecker(world, ik.joints, cfg.clearance)
    worst = (0.0, 0.0)
    for a, b in zip(plan.path[:-1], plan.path[1:], strict=True):
        for t in np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b - a) / 5e-4))):
            q = a + t * (b - a)
            assert checker.valid(q)
            world.set_joint_positions(dict(zip(ik.joints, q, strict=True)))
            p, ang = held.error(world.tool_position("right"), ToolPose.of(world, "right").rotation)
            worst = (max(worst[0], p), max(worst[1], ang))
    assert worst[0] <= cfg.hold.position and worst[1] <= cfg.hold.angle, worst
    assert worst[0] > 0.0  # the torso and the holding arm really moved: a path where nothing held would be 0
    world.restore(start)


def test_whole_body_handover_executes_and_the_holding_tool_stays_at_every_physics_step(handover):
    world, start = handover
    world.restore(start)
    tolerance = HoldTolerance()
    poses: list[ToolPose] = []
    worst = [0.0, 0.0]
    site = world.model.site(world.robot.gripper("right").tool_site).id

    def measure(w):
        if poses:
            p, a = poses[0].error(w.data.site_xpos[site], w.data.site_xmat[site].reshape(3, 3))
            worst[0], worst[1] = max(worst[0], p), max(worst[1], a)

    # the paper's one-arm planner fails here
    paper = execute_grasp(world, "left", 1.0, rng=np.random.default_rng(0), config=ExecutionConfig())
    assert not paper.success and paper.reason.startswith("IK failed")
    world.restore(start)
    release(world, "left")
    poses.append(ToolPose.of(world, "right"))
    world.step_observers.append(measure)
    try:
        out = execute_grasp(world, "left", 1.0, rng=np.random.default_rng(0), config=ExecutionConfig(whole_body=True))
    finally:
        world.step_observers.remove(measure)
    assert out.success, out.reason
    assert out.held == ("right",)
    assert world.grasp_locs() == {"left": pytest.approx(1.0), "right": pytest.approx(0.9548, abs=1e-4)}
    assert world.grasp_error("left") < 0.02
    # measured here at every physics step of the motion, the closing and the settling, not taken from the monitor
    assert worst[0] <= tolerance.position and worst[1] <= tolerance.angle, worst
    assert worst[0] > 1e-4  # the observer saw the motion
    # the execution's own monitor (its baseline taken after its own release and settling) saw the same drift
    assert out.hold_drift is not None and out.hold_drift[0] == pytest.approx(worst[0], abs=1e-3)
    world.restore(start)


def test_a_goal_that_passes_one_arm_through_the_other_is_refused(untangle_trial):
    w = untangle_trial.world
    joints = w.robot.gripper("left").arm_joints
    with_self = CollisionChecker(w, joints, 0.005)
    without = CollisionChecker(w, joints, 0.005, self_collision=False)
    right = set(RobotParts.of(w).arms["right"])
    rng = np.random.default_rng(0)
    crossing = None
    for _ in range(20_000):  # a left-arm pose inside the right arm, clear of the obstacles
        q = rng.uniform(with_self.low, with_self.high)
        if without.valid(q) and not with_self.valid(q):
            _, pair = with_self.closest(q)
            if pair is not None and (pair[0] in right or pair[1] in right):
                crossing = q
                break
    assert crossing is not None
    plan = plan_motion(w, joints, crossing)
    assert not plan.success and "goal configuration in collision" in plan.reason
    # the paper's checker (no self-collision) would have let the arm go there
    plan = plan_motion(w, joints, crossing, config=MotionConfig(self_collision=False, max_checks=2000))
    assert "goal configuration" not in plan.reason
    w.restore(untangle_trial.initial)


def test_self_collision_pairs(untangle_trial):
    w = untangle_trial.world
    checker = CollisionChecker(w, w.robot.gripper("left").arm_joints, 0.005)
    parts = RobotParts.of(w)
    pairs = {tuple(sorted(p)) for p in checker.self_pairs}
    # the arms are 40 cm apart in the home pose, so every left-right pair is checked
    left, right = parts.arms["left"], parts.arms["right"]
    assert {tuple(sorted((a, b))) for a in left for b in right} <= pairs
    for a, b in pairs:
        assert parts.part_of[a] != parts.part_of[b]
        assert a in checker.moved or b in checker.moved
    # the right arm does not move here, so right-torso pairs are not checked
    assert not any(parts.part_of[a] != "left" and parts.part_of[b] != "left" for a, b in pairs)


def test_a_constrained_plan_stops_at_its_budget_of_constraint_evaluations(handover):
    # failed projections make no validity check, so the check budget alone cannot stop a hard constrained query
    world, start = handover
    world.restore(start)
    release(world, "left")
    ik = WholeBodyIK(world, "left", ("right",))
    goal = ik.solve(world, world.rope_point(1.0), np.random.default_rng(0)).solutions[-1]
    # seeded: a query this starved still succeeds now and then in one RRTConnect iteration, depending on the samples
    starved = plan_motion(world, ik.joints, goal, config=MotionConfig(hold_evaluations=300), hold=("right",), seed=0)
    assert not starved.success and starved.reason.startswith("no path")
    # the condition is evaluated between RRTConnect iterations; one iteration extends a tree by up to 10 projected
    # steps and its connect phase by more, each projection up to 50 Newton steps (100 evaluations)
    assert 300 <= starved.evaluations < 300 + 5_000
    assert starved.checks < MotionConfig().max_checks
    world.restore(start)


class _Grasps:
    """A stand-in world that only answers grasp_locs() (what the whole-body restriction reads)."""

    def __init__(self, locs):
        self.locs = locs

    def grasp_locs(self):
        return self.locs


@pytest.mark.parametrize(
    ("loc", "held", "target", "allowed"),
    [
        (0.0, {"right": 1.0}, 1.0, False),  # a grasp at the anchor while the other gripper keeps the tip: no
        (0.9, {"right": 1.0}, 1.0, False),  # not nearer the tip than the grasp already at it
        (0.9, {"right": 0.5}, 1.0, True),  # the grasp brings the keypoint within closer reach
        (0.2, {"right": 0.5}, None, True),  # no target (threading hand-overs): always
    ],
)
def test_point_reaching_tries_the_whole_body_only_for_a_grasp_nearer_the_keypoint(loc, held, target, allowed):
    from ropeplan.planning.execution import _nearer

    assert _nearer(loc, _Grasps({"left": None, **held}), ("right",), target) is allowed
    with pytest.raises(ValueError, match="whole_body_closer_to: expected a rope location"):
        ExecutionConfig(whole_body_closer_to=1.5)
