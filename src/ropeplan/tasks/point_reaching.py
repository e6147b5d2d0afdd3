"""DOO point reaching with the G_L-signature (the paper's Algorithm 1): the episode loop of Pulling and Untangle.

Each iteration runs one MPPI command towards the goal. When the trap detector fires (or nothing is grasped), the
method's policy (:mod:`ropeplan.tasks.policies`) plans a grasp change (the built-in methods: PlanGrasp's sampled,
simulated and scored candidates, with or without the signature and the blocklist of Alg. 1's lines 8-12), and the
chosen change is executed (its simulated end state becomes the world's state: the deterministic simulator would
reproduce it exactly). The trial succeeds when the keypoint is inside the goal radius and fails at the iteration
limit or on instability, with the reason recorded.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import ExitStack, closing
from dataclasses import dataclass, field

import numpy as np

from ropeplan.control import MPPI, GraspGoal, MPPIConfig, MujocoRollout, RolloutBackend, TrapConfig, TrapDetector
from ropeplan.control.costs import Cost, point_reaching_cost
from ropeplan.planning.candidate_pool import CandidatePool, trial_pool
from ropeplan.planning.lookahead import LookaheadConfig
from ropeplan.planning.plan_grasp import PlanGraspConfig
from ropeplan.sim.world import World
from ropeplan.tasks.episode import CONTINUE, Decision, EpisodeTask, run_episode
from ropeplan.tasks.methods import BUILTIN, Algorithm, configuration_class, entries, entry, policy_class
from ropeplan.tasks.policies import BLOCKLIST_RULES, PointReachingMethod, RegraspPolicy, TrapContext
from ropeplan.tasks.record import TrialRecord, elements_of, iteration_limit, regrasp_summary
from ropeplan.tasks.recording import Recorder, show_grasp_change
from ropeplan.validation import check_fields

METHODS = {
    e.name: configuration_class(e, PointReachingMethod)(e.name, **e.settings)
    for e in BUILTIN
    if e.algorithm is Algorithm.POINT_REACHING
}
"""Alg. 1's built-in methods (:data:`ropeplan.tasks.methods.BUILTIN`), on Pulling, Untangle and a scene file's point
reaching alike."""


def methods_of(task: str) -> dict[str, PointReachingMethod]:
    """The registered Alg. 1 methods of ``task`` (Pulling, Untangle, a scene file's point reaching), configured."""
    return {e.name: configuration_class(e, PointReachingMethod)(e.name, **e.settings) for e in entries(task)}


def builtin_policy(method: PointReachingMethod) -> RegraspPolicy:
    """The policy of a registered Alg. 1 method (:mod:`ropeplan.tasks.methods`: the entry of ``method.name``),
    configured by ``method``.

    Raises:
        ValueError: when no Alg. 1 method of that name is registered.
    """
    policy: RegraspPolicy = policy_class(entry("untangle", method.name))(method)
    return policy


@dataclass(frozen=True)
class PointReachingConfig:
    """Attributes: max_iterations (None: the scene's limit), improvement (how much closer, in loc, a new grasp must
    get to avoid blocklisting), planning_workers (processes simulating grasp candidates; 1 simulates them in the
    trial's own world; None, the default: every core when the trial's plans are seeded, where the count cannot
    change the trial, and a fixed 2 when they are not, since OMPL is then seeded per worker and the count is part
    of the trial's random stream: the same seed gives the same trial at any core count either way;
    :func:`~ropeplan.planning.candidate_pool.planning_worker_count`), mppi, trap, plan_grasp, lookahead (how a method's
    look-ahead runs and is priced: :class:`~ropeplan.planning.lookahead.LookaheadConfig`); budget_s (simulated
    seconds of the controller: MPPI's control steps and the motions a method executes with its grasps kept; None:
    the iteration limit alone; :mod:`ropeplan.tasks.protocol`)."""

    max_iterations: int | None = None
    planning_workers: int | None = None
    improvement: float = 0.025
    mppi: MPPIConfig = field(default_factory=MPPIConfig)
    trap: TrapConfig = field(default_factory=TrapConfig)
    plan_grasp: PlanGraspConfig = field(default_factory=PlanGraspConfig)
    budget_s: float | None = None
    lookahead: LookaheadConfig = field(default_factory=LookaheadConfig)

    def __post_init__(self) -> None:
        if self.budget_s is not None:
            check_fields(self, positive=("budget_s",))
        if self.max_iterations is not None:
            check_fields(self, counts=("max_iterations",))
        check_fields(self, non_negative=("improvement",))
        if self.planning_workers is not None:
            check_fields(self, counts=("planning_workers",))


def point_reaching(
    world: World,
    *,
    method: PointReachingMethod | RegraspPolicy,
    seed: int,
    config: PointReachingConfig | None = None,
    backend: RolloutBackend | None = None,
    on_iteration: Callable[[TrialRecord], None] | None = None,
    planning: bool = True,
    recorder: Recorder | None = None,
) -> TrialRecord:
    """Algorithm 1 on ``world`` (advanced in place) towards its scene's goal, with ``method`` (a built-in method's
    configuration, or a policy instance, which this trial then owns); with ``planning=False``, MPPI alone with the
    grasps the world holds (no policy call: the Untangle trap test, :mod:`ropeplan.tasks.acceptance`). A
    ``recorder`` gets a frame after every control step and the recorded states of every executed grasp change (give
    ``config.plan_grasp`` its ``motion_frames``: :func:`ropeplan.tasks.recording.recording`). The iterations are
    those of the one episode loop (:func:`ropeplan.tasks.episode.run_episode`) with :class:`PointReachingTask`."""
    cfg = config or PointReachingConfig()
    policy = builtin_policy(method) if isinstance(method, PointReachingMethod) else method
    record = TrialRecord.start(world, policy.name, seed)
    mppi = MPPI.for_world(world, MPPIConfig(**{**cfg.mppi.__dict__, "seed": seed}))
    policy.start(world)
    limit = iteration_limit(world.scene.max_iterations, cfg.max_iterations, cfg.budget_s)
    with ExitStack() as resources:
        rollouts = backend or resources.enter_context(closing(MujocoRollout()))
        pool = (
            trial_pool(world, cfg.planning_workers, seeded=cfg.plan_grasp.execution.seeded_plans, seed=seed)
            if planning
            else None
        )
        if pool is not None:
            resources.enter_context(closing(pool))
        task = PointReachingTask(world, policy, record, cfg, seed=seed, pool=pool, planning=planning, recorder=recorder)
        return run_episode(
            world,
            task,
            record=record,
            mppi=mppi,
            trap=TrapDetector(cfg.trap),
            rollouts=rollouts,
            limit=limit,
            budget_s=cfg.budget_s,
            recorder=recorder,
            on_iteration=on_iteration,
        )


class PointReachingTask(EpisodeTask):
    """Algorithm 1's part of the episode loop: the keypoint's distance to the goal, success inside the goal radius,
    the point-reaching cost with the grasps held; at a trap (or with nothing grasped) the policy's grasp change,
    executed: its simulated end state becomes the world's (the deterministic simulator would reproduce it exactly).
    With no feasible change, as in the authors' code, MPPI goes on and the detector may fire again."""

    def __init__(
        self,
        world: World,
        policy: RegraspPolicy,
        record: TrialRecord,
        cfg: PointReachingConfig,
        *,
        seed: int,
        pool: CandidatePool | None,
        planning: bool = True,
        recorder: Recorder | None = None,
    ) -> None:
        self.world, self.policy, self.record, self.cfg = world, policy, record, cfg
        self.pool, self.planning, self.recorder = pool, planning, recorder
        self.rng = np.random.default_rng(seed)
        self.goal = np.asarray(world.scene.goal_point, dtype=float)
        self._cost = self._cost_for(GraspGoal(dict(world.grasp_locs())))

    def _cost_for(self, held: GraspGoal) -> Cost:
        """The point-reaching cost with ``held``, and the terms the method adds to it (none for the paper's)."""
        scene = self.world.scene
        cost = point_reaching_cost(
            goal_point=self.goal, keypoint_loc=scene.keypoint_loc, grippers=self.world.robot.grippers, grasp_goal=held
        )
        extra = self.policy.mppi_terms(self.world) if self.planning else ()
        return Cost((*cost.terms, *extra)) if extra else cost

    def measure(self) -> float:
        return float(np.linalg.norm(self.world.keypoint() - self.goal))

    def reached(self, distance: float) -> bool:
        return distance < self.world.scene.goal_radius

    def cost(self) -> Cost:
        return self._cost

    def decide(self, iteration: int, trapped: bool) -> Decision:
        world, record = self.world, self.record
        if not self.planning or not (trapped or all(loc is None for loc in world.grasp_locs().values())):
            return CONTINUE
        t0 = time.perf_counter()
        cfg = self.cfg
        context = TrapContext(world, iteration, self.rng, cfg.plan_grasp, cfg.improvement, self.pool, cfg.lookahead)
        plan = self.policy.at_trap(context)
        record.planning_times_s.append(time.perf_counter() - t0)
        _record_blocklist(record, self.policy)
        record.regrasps.append(regrasp_summary(iteration, plan))
        best = plan.best
        if best is None or best.end is None:
            return Decision(reset_trap=True)
        regrasp = bool(best.candidate.moving or best.candidate.releasing)
        show_grasp_change(self.recorder, world, best, iteration, "grasp change" if regrasp else best.reason)
        before = world.data.time
        world.restore(best.end)
        held = GraspGoal(dict(world.grasp_locs()))
        self._cost = self._cost_for(held)
        if regrasp:
            record.grasps.append(dict(held.locs))
            record.signatures.append(elements_of(world.signature()))
            return Decision(changed=True, reset_trap=True)
        # a motion with the grasps kept (a reach move): an event, not a grasp change; the budget counts it as control
        record.events.append(
            {"iteration": iteration, "what": best.reason, "distance": float(best.terms.get(best.reason, 0.0))}
        )
        return Decision(changed=True, reset_trap=True, controlled_s=world.data.time - before)


def _record_blocklist(record: TrialRecord, policy: RegraspPolicy) -> None:
    """The policy's blocklist, as the record keeps it after each PlanGrasp call."""
    blocklist = policy.blocklist
    if blocklist is None:
        return
    record.blocklist = [elements_of(s) for s in blocklist]
    if blocklist.per_grasp:
        record.blocklist_grasps = [
            {"signature": elements_of(s), "grippers": None if g is None else list(g)} for s, g in blocklist.entries()
        ]


__all__ = [
    "BLOCKLIST_RULES",
    "METHODS",
    "PointReachingConfig",
    "PointReachingMethod",
    "PointReachingTask",
    "builtin_policy",
    "methods_of",
    "point_reaching",
]
