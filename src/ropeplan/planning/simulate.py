"""Simulating a grasp candidate from a snapshot, and the TAMP baseline's look-ahead after it: shared by PlanGrasp's
serial path and its worker processes (:mod:`ropeplan.planning.candidate_pool`)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ropeplan.control import MPPI, GraspGoal, MPPIConfig, RolloutBackend
from ropeplan.control.costs import point_reaching_cost, threading_cost
from ropeplan.control.step import mpc_step
from ropeplan.planning.execution import ExecutionConfig, execute_grasp, release
from ropeplan.planning.failures import Failure
from ropeplan.planning.grasp_cost import CandidateResult, CandidateStatus
from ropeplan.planning.strategies import GraspCandidate, Strategy
from ropeplan.sim.world import Snapshot, World
from ropeplan.timing import phase


class MotionFrames:
    """A step observer that keeps the world's state every ``every`` simulated seconds."""

    def __init__(self, every: float) -> None:
        self.every, self.next = every, -np.inf
        self.states: list[Snapshot] = []

    def __call__(self, world: World) -> None:
        if world.data.time >= self.next:
            self.states.append(world.snapshot())
            self.next = world.data.time + self.every


@phase("candidate_execution")
def simulate_candidate(
    world: World,
    start: Snapshot,
    candidate: GraspCandidate,
    *,
    rng: np.random.Generator,
    config: ExecutionConfig,
    frames_every: float = 0.0,
) -> CandidateResult:
    """Run a candidate from ``start`` in ``world`` (which is left in the candidate's end state); with
    ``frames_every`` > 0, the result keeps the state every that many simulated seconds (``motion``)."""
    world.restore(start)
    t0 = world.data.time
    frames = MotionFrames(frames_every) if frames_every > 0 else None
    if frames is not None:
        world.step_observers.append(frames)
    try:
        result = _simulate(world, candidate, rng, config, t0)
    finally:
        if frames is not None:
            world.step_observers.remove(frames)
    if frames is not None and result.feasible:
        result = dataclasses.replace(result, motion=tuple(frames.states))
    return result


def _simulate(
    world: World, candidate: GraspCandidate, rng: np.random.Generator, config: ExecutionConfig, t0: float
) -> CandidateResult:
    def failed(failure: Failure) -> CandidateResult:
        return CandidateResult(candidate, False, str(failure), None, None, world.data.time - t0, failure=failure)

    letting_go = [g for g in candidate.releasing if candidate.strategy[g] is Strategy.RELEASE]
    if not candidate.handover:
        for g in letting_go:
            if (failure := release(world, g, config)) is not None:
                return failed(failure)
    for g in candidate.moving:
        loc = candidate.locs[g]
        assert loc is not None
        outcome = execute_grasp(world, g, loc, rng=rng, config=config)
        if outcome.failure is not None:
            return failed(outcome.failure)
    if candidate.handover:
        for g in letting_go:
            if (failure := release(world, g, config)) is not None:
                return failed(failure)
    return CandidateResult(
        candidate, True, CandidateStatus.FEASIBLE, world.snapshot(), world.signature(), world.data.time - t0
    )


def lookahead(
    world: World,
    *,
    horizon: int,
    mppi: MPPIConfig,
    backend: RolloutBackend,
    fixture: str | None = None,
    grasp_dynamics: bool = True,
) -> float:
    """Run ``horizon`` MPPI steps with the current grasps (executed in ``world``) and return the keypoint's final
    distance to the target: the TAMP baseline's evaluation of a candidate (facts 8.5). The target is the scene's goal,
    or with ``fixture`` the centre of that obstacle loop, approached with the threading cost (facts 8.6).
    ``grasp_dynamics``: as for :func:`~ropeplan.control.step.mpc_step` (the TAMP baseline's look-ahead has them;
    the threading loop itself has none)."""
    scene = world.scene
    held = GraspGoal(dict(world.grasp_locs()))
    if fixture is None:
        goal = np.asarray(scene.goal_point, dtype=float)
        cost = point_reaching_cost(
            goal_point=goal, keypoint_loc=scene.keypoint_loc, grippers=world.robot.grippers, grasp_goal=held
        )
    else:
        if fixture not in world.skeleton:
            raise ValueError(f"fixture: unknown obstacle loop {fixture!r}; known are {list(world.skeleton)}")
        goal = world.skeleton[fixture].mean(axis=0)
        cost = threading_cost(
            skeleton=world.skeleton,
            fixture=fixture,
            keypoint_loc=scene.keypoint_loc,
            grippers=world.robot.grippers,
            grasp_goal=held,
        )
    controller = MPPI.for_world(world, mppi)
    for _ in range(horizon):
        if not mpc_step(world, controller, cost, backend, grasp_dynamics=grasp_dynamics).stepped:
            return float("inf")
    return float(np.linalg.norm(world.keypoint() - goal))


__all__ = ["MotionFrames", "lookahead", "simulate_candidate"]
