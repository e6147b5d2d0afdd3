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


__all__ = ["GraspCandidate", "Strategy", "sample_candidates", "strategies"]
