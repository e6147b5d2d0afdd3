"""Grasp-change candidates: what each gripper does (STAY, GRASP, MOVE, RELEASE), the paper's validity rules, and
the locs sampled for the moving gripper (facts 8.1); the threading planner's hand-overs (facts 8.6)."""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum

import numpy as np


class Strategy(Enum):
    """What one gripper does in a grasp change."""

    STAY = "stay"
    GRASP = "grasp"
    MOVE = "move"
    RELEASE = "release"


def strategies(grasping: Mapping[str, bool]) -> list[dict[str, Strategy]]:
    """The valid strategy combinations for grippers that do (True) or do not grasp now.

    A grasping gripper may RELEASE, MOVE or STAY; a free one may GRASP or STAY. A combination is valid when at least
    one gripper grasps afterwards, not every gripper stays, and at most one gripper MOVEs or GRASPs. For two
    grippers this gives 2, 3 and 6 combinations with 0, 1 and 2 grasping (the authors' counts).
    """
    names = list(grasping)
    options = [
        (Strategy.RELEASE, Strategy.MOVE, Strategy.STAY) if grasping[n] else (Strategy.GRASP, Strategy.STAY)
        for n in names
    ]
    out = []
    for combo in itertools.product(*options):
        holds_after = any(
            s in (Strategy.MOVE, Strategy.GRASP) or (s is Strategy.STAY and grasping[n])
            for n, s in zip(names, combo, strict=True)
        )
        changing = sum(s in (Strategy.MOVE, Strategy.GRASP) for s in combo)
        if holds_after and changing <= 1 and not all(s is Strategy.STAY for s in combo):
            out.append(dict(zip(names, combo, strict=True)))
    return out


@dataclass(frozen=True)
class GraspCandidate:
    """A strategy per gripper and the locs the grippers hold afterwards (None: free).

    ``handover`` candidates (threading) grasp with the new gripper first and release the old one afterwards, so the
    rope is held throughout; the others release first (point reaching).
    """

    strategy: Mapping[str, Strategy]
    locs: Mapping[str, float | None]
    handover: bool = False

    @property
    def moving(self) -> tuple[str, ...]:
        return tuple(g for g, s in self.strategy.items() if s in (Strategy.MOVE, Strategy.GRASP))

    @property
    def releasing(self) -> tuple[str, ...]:
        return tuple(g for g, s in self.strategy.items() if s in (Strategy.MOVE, Strategy.RELEASE))


def sample_candidates(
    current: Mapping[str, float | None], keypoint_loc: float, *, per_strategy: int, rng: np.random.Generator
) -> list[GraspCandidate]:
    """For each valid strategy, ``per_strategy`` locs for its moving gripper: the keypoint loc, the two ends, then
    uniform samples (facts 8.1). Strategies without a moving gripper give one candidate."""
    out = []
    for strat in strategies({g: loc is not None for g, loc in current.items()}):
        movers = [g for g, s in strat.items() if s in (Strategy.MOVE, Strategy.GRASP)]
        fixed = {g: (None if s is Strategy.RELEASE else current[g]) for g, s in strat.items()}
        if not movers:
            out.append(GraspCandidate(strat, fixed))
            continue
        seeds = [keypoint_loc, 0.0, 1.0]
        locs = list(dict.fromkeys(seeds))[:per_strategy]
        locs += list(rng.uniform(0.0, 1.0, size=max(0, per_strategy - len(locs))))
        for loc in locs:
            out.append(GraspCandidate(strat, {**fixed, movers[0]: float(loc)}))
    return out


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


__all__ = ["GraspCandidate", "Strategy", "sample_candidates", "strategies", "threading_candidates"]
