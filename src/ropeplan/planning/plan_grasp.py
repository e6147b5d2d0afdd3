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
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from enum import Enum

import numpy as np

from ropeplan.control import MPPI, GraspGoal, MPPIConfig, MujocoRollout, RolloutBackend
from ropeplan.control.costs import point_reaching_cost, threading_cost
from ropeplan.planning.candidate_pool import CandidatePool
from ropeplan.planning.execution import ExecutionConfig, execute_grasp, release
from ropeplan.sim.world import Snapshot, World
from ropeplan.timing import CLOCK, phase
from ropeplan.topology import GLSignature
from ropeplan.validation import check_fields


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
    current: Mapping[str, float | None], keypoint_loc: float, *, n: int, std: float, rng: np.random.Generator
) -> list[GraspCandidate]:
    """The threading planner's alternating single-gripper grasps (facts 8.6): the free gripper grasps and the
    grasping one lets go (a hand-over); with no gripper grasping, every gripper grasps the same loc. ``n`` locs: the
    tip (1.0) first, then N(keypoint_loc, std) reflected into [0, 1].

    Raises:
        ValueError: if every gripper holds the rope (there is no free gripper to hand over to).
    """
    if n < 1:
        raise ValueError(f"n: expected at least one candidate, got {n}")
    free = [g for g, loc in current.items() if loc is None]
    holding = [g for g, loc in current.items() if loc is not None]
    if not free:
        raise ValueError(f"current: every gripper holds the rope ({dict(current)}); a hand-over needs a free one")
    locs = [1.0] + [_reflect(float(x)) for x in rng.normal(keypoint_loc, std, size=n - 1)]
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


class Blocklist:
    """The G_L-signatures in which the planner failed to reach the goal (the paper's B).

    With ``per_grasp`` (ropeplan's rule), an entry is a signature *together with the grippers that held the rope*
    when it failed: a candidate is blocklisted only if it has that signature with those same grippers grasping. The
    paper's rule (``per_grasp=False``) blocklists the signature whatever grasps it: after a regrasp into the
    untangled class with a gripper that cannot bring the tip to the goal, it forbids the untangled class itself
    and forces the planner back into the tangled one (docs/tasks.md).
    """

    def __init__(self, signatures: Iterable[GLSignature] = (), *, per_grasp: bool = False) -> None:
        self.per_grasp = per_grasp
        self._set: set[tuple[GLSignature, frozenset[str] | None]] = {(s, None) for s in signatures}

    def _key(
        self, signature: GLSignature, locs: Mapping[str, float | None] | None
    ) -> tuple[GLSignature, frozenset[str] | None]:
        if not self.per_grasp:
            return signature, None
        if locs is None:
            raise ValueError("locs: a per-grasp blocklist needs the grasps of the signature")
        return signature, frozenset(g for g, loc in locs.items() if loc is not None)

    def add(
        self, signature: GLSignature, locs: Mapping[str, float | None] | None = None, *, any_grasp: bool = False
    ) -> bool:
        """Add a signature (with the grasps ``locs`` it was failed with, for a per-grasp blocklist, unless
        ``any_grasp``: then the signature is blocklisted whatever grasps it); returns False when it was already
        blocklisted for those grasps."""
        key = (signature, None) if any_grasp else self._key(signature, locs)
        if (signature, None) in self._set:
            return False
        if key in self._set:
            return False
        self._set.add(key)
        return True

    def blocks(self, signature: GLSignature, locs: Mapping[str, float | None]) -> bool:
        """Whether a candidate with ``signature`` and grasps ``locs`` is blocklisted."""
        return self._key(signature, locs) in self._set or (signature, None) in self._set

    def __contains__(self, signature: object) -> bool:
        """Whether ``signature`` is blocklisted with some grasp."""
        return any(s == signature for s, _ in self._set)

    def __len__(self) -> int:
        return len(self._set)

    def __iter__(self):
        """The blocklisted signatures (each once)."""
        return iter(sorted({s for s, _ in self._set}, key=repr))

    def entries(self) -> list[tuple[GLSignature, tuple[str, ...] | None]]:
        """Every entry: a signature and the grippers it was failed with (None: with any grasp)."""
        out = [(s, None if g is None else tuple(sorted(g))) for s, g in self._set]
        return sorted(out, key=repr)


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

    def __post_init__(self) -> None:
        check_fields(self, non_negative=tuple(f.name for f in fields(self)))


def geodesic(locs: Mapping[str, float | None], keypoint_loc: float) -> float:
    """min over grasping grippers of |loc - l_k| (the paper's form); 1 when nothing is grasped."""
    held = [abs(loc - keypoint_loc) for loc in locs.values() if loc is not None]
    return min(held) if held else 1.0


