"""Lazy candidate simulation (ropeplan.planning.candidate_search): the choice of simulating every candidate, from
fewer simulations, whatever the order in which workers finish; and in the real simulator, a lazy plan against an
exhaustive one and a plan in worker processes against one in the trial's world."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ropeplan.planning.candidate_search import SKIPPED, CandidateSearch
from ropeplan.planning.grasp_cost import CandidateResult, best_feasible
from ropeplan.planning.plan_grasp import Blocklist, GraspCandidate, GraspPlan, Strategy
from tests.scenes import UNTANGLE_ANY


def _candidates(n: int) -> list[GraspCandidate]:
    return [
        GraspCandidate({"left": Strategy.GRASP, "right": Strategy.STAY}, {"left": k / n, "right": 1.0})
        for k in range(n)
    ]


class Fake:
    """Candidates with known bounds and costs, 'simulated' by up to ``workers`` at a time that finish in a random
    order (as the pool's workers do), scored against a mutable set of blocklisted keys."""

    def __init__(self, seed: int, n: int = 24, workers: int = 3) -> None:
        g = np.random.default_rng(seed)
        self.n, self.workers, self.order_rng = n, workers, np.random.default_rng(seed + 1000)
        self.bounds = list(g.integers(0, 6, n).astype(float))  # a coarse grid: many ties
        self.extra = list(g.integers(0, 4, n).astype(float))
        self.feasible = list(g.random(n) < 0.6)
        self.blocked: set[int] = set()
        self.cands = _candidates(n)
        self.runs: list[int] = []

    def raw(self, k: int) -> tuple[CandidateResult, None, None]:
        c = self.cands[k]
        return (
            CandidateResult(c, self.feasible[k], "ok" if self.feasible[k] else "IK failed", None, None, 1.0),
            None,
            None,
        )

    def score(self, k: int, raw) -> CandidateResult:
        r = raw[0]
        if not r.feasible:
            terms = {"infeasible": 1000.0}
        else:
            terms = {"geodesic": self.bounds[k], "extra": self.extra[k]}
            if k in self.blocked:
                terms["blocklisted"] = 100.0
        return CandidateResult(r.candidate, r.feasible, r.reason, r.end, r.signature, r.sim_time, terms)

    def run(self, keys, skip, done) -> None:
        queue, running = list(keys), []
        while queue or running:
            while queue and len(running) < self.workers:
                k = queue.pop(0)
                if not skip(k):
                    running.append(k)
                    self.runs.append(k)
            if running:
                k = running.pop(int(self.order_rng.integers(len(running))))
                done(k, self.raw(k))

    def exhaustive(self) -> list[CandidateResult]:
        return [self.score(k, self.raw(k)) for k in range(self.n)]

    def lazy(self) -> GraspPlan:
        search = CandidateSearch(self.cands, self.bounds, self.run, self.score)
        start = [search.placeholder(k) for k in range(self.n)]
        return GraspPlan(None, tuple(start), search).revised(start)


def _index(results, best) -> int | None:
    return None if best is None else next(i for i, r in enumerate(results) if r is best)


def _with_term(results, best, term: str, value: float) -> list[CandidateResult]:
    out = list(results)
    i = _index(out, best)
    out[i] = CandidateResult(best.candidate, True, best.reason, None, None, 1.0, {**best.terms, term: value})
    return out


@pytest.mark.parametrize("seed", range(40))
def test_lazy_search_chooses_as_simulating_every_candidate(seed):
    """Against brute force, through the revisions a method makes (a term added to the best three times, then a
    blocklist that prices two more candidates up): the same best candidate and cost at every step, fewer
    simulations, and what the plan shows does not depend on the order in which workers finish."""
    fake = Fake(seed)
    every = fake.exhaustive()
    plan = fake.lazy()
    shown = [[r.reason for r in plan.results]]
    for step in range(3):
        want = best_feasible(every)
        assert _index(plan.results, plan.best) == _index(every, want)
        if want is None:
            break
        assert plan.best.cost == want.cost
        every = _with_term(every, want, f"reach{step}", 2.0)
        plan = plan.revised(_with_term(plan.results, plan.best, f"reach{step}", 2.0))
        shown.append([r.reason for r in plan.results])
    fake.blocked |= {k for k in range(fake.n) if k % 5 == 0}
    every = [
        CandidateResult(r.candidate, r.feasible, r.reason, None, None, 1.0, {**r.terms, "blocklisted": 100.0})
        if k in fake.blocked and r.feasible
        else r
        for k, r in enumerate(every)
    ]
    rescored = [
        CandidateResult(r.candidate, r.feasible, r.reason, None, None, 1.0, {**r.terms, "blocklisted": 100.0})
        if k in fake.blocked and r.reason != SKIPPED and r.feasible
        else r
        for k, r in enumerate(plan.results)
    ]
    plan = plan.revised(rescored)
    shown.append([r.reason for r in plan.results])
    want = best_feasible(every)
    assert _index(plan.results, plan.best) == _index(every, want)
    assert plan.best is None or plan.best.cost == want.cost
    # each candidate simulated at most once, and the shown ones agree with brute force
    assert len(fake.runs) == len(set(fake.runs))
    for r, e in zip(plan.results, every, strict=True):
        if r.reason != SKIPPED:
            assert r.terms == e.terms
    # what is shown is exactly what the final best needs: every candidate whose bound is below it (or equal, earlier)
    if plan.best is not None:
        q = _index(plan.results, plan.best)
        need = {k for k in range(fake.n) if (fake.bounds[k], k) <= (plan.best.cost, q)}
        assert {k for k, r in enumerate(plan.results) if r.reason != SKIPPED} == need
    # another order of completion (and another worker count) shows the same
    again = Fake(seed, workers=1)
    again.order_rng = np.random.default_rng(seed + 7)
    plan2 = again.lazy()
    shown2 = [[r.reason for r in plan2.results]]
    for step in range(3):
        if plan2.best is None:
            break
        plan2 = plan2.revised(_with_term(plan2.results, plan2.best, f"reach{step}", 2.0))
        shown2.append([r.reason for r in plan2.results])
    assert shown2 == shown[: len(shown2)]


def test_lazy_search_saves_simulations_when_a_near_candidate_is_cheap():
    fake = Fake(0, n=30, workers=1)
    fake.bounds = [float(k) for k in range(30)]  # candidate k at least k
    fake.extra = [0.5] * 30
    fake.feasible = [True] * 30
    plan = fake.lazy()
    assert plan.best is not None and plan.best.cost == 0.5
    assert fake.runs == [0]  # every other bound (1.0 and up) is past the best found (0.5): nothing else is simulated
    assert [r.reason for r in plan.results].count(SKIPPED) == 29


def test_nan_bounds_are_always_simulated():
    fake = Fake(3, n=6, workers=2)
    fake.bounds = [0.0, math.nan, 5.0, 5.0, 5.0, 5.0]
    fake.extra = [0.0] * 6
    fake.feasible = [True] * 6
    fake.lazy()
    assert sorted(fake.runs) == [0, 1]


def test_search_checks_its_bounds():
    with pytest.raises(ValueError, match="bounds: expected 3 values"):
        CandidateSearch(_candidates(3), [0.0, 1.0], lambda k, s, d: None, lambda k, r: r[0])


def test_lazy_planning_needs_seeded_plans_and_the_speed_setting_sets_both():
    from ropeplan.planning.execution import ExecutionConfig
    from ropeplan.planning.plan_grasp import PlanGraspConfig
    from ropeplan.tasks.point_reaching import PointReachingConfig

    with pytest.raises(ValueError, match=r"PlanGraspConfig.lazy: needs execution=ExecutionConfig\(seeded_plans=True\)"):
        PlanGraspConfig(lazy=True)
    with pytest.raises(ValueError, match=r"PlanGraspConfig.lazy: expected True or False"):
        PlanGraspConfig(lazy=1, execution=ExecutionConfig(seeded_plans=True))
    with pytest.raises(ValueError, match=r"ExecutionConfig.seeded_plans: expected True or False"):
        ExecutionConfig(seeded_plans="yes")
    from ropeplan.tasks.protocol import protocol_for

    for task in ("untangle", "threading"):  # every built-in protocol evaluates lazily, so its plans are seeded
        loop = protocol_for(task).loop
        assert loop.plan_grasp.lazy and loop.plan_grasp.execution.seeded_plans
    assert not PointReachingConfig().plan_grasp.lazy  # the loop's own default evaluates every candidate


def _plan(world, *, lazy: bool, pool=None, per_strategy: int = 3):
    from ropeplan.planning.execution import ExecutionConfig
    from ropeplan.planning.plan_grasp import PlanGraspConfig, plan_grasp

    cfg = PlanGraspConfig(per_strategy=per_strategy, lazy=lazy, execution=ExecutionConfig(seeded_plans=True))
    return plan_grasp(
        world, keypoint_loc=1.0, blocklist=Blocklist(), rng=np.random.default_rng(3), config=cfg, pool=pool
    )


@pytest.mark.slow
def test_lazy_plan_in_workers_matches_the_exhaustive_plan_in_the_world():
    """Real candidates: the lazy plan in two worker processes chooses what the exhaustive plan in the trial's world
    chooses, at the same cost, and every candidate it simulated has the same outcome and terms (candidates do not
    depend on where or after what they run: each motion query restarts OMPL from the candidate's generator)."""
    from ropeplan.planning.candidate_pool import CandidatePool
    from ropeplan.sim import make_trial

    trial = make_trial(UNTANGLE_ANY, 0)
    w = trial.world
    # positions recomputed from the state, as a worker's restored start has them (the rope-motion term compares
    # with the start's rope points; a world fresh from stepping still shows the last step's)
    w.restore(trial.initial)
    every = _plan(w, lazy=False)
    with CandidatePool(trial.scene, w.robot_model, w.sim, workers=2, seed=5) as pool:
        lazy = _plan(w, lazy=True, pool=pool)
    np.testing.assert_array_equal(w.snapshot().state, trial.initial.state)
    assert every.best is not None and lazy.best is not None
    assert every.results.index(every.best) == lazy.results.index(lazy.best)
    assert lazy.best.cost == every.best.cost
    shown = [i for i, r in enumerate(lazy.results) if r.reason != SKIPPED]
    assert len(shown) < len(lazy.results)
    for i in shown:
        assert lazy.results[i].reason == every.results[i].reason
        assert lazy.results[i].terms == every.results[i].terms
