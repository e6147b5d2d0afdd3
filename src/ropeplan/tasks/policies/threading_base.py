"""What a method of Alg. 2 (Threading) is: a policy the threading loop asks at a fixture's disc and at a trap.

The loop (:func:`ropeplan.tasks.threading.threading`) owns MPPI, the trap detector, the rollout backend, the
candidate pool and the trial's :class:`ThreadingEpisode` (the stage, the MPPI keypoint loc, the grasps MPPI holds,
and the planning steps every method shares: hand-over candidates planned and executed, the keypoint scootched
back, a subgoal counted). At each iteration it asks the method's policy:

- :meth:`ThreadingPolicy.at_disc` when the tip has penetrated the current fixture's disc,
- :meth:`ThreadingPolicy.at_trap` when the controller is trapped (and nothing was planned at the disc),
- :meth:`ThreadingPolicy.at_goal` at the first iteration after the last fixture is threaded,
- :meth:`ThreadingPolicy.at_final_trap` when trapped after the last fixture;

each returns whether a grasp change was executed. A policy with ``tracks_signature`` counts a fixture when the live
G_L-signature says so (the ``signature`` methods); the others when the tip passes the fixture's disc and the
hand-over that follows works (the baselines, as in the paper).

:class:`ThreadingMethod` holds what every registered method sets (its name, its arm planner); each policy's own
configuration adds what that method alone decides, and a record keeps it in ``config["method"]``: ``signature`` and
``signature-paper`` are :class:`~ropeplan.tasks.policies.signature.SignatureThreading` with a
:class:`~ropeplan.tasks.policies.signature.SignatureThreadingMethod`, ``wang`` is
:class:`~ropeplan.tasks.policies.wang.WangThreading` with the plain configuration, ``tamp5`` and ``tamp50`` are
:class:`~ropeplan.tasks.policies.tamp.TampThreading` with a :class:`~ropeplan.tasks.policies.tamp.TampThreadingMethod`.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from ropeplan.control.costs import CostTerm
from ropeplan.planning.candidate_simulator import CandidateEvaluator
from ropeplan.planning.lookahead import LookaheadConfig
from ropeplan.planning.plan_grasp import GraspPlan
from ropeplan.sim.world import Snapshot, World
from ropeplan.topology import GLSignature


@dataclass(frozen=True)
class ThreadingMethod:
    """The settings every Alg. 2 method of the registry has; a method with settings of its own subclasses it
    (:class:`~ropeplan.tasks.policies.signature.SignatureThreadingMethod`,
    :class:`~ropeplan.tasks.policies.tamp.TampThreadingMethod`). A record keeps them in ``config["method"]``.

    Attributes:
        name: the method's name (the registry's, e.g. ``"wang"``).
        whole_body: a hand-over the free arm cannot make alone is planned with the torso and both arms, the holding
            tool kept in place (:class:`~ropeplan.planning.execution.ExecutionConfig`); False: one arm at a time, as
            the paper's planner.

    The controller, the disc trigger with its pass-through and the planning substrate are the task's protocol
    (:class:`~ropeplan.tasks.threading.ThreadingConfig`, :mod:`ropeplan.tasks.protocol`), the same for every method.
    """

    name: str
    whole_body: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name: expected a method's name, got {self.name!r}")


class ThreadingEpisode(Protocol):
    """What a threading policy may use of the trial's episode (:class:`ropeplan.tasks.threading.Episode`)."""

    world: World
    rng: np.random.Generator
    """The trial's planning generator (seeded from the trial's seed): every random choice of a policy comes from it."""
    subgoals: tuple[GLSignature, ...]
    stage: int
    key_loc: float
    signature: GLSignature

    @property
    def fixture(self) -> str: ...

    @property
    def back_off_distance(self) -> float: ...

    @property
    def lookahead_config(self) -> LookaheadConfig: ...

    def target(self) -> np.ndarray: ...

    def held_loc(self) -> float: ...

    def do_scootch(self) -> None: ...

    def disc_plan_rejected(self) -> None: ...

    def plan(
        self,
        key_loc: float,
        *,
        n: int | None = None,
        goal_signature: GLSignature | None = None,
        evaluator: CandidateEvaluator | None = None,
        first: float = 1.0,
    ) -> GraspPlan: ...

    def execute(self, plan: GraspPlan) -> bool: ...

    def lookahead(self, horizon: int, start: Snapshot | None = None) -> float: ...

    def note(self, what: str, **details: float) -> None: ...

    def advance(self, how: str) -> None: ...

    def achieved(self) -> GLSignature: ...

    def next_target(self) -> str | None: ...


