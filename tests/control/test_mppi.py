from __future__ import annotations

import numpy as np
import pytest

from ropeplan.control import MPPI, MPPIConfig, MujocoRollout, point_reaching_cost
from ropeplan.control.costs import disc_penetrated, field_angle
from ropeplan.sim import ThreadingScene
from ropeplan.tasks.reach import ReachConfig, reach


def test_mppi_lowers_the_cost(untangle_trial):
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    cost = point_reaching_cost(goal_point=untangle_trial.scene.goal_point, keypoint_loc=1.0, grippers=w.robot.grippers)
    mppi = MPPI.for_world(w, MPPIConfig(samples=16, horizon=10, seed=1))
    start = np.linalg.norm(w.keypoint() - untangle_trial.scene.goal_point)
    with MujocoRollout() as backend:
        costs = []
        for _ in range(8):
            cmd = mppi.command(w, cost, backend)
            costs.append(cmd.cost)
            assert set(cmd.terms) == set(cost.names())
            assert w.control_step(cmd.ctrl, cmd.duration)
            mppi.roll()
    assert costs[-1] < costs[0]
    assert np.linalg.norm(w.keypoint() - untangle_trial.scene.goal_point) < start - 0.05
    w.restore(untangle_trial.initial)


def test_mppi_is_reproducible(untangle_trial):
    w = untangle_trial.world
    cost = point_reaching_cost(goal_point=untangle_trial.scene.goal_point, keypoint_loc=1.0, grippers=w.robot.grippers)
    out = []
    with MujocoRollout() as backend:
        for _ in range(2):
            w.restore(untangle_trial.initial)
            mppi = MPPI.for_world(w, MPPIConfig(samples=8, horizon=4, seed=3))
            out.append(mppi.command(w, cost, backend).ctrl)
    np.testing.assert_array_equal(out[0], out[1])
    w.restore(untangle_trial.initial)


def test_reach_stops_when_trapped_in_the_rack(untangle_trial):
    # the initial cable runs through the rack: MPPI alone gets closer, then the trap detector fires
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    res = reach(w, config=ReachConfig(max_steps=60, mppi=MPPIConfig(samples=12, horizon=8)))
    assert res.reason in ("trapped", "step limit")
    assert not res.success
    assert res.distances[-1] < res.distances[0]
    w.restore(untangle_trial.initial)


def test_mppi_config_validation():
    with pytest.raises(ValueError, match="temperature"):
        MPPIConfig(temperature=0)
    with pytest.raises(ValueError, match="duration"):
        MPPIConfig(duration=0.5)
    with pytest.raises(ValueError, match="ctrl_range"):
        MPPI(np.zeros((3, 3)))
    for bad in (0.0, -0.04, float("nan"), "0.04"):
        with pytest.raises(ValueError, match="rollout_timestep: expected a positive number of seconds or None"):
            MPPIConfig(rollout_timestep=bad)


def test_field_angle_prefers_motion_along_the_field():
    loop = ThreadingScene().skeleton()["loop1"]
    centre = loop.mean(axis=0)
    from ropeplan.topology import biot_savart_field

    b = biot_savart_field(loop, centre[None])[0]
    b /= np.linalg.norm(b)
    start = np.tile(centre - 0.1 * b, (3, 1))  # (R=3, 3)
    along = np.stack([start, start + 0.02 * b])[None]  # (K=1, T=2, R, 3)
    against = np.stack([start, start - 0.02 * b])[None]
    assert field_angle(along, loop, 1.0)[0] < 0.2
    assert field_angle(against, loop, 1.0)[0] > 2.0


def test_disc_penetration():
    loop = ThreadingScene().skeleton()["loop1"]
    centre = loop.mean(axis=0)
    from ropeplan.topology import biot_savart_field

    b = biot_savart_field(loop, centre[None])[0]
    b /= np.linalg.norm(b)
    assert disc_penetrated(centre + 0.05 * b, loop)
    assert not disc_penetrated(centre - 0.05 * b, loop)
    assert not disc_penetrated(centre + 0.05 * b + np.array([0, 0, 1.0]), loop)
    radius = np.linalg.norm(loop - centre, axis=1).max()
    assert not disc_penetrated(centre + 1.5 * radius * b, loop)  # far behind the disc: not just through it
    assert disc_penetrated(centre + 1.5 * radius * b, loop, depth=2 * radius)


