"""Threading with the G_L-signature (the paper's Algorithm 2) and its baselines, as method objects.

The cable must pass through the scene's fixtures in order, then its tip must reach the goal. Each subgoal j has a
goal signature (through fixture 1; 1 and 2; 1, 2 and 3: :meth:`~ropeplan.sim.scenes.ThreadingScene.subgoals`).
While a fixture is the target, MPPI runs the threading cost (point reaching towards the fixture's centre plus the
magnetic-field term); each iteration checks whether the tip has penetrated the fixture's disc and whether the
controller is trapped:

- **penetrated** (``signature``): plan alternating single-gripper grasps (the free gripper grasps near the tip, the
  other lets go: a hand-over) with the keypoint at the tip; the best candidate is executed only if its signature
  is the subgoal's. If no candidate is feasible, the MPPI keypoint "scootches" 5 mm back along the cable (never
  behind the held loc) and the trapped planner's hand-over behind the held loc is tried (Wang et al.'s rule: the
  tip is then usually too close to the holding hand for the other one to take it).
- **trapped** (``signature``): plan hand-overs around ``l - 0.05`` (l: the held loc) scored towards the subgoal's
  signature, and execute the best unless it would move the signature away from the subgoal (unthread a fixture:
  the authors execute it anyway); if none is executed, scootch.
- a subgoal is done when the live state's signature is its goal signature (``signature``); a live signature that
  stays at an earlier subgoal's for ``fallback_patience`` iterations sends the planner back to it. Every signature
  change without a grasp change is recorded in the trial's ``events``.

After the last fixture, MPPI brings the tip to the goal (``signature``, with ``goal_lookahead``: first the tip may be
handed to the other gripper, if a short MPPI look-ahead says that brings it nearer the goal); success needs the tip
inside the goal radius **and** the final signature {(1, 1, 1)}. Failure at the iteration limit (325) or on
instability, with the reason recorded.

Baselines (facts 8.6): ``wang`` (Wang et al.: on penetration, hand over to the tip directly, no sampling or costs,
and count the fixture as threaded when that works; when trapped, regrasp behind the held loc only if a tool is
within 8 cm of the fixture's centre) and ``tamp5``/``tamp50`` (the same hand-over candidates, each followed by H
MPPI steps towards the next target and scored by the keypoint's final distance; no signature terms).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import ExitStack, closing
from dataclasses import dataclass, field, replace
from typing import cast

import numpy as np

from ropeplan.control import MPPI, GraspGoal, MPPIConfig, MujocoRollout, RolloutBackend, TrapConfig, TrapDetector
from ropeplan.control.costs import Cost, disc_penetrated, point_reaching_cost, threading_cost
from ropeplan.planning.candidate_pool import CandidatePool, trial_pool
from ropeplan.planning.candidate_simulator import CandidateEvaluator
from ropeplan.planning.lookahead import LookaheadConfig
from ropeplan.planning.plan_grasp import (
    Blocklist,
    GraspCostWeights,
    GraspPlan,
    PlanGraspConfig,
    plan_grasp,
)
from ropeplan.planning.simulate import lookahead
from ropeplan.sim.world import Snapshot, World
from ropeplan.tasks.episode import Decision, EpisodeTask, run_episode
from ropeplan.tasks.handovers import threading_candidates
from ropeplan.tasks.methods import BUILTIN, Algorithm, configuration_class, entries, entry, policy_class
from ropeplan.tasks.policies import ThreadingMethod, ThreadingPolicy
from ropeplan.tasks.record import Event, TrialEnd, TrialRecord, elements_of, iteration_limit, regrasp_summary
from ropeplan.tasks.recording import Recorder, show_grasp_change
from ropeplan.topology import GLSignature
from ropeplan.validation import check_fields

THREADING_NOISE = float(np.deg2rad(1.0))
"""The paper's MPPI noise for threading (facts 8.6), also the TAMP look-ahead's there (as in the authors' code)."""
THREADING_METHODS = {
    e.name: configuration_class(e, ThreadingMethod)(e.name, **e.settings)
    for e in BUILTIN
    if e.algorithm is Algorithm.THREADING
}
"""Alg. 2's built-in methods (:data:`ropeplan.tasks.methods.BUILTIN`)."""


def threading_methods() -> dict[str, ThreadingMethod]:
    """The registered Threading methods, configured."""
    return {e.name: configuration_class(e, ThreadingMethod)(e.name, **e.settings) for e in entries("threading")}


def threading_policy(method: ThreadingMethod) -> ThreadingPolicy:
    """The policy of a registered Threading method (:mod:`ropeplan.tasks.methods`: the entry of ``method.name``),
    configured by ``method``.

    Raises:
        ValueError: when no Threading method of that name is registered.
    """
    policy: ThreadingPolicy = policy_class(entry("threading", method.name))(method)
    return policy


@dataclass(frozen=True)
class ThreadingConfig:
    """Attributes: max_iterations (None: the scene's 325), candidates (hand-over locs per plan: the tip, then
    N(keypoint, loc_std)), loc_std, scootch (how far the MPPI keypoint moves back along the cable when no plan is
    found), back_off (the trapped planner's keypoint, this far behind the held loc: the paper's l - 0.05),
    fallback_patience (``signature``: iterations the live signature may
    sit at an earlier subgoal's before the planner goes back to that subgoal), planning_workers (see
    :class:`~ropeplan.tasks.point_reaching.PointReachingConfig`), mppi (the paper's threading noise, deg2rad(1)),
    trap, plan_grasp (the goal-signature penalty counted twice, as in the authors' threading planner: 200 per
    unit); budget_s (simulated seconds of the controller, MPPI's control steps; None: the iteration limit alone;
    :mod:`ropeplan.tasks.protocol`); lookahead (how a method's look-ahead runs and is priced:
    :class:`~ropeplan.planning.lookahead.LookaheadConfig`).

    The disc trigger's pass-through: ``pass_through`` (m) puts MPPI's threading goal that far past the fixture's
    centre along the disc's normal (0: the centre, as the paper), while the held grasp leaves at least
    ``pass_through_free`` (loc) of the cable free beyond it; aimed at the centre, the tip stops in the fixture's
    plane, where no hand-over can thread it, and a gripper that holds the tip itself would be driven into the
    fixture. With ``pass_through_on_rejection`` it applies at a fixture only after a plan at its disc was rejected
    because its best hand-over did not reach the subgoal's signature, until the fixture is threaded or lost.
    """

    max_iterations: int | None = None
    candidates: int = 10
    loc_std: float = 0.04
    scootch: float = 0.005
    back_off: float = 0.05
    fallback_patience: int = 10
    planning_workers: int | None = None
    mppi: MPPIConfig = field(default_factory=lambda: MPPIConfig(noise_variance=THREADING_NOISE))
    trap: TrapConfig = field(default_factory=TrapConfig)
    plan_grasp: PlanGraspConfig = field(
        default_factory=lambda: PlanGraspConfig(weights=GraspCostWeights(goal_signature=200.0))
    )
    budget_s: float | None = None
    pass_through: float = 0.0
    pass_through_free: float = 0.0
    pass_through_on_rejection: bool = False
    lookahead: LookaheadConfig = field(default_factory=LookaheadConfig)

    def __post_init__(self) -> None:
        if self.budget_s is not None:
            check_fields(self, positive=("budget_s",))
        if not 0.0 <= self.pass_through <= 0.5:
            raise ValueError(f"pass_through: expected a distance in [0, 0.5] m, got {self.pass_through}")
        if not 0.0 <= self.pass_through_free < 1.0:
            raise ValueError(f"pass_through_free: expected a loc offset in [0, 1), got {self.pass_through_free}")
        if self.max_iterations is not None and self.max_iterations < 1:
            raise ValueError(f"max_iterations: expected a positive number or None, got {self.max_iterations}")
        counted = ("candidates", "fallback_patience") + (() if self.planning_workers is None else ("planning_workers",))
        for name in counted:
            if getattr(self, name) < 1:
                raise ValueError(f"{name}: expected at least 1, got {getattr(self, name)}")
        for name in ("loc_std", "scootch", "back_off"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name}: expected a non-negative number, got {getattr(self, name)}")


class Episode:
    """One trial's state: the stage (subgoal index), the MPPI keypoint loc, the grasps MPPI holds; and the planning
    steps every method shares (:class:`~ropeplan.tasks.policies.threading_base.ThreadingEpisode`)."""

    def __init__(
        self,
        world: World,
        method: ThreadingMethod,
        seed: int,
        cfg: ThreadingConfig,
        pool: CandidatePool | None,
        record: TrialRecord,
    ) -> None:
        scene = world.scene
        self.world, self.method, self.cfg, self.pool, self.record = world, method, cfg, pool, record
        self.rng = np.random.default_rng(seed)
        self.subgoals: tuple[GLSignature, ...] = scene.subgoals()  # type: ignore[attr-defined]
        self.order: tuple[str, ...] = scene.threading_order  # type: ignore[attr-defined]
        self.goal = np.asarray(scene.goal_point, dtype=float)
        self.stage = 0
        self.key_loc = float(scene.keypoint_loc)
        self.held = GraspGoal(dict(world.grasp_locs()))
        self.unthreaded = GLSignature.through(list(world.skeleton), [])
        self.signature = world.signature()
        self.fallen_for = 0
        self.rejected_here = False
        self.recorder: Recorder | None = None

    # -- what MPPI aims at -------------------------------------------------------------------------------------------
    def phase(self) -> str:
        """What MPPI does now, for a video's caption."""
        return f"MPPI to {self.fixture}" if self.threading else "MPPI to the goal"

    @property
    def threading(self) -> bool:
        return self.stage < len(self.subgoals)

    @property
    def fixture(self) -> str:
        return self.order[self.stage]

    def target(self) -> np.ndarray:
        return self.world.skeleton[self.fixture].mean(axis=0) if self.threading else self.goal

    def cost(self) -> Cost:
        w = self.world
        if self.threading:
            return threading_cost(
                skeleton=w.skeleton,
                fixture=self.fixture,
                pass_through=self.pass_through(),
                keypoint_loc=self.key_loc,
                grippers=w.robot.grippers,
                grasp_goal=self.held,
            )
        return point_reaching_cost(
            goal_point=self.goal, keypoint_loc=w.scene.keypoint_loc, grippers=w.robot.grippers, grasp_goal=self.held
        )

    def pass_through(self) -> float:
        """How far past the fixture's centre MPPI aims (:attr:`ThreadingConfig.pass_through`): only while the held
        grasp leaves at least ``pass_through_free`` of the cable free; a gripper
        that holds the tip would itself be driven into the fixture, where no other gripper can take the cable past
        it (seed 0: 200 iterations of rejected hand-overs at fixture 3). With ``pass_through_on_rejection``, only
        after a disc plan at this fixture was rejected (:meth:`disc_plan_rejected`)."""
        c = self.cfg
        if c.pass_through_on_rejection and not self.rejected_here:
            return 0.0
        return c.pass_through if self.held_loc() <= 1.0 - c.pass_through_free else 0.0

    # -- planning ----------------------------------------------------------------------------------------------------
    def held_loc(self) -> float:
        locs = [loc for loc in self.world.grasp_locs().values() if loc is not None]
        return max(locs) if locs else 1.0

    def disc_plan_rejected(self) -> None:
        """A plan at the current fixture's disc was rejected: its best hand-over did not reach the subgoal's
        signature (:attr:`ThreadingConfig.pass_through_on_rejection` then aims MPPI past the fixture)."""
        self.rejected_here = True

    def do_scootch(self) -> None:
        """No plan: move the MPPI keypoint back along the cable (never behind the held loc)."""
        self.key_loc = max(self.key_loc - self.cfg.scootch, self.held_loc())

    def plan(
        self,
        key_loc: float,
        *,
        n: int | None = None,
        goal_signature: GLSignature | None = None,
        evaluator: CandidateEvaluator | None = None,
        first: float = 1.0,
    ) -> GraspPlan:
        """Hand-over candidates around ``key_loc`` (the first at ``first``), simulated and scored (towards
        ``goal_signature``), then by ``evaluator`` (a look-ahead: :class:`~ropeplan.planning.lookahead.Lookahead`)."""
        w, m = self.world, self.method
        candidates = threading_candidates(
            w.grasp_locs(), key_loc, n=n or self.cfg.candidates, std=self.cfg.loc_std, rng=self.rng, first=first
        )
        cfg = self.cfg.plan_grasp
        if m.whole_body != cfg.execution.whole_body:
            cfg = replace(cfg, execution=replace(cfg.execution, whole_body=m.whole_body))
        t0 = time.perf_counter()
        plan = plan_grasp(
            w,
            keypoint_loc=key_loc,
            blocklist=Blocklist(),
            rng=self.rng,
            goal_signature=goal_signature,
            config=cfg,
            pool=self.pool,
            candidates=candidates,
            evaluator=evaluator,
        )
        self.record.planning_times_s.append(time.perf_counter() - t0)
        self.record.regrasps.append(regrasp_summary(self.record.iterations, plan))
        return plan

    @property
    def back_off_distance(self) -> float:
        """How far behind the held loc the trapped planners hand over (the paper's l - 0.05)."""
        return self.cfg.back_off

    @property
    def lookahead_config(self) -> LookaheadConfig:
        """How the protocol runs and prices a method's look-ahead."""
        return self.cfg.lookahead

    def lookahead(self, horizon: int, start: Snapshot | None = None) -> float:
        """The keypoint's distance to the goal after ``horizon`` MPPI steps towards it from ``start`` (None: the
        world's state now) with the grasps held there: the loop's MPPI settings, seed 0, no grasp dynamics
        (:func:`~ropeplan.planning.simulate.lookahead`); the world is left as it was and the trial's generators
        are not drawn from."""
        w = self.world
        now = w.snapshot()
        mppi = replace(self.cfg.mppi, seed=0)
        try:
            if start is not None:
                w.restore(start)
            with closing(MujocoRollout()) as backend:
                return lookahead(w, horizon=horizon, mppi=mppi, backend=backend, grasp_dynamics=False)
        finally:
            w.restore(now)

    def note(self, what: str, **details: float) -> None:
        """Record an event of this iteration in the trial's ``events`` (a policy's decision and its numbers)."""
        self.record.events.append(cast(Event, {"iteration": self.record.iterations, "what": what, **details}))

    def execute(self, plan: GraspPlan) -> bool:
        """Make the best candidate's end state the world's (shown to the recorder first); False when there is
        none."""
        best = plan.best
        if best is None or best.end is None:
            return False
        show_grasp_change(self.recorder, self.world, best, self.record.iterations, "hand-over")
        self.world.restore(best.end)
        self.held = GraspGoal(dict(self.world.grasp_locs()))
        self.signature = self.world.signature()
        self.record.grasps.append(dict(self.held.locs))
        self.record.signatures.append(elements_of(self.signature))
        return True

    def observe(self) -> GLSignature:
        """The live signature; a change without a grasp change (the arm or the cable moved across a fixture's
        loop) is recorded as an event."""
        live = self.world.signature()
        if live != self.signature:
            self.record.events.append(
                {
                    "iteration": self.record.iterations,
                    "what": "signature changed by motion",
                    "from": elements_of(self.signature),
                    "to": elements_of(live),
                }
            )
            self.signature = live
        return live

    def sync(self, live: GLSignature) -> bool:
        """The ``signature`` method's subgoal bookkeeping: a live signature equal to a later subgoal's completes it
        (and any before it). Returns whether the stage changed.

        A signature that falls back to an earlier subgoal's (or to the unthreaded one) sends the planner back to
        that subgoal only after it has stayed there ``fallback_patience`` iterations: the grasp loop runs along
        the arm, so an arm reaching past a fixture can change the signature for a moment; a fall-back that lasts
        means the cable is out of the fixture (on trial 1 it never came back, and the planner rejected every
        hand-over for 250 iterations).
        """
        implied = next((j + 1 for j, goal in enumerate(self.subgoals) if live == goal), None)
        if implied is None and live == self.unthreaded:
            implied = 0
        if implied is None or implied == self.stage:
            self.fallen_for = 0
            return False
        if implied < self.stage:
            self.fallen_for += 1
            if self.fallen_for < self.cfg.fallback_patience:
                return False
            self.fallen_for = 0
            self.record.events.append(
                {
                    "iteration": self.record.iterations,
                    "what": f"unthreaded: back to subgoal {implied + 1} of {len(self.subgoals)}",
                    "to": elements_of(live),
                }
            )
            self.stage = implied
            self.rejected_here = False
            self.key_loc = float(self.world.scene.keypoint_loc)
            return True
        self.fallen_for = 0
        while self.stage < implied:
            self.advance("signature reached")
        return True

    def achieved(self) -> GLSignature:
        """The signature of the threading done so far: the last completed subgoal's, or the unthreaded one."""
        return self.subgoals[self.stage - 1] if self.stage > 0 else self.unthreaded

    def next_target(self) -> str | None:
        """The look-ahead's target after the current fixture: the next fixture, or None for the final goal."""
        return self.order[self.stage + 1] if self.stage + 1 < len(self.order) else None

    def advance(self, how: str) -> None:
        self.record.milestones.append(
            {
                "iteration": self.record.iterations,
                "subgoal": self.stage,
                "fixture": self.fixture,
                "how": how,
                "signature": elements_of(self.world.signature()),
            }
        )
        self.stage += 1
        self.rejected_here = False
        self.key_loc = float(self.world.scene.keypoint_loc)


def threading(
    world: World,
    *,
    method: ThreadingMethod | ThreadingPolicy,
    seed: int,
    config: ThreadingConfig | None = None,
    backend: RolloutBackend | None = None,
    on_iteration: Callable[[TrialRecord], None] | None = None,
    recorder: Recorder | None = None,
) -> TrialRecord:
    """Algorithm 2 (or a baseline) on ``world`` (a Threading trial, advanced in place), with ``method`` (a built-in
    method's configuration, or a policy instance, which this trial then owns); ``recorder`` as for
    :func:`~ropeplan.tasks.point_reaching.point_reaching`. The iterations are those of the one episode loop
    (:func:`ropeplan.tasks.episode.run_episode`) with :class:`ThreadingTask`."""
    cfg = config or ThreadingConfig()
    scene = world.scene
    if not hasattr(scene, "subgoals") or not getattr(scene, "threading_order", ()):
        raise ValueError(
            f"world: the threading task needs a threading scene (obstacle loops to thread in order), got {scene.name!r}"
        )
    policy = threading_policy(method) if isinstance(method, ThreadingMethod) else method
    record = TrialRecord.start(world, policy.name, seed)
    with ExitStack() as resources:
        pool = trial_pool(world, cfg.planning_workers, seeded=cfg.plan_grasp.execution.seeded_plans, seed=seed)
        if pool is not None:
            resources.enter_context(closing(pool))
        state = Episode(world, policy.method, seed, cfg, pool, record)
        state.recorder = recorder
        mppi = MPPI.for_world(world, replace(cfg.mppi, seed=seed))
        rollouts = backend or resources.enter_context(closing(MujocoRollout()))
        return run_episode(
            world,
            ThreadingTask(state, policy),
            record=record,
            mppi=mppi,
            trap=TrapDetector(cfg.trap),
            rollouts=rollouts,
            limit=iteration_limit(scene.max_iterations, cfg.max_iterations, cfg.budget_s),
            budget_s=cfg.budget_s,
            recorder=recorder,
            on_iteration=on_iteration,
        )


class ThreadingTask(EpisodeTask):
    """Algorithm 2's part of the episode loop: the live signature observed (and, for a policy that tracks it, the
    subgoals it completes), the tip's distance to the current target, success at the goal in the final signature;
    the policy asked at the fixture's disc, at a trap, at the goal and at a trap after the last fixture (see the
    module's text). No grasp dynamics, as in the authors' code: grasps change only by hand-overs, so a finger that
    MPPI's noise drifts open never drops the cable."""

    grasp_dynamics = False

    def __init__(self, state: Episode, policy: ThreadingPolicy) -> None:
        self.state, self.policy = state, policy
        self.final = state.subgoals[-1]
        self.live = state.signature
        self.tip = state.world.keypoint()
        self.synced = False  # whether this iteration's observation changed the stage
        self.at_goal_asked = False  # whether the policy was asked at the goal stage since it began
        # the signature methods count a fixture when the signature says so; the baselines (as in the paper) when
        # the tip passes the fixture's disc, which the signature may contradict (a loop threaded backwards)
        self.counted = "fixtures threaded" if policy.tracks_signature else "fixture discs passed"

    def measure(self) -> float:
        state = self.state
        tip = self.tip = state.world.keypoint()
        self.live = state.observe()
        self.synced = self.policy.tracks_signature and state.sync(self.live)
        return float(np.linalg.norm(tip - state.target()))

    def reached(self, distance: float) -> bool:
        # at the goal with another signature (an arm reaching through a fixture), the trial goes on
        return not self.state.threading and distance < self.state.world.scene.goal_radius and self.live == self.final

    def cost(self) -> Cost:
        cost = self.state.cost()
        extra = self.policy.mppi_terms(self.state)  # terms the method adds (none for the paper's)
        return Cost((*cost.terms, *extra)) if extra else cost

    def phase(self) -> str:
        return self.state.phase()

    def detail(self, end: TrialEnd) -> str:
        state = self.state
        live = self.live if end is TrialEnd.BUDGET_SPENT else state.observe()
        return f" ({state.stage} of {len(state.subgoals)} {self.counted}, signature {live})"

    def decide(self, iteration: int, trapped: bool) -> Decision:
        state, policy, live = self.state, self.policy, self.live
        changed = self.synced
        if not state.threading:
            if not self.at_goal_asked and not changed and live == self.final:
                self.at_goal_asked = True
                changed = policy.at_goal(state)
            if trapped and not changed and live == self.final:  # a trap from before the last fixture does not count
                changed = policy.at_final_trap(state) or changed
        else:
            self.at_goal_asked = False
            planned = False
            if disc_penetrated(self.tip, state.world.skeleton[state.fixture]):
                planned = policy.at_disc(state)
            if trapped and not planned and not changed and state.threading:
                planned = policy.at_trap(state)
            if planned and policy.tracks_signature:
                state.sync(state.signature)  # the executed change's signature may complete the subgoal
            changed = changed or planned
        # a policy that keeps watching while stuck (Wang et al.'s: regrasp once a tool is near the fixture) leaves
        # the detector running after a trap at which it did nothing; the others start it afresh
        return Decision(changed=changed, reset_trap=changed or (trapped and not policy.keeps_trap_when_idle))


__all__ = [
    "THREADING_METHODS",
    "Episode",
    "ThreadingConfig",
    "ThreadingMethod",
    "ThreadingTask",
    "threading",
    "threading_methods",
    "threading_policy",
]
