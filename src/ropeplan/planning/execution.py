"""Executing a grasp change in the simulated world (facts 8.2, 8.3): release, move along a collision-free plan,
grasp, settle. Every failure (no IK solution, no motion plan, tracking stalled, grasp slipped, instability) is
reported in the outcome, never raised.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ropeplan.planning.ik import ArmIK, IKConfig, planning_joints
from ropeplan.planning.motion import MotionConfig, MotionPlan, plan_motion
from ropeplan.sim.world import World
from ropeplan.validation import as_loc


@dataclass(frozen=True)
class ExecutionConfig:
    """How grasp changes are executed.

    Attributes:
        finger_speed: largest |velocity| (rad/s) commanded to open or close the fingers.
        finger_time: at most this many s spent opening or closing.
        finger_margin: rad past the open angle that opening aims for.
        finger_tolerance: rad, when the fingers count as there.
        kp: gain of the joint-space tracking controller, ctrl = kp (q_target - q), clipped to the limits (6.0).
        waypoint_tolerance: rad, when an intermediate waypoint counts as reached (3 degrees).
        final_tolerance: rad, for the last waypoint (1 degree).
        control_duration: s per tracking control step (0.1).
        max_steps_per_waypoint: tracking steps before a waypoint counts as unreachable.
        settle_time: s of settling after releasing and after grasping.
        hold_tolerance: m, the largest tool-to-rope distance for a grasp that holds.
        ik: IK settings. motion: motion-planning settings.
    """

    finger_speed: float = 0.4
    finger_time: float = 2.0
    finger_margin: float = 0.05
    finger_tolerance: float = 0.01
    kp: float = 6.0
    waypoint_tolerance: float = float(np.deg2rad(3.0))
    final_tolerance: float = float(np.deg2rad(1.0))
    control_duration: float = 0.1
    max_steps_per_waypoint: int = 40
    settle_time: float = 3.0
    hold_tolerance: float = 0.02
    ik: IKConfig = field(default_factory=IKConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)


@dataclass(frozen=True)
class GraspOutcome:
    """Attributes: success; reason ("ok" or what failed); gripper; loc; plan (the motion, if one was found);
    sim_time (s of simulation the execution took)."""

    success: bool
    reason: str
    gripper: str
    loc: float | None
    plan: MotionPlan | None
    sim_time: float


def _finger_command(world: World, gripper: str, opening: bool, cfg: ExecutionConfig) -> bool:
    """Drive the gripper's fingers open (``finger_margin`` past the open angle) or closed, at ``finger_speed``, for
    at most ``finger_time`` (the authors command a fixed 0.5 s, which leaves a gripper that MPPI had opened wide
    still open after "closing": the grasp is then dropped at the next grasp update)."""
    g = world.robot.gripper(gripper)
    direction = np.sign(g.finger_open - g.finger_closed)
    target = g.finger_open + direction * cfg.finger_margin if opening else g.finger_closed
    index = world.robot.grippers.index(g)
    ctrl = np.zeros(len(world.robot.actuators))
    act = world.robot.actuators.index(g.gripper_actuator)
    dt = cfg.control_duration
    for _ in range(max(1, round(cfg.finger_time / dt))):
        error = target - float(world.finger_angles()[index])
        if abs(error) < cfg.finger_tolerance:
            break
        ctrl[act] = np.clip(error / dt, -cfg.finger_speed, cfg.finger_speed)
        if not world.control_step(ctrl, dt):
            return False
    return True


def release(world: World, gripper: str, cfg: ExecutionConfig | None = None) -> tuple[bool, str]:
    """Open ``gripper``, drop its grasp, and settle."""
    cfg = cfg or ExecutionConfig()
    world.release(gripper)
    if not _finger_command(world, gripper, True, cfg):
        return False, f"unstable: {world.instability}"
    world.settle(max_time=cfg.settle_time)
    if world.instability is not None:
        return False, f"unstable: {world.instability}"
    return True, "ok"


def actuators_of(world: World, joints: tuple[str, ...]) -> list[int]:
    """Indices (in the robot's control order) of the actuators that drive ``joints``."""
    names = dict(zip(world.robot.torso_joints, world.robot.torso_actuators, strict=True))
    for g in world.robot.grippers:
        names.update(zip(g.arm_joints, g.arm_actuators, strict=True))
    try:
        return [world.robot.actuators.index(names[j]) for j in joints]
    except KeyError as exc:
        raise ValueError(f"joints: {exc.args[0]!r} is not an actuated torso or arm joint") from None


def follow(
    world: World, joints: tuple[str, ...], path: np.ndarray, cfg: ExecutionConfig | None = None
) -> tuple[bool, str]:
    """Track a joint path with a proportional velocity controller, as the paper does."""
    cfg = cfg or ExecutionConfig()
    acts = actuators_of(world, joints)
    low, high = world.model.actuator_ctrlrange[world.actuator_ids][acts].T
    ctrl = np.zeros(len(world.robot.actuators))
    for k, target in enumerate(path):
        last = k == len(path) - 1
        tol = cfg.final_tolerance if last else cfg.waypoint_tolerance
        best, stalled = np.inf, 0
        for _ in range(cfg.max_steps_per_waypoint):
            error = float(np.abs(target - world.joint_positions(joints)).max())
            if error < tol:
                break
            # the paper's rule: give up on a waypoint after 10 steps without progress
            stalled = stalled + 1 if error > best - 1e-4 else 0
            best = min(best, error)
            if stalled > 10:
                break
            ctrl[acts] = np.clip(cfg.kp * (target - world.joint_positions(joints)), low, high)
            if not world.control_step(ctrl, cfg.control_duration):
                return False, f"unstable: {world.instability}"
        error = float(np.abs(target - world.joint_positions(joints)).max())
        # the last waypoint may stop short where the hand presses on the rope; within the waypoint tolerance is enough
        if error >= (cfg.waypoint_tolerance if last else 2 * cfg.waypoint_tolerance):
            return False, f"tracking stalled at waypoint {k + 1} of {len(path)} ({np.rad2deg(error):.1f} deg off)"
    return True, "ok"


def execute_grasp(
    world: World,
    gripper: str,
    loc: float,
    *,
    rng: np.random.Generator,
    config: ExecutionConfig | None = None,
    ik: ArmIK | None = None,
) -> GraspOutcome:
    """Move ``gripper`` to grasp the rope at ``loc``: release it if it holds something, find IK solutions for the
    rope point, plan a collision-free motion to the first reachable one, follow it, close, grasp, settle, and check
    that the grasp holds. The torso takes part when no other gripper holds the rope."""
    cfg = config or ExecutionConfig()
    loc = as_loc(loc, "loc")
    world.robot.gripper(gripper)
    t0 = world.data.time
    plan: MotionPlan | None = None

    def outcome(ok: bool, reason: str) -> GraspOutcome:
        return GraspOutcome(ok, reason, gripper, loc, plan, world.data.time - t0)

    ok, reason = release(world, gripper, cfg)
    if not ok:
        return outcome(False, reason)
    others_hold = any(loc is not None for g, loc in world.grasp_locs().items() if g != gripper)
    joints = planning_joints(world, gripper, with_torso=not others_hold)
    solver = ik if ik is not None and ik.joints == joints else ArmIK(world, gripper, cfg.ik, joints=joints)
    result = solver.solve(world, world.rope_point(loc), rng)
    if not result.success:
        return outcome(False, f"IK failed: {result.reason}")
    reasons = []
    for q in result.solutions:
        candidate = plan_motion(world, joints, q, config=cfg.motion)
        if candidate.success:
            plan = candidate
            break
        reasons.append(candidate.reason)
    if plan is None:
        return outcome(False, f"no motion plan to any of {len(result.solutions)} IK solutions ({'; '.join(reasons)})")
    ok, reason = follow(world, joints, plan.path, cfg)
    if not ok:
        return outcome(False, reason)
    world.grasp(gripper, loc)
    if not _finger_command(world, gripper, False, cfg):
        return outcome(False, f"unstable: {world.instability}")
    world.settle(max_time=cfg.settle_time)
    if world.instability is not None:
        return outcome(False, f"unstable: {world.instability}")
    err = world.grasp_error(gripper)
    if err is None or err > cfg.hold_tolerance:
        return outcome(False, f"grasp slipped ({err:.3f} m from the tool)" if err is not None else "grasp lost")
    return outcome(True, "ok")
