"""Inverse kinematics with mink: several distinct joint solutions that put a tool point at a rope location.

:class:`ArmIK` (the paper's planner): only the moving arm's joints change; every other degree of freedom (torso,
the other arm, fingers, the rope) is held by mink's ``DofFreezingTask`` as an equality constraint. Joint limits
come from ``ConfigurationLimit``, the arm keeps ``min_distance`` from the obstacles and ``self_distance`` from the
robot's other parts through ``CollisionAvoidanceLimit``s, and each QP step is bounded by ``max_step``. Position
goals only, as in the paper. Distinct solutions come from restarts at perturbed seeds drawn from the caller's
generator.

:class:`WholeBodyIK`: the torso and both arms, with every gripper that holds the rope kept at its pose by an
equality constraint, and self-collision among the limits (for a hand-over the free arm alone often cannot reach).
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
from dataclasses import dataclass

import mink
import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.planning.collision import env_geoms, moved_geoms, planning_model, self_collision_pairs, subtree_bodies
from ropeplan.planning.hold import ToolPose
from ropeplan.sim.world import World
from ropeplan.timing import phase
from ropeplan.validation import as_point, check_fields


@dataclass(frozen=True)
class IKConfig:
    """Attributes: tolerance (m, the paper's ik_tol 0.01), max_iterations per solve, restarts, seed_noise (rad std of
    the perturbed seeds), min_separation (rad, L-inf between kept solutions), n_solutions (stop after this many),
    min_distance (m from obstacles), self_distance (m between the robot's parts: mink's linearised limit lets a
    solution end a few millimetres inside it, and the motion checker refuses what is closer than its 2 mm
    clearance), damping (of the QP),
    max_step (rad per joint and iteration: mink's collision limits only see pairs within 5 cm of the current
    iterate, and unbounded QP steps jumped through obstacles: on six Untangle and twelve Threading queries, 37 of 48
    solutions were collision-free with 0.1 rad, and on Untangle seed 0 loc 0.2 none of 4 without it),
    give_up_after / give_up_distance (stop after this many restarts when none has come closer than this: a target
    centimetres out of reach costs the 12 restarts 0.5 s each time, and another seed has not been seen to find it);
    a target beyond the chain's reach sphere fails at once; for
    :class:`WholeBodyIK`: posture_cost (per joint, of the task that keeps the joints near their start),
    hold_accuracy (m) and hold_angle (rad): how far a held tool may end from its pose for a solution to count,
    whole_body_solutions (its n_solutions: each solution costs about 0.1 s of 16-joint QPs, and on Threading seed
    10's hand-overs the first or second always had a constrained plan)."""

    tolerance: float = 0.005
    max_iterations: int = 300
    restarts: int = 12
    seed_noise: float = 0.8
    min_separation: float = 0.3
    n_solutions: int = 4
    min_distance: float = 0.005
    self_distance: float = 0.01
    damping: float = 1e-3
    posture_cost: float = 0.01
    hold_accuracy: float = 0.002
    hold_angle: float = float(np.deg2rad(1.0))
    max_step: float = 0.1
    give_up_after: int = 4
    give_up_distance: float = 0.02
    whole_body_solutions: int = 2

    def __post_init__(self) -> None:
        check_fields(
            self,
            positive=("tolerance", "damping", "max_step", "give_up_distance", "hold_accuracy", "hold_angle"),
            non_negative=("seed_noise", "min_separation", "min_distance", "self_distance", "posture_cost"),
            counts=("max_iterations", "n_solutions", "whole_body_solutions"),
            non_negative_counts=("restarts", "give_up_after"),
        )


@dataclass(frozen=True)
class IKResult:
    """Attributes: solutions (joint vectors over the solver's joints, nearest to the start first), errors (m, per
    solution), success, reason, closest (m: the nearest any restart brought the tool to the target; for a target
    beyond the chain's reach sphere, the distance by which it lies outside, a lower bound)."""

    solutions: tuple[NDArray[np.float64], ...]
    errors: tuple[float, ...]
    success: bool
    reason: str
    closest: float = 0.0


def planning_joints(world: World, gripper: str, *, with_torso: bool) -> tuple[str, ...]:
    """The joints that move ``gripper``'s tool: its arm's, preceded by the torso's when ``with_torso`` (the paper's
    planning groups: the torso moves only when no other gripper holds the rope)."""
    g = world.robot.gripper(gripper)
    return (*world.robot.torso_joints, *g.arm_joints) if with_torso else g.arm_joints


class ArmIK:
    """IK for one gripper's tool over ``joints`` (default: its arm), built once and reused for every target."""

    def __init__(
        self, world: World, gripper: str, config: IKConfig | None = None, *, joints: tuple[str, ...] | None = None
    ) -> None:
        self.config = config or IKConfig()
        m = world.model
        g = world.robot.gripper(gripper)
        self.gripper = g
        self.joints = joints or g.arm_joints
        self.model = m
        jids = [m.joint(j).id for j in self.joints]
        self._jids = jids
        self.qadr = m.jnt_qposadr[jids]
        self.low, self.high = m.jnt_range[jids].T
        arm_dofs = set(m.jnt_dofadr[jids].tolist())
        self.configuration = mink.Configuration(m)
        self.freeze = mink.DofFreezingTask(m, dof_indices=[i for i in range(m.nv) if i not in arm_dofs])
        self.task = mink.FrameTask(g.tool_site, "site", position_cost=1.0, orientation_cost=0.0)
        # joint limits on the planning joints only: a frozen joint a hair outside its range (MuJoCo's limits are
        # soft) would otherwise make every QP infeasible
        limited = copy.copy(m)
        limited.jnt_limited[:] = 0
        limited.jnt_limited[jids] = m.jnt_limited[jids]
        self.limits = [
            mink.ConfigurationLimit(limited),
            _obstacle_limit(m, moved_geoms(m, self.joints[:1]), self.config.min_distance),
            *_self_limit(world, moved_geoms(m, self.joints), self.config.self_distance),
            mink.VelocityLimit(m, dict.fromkeys(self.joints, self.config.max_step)),
        ]
        self.site = m.site(g.tool_site).id
        self.n_solutions = self.config.n_solutions
        self.tasks: list = [self.task]
        self.constraints: list = [self.freeze]
        self.seed_mask = np.ones(len(self.joints))

    def _solve(
        self, q_full: NDArray[np.float64], seed: NDArray[np.float64], target: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], float]:
        c = self.config
        q = q_full.copy()
        q[self.qadr] = seed
        self.configuration.update(q)
        self.task.set_target(mink.SE3.from_translation(target))
        best_err, stalled = np.inf, 0
        for _ in range(c.max_iterations):
            err = float(np.linalg.norm(self.configuration.data.site_xpos[self.site] - target))
            if err < c.tolerance:
                break
            stalled = stalled + 1 if best_err - err < 1e-5 else 0
            best_err = min(best_err, err)
            if stalled > 20:
                break
            try:
                v = mink.solve_ik(
                    self.configuration,
                    self.tasks,
                    1.0,
                    solver="daqp",
                    damping=c.damping,
                    limits=self.limits,
                    constraints=self.constraints,
                )
            except mink.exceptions.NoSolutionFound:
                break  # an infeasible QP (e.g. a start that already violates a limit): this restart failed
            self.configuration.integrate_inplace(v, 1.0)
        err = float(np.linalg.norm(self.configuration.data.site_xpos[self.site] - target))
        return self.configuration.q[self.qadr].copy(), err

    @phase("ik")
    def solve(self, world: World, target: ArrayLike, rng: np.random.Generator) -> IKResult:
        """Distinct arm configurations that put the tool point at ``target`` (3,), from the world's current state."""
        c = self.config
        goal = as_point(target, "target")
        beyond = self.beyond_reach(world, goal)
        if beyond > 0.0:
            reason = f"no IK solution: the target is {beyond:.3f} m beyond the arm's reach"
            return IKResult((), (), False, reason, beyond + c.tolerance)
        q_full = world.data.qpos.copy()
        start = q_full[self.qadr].copy()
        self._prepare(world, start)
        sols: list[NDArray[np.float64]] = []
        errs: list[float] = []
        best = np.inf
        for k in range(c.restarts):
            if not sols and k >= c.give_up_after and best > c.give_up_distance:
                break  # every restart so far ended centimetres away: more seeds seldom help
            if k == 0:
                seed = start
            else:
                noise = rng.normal(0.0, c.seed_noise, len(start)) * self.seed_mask
                seed = np.clip(start + noise, self.low, self.high)
            q, err = self._solve(q_full, seed, goal)
            best = min(best, err)
            if err < c.tolerance and self._keeps_holds() and all(np.abs(q - s).max() > c.min_separation for s in sols):
                sols.append(q)
                errs.append(err)
                if len(sols) >= self.n_solutions:
                    break
        if not sols:
            return IKResult((), (), False, f"no IK solution within {c.tolerance} m (closest {best:.3f} m)", best)
        # nearest to the current configuration first: the shortest motions
        order = np.argsort([np.abs(s - start).sum() for s in sols])
        return IKResult(tuple(sols[i] for i in order), tuple(errs[i] for i in order), True, "ok", min(errs))

    def beyond_reach(self, world: World, target: NDArray[np.float64]) -> float:
        """How far (m) ``target`` lies outside the sphere the tool can reach with the planned joints (0 inside).

        The joints that carry the tool form a chain; the distance between consecutive joint anchors, and from the
        last one to the tool point, does not change as the chain moves, so their sum bounds how far the tool can
        get from the first anchor (which the chain itself does not move)."""
        m, d = self.model, world.data
        site_body = int(m.site_bodyid[self.site])
        chain = [j for j in self._jids if site_body in subtree_bodies(m, int(m.jnt_bodyid[j]))]
        points = [d.xanchor[j] for j in chain] + [d.site_xpos[self.site]]
        reach = sum(float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(points))
        return max(0.0, float(np.linalg.norm(target - points[0])) - reach - self.config.tolerance)

    def _prepare(self, world: World, start: NDArray[np.float64]) -> None:
        """Per-query set-up before the restarts (nothing for one arm)."""

    def _keeps_holds(self) -> bool:
        """Whether the solver's configuration keeps every held tool in place (always, for one arm)."""
        return True


