"""Collision-free arm motion with OMPL (RRTConnect) in the joint space of the moving arm, checked with MuJoCo.

The validity checker works on a private copy of the model whose collision bits are rewritten so that MuJoCo's
collision pass only produces pairs between the moving arm's geoms and the environment's, with the arm geoms'
margin set to the required clearance; a state is valid when no such contact is closer than the clearance. The rope
is not an obstacle, as in the paper: the arm may pass through it (it is soft and gets pushed aside in the
simulation), and treating it as rigid would make most grasps on it unreachable. The other arm and the torso are
not checked against the moving arm either (the scenes' grasps are one arm at a time and the arms work on
different sides); the robot model has no self-collision.

OMPL's random generator is global: :func:`seed_ompl` must run before the first planner is built in a process, and
then the sequence of plans in that process is reproducible.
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
    """Attributes: time_limit (s per plan), resolution (rad between collision checks along motions), clearance (m),
    simplify_time (s), waypoints (states of the returned path after interpolation), planner_range (rad, RRTConnect's
    step; OMPL's default of a fifth of the space's extent, ~5 rad here, made hard queries 10x slower),
    check_resolution (rad, the finer re-check of the final path), start_fix_tries / start_fix_seed (a start in
    collision is replaced by the first clear one of this many 2-degree perturbations, as the authors do)."""

    time_limit: float = 2.0
    resolution: float = 0.02
    clearance: float = 0.005
    simplify_time: float = 0.5
    waypoints: int = 12
    planner_range: float = 0.5
    start_fix_tries: int = 100
    start_fix_seed: int = 0
    check_resolution: float = 0.005


@dataclass(frozen=True)
class MotionPlan:
    """Attributes: success, reason, joints, path ((N, J) waypoints, start to goal), planning_time (s)."""

    success: bool
    reason: str
    joints: tuple[str, ...]
    path: NDArray[np.float64]
    planning_time: float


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
    status = setup.solve(cfg.time_limit)
    if status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
        return MotionPlan(False, f"no path: {status.asString()}", joints, empty, time.perf_counter() - t0)
    setup.simplifySolution(cfg.simplify_time)
    path = setup.getSolutionPath()
    path.interpolate(max(cfg.waypoints, path.getStateCount()))
    waypoints = np.array([[st[i] for i in range(n)] for st in path.getStates()])
    clear = checker.path_valid(waypoints, cfg.check_resolution)  # the planned part, from the clear start
    if len(prefix) > 1:
        waypoints = np.vstack([prefix[0], waypoints])
    if not clear:
        return MotionPlan(False, "path collides at the finer check", joints, waypoints, time.perf_counter() - t0)
    return MotionPlan(True, "ok", joints, waypoints, time.perf_counter() - t0)
