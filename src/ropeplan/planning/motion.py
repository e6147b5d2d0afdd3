"""Collision-free arm motion with OMPL (RRTConnect) in the joint space of the moving arm, checked with MuJoCo.

The validity checker works on a private copy of the model whose collision bits are rewritten so that MuJoCo's
collision pass only produces pairs between the moving arm's geoms and the environment's, with the arm geoms'
margin set to the required clearance; a state is valid when no such contact is closer than the clearance. The rope
is not an obstacle, as in the paper: the arm may pass through it (it is soft and gets pushed aside in the
simulation), and treating it as rigid would make most grasps on it unreachable. The other arm and the torso are
not checked against the moving arm either (the scenes' grasps are one arm at a time and the arms work on
different sides); the robot model has no self-collision.

OMPL's random generator is global: :func:`seed_ompl` must run before the first planner is built in a process, and
then the sequence of plans in that process is reproducible. Planning and simplification stop at a budget of
validity checks, not at a wall-clock limit, so a plan does not depend on how fast or how loaded the machine is (a
query that succeeds on a quiet machine would otherwise return "Approximate solution" beside a running benchmark).
A wall-clock limit stays as a guard against a pathologically slow checker; at the defaults it does not bind.
"""

from __future__ import annotations

import copy
import itertools
import time
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.planning.ik import arm_geoms
from ropeplan.sim.robot import ENV_BIT, ROBOT_BIT
from ropeplan.sim.world import World

_seeded: int | None = None


def seed_ompl(seed: int) -> bool:
    """Seed OMPL's global generator (only possible once per process, before any planner exists).

    Returns whether the seed took effect (False when OMPL was already seeded, with this or another value).
    """
    global _seeded
    from ompl import util as ou

    if _seeded is not None:
        return _seeded == seed
    ou.setLogLevel(ou.LOG_WARN)
    ou.RNG.setSeed(int(seed) + 1)  # OMPL rejects 0
    _seeded = int(seed)
    return True


@dataclass(frozen=True)
class MotionConfig:
    """Attributes: max_checks (validity checks RRTConnect may spend on one plan: 60,000 is about 2 s of checking on
    a 2-core VM, where the hardest successful plans of a trial took 26,000), simplify_checks (the same for the path
    simplification), time_limit (s, a wall-clock guard on solving and on simplifying; binding only for a checker
    far slower than MuJoCo's), resolution (rad between collision checks along motions), clearance (m), waypoints
    (states of the returned path after interpolation), planner_range (rad, RRTConnect's step; OMPL's default of a
    fifth of the space's extent, ~5 rad here, made hard queries 10x slower), check_resolution (rad, the finer
    re-check of the final path), start_fix_tries / start_fix_seed (a start in collision is replaced by the first
    clear one of this many 2-degree perturbations, as the authors do)."""

    max_checks: int = 60_000
    simplify_checks: int = 15_000
    time_limit: float = 60.0
    resolution: float = 0.02
    clearance: float = 0.005
    waypoints: int = 12
    planner_range: float = 0.5
    start_fix_tries: int = 100
    start_fix_seed: int = 0
    check_resolution: float = 0.005

    def __post_init__(self) -> None:
        for name in ("max_checks", "simplify_checks", "waypoints"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}: expected a positive count, got {getattr(self, name)}")
        for name in ("time_limit", "resolution", "planner_range", "check_resolution"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: expected a positive value, got {getattr(self, name)}")
        if not self.clearance >= 0:
            raise ValueError(f"clearance: expected a non-negative distance, got {self.clearance}")


@dataclass(frozen=True)
class MotionPlan:
    """Attributes: success, reason, joints, path ((N, J) waypoints, start to goal), planning_time (s), checks
    (validity checks spent, planning and simplification; the finer re-check not included)."""

    success: bool
    reason: str
    joints: tuple[str, ...]
    path: NDArray[np.float64]
    planning_time: float
    checks: int = 0


class ArmCollisionChecker:
    """Is a configuration of ``joints`` clear of the obstacles, with the rest of the world frozen at its current
    state? The geoms checked are those the joints move (the subtree of the first joint's body)."""

    def __init__(self, world: World, joints: tuple[str, ...], clearance: float) -> None:
        m = world.model
        self.model = copy.copy(m)
        mm = self.model
        env = (m.geom_contype & ENV_BIT).astype(bool)
        arm = np.zeros(m.ngeom, dtype=bool)
        arm[arm_geoms(m, joints[0])] = True
        mm.geom_contype[:] = 0
        mm.geom_conaffinity[:] = 0
        mm.geom_contype[env], mm.geom_conaffinity[env] = ENV_BIT, ROBOT_BIT
        mm.geom_contype[arm], mm.geom_conaffinity[arm] = ROBOT_BIT, 0
        mm.geom_margin[:] = 0.0
        mm.geom_gap[:] = 0.0
        mm.geom_margin[arm] = clearance
        self.clearance = clearance
        self.data = mujoco.MjData(mm)
        self.data.qpos[:] = world.data.qpos
        jids = [m.joint(j).id for j in joints]
        self.qadr = m.jnt_qposadr[jids]
        self.low, self.high = m.jnt_range[jids].T
        self.checks = 0

    def valid(self, q: NDArray[np.float64]) -> bool:
        self.checks += 1
        if np.any(q < self.low) or np.any(q > self.high):
            return False
        d = self.data
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_collision(self.model, d)
        return not d.ncon or float(d.contact.dist[: d.ncon].min()) >= self.clearance

    def path_valid(self, path: NDArray[np.float64], resolution: float) -> bool:
        """Re-check a path by linear interpolation at ``resolution`` rad."""
        for a, b in itertools.pairwise(path):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / resolution)))
            for t in np.linspace(0.0, 1.0, n + 1):
                if not self.valid(a + t * (b - a)):
                    return False
        return True


