r"""PlanGrasp: choose the next grasp change with the G_L-signature (the paper's Sec. IV-B, Eq. (graspCost)).

Candidates come from per-gripper strategies (STAY, GRASP, MOVE, RELEASE) with the paper's validity rules, each with
a sampled loc. Each candidate is simulated from a snapshot (release, IK + motion, grasp, settle) and scored:

.. math:: C_\text{grasp}(l) = \mathbb{1}_\text{feasible} + \mathbb{1}_\mathcal{B}(s) + \mathbb{1}_{\mathcal{G}_L}(s,
          \mathcal{G}_{L,\text{goal}}) + w_g \min_{i\,\text{grasping}} |l_i - l_k| + \beta_1 \Delta s

with the constants of the authors' code (facts 8.3): 1000 for an infeasible candidate or one that keeps a
gripper's loc while claiming to change it, 100 for a blocklisted signature, 100 x the L1 distance to the goal
signature, 30 x the geodesic distance, 0.01 x the squared joint motion (clipped at 50) and 6 x the mean rope
displacement (clipped at 50). Ties are broken by candidate order, which is deterministic.

The simulated end state of the chosen candidate is the executed grasp change: restoring it is the same as
executing the change again in the deterministic simulator, so nothing is simulated twice.

This module is the orchestration: candidates come from :mod:`ropeplan.planning.strategies`, are simulated by
:mod:`ropeplan.planning.simulate` (here or in worker processes), scored by :mod:`ropeplan.planning.grasp_cost`
against the :mod:`ropeplan.planning.blocklist`; their names are re-exported here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ropeplan.control import MPPIConfig, MujocoRollout
from ropeplan.planning.blocklist import Blocklist
from ropeplan.planning.candidate_pool import CandidatePool, SimulatedCandidate
from ropeplan.planning.candidate_search import CandidateSearch, Raw
from ropeplan.planning.execution import ExecutionConfig
from ropeplan.planning.grasp_cost import (
    CandidateResult,
    CandidateStatus,
    GraspCostWeights,
    GraspTerm,
    _unchanged,
    best_feasible,
    geodesic,
    score,
    signature_distance,
)
from ropeplan.planning.simulate import lookahead, simulate_candidate
from ropeplan.planning.strategies import (
    GraspCandidate,
    Strategy,
    sample_candidates,
    strategies,
)
from ropeplan.sim.world import KeptState, World
from ropeplan.topology import GLSignature
from ropeplan.validation import check_fields


@dataclass(frozen=True)
class PlanGraspConfig:
    """Attributes: per_strategy (locs sampled per strategy; about 50 candidates in all, as the paper's n_x),
    weights, execution; tamp_horizon (0, or the TAMP baseline's H: that many MPPI steps are run after each
    feasible candidate, and 20 x the final keypoint distance joins its cost; only where that can change the choice:
    :class:`LookaheadSearch`), tamp_weight, tamp_mppi (the
    look-ahead's MPPI settings, seed 0 as in the authors' code), tamp_fixture (None: the look-ahead heads for the
    scene's goal; an obstacle loop's name: for its centre, with the threading cost), motion_frames (0, or the
    simulated seconds between the states recorded of each candidate's motion, for a video that shows the executed
    grasp change: :mod:`ropeplan.tasks.recording`; recording changes nothing else), lazy (simulate only the
    candidates that can be chosen, cheapest bound first, each on whichever worker is idle:
    :mod:`ropeplan.planning.candidate_search`; the choice and its cost are those of simulating all, which False does,
    as the paper's PlanGrasp, dealing the candidates to the workers in a fixed order; it needs
    ``execution.seeded_plans``, so that a candidate does not depend on the others; the TAMP baseline simulates all
    and looks ahead lazily instead)."""

    per_strategy: int = 17
    weights: GraspCostWeights = field(default_factory=GraspCostWeights)
    execution: ExecutionConfig = field(default_factory=ExecutionConfig)
    tamp_horizon: int = 0
    tamp_weight: float = 20.0
    tamp_mppi: MPPIConfig = field(default_factory=lambda: MPPIConfig(seed=0))
    tamp_fixture: str | None = None
    motion_frames: float = 0.0
    lazy: bool = False

    def __post_init__(self) -> None:
        check_fields(
            self,
            non_negative=("tamp_weight", "motion_frames"),
            counts=("per_strategy",),
            non_negative_counts=("tamp_horizon",),
        )
        if not isinstance(self.lazy, bool):
            raise ValueError(f"PlanGraspConfig.lazy: expected True or False, got {self.lazy!r}")
        if self.lazy and not self.execution.seeded_plans:
            raise ValueError(
                "PlanGraspConfig.lazy: needs execution=ExecutionConfig(seeded_plans=True): a candidate left out must "
                "not change the others' plans"
            )


@dataclass(frozen=True)
class GraspPlan:
    """Attributes: best (the chosen candidate's result, or None if none is feasible), results (all, in order; with
    lazy simulation, those not needed show the reason ``"not simulated"``), search (what simulates them when a
    revision needs them: :meth:`revised`)."""

    best: CandidateResult | None
    results: tuple[CandidateResult, ...]
    search: CandidateSearch | None = field(default=None, compare=False, repr=False)

    def revised(self, results: Sequence[CandidateResult]) -> GraspPlan:
        """A plan of the same candidates with ``results`` (terms added by a method: only ever added, never
        lowered), its best chosen again; candidates not simulated yet are simulated where the new costs need them."""
        if self.search is None:
            return GraspPlan(best_feasible(results), tuple(results))
        best, out = self.search.complete(results)
        return GraspPlan(best, out, self.search)

    def rescore(self, blocklist: Blocklist, weights: GraspCostWeights) -> GraspPlan:
        """The same candidates, re-scored after the blocklist changed (Alg. 1 line 11: no re-simulation)."""
        updated = []
        for r in self.results:
            terms = dict(r.terms)
            if r.signature is not None and GraspTerm.INFEASIBLE not in terms and GraspTerm.UNCHANGED not in terms:
                if blocklist.blocks(r.signature, r.candidate.locs):
                    terms[GraspTerm.BLOCKLISTED] = weights.blocklisted
            updated.append(dataclasses.replace(r, terms=terms))
        return self.revised(updated)


def plan_grasp(  # noqa: C901 - lazy and look-ahead paths, to become one candidate simulator
    world: World,
    *,
    keypoint_loc: float,
    blocklist: Blocklist,
    rng: np.random.Generator,
    goal_signature: GLSignature | None = None,
    config: PlanGraspConfig | None = None,
    pool: CandidatePool | None = None,
    candidates: Sequence[GraspCandidate] | None = None,
) -> GraspPlan:
    """Sample, simulate and score grasp changes from the world's current state; the world is returned to it.

    With a :class:`~ropeplan.planning.candidate_pool.CandidatePool` the candidates are simulated in parallel in its
    worker processes; without one, one after another in ``world``. Each candidate gets its own generator seed from
    ``rng`` either way. ``candidates`` replaces the sampled point-reaching candidates (e.g. with
    :func:`ropeplan.tasks.handovers.threading_candidates`).
    """
    cfg = config or PlanGraspConfig()
    start = world.snapshot()
    # simulated here, the candidates pass through the world: it is left as it was, derived quantities included
    # (restoring ``start`` would recompute them, and the trial would go on differently than with workers)
    here = world.keep() if pool is None else None
    start_locs = world.grasp_locs()
    start_qpos = world.data.qpos[world.robot_qpos_index].copy()
    start_rope = world.rope_points()
    start_signature = world.signature() if cfg.weights.relink else None
    if candidates is None:
        candidates = sample_candidates(start_locs, keypoint_loc, per_strategy=cfg.per_strategy, rng=rng)
    else:
        candidates = list(candidates)
        for c in candidates:
            if set(c.locs) != set(start_locs):
                raise ValueError(f"candidates: {dict(c.locs)} does not name the grippers {sorted(start_locs)}")
    seeds = rng.integers(0, 2**62, size=len(candidates))
    # a MOVE to the loc a gripper already holds is priced out before anything is simulated
    todo = {i for i, c in enumerate(candidates) if not _unchanged(c, start_locs, cfg.weights.loc_tolerance)}
    looking = cfg.tamp_horizon > 0
    kept: dict[int, KeptState] = {}

    def run(keys: Sequence[int], skip: Callable[[int], bool], done: Callable[[int, Raw], None]) -> None:
        if pool is not None:

            def arrived(i: int, o: SimulatedCandidate) -> None:
                c = candidates[i]
                r = CandidateResult(
                    c, o.feasible, o.reason, o.end, o.signature, o.sim_time, failure=o.failure, motion=o.motion
                )
                if o.kept is not None:
                    kept[i] = o.kept
                done(i, (r, o.end_qpos, o.end_rope))

            jobs = [(i, candidates[i], int(seeds[i])) for i in keys]
            pool.stream(start, jobs, cfg, skip=skip, done=arrived, keep=looking)
            return
        ran = False
        for i in keys:
            if skip(i):
                continue
            ran = True
            done(i, _simulated_here(i))
        if ran:
            assert here is not None
            world.resume(here)

    def _simulated_here(i: int) -> Raw:
        r = simulate_candidate(
            world,
            start,
            candidates[i],
            rng=np.random.default_rng(int(seeds[i])),
            config=cfg.execution,
            frames_every=cfg.motion_frames,
        )
        end_qpos = world.data.qpos[world.robot_qpos_index].copy() if r.feasible else None
        end_rope = world.rope_points() if r.feasible else None
        if r.feasible and looking:
            kept[i] = world.keep()
        return r, end_qpos, end_rope

    def scored(i: int, raw: Raw) -> CandidateResult:
        r, end_qpos, end_rope = raw
        terms = score(
            r,
            start_locs=start_locs,
            start_qpos=start_qpos,
            start_rope=start_rope,
            end_qpos=end_qpos,
            end_rope=end_rope,
            keypoint_loc=keypoint_loc,
            blocklist=blocklist,
            goal_signature=goal_signature,
            weights=cfg.weights,
            start_signature=start_signature,
        )
        return dataclasses.replace(r, terms=terms)

    bounds = [cfg.weights.geodesic * geodesic(c.locs, keypoint_loc) for c in candidates]
    search = CandidateSearch(candidates, bounds, run, scored)
    unchanged: dict[str, float] = {GraspTerm.UNCHANGED: cfg.weights.unchanged}
    results = [
        search.placeholder(i)
        if i in todo
        else CandidateResult(c, False, CandidateStatus.UNCHANGED, None, None, 0.0, dict(unchanged))
        for i, c in enumerate(candidates)
    ]
    if cfg.lazy and not looking:
        return GraspPlan(None, tuple(results), search).revised(results)
    # every candidate, as the paper's PlanGrasp: in the workers dealt round-robin, or one after another here
    simulated: dict[int, Raw] = {}
    if pool is not None:
        keys = sorted(todo)
        outs = pool.simulate(start, [candidates[i] for i in keys], [int(seeds[i]) for i in keys], cfg, keep=looking)
        for i, o in zip(keys, outs, strict=True):
            r = CandidateResult(
                candidates[i], o.feasible, o.reason, o.end, o.signature, o.sim_time, failure=o.failure, motion=o.motion
            )
            simulated[i] = (r, o.end_qpos, o.end_rope)
            if o.kept is not None:
                kept[i] = o.kept
    else:
        for i in sorted(todo):
            simulated[i] = _simulated_here(i)
    results = [scored(i, simulated[i]) if i in simulated else r for i, r in enumerate(results)]
    if looking:
        ahead = LookaheadSearch(results, cfg.tamp_weight)
        if pool is not None:
            pool.look_ahead([(i, kept.pop(i)) for i in ahead.order], cfg, skip=ahead.skip, done=ahead.done)
        else:
            with MujocoRollout() as backend:
                for i in ahead.order:
                    if not ahead.skip(i):
                        world.resume(kept.pop(i))
                        mppi, fixture = cfg.tamp_mppi, cfg.tamp_fixture
                        value = lookahead(world, horizon=cfg.tamp_horizon, mppi=mppi, backend=backend, fixture=fixture)
                        ahead.done(i, value)
        results = ahead.results()
    if here is not None:
        world.resume(here)
    return GraspPlan(best_feasible(results), tuple(results))


class LookaheadSearch:
    """The TAMP baseline's look-ahead, run only where it can change PlanGrasp's choice.

    A look-ahead adds ``weight`` x a distance (at least 0) to a feasible candidate's cost, so the cost without it is
    a lower bound. Candidates are looked ahead in the order of that bound (then of their index); one is skipped when
    its bound is already above the best cost found so far (or equal to it, and it comes later in candidate order,
    which loses the tie), since it could not become the best. The chosen candidate, its cost and every look-ahead
    that was run are those that looking ahead from every feasible candidate gives, in any order of completion; a
    skipped candidate gets the term ``lookahead_skipped`` (infinite) instead of ``lookahead``. A NaN bound turns
    the skipping off.

    Args:
        results: PlanGrasp's scored candidates, without look-ahead terms; the feasible, changed ones whose terms
            are not ``infeasible`` are looked ahead (as PlanGrasp scores them).
        weight: the look-ahead's weight (``tamp_weight``).
    """

    def __init__(self, results: Sequence[CandidateResult], weight: float) -> None:
        self._results = list(results)
        self.weight = weight
        waiting = [i for i, r in enumerate(results) if _looked_ahead(r)]
        self.bound = {i: results[i].cost for i in waiting}
        self.order = sorted(waiting, key=lambda i: (self.bound[i], i))
        final = [i for i, r in enumerate(results) if r.usable and i not in self.bound]
        self.best = min(((results[i].cost, i) for i in final), default=(float("inf"), len(results)))
        self.exhaustive = any(np.isnan(b) for b in self.bound.values()) or np.isnan(self.best[0])
        self.values: dict[int, float] = {}

    def skip(self, i: int) -> bool:
        """Whether candidate ``i`` cannot become the best (the best can only get better, so this stays true)."""
        if self.exhaustive:
            return False
        cost, j = self.best
        b = self.bound[i]
        return b > cost or (b == cost and i > j)

    def done(self, i: int, value: float) -> None:
        """Candidate ``i``'s look-ahead gave ``value`` (the keypoint's final distance)."""
        self.values[i] = value
        cost = self._with(i, GraspTerm.LOOKAHEAD, self.weight * value).cost
        if np.isnan(cost):
            self.exhaustive = True
        elif (cost, i) < self.best:
            self.best = (cost, i)

    def results(self) -> list[CandidateResult]:
        """The candidates with their look-ahead term (or ``lookahead_skipped``)."""
        out = []
        for i, r in enumerate(self._results):
            if i in self.values:
                r = self._with(i, GraspTerm.LOOKAHEAD, self.weight * self.values[i])
            elif i in self.bound:
                r = self._with(i, GraspTerm.LOOKAHEAD_SKIPPED, float("inf"))
            out.append(r)
        return out

    def _with(self, i: int, term: str, value: float) -> CandidateResult:
        r = self._results[i]
        return dataclasses.replace(r, terms={**r.terms, term: value})


def _looked_ahead(r: CandidateResult) -> bool:
    return r.usable and GraspTerm.INFEASIBLE not in r.terms


__all__ = [
    "Blocklist",
    "CandidateResult",
    "GraspCandidate",
    "GraspCostWeights",
    "GraspPlan",
    "LookaheadSearch",
    "PlanGraspConfig",
    "Strategy",
    "best_feasible",
    "geodesic",
    "lookahead",
    "plan_grasp",
    "sample_candidates",
    "score",
    "signature_distance",
    "simulate_candidate",
    "strategies",
]
