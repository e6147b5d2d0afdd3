"""Does a skeleton split a trial's states into the same signature classes as the scene's own (``ropeplan skeleton
--check``)?

The states are the trial's start state and the simulated end states of the grasp changes that one PlanGrasp call
samples from it (release, IK and motion, grasp, settle): states of the kind the planner compares signatures of.
Two skeletons agree on them when two states share a G_L-signature under one exactly when they do under the other
(:func:`ropeplan.topology.class_disagreement`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ropeplan.planning.execution import ExecutionConfig
from ropeplan.planning.simulate import simulate_candidate
from ropeplan.planning.strategies import sample_candidates
from ropeplan.sim.world import World
from ropeplan.topology import GLSignature, Skeleton, class_disagreement


@dataclass(frozen=True)
class SkeletonCheck:
    """The outcome of :func:`check_skeleton`.

    Attributes:
        agree: whether the two skeletons split the states into the same classes.
        states: how many states were compared (the start and each feasible candidate's end state).
        classes_scene: classes under the scene's skeleton; classes_other: under the other one.
        reason: a sentence saying why they agree or, naming two states, where they do not.
        seconds: wall time of the check.
    """

    agree: bool
    states: int
    classes_scene: int
    classes_other: int
    reason: str
    seconds: float


def check_skeleton(
    world: World,
    skeleton: Skeleton,
    *,
    seed: int,
    per_strategy: int = 6,
    config: ExecutionConfig | None = None,
) -> SkeletonCheck:
    """Compare ``skeleton`` with the world's own on its current state and the end states of sampled grasp changes.

    Args:
        world: a trial's world in its start state (it is returned to that state).
        skeleton: the skeleton to compare with ``world.skeleton``.
        seed: seeds the candidates' locs and their simulation.
        per_strategy: locs sampled per grasp strategy (PlanGrasp's is 17; fewer is faster).
        config: how candidates are executed (default: PlanGrasp's).
    """
    t0 = time.perf_counter()
    if isinstance(per_strategy, bool) or not isinstance(per_strategy, int) or per_strategy < 1:
        raise ValueError(f"per_strategy: expected a positive integer, got {per_strategy!r}")
    start = world.snapshot()
    rng = np.random.default_rng(seed)
    keypoint = world.scene.keypoint_loc
    candidates = sample_candidates(world.grasp_locs(), keypoint, per_strategy=per_strategy, rng=rng)
    seeds = rng.integers(0, 2**62, size=len(candidates))
    ours: list[GLSignature] = [world.signature()]
    other: list[GLSignature] = [world.signature(skeleton)]
    labels = ["the start state"]
    try:
        for k, (cand, s) in enumerate(zip(candidates, seeds, strict=True)):
            result = simulate_candidate(
                world, start, cand, rng=np.random.default_rng(int(s)), config=config or ExecutionConfig()
            )
            if result.feasible:
                ours.append(world.signature())
                other.append(world.signature(skeleton))
                labels.append(f"candidate {k} ({dict(cand.locs)})")
    finally:
        world.restore(start)
    bad = class_disagreement(ours, other)
    if bad is None:
        reason = f"the same {len(set(ours))} classes on {len(ours)} states"
    else:
        i, j = bad
        together = "share" if ours[i] == ours[j] else "do not share"
        reason = (
            f"{labels[i]} and {labels[j]} {together} a signature under the scene's skeleton ({ours[i]}, {ours[j]}) "
            f"but not under the other ({other[i]}, {other[j]})"
            if together == "share"
            else f"{labels[i]} and {labels[j]} have different signatures under the scene's skeleton ({ours[i]}, "
            f"{ours[j]}) but the same under the other ({other[i]})"
        )
    return SkeletonCheck(
        agree=bad is None,
        states=len(ours),
        classes_scene=len(set(ours)),
        classes_other=len(set(other)),
        reason=reason,
        seconds=time.perf_counter() - t0,
    )


__all__ = ["SkeletonCheck", "check_skeleton"]
