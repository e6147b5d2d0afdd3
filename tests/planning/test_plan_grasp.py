from __future__ import annotations

import json
import os
from types import SimpleNamespace

import numpy as np
import pytest

from ropeplan.planning.plan_grasp import (
    Blocklist,
    CandidateResult,
    GraspCandidate,
    GraspCostWeights,
    GraspPlan,
    Strategy,
    best_feasible,
    geodesic,
    sample_candidates,
    score,
    signature_distance,
    strategies,
)
from ropeplan.tasks.policies.signature import apply_blocklist_rule
from ropeplan.tasks.record import TrialRecord
from ropeplan.topology import GLSignature
from tests.scenes import UNTANGLE_ANY

S = Strategy


@pytest.mark.parametrize(
    ("grasping", "expected"),
    [
        ({"left": False, "right": False}, [{"left": S.GRASP, "right": S.STAY}, {"left": S.STAY, "right": S.GRASP}]),
        (
            {"left": False, "right": True},
            [
                {"left": S.GRASP, "right": S.RELEASE},
                {"left": S.GRASP, "right": S.STAY},
                {"left": S.STAY, "right": S.MOVE},
            ],
        ),
    ],
)
def test_strategy_enumeration_follows_the_papers_rules(grasping, expected):
    assert strategies(grasping) == expected


def test_strategy_counts():
    assert len(strategies({"l": False, "r": False})) == 2
    assert len(strategies({"l": True, "r": False})) == 3
    both = strategies({"l": True, "r": True})
    assert len(both) == 6
    for combo in both:
        assert sum(s in (S.MOVE, S.GRASP) for s in combo.values()) <= 1
        assert any(s in (S.MOVE, S.STAY) for s in combo.values())  # someone still grasps


def test_candidate_sampling():
    rng = np.random.default_rng(0)
    cands = sample_candidates({"left": None, "right": 1.0}, 1.0, per_strategy=5, rng=rng)
    assert len(cands) == 3 * 5
    first = cands[0]
    assert first.strategy == {"left": S.GRASP, "right": S.RELEASE}
    assert first.locs == {"left": 1.0, "right": None}  # keypoint loc first, then the ends
    assert [c.locs["left"] for c in cands[:2]] == [1.0, 0.0]
    again = sample_candidates({"left": None, "right": 1.0}, 1.0, per_strategy=5, rng=np.random.default_rng(0))
    assert again == cands


def _result(locs, sig, feasible=True, strategy=None):
    strategy = strategy or {g: S.GRASP if loc is not None else S.RELEASE for g, loc in locs.items()}
    return CandidateResult(GraspCandidate(strategy, locs), feasible, "ok", None, sig, 1.0)


LINKED = GLSignature.from_elements([(1, 0)])
FREE = GLSignature.from_elements([(0, 0)])


def _scored(results, blocklist, goal=None, start_locs=None):
    w = GraspCostWeights()
    out = []
    for r in results:
        terms = score(
            r,
            start_locs=start_locs or {"left": None, "right": 1.0},
            start_qpos=np.zeros(3),
            start_rope=np.zeros((4, 3)),
            end_qpos=None,
            end_rope=None,
            keypoint_loc=1.0,
            blocklist=blocklist,
            goal_signature=goal,
            weights=w,
        )
        out.append(CandidateResult(r.candidate, r.feasible, r.reason, r.end, r.signature, r.sim_time, terms))
    return GraspPlan(best_feasible(out), tuple(out))


def test_grasp_cost_prefers_the_goal_signature():
    near_wrong = _result({"left": 0.95, "right": None}, LINKED)
    far_right = _result({"left": 0.6, "right": None}, FREE)
    plan = _scored([near_wrong, far_right], Blocklist(), goal=FREE)
    assert plan.best.candidate.locs["left"] == 0.6
    plan = _scored([near_wrong, far_right], Blocklist())  # without a goal signature, nearer wins
    assert plan.best.candidate.locs["left"] == 0.95


