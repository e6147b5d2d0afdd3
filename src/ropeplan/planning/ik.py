"""Inverse kinematics with mink: several distinct joint solutions that put a tool point at a rope location.

Only the moving arm's joints change; every other degree of freedom (torso, the other arm, fingers, the rope) is
held by mink's ``DofFreezingTask`` as an equality constraint. Joint limits come from ``ConfigurationLimit`` and the
arm keeps ``min_distance`` from the obstacles through ``CollisionAvoidanceLimit``. Position goals only, as in the
paper. Distinct solutions come from restarts at perturbed seeds drawn from the caller's generator.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mink
import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.sim.robot import ENV_BIT, FINGER_BIT, ROBOT_BIT
from ropeplan.sim.world import World
from ropeplan.validation import as_point


@dataclass(frozen=True)
class IKConfig:
    """Attributes: tolerance (m, the paper's ik_tol 0.01), max_iterations per solve, restarts, seed_noise (rad std of
    the perturbed seeds), min_separation (rad, L-inf between kept solutions), n_solutions (stop after this many),
    min_distance (m from obstacles), damping (of the QP)."""

    tolerance: float = 0.005
    max_iterations: int = 300
    restarts: int = 12
    seed_noise: float = 0.8
    min_separation: float = 0.3
    n_solutions: int = 4
    min_distance: float = 0.005
    damping: float = 1e-3


@dataclass(frozen=True)
class IKResult:
    """Attributes: solutions (joint vectors over the solver's joints, nearest to the start first), errors (m, per
    solution), success, reason."""

    solutions: tuple[NDArray[np.float64], ...]
    errors: tuple[float, ...]
    success: bool
    reason: str


def arm_geoms(model: mujoco.MjModel, first_joint: str) -> list[int]:
    """The collision geoms (robot or finger bits) of the bodies moved by ``first_joint`` (the arm's subtree)."""
    root = model.jnt_bodyid[model.joint(first_joint).id]
    bodies = {root}
    for b in range(model.nbody):
        p = b
        while p > 0:
            if p == root:
                bodies.add(b)
                break
            p = model.body_parentid[p]
    return [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] in bodies and model.geom_contype[g] & (ROBOT_BIT | FINGER_BIT)
    ]


def env_geoms(model: mujoco.MjModel) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_contype[g] & ENV_BIT]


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
            mink.CollisionAvoidanceLimit(
                m,
                geom_pairs=[(arm_geoms(m, self.joints[0]), env_geoms(m))],
                minimum_distance_from_collisions=self.config.min_distance,
                collision_detection_distance=0.05,
            ),
        ]
        self.site = m.site(g.tool_site).id

    def _solve(self, q_full: NDArray[np.float64], seed: NDArray[np.float64], target: NDArray[np.float64]):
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
                    [self.task],
                    1.0,
                    solver="daqp",
                    damping=c.damping,
                    limits=self.limits,
                    constraints=[self.freeze],
                )
            except mink.exceptions.NoSolutionFound:
                break  # an infeasible QP (e.g. a start that already violates a limit): this restart failed
            self.configuration.integrate_inplace(v, 1.0)
        err = float(np.linalg.norm(self.configuration.data.site_xpos[self.site] - target))
        return self.configuration.q[self.qadr].copy(), err

    def solve(self, world: World, target: ArrayLike, rng: np.random.Generator) -> IKResult:
        """Distinct arm configurations that put the tool point at ``target`` (3,), from the world's current state."""
        c = self.config
        goal = as_point(target, "target")
        q_full = world.data.qpos.copy()
        start = q_full[self.qadr].copy()
        sols: list[NDArray[np.float64]] = []
        errs: list[float] = []
        best = np.inf
        for k in range(c.restarts):
            seed = start if k == 0 else np.clip(start + rng.normal(0.0, c.seed_noise, len(start)), self.low, self.high)
            q, err = self._solve(q_full, seed, goal)
            best = min(best, err)
            if err < c.tolerance and all(np.abs(q - s).max() > c.min_separation for s in sols):
                sols.append(q)
                errs.append(err)
                if len(sols) >= c.n_solutions:
                    break
        if not sols:
            return IKResult((), (), False, f"no IK solution within {c.tolerance} m (closest {best:.3f} m)")
        # nearest to the current configuration first: the shortest motions
        order = np.argsort([np.abs(s - start).sum() for s in sols])
        return IKResult(tuple(sols[i] for i in order), tuple(errs[i] for i in order), True, "ok")
