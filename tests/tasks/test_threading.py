"""Algorithm 2's pieces: hand-over candidates, methods, the threading cost's extra terms, input checks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ropeplan.control.costs import disc_penetrated, threading_cost
from ropeplan.control.rollout import RolloutResult
from ropeplan.planning.plan_grasp import GraspPlan, Strategy
from ropeplan.sim import ThreadingScene, UntangleScene, make_world
from ropeplan.sim.robot import GripperDescription
from ropeplan.tasks.handovers import threading_candidates
from ropeplan.tasks.policies import SignatureThreading, SignatureThreadingMethod, TampThreadingMethod
from ropeplan.tasks.record import TrialRecord
from ropeplan.tasks.registry import check_method, methods_for
from ropeplan.tasks.threading import (
    THREADING_METHODS,
    THREADING_NOISE,
    Episode,
    ThreadingConfig,
    ThreadingMethod,
    threading,
)
from ropeplan.topology import GLSignature, biot_savart_field


def test_hand_over_candidates_alternate_grippers_and_start_at_the_tip():
    cands = threading_candidates({"left": None, "right": 0.95}, 0.9, n=10, std=0.04, rng=np.random.default_rng(0))
    assert len(cands) == 10
    assert cands[0].locs == {"left": 1.0, "right": None}
    for c in cands:
        assert c.handover
        assert c.strategy == {"left": Strategy.GRASP, "right": Strategy.RELEASE}
        assert c.moving == ("left",) and c.releasing == ("right",)
        assert 0.0 <= c.locs["left"] <= 1.0 and c.locs["right"] is None
    locs = np.array([c.locs["left"] for c in cands[1:]])
    assert abs(np.median(locs) - 0.9) < 0.05 and locs.std() > 0.0  # N(0.9, 0.04)
    again = threading_candidates({"left": None, "right": 0.95}, 0.9, n=10, std=0.04, rng=np.random.default_rng(0))
    assert again == cands


def test_hand_over_locs_are_reflected_into_the_rope():
    cands = threading_candidates({"left": 0.97, "right": None}, 1.0, n=200, std=0.04, rng=np.random.default_rng(1))
    locs = np.array([c.locs["right"] for c in cands])
    assert locs.max() <= 1.0 and locs.min() > 0.8
    assert np.mean(locs[1:] < 1.0) == 1.0  # a sample past the tip comes back inside, never clipped onto it
    assert all(c.strategy == {"left": Strategy.RELEASE, "right": Strategy.GRASP} for c in cands)


def test_with_nothing_held_every_gripper_grasps_the_same_loc():
    cands = threading_candidates({"left": None, "right": None}, 1.0, n=3, std=0.04, rng=np.random.default_rng(0))
    for c in cands:
        assert not c.handover
        assert c.strategy == {"left": Strategy.GRASP, "right": Strategy.GRASP}
        assert c.locs["left"] == c.locs["right"]


def test_hand_over_needs_a_free_gripper_and_a_candidate():
    with pytest.raises(ValueError, match="every gripper holds the rope"):
        threading_candidates({"left": 0.5, "right": 0.9}, 1.0, n=3, std=0.04, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="at least one candidate"):
        threading_candidates({"left": None, "right": 0.9}, 1.0, n=0, std=0.04, rng=np.random.default_rng(0))


def test_methods_are_configurations_with_checked_fields():
    assert set(THREADING_METHODS) == {"signature", "signature-paper", "wang", "tamp5", "tamp50"}
    # ropeplan's row and the paper's differ only in the planner of a hand-over
    assert THREADING_METHODS["signature"].whole_body and not THREADING_METHODS["signature-paper"].whole_body
    assert type(THREADING_METHODS["signature-paper"]) is type(THREADING_METHODS["signature"])
    assert THREADING_METHODS["tamp50"] == TampThreadingMethod("tamp50", horizon=50, lookahead_noise=THREADING_NOISE)
    # each configuration holds what its method decides: Wang's its name, arm planner and "near the fixture"
    assert dataclasses.asdict(THREADING_METHODS["wang"]) == {"name": "wang", "whole_body": True, "tool_distance": 0.08}
    with pytest.raises(ValueError, match="horizon"):
        TampThreadingMethod("x", horizon=0)
    with pytest.raises(ValueError, match="name"):
        ThreadingMethod("")
    # the paper's table, and the registered ablation beside it
    assert {k: v for k, v in methods_for("threading").items() if k != "signature-topo"} == THREADING_METHODS
    assert list(methods_for("threading"))[len(THREADING_METHODS) :] == ["signature-topo"]
    with pytest.raises(ValueError, match="not a method of threading"):
        check_method("threading", "no-signature")
    with pytest.raises(ValueError, match="unknown task"):
        methods_for("knitting")


def test_threading_config_uses_the_papers_threading_constants():
    cfg = ThreadingConfig()
    assert cfg.candidates == 10 and cfg.loc_std == 0.04 and cfg.scootch == 0.005 and cfg.back_off == 0.05
    assert cfg.plan_grasp.weights.goal_signature == 200.0  # the goal-signature penalty counted twice
    assert cfg.mppi.noise_variance == pytest.approx(np.deg2rad(1.0))
    with pytest.raises(ValueError, match="candidates: expected at least 1"):
        ThreadingConfig(candidates=0)
    with pytest.raises(ValueError, match="loc_std"):
        ThreadingConfig(loc_std=float("nan"))
    with pytest.raises(ValueError, match="max_iterations"):
        ThreadingConfig(max_iterations=0)


def test_subgoal_signatures_thread_the_fixtures_in_order():
    assert ThreadingScene().subgoals() == (
        GLSignature.from_elements([(1, 0, 0)]),
        GLSignature.from_elements([(1, 1, 0)]),
        GLSignature.from_elements([(1, 1, 1)]),
    )


def _rollout(torso: np.ndarray) -> RolloutResult:
    k, t1 = torso.shape[:2]
    rope = np.zeros((k, t1, 5, 3))
    rope[..., 0] = np.linspace(0, 1, 5)
    return RolloutResult(
        rope=rope,
        tools=np.zeros((k, t1, 2, 3)),
        contacts=np.zeros((k, t1)),
        fingers=np.zeros((k, t1, 2)),
        torso=torso,
        grasping=np.array([False, True]),
        grasp_locs=np.array([np.nan, 1.0]),
        unstable=np.zeros(k, dtype=bool),
        controls=np.zeros((k, t1 - 1, 18)),
        durations=np.full(k, 0.2),
    )


def test_threading_cost_has_the_field_and_torso_terms():
    scene = ThreadingScene()
    grippers = tuple(GripperDescription(n, (), (), "", "", "", "", (0.0, 0.0, 0.0), ()) for n in ("left", "right"))
    cost = threading_cost(skeleton=scene.skeleton(), fixture="loop1", keypoint_loc=1.0, grippers=grippers)
    assert {"keypoint", "field", "torso"} <= set(cost.names())
    torso = np.zeros((2, 4, 2))
    torso[0, :, 1] = 0.2  # upright at the target pitch
    torso[1, :, 1] = 0.7  # leaning 0.5 rad off it at every step
    _, terms = cost.evaluate(_rollout(torso))
    assert terms["torso"] == pytest.approx([0.0, 0.75 * 3 * 0.5])
    with pytest.raises(ValueError, match="unknown obstacle loop 'loop9'"):
        threading_cost(skeleton=scene.skeleton(), fixture="loop9", keypoint_loc=1.0, grippers=grippers)


def test_pass_through_moves_the_threading_goal_past_the_fixture_along_the_disc_normal():
    scene = ThreadingScene()
    skeleton = scene.skeleton()
    loop = skeleton["loop2"]
    centre = loop.mean(axis=0)
    normal = biot_savart_field(loop, centre[None])[0]
    normal /= np.linalg.norm(normal)
    grippers = tuple(GripperDescription(n, (), (), "", "", "", "", (0.0, 0.0, 0.0), ()) for n in ("left", "right"))
    rollout = _rollout(np.zeros((1, 4, 2)))
    rollout.rope[..., -1, :] = centre + 0.06 * normal  # the tip 6 cm past the centre, at every step
    kw = {"skeleton": skeleton, "fixture": "loop2", "keypoint_loc": 1.0, "grippers": grippers}
    _, past = threading_cost(**kw, pass_through=0.06).evaluate(rollout)
    _, centred = threading_cost(**kw).evaluate(rollout)
    assert past["keypoint"] == pytest.approx([0.0], abs=1e-9)
    # the paper's goal, the centre: the tip is 0.06 m from it at each of the 3 steps after the first
    weight = next(t.weight for t in threading_cost(**kw).terms if t.name == "keypoint")
    assert centred["keypoint"] == pytest.approx([weight * 3 * 0.06])
    # the goal lies inside the disc test's zone, so a tip that reaches it triggers the hand-over planner
    assert disc_penetrated(centre + 0.06 * normal, loop) and not disc_penetrated(centre - 0.01 * normal, loop)
    with pytest.raises(ValueError, match="pass_through: expected a non-negative distance"):
        threading_cost(**kw, pass_through=-0.1)


@pytest.mark.parametrize(
    ("configuration", "field", "value", "match"),
    [
        (SignatureThreadingMethod, "tip_slack", 1.0, "tip_slack: expected a loc"),
        (TampThreadingMethod, "lookahead_noise", -1.0, "lookahead_noise: expected a positive variance or None"),
    ],
)
def test_threading_method_checks_its_threading_settings(configuration, field, value, match):
    with pytest.raises(ValueError, match=match):
        configuration("x", **{field: value})


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("pass_through", -0.01, "pass_through: expected a distance"),
        ("pass_through_free", -0.1, "pass_through_free: expected a loc offset"),
        ("budget_s", 0.0, "ThreadingConfig.budget_s: expected a positive number"),
    ],
)
def test_the_threading_loop_checks_its_trigger_and_budget(field, value, match):
    with pytest.raises(ValueError, match=match):
        ThreadingConfig(**{field: value})


def test_threading_needs_a_threading_scene():
    world = make_world(UntangleScene())
    with pytest.raises(ValueError, match="needs a threading scene"):
        threading(world, method=THREADING_METHODS["signature"], seed=0)


class _StubWorld:
    """What the threading bookkeeping reads from a world."""

    def __init__(self) -> None:
        self.scene = ThreadingScene()
        self.skeleton = self.scene.skeleton()
        self.live = GLSignature.from_elements([(0, 0, 0)])

    def grasp_locs(self):
        return {"left": None, "right": 0.95}

    def signature(self):
        return self.live


def test_the_pass_through_comes_after_a_rejected_disc_plan_and_ends_with_the_fixture():
    from ropeplan.tasks.protocol import protocol_for

    world = _StubWorld()  # the right gripper holds loc 0.95: 0.05 of cable free beyond it
    record = TrialRecord(task="threading", method="signature", seed=0)
    loop = protocol_for("threading").loop  # the protocol's trigger, the same for every method
    assert isinstance(loop, ThreadingConfig)
    assert loop.pass_through_on_rejection and loop.pass_through == 0.06 and loop.pass_through_free == 0.03
    state = Episode(world, THREADING_METHODS["signature"], 0, loop, None, record)  # type: ignore[arg-type]
    assert state.pass_through() == 0.0  # aimed at the centre until a disc plan is rejected
    state.disc_plan_rejected()
    assert state.pass_through() == 0.06
    world.grasp_locs = lambda: {"left": 0.98, "right": None}  # 0.02 free: the holding hand would enter the fixture
    assert state.pass_through() == 0.0
    world.grasp_locs = lambda: {"left": None, "right": 0.95}
    state.advance("signature reached")
    assert state.stage == 1 and state.pass_through() == 0.0  # the next fixture starts at its centre again
    paper = Episode(world, THREADING_METHODS["signature-paper"], 0, loop, None, record)  # type: ignore[arg-type]
    paper.disc_plan_rejected()
    assert paper.pass_through() == 0.06  # every method of the table has the same trigger
    bare = Episode(world, THREADING_METHODS["signature"], 0, ThreadingConfig(), None, record)  # type: ignore[arg-type]
    bare.disc_plan_rejected()
    assert bare.pass_through() == 0.0  # the loop's default, the paper's rule: always the centre


def test_the_live_signature_completes_subgoals_and_a_lasting_fall_back_sends_the_planner_back():
    world = _StubWorld()
    record = TrialRecord(task="threading", method="signature", seed=0)
    state = Episode(world, THREADING_METHODS["signature"], 0, ThreadingConfig(), None, record)  # type: ignore[arg-type]
    assert (state.stage, state.fixture, state.achieved()) == (0, "loop1", GLSignature.from_elements([(0, 0, 0)]))
    assert not state.sync(GLSignature.from_elements([(0, 0, 0)]))
    assert state.sync(GLSignature.from_elements([(1, 1, 0)]))  # two subgoals at once
    assert state.stage == 2 and [m["fixture"] for m in record.milestones] == ["loop1", "loop2"]
    assert state.achieved() == GLSignature.from_elements([(1, 1, 0)])
    assert not state.sync(GLSignature.from_elements([(0, 1, 0)]))  # not on the way: ignored
    fallen = GLSignature.from_elements([(1, 0, 0)])
    for _ in range(state.cfg.fallback_patience - 1):  # a short fall-back (an arm past a fixture) is ignored
        assert not state.sync(fallen)
    assert not state.sync(GLSignature.from_elements([(1, 1, 0)]))  # ... and forgotten when it ends
    for _ in range(state.cfg.fallback_patience - 1):
        assert not state.sync(fallen)
    assert state.stage == 2
    assert state.sync(fallen)  # a lasting one sends the planner back to fixture 2
    assert state.stage == 1 and state.achieved() == fallen
    assert record.events[-1]["what"] == "unthreaded: back to subgoal 2 of 3"
    assert state.sync(GLSignature.from_elements([(1, 1, 0)]))
    assert state.sync(GLSignature.from_elements([(1, 1, 1)]))
    assert not state.threading and state.target().tolist() == list(world.scene.goal_point)
    world.live = GLSignature.from_elements([(1, 1, 1), (0, 0, 0)])
    assert state.observe() == world.live
    assert record.events[-1]["what"] == "signature changed by motion"


def test_tip_slack_centres_the_hand_overs_behind_the_tip_except_at_the_last_fixture():
    method = SignatureThreadingMethod("slack", tip_slack=0.05)
    record = TrialRecord(task="threading", method="slack", seed=0)
    state = Episode(_StubWorld(), method, 0, ThreadingConfig(), None, record)  # type: ignore[arg-type]
    asked = []

    def plan(key_loc, **_):
        asked.append(key_loc)
        return GraspPlan(best=None, results=())

    state.plan = plan  # type: ignore[method-assign]
    policy = SignatureThreading(method)
    policy.back_off = lambda episode: False  # type: ignore[method-assign]
    policy.at_disc(state)
    state.stage, policy.disc_wait = 2, 0  # the last fixture: the tip itself, for the goal after it
    policy.at_disc(state)
    assert asked == [pytest.approx(0.95), 1.0]


@pytest.mark.parametrize(("held", "expected"), [(0.95, 0.06), (0.97, 0.06), (0.975, 0.0), (1.0, 0.0)])
def test_the_goal_lies_past_the_fixture_only_while_the_held_grasp_leaves_cable_free(held, expected):
    world = _StubWorld()
    world.grasp_locs = lambda: {"left": None, "right": held}  # type: ignore[method-assign]
    loop = ThreadingConfig(pass_through=0.06, pass_through_free=0.03)
    state = Episode(world, ThreadingMethod("free"), 0, loop, None, TrialRecord("threading", "free", 0))  # type: ignore[arg-type]
    assert state.pass_through() == expected  # free cable >= 0.03 of the rope (6 cm of Threading's 2 m cable)


@pytest.mark.parametrize(("method", "counted"), [("signature", "fixtures threaded"), ("wang", "fixture discs passed")])
def test_the_iteration_limit_reason_says_how_the_method_counted_fixtures(method, counted):
    # the baselines count a fixture when the tip passes its disc, which the signature may contradict; the reason
    # must not call that "threaded"
    from ropeplan.sim import make_trial

    trial = make_trial("threading", 0)
    config = ThreadingConfig(max_iterations=2, planning_workers=1)
    record = threading(trial.world, method=THREADING_METHODS[method], seed=0, config=config)
    assert record.reason == f"iteration limit (0 of 3 {counted}, signature {trial.world.signature()})"


def test_the_loop_asks_the_policy_at_the_goal_once_the_final_signature_is_live(monkeypatch):
    # a live signature of {(1, 1, 1)} from the start (a stand-in for three hand-overs): iteration 0 completes the
    # subgoals (and resets MPPI), iteration 1 asks the policy at the goal, iterations 2-3 do not ask again
    from ropeplan.sim import make_trial

    monkeypatch.setattr(Episode, "observe", lambda self: self.subgoals[-1])
    asked: list[int] = []

    class Asking(SignatureThreading):
        def at_goal(self, episode):
            asked.append(episode.record.iterations)
            return False

    trial = make_trial("threading", 0)
    policy = Asking(THREADING_METHODS["signature"])
    threading(trial.world, method=policy, seed=0, config=ThreadingConfig(max_iterations=4, planning_workers=1))
    assert asked == [1]


@pytest.mark.slow
def test_a_trial_with_seeded_plans_is_the_same_at_any_number_of_planning_workers():
    """The Threading protocol plans lazily with seeded plans: a candidate's simulation does not depend on the
    worker or on how many there are, and with one worker the candidates pass through the trial's own world, which
    is left exactly as it was. Seed 0 plans at the first disc within its first 30 iterations (at which iterations
    depends on the CPU's floating point: 24, 24 and 28 on one machine type, 20 on another), and every record of the
    three worker counts is the same."""
    from ropeplan.sim import make_trial
    from ropeplan.tasks.protocol import protocol_for

    timings = ("wall_time_s", "planning_times_s", "mpc_times_s", "phase_times_s")
    records = []
    for workers in (1, 2, 3):
        trial = make_trial("threading", 0)
        config = protocol_for("threading").with_limits(max_iterations=30, planning_workers=workers).loop
        record = threading(trial.world, method=THREADING_METHODS["signature"], seed=0, config=config).to_dict()
        records.append({k: v for k, v in record.items() if k not in timings})
    one, *others = records
    assert one["regrasps"] and all(g["candidates"] > 0 for g in one["regrasps"])  # planned: the workers had work
    for other in others:
        assert other == one