def test_the_relink_term_prices_a_new_entanglement():
    from dataclasses import replace

    start = GLSignature.from_elements([(1, 0, 0)])  # tangled on obstacle loop 0
    other = _result({"left": 0.95, "right": None}, GLSignature.from_elements([(0, 0, 1)]))  # loop 2 instead: new
    more = _result({"left": 0.9, "right": None}, GLSignature.from_elements([(1, 0, 0), (0, 1, 0)]))  # 0 and now 1
    same = _result({"left": 0.8, "right": None}, GLSignature.from_elements([(2, 0, 0)]))  # loop 0 only: not new
    free = _result({"left": 0.6, "right": None}, GLSignature.from_elements([(0, 0, 0)]))

    def terms(r, weights, start_signature=start):
        return score(
            r,
            start_locs={"left": None, "right": 1.0},
            start_qpos=np.zeros(3),
            start_rope=np.zeros((4, 3)),
            end_qpos=None,
            end_rope=None,
            keypoint_loc=1.0,
            blocklist=Blocklist(),
            goal_signature=None,
            weights=weights,
            start_signature=start_signature,
        )

    w = replace(GraspCostWeights(), relink=100.0)
    assert [terms(r, w).get("relink", 0.0) for r in (other, more, same, free)] == [100.0, 100.0, 0.0, 0.0]
    assert terms(other, w)["geodesic"] == pytest.approx(30.0 * 0.05)
    assert "relink" not in terms(other, GraspCostWeights())  # the paper's cost does not look
    assert "relink" not in terms(other, w, start_signature=None)
    assert GLSignature.from_elements([(1, 0, 0), (0, 0, 3)]).linked() == {0, 2}
    assert GLSignature().linked() == frozenset()
    with pytest.raises(ValueError, match=r"GraspCostWeights\.relink"):
        GraspCostWeights(relink=-1.0)


def test_relink_cost_reaches_plangrasp_through_the_method():
    import dataclasses

    from ropeplan.planning.plan_grasp import PlanGraspConfig
    from ropeplan.tasks.point_reaching import METHODS, builtin_policy
    from ropeplan.tasks.policies.base import TrapContext

    world = SimpleNamespace(scene=SimpleNamespace(keypoint_loc=1.0))
    context = TrapContext(world, 0, np.random.default_rng(0), PlanGraspConfig(), 0.025, None)
    assert builtin_policy(METHODS["signature"]).plan_config(context).weights.relink == 100.0  # ropeplan's
    method = dataclasses.replace(METHODS["signature"], relink_cost=0.0)
    assert builtin_policy(method).plan_config(context).weights == GraspCostWeights()  # the paper's cost
    with pytest.raises(ValueError, match=r"SignatureMethod\.relink_cost"):
        dataclasses.replace(METHODS["signature"], relink_cost=-1.0)


def test_infeasible_and_blocklisted_candidates_are_priced_out():
    infeasible = _result({"left": 1.0, "right": None}, None, feasible=False)
    blocked = _result({"left": 0.9, "right": None}, LINKED)
    ok = _result({"left": 0.5, "right": None}, FREE)
    plan = _scored([infeasible, blocked, ok], Blocklist([LINKED]))
    assert plan.results[0].terms == {"infeasible": 1000.0}
    assert plan.results[1].terms["blocklisted"] == 100.0
    assert plan.best.candidate.locs["left"] == 0.5


def test_blocklist_rule_when_no_closer_grasp_exists():
    # current grasp at the keypoint (geodesic 0): nothing can get closer, so the current signature is blocklisted
    same_sig_near = _result({"left": 0.98, "right": None}, LINKED)
    other_sig_far = _result({"left": 0.3, "right": None}, FREE)
    blocklist = Blocklist()
    plan = _scored([same_sig_near, other_sig_far], blocklist)
    assert plan.best.signature == LINKED
    plan = apply_blocklist_rule(
        plan,
        current=LINKED,
        current_locs={"left": None, "right": 1.0},
        keypoint_loc=1.0,
        blocklist=blocklist,
        weights=GraspCostWeights(),
    )
    assert LINKED in blocklist
    assert plan.best.signature == FREE


