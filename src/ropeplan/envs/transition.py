"""One executed control step as the costs see it: a rollout result of one sample and one step.

MPPI scores a sample by :meth:`ropeplan.control.Cost.evaluate` of a :class:`~ropeplan.control.rollout.RolloutResult`
holding the H + 1 control-step boundaries of the sample. The step an environment executes is such a sample with
H = 1: its boundaries are the state before and the state after the step, read off the world exactly as the rollout
backend reads them (the sensors' rope and tool points and contact counts, the finger and torso angles), with the
grasps held before the step (a rollout's grasps are decided at its start). Evaluating the task's cost on it gives
the cost MPPI would give this command as a one-step sample, term by term.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ropeplan.control.rollout import RolloutResult
from ropeplan.sim.world import World


@dataclass(frozen=True)
class Readout:
    """What the costs read of one state.

    Attributes:
        rope: (R, 3) rope points (sensors).
        tools: (G, 3) tool points (sensors), grippers in the robot description's order.
        contacts: the robot's contacts with the obstacles and the floor (sensors).
        fingers: (G,) finger angles.
        torso: (T,) torso joint angles (T may be 0).
    """

    rope: NDArray[np.float64]
    tools: NDArray[np.float64]
    contacts: float
    fingers: NDArray[np.float64]
    torso: NDArray[np.float64]

    @classmethod
    def of(cls, world: World) -> Readout:
        """The world's readout now (after a step, the sensors of its last physics step, as in a rollout)."""
        d = world.data
        layout = world.sensor_layout()
        return cls(
            rope=d.sensordata[layout["rope"]].reshape(-1, 3).copy(),
            tools=d.sensordata[layout["tools"]].reshape(-1, 3).copy(),
            contacts=float(d.sensordata[layout["contacts"]].sum()),
            fingers=d.qpos[world.finger_qpos_index].copy(),
            torso=d.qpos[world.torso_qpos_index].copy(),
        )


def transition_result(
    before: Readout,
    after: Readout,
    *,
    grasp_locs: NDArray[np.float64],
    control: NDArray[np.float64],
    duration: float,
    unstable: bool,
) -> RolloutResult:
    """The :class:`RolloutResult` of one sample (K = 1) and one step (H = 1) from ``before`` to ``after``.

    Args:
        before: the readout before the step.
        after: the readout after it (for a step that went unstable, pass ``before`` again: the unstable state
            has no readout worth scoring, and the cost's ``unstable`` term carries the penalty).
        grasp_locs: (G,) the loc each gripper held before the step, NaN where none.
        control: (nu,) the command executed.
        duration: the step's simulated seconds.
        unstable: whether the step went unstable.

    Raises:
        ValueError: for readouts of different sizes, or a ``grasp_locs`` that does not have one entry per gripper.
    """
    locs = np.asarray(grasp_locs, dtype=np.float64)
    if before.rope.shape != after.rope.shape or before.tools.shape != after.tools.shape:
        raise ValueError(f"after: expected a readout of the same world as before, got rope {after.rope.shape}")
    if locs.shape != (before.tools.shape[0],):
        raise ValueError(f"grasp_locs: expected ({before.tools.shape[0]},) locs (NaN for none), got {locs.shape}")

    def pair(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.stack([a, b])[None]  # (1, 2, ...)

    return RolloutResult(
        rope=pair(before.rope, after.rope),
        tools=pair(before.tools, after.tools),
        contacts=np.array([[before.contacts, after.contacts]]),
        fingers=pair(before.fingers, after.fingers),
        torso=pair(before.torso, after.torso),
        grasping=~np.isnan(locs),
        grasp_locs=locs,
        unstable=np.array([bool(unstable)]),
        controls=np.asarray(control, dtype=np.float64).reshape(1, 1, -1),
        durations=np.array([float(duration)]),
    )


__all__ = ["Readout", "transition_result"]
