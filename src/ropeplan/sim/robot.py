"""Robots as data: the description the rest of ropeplan uses, and the dual-arm robot of the paper built in code.

Nothing outside this module knows joint or body names: the planner, the costs and the signature read them from a
:class:`RobotDescription`. :class:`ValRobot` builds a robot like the paper's (an HDT "Val": 2-dof torso, two 7-dof
arms, parallel-jaw grippers) with `mujoco.MjSpec`, from the kinematics, joint ranges, damping and
integrated-velocity actuators recorded in the facts (Sec. 3), with capsule and box collision geometry so that
simulation is cheap. :mod:`ropeplan.sim.openarm` describes a second, real robot the same way.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import mujoco
import numpy as np

# Collision bits. A pair collides when (contype_a & conaffinity_b) or (contype_b & conaffinity_a).
ENV_BIT, ROBOT_BIT, ROPE_BIT, FINGER_BIT = 1, 2, 4, 8
CONTACT = {
    # environment: touches robot links, fingers and rope, not itself
    "env": (ENV_BIT, ROBOT_BIT | ROPE_BIT),
    # robot links: touch the environment and the rope; no self-collision (arm-arm checks belong to planning)
    "robot": (ROBOT_BIT, ENV_BIT | ROPE_BIT),
    # fingers: touch the environment only; grasping is an equality constraint, as in the paper
    "finger": (FINGER_BIT, ENV_BIT),
    # rope: touches the environment and robot links, not itself
    "rope": (ROPE_BIT, ENV_BIT | ROBOT_BIT),
}


@dataclass(frozen=True)
class GripperDescription:
    """One gripper: its arm, its tool point and how a grasp attaches the rope to it.

    Attributes:
        name: the gripper's name in grasps and signatures (``"left"``, ``"right"``).
        arm_joints: the joints that move this arm alone, base to tool.
        arm_actuators: the actuators of those joints, in the same order.
        gripper_actuator: the actuator that opens (positive) and closes the fingers.
        finger_joint: the finger joint whose angle tells open from closed.
        tool_site: the site at the point between the fingers.
        grasp_body: the body a grasp constraint attaches the rope to.
        grasp_anchor: (3,) the tool point in ``grasp_body``'s frame.
        skeleton_bodies: the bodies whose origins, base to tool body, form the arm's skeleton path for the signature
            (the tool site's position is appended).
        finger_open: finger angle (rad) past which (away from ``finger_closed``) the gripper counts as open.
        finger_closed: finger angle (rad) of a closed gripper.
    """

    name: str
    arm_joints: tuple[str, ...]
    arm_actuators: tuple[str, ...]
    gripper_actuator: str
    finger_joint: str
    tool_site: str
    grasp_body: str
    grasp_anchor: tuple[float, float, float]
    skeleton_bodies: tuple[str, ...]
    finger_open: float = 0.3
    finger_closed: float = 0.06

    def is_open(self, finger_angle: float) -> bool:
        """Whether a finger angle counts as open (the sign of the opening direction is taken into account)."""
        direction = np.sign(self.finger_open - self.finger_closed)
        return bool(direction * (finger_angle - self.finger_open) >= 0.0)


@dataclass(frozen=True)
class RobotDescription:
    """Everything about a robot that the simulator, the planner and the signature need, by name.

    Attributes:
        name: a short name (``"val"``, ``"openarm"``).
        base_body: the body at the robot's base (the signature's base vertex).
        torso_joints: joints shared by both arms (may be empty).
        torso_actuators: their actuators.
        grippers: one description per gripper, left first.
        home: joint angles of a neutral pose (joints not named stay at 0).
    """

    name: str
    base_body: str
    torso_joints: tuple[str, ...]
    torso_actuators: tuple[str, ...]
    grippers: tuple[GripperDescription, ...]
    home: Mapping[str, float] = field(default_factory=dict)

    def gripper(self, name: str) -> GripperDescription:
        for g in self.grippers:
            if g.name == name:
                return g
        raise ValueError(f"gripper: unknown gripper {name!r}; this robot has {self.gripper_names}")

    @property
    def gripper_names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.grippers)

    @property
    def actuators(self) -> tuple[str, ...]:
        """All actuators in control order: torso, then per gripper its arm and its fingers."""
        out = list(self.torso_actuators)
        for g in self.grippers:
            out += [*g.arm_actuators, g.gripper_actuator]
        return tuple(out)


class RobotModel(Protocol):
    """Anything that can add a robot to a spec and describe it (:class:`ValRobot`, ``OpenArmRobot``)."""

    def build(self, spec: mujoco.MjSpec) -> RobotDescription: ...


def robot_key(robot: RobotModel | None) -> str:
    """A robot's identity in caches and trial banks: ``"val"`` for the worlds' default (None), else its class's name
    and a digest of its settings (``repr``), so that two robots of one class with other settings differ."""
    if robot is None:
        return "val"
    return f"{type(robot).__name__}-{hashlib.sha256(repr(robot).encode()).hexdigest()[:12]}"


@dataclass(frozen=True)
class JointSpec:
    """One hinge of the Val robot: anchor and axis in the world frame at q = 0 (the facts' table, Sec. 3)."""

    name: str
    anchor: tuple[float, float, float]
    axis: tuple[float, float, float]
    range: tuple[float, float]
    damping: float
    frictionloss: float
    kp: float
    ctrl: float  # |velocity command| limit, rad/s
    force: float  # |actuator force| limit, N m
    mass: float  # of the link this joint moves, kg (estimates; the real mesh inertias are not available)


def _arm(side: str) -> tuple[JointSpec, ...]:
    left = side == "left"
    names = [f"joint{i}" for i in (range(41, 48) if left else range(1, 8))]
    sx = -0.216 if left else 0.210
    ex = -0.283 if left else 0.277
    wx = -0.226 if left else 0.220
    rng42 = (-0.15, 3.14159) if left else (-3.14159, 0.15)
    rows = [
        ((sx, 0.089, 0.527), (1, 0, 0), (-6.2, 6.2), 20.0, 1.0, 10000, 0.45, 15, 0.43),
        ((sx, 0.014, 0.527), (0, 1, 0), rng42, 8.0, 1.0, 5000, 0.45, 15, 0.4),
        ((sx, 0.089, 0.311), (0, 0, 1), (-6.2, 6.2), 8.0, 1.0, 5000, 0.45, 10, 0.4),
        ((ex, 0.089, 0.262), (1, 0, 0), (-4.0, 1.0), 8.0, 1.0, 1000, 0.45, 10 if left else 8, 0.28),
        ((wx, 0.326, 0.262), (0, -1, 0), (-6.2, 6.2), 0.4, 0.01, 100, 2.0, 8, 0.17),
        ((wx, 0.326, 0.205), (0, 0, -1), (-1.5708, 1.5708), 0.04, 0.1, 500, 2.0, 4, 0.1),
        ((wx, 0.412, 0.262), (0, -1, 0), (-6.2, 6.2), 0.08, 0.1, 50, 3.1, 3, 0.17),
    ]
    return tuple(
        JointSpec(n, a, ax, r, d, f, kp, c, fr, m)
        for n, (a, ax, r, d, f, kp, c, fr, m) in zip(names, rows, strict=True)
    )


TORSO = (
    JointSpec("joint56", (0.0, 0.089, 0.083), (0, 0, 1), (-6.2, 6.2), 200.0, 0.01, 5000, 0.45, 50, 2.0),
    JointSpec("joint57", (-0.041, 0.089, 0.083), (-1, 0, 0), (-1.5708, 1.5708), 100.0, 0.01, 20000, 0.45, 55, 5.4),
)


@dataclass(frozen=True)
class ValRobot:
    """A dual-arm robot like the paper's Val, with its kinematics and actuators (facts Sec. 3).

    The model change that makes dt = 0.02 s stable (physics budget) is a parameter: ``armature`` on the robot joints
    (fingers get a tenth). Every joint gets the scenes' default ``joint_stiffness`` spring towards q = 0.

    Attributes:
        armature: joint armature, kg m^2. The paper's model has none. The physics budget found 0.1 enough to avoid
            divergence at dt 0.02 s, but its servos still chatter at rest (0.4-0.5 rad/s) and overshoot random
            commands by 1.6x the velocity limit; 0.5 is still at rest and stays within the limit (measured, see
            docs/sim.md).
        joint_stiffness: spring towards q = 0 on every robot joint, N m / rad (the paper's scene default 0.5).
        frictionloss: whether to keep the joints' friction loss (about 10 % of the step cost).
        link_radius: capsule radius of the arm links, m.
        finger_kp: gain of the finger servos.
        finger_open: finger angle above which a gripper counts as open (rad).
        finger_closed: finger angle commanded to close (rad).
    """

    armature: float = 0.5
    joint_stiffness: float = 0.5
    frictionloss: bool = True
    link_radius: float = 0.035
    finger_kp: float = 25.0
    finger_open: float = 0.3
    finger_closed: float = 0.06
    tool_offset: float = 0.181
    name: str = "val"
    left: tuple[JointSpec, ...] = field(default_factory=lambda: _arm("left"))
    right: tuple[JointSpec, ...] = field(default_factory=lambda: _arm("right"))

    def build(self, spec: mujoco.MjSpec) -> RobotDescription:
        """Add the robot to ``spec`` at the world origin, facing +y, and return its description."""
        world = spec.worldbody
        base = world.add_body(name="val_base", pos=[0, 0, 0])
        _geom(base, "robot", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.25, 0.25, 0.17], pos=[0, 0, -0.26], mass=60.0)
        torso_parent = base
        prev_anchor = np.zeros(3)
        torso_bodies = []
        for j in TORSO:
            body = torso_parent.add_body(name=f"{j.name}_link", pos=list(np.subtract(j.anchor, prev_anchor)))
            self._joint(body, j)
            if j is TORSO[0]:  # the yaw drive
                _geom(body, "robot", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.08, 0.04, 0], mass=j.mass)
            torso_parent, prev_anchor = body, np.array(j.anchor)
            torso_bodies.append(body.name)
        # the torso block between the shoulders
        _geom(
            torso_parent,
            "robot",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.16, 0.04, 0.215],
            pos=list(np.subtract((0.0, 0.089, 0.27), prev_anchor)),
            mass=TORSO[1].mass,
        )
        grippers = []
        for side, chain in (("left", self.left), ("right", self.right)):
            grippers.append(self._arm(spec, torso_parent, prev_anchor, side, chain, tuple(torso_bodies)))
        for j in TORSO:
            self._actuator(spec, j)
        for g, chain in zip(grippers, (self.left, self.right), strict=True):
            for j in chain:
                self._actuator(spec, j)
            act = spec.add_actuator(name=g.gripper_actuator, target=g.finger_joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            set_intvelocity(act, kp=self.finger_kp, velocity=0.5, force=1.0, position_range=(-0.11, 1.0))
        return RobotDescription(
            name=self.name,
            base_body="val_base",
            torso_joints=tuple(j.name for j in TORSO),
            torso_actuators=tuple(f"{j.name}_vel" for j in TORSO),
            grippers=tuple(grippers),
            home={"joint42": 0.15, "joint2": -0.15},
        )

    def _joint(self, body: mujoco.MjsBody, j: JointSpec) -> None:
        body.add_joint(
            name=j.name,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=list(j.axis),
            range=list(j.range),
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=j.damping,
            armature=self.armature,
            frictionloss=j.frictionloss if self.frictionloss else 0.0,
            stiffness=self.joint_stiffness,
        )

    def _actuator(self, spec: mujoco.MjSpec, j: JointSpec) -> None:
        act = spec.add_actuator(name=f"{j.name}_vel", target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        set_intvelocity(act, kp=j.kp, velocity=j.ctrl, force=j.force, position_range=j.range)

    def _links(
        self, parent: mujoco.MjsBody, parent_anchor: np.ndarray, side: str, chain: tuple[JointSpec, ...]
    ) -> tuple[mujoco.MjsBody, np.ndarray, list[str]]:
        """One arm's links, each from its joint's anchor to the next one's (the last one to the wrist's housing):
        the hand's body, its anchor and every link's name."""
        bodies = []
        anchors = [np.array(j.anchor) for j in chain]
        wx = chain[-1].anchor[0]
        for k, j in enumerate(chain):
            body = parent.add_body(name=f"{side}_link{k + 1}", pos=list(anchors[k] - parent_anchor))
            self._joint(body, j)
            end = anchors[k + 1] if k + 1 < len(chain) else np.array([wx, 0.47, 0.262])
            if np.linalg.norm(end - anchors[k]) > 1e-6:
                _geom(
                    body,
                    "robot",
                    type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                    fromto=[0, 0, 0, *(end - anchors[k])],
                    size=[self.link_radius * (0.8 if k >= 4 else 1.0), 0, 0],
                    mass=j.mass,
                )
            else:
                _geom(body, "robot", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[self.link_radius, 0, 0], mass=j.mass)
            parent, parent_anchor = body, anchors[k]
            bodies.append(body.name)
        return parent, parent_anchor, bodies

    def _fingers(self, hand: mujoco.MjsBody, hand_anchor: np.ndarray, side: str, wx: float) -> list[str]:
        """Two fingers hinged about x at the housing, 0.12 m long along y; the second mirrors the first (the mimic
        equality that :meth:`_arm` adds). Returns the finger joints' names."""
        finger_joints = []
        for k, (z, s) in enumerate(((0.249, 1.0), (0.276, -1.0))):
            hinge = np.array([wx, 0.481, z])
            finger = hand.add_body(name=f"{side}_finger{k + 1}", pos=list(hinge - hand_anchor))
            finger.add_joint(
                name=f"{side}_finger{k + 1}",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=[s, 0, 0],
                range=[-0.11, 1.0],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                damping=0.1,
                armature=self.armature / 10,
                frictionloss=0.01 if self.frictionloss else 0.0,
                stiffness=self.joint_stiffness,
            )
            _geom(
                finger,
                "finger",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.012, 0.055, 0.004],
                pos=[0, 0.06, (0.262 - z) * 0.5],
                mass=0.016,
            )
            finger_joints.append(f"{side}_finger{k + 1}")
        return finger_joints

    def _arm(
        self,
        spec: mujoco.MjSpec,
        parent: mujoco.MjsBody,
        parent_anchor: np.ndarray,
        side: str,
        chain: tuple[JointSpec, ...],
        torso_bodies: tuple[str, ...],
    ) -> GripperDescription:
        wx = chain[-1].anchor[0]
        hand, hand_anchor, bodies = self._links(parent, parent_anchor, side, chain)
        tool_local = np.array([wx, 0.593, 0.262]) - hand_anchor
        hand.add_site(name=f"{side}_tool", pos=list(tool_local), size=[0.01, 0, 0])
        finger_joints = self._fingers(hand, hand_anchor, side, wx)
        spec.add_equality(
            name=f"{side}_mimic",
            type=mujoco.mjtEq.mjEQ_JOINT,
            name1=finger_joints[1],
            name2=finger_joints[0],
            data=[0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
            solref=[0.04, 1.0],
        )
        return GripperDescription(
            name=side,
            arm_joints=tuple(j.name for j in chain),
            arm_actuators=tuple(f"{j.name}_vel" for j in chain),
            gripper_actuator=f"{side}_gripper_vel",
            finger_joint=finger_joints[0],
            tool_site=f"{side}_tool",
            grasp_body=hand.name,
            grasp_anchor=(float(tool_local[0]), float(tool_local[1]), float(tool_local[2])),
            skeleton_bodies=("val_base", *torso_bodies, *bodies),
            finger_open=self.finger_open,
            finger_closed=self.finger_closed,
        )


def set_intvelocity(
    act: mujoco.MjsActuator, *, kp: float, velocity: float, force: float, position_range: Sequence[float]
) -> None:
    """Make ``act`` an integrated-velocity servo: ctrl is a velocity (|ctrl| <= ``velocity``), the activation
    integrates it into a position set-point clamped to ``position_range``, tracked with gain ``kp``."""
    act.set_to_intvelocity(kp=kp)
    act.ctrlrange = [-velocity, velocity]
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-force, force]
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.actrange = list(position_range)
    act.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _geom(body: mujoco.MjsBody, role: str, **kwargs: object) -> mujoco.MjsGeom:
    """Add a geom with the collision bits of its role (``env``, ``robot``, ``finger``, ``rope``)."""
    contype, conaffinity = CONTACT[role]
    return body.add_geom(contype=contype, conaffinity=conaffinity, **kwargs)
