"""A robot brought in from its MJCF file: the OpenArm bimanual arm, read from the file its package ships, named by
its own joints, actuators and bodies (docs/robots.md).

    pip install ".[sim,openarm]"
    ropeplan show untangle --robot examples/robots/openarm_mjcf.py:robot --seed 0 --out openarm.png
    ropeplan run untangle --robot examples/robots/openarm_mjcf.py:robot --seed 0

For a robot of your own, point ``file`` at its MJCF file and name its parts the same way.
"""

from __future__ import annotations

import math

from openarm_mujoco.v2 import openarm_bimanual_xml

from ropeplan.sim.mjcf_robot import MjcfGripper, MjcfRobot


def gripper(side: str) -> MjcfGripper:
    """One arm of the model, by the names its MJCF file gives them."""
    sign = 1.0 if side == "left" else -1.0  # the two hands open in opposite directions
    hand = f"openarm_{side}_ee_base_link"
    return MjcfGripper(
        name=side,
        arm_joints=tuple(f"openarm_{side}_joint{k}" for k in range(1, 8)),
        arm_actuators=tuple(f"{side}_joint{k}_ctrl" for k in range(1, 8)),
        finger_actuator=f"{side}_finger1_ctrl",
        finger_joint=f"openarm_{side}_finger_joint1",
        hand_body=hand,
        pinch=(-0.0014, 0.0, -0.16),  # between the fingertips, in the hand's frame
        # the chain the grasp loops follow: the arm's base, its links, the hand
        skeleton_bodies=(f"openarm_{side}_base_link", *(f"openarm_{side}_link{k}" for k in range(1, 6)), hand),
        velocity_limits=(1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0),  # rad/s
        finger_open=sign * 0.3,
        finger_closed=sign * 0.02,
    )


robot = MjcfRobot(
    file=str(openarm_bimanual_xml()),
    grippers=(gripper("left"), gripper("right")),
    name="openarm-mjcf",
    prefix="openarm/",
    mount=(0.0, 0.0, 0.6),  # the arms' mid-point, in the scene (m)
    yaw=math.pi / 2,  # the model faces +x; the scenes expect the robot to face +y
    # elbows bent 90 degrees, forearms forward (the model hangs its arms straight down at q = 0)
    home={"openarm_left_joint4": math.pi / 2, "openarm_right_joint4": math.pi / 2},
)