# Untangle's signatures (8 obstacle loops): the untangled class and the cable through the rack's upper level
UNTANGLED = GLSignature.from_elements([(0,) * 8])
TANGLED = GLSignature.from_elements([(0, 0, 0, 0, 1, 0, 1, 0)])


@pytest.mark.parametrize(
    ("per_grasp", "goal_in_reach", "kept"),
    [(False, None, False), (True, None, True), (True, False, True), (True, True, False)],
)
def test_the_per_grasp_rule_keeps_the_untangled_class_that_the_papers_rule_drops(per_grasp, goal_in_reach, kept):
    # Untangle seed 9 (docs/results-mujoco41): the start grasp (right at the tip, tangled) was blocklisted at the
    # first trap; after two regrasps the left gripper holds the untangled cable at loc 0.93 and is trapped short of
    # the goal. Hand-computed costs: a right grasp at 0.94 keeps the untangled class with both grippers (geodesic
    # 0.06, cost 30 x 0.06 = 1.8); a right grasp at the tip after the left lets go goes back into the blocklisted
    # tangled class (geodesic 0, cost 100); a left move to 0.90 keeps the failed grasp (0.10, 3.0). The best, at
    # 0.06, is not 0.025 closer than 0.07, so the rule blocklists the current (untangled) signature.
    # The reach rule (goal_in_reach not None) asks whether the goal was within reach: if not (the left arm could
    # not get there), only the failed grasp is blocklisted, as by the per-grasp rule; if it was, the rope is what
    # stopped it, and the whole class is blocklisted, as by the paper's rule.
    both = _result({"left": 0.93, "right": 0.94}, UNTANGLED, strategy={"left": S.STAY, "right": S.GRASP})
    back = _result({"left": None, "right": 1.0}, TANGLED, strategy={"left": S.RELEASE, "right": S.GRASP})
    same = _result({"left": 0.90, "right": None}, UNTANGLED, strategy={"left": S.MOVE, "right": S.STAY})
    current = {"left": 0.93, "right": None}
    blocklist = Blocklist(per_grasp=per_grasp)
    blocklist.add(TANGLED, {"left": None, "right": 1.0})
    plan = _scored([both, back, same], blocklist, start_locs=current)
    assert [r.cost for r in plan.results] == pytest.approx([1.8, 100.0, 3.0])
    plan = apply_blocklist_rule(
        plan,
        current=UNTANGLED,
        current_locs=current,
        keypoint_loc=1.0,
        blocklist=blocklist,
        weights=GraspCostWeights(),
        whole_class=None if goal_in_reach is None else lambda: goal_in_reach,
    )
    assert UNTANGLED in blocklist
    # the failed grasp is penalised by both rules
    assert plan.results[2].terms["blocklisted"] == 100.0
    if kept:  # only the left-alone grasp failed: the untangled class with both grippers stays open
        assert "blocklisted" not in plan.results[0].terms
        assert set(blocklist.entries()) == {(TANGLED, ("right",)), (UNTANGLED, ("left",))}
        assert plan.best.signature == UNTANGLED
    else:  # the paper's rule forbids the untangled class for every grasp and sends the planner back
        assert plan.results[0].terms["blocklisted"] == 100.0
        tangled = (TANGLED, None) if not per_grasp else (TANGLED, ("right",))
        assert set(blocklist.entries()) == {tangled, (UNTANGLED, None)}
        assert plan.best.signature == TANGLED


def test_per_grasp_blocklist_needs_the_grasps():
    with pytest.raises(ValueError, match="locs: a per-grasp blocklist needs the grasps"):
        Blocklist(per_grasp=True).add(UNTANGLED)
    blocklist = Blocklist(per_grasp=True)
    assert blocklist.add(UNTANGLED, {"left": 0.5, "right": None})
    assert not blocklist.add(UNTANGLED, {"left": 0.9, "right": None})  # same grippers, same entry
    assert blocklist.blocks(UNTANGLED, {"left": 0.2, "right": None})
    assert not blocklist.blocks(UNTANGLED, {"left": None, "right": 0.2})


