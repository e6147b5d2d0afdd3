"""Wang et al.'s threading baseline (facts 8.6): no sampling, no costs, no signature.

- **At the disc**: hand over to the tip directly (one candidate), and count the fixture as threaded when that
  works; if it does not, scootch the MPPI keypoint back and hand over at ``l - 0.05`` behind the held loc ``l``
  (the tip is then usually too close to the holding hand for the other one to take it).
- **At a trap**: hand over at ``l - 0.05`` only if a tool is within 8 cm of the fixture's centre (``tool_distance``)
  (scootching when that fails); otherwise do nothing, and the trap detector goes on running, so that the check is
  made again at the next stuck iteration (as in the authors' code).

Each hand-over is one candidate at exactly the loc named (``Episode.plan(..., n=1, first=loc)``), the back-off
one included: a candidate list that started at the tip would never move back along the cable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ropeplan.tasks.policies.threading_base import ThreadingEpisode, ThreadingMethod, ThreadingPolicy
from ropeplan.validation import check_fields


@dataclass(frozen=True)
class WangMethod(ThreadingMethod):
    """What Wang et al.'s method decides, beside its name and arm planner
    (:class:`~ropeplan.tasks.policies.threading_base.ThreadingMethod`).

    Attributes:
        tool_distance: m; at a trap, a hand-over is tried only when a tool is this close to the fixture's centre.
    """

    tool_distance: float = 0.08

    def __post_init__(self) -> None:
        super().__post_init__()
        check_fields(self, non_negative=("tool_distance",))


class WangThreading(ThreadingPolicy):
    """``wang`` (see the module's text), configured by a :class:`WangMethod`."""

    method_class: ClassVar[type[ThreadingMethod]] = WangMethod
    method: WangMethod
    keeps_trap_when_idle = True

    @staticmethod
    def _behind(episode: ThreadingEpisode) -> float:
        return max(episode.held_loc() - episode.back_off_distance, 0.0)

    def at_disc(self, episode: ThreadingEpisode) -> bool:
        if episode.execute(episode.plan(1.0, n=1)):
            episode.advance("hand-over to the tip")
            return True
        episode.do_scootch()
        key = self._behind(episode)
        return episode.execute(episode.plan(key, n=1, first=key))

    def at_trap(self, episode: ThreadingEpisode) -> bool:
        key = self._behind(episode)
        world = episode.world
        tools = np.array([world.tool_position(g.name) for g in world.robot.grippers])
        if np.linalg.norm(tools - episode.target(), axis=1).min() > self.method.tool_distance:
            return False
        done = episode.execute(episode.plan(key, n=1, first=key))
        if not done:
            episode.do_scootch()
        return done


__all__ = ["WangMethod", "WangThreading"]
