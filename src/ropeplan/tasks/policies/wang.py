"""Wang et al.'s threading baseline (facts 8.6): no sampling, no costs, no signature.

- **At the disc**: hand over to the tip directly (one candidate), and count the fixture as threaded when that
  works; if it does not, scootch the MPPI keypoint back and hand over behind the held loc (``l - 0.05``: the tip
  is then usually too close to the holding hand for the other one to take it).
- **At a trap**: regrasp behind the held loc only if a tool is within 8 cm of the fixture's centre; otherwise, and
  when the regrasp fails, scootch.
"""

from __future__ import annotations

import numpy as np

from ropeplan.tasks.policies.threading_base import ThreadingEpisode, ThreadingPolicy


class WangThreading(ThreadingPolicy):
    """``wang`` (see the module's text)."""

    def at_disc(self, episode: ThreadingEpisode) -> bool:
        if episode.execute(episode.plan(1.0, n=1)):
            episode.advance("hand-over to the tip")
            return True
        episode.do_scootch()
        return episode.execute(episode.plan(max(episode.held_loc() - episode.back_off_distance, 0.0), n=1))

    def at_trap(self, episode: ThreadingEpisode) -> bool:
        key = max(episode.held_loc() - episode.back_off_distance, 0.0)
        world = episode.world
        tools = np.array([world.tool_position(g.name) for g in world.robot.grippers])
        if np.linalg.norm(tools - episode.target(), axis=1).min() > episode.tool_distance:
            episode.do_scootch()
            return False
        done = episode.execute(episode.plan(key, n=1))
        if not done:
            episode.do_scootch()
        return done


__all__ = ["WangThreading"]
