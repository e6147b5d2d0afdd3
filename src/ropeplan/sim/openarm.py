"""A second, real robot: the OpenArm bimanual arm (PyPI ``openarm-mujoco``, Apache-2.0; the optional extra
``ropeplan[openarm]``).

Its meshes ship inside the package, so nothing is downloaded. The model is attached into the scene's spec with a
prefix, turned to face +y like the scenes expect, mounted so its shoulders sit near the height of Val's, and
adapted to ropeplan's conventions: its position servos become integrated-velocity servos (ctrl is a joint velocity,
as in the paper), its collision meshes get ropeplan's collision bits, its armature is raised for dt = 0.02 s, and a
tool site is added between the fingertips. :class:`OpenArmRobot` returns the same :class:`RobotDescription` as
:class:`~ropeplan.sim.robot.ValRobot`, which is all the rest of ropeplan looks at.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ropeplan.sim.robot import CONTACT, GripperDescription, RobotDescription, set_intvelocity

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

    def build(self, spec: mujoco.MjSpec) -> RobotDescription:
        child = mujoco.MjSpec.from_file(_bimanual_xml())
        # the scene's solver options win; matching them first avoids MuJoCo's attach-conflict warnings
        child.option.cone = spec.option.cone
        child.option.impratio = spec.option.impratio
        child.option.timestep = spec.option.timestep
        child.option.integrator = spec.option.integrator
        base = spec.worldbody.add_body(name="openarm_mount", pos=list(self.mount))
        base.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.06, 0.2, 0.05],
            pos=[0, 0, 0.05],
            mass=5.0,
            contype=CONTACT["robot"][0],
            conaffinity=CONTACT["robot"][1],
            rgba=[0.3, 0.3, 0.32, 1],
        )
        # a pedestal from the floor (z = -0.445) up to the mount
        height = self.mount[2] + 0.445
        base.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.05, 0.05, height / 2],
            pos=[0, 0, -height / 2],
            mass=20.0,
            contype=CONTACT["robot"][0],
            conaffinity=CONTACT["robot"][1],
            rgba=[0.3, 0.3, 0.32, 1],
        )
        frame = base.add_frame(quat=[np.cos(self.yaw / 2), 0, 0, np.sin(self.yaw / 2)])
        spec.attach(child, frame=frame, prefix=PREFIX)

        for geom in spec.geoms:
            if not geom.parent.name.startswith(PREFIX) or (geom.contype == 0 and geom.conaffinity == 0):
                continue  # not the robot's, or a visual mesh
            role = "finger" if "finger" in geom.parent.name else "robot"
            geom.contype, geom.conaffinity = CONTACT[role]
        for joint in spec.joints:
            if joint.name.startswith(PREFIX):
                joint.armature = max(float(joint.armature), self.min_armature)
        grippers = []
        for side in ("left", "right"):
            sign = 1.0 if side == "left" else -1.0
            arm_joints = tuple(f"{PREFIX}openarm_{side}_joint{k}" for k in range(1, 8))
            arm_acts = tuple(f"{PREFIX}{side}_joint{k}_ctrl" for k in range(1, 8))
            for k, name in enumerate(arm_acts, start=1):
                act = spec.actuator(name)
                set_intvelocity(
                    act,
                    kp=float(act.gainprm[0]),
                    velocity=VELOCITY_LIMIT[k],
                    force=float(act.forcerange[1]),
                    position_range=tuple(act.ctrlrange),
                )
            finger_act = spec.actuator(f"{PREFIX}{side}_finger1_ctrl")
            set_intvelocity(
                finger_act,
                kp=float(finger_act.gainprm[0]),
                velocity=0.5,
                force=float(finger_act.forcerange[1]),
                position_range=tuple(finger_act.ctrlrange),
            )
            hand = f"{PREFIX}openarm_{side}_ee_base_link"
            spec.body(hand).add_site(name=f"{side}_tool", pos=list(PINCH), size=[0.008, 0, 0])
            links = tuple(f"{PREFIX}openarm_{side}_link{k}" for k in range(1, 6))
            grippers.append(
                GripperDescription(
                    name=side,
                    arm_joints=arm_joints,
                    arm_actuators=arm_acts,
                    gripper_actuator=f"{PREFIX}{side}_finger1_ctrl",
                    finger_joint=f"{PREFIX}openarm_{side}_finger_joint1",
                    tool_site=f"{side}_tool",
                    grasp_body=hand,
                    grasp_anchor=PINCH,
                    # link6 and the ee base share their origin; keep one of them
                    skeleton_bodies=("openarm_mount", f"{PREFIX}openarm_{side}_base_link", *links, hand),
                    finger_open=sign * self.finger_open,
                    finger_closed=sign * self.finger_closed,
                )
            )
        # elbows bent 90 degrees: the forearms point forward (the model hangs its arms straight down at q = 0)
        home = {f"{PREFIX}openarm_{side}_joint4": float(np.pi / 2) for side in ("left", "right")}
        return RobotDescription(
            name=self.name,
            base_body="openarm_mount",
            torso_joints=(),
            torso_actuators=(),
            grippers=tuple(grippers),
            home=home,
        )
