"""The TAMP baselines (TAMP5, TAMP50): grasp changes chosen by looking ahead, without the signature; of Alg. 1
(:class:`TampPolicy`) and of Alg. 2 (:class:`TampThreading`).

At a trap, each sampled grasp change that is feasible is also followed by H MPPI steps towards the goal (H = 5 or
50; the look-ahead's MPPI is seeded with 0, as in the authors' code) and scored by 20 x the keypoint's final distance
to the goal on top of PlanGrasp's cost without signature terms (facts 8.6). No blocklist is kept. The look-ahead
is the policy's evaluator (:class:`ropeplan.planning.lookahead.Lookahead`, weighted and run as the task's protocol
says: ``lookahead``), which PlanGrasp runs from each feasible candidate's end state (in the candidate workers when
there are some) where it can change the choice: the choice is the one that looking ahead from every candidate
gives.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from ropeplan.planning.lookahead import Lookahead
from ropeplan.planning.plan_grasp import GraspPlan
from ropeplan.tasks.policies.base import BuiltinPolicy, PointReachingMethod, TrapContext
from ropeplan.tasks.policies.threading_base import ThreadingEpisode, ThreadingMethod, ThreadingPolicy
from ropeplan.validation import check_fields


@dataclass(frozen=True)
class TampMethod(PointReachingMethod):
    """What an Alg. 1 TAMP method decides, beside its name and arm planner
    (:class:`~ropeplan.tasks.policies.base.PointReachingMethod`).

    Attributes:
        horizon: the look-ahead H: MPPI steps run from each feasible candidate (5: TAMP5, 50: TAMP50).
    """

    horizon: int = 5

    def __post_init__(self) -> None:
        super().__post_init__()
        check_fields(self, counts=("horizon",))


@dataclass(frozen=True)
class TampThreadingMethod(ThreadingMethod):
    """What an Alg. 2 TAMP method decides, beside its name and arm planner
    (:class:`~ropeplan.tasks.policies.threading_base.ThreadingMethod`).

    Attributes:
        horizon: the look-ahead H (5: TAMP5, 50: TAMP50).
        lookahead_noise: the look-ahead's MPPI noise variance (None: the protocol's ``lookahead.mppi``, 2 degrees);
            the TAMP rows use the threading noise, 1 degree, as the authors' look-ahead does.
    """

    horizon: int = 5
    lookahead_noise: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        check_fields(self, counts=("horizon",))
        noise = self.lookahead_noise
        if noise is not None and not (isinstance(noise, (int, float)) and np.isfinite(noise) and noise > 0):
            raise ValueError(f"lookahead_noise: expected a positive variance or None, got {noise!r}")


class TampPolicy(BuiltinPolicy):
    """``tamp5`` and ``tamp50`` (see the module's text), configured by a :class:`TampMethod`."""

    method_class: ClassVar[type[PointReachingMethod]] = TampMethod
    method: TampMethod

    def at_trap(self, context: TrapContext) -> GraspPlan:
        # an empty blocklist: TAMP has no signature terms
        ahead = Lookahead.of(context.lookahead, self.method.horizon)
        return context.plan(blocklist=self.new_blocklist(), config=self.plan_config(context), evaluator=ahead)


class TampThreading(ThreadingPolicy):
    """TAMP5/TAMP50 in Threading (facts 8.6): the ``signature`` method's hand-over candidates, each followed by H
    MPPI steps towards the next target (with the threading noise, ``lookahead_noise``) and scored by the keypoint's
    final distance; no signature terms. At the disc the candidates are around the tip, the look-ahead heads for the
    next fixture (or the goal after the last), and an executed hand-over counts the fixture; at a trap, they are
    around ``l - 0.05`` behind the held loc ``l`` (as the authors' code), with the look-ahead towards the current
    fixture. When nothing is executed, the keypoint scootches back. Configured by a :class:`TampThreadingMethod`."""

    method_class: ClassVar[type[ThreadingMethod]] = TampThreadingMethod
    method: TampThreadingMethod

    def _plan(self, episode: ThreadingEpisode, key_loc: float, towards: str | None) -> GraspPlan:
        config = episode.lookahead_config
        if self.method.lookahead_noise is not None:
            config = replace(config, mppi=replace(config.mppi, noise_variance=self.method.lookahead_noise))
        return episode.plan(key_loc, evaluator=Lookahead.of(config, self.method.horizon, fixture=towards))

    def at_disc(self, episode: ThreadingEpisode) -> bool:
        if episode.execute(self._plan(episode, 1.0, episode.next_target())):
            episode.advance("hand-over after penetration")
            return True
        episode.do_scootch()
        return False

    def at_trap(self, episode: ThreadingEpisode) -> bool:
        key = max(episode.held_loc() - episode.back_off_distance, 0.0)
        done = episode.execute(self._plan(episode, key, episode.fixture))
        if not done:
            episode.do_scootch()
        return done


__all__ = ["TampMethod", "TampPolicy", "TampThreading", "TampThreadingMethod"]
