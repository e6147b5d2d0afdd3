from __future__ import annotations

import numpy as np
import pytest

from ropeplan.control.costs import point_reaching_cost
from ropeplan.envs.transition import Readout, transition_result
from ropeplan.sim import make_world


def test_a_step_is_a_one_sample_one_step_rollout_from_before_to_after():
    world = make_world("untangle")
    world.grasp("right", 1.0)
    before = Readout.of(world)
    ctrl = np.full(len(world.actuator_ids), 0.1)
    assert world.control_step(ctrl, 0.2)
    after = Readout.of(world)
    r = transition_result(before, after, grasp_locs=np.array([np.nan, 1.0]), control=ctrl, duration=0.2, unstable=False)
    assert r.rope.shape == (1, 2, len(world.rope_bodies) + 1, 3) and r.controls.shape == (1, 1, len(ctrl))
    np.testing.assert_array_equal(r.rope[0, 0], before.rope)
    np.testing.assert_array_equal(r.rope[0, 1], after.rope)
    # the sensors' rope is the world's rope points
    np.testing.assert_allclose(after.rope, world.rope_points(), atol=1e-12)
    assert list(r.grasping) == [False, True]

    # the keypoint term is the tip's distance to the goal after the step only; gripper_to_goal sums both states
    goal = np.array([0.0, 0.5, 0.8])
    cost = point_reaching_cost(goal_point=goal, keypoint_loc=1.0, grippers=world.robot.grippers)
    _, terms = cost.evaluate(r)
    assert terms["keypoint"][0] == pytest.approx(np.linalg.norm(after.rope[-1] - goal))
    tools = [np.linalg.norm(x.tools[1] - goal) for x in (before, after)]
    assert terms["gripper_to_goal"][0] == pytest.approx(sum(tools))
    assert terms["smoothness"][0] == 0.0 and terms["unstable"][0] == 0.0


def test_grasp_locs_must_have_one_entry_per_gripper():
    world = make_world("untangle")
    x = Readout.of(world)
    with pytest.raises(ValueError, match="grasp_locs: expected"):
        transition_result(x, x, grasp_locs=np.zeros(3), control=np.zeros(18), duration=0.2, unstable=False)
