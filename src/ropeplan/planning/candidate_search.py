"""PlanGrasp's candidates simulated only where they can change the choice.

Every term of the grasp cost (Eq. graspCost) is at least 0, and one of them, the geodesic term (``w_g`` x the
distance from the nearest grasp to the keypoint), depends on the candidate's locs alone. So before a candidate is
simulated its cost is known to be at least that term: its *bound*. :class:`CandidateSearch` simulates candidates in
the order of their bound (then of their position), and leaves out one whose bound is above the cost of the best
candidate found so far (or equal to it with a later position, which loses the tie: the first of equal costs is
chosen). What is chosen, and its cost, are then what simulating every candidate gives.

That holds because a candidate's simulation does not depend on which others were simulated before it or where:
each has its own generator seed, and with seeded plans (``ExecutionConfig.seeded_plans``, which
``PlanGraspConfig.lazy`` requires) its motion queries restart OMPL's generator from seeds of that generator
(:mod:`ropeplan.planning.candidate_pool`).

The choice can change after PlanGrasp: a method adds terms to the best (the reach term of
:class:`~ropeplan.tasks.policies.signature.ReachTerm`, the blocklist term when its rule blocklists a signature),
which raises its cost, so that candidates left out may now be cheaper. :meth:`CandidateSearch.complete` is called
again on the revised results and simulates what the new costs call for (terms are only ever added, so the bounds
stay bounds).

What a plan shows does not depend on timing: with several workers a few candidates beyond what is needed may have
been simulated by the time the best is known; they are kept (a later revision may need them) but shown as not
simulated, like every candidate whose bound is past the final best. A candidate the plan shows as simulated is one
that simulating every candidate and choosing the same way would have needed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from ropeplan.planning.grasp_cost import CandidateResult, CandidateStatus, GraspTerm, best_feasible
from ropeplan.planning.strategies import GraspCandidate

SKIPPED = CandidateStatus.NOT_SIMULATED
"""The reason (and the record's outcome) of a candidate the search did not need."""

Raw = tuple[CandidateResult, "np.ndarray | None", "np.ndarray | None"]
"""A simulated candidate before scoring: its result, the robot's joint positions and the rope's points at its end."""

Run = Callable[[Sequence[int], Callable[[int], bool], Callable[[int, Raw], None]], None]
"""Simulate candidates by key, in the given order, asking ``skip(key)`` before each and handing each back through
``done(key, raw)``."""


class CandidateSearch:
    """Simulates PlanGrasp's candidates lazily (see the module's text).

    Args:
        candidates: PlanGrasp's candidates (keys are their indices).
        bounds: each candidate's lower bound of its cost (NaN: it is always simulated).
        run: simulates candidates (PlanGrasp's workers, or its world one after another).
        score: a simulated candidate's scored result; called when the candidate is shown, so its terms are those
            of the blocklist as it is then.
    """

    def __init__(
        self,
        candidates: Sequence[GraspCandidate],
        bounds: Sequence[float],
        run: Run,
        score: Callable[[int, Raw], CandidateResult],
    ) -> None:
        if len(bounds) != len(candidates):
            raise ValueError(f"bounds: expected {len(candidates)} values, one per candidate, got {len(bounds)}")
        self.candidates = list(candidates)
        self.bounds = [float(b) for b in bounds]
        self._key = {id(c): k for k, c in enumerate(self.candidates)}
        self._run, self._score = run, score
        self._raw: dict[int, Raw] = {}
        self.simulated = 0
        """How many candidates have been simulated (shown or not)."""

    def placeholder(self, key: int) -> CandidateResult:
        """The result shown for candidate ``key`` while it is not needed."""
        return CandidateResult(
            self.candidates[key], False, SKIPPED, None, None, 0.0, {GraspTerm.NOT_SIMULATED: math.inf}
        )

    def complete(  # noqa: C901 - the lazy search's bookkeeping, to become a class of its own
        self, results: Sequence[CandidateResult]
    ) -> tuple[CandidateResult | None, tuple[CandidateResult, ...]]:
        """Simulate the candidates shown as not simulated in ``results`` that could be cheaper than its best (the
        cheapest feasible, changed one; the first of equal costs); return the best and the results, each candidate
        that the best does not need shown as not simulated."""
        out = list(results)
        where: dict[int, int] = {}  # key -> position, for the candidates of this search
        for p, r in enumerate(out):
            k = self._key.get(id(r.candidate))
            if k is not None and self.candidates[k] is r.candidate:
                where[k] = p
        shown = {k for k, p in where.items() if out[p].status is not SKIPPED}  # they stay shown
        best = [_best(out)]  # (cost, position)

        def could_win(k: int) -> bool:
            cost, q = best[0]
            b = self.bounds[k]
            return math.isnan(b) or math.isnan(cost) or b < cost or (b == cost and where[k] < q)

        def show(k: int) -> None:
            r = self._score(k, self._raw[k])
            p = where[k]
            out[p] = r
            if r.usable:
                if math.isnan(r.cost):
                    best[0] = (math.nan, p)
                elif not math.isnan(best[0][0]) and (r.cost, p) < best[0]:
                    best[0] = (r.cost, p)

        def skip(k: int) -> bool:
            if not could_win(k):
                return True
            if k in self._raw:
                show(k)
                return True
            return False

        def done(k: int, raw: Raw) -> None:
            self._raw[k] = raw
            self.simulated += 1
            if could_win(k):
                show(k)

        waiting = [k for k, p in where.items() if out[p].status is SKIPPED]
        self._run(sorted(waiting, key=lambda k: (self.bounds[k], where[k])), skip, done)
        cost, q = best[0]
        if not math.isnan(cost):
            for k, p in where.items():
                b = self.bounds[k]
                if k not in shown and k in self._raw and (b > cost or (b == cost and p > q)):
                    out[p] = self.placeholder(k)
        return best_feasible(out), tuple(out)


def _best(results: Sequence[CandidateResult]) -> tuple[float, int]:
    """(cost, position) of the cheapest feasible, changed result (the first of equal costs); (inf, len) if none."""
    feasible = [(r.cost, p) for p, r in enumerate(results) if r.usable]
    if any(math.isnan(c) for c, _ in feasible):
        return (math.nan, 0)
    return min(feasible, default=(math.inf, len(results)))


__all__ = ["SKIPPED", "CandidateSearch"]
