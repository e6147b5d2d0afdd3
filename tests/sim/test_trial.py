from __future__ import annotations

import numpy as np
import pytest

from ropeplan.sim import make_trial
from ropeplan.sim.trial import check_state
from ropeplan.topology import GLSignature
from tests.scenes import UNTANGLE_ANY


def test_make_trial_is_deterministic():
    a = make_trial(UNTANGLE_ANY, 4)
    b = make_trial(UNTANGLE_ANY, 4)
    assert a.scene == b.scene
    assert a.attempts == b.attempts
    np.testing.assert_array_equal(a.initial.state, b.initial.state)
    np.testing.assert_array_equal(a.initial.eq_data, b.initial.eq_data)
    c = make_trial(UNTANGLE_ANY, 5)
    assert not np.array_equal(a.initial.state, c.initial.state)


def test_untangle_initial_state(untangle_trial):
    sig = untangle_trial.signature
    assert len(sig) == 1
    assert len(sig.elements[0]) == 8
    level = untangle_trial.scene.route_level
    names = sig.skeleton_names
    linked = {names[i] for i, v in enumerate(sig.elements[0]) if v}
    assert linked == {f"rack{level}_left", f"rack{level}_front"}
    assert untangle_trial.world.grasp_locs() == {"left": None, "right": 1.0}
    assert untangle_trial.world.grasp_error("right") < 0.02
    assert check_state(untangle_trial.world, sig) == []


def test_threading_initial_state(threading_trial):
    w = threading_trial.world
    assert threading_trial.signature == GLSignature.from_elements([(0, 0, 0)])
    assert threading_trial.signature.cycles == (("base", "attach0", "right"),)
    loc = w.grasp_locs()["right"]
    assert 0.93 <= loc <= 0.96
    assert w.grasp_error("right") < 0.02


def test_pulling_initial_state(pulling_trial):
    w = pulling_trial.world
    assert len(w.skeleton) == 0
    assert pulling_trial.signature == GLSignature()
    assert all(loc is None for loc in w.grasp_locs().values())
    # the keypoint (the hose's head) starts far from the goal
    assert np.linalg.norm(w.keypoint() - np.asarray(pulling_trial.scene.goal_point)) > 0.5


def test_randomisation_ranges():
    for seed in range(3):
        scene = make_trial(UNTANGLE_ANY, seed).scene
        assert 0.2 <= scene.half_width <= 0.4
        assert scene.route_level in (1, 2)


def test_bad_seed():
    with pytest.raises(ValueError, match=r"seed: expected an integer seed in \[0, "):
        make_trial(UNTANGLE_ANY, -3)


def test_snapshot_restores_exactly(untangle_trial):
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    rng = np.random.default_rng(0)
    commands = rng.uniform(-0.2, 0.2, size=(3, 18))
    start = w.snapshot()
    for c in commands:
        w.control_step(c)
    first = w.snapshot()
    w.restore(start)
    for c in commands:
        w.control_step(c)
    second = w.snapshot()
    np.testing.assert_array_equal(first.state, second.state)
    w.restore(untangle_trial.initial)


def test_snapshot_carries_grasps(untangle_trial):
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    before = w.snapshot()
    w.release("right")
    w.grasp("left", 0.3)
    assert w.grasp_locs() == {"left": pytest.approx(0.3), "right": None}
    w.restore(before)
    assert w.grasp_locs() == {"left": None, "right": 1.0}


def test_grasped_point_follows_the_gripper_and_released_does_not(untangle_trial):
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    ctrl = np.zeros(18)
    shoulder = w.robot.actuators.index("joint1_vel")
    ctrl[shoulder] = -0.2  # swing the right arm
    tool_start = w.tool_position("right")
    for _ in range(4):
        w.control_step(ctrl)
    w.settle(max_time=2.0)
    assert np.linalg.norm(w.tool_position("right") - tool_start) > 0.05  # the gripper moved ...
    assert w.grasp_error("right") < 0.005  # ... and the grasped tip came along, within 5 mm
    w.release("right")
    tool_before = w.tool_position("right")
    for _ in range(4):
        w.control_step(ctrl)  # keep swinging: the released tip stays behind
    tool = w.tool_position("right")
    assert np.linalg.norm(tool - tool_before) > 0.05
    assert np.linalg.norm(tool - w.rope_point(1.0)) > 0.05
    w.restore(untangle_trial.initial)


def test_weld_grasp_holds_in_threading(threading_trial):
    w = threading_trial.world
    w.restore(threading_trial.initial)
    ctrl = np.zeros(18)
    ctrl[w.robot.actuators.index("joint3_vel")] = 0.2
    for _ in range(3):
        w.control_step(ctrl)
    w.settle(max_time=2.0)
    assert w.grasp_error("right") < 0.005
    w.restore(threading_trial.initial)


def test_grasp_dynamics_open_releases_and_closed_near_the_rope_grasps(untangle_trial):
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    right = w.robot.gripper("right")
    adr = w.model.jnt_qposadr[w.model.joint(right.finger_joint).id]
    w.data.qpos[adr] = 0.5  # fingers open
    w.update_grasps()
    assert w.grasp_locs()["right"] is None
    w.data.qpos[adr] = right.finger_closed  # closed again, next to the tip
    w.update_grasps()
    assert w.grasp_locs()["right"] == pytest.approx(1.0)
    # a closed gripper far from the rope grasps nothing
    w.release("right")
    w.set_joint_positions({"joint1": 1.5})
    w.data.qpos[adr] = right.finger_closed
    w.update_grasps()
    assert w.grasp_locs()["right"] is None
    w.restore(untangle_trial.initial)


def test_configured_scene_keeps_its_settings_through_randomisation():
    from ropeplan.sim import configure_scene, scene_by_name, scene_settings

    base = scene_by_name("untangle")
    assert scene_settings(base)["route_levels"] == (1, 2)
    assert "rope" not in scene_settings(base) and "fixtures" not in scene_settings(scene_by_name("threading"))
    lower = configure_scene(base, {"route_levels": [1], "max_iterations": 120, "acceptance": "any"})
    assert lower.route_levels == (1,) and lower.max_iterations == 120
    rng = np.random.default_rng(3)
    assert {lower.randomized(rng).route_level for _ in range(20)} == {1}
    trial = make_trial(lower, 0)
    assert trial.scene.route_level == 1
    assert trial.signature.describe() == "base-attach0-right: rack1_left, rack1_front"
    bad = {
        "route_level": "randomises them",
        "half_width": "randomises them",
        "colour": "no such setting",
        "goal_radius": "expected a finite number",
        "max_iterations": "expected an integer",
        "rope_root": "expected 3 numbers",
    }
    values = {"route_level": 1, "half_width": 0.3, "colour": 1, "goal_radius": float("nan"), "max_iterations": 2.5}
    for key, message in bad.items():
        with pytest.raises(ValueError, match=message):
            configure_scene(base, {key: values.get(key, [0.0, 1.0])})
    with pytest.raises(ValueError, match="route_levels: expected a non-empty list"):
        configure_scene(base, {"route_levels": []})