def plan_motion(
    world: World, joints: tuple[str, ...], goal: ArrayLike, *, config: MotionConfig | None = None
) -> MotionPlan:
    """RRTConnect for ``joints`` from their current angles to ``goal``, simplified and re-checked finer.

    Failures (invalid start or goal, no path in time, a path that fails the finer check) are reported in the
    result, not raised.
    """
    from ompl import base as ob
    from ompl import geometric as og

    cfg = config or MotionConfig()
    joints = tuple(joints)
    checker = ArmCollisionChecker(world, tuple(joints), cfg.clearance)
    start = world.data.qpos[checker.qadr].copy()
    q_goal = np.asarray(goal, dtype=np.float64)
    n = len(start)
    if q_goal.shape != (n,) or not np.all(np.isfinite(q_goal)):
        raise ValueError(f"goal: expected a finite ({n},) joint vector, got shape {q_goal.shape}")
    t0 = time.perf_counter()
    empty = np.zeros((0, n))
    prefix = [start]
    if not checker.valid(start):
        # the authors' fix: a slightly perturbed start (within 2 degrees) that is clear; the path begins there
        rng = np.random.default_rng(cfg.start_fix_seed)
        for _ in range(cfg.start_fix_tries):
            trial = np.clip(start + rng.uniform(-1, 1, n) * np.deg2rad(2.0), checker.low, checker.high)
            if checker.valid(trial):
                start = trial
                prefix = [prefix[0], trial]
                break
        else:
            return MotionPlan(False, "start configuration in collision", joints, empty, 0.0)
    if not checker.valid(q_goal):
        return MotionPlan(False, "goal configuration in collision or out of range", joints, empty, 0.0)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(checker.low[i]))
        bounds.setHigh(i, float(checker.high[i]))
    space.setBounds(bounds)
    space.setLongestValidSegmentFraction(cfg.resolution / space.getMaximumExtent())
    setup = og.SimpleSetup(space)
    buf = np.empty(n)

    def is_valid(state) -> bool:
        for i in range(n):
            buf[i] = state[i]
        return checker.valid(buf)

    setup.setStateValidityChecker(is_valid)
    s, g = space.allocState(), space.allocState()
    for i in range(n):
        s[i], g[i] = float(start[i]), float(q_goal[i])
    setup.setStartAndGoalStates(s, g)
    planner = og.RRTConnect(setup.getSpaceInformation())
    planner.setRange(cfg.planner_range)
    setup.setPlanner(planner)
    checker.checks = 0
    status = setup.solve(_check_budget(ob, checker, cfg.max_checks, cfg.time_limit))
    if status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
        elapsed = time.perf_counter() - t0
        return MotionPlan(False, f"no path: {status.asString()}", joints, empty, elapsed, checker.checks)
    setup.simplifySolution(_check_budget(ob, checker, checker.checks + cfg.simplify_checks, cfg.time_limit))
    checks = checker.checks
    path = setup.getSolutionPath()
    path.interpolate(max(cfg.waypoints, path.getStateCount()))
    waypoints = np.array([[st[i] for i in range(n)] for st in path.getStates()])
    clear = checker.path_valid(waypoints, cfg.check_resolution)  # the planned part, from the clear start
    if len(prefix) > 1:
        waypoints = np.vstack([prefix[0], waypoints])
    elapsed = time.perf_counter() - t0
    if not clear:
        return MotionPlan(False, "path collides at the finer check", joints, waypoints, elapsed, checks)
    return MotionPlan(True, "ok", joints, waypoints, elapsed, checks)


def _check_budget(ob, checker: ArmCollisionChecker, until: int, time_limit: float):
    """Stop when ``checker`` has made ``until`` validity checks, or (a guard) after ``time_limit`` seconds."""
    budget = ob.PlannerTerminationCondition(lambda: checker.checks >= until)
    return ob.plannerOrTerminationCondition(budget, ob.timedPlannerTerminationCondition(time_limit))
