"""What a method of Alg. 1 (Pulling, Untangle) is: a policy the episode loop asks what to do when the controller is
trapped.

The loop (:func:`ropeplan.tasks.point_reaching.point_reaching`) owns MPPI, the trap detector, the rollout backend
and the candidate pool. When the trap detector fires, or the robot holds nothing, it calls
:meth:`RegraspPolicy.at_trap` with a :class:`TrapContext` and executes the plan's best candidate, if it has one:
the candidate's simulated end state becomes the world's (the deterministic simulator would reproduce it exactly),
and MPPI goes on with the new grasps. A plan without a feasible candidate changes nothing; MPPI goes on, and the
detector may fire again.

A policy of one's own subclasses :class:`RegraspPolicy`, names itself (``name``) and answers ``at_trap``, usually
with :meth:`TrapContext.plan` (PlanGrasp's simulation and scoring of given or sampled candidates, on the trial's
generator and worker processes). ``ropeplan bench untangle --methods signature,path/to/file.py:MyPolicy`` runs it
beside ours (:mod:`ropeplan.tasks.policies.plugins`; ``examples/random_regrasp.py``).

:class:`PointReachingMethod` holds what every registered method sets (its name, its arm planner); each policy's own
configuration adds what that method alone decides, and a record keeps it in ``config["method"]``: ``signature``,
``signature-paper`` and ``always-blocklist`` are :class:`~ropeplan.tasks.policies.signature.SignaturePolicy` with a
:class:`~ropeplan.tasks.policies.signature.SignatureMethod`, ``no-signature`` is
:class:`~ropeplan.tasks.policies.no_signature.NoSignaturePolicy` with the plain configuration, ``tamp5`` and ``tamp50``
are :class:`~ropeplan.tasks.policies.tamp.TampPolicy` with a :class:`~ropeplan.tasks.policies.tamp.TampMethod`.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from ropeplan.control.costs import CostTerm
from ropeplan.planning.blocklist import Blocklist
from ropeplan.planning.candidate_pool import CandidatePool
from ropeplan.planning.candidate_simulator import CandidateEvaluator
from ropeplan.planning.lookahead import LookaheadConfig
from ropeplan.planning.plan_grasp import GraspPlan, PlanGraspConfig, plan_grasp
from ropeplan.planning.strategies import GraspCandidate
from ropeplan.sim.world import World
from ropeplan.topology import GLSignature


@dataclass(frozen=True)
class PointReachingMethod:
    """The settings every Alg. 1 method of the registry has; a method with settings of its own subclasses it
    (:class:`~ropeplan.tasks.policies.signature.SignatureMethod`, :class:`~ropeplan.tasks.policies.tamp.TampMethod`).
    A record keeps them in ``config["method"]``.

    Attributes:
        name: the method's name (the registry's, e.g. ``"no-signature"``).
        whole_body: grasp changes that one arm cannot make while the other holds the rope are planned with the torso
            and both arms (:class:`~ropeplan.planning.execution.ExecutionConfig`); False: one arm at a time, as the
            paper's planner.

    The controller, the budget and the planning substrate are the task's protocol (:mod:`ropeplan.tasks.protocol`),
    the same for every method.
    """

    name: str
    whole_body: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name: expected a method's name, got {self.name!r}")


@dataclass(frozen=True)
class TrapContext:
    """What a policy sees at a trap.

    Attributes:
        world: the trial's world, in the trapped state (a policy may simulate from it, but must leave it there:
            :meth:`plan` does).
        iteration: the loop's iteration.
        rng: the trial's planning generator (seeded from the trial's seed; every random choice of a policy should
            come from it, so that a seed gives the same trial wherever it runs on the same machine type
            and software).
        plan_grasp: PlanGrasp's settings for this trial.
        improvement: how much closer (in loc) a new grasp must get, for Alg. 1's blocklist rule.
        pool: the worker processes that simulate candidates (None: they are simulated in ``world``).
        lookahead: how the protocol runs and prices a look-ahead (:class:`~ropeplan.planning.lookahead.Lookahead`),
            for a method that looks ahead.
    """

    world: World
    iteration: int
    rng: np.random.Generator
    plan_grasp: PlanGraspConfig
    improvement: float
    pool: CandidatePool | None
    lookahead: LookaheadConfig = field(default_factory=LookaheadConfig)

    def plan(
        self,
        *,
        candidates: Sequence[GraspCandidate] | None = None,
        blocklist: Blocklist | None = None,
        goal_signature: GLSignature | None = None,
        config: PlanGraspConfig | None = None,
        evaluator: CandidateEvaluator | None = None,
    ) -> GraspPlan:
        """PlanGrasp from the trapped state, towards the scene's keypoint: ``candidates`` (None: PlanGrasp's sampled
        ones, about 50) simulated on the trial's generator and workers and scored against ``blocklist`` (None: an
        empty one) and ``goal_signature``, then by ``evaluator`` (e.g. a look-ahead). The world is left in the
        trapped state."""
        return plan_grasp(
            self.world,
            keypoint_loc=self.world.scene.keypoint_loc,
            blocklist=blocklist if blocklist is not None else Blocklist(),
            rng=self.rng,
            goal_signature=goal_signature,
            config=config or self.plan_grasp,
            pool=self.pool,
            candidates=candidates,
            evaluator=evaluator,
        )


class RegraspPolicy(ABC):
    """A method of Alg. 1: what to do when the controller is trapped (see the module's text).

    One instance runs one trial (the loop calls :meth:`start` first), so a policy may keep what it learns during the
    trial (the signature methods keep their blocklist).
    """

    name: str = ""
    """The method's name in records, tables and result directories (letters, digits, ``-`` and ``_``)."""

    def start(self, world: World) -> None:  # noqa: B027 - a hook with nothing to do by default
        """A trial starts on ``world`` (in its initial state)."""

    @abstractmethod
    def at_trap(self, context: TrapContext) -> GraspPlan:
        """The grasp change to make now: the loop executes the plan's best candidate, if any."""

    @property
    def blocklist(self) -> Blocklist | None:
        """The blocklist to report in the trial's record (None: the policy keeps none)."""
        return None

    def mppi_terms(self, world: World) -> tuple[CostTerm, ...]:
        """Cost terms the method adds to MPPI's point-reaching cost; asked whenever the loop makes that cost (at the
        start and after every executed grasp change), with the world as it is then. None by default: every method of
        the paper's table runs the paper's cost."""
        return ()

    def config(self) -> dict[str, Any]:
        """The policy's settings as the record keeps them (``config["method"]``): its name, and a dataclass
        policy's fields."""
        fields: dict[str, Any] = {}
        if dataclasses.is_dataclass(self) and not isinstance(self, type):
            fields = dataclasses.asdict(self)
        return {"name": self.name, **fields}


class BuiltinPolicy(RegraspPolicy):
    """A policy of the registry, configured by its :attr:`method_class` (the record's ``config["method"]``). It keeps
    a blocklist (:meth:`new_blocklist`; empty for a method that adds nothing to it)."""

    method_class: ClassVar[type[PointReachingMethod]] = PointReachingMethod
    """The configuration the policy reads: what its method decides (the registry makes it from an entry's
    settings)."""

    def __init__(self, method: PointReachingMethod) -> None:
        if not isinstance(method, self.method_class):
            raise TypeError(
                f"method: {type(self).__name__} needs a {self.method_class.__name__}, got {type(method).__name__}"
            )
        self.method = method
        self.name = method.name
        self._blocklist = self.new_blocklist()

    def new_blocklist(self) -> Blocklist:
        """The empty blocklist a trial starts with (the paper's rule; the signature methods' own rule)."""
        return Blocklist()

    def start(self, world: World) -> None:
        self._blocklist = self.new_blocklist()

    @property
    def blocklist(self) -> Blocklist:
        return self._blocklist

    def config(self) -> dict[str, Any]:
        return dataclasses.asdict(self.method)

    def plan_config(self, context: TrapContext) -> PlanGraspConfig:
        """PlanGrasp's settings for this method: its arm planner (whole body, or one arm as the paper's)."""
        cfg = context.plan_grasp
        execution = replace(
            cfg.execution,
            whole_body=self.method.whole_body,
            whole_body_closer_to=context.world.scene.keypoint_loc,
        )
        return replace(cfg, execution=execution)


__all__ = [
    "BuiltinPolicy",
    "PointReachingMethod",
    "RegraspPolicy",
    "TrapContext",
]