def test_blocklist_rule_keeps_a_closer_grasp():
    closer = _result({"left": 0.9, "right": None}, LINKED)
    blocklist = Blocklist()
    plan = _scored([closer], blocklist, start_locs={"left": None, "right": 0.5})
    plan = apply_blocklist_rule(
        plan,
        current=LINKED,
        current_locs={"left": None, "right": 0.5},
        keypoint_loc=1.0,
        blocklist=blocklist,
        weights=GraspCostWeights(),
    )
    assert len(blocklist) == 0
    assert plan.best.candidate.locs["left"] == 0.9


def test_geodesic_and_signature_distance():
    assert geodesic({"left": 0.2, "right": 0.9}, 1.0) == pytest.approx(0.1)
    assert geodesic({"left": None, "right": None}, 1.0) == 1.0
    assert signature_distance(LINKED, FREE) == 1.0
    assert signature_distance(LINKED, GLSignature.from_elements([(1, 0), (0, 0)])) == 1.0
    assert signature_distance(FREE, FREE) == 0.0


def test_trial_record_round_trips():
    rec = TrialRecord(
        task="untangle",
        method="signature",
        seed=3,
        success=True,
        reason="reached",
        iterations=12,
        sim_time_s=4.2,
        wall_time_s=9.0,
        grasps=[{"left": None, "right": 1.0}],
        signatures=[[[0, 1]]],
        blocklist=[[[1, 0]]],
        distances=[0.5, 0.03],
    )
    back = TrialRecord.from_dict(json.loads(json.dumps(rec.to_dict())))
    assert back == rec
    for key in ("success", "reason", "sim_time_s", "wall_time_s", "grasps", "seed", "method", "task"):
        assert key in rec.to_dict()
    with pytest.raises(ValueError, match="unknown keys"):
        TrialRecord.from_dict({**rec.to_dict(), "bogus": 1})


def test_parallel_candidates_are_reproducible():
    from ropeplan.planning.candidate_pool import CandidatePool
    from ropeplan.planning.execution import ExecutionConfig
    from ropeplan.planning.motion import MotionConfig
    from ropeplan.planning.plan_grasp import PlanGraspConfig, plan_grasp
    from ropeplan.sim import make_trial

    trial = make_trial(UNTANGLE_ANY, 0)
    w = trial.world
    # the default motion budget (validity checks, not seconds): a loaded machine plans the same paths
    cfg = PlanGraspConfig(per_strategy=2, execution=ExecutionConfig(motion=MotionConfig()))
    runs = []
    for _ in range(2):
        with CandidatePool(trial.scene, w.robot_model, w.sim, workers=2, seed=0) as pool:
            runs.append(
                plan_grasp(
                    w, keypoint_loc=1.0, blocklist=Blocklist(), rng=np.random.default_rng(0), config=cfg, pool=pool
                )
            )
    a, b = runs
    assert len(a.results) == 3 * 2
    assert [r.reason for r in a.results] == [r.reason for r in b.results]
    assert [r.cost for r in a.results] == [r.cost for r in b.results]
    assert any(r.feasible for r in a.results)
    # the world is left where it was
    np.testing.assert_array_equal(w.snapshot().state, trial.initial.state)


def test_candidates_simulated_here_leave_the_world_exactly_as_it_was():
    """Without workers the candidates run in the trial's own world. Afterwards it must be in the state the workers
    leave it in, the derived quantities of its last physics step included (sensors, contacts, accelerations): a
    restored snapshot recomputes them at the current positions, and a trial then went on differently with
    ``planning_workers=1`` than with 2 (Threading seed 7 from the iteration after its rejected plan at 54)."""
    from ropeplan.planning.plan_grasp import PlanGraspConfig, plan_grasp
    from ropeplan.sim import make_trial

    trial = make_trial(UNTANGLE_ANY, 0)
    w = trial.world
    w.step(3)  # after a step the derived quantities lag the integrated state by one step, as in a running trial
    before = {f: getattr(w.data, f).copy() for f in ("qpos", "qvel", "qacc", "qacc_warmstart", "sensordata", "xpos")}
    contacts = w.data.ncon
    plan = plan_grasp(
        w, keypoint_loc=1.0, blocklist=Blocklist(), rng=np.random.default_rng(0), config=PlanGraspConfig(per_strategy=1)
    )
    assert any(r.feasible for r in plan.results)  # candidates did run in the world
    for f, value in before.items():
        np.testing.assert_array_equal(getattr(w.data, f), value, err_msg=f)
    assert w.data.ncon == contacts


