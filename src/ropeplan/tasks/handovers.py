"""Threading's hand-over candidates: the grasp changes Alg. 2's planners simulate (facts 8.6)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ropeplan.planning.strategies import GraspCandidate, Strategy


def threading_candidates(
    current: Mapping[str, float | None],
    keypoint_loc: float,
    *,
    n: int,
    std: float,
    rng: np.random.Generator,
    first: float = 1.0,
) -> list[GraspCandidate]:
    """The threading planner's alternating single-gripper grasps (facts 8.6): the free gripper grasps and the
    grasping one lets go (a hand-over); with no gripper grasping, every gripper grasps the same loc. ``n`` locs:
    ``first`` (the tip, 1.0, for the planners that sample; Wang et al.'s single grasp names its own loc), then
    N(keypoint_loc, std) reflected into [0, 1].

    Raises:
        ValueError: if every gripper holds the rope (there is no free gripper to hand over to).
    """
    if n < 1:
        raise ValueError(f"n: expected at least one candidate, got {n}")
    free = [g for g, loc in current.items() if loc is None]
    holding = [g for g, loc in current.items() if loc is not None]
    if not free:
        raise ValueError(f"current: every gripper holds the rope ({dict(current)}); a hand-over needs a free one")
    locs = [first] + [_reflect(float(x)) for x in rng.normal(keypoint_loc, std, size=n - 1)]
    out = []
    for loc in locs:
        if holding:
            strategy = {g: (Strategy.RELEASE if g in holding else Strategy.STAY) for g in current}
            strategy[free[0]] = Strategy.GRASP
            after = {g: None for g in current} | {free[0]: loc}
            out.append(GraspCandidate(strategy, after, handover=True))
        else:
            out.append(GraspCandidate(dict.fromkeys(current, Strategy.GRASP), dict.fromkeys(current, loc)))
    return out


def _reflect(x: float) -> float:
    """Reflect into [0, 1] (x > 1 -> 2 - x, x < 0 -> -x), clipping what is still outside."""
    if x > 1.0:
        x = 2.0 - x
    if x < 0.0:
        x = -x
    return min(max(x, 0.0), 1.0)


__all__ = ["threading_candidates"]