def test_mppi_update_by_hand():
    # two actuators, horizon 2, three samples; temperature 0.5 and costs (1, 1 + 0.5 ln 2, 3): the weights are
    # exp(0) : exp(-ln 2) : exp(-4) = 1 : 1/2 : e^-4, normalised
    from ropeplan.control import MPPIConfig
    from ropeplan.control.mppi import MPPI

    cfg = MPPIConfig(horizon=2, samples=3, temperature=0.5, min_variance=1e-4, duration=0.2, duration_range=(0.1, 0.3))
    mppi = MPPI([[-1.0, 1.0], [-1.0, 1.0]], cfg)
    mppi.mean = np.array([[0.1, 0.0], [0.0, 0.0]])
    controls = np.array(
        [
            [[0.3, 0.0], [0.2, 0.0]],  # sample 0: +0.2 and +0.2 on actuator 0
            [[0.1, 0.4], [0.0, 0.0]],  # sample 1: +0.4 on actuator 1 at t = 0
            [[-0.9, 0.0], [0.0, 0.0]],  # sample 2: far off, and costly
        ]
    )
    durations = np.array([0.25, 0.15, 0.3])
    costs = np.array([1.0, 1.0 + 0.5 * np.log(2.0), 3.0])
    w = mppi.update(controls, durations, costs)
    e4 = np.exp(-4.0)
    expected_w = np.array([1.0, 0.5, e4]) / (1.5 + e4)
    np.testing.assert_allclose(w, expected_w, rtol=1e-12)
    # the mean moves by the weighted deviations
    np.testing.assert_allclose(
        mppi.mean,
        [[0.1 + 0.2 * w[0] - 1.0 * w[2], 0.4 * w[1]], [0.2 * w[0], 0.0]],
        rtol=1e-12,
    )
    # the variance per actuator: the weighted squared deviations, averaged over the horizon
    var0 = (w[0] * (0.2**2 + 0.2**2) + w[2] * 1.0**2) / 2
    var1 = w[1] * 0.4**2 / 2
    np.testing.assert_allclose(mppi.variance, [var0, var1], rtol=1e-12)
    # the duration: 0.2 + sum w (d - 0.2), inside its range
    np.testing.assert_allclose(mppi.duration, 0.2 + w @ (durations - 0.2), rtol=1e-12)
    # a variance below the floor is raised to it
    mppi.update(np.repeat(mppi.mean[None], 3, axis=0), durations, costs)
    np.testing.assert_array_equal(mppi.variance, [1e-4, 1e-4])


def test_point_reaching_cost_terms_by_hand(untangle_trial):
    # one sample, H = 2 steps (3 states), a 3-point rope along x at height 1, the keypoint at the tip (loc 1);
    # the goal at the origin; two grippers, the right one holding the tip, the left one idle
    from ropeplan.control import GraspGoal
    from ropeplan.control.rollout import RolloutResult

    grippers = untangle_trial.world.robot.grippers  # left, right
    assert [g.name for g in grippers] == ["left", "right"]
    rope = np.zeros((1, 3, 3, 3))
    for t in range(3):
        rope[0, t] = [[0.0, 0.0, 1.0], [0.5, 0.0, 1.0], [1.0 - 0.1 * t, 0.0, 1.0]]  # the tip moves 0.1 per step
    tools = np.zeros((1, 3, 2, 3))
    tools[0, :, 1] = rope[0, :, 2]  # the right tool at the tip
    tools[0, :, 0] = [0.0, 0.0, 1.5]  # the left tool 0.5 above the rope's first point
    contacts = np.array([[0.0, 6.0, 24.0]])  # (n/6)^0.5 capped at 1: 0, 1, 1
    controls = np.zeros((1, 2, 2))
    controls[0, 1] = [0.3, 0.4]  # one change of command, of norm 0.5
    result = RolloutResult(
        rope=rope,
        tools=tools,
        contacts=contacts,
        fingers=np.zeros((1, 3, 2)),
        torso=np.zeros((1, 3, 0)),
        grasping=np.array([False, True]),
        grasp_locs=np.array([np.nan, 1.0]),
        unstable=np.array([False]),
        controls=controls,
        durations=np.array([0.2]),
    )
    cost = point_reaching_cost(
        goal_point=(0.0, 0.0, 0.0),
        keypoint_loc=1.0,
        grippers=grippers,
        grasp_goal=GraspGoal({"left": None, "right": 1.0}),
    )
    _, terms = cost.evaluate(result)
    tip = [np.hypot(1.0 - 0.1 * t, 1.0) for t in range(3)]
    assert terms["keypoint"][0] == pytest.approx(tip[1] + tip[2])  # t = 1..H only
    assert terms["gripper_to_goal"][0] == pytest.approx(sum(tip))  # the grasping right tool, every state
    assert terms["contact"][0] == pytest.approx(3.0 * (0.0 + 1.0 + 1.0))
    assert terms["smoothness"][0] == pytest.approx(0.02 * 0.5)
    assert terms["unstable"][0] == 0.0
    assert terms["grasp_pos"][0] == pytest.approx(0.0)  # the right tool is on loc 1 in every state
    # the idle left tool: |min squared distance to the rope - 0.1| = |0.25 - 0.1| per state, weight 0.3
    assert terms["idle_rope_distance"][0] == pytest.approx(0.3 * 3 * 0.15)


