"""The second robot: OpenArm, through the same RobotDescription (needs the openarm extra)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("openarm_mujoco")

from ropeplan.sim import UntangleScene, World, make_trial
from ropeplan.sim.openarm import OpenArmRobot
from ropeplan.topology import GLSignature
from tests.scenes import UNTANGLE_ANY


@pytest.fixture(scope="module")
def world():
    return World(UntangleScene(), robot=OpenArmRobot())


def test_description_and_kinematics(world):
    robot = world.robot
    assert robot.name == "openarm"
    assert robot.gripper_names == ("left", "right")
    assert len(robot.actuators) == 16
    assert world.model.na == 16  # every servo became an integrated-velocity servo
    # mounted facing +y: the left tool on -x, the right on +x, both in front of the base
    left, right = world.tool_position("left"), world.tool_position("right")
    assert left[0] < -0.1 and right[0] > 0.1
    assert left[1] > 0.2 and right[1] > 0.2
    paths = world.arm_paths()
    np.testing.assert_allclose(paths["right"][0], OpenArmRobot().mount)
    np.testing.assert_allclose(paths["right"][-1], right)


def test_velocity_command_moves_the_joint(world):
    snap = world.snapshot()
    act = world.robot.actuators.index("openarm/right_joint1_ctrl")
    joint = world.robot.gripper("right").arm_joints[0]
    q0 = world.joint_positions((joint,))[0]
    ctrl = np.zeros(16)
    ctrl[act] = 0.3
    for _ in range(5):  # 1 s at 0.3 rad/s, with the wind-up clamp
        assert world.control_step(ctrl)
    moved = world.joint_positions((joint,))[0] - q0
    assert 0.15 < moved < 0.35
    world.restore(snap)


def test_fingers_open_in_opposite_directions():
    r = OpenArmRobot()
    desc = World(UntangleScene(), robot=r).robot
    left, right = desc.gripper("left"), desc.gripper("right")
    assert left.is_open(0.5) and not left.is_open(0.1)
    assert right.is_open(-0.5) and not right.is_open(-0.1)


def test_trial_and_grasp_with_openarm():
    trial = make_trial(UNTANGLE_ANY, 0, robot=OpenArmRobot())
    level = trial.scene.route_level
    names = trial.signature.skeleton_names
    expected = [1 if n in (f"rack{level}_left", f"rack{level}_front") else 0 for n in names]
    assert trial.signature == GLSignature.from_elements([expected])
    assert trial.world.grasp_error("right") < 0.01