def test_tamp_lookahead_scores_feasible_candidates_by_final_distance():
    from ropeplan.control import MPPIConfig
    from ropeplan.planning.lookahead import Lookahead
    from ropeplan.planning.plan_grasp import PlanGraspConfig, plan_grasp
    from ropeplan.sim import make_trial

    trial = make_trial(UNTANGLE_ANY, 0)
    w = trial.world
    cfg = PlanGraspConfig(per_strategy=2)
    ahead = Lookahead(2, mppi=MPPIConfig(samples=6, horizon=5, seed=0))
    plan = plan_grasp(
        w, keypoint_loc=1.0, blocklist=Blocklist(), rng=np.random.default_rng(0), config=cfg, evaluator=ahead
    )
    feasible = [r for r in plan.results if r.feasible]
    assert feasible
    assert plan.best is not None and plan.best.terms["lookahead"] > 0  # 20 x the keypoint's distance after it
    for r in feasible:
        assert ("lookahead" in r.terms) != ("lookahead_skipped" in r.terms)
        assert "blocklisted" not in r.terms
        if "lookahead_skipped" in r.terms:  # skipped only when its cost without the look-ahead was already worse
            assert sum(v for k, v in r.terms.items() if k != "lookahead_skipped") >= plan.best.cost
    for r in plan.results:
        if not r.feasible:
            assert "lookahead" not in r.terms and "lookahead_skipped" not in r.terms
    np.testing.assert_array_equal(w.snapshot().state, trial.initial.state)


def test_skipped_lookaheads_do_not_change_the_choice(monkeypatch):
    """In the candidate workers, as the benchmarks run it: the plan with skipping chooses the candidate, and gets
    the look-ahead values, that looking ahead from every feasible candidate gives (two pools of the same seed see the
    same candidates and plans)."""
    from ropeplan.control import MPPIConfig
    from ropeplan.planning.candidate_pool import CandidatePool
    from ropeplan.planning.lookahead import Lookahead, LookaheadSearch
    from ropeplan.planning.plan_grasp import PlanGraspConfig, plan_grasp
    from ropeplan.sim import make_trial

    trial = make_trial(UNTANGLE_ANY, 0)
    w = trial.world
    cfg = PlanGraspConfig(per_strategy=4)
    ahead = Lookahead(2, mppi=MPPIConfig(samples=6, horizon=5, seed=0))

    def plan() -> GraspPlan:
        with CandidatePool(trial.scene, w.robot_model, w.sim, workers=2, seed=0) as pool:
            return plan_grasp(
                w,
                keypoint_loc=1.0,
                blocklist=Blocklist(),
                rng=np.random.default_rng(0),
                config=cfg,
                pool=pool,
                evaluator=ahead,
            )

    skipping = plan()
    with monkeypatch.context() as m:
        m.setattr(LookaheadSearch, "skip", lambda self, i: False)
        every = plan()
    assert [r.reason for r in skipping.results] == [r.reason for r in every.results]
    skipped = [i for i, r in enumerate(skipping.results) if "lookahead_skipped" in r.terms]
    assert skipped  # the search did skip some (seed 0: candidates far from the tip cannot win)
    assert not any("lookahead_skipped" in r.terms for r in every.results)
    assert skipping.best is not None and every.best is not None
    assert skipping.results.index(skipping.best) == every.results.index(every.best)
    assert skipping.best.cost == every.best.cost
    for a, b in zip(skipping.results, every.results, strict=True):
        if "lookahead" in a.terms:
            assert a.terms == b.terms
        elif "lookahead_skipped" in a.terms:
            assert b.cost >= every.best.cost