@dataclass(frozen=True)
class CandidateResult:
    """A simulated candidate: whether it worked, its end state, signature and cost terms."""

    candidate: GraspCandidate
    feasible: bool
    reason: str
    end: Snapshot | None
    signature: GLSignature | None
    sim_time: float
    terms: dict[str, float] = field(default_factory=dict)

    @property
    def cost(self) -> float:
        return float(sum(self.terms.values()))


def simulate_candidate(
    world: World, start: Snapshot, candidate: GraspCandidate, *, rng: np.random.Generator, config: ExecutionConfig
) -> CandidateResult:
    """Run a candidate from ``start`` in ``world`` (which is left in the candidate's end state)."""
    with phase("candidate_execution"):
        return _simulate_candidate(world, start, candidate, rng=rng, config=config)


def _simulate_candidate(
    world: World, start: Snapshot, candidate: GraspCandidate, *, rng: np.random.Generator, config: ExecutionConfig
) -> CandidateResult:
    world.restore(start)
    t0 = world.data.time

    def failed(reason: str) -> CandidateResult:
        return CandidateResult(candidate, False, reason, None, None, world.data.time - t0)

    letting_go = [g for g in candidate.releasing if candidate.strategy[g] is Strategy.RELEASE]
    if not candidate.handover:
        for g in letting_go:
            ok, reason = release(world, g, config)
            if not ok:
                return failed(reason)
    for g in candidate.moving:
        loc = candidate.locs[g]
        assert loc is not None
        outcome = execute_grasp(world, g, loc, rng=rng, config=config)
        if not outcome.success:
            return failed(outcome.reason)
    if candidate.handover:
        for g in letting_go:
            ok, reason = release(world, g, config)
            if not ok:
                return failed(reason)
    return CandidateResult(candidate, True, "ok", world.snapshot(), world.signature(), world.data.time - t0)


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
) -> dict[str, float]:
    """The cost terms of one candidate (Eq. graspCost with the authors' constants)."""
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
    if end_qpos is not None and end_rope is not None:
        terms["joint_motion"] = weights.joint_motion * float(np.clip(np.sum((end_qpos - start_qpos) ** 2), 0, 50))
        drope = float(np.linalg.norm(end_rope - start_rope, axis=1).mean())
        terms["rope_motion"] = weights.rope_motion * float(np.clip(drope, 0, 50))
    return terms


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


@dataclass(frozen=True)
class PlanGraspConfig:
    """Attributes: per_strategy (locs sampled per strategy; about 50 candidates in all, as the paper's n_x),
    weights, execution; tamp_horizon (0, or the TAMP baseline's H: that many MPPI steps are run after each
    feasible candidate, and 20 x the final keypoint distance joins its cost), tamp_weight, tamp_mppi (the
    look-ahead's MPPI settings, seed 0 as in the authors' code), tamp_fixture (None: the look-ahead heads for the
    scene's goal; an obstacle loop's name: for its centre, with the threading cost)."""

    per_strategy: int = 17
    weights: GraspCostWeights = field(default_factory=GraspCostWeights)
    execution: ExecutionConfig = field(default_factory=ExecutionConfig)
    tamp_horizon: int = 0
    tamp_weight: float = 20.0
    tamp_mppi: MPPIConfig = field(default_factory=lambda: MPPIConfig(seed=0))
    tamp_fixture: str | None = None

    def __post_init__(self) -> None:
        check_fields(
            self, non_negative=("tamp_weight",), counts=("per_strategy",), non_negative_counts=("tamp_horizon",)
        )


def lookahead(
    world: World, *, horizon: int, mppi: MPPIConfig, backend: RolloutBackend, fixture: str | None = None
) -> float:
    """Run ``horizon`` MPPI steps with the current grasps (executed in ``world``) and return the keypoint's final
    distance to the target: the TAMP baseline's evaluation of a candidate (facts 8.5). The target is the scene's goal,
    or with ``fixture`` the centre of that obstacle loop, approached with the threading cost (facts 8.6)."""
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
        command = controller.command(world, cost, backend)
        if not world.control_step(command.ctrl, command.duration):
            return float("inf")
        world.update_grasps()
        controller.roll()
    return float(np.linalg.norm(world.keypoint() - goal))


@dataclass(frozen=True)
class GraspPlan:
    """Attributes: best (the chosen candidate's result, or None if none is feasible), results (all, in order)."""

    best: CandidateResult | None
    results: tuple[CandidateResult, ...]

    def rescore(self, blocklist: Blocklist, weights: GraspCostWeights) -> GraspPlan:
        """The same candidates, re-scored after the blocklist changed (Alg. 1 line 11: no re-simulation)."""
        updated = []
        for r in self.results:
            terms = dict(r.terms)
            if r.signature is not None and "infeasible" not in terms and "unchanged" not in terms:
                if blocklist.blocks(r.signature, r.candidate.locs):
                    terms["blocklisted"] = weights.blocklisted
            updated.append(CandidateResult(r.candidate, r.feasible, r.reason, r.end, r.signature, r.sim_time, terms))
        return GraspPlan(_best(updated), tuple(updated))


