"""Each threading policy's decisions, on a stub episode that records what it was asked (no simulation)."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from ropeplan.planning.lookahead import Lookahead, LookaheadConfig
from ropeplan.planning.plan_grasp import GraspPlan
from ropeplan.tasks.policies import SignatureThreading, TampThreading, WangThreading
from ropeplan.tasks.threading import THREADING_METHODS, threading_policy
from ropeplan.topology import GLSignature

THREADED_1 = GLSignature.from_elements([(1, 0, 0)])
UNTHREADED = GLSignature.from_elements([(0, 0, 0)])


def _plan(signature: GLSignature | None) -> GraspPlan:
    """A plan whose best candidate has ``signature`` (None: no feasible candidate)."""
    if signature is None:
        return GraspPlan(best=None, results=())
    best = SimpleNamespace(signature=signature, end=object())
    return GraspPlan(best=best, results=())  # type: ignore[arg-type]


class StubEpisode:
    """The episode a policy sees, at fixture 1 of 3, holding loc 0.9; plans come from ``plans`` in order."""

    def __init__(self, *plans: GraspPlan, tool_at: float = 0.0, executes: bool = True) -> None:
        self.plans = list(plans)
        self.calls: list[tuple] = []
        self.subgoals = (THREADED_1, GLSignature.from_elements([(1, 1, 0)]), GLSignature.from_elements([(1, 1, 1)]))
        self.stage, self.key_loc, self.signature = 0, 1.0, UNTHREADED
        self.fixture, self.back_off_distance = "loop1", 0.05
        self.lookahead_config = LookaheadConfig()
        self.executes = executes
        grippers = [SimpleNamespace(name="left"), SimpleNamespace(name="right")]
        self.world = SimpleNamespace(
            robot=SimpleNamespace(grippers=grippers),
            tool_position=lambda name: np.array([tool_at, 0.0, 0.0]) if name == "left" else np.array([1.0, 1.0, 1.0]),
        )

    def target(self):
        return np.zeros(3)

    def held_loc(self):
        return 0.9

    def do_scootch(self):
        self.calls.append(("scootch",))

    def disc_plan_rejected(self):
        self.calls.append(("rejected",))

    def plan(self, key_loc, **kwargs):
        self.calls.append(("plan", round(key_loc, 6), kwargs))
        return self.plans.pop(0)

    def execute(self, plan):
        ok = plan.best is not None and self.executes
        self.calls.append(("execute", ok))
        return ok

    def advance(self, how):
        self.calls.append(("advance", how))

    def achieved(self):
        return UNTHREADED

    def next_target(self):
        return "loop2"


def test_each_built_in_method_has_its_policy():
    kinds = {name: type(threading_policy(m)) for name, m in THREADING_METHODS.items()}
    assert kinds == {
        "signature": SignatureThreading,
        "signature-paper": SignatureThreading,
        "wang": WangThreading,
        "tamp5": TampThreading,
        "tamp50": TampThreading,
    }
    assert threading_policy(THREADING_METHODS["signature"]).tracks_signature
    assert not threading_policy(THREADING_METHODS["wang"]).tracks_signature


def test_wang_hands_over_to_the_tip_and_counts_the_fixture_else_backs_off():
    wang = WangThreading(THREADING_METHODS["wang"])
    ep = StubEpisode(_plan(UNTHREADED))
    assert wang.at_disc(ep)  # no signature asked: any executed hand-over at the tip counts
    assert ep.calls == [("plan", 1.0, {"n": 1}), ("execute", True), ("advance", "hand-over to the tip")]
    ep = StubEpisode(_plan(None), _plan(UNTHREADED))
    assert wang.at_disc(ep)  # the tip failed: one candidate at exactly l - 0.05 (held 0.9)
    back = ("plan", 0.85, {"n": 1, "first": 0.85})
    assert ep.calls == [("plan", 1.0, {"n": 1}), ("execute", False), ("scootch",), back, ("execute", True)]


def test_wang_regrasps_at_a_trap_only_with_a_tool_near_the_fixture_and_keeps_watching():
    wang = WangThreading(THREADING_METHODS["wang"])
    assert wang.keeps_trap_when_idle  # the detector is not reset: the check repeats at every stuck iteration
    far = StubEpisode(tool_at=0.09)  # 9 cm from the fixture's centre: nothing planned, nothing moved
    assert not wang.at_trap(far) and far.calls == []
    near = StubEpisode(_plan(UNTHREADED), tool_at=0.07)
    assert wang.at_trap(near) and near.calls == [("plan", 0.85, {"n": 1, "first": 0.85}), ("execute", True)]
    failed = StubEpisode(_plan(None), tool_at=0.07)
    assert not wang.at_trap(failed) and failed.calls[-1] == ("scootch",)
    # "near" is the method's own setting (8 cm, Wang et al.'s)
    assert THREADING_METHODS["wang"].tool_distance == 0.08
    wider = WangThreading(dataclasses.replace(THREADING_METHODS["wang"], tool_distance=0.1))
    assert wider.at_trap(StubEpisode(_plan(UNTHREADED), tool_at=0.09))


def test_tamp_looks_ahead_to_the_next_fixture_at_the_disc_and_to_this_one_at_a_trap():
    tamp = TampThreading(THREADING_METHODS["tamp5"])
    # the protocol's look-ahead (weight 20, its MPPI) with the method's horizon and the threading noise, 1 degree
    mppi = dataclasses.replace(LookaheadConfig().mppi, noise_variance=float(np.deg2rad(1.0)))
    ep = StubEpisode(_plan(UNTHREADED))
    assert tamp.at_disc(ep)
    assert ep.calls[0] == ("plan", 1.0, {"evaluator": Lookahead(5, 20.0, mppi, "loop2")})
    assert ep.calls[-1] == ("advance", "hand-over after penetration")
    ep = StubEpisode(_plan(None))
    assert not tamp.at_trap(ep)  # around l - 0.05 (held 0.9), as the authors' trapped TAMP planner
    trapped = ("plan", 0.85, {"evaluator": Lookahead(5, 20.0, mppi, "loop1")})
    assert ep.calls == [trapped, ("execute", False), ("scootch",)]
    assert not tamp.keeps_trap_when_idle and tamp.method.lookahead_noise == pytest.approx(np.deg2rad(1.0))


def test_the_signature_method_executes_only_the_subgoals_signature_and_then_waits():
    sig = SignatureThreading(THREADING_METHODS["signature"])
    ep = StubEpisode(_plan(UNTHREADED))  # the best hand-over does not thread fixture 1: rejected
    assert not sig.at_disc(ep)
    assert ep.calls == [("plan", 1.0, {"goal_signature": THREADED_1}), ("rejected",)] and sig.disc_wait == 3
    assert not any(sig.at_disc(ep) for _ in range(3)) and len(ep.calls) == 2  # three iterations without a plan
    assert THREADING_METHODS["signature"].disc_cooldown == 3  # the method's own setting
    ep.plans.append(_plan(THREADED_1))
    assert sig.at_disc(ep) and ep.calls[-1] == ("execute", True)  # counted later, by the live signature


def test_the_signature_method_backs_off_unless_that_unthreads_more_than_it_has():
    sig = SignatureThreading(THREADING_METHODS["signature"])
    ep = StubEpisode(_plan(UNTHREADED))
    ep.stage = 1  # at fixture 2 with fixture 1 threaded
    ep.achieved = lambda: THREADED_1  # type: ignore[method-assign]
    assert not sig.at_trap(ep)  # (0, 0, 0) is farther from (1, 1, 0) than (1, 0, 0): not executed
    assert ep.calls == [("plan", 0.85, {"goal_signature": ep.subgoals[1]}), ("scootch",)]
    ep = StubEpisode(_plan(THREADED_1))
    assert sig.at_trap(ep) and ep.calls[-1] == ("execute", True)
    assert not sig.at_final_trap(StubEpisode())  # final_handover is off: nothing planned after the last fixture
    # with it (an ablation, docs/tasks.md) the tip is handed over only if that keeps {(1, 1, 1)}
    handing = SignatureThreading(dataclasses.replace(THREADING_METHODS["signature"], final_handover=True))
    final = StubEpisode(_plan(GLSignature.from_elements([(1, 1, 1)])))
    final.stage = 3  # every fixture threaded
    assert handing.at_final_trap(final) and final.calls[-1] == ("execute", True)
    assert final.calls[0] == ("plan", 1.0, {"goal_signature": final.subgoals[-1]})
    lost = StubEpisode(_plan(GLSignature.from_elements([(1, 1, 0)])))  # the hand-over would lose fixture 3
    assert not handing.at_final_trap(lost) and [c[0] for c in lost.calls] == ["plan"]


class GoalEpisode(StubEpisode):
    """Every fixture threaded; the look-ahead from the hand-over's end state and from now give ``after`` and
    ``now``; the goal's radius is 0.065 m (Threading's)."""

    def __init__(self, plan: GraspPlan, *, after: float, now: float) -> None:
        super().__init__(plan)
        self.stage = 3
        self.world.scene = SimpleNamespace(goal_radius=0.065)
        self.ahead = {True: after, False: now}
        self.notes: list[tuple] = []

    def lookahead(self, horizon, start=None):
        self.calls.append(("lookahead", horizon, start is not None))
        return self.ahead[start is not None]

    def note(self, what, **details):
        self.notes.append((what, details))


@pytest.mark.parametrize(
    ("after", "now", "executed"),
    [(0.05, 0.36, True), (0.30, 0.36, False), (0.295, 0.36, True), (0.05, 0.05, False), (0.05, float("inf"), True)],
)
def test_the_goal_look_ahead_hands_the_tip_over_only_if_that_ends_a_goal_radius_nearer(after, now, executed):
    sig = SignatureThreading(dataclasses.replace(THREADING_METHODS["signature"], goal_lookahead=6))
    ep = GoalEpisode(_plan(GLSignature.from_elements([(1, 1, 1)])), after=after, now=now)
    assert sig.at_goal(ep) is executed
    planned = [("plan", 1.0, {"goal_signature": ep.subgoals[-1]}), ("lookahead", 6, True), ("lookahead", 6, False)]
    assert ep.calls == planned + ([("execute", True)] if executed else [])
    assert ep.notes == [("goal look-ahead", {"keep": now, "hand_over": after})]


def test_the_goal_look_ahead_is_off_by_default_and_needs_a_hand_over_that_keeps_the_final_signature():
    ep = GoalEpisode(_plan(GLSignature.from_elements([(1, 1, 1)])), after=0.0, now=1.0)
    assert not SignatureThreading(THREADING_METHODS["signature-paper"]).at_goal(ep) and ep.calls == []
    sig = SignatureThreading(dataclasses.replace(THREADING_METHODS["signature"], goal_lookahead=6))
    lost = GoalEpisode(_plan(GLSignature.from_elements([(1, 1, 0)])), after=0.0, now=1.0)  # would lose fixture 3
    assert not sig.at_goal(lost) and [c[0] for c in lost.calls] == ["plan"]
    none = GoalEpisode(_plan(None), after=0.0, now=1.0)
    assert not sig.at_goal(none) and [c[0] for c in none.calls] == ["plan"]
    for policy in (WangThreading(THREADING_METHODS["wang"]), TampThreading(THREADING_METHODS["tamp5"])):
        assert not policy.at_goal(ep)  # the baselines plan nothing after the last fixture, as in the paper
    with pytest.raises(ValueError, match="goal_lookahead"):
        dataclasses.replace(THREADING_METHODS["signature"], goal_lookahead=-1)


def test_a_single_candidate_is_at_the_loc_asked_for():
    from ropeplan.tasks.handovers import threading_candidates

    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    (only,) = threading_candidates({"left": None, "right": 0.9}, 0.85, n=1, std=0.04, rng=rng, first=0.85)
    assert only.locs == {"left": 0.85, "right": None} and only.handover
    assert rng.bit_generator.state == state  # one candidate draws nothing from the trial's generator
    tip, *_ = threading_candidates({"left": None, "right": 0.9}, 0.85, n=3, std=0.04, rng=rng)
    assert tip.locs["left"] == 1.0