@pytest.mark.parametrize("seed", range(40))
def test_lookahead_search_chooses_as_looking_ahead_everywhere(seed):
    """Against brute force on random costs with many ties (bounds and values on a coarse grid), in random orders of
    completion: the best index and cost are those of evaluating every candidate."""
    from ropeplan.planning.lookahead import LookaheadSearch

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    cand = GraspCandidate({"l": S.GRASP}, {"l": 0.5})
    results, values = [], []
    for _ in range(n):
        kind = rng.choice(["ok", "ok", "ok", "infeasible", "unchanged"])
        if kind == "ok":
            terms = {"geodesic": float(rng.integers(0, 4)), "joint_motion": float(rng.integers(0, 2)) / 2}
            results.append(CandidateResult(cand, True, "ok", None, None, 0.0, terms))
        elif kind == "infeasible":
            results.append(CandidateResult(cand, False, "IK failed", None, None, 0.0, {"infeasible": 1000.0}))
        else:
            results.append(CandidateResult(cand, False, "unchanged", None, None, 0.0, {"unchanged": 1000.0}))
        values.append(float(rng.choice([0.0, 0.05, 0.1, np.inf])))
    full = [
        CandidateResult(r.candidate, r.feasible, r.reason, None, None, 0.0, {**r.terms, "lookahead": 20 * v})
        if r.feasible
        else r
        for r, v in zip(results, values, strict=True)
    ]
    expected = best_feasible(full)
    search = LookaheadSearch(results, 20.0)
    pending = list(search.order)
    while pending:  # up to two are sent at a time (each unless skipped), and they finish in a random order
        m = int(rng.integers(1, 3))
        sent = [i for i in pending[:m] if not search.skip(i)]
        del pending[:m]
        for i in rng.permutation(sent):
            search.done(int(i), values[int(i)])
    chosen = search.results()
    got = best_feasible(chosen)
    if expected is None:
        assert got is None
    else:
        assert got is not None
        assert [i for i, r in enumerate(chosen) if r is got] == [i for i, r in enumerate(full) if r is expected]
        assert got.cost == expected.cost


def test_lookahead_towards_a_fixture_measures_the_distance_to_its_centre():
    from ropeplan.control import MPPIConfig, MujocoRollout
    from ropeplan.planning.plan_grasp import lookahead
    from ropeplan.sim import make_trial

    trial = make_trial("threading", 0)
    w = trial.world
    mppi = MPPIConfig(samples=6, horizon=5, seed=0)
    with MujocoRollout() as backend:
        d_fixture = lookahead(w, horizon=2, mppi=mppi, backend=backend, fixture="loop1")
        assert d_fixture == pytest.approx(float(np.linalg.norm(w.keypoint() - w.skeleton["loop1"].mean(axis=0))))
        w.restore(trial.initial)
        d_goal = lookahead(w, horizon=2, mppi=mppi, backend=backend)
        assert d_goal == pytest.approx(float(np.linalg.norm(w.keypoint() - np.asarray(trial.scene.goal_point))))
        with pytest.raises(ValueError, match="unknown obstacle loop 'loop7'"):
            lookahead(w, horizon=1, mppi=mppi, backend=backend, fixture="loop7")
    assert d_goal > d_fixture  # the goal lies beyond all three fixtures


def test_the_planning_worker_count_uses_every_core_only_where_the_count_cannot_change_the_trial(monkeypatch):
    from ropeplan import process
    from ropeplan.planning import candidate_pool

    monkeypatch.delenv(process.CORES_ENV, raising=False)
    assert 1 <= process.available_cores() <= (os.cpu_count() or 1)
    monkeypatch.setenv(process.CORES_ENV, "16")  # a benchmark's share of the cores for this trial
    assert process.available_cores() == 16
    assert candidate_pool.planning_worker_count(None, seeded=True) == 16
    assert candidate_pool.planning_worker_count(None, seeded=False) == 2  # OMPL seeded per worker: a fixed count
    assert candidate_pool.planning_worker_count(1, seeded=True) == 1
    assert candidate_pool.planning_worker_count(3, seeded=False) == 3
    for bad in ("0", "two", ""):
        monkeypatch.setenv(process.CORES_ENV, bad)
        with pytest.raises(ValueError, match="ROPEPLAN_CORES: expected a whole number of cores of at least 1"):
            process.available_cores()