def _best(results: Sequence[CandidateResult]) -> CandidateResult | None:
    feasible = [r for r in results if r.feasible and "unchanged" not in r.terms]
    if not feasible:
        return None
    return min(feasible, key=lambda r: r.cost)  # min keeps the first of equal costs: deterministic ties


def plan_grasp(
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
    :func:`threading_candidates`).
    """
    cfg = config or PlanGraspConfig()
    start = world.snapshot()
    start_locs = world.grasp_locs()
    start_qpos = world.data.qpos[world.robot_qpos_index].copy()
    start_rope = world.rope_points()
    if candidates is None:
        candidates = sample_candidates(start_locs, keypoint_loc, per_strategy=cfg.per_strategy, rng=rng)
    else:
        candidates = list(candidates)
        for c in candidates:
            if set(c.locs) != set(start_locs):
                raise ValueError(f"candidates: {dict(c.locs)} does not name the grippers {sorted(start_locs)}")
    seeds = rng.integers(0, 2**62, size=len(candidates))
    # a MOVE to the loc a gripper already holds is priced out before anything is simulated
    todo = [i for i, c in enumerate(candidates) if not _unchanged(c, start_locs, cfg.weights.loc_tolerance)]
    simulated: dict[int, tuple[CandidateResult, np.ndarray | None, np.ndarray | None]] = {}
    ahead: dict[int, float] = {}
    if pool is not None:
        outs = pool.simulate(start, [candidates[i] for i in todo], [int(seeds[i]) for i in todo], cfg)
        for i, o in zip(todo, outs, strict=True):
            CLOCK.add(o.phase_times)  # the workers' seconds, per phase
            r = CandidateResult(candidates[i], o.feasible, o.reason, o.end, o.signature, o.sim_time)
            simulated[i] = (r, o.end_qpos, o.end_rope)
            if o.lookahead is not None:
                ahead[i] = o.lookahead
    else:
        backend = MujocoRollout() if cfg.tamp_horizon else None
        try:
            for i in todo:
                r = simulate_candidate(
                    world, start, candidates[i], rng=np.random.default_rng(int(seeds[i])), config=cfg.execution
                )
                end_qpos = world.data.qpos[world.robot_qpos_index].copy() if r.feasible else None
                end_rope = world.rope_points() if r.feasible else None
                simulated[i] = (r, end_qpos, end_rope)
                if r.feasible and backend is not None:
                    ahead[i] = lookahead(
                        world, horizon=cfg.tamp_horizon, mppi=cfg.tamp_mppi, backend=backend, fixture=cfg.tamp_fixture
                    )
        finally:
            if backend is not None:
                backend.close()
        world.restore(start)
    results = []
    for i, cand in enumerate(candidates):
        if i not in simulated:
            results.append(
                CandidateResult(cand, False, "unchanged", None, None, 0.0, {"unchanged": cfg.weights.unchanged})
            )
            continue
        r, end_qpos, end_rope = simulated[i]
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
        )
        if i in ahead and "infeasible" not in terms:
            terms["lookahead"] = cfg.tamp_weight * ahead[i]
        results.append(CandidateResult(r.candidate, r.feasible, r.reason, r.end, r.signature, r.sim_time, terms))
    return GraspPlan(_best(results), tuple(results))


def apply_blocklist_rule(
    plan: GraspPlan,
    *,
    current: GLSignature,
    current_locs: Mapping[str, float | None],
    keypoint_loc: float,
    blocklist: Blocklist,
    weights: GraspCostWeights,
    improvement: float = 0.025,
    whole_class: Callable[[], bool] | None = None,
) -> GraspPlan:
    """Alg. 1 lines 8-12: when the best candidate cannot get meaningfully closer to the keypoint than the current
    grasps (its geodesic distance is not below the current one minus ``improvement``), blocklist the current
    signature and re-score the same candidates. Returns the (possibly re-scored) plan.

    For a per-grasp blocklist the entry holds the current grasps, unless ``whole_class()`` (asked only when the rule
    fires) says the signature itself failed: then it is blocklisted whatever grasps it, as by the paper's rule.
    """
    d0 = geodesic(current_locs, keypoint_loc)
    best = plan.best
    if best is None or not geodesic(best.candidate.locs, keypoint_loc) < d0 - improvement:
        every = blocklist.per_grasp and whole_class is not None and whole_class()
        if blocklist.add(current, current_locs, any_grasp=every):
            return plan.rescore(blocklist, weights)
    return plan
