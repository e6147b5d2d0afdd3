"""A Threading method of one's own: at a fixture's disc, hand the cable over at a random loc near the tip.

    ropeplan bench threading --methods signature,examples/random_handover.py:RandomHandover --seeds 0-1 --out DIR
    ropeplan report DIR

A Threading policy subclasses :class:`ropeplan.tasks.policies.ThreadingPolicy`, names itself, and answers
``at_disc`` (the tip has passed the current fixture's disc) and ``at_trap`` (the controller is stuck); each returns
whether it executed a grasp change. The episode loop owns MPPI, the trap detector and the candidate workers; the
episode it passes plans hand-overs (``episode.plan``: candidates simulated and scored by PlanGrasp), executes the
best (``episode.execute``) and counts a fixture (``episode.advance``). This one is an honest floor, weaker than Wang
et al.'s: at the disc, one hand-over to a loc drawn uniformly between the held loc and the tip (from the trial's
generator, so a seed gives the same trial on any machine), and the fixture counts as passed when it is executed,
whatever the signature; when trapped, nothing.
"""

from __future__ import annotations

from ropeplan.tasks.policies import ThreadingEpisode, ThreadingPolicy


class RandomHandover(ThreadingPolicy):
    """At the disc, a hand-over to a random loc between the held one and the tip; nothing when trapped."""

    name = "random-handover"

    def at_disc(self, episode: ThreadingEpisode) -> bool:
        loc = float(episode.rng.uniform(episode.held_loc(), 1.0))
        if episode.execute(episode.plan(loc, n=1, first=loc)):
            episode.advance("random hand-over")
            return True
        return False

    def at_trap(self, episode: ThreadingEpisode) -> bool:
        return False