def _obstacle_limit(model: mujoco.MjModel, moved: list[int], distance: float) -> mink.CollisionAvoidanceLimit:
    return mink.CollisionAvoidanceLimit(
        model,
        geom_pairs=[(moved, env_geoms(model))],
        minimum_distance_from_collisions=distance,
        collision_detection_distance=0.05,
    )


def _self_limit(world: World, moved: list[int], distance: float) -> list[mink.CollisionAvoidanceLimit]:
    """The self-collision limit over the robot pairs that ``moved`` geoms take part in (none, or one limit)."""
    pairs = self_collision_pairs(world, moved)
    if not pairs:
        return []
    return [
        mink.CollisionAvoidanceLimit(
            planning_model(world.model),  # mink drops pairs whose collision bits do not match: robot-robot pairs
            geom_pairs=[([a], [b]) for a, b in pairs],
            minimum_distance_from_collisions=distance,
            collision_detection_distance=0.05,
        )
    ]


class WholeBodyIK(ArmIK):
    """IK for a grasp change with the torso and both arms (the paper plans one arm at a time).

    The tasks of each QP step: ``gripper``'s tool point at the target (position cost 1) and a posture task towards
    the start configuration (``posture_cost`` per joint, so that of many solutions the nearest is found); as
    equality constraints, every ``holding`` gripper's tool at its current pose (position and orientation: the rope
    it holds must not be dragged) and every other degree of freedom frozen. Limits: the joints' ranges,
    ``min_distance`` between the moved geoms and the obstacles, ``self_distance`` between the robot's parts
    (:func:`~ropeplan.planning.collision.self_collision_pairs`) and ``max_step``. Restarts perturb only
    ``gripper``'s own arm, so every seed keeps the holds. A solution counts only if the held tools end within
    ``hold_accuracy`` and ``hold_angle`` of their poses.
    """

    def __init__(self, world: World, gripper: str, holding: tuple[str, ...], config: IKConfig | None = None) -> None:
        robot = world.robot
        if not holding:
            raise ValueError("holding: expected at least one gripper that holds the rope (else use ArmIK)")
        if gripper in holding:
            raise ValueError(f"holding: {gripper!r} is the gripper that moves; it cannot also hold")
        arms = [robot.gripper(gripper).arm_joints] + [robot.gripper(h).arm_joints for h in holding]
        joints = (*robot.torso_joints, *(j for arm in arms for j in arm))
        super().__init__(world, gripper, config, joints=joints)
        m = world.model
        c = self.config
        moved = moved_geoms(m, self.joints)
        self.limits = [
            self.limits[0],
            _obstacle_limit(m, moved, c.min_distance),
            *_self_limit(world, moved, c.self_distance),
            mink.VelocityLimit(m, dict.fromkeys(self.joints, c.max_step)),
        ]
        self.n_solutions = c.whole_body_solutions
        self.holding = tuple(holding)
        self.hold_tasks = [
            mink.FrameTask(robot.gripper(h).tool_site, "site", position_cost=1.0, orientation_cost=1.0) for h in holding
        ]
        self.hold_sites = [m.site(robot.gripper(h).tool_site).id for h in holding]
        self.posture = mink.PostureTask(m, cost=c.posture_cost)
        self.tasks = [self.task, self.posture]
        self.constraints = [self.freeze, *self.hold_tasks]
        own = set(robot.gripper(gripper).arm_joints)
        self.seed_mask = np.array([1.0 if j in own else 0.0 for j in self.joints])
        self._hold_poses: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []

    def _prepare(self, world: World, start: NDArray[np.float64]) -> None:
        d = world.data
        self._hold_poses = [(d.site_xpos[s].copy(), d.site_xmat[s].reshape(3, 3).copy()) for s in self.hold_sites]
        for task, (p, r) in zip(self.hold_tasks, self._hold_poses, strict=True):
            task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(r), p))
        self.posture.set_target(world.data.qpos.copy())

    def _keeps_holds(self) -> bool:
        d = self.configuration.data
        for s, (p, r) in zip(self.hold_sites, self._hold_poses, strict=True):
            position, angle = ToolPose(p, r).error(d.site_xpos[s], d.site_xmat[s].reshape(3, 3))
            if position > self.config.hold_accuracy or angle > self.config.hold_angle:
                return False
        return True