class ThreadingPolicy(ABC):
    """A method of Alg. 2 (see the module's text); one instance runs one trial.

    A policy of one's own subclasses this, names itself (``name``), answers :meth:`at_disc` and :meth:`at_trap`
    (usually with the episode's ``plan``, ``execute`` and ``advance``) and is made without arguments: it then runs
    with the default :class:`ThreadingMethod` under its own name (the episode's hand-over settings: whole-body
    hand-overs, the fixture's centre as MPPI's goal, no final hand-over). ``ropeplan bench threading --methods
    signature,path/to/file.py:MyPolicy`` runs it beside ours (``examples/random_handover.py``).
    """

    name: str = ""
    """The method's name in records, tables and result directories (letters, digits, ``-`` and ``_``)."""
    tracks_signature: bool = False
    """Whether a fixture counts when the live signature says so (else when its disc is passed)."""
    keeps_trap_when_idle: bool = False
    """Whether the trap detector keeps running after a trap at which the policy executed nothing, so that it is asked
    again at the next stuck iteration (Wang et al.'s); else the detector starts afresh after every trap."""

    method_class: ClassVar[type[ThreadingMethod]] = ThreadingMethod
    """The configuration the policy reads: what its method decides (the registry makes it from an entry's
    settings)."""

    def __init__(self, method: ThreadingMethod | None = None) -> None:
        if method is None:
            if not self.name:
                raise TypeError(f"{type(self).__name__}: a policy made without a configuration needs a name")
            method = self.method_class(name=self.name)
        if not isinstance(method, self.method_class):
            raise TypeError(
                f"method: {type(self).__name__} needs a {self.method_class.__name__}, got {type(method).__name__}"
            )
        self.method = method
        self.name = method.name

    def config(self) -> dict[str, Any]:
        """The policy's settings as the record keeps them (``config["method"]``): its method's."""
        return dataclasses.asdict(self.method)

    @abstractmethod
    def at_disc(self, episode: ThreadingEpisode) -> bool:
        """The tip is through the current fixture's disc. Returns whether a grasp change was executed."""

    @abstractmethod
    def at_trap(self, episode: ThreadingEpisode) -> bool:
        """The controller is trapped while a fixture is the target. Returns whether a grasp change was executed."""

    def at_goal(self, episode: ThreadingEpisode) -> bool:
        """The first iteration after the last fixture is threaded, in its signature (again after a fall-back
        and a new threading of it). Returns whether a grasp change was executed (by default nothing is planned, as
        in the paper)."""
        return False

    def at_final_trap(self, episode: ThreadingEpisode) -> bool:
        """Trapped after the last fixture, in its signature. Returns whether a grasp change was executed (by
        default nothing is planned, as in the paper)."""
        return False

    def mppi_terms(self, episode: ThreadingEpisode) -> tuple[CostTerm, ...]:
        """Cost terms the method adds to MPPI's cost (the threading cost, or point reaching after the last
        fixture); asked at every iteration, with the episode as it is then. None by default: every method of the
        paper's table runs the paper's cost."""
        return ()


__all__ = ["ThreadingEpisode", "ThreadingMethod", "ThreadingPolicy"]
