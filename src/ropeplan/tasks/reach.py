"""The reaching skill: MPPI with the current grasp until the keypoint reaches the goal, the controller is trapped,
or a step limit (the inner loop of the paper's Alg. 1, without regrasping)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from ropeplan.control import MPPI, GraspGoal, MPPIConfig, MujocoRollout, RolloutBackend, TrapConfig, TrapDetector
from ropeplan.control.costs import point_reaching_cost
from ropeplan.control.step import mpc_step
from ropeplan.sim.world import World
from ropeplan.validation import check_fields


@dataclass(frozen=True)
class ReachConfig:
    """Attributes: max_steps (MPPI commands; None = the scene's iteration limit), stop_when_trapped, the MPPI and
    trap-detector configurations."""

    max_steps: int | None = None
    stop_when_trapped: bool = True
    mppi: MPPIConfig = field(default_factory=MPPIConfig)
    trap: TrapConfig = field(default_factory=TrapConfig)

    def __post_init__(self) -> None:
        if self.max_steps is not None:
            check_fields(self, counts=("max_steps",))


@dataclass(frozen=True)
class StepReport:
    """What one executed MPPI step did."""

    step: int
    distance: float
    cost: float
    duration: float
    mpc_time: float
    trap_fraction: float | None
    terms: dict[str, float]


class ReachEnd(StrEnum):
    """How a reach ended (:attr:`ReachResult.end`)."""

    REACHED = "reached"
    TRAPPED = "trapped"
    STEP_LIMIT = "step limit"
    UNSTABLE = "unstable"


@dataclass(frozen=True)
class ReachResult:
    """How a reach ended: ``end``, and ``reason``, its text (``"reached"``, ``"trapped"``, ``"step limit"`` or
    ``"unstable: ..."`` with the world's instability)."""

    success: bool
    reason: str
    steps: int
    distance: float
    sim_time: float
    wall_time: float
    mpc_times: tuple[float, ...]
    distances: tuple[float, ...]
    end: ReachEnd = ReachEnd.STEP_LIMIT

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")


def reach(
    world: World,
    *,
    config: ReachConfig | None = None,
    grasp_goal: GraspGoal | None = None,
    backend: RolloutBackend | None = None,
    on_step: Callable[[StepReport], None] | None = None,
) -> ReachResult:
    """Run MPPI on ``world`` towards its scene's goal with the current grasps.

    Args:
        world: the world, in the state to start from (it is advanced).
        config: limits and controller settings.
        grasp_goal: the grasps MPPI should hold (default: those held now).
        backend: rollouts (default: a new :class:`MujocoRollout` on all cores, closed at the end).
        on_step: called after every executed step (progress display, video frames).
    """
    cfg = config or ReachConfig()
    scene = world.scene
    goal = np.asarray(scene.goal_point, dtype=float)
    held = GraspGoal(dict(world.grasp_locs())) if grasp_goal is None else grasp_goal
    cost = point_reaching_cost(
        goal_point=goal, keypoint_loc=scene.keypoint_loc, grippers=world.robot.grippers, grasp_goal=held
    )
    mppi = MPPI.for_world(world, cfg.mppi)
    trap = TrapDetector(cfg.trap)
    own_backend = backend is None
    rollouts = backend or MujocoRollout()
    max_steps = scene.max_iterations if cfg.max_steps is None else cfg.max_steps
    t_start, sim_start = time.perf_counter(), world.data.time
    mpc_times: list[float] = []
    distances = [float(np.linalg.norm(world.keypoint() - goal))]
    end, reason = ReachEnd.STEP_LIMIT, str(ReachEnd.STEP_LIMIT)
    try:
        for step in range(1, max_steps + 1):
            if distances[-1] < scene.goal_radius:
                end = ReachEnd.REACHED
                break
            done = mpc_step(world, mppi, cost, rollouts)
            command = done.command
            mpc_times.append(done.mpc_time)
            if not done.stepped:
                end, reason = ReachEnd.UNSTABLE, f"{ReachEnd.UNSTABLE}: {world.instability}"
                break
            trapped = trap.update(world.trap_state())
            distances.append(float(np.linalg.norm(world.keypoint() - goal)))
            if on_step is not None:
                on_step(
                    StepReport(
                        step, distances[-1], command.cost, command.duration, mpc_times[-1], trap.fraction, command.terms
                    )
                )
            if trapped and cfg.stop_when_trapped and distances[-1] >= scene.goal_radius:
                end = ReachEnd.TRAPPED
                break
        else:
            if distances[-1] < scene.goal_radius:
                end = ReachEnd.REACHED
    finally:
        if own_backend:
            rollouts.close()
    return ReachResult(
        success=end is ReachEnd.REACHED,
        reason=reason if end is ReachEnd.UNSTABLE else str(end),
        steps=len(mpc_times),
        distance=distances[-1],
        sim_time=world.data.time - sim_start,
        wall_time=time.perf_counter() - t_start,
        mpc_times=tuple(mpc_times),
        distances=tuple(distances),
        end=end,
    )


__all__ = ["ReachConfig", "ReachEnd", "ReachResult", "StepReport", "reach"]
