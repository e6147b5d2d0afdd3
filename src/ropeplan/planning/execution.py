"""Executing a grasp change in the simulated world (facts 8.2, 8.3): release, move along a collision-free plan,
grasp, settle. Every failure (no IK solution, no motion plan, tracking stalled, grasp slipped, a held tool moved,
instability) is reported in the outcome, never raised.

The paper moves one arm at a time (with the torso when no other gripper holds the rope). With
``ExecutionConfig.whole_body``, a grasp that the arm alone cannot reach or plan while another gripper holds the rope
is tried with the torso and both arms: :class:`~ropeplan.planning.ik.WholeBodyIK`, then a constrained plan that
keeps every held tool at its pose (:func:`~ropeplan.planning.motion.plan_motion` with ``hold``), tracked on all
moved joints with one velocity scale for all of them (so the executed motion stays on the planned straight
segments), while a :class:`HoldMonitor` measures the held tools at every physics step and stops the motion if one
strays beyond ``MotionConfig.hold``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ropeplan.planning.failures import Failure, FailureKind
from ropeplan.planning.hold import HoldTolerance, ToolPose
from ropeplan.planning.ik import ArmIK, IKConfig, IKResult, WholeBodyIK, planning_joints
from ropeplan.planning.motion import MotionConfig, MotionPlan, plan_motion
from ropeplan.sim.world import World
from ropeplan.validation import as_loc, check_fields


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
        whole_body: when the moving arm alone finds no IK solution or no plan while another gripper holds the rope,
            try the torso and both arms with the held tools kept in place (ropeplan's planner; False: the paper's).
        whole_body_speed: the fraction of each joint's velocity limit a whole-body motion may use. The joints'
            servos lag by their velocity times their time constants, which differ from joint to joint, so a held
            tool strays from its pose with the speed (measured on eight hand-overs of Threading seed 10: up to 1.6 cm
            and 5.7 degrees at full speed, 0.4 cm and 4.1 degrees at 0.3, 0.24 cm and 1.0 degree at 0.2).
        whole_body_closer_to: None (a whole-body motion may make any grasp), or a loc (point reaching: the
            keypoint's): a whole-body motion is tried only for a grasp nearer that loc than every grasp the other
            grippers hold, that is a grasp that brings the rope's keypoint within closer reach. Measured on Untangle
            (docs/tasks.md): unrestricted, whole-body motions let PlanGrasp add a grasp near the cable's anchor while
            the other gripper keeps the tip; that gives a new multiset signature, which the blocklist does not
            hold, without changing the trap, and such regrasps cost the trial.
        ik: IK settings. motion: motion-planning settings (``motion.hold``: how far a held tool may stray).
        seeded_plans: each motion query restarts OMPL's generator from a seed drawn from the grasp's generator
            (``rng``), so a grasp change depends on its own seed only, not on what was planned before in the process
            (:func:`~ropeplan.planning.motion.restart_ompl`; what :class:`~ropeplan.planning.plan_grasp.
            PlanGraspConfig`'s ``lazy`` needs). False: the plans continue the process's OMPL sequence, as the
            records of docs/results were made.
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
    whole_body: bool = False
    whole_body_speed: float = 0.2
    whole_body_closer_to: float | None = None
    ik: IKConfig = field(default_factory=IKConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    seeded_plans: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.seeded_plans, bool):
            raise ValueError(f"ExecutionConfig.seeded_plans: expected True or False, got {self.seeded_plans!r}")
        check_fields(
            self,
            positive=(
                "finger_speed",
                "finger_time",
                "finger_tolerance",
                "kp",
                "waypoint_tolerance",
                "final_tolerance",
                "control_duration",
                "hold_tolerance",
                "whole_body_speed",
            ),
            non_negative=("finger_margin", "settle_time"),
            counts=("max_steps_per_waypoint",),
        )
        if self.whole_body_closer_to is not None:
            as_loc(self.whole_body_closer_to, "ExecutionConfig.whole_body_closer_to")
        if self.whole_body_speed > 1:
            raise ValueError(
                f"ExecutionConfig.whole_body_speed: expected a fraction in (0, 1], got {self.whole_body_speed}"
            )


@dataclass(frozen=True)
class GraspOutcome:
    """Attributes: failure (None when the grasp change worked; :class:`~ropeplan.planning.failures.Failure`);
    gripper; loc; plan (the motion, if one was found); sim_time (s of simulation the execution took); held (the
    grippers kept in place by a whole-body motion); hold_drift (m, rad: the largest move of a held tool over the
    physics steps of that motion, or None). ``success`` and ``reason`` ("ok" or the failure's message) follow
    from ``failure``."""

    failure: Failure | None
    gripper: str
    loc: float | None
    plan: MotionPlan | None
    sim_time: float
    held: tuple[str, ...] = ()
    hold_drift: tuple[float, float] | None = None

    @property
    def success(self) -> bool:
        return self.failure is None

    @property
    def reason(self) -> str:
        return "ok" if self.failure is None else str(self.failure)


class HoldMonitor:
    """Measures, after every physics step, how far the ``held`` grippers' tools are from their poses at the start
    (attach with ``world.step_observers.append(monitor)``). ``drift`` is the worst (m, rad) seen; ``violated``
    says whether it ever left ``tolerance``."""

    def __init__(self, world: World, held: tuple[str, ...], tolerance: HoldTolerance) -> None:
        self.tolerance = tolerance
        self.sites = [world.model.site(world.robot.gripper(g).tool_site).id for g in held]
        self.poses = [ToolPose.of(world, g) for g in held]
        self.drift = (0.0, 0.0)

    def __call__(self, world: World) -> None:
        d = world.data
        for site, pose in zip(self.sites, self.poses, strict=True):
            p, a = pose.error(d.site_xpos[site], d.site_xmat[site].reshape(3, 3))
            self.drift = (max(self.drift[0], p), max(self.drift[1], a))

    @property
    def violated(self) -> bool:
        return self.drift[0] > self.tolerance.position or self.drift[1] > self.tolerance.angle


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


def release(world: World, gripper: str, cfg: ExecutionConfig | None = None) -> Failure | None:
    """Open ``gripper``, drop its grasp, and settle. Returns None, or the failure (the simulation went unstable)."""
    cfg = cfg or ExecutionConfig()
    world.release(gripper)
    if not _finger_command(world, gripper, True, cfg):
        return Failure.unstable(world.instability)
    world.settle(max_time=cfg.settle_time)
    if world.instability is not None:
        return Failure.unstable(world.instability)
    return None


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
    world: World,
    joints: tuple[str, ...],
    path: np.ndarray,
    cfg: ExecutionConfig | None = None,
    *,
    synchronized: bool = False,
    monitor: HoldMonitor | None = None,
) -> Failure | None:
    """Track a joint path with a proportional velocity controller, as the paper does.

    With ``synchronized``, a command beyond a joint's velocity limit is scaled down as a whole (every joint by the
    same factor) instead of clipped joint by joint, so the robot moves along the straight segment between waypoints:
    what a whole-body path needs, whose holding arm must move in step with the torso. With ``monitor`` (attached to
    the world's step observers for the motion), the motion stops as soon as a held tool has strayed beyond the
    monitor's tolerance. Returns None, or the failure (stalled, a held tool moved, unstable).
    """
    cfg = cfg or ExecutionConfig()
    acts = actuators_of(world, joints)
    low, high = world.model.actuator_ctrlrange[world.actuator_ids][acts].T
    ctrl = np.zeros(len(world.robot.actuators))
    if monitor is not None:
        world.step_observers.append(monitor)
    try:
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
                command = cfg.kp * (target - world.joint_positions(joints))
                if synchronized:
                    limit = cfg.whole_body_speed * np.where(command > 0, high, low)
                    ctrl[acts] = command / max(1.0, float(np.max(command / limit)))
                else:
                    ctrl[acts] = np.clip(command, low, high)
                if not world.control_step(ctrl, cfg.control_duration):
                    return Failure.unstable(world.instability)
                if monitor is not None and monitor.violated:
                    p, a = monitor.drift
                    return Failure(
                        FailureKind.HELD_TOOL_MOVED,
                        "a held tool moved",
                        f" ({p * 100:.1f} cm, {np.rad2deg(a):.1f} deg)",
                    )
            error = float(np.abs(target - world.joint_positions(joints)).max())
            # the last waypoint may stop short where the hand presses on the rope; within the waypoint tolerance is
            # enough
            if error >= (cfg.waypoint_tolerance if last else 2 * cfg.waypoint_tolerance):
                return Failure(
                    FailureKind.TRACKING_STALLED,
                    f"tracking stalled at waypoint {k + 1} of {len(path)}",
                    f" ({np.rad2deg(error):.1f} deg off)",
                )
    finally:
        if monitor is not None:
            world.step_observers.remove(monitor)
    return None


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
    that the grasp holds. The torso takes part when no other gripper holds the rope; with ``config.whole_body``, see
    the module's docs."""
    cfg = config or ExecutionConfig()
    loc = as_loc(loc, "loc")
    world.robot.gripper(gripper)
    t0 = world.data.time
    plan: MotionPlan | None = None

    def outcome(
        failure: Failure | None, held: tuple[str, ...] = (), drift: tuple[float, float] | None = None
    ) -> GraspOutcome:
        return GraspOutcome(failure, gripper, loc, plan, world.data.time - t0, held, drift)

    if (failed := release(world, gripper, cfg)) is not None:
        return outcome(failed)
    holding = tuple(g for g, at in world.grasp_locs().items() if g != gripper and at is not None)
    plan, failure, held = _grasp_plan(world, gripper, loc, holding, cfg, rng, ik)
    if plan is None:
        # the first failure names the kind (records count outcomes by its head); a whole-body failure follows it
        assert failure is not None
        return outcome(failure)
    monitor = HoldMonitor(world, held, cfg.motion.hold) if held else None
    failed = follow(world, plan.joints, plan.path, cfg, synchronized=bool(held), monitor=monitor)
    drift = monitor.drift if monitor is not None else None
    if failed is not None:
        return outcome(failed, held, drift)
    world.grasp(gripper, loc)
    if not _finger_command(world, gripper, False, cfg):
        return outcome(Failure.unstable(world.instability))
    if (failed := _settled_hold(world, gripper, cfg)) is not None:
        return outcome(failed)
    return outcome(None, held, drift)


def _grasp_plan(
    world: World,
    gripper: str,
    loc: float,
    holding: tuple[str, ...],
    cfg: ExecutionConfig,
    rng: np.random.Generator,
    ik: ArmIK | None,
) -> tuple[MotionPlan | None, Failure | None, tuple[str, ...]]:
    """A motion of ``gripper`` to the rope point at ``loc``: IK, then a plan to the first reachable solution; failing
    that, with ``cfg.whole_body``, the whole-body IK and plan with the ``holding`` grippers keeping their grasps.
    Returns the plan (None when there is none), the failures met on the way (the first names the kind) and the
    grippers the plan moves with the rope held."""
    plan: MotionPlan | None = None
    target = world.rope_point(loc)
    joints = planning_joints(world, gripper, with_torso=not holding)
    solver = ik if ik is not None and ik.joints == joints else ArmIK(world, gripper, cfg.ik, joints=joints)
    result = solver.solve(world, target, rng)
    failure: Failure | None = None
    if result.success:
        plan, reasons = _first_plan(world, joints, result, cfg.motion, rng=_seeding(cfg, rng))
        if plan is None:
            n = len(result.solutions)
            failure = Failure(
                FailureKind.NO_MOTION_PLAN, f"no motion plan to any of {n} IK solutions", f" ({'; '.join(reasons)})"
            )
    else:
        failure = Failure(FailureKind.IK_FAILED, "IK failed", f": {result.reason}")
    held: tuple[str, ...] = ()
    if plan is None and cfg.whole_body and holding and _nearer(loc, world, holding, cfg.whole_body_closer_to):
        whole = WholeBodyIK(world, gripper, holding, cfg.ik)
        wresult = whole.solve(world, target, rng)
        if wresult.success:
            plan, reasons = _first_plan(world, whole.joints, wresult, cfg.motion, rng=_seeding(cfg, rng), hold=holding)
            if plan is None:
                n = len(wresult.solutions)
                more = Failure(
                    FailureKind.NO_MOTION_PLAN,
                    f"no motion plan to any of {n} whole-body IK solutions",
                    f" ({'; '.join(reasons)})",
                )
                failure = more if failure is None else failure.then(more)
            held = holding
        else:
            more = Failure(FailureKind.IK_FAILED, "whole-body IK failed", f": {wresult.reason}")
            failure = more if failure is None else failure.then(more)
    return plan, failure, held


def reach_towards(
    world: World,
    gripper: str,
    target: np.ndarray,
    *,
    rng: np.random.Generator,
    config: ExecutionConfig | None = None,
    tolerance: float | None = None,
) -> GraspOutcome:
    """Move ``gripper``'s tool, with the rope it holds, to ``target`` along a collision-free plan, changing no grasp:
    IK (torso and arm when no other gripper holds the rope, the arm alone otherwise) to within ``tolerance`` (None:
    the IK's), a motion plan to the first reachable solution, tracking, settling; then the grasp must still hold.

    Tracking that stalls ends the motion where it stopped (not a failure: the caller judges the state it reached).
    MPPI's samples see a few seconds ahead and move the tool straight at the goal; an arm under a shelf of the
    obstacle, with the goal above it, must first move away from the goal, which a motion planner finds and MPPI
    does not. The rope is not in the planner's collision model: where it catches, the simulation shows it."""
    cfg = config or ExecutionConfig()
    t0 = world.data.time
    plan: MotionPlan | None = None
    loc = world.grasp_locs()[gripper]
    if loc is None:
        raise ValueError(f"gripper: {gripper!r} holds no rope to move")

    def outcome(failure: Failure | None) -> GraspOutcome:
        return GraspOutcome(failure, gripper, loc, plan, world.data.time - t0)

    holding = tuple(g for g, at in world.grasp_locs().items() if g != gripper and at is not None)
    joints = planning_joints(world, gripper, with_torso=not holding)
    ik = cfg.ik if tolerance is None else dataclasses.replace(cfg.ik, tolerance=tolerance)
    result = ArmIK(world, gripper, ik, joints=joints).solve(world, target, rng)
    if not result.success:
        return outcome(Failure(FailureKind.IK_FAILED, "IK failed", f": {result.reason}"))
    plan, reasons = _first_plan(world, joints, result, cfg.motion, rng=_seeding(cfg, rng))
    if plan is None:
        n = len(result.solutions)
        return outcome(
            Failure(
                FailureKind.NO_MOTION_PLAN, f"no motion plan to any of {n} IK solutions", f" ({'; '.join(reasons)})"
            )
        )
    failed = follow(world, plan.joints, plan.path, cfg)
    if failed is not None and failed.kind is not FailureKind.TRACKING_STALLED:
        return outcome(failed)
    # a stall (the rope or a contact holds the arm back) ends the motion where it got to: the caller judges that
    return outcome(_settled_hold(world, gripper, cfg))


def _settled_hold(world: World, gripper: str, cfg: ExecutionConfig) -> Failure | None:
    """Settle the world, then check that ``gripper`` still holds the rope within ``cfg.hold_tolerance``."""
    world.settle(max_time=cfg.settle_time)
    if world.instability is not None:
        return Failure.unstable(world.instability)
    err = world.grasp_error(gripper)
    if err is None:
        return Failure(FailureKind.GRASP_LOST, "grasp lost")
    if err > cfg.hold_tolerance:
        return Failure(FailureKind.GRASP_SLIPPED, "grasp slipped", f" ({err:.3f} m from the tool)")
    return None


def _nearer(loc: float, world: World, holding: tuple[str, ...], target: float | None) -> bool:
    """Whether a grasp at ``loc`` is nearer ``target`` than every grasp of the ``holding`` grippers (True without a
    target)."""
    if target is None:
        return True
    held = world.grasp_locs()
    return all(abs(loc - target) < abs(at - target) for g in holding if (at := held[g]) is not None)


def _first_plan(
    world: World,
    joints: tuple[str, ...],
    ik: IKResult,
    motion: MotionConfig,
    *,
    rng: np.random.Generator | None,
    hold: tuple[str, ...] = (),
) -> tuple[MotionPlan | None, list[str]]:
    """The plan to the first IK solution that has one (solutions come nearest first), and why the others failed;
    with ``motion.all_goals``, one query to all of them, and, if its path fails the finer check, another to the
    rest (a query that finds no path has spent the budget on all of them: that is the end). With ``rng``, each query
    restarts OMPL's generator from a seed drawn from it, so the plans depend on ``rng`` alone; None: the process's
    OMPL sequence goes on."""
    reasons: list[str] = []
    if motion.all_goals and len(ik.solutions) > 1:
        remaining = list(ik.solutions)
        while remaining:
            plan = plan_motion(world, joints, np.array(remaining), config=motion, hold=hold, seed=_ompl_seed(rng))
            if plan.success:
                return plan, reasons
            reasons.append(plan.reason)
            if len(plan.path) == 0:
                break
            remaining.pop(plan.goal)
        return None, reasons
    for q in ik.solutions:
        candidate = plan_motion(world, joints, q, config=motion, hold=hold, seed=_ompl_seed(rng))
        if candidate.success:
            return candidate, reasons
        reasons.append(candidate.reason)
    return None, reasons


def _seeding(cfg: ExecutionConfig, rng: np.random.Generator) -> np.random.Generator | None:
    """The generator motion queries draw their OMPL seeds from (``cfg.seeded_plans``), or None."""
    return rng if cfg.seeded_plans else None


def _ompl_seed(rng: np.random.Generator | None) -> int | None:
    """A seed for one motion query (OMPL's generator takes seed + 1 up to 2**64 - 1), or None without ``rng``."""
    return None if rng is None else int(rng.integers(0, 2**63))
