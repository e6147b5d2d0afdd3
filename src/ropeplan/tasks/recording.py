"""Recording a trial as it runs: what the episode loops show a recorder (a video, or anything with ``frame``).

The loops call :meth:`Recorder.frame` after every control step, captioned with the iteration, the phase and the
live G_L-signature; when a grasp change is executed, they first show the states PlanGrasp recorded along its
simulation (``PlanGraspConfig.motion_frames``: the release, the arm's motion, the grasp and the settling, hand-overs
included), then make its end state the world's, as without a recorder. Recording changes nothing about the trial:
the frames come from states the simulation passed through anyway.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol

from ropeplan.planning.grasp_cost import CandidateResult
from ropeplan.planning.plan_grasp import PlanGraspConfig
from ropeplan.sim.world import World

MOTION_FRAMES = 0.2
"""Simulated seconds between the recorded states of a grasp change (one control step of MPPI)."""


class Recorder(Protocol):
    """Anything that takes captioned frames of a world (:class:`ropeplan.sim.render.EpisodeVideo`)."""

    def frame(self, world: World, caption: str) -> None: ...


def recording(config: PlanGraspConfig, recorder: Recorder | None) -> PlanGraspConfig:
    """PlanGrasp's settings with the candidates' motions recorded when there is a recorder."""
    return config if recorder is None else replace(config, motion_frames=MOTION_FRAMES)


def caption(iteration: int, phase: str, world: World) -> str:
    """A frame's caption: the iteration, the phase and the live G_L-signature."""
    return f"iteration {iteration} | {phase} | G_L {sorted(world.signature().elements)}"


def show_grasp_change(
    recorder: Recorder | None, world: World, best: CandidateResult, iteration: int, what: str
) -> None:
    """Show the recorded states of the executed grasp change ``best`` (the world is left in the last of them; the
    caller restores ``best.end``)."""
    if recorder is None:
        return
    for state in best.motion:
        world.restore(state)
        recorder.frame(world, caption(iteration, what, world))


__all__ = ["MOTION_FRAMES", "Recorder", "caption", "recording", "show_grasp_change"]