@dataclass(frozen=True)
class GoalReach:
    """Whether the robot could bring the rope's keypoint to a goal with the grasps it holds (:func:`goal_reach`).

    Attributes: reachable; closest (per grasping gripper: m between its tool and its target at best, by IK with the
    torso and its arm: the goal, or the point its rope hangs from); slack (per grasping gripper: how far from that
    target its tool may stay with the keypoint still at the goal: the rope between its grasp and the keypoint plus
    the goal's radius, or the goal's radius alone for the hanging target)."""

    reachable: bool
    closest: dict[str, float]
    slack: dict[str, float]


def goal_reach(
    world: World,
    goal: ArrayLike,
    *,
    keypoint_loc: float,
    radius: float,
    hanging: bool = False,
    config: IKConfig | None = None,
    seed: int = 0,
) -> GoalReach:
    """Whether some grasping gripper can bring its tool near enough to ``goal`` for the keypoint to be there.

    For each gripper that holds the rope at loc ``l``, with ``d = |l - keypoint_loc|`` rope lengths between its grasp
    and the keypoint, IK (torso and its arm, obstacles avoided, the rope ignored) brings its tool as near as it can,
    from the current state, to

    - ``goal`` itself (``hanging=False``): the keypoint can be at the goal only if the tool gets within ``d`` plus
      ``radius`` (the goal's) of it;
    - the point ``d`` above ``goal``, against gravity (``hanging=True``): where the tool must be for the rope to hang
      from it with the keypoint at the goal; within ``radius``. A grasp far from the keypoint is then no longer
      "in reach" only because its rope is long: its dangling keypoint cannot be placed (Untangle seed 0: a grasp at
      loc 0.26, 0.74 m of cable from the tip, gets its tool within 3 mm of the goal, but 6.6 cm from the point 0.74 m
      above it, where its arm ends).

    A robot that fails this for every grasp cannot bring the keypoint to the goal with these grasps whatever the rope
    does: its trap comes from reach, not from the rope's topology. (The converse does not hold: a reachable goal may
    still be blocked by the rope.) The IK's restarts draw from a generator of their own (``seed``), so the check does
    not change the caller's random stream.
    """
    target = as_point(goal, "goal")
    config = dataclasses.replace(config or IKConfig(), n_solutions=1)  # one solution answers the question
    length = world.scene.rope.length
    gravity = np.asarray(world.model.opt.gravity, dtype=float)
    up = -gravity / np.linalg.norm(gravity) if np.linalg.norm(gravity) > 0 else np.array([0.0, 0.0, 1.0])
    rng = np.random.default_rng(seed)
    closest, slack = {}, {}
    for name, loc in world.grasp_locs().items():
        if loc is None:
            continue
        rope = abs(loc - keypoint_loc) * length
        solver = ArmIK(world, name, config, joints=planning_joints(world, name, with_torso=True))
        closest[name] = solver.solve(world, target + up * rope if hanging else target, rng).closest
        slack[name] = radius if hanging else rope + radius
    return GoalReach(any(closest[g] <= slack[g] for g in closest), closest, slack)
