"""Recording a trial as it runs: what the episode loops show a recorder (a video, or anything with ``frame``).

The loops call :meth:`Recorder.frame` after every control step, captioned with the iteration, the phase and the
live G_L-signature; when a grasp change is executed, they first show the states PlanGrasp recorded along its
simulation (``PlanGraspConfig.motion_frames``: the release, the arm's motion, the grasp and the settling, hand-overs
included), then make its end state the world's, as without a recorder. Recording changes nothing about the trial:
the frames come from states the simulation passed through anyway.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Protocol

from ropeplan.planning.grasp_cost import CandidateResult
from ropeplan.planning.plan_grasp import PlanGraspConfig
from ropeplan.sim.world import World
from ropeplan.topology import GLSignature

MOTION_FRAMES = 0.2
"""Simulated seconds between the recorded states of a grasp change (one control step of MPPI)."""


@dataclass(frozen=True)
class Caption:
    """What a frame shows besides the world: the iteration, the phase (``"start"``, ``"MPPI"``, ``"grasp change"``,
    ``"hand-over"``, ...) and the live G_L-signature (its loops and h-signatures included); ``str`` gives the text a
    video draws on the frame."""

    iteration: int
    phase: str
    signature: GLSignature

    def __str__(self) -> str:
        return f"iteration {self.iteration} | {self.phase} | G_L {sorted(self.signature.elements)}"


class Recorder(Protocol):
    """Anything that takes captioned frames of a world (:class:`ropeplan.sim.render.EpisodeVideo`,
    :class:`ropeplan.tasks.trajectory.TrajectoryRecorder`)."""

    def frame(self, world: World, caption: Caption) -> None: ...


class Recorders:
    """Several recorders as one: each frame goes to each of them, in order (a video and a trajectory of a trial)."""

    def __init__(self, recorders: Sequence[Recorder]) -> None:
        self.recorders = tuple(recorders)

    def frame(self, world: World, caption: Caption) -> None:
        for recorder in self.recorders:
            recorder.frame(world, caption)


def recorders(*given: Recorder | None) -> Recorder | None:
    """The given recorders as one (None when none is given, the one itself when there is one)."""
    present = [r for r in given if r is not None]
    if not present:
        return None
    return present[0] if len(present) == 1 else Recorders(present)


def recording(config: PlanGraspConfig, recorder: Recorder | None) -> PlanGraspConfig:
    """PlanGrasp's settings with the candidates' motions recorded when there is a recorder."""
    return config if recorder is None else replace(config, motion_frames=MOTION_FRAMES)


def caption(iteration: int, phase: str, world: World) -> Caption:
    """A frame's caption: the iteration, the phase and the live G_L-signature."""
    return Caption(iteration, phase, world.signature())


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


__all__ = [
    "MOTION_FRAMES",
    "Caption",
    "Recorder",
    "Recorders",
    "caption",
    "recorders",
    "recording",
    "show_grasp_change",
]
