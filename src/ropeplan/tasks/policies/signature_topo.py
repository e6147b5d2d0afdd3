"""``signature-topo``: the ``signature`` methods with the G_L-signature inside MPPI's cost.

Between grasp changes the controller of the other methods does not see topology: MPPI can drive the cable into a
class that a later grasp change has to undo. Here every MPPI update also scores the signature of every sample's
predicted states (:class:`~ropeplan.control.topology_cost.TopologyCost`): entering a blocklisted class costs, so
does leaving the current class for one that is not nearer the goal class, and getting nearer the goal class pays.
The grasp changes are planned and chosen exactly as by ``signature``.

- **Pulling, Untangle** (:class:`SignatureTopoPolicy`): the blocked classes are the method's blocklist, for the
  grasps held; the goal class is the untangled one, a class's distance to it the number of times its grasp loops
  pass through obstacle loops (the sum of its h-signatures' entries).
- **Threading** (:class:`SignatureTopoThreading`): no blocklist; the goal class is the current subgoal's signature
  (the final one after the last fixture), the distance :func:`~ropeplan.topology.signature_distance`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ropeplan.control.costs import CostTerm
from ropeplan.control.topology_cost import RolloutTopology, TopologyCost, TopologyCostConfig
from ropeplan.sim.world import World
from ropeplan.tasks.policies.base import PointReachingMethod
from ropeplan.tasks.policies.signature import (
    SignatureMethod,
    SignaturePolicy,
    SignatureThreading,
    SignatureThreadingMethod,
)
from ropeplan.tasks.policies.threading_base import ThreadingEpisode, ThreadingMethod
from ropeplan.topology import GLSignature, signature_distance
from ropeplan.validation import check_fields


@dataclass(frozen=True)
class _TopologySettings:
    """The topology term's settings, as a method's configuration keeps them (see
    :class:`~ropeplan.control.topology_cost.TopologyCostConfig`).

    Attributes:
        topology_blocked: weight of entering a blocked class.
        topology_progress: weight of the change of the distance to the goal class.
        topology_keep: weight of leaving the current class for one not nearer the goal class.
        topology_stride: the predicted states counted: every this many control steps, back from the last.
    """

    topology_blocked: float = 10.0
    topology_progress: float = 3.0
    topology_keep: float = 3.0
    topology_stride: int = 1

    def topology(self) -> TopologyCostConfig:
        """The term's configuration."""
        return TopologyCostConfig(
            blocked=self.topology_blocked,
            progress=self.topology_progress,
            keep=self.topology_keep,
            stride=self.topology_stride,
        )

    def check_topology(self) -> None:
        check_fields(
            self,
            non_negative=("topology_blocked", "topology_progress", "topology_keep"),
            counts=("topology_stride",),
        )


@dataclass(frozen=True)
class TopologyMethod(_TopologySettings, SignatureMethod):
    """An Alg. 1 method with the topology term in MPPI's cost: a
    :class:`~ropeplan.tasks.policies.signature.SignatureMethod` (the grasp changes' settings) and the term's
    settings (``topology_*``, :class:`_TopologySettings`)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self.check_topology()


@dataclass(frozen=True)
class TopologyThreadingMethod(_TopologySettings, SignatureThreadingMethod):
    """An Alg. 2 method with the topology term in MPPI's cost: a
    :class:`~ropeplan.tasks.policies.signature.SignatureThreadingMethod` and the term's settings
    (``topology_*``, :class:`_TopologySettings`)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self.check_topology()


def linked_count(signature: GLSignature) -> float:
    """How many times the grasp loops of a class pass through obstacle loops: the sum of its h-signatures' entries
    (0 for the untangled class)."""
    return float(sum(sum(h) for h in signature))


class SignatureTopoPolicy(SignaturePolicy):
    """``signature`` (Alg. 1) with the topology term in MPPI's cost, configured by a :class:`TopologyMethod`."""

    method_class: ClassVar[type[PointReachingMethod]] = TopologyMethod
    method: TopologyMethod

    def __init__(self, method: PointReachingMethod) -> None:
        super().__init__(method)
        self.topology = self.method.topology()

    def mppi_terms(self, world: World) -> tuple[CostTerm, ...]:
        # the blocklist as it is when MPPI scores the samples (a trap that executes nothing may add to it)
        term = TopologyCost(
            RolloutTopology.of(world),
            self.topology,
            blocked=lambda signature, locs: self.blocklist.blocks(signature, locs),
            distance=linked_count,
        )
        return term.terms()


class SignatureTopoThreading(SignatureThreading):
    """``signature`` (Alg. 2) with the topology term in MPPI's cost, configured by a
    :class:`TopologyThreadingMethod`."""

    method_class: ClassVar[type[ThreadingMethod]] = TopologyThreadingMethod
    method: TopologyThreadingMethod

    def __init__(self, method: ThreadingMethod | None = None) -> None:
        super().__init__(method)
        self.topology = self.method.topology()
        self._geometry: tuple[World, RolloutTopology] | None = None

    def mppi_terms(self, episode: ThreadingEpisode) -> tuple[CostTerm, ...]:
        world = episode.world
        if self._geometry is None or self._geometry[0] is not world:
            self._geometry = (world, RolloutTopology.of(world))
        goal = episode.subgoals[min(episode.stage, len(episode.subgoals) - 1)]
        term = TopologyCost(self._geometry[1], self.topology, distance=lambda s: signature_distance(s, goal))
        return term.terms()


__all__ = [
    "SignatureTopoPolicy",
    "SignatureTopoThreading",
    "TopologyMethod",
    "TopologyThreadingMethod",
    "linked_count",
]
