r"""The grasp cost of Eq. (graspCost) with the authors' constants (facts 8.3), and the simulated candidate it scores.

.. math:: C_\text{grasp}(l) = \mathbb{1}_\text{feasible} + \mathbb{1}_\mathcal{B}(s) + \mathbb{1}_{\mathcal{G}_L}(s,
          \mathcal{G}_{L,\text{goal}}) + w_g \min_{i\,\text{grasping}} |l_i - l_k| + \beta_1 \Delta s
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from ropeplan.planning.blocklist import Blocklist
from ropeplan.planning.failures import Failure
from ropeplan.planning.strategies import GraspCandidate, Strategy
from ropeplan.sim.world import Snapshot
from ropeplan.topology import GLSignature
from ropeplan.validation import check_fields


@dataclass(frozen=True)
class GraspCostWeights:
    """The constants of Eq. (graspCost) (facts 8.3)."""

    infeasible: float = 1000.0
    unchanged: float = 1000.0
    blocklisted: float = 100.0
    goal_signature: float = 100.0
    geodesic: float = 30.0
    joint_motion: float = 0.01
    rope_motion: float = 6.0
    loc_tolerance: float = 0.025
    relink: float = 0.0
    """Added to a feasible candidate whose signature links an obstacle loop that the start's does not (a new
    entanglement); 0, the paper's cost, does not look (``PointReachingMethod.relink_cost``)."""

    def __post_init__(self) -> None:
        check_fields(self, non_negative=tuple(f.name for f in fields(self)))


def geodesic(locs: Mapping[str, float | None], keypoint_loc: float) -> float:
    """min over grasping grippers of |loc - l_k| (the paper's form); 1 when nothing is grasped."""
    held = [abs(loc - keypoint_loc) for loc in locs.values() if loc is not None]
    return min(held) if held else 1.0


@dataclass(frozen=True)
class CandidateResult:
    """A simulated candidate: whether it worked (``reason``: "ok", "unchanged" or the failure's message; ``failure``:
    the typed failure of an infeasible one), its end state, signature and cost terms."""

    candidate: GraspCandidate
    feasible: bool
    reason: str
    end: Snapshot | None
    signature: GLSignature | None
    sim_time: float
    terms: dict[str, float] = field(default_factory=dict)
    failure: Failure | None = None
    motion: tuple[Snapshot, ...] = ()
    """States along the candidate's simulation, when PlanGrasp was asked to record them (``motion_frames``)."""

    @property
    def outcome(self) -> str:
        """What the trial record counts this candidate as: the failure's head, or ``reason`` ("ok", "unchanged")."""
        return self.reason if self.failure is None else self.failure.head

    @property
    def cost(self) -> float:
        return float(sum(self.terms.values()))


def score(
    result: CandidateResult,
    *,
    start_locs: Mapping[str, float | None],
    start_qpos: np.ndarray,
    start_rope: np.ndarray,
    end_qpos: np.ndarray | None,
    end_rope: np.ndarray | None,
    keypoint_loc: float,
    blocklist: Blocklist,
    goal_signature: GLSignature | None,
    weights: GraspCostWeights,
    start_signature: GLSignature | None = None,
) -> dict[str, float]:
    """The cost terms of one candidate (Eq. graspCost with the authors' constants; with ``weights.relink`` and the
    start's signature, the relink term: :attr:`GraspCostWeights.relink`)."""
    c = result.candidate
    if _unchanged(c, start_locs, weights.loc_tolerance):
        return {"unchanged": weights.unchanged}
    if not result.feasible or result.signature is None:
        return {"infeasible": weights.infeasible}
    terms = {"geodesic": weights.geodesic * geodesic(c.locs, keypoint_loc)}
    if blocklist.blocks(result.signature, c.locs):
        terms["blocklisted"] = weights.blocklisted
    if goal_signature is not None:
        terms["goal_signature"] = weights.goal_signature * signature_distance(result.signature, goal_signature)
    if weights.relink and start_signature is not None and result.signature.linked() - start_signature.linked():
        terms["relink"] = weights.relink
    if end_qpos is not None and end_rope is not None:
        terms["joint_motion"] = weights.joint_motion * float(np.clip(np.sum((end_qpos - start_qpos) ** 2), 0, 50))
        drope = float(np.linalg.norm(end_rope - start_rope, axis=1).mean())
        terms["rope_motion"] = weights.rope_motion * float(np.clip(drope, 0, 50))
    return terms


def best_feasible(results: Sequence[CandidateResult]) -> CandidateResult | None:
    """The cheapest feasible, changed candidate (the first of equal costs), or None."""
    feasible = [r for r in results if r.feasible and "unchanged" not in r.terms]
    if not feasible:
        return None
    return min(feasible, key=lambda r: r.cost)  # min keeps the first of equal costs: deterministic ties


def _unchanged(c: GraspCandidate, start_locs: Mapping[str, float | None], tol: float) -> bool:
    """A MOVE to (almost) the loc the gripper already holds."""
    for g, s in c.strategy.items():
        before, after = start_locs[g], c.locs[g]
        if s is Strategy.MOVE and before is not None and after is not None and abs(before - after) < tol:
            return True
    return False


def signature_distance(a: GLSignature, b: GLSignature) -> float:
    """Distance between two signatures as multisets: the L1 distance of the best matching of their elements, plus
    one per unmatched loop. (The authors flatten both and take L1, which only works for equal sizes.)"""
    small, large = sorted((list(a.elements), list(b.elements)), key=len)
    if not small:
        return float(len(large))
    best = min(
        sum(int(np.abs(np.subtract(x, y)).sum()) for x, y in zip(small, perm, strict=True))
        for perm in itertools.permutations(large, len(small))
    )
    return float(best + len(large) - len(small))


__all__ = ["CandidateResult", "GraspCostWeights", "best_feasible", "geodesic", "score", "signature_distance"]