class _CountingBackend:
    """MujocoRollout, counting its calls."""

    def __init__(self, backend: MujocoRollout) -> None:
        self.backend, self.calls = backend, 0

    def rollout(self, *args, **kwargs):
        self.calls += 1
        return self.backend.rollout(*args, **kwargs)


def test_replan_every_executes_the_plan_between_updates(untangle_trial):
    w = untangle_trial.world
    cost = point_reaching_cost(goal_point=untangle_trial.scene.goal_point, keypoint_loc=1.0, grippers=w.robot.grippers)
    w.restore(untangle_trial.initial)
    mppi = MPPI.for_world(w, MPPIConfig(samples=8, horizon=6, seed=4, replan_every=3))
    with MujocoRollout() as rollouts:
        backend = _CountingBackend(rollouts)
        first = mppi.command(w, cost, backend)
        plan = mppi.mean.copy()  # the plan the update made: its next three commands are what executes
        ctrls, calls = [first.ctrl], [backend.calls]
        for _ in range(4):
            assert w.control_step(ctrls[-1], first.duration)
            mppi.roll()
            cmd = mppi.command(w, cost, backend)
            ctrls.append(cmd.ctrl)
            calls.append(backend.calls)
            if len(ctrls) <= 3:  # between updates: the same costs and rollouts as the update's
                assert cmd.cost == first.cost and cmd.result is first.result and cmd.duration == first.duration
        assert calls == [1, 1, 1, 2, 2]  # sampled before steps 0 and 3 only
        np.testing.assert_array_equal(np.array(ctrls[:3]), plan[:3])
        assert not np.array_equal(ctrls[3], plan[3])  # step 3's command comes from a new update
        mppi.reset()  # a reset (after a grasp change) updates at once
        mppi.command(w, cost, backend)
        assert backend.calls == 3
    w.restore(untangle_trial.initial)


def test_replan_every_one_is_the_update_before_every_step(untangle_trial):
    # the default: the same commands as a controller that never heard of the setting, step after step
    w = untangle_trial.world
    cost = point_reaching_cost(goal_point=untangle_trial.scene.goal_point, keypoint_loc=1.0, grippers=w.robot.grippers)
    runs = []
    with MujocoRollout() as rollouts:
        plain = MPPIConfig(samples=8, horizon=4, seed=5)
        for config in (plain, MPPIConfig(samples=8, horizon=4, seed=5, replan_every=1)):
            w.restore(untangle_trial.initial)
            mppi, backend, ctrls = MPPI.for_world(w, config), _CountingBackend(rollouts), []
            for _ in range(3):
                ctrls.append(mppi.command(w, cost, backend).ctrl)
                assert w.control_step(ctrls[-1], mppi.duration)
                mppi.roll()
            runs.append((np.array(ctrls), backend.calls))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1] == 3
    w.restore(untangle_trial.initial)


def test_replan_every_validation():
    for bad in (0, -1, 2.0, True, "2"):
        with pytest.raises(ValueError, match="replan_every"):
            MPPIConfig(replan_every=bad)
    with pytest.raises(ValueError, match=r"replan_every: expected 1 to the horizon \(4\), got 5"):
        MPPIConfig(horizon=4, replan_every=5)


def test_rollout_fine_steps_validation_and_use(untangle_trial):
    for bad in (1.5, True, "2"):
        with pytest.raises(ValueError, match="rollout_fine_steps: expected a whole number"):
            MPPIConfig(rollout_fine_steps=bad)
    for bad in (-1, 5):
        with pytest.raises(ValueError, match=rf"rollout_fine_steps: expected 0 to the horizon \(4\), got {bad}"):
            MPPIConfig(horizon=4, rollout_fine_steps=bad)
    # MPPI simulates its samples as the backend does with those settings: the same generator, the same rollouts
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    cost = point_reaching_cost(goal_point=untangle_trial.scene.goal_point, keypoint_loc=1.0, grippers=w.robot.grippers)
    config = MPPIConfig(samples=4, horizon=4, seed=6, rollout_timestep=2 * w.sim.timestep, rollout_fine_steps=2)
    with MujocoRollout() as backend:
        command = MPPI.for_world(w, config).command(w, cost, backend)
        mppi = MPPI.for_world(w, config)
        controls, durations = mppi.sample()
        by_hand = backend.rollout(w, controls, durations, 2 * w.sim.timestep, fine_steps=2)
    np.testing.assert_array_equal(command.result.rope, by_hand.rope)
    w.restore(untangle_trial.initial)
