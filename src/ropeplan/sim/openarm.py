"""A second, real robot: the OpenArm bimanual arm (PyPI ``openarm-mujoco``, Apache-2.0; the optional extra
``ropeplan[openarm]``).

Its meshes ship inside the package, so nothing is downloaded. :class:`OpenArmRobot` is an
:class:`~ropeplan.sim.mjcf_robot.MjcfRobot` of the package's MJCF file (the way any lab's robot comes in:
docs/robots.md): attached into the scene's spec with a prefix, turned to face +y like the scenes expect, mounted so
its shoulders sit near the height of Val's, and adapted to ropeplan's conventions: its position servos become
integrated-velocity servos (ctrl is a joint velocity, as in the paper), its collision meshes get ropeplan's
collision bits, its armature is raised for dt = 0.02 s, and a tool site is added between the fingertips. It returns
the same :class:`RobotDescription` as :class:`~ropeplan.sim.robot.ValRobot`, which is all the rest of ropeplan
looks at.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ropeplan.sim.mjcf_robot import MjcfGripper, MjcfRobot
from ropeplan.sim.robot import RobotDescription

PREFIX = "openarm/"
# between the fingertips, in the ee_base_link frame (the ee_control_point site is at the wrist)
PINCH = (-0.0014, 0.0, -0.16)
VELOCITY_LIMIT = {1: 1.0, 2: 1.0, 3: 1.0, 4: 1.0, 5: 2.0, 6: 2.0, 7: 2.0}


def _bimanual_xml() -> str:
    try:
        from openarm_mujoco.v2 import openarm_bimanual_xml
    except ImportError as exc:
        raise ValueError("robot: OpenArm needs the optional dependency: pip install 'ropeplan[openarm]'") from exc
    return str(openarm_bimanual_xml())


@dataclass(frozen=True)
class OpenArmRobot:
    """The OpenArm bimanual robot, mounted at ``mount`` and turned by ``yaw`` (rad) so that it faces +y.

    Attributes:
        mount: (3,) where the two arm bases are attached (their mid-point).
        yaw: rotation about z of the mount; pi / 2 turns the model's +x (forward) to the scenes' +y.
        min_armature: joint armature is raised to at least this (kg m^2), for stability at dt = 0.02 s.
        finger_open: finger angle magnitude (rad) past which a gripper counts as open (0.785 is fully open).
        finger_closed: finger angle magnitude of a closed gripper.
    """

    mount: tuple[float, float, float] = (0.0, 0.0, 0.6)
    yaw: float = float(np.pi / 2)
    min_armature: float = 0.2
    finger_open: float = 0.3
    finger_closed: float = 0.02
    name: str = "openarm"

    def mjcf(self) -> MjcfRobot:
        """This robot as an :class:`~ropeplan.sim.mjcf_robot.MjcfRobot` of the package's MJCF file."""
        grippers = []
        for side in ("left", "right"):
            sign = 1.0 if side == "left" else -1.0
            hand = f"openarm_{side}_ee_base_link"
            grippers.append(
                MjcfGripper(
                    name=side,
                    arm_joints=tuple(f"openarm_{side}_joint{k}" for k in range(1, 8)),
                    arm_actuators=tuple(f"{side}_joint{k}_ctrl" for k in range(1, 8)),
                    finger_actuator=f"{side}_finger1_ctrl",
                    finger_joint=f"openarm_{side}_finger_joint1",
                    hand_body=hand,
                    pinch=PINCH,
                    # link6 and the ee base share their origin; keep one of them
                    skeleton_bodies=(
                        f"openarm_{side}_base_link",
                        *(f"openarm_{side}_link{k}" for k in range(1, 6)),
                        hand,
                    ),
                    velocity_limits=tuple(VELOCITY_LIMIT[k] for k in range(1, 8)),
                    finger_velocity=0.5,
                    finger_open=sign * self.finger_open,
                    finger_closed=sign * self.finger_closed,
                )
            )
        return MjcfRobot(
            file=_bimanual_xml(),
            grippers=tuple(grippers),
            name=self.name,
            prefix=PREFIX,
            mount=self.mount,
            yaw=self.yaw,
            min_armature=self.min_armature,
            # elbows bent 90 degrees: the forearms point forward (the model hangs its arms straight down at q = 0)
            home={f"openarm_{side}_joint4": float(np.pi / 2) for side in ("left", "right")},
        )

    def build(self, spec: mujoco.MjSpec) -> RobotDescription:
        """Attach the robot into ``spec`` and describe it (:meth:`MjcfRobot.build`)."""
        return self.mjcf().build(spec)


__all__ = ["PINCH", "PREFIX", "VELOCITY_LIMIT", "OpenArmRobot"]
