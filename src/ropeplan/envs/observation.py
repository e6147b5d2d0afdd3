"""What an agent sees of a world: the observation space of a task and the observation of a state.

The observation is a dict of fixed-shape arrays (``G`` grippers, ``J`` robot hinges, ``R`` rope points, ``S``
obstacle loops of the scene's skeleton, ``M = 2 G`` signature rows):

- ``qpos``: (J,) float64, the robot's hinge angles (torso, arms, fingers; rad), in model order, bounded by the
  joints' ranges widened by :data:`QPOS_MARGIN` (MuJoCo's joint limits are soft: a joint pressed against its limit
  passes it by a little); an angle beyond that is clipped to the bound;
- ``qvel``: (J,) float64, their velocities (rad/s), unbounded (a velocity command is a set-point, not a limit);
- ``rope``: (R, 3) float64, the rope points from loc 0 to the tip (m, world frame), bounded by the floor's extent
  widened by the rope's length L (the rope hangs from a root inside that extent and no point is further than L
  from it);
- ``keypoint``: (3,) float64, the rope point that must reach the goal (the scene's keypoint loc), in the same
  bounds;
- ``grasped``: (G,) int8, 1 where the gripper holds the rope (grippers in the robot description's order);
- ``grasp_locs``: (G,) float64 in [0, 1], the loc each gripper holds, 0 where it holds nothing;
- ``signature``: (M, S) int64, the G_L-signature's elements (one h-signature per grasp loop, each row the loop's
  linking with the S obstacle loops), sorted as :attr:`~ropeplan.topology.GLSignature.elements` sorts them, then
  rows of zeros;
- ``signature_loops``: int64 in [0, M], how many rows of ``signature`` are grasp loops (a row of zeros below that
  count is a loop that links nothing; above it, padding). The multiset is ``signature[:signature_loops]``;
- ``goal``: (3,) float64, the point the task's cost pulls the keypoint towards now: the goal region's centre, or
  during Threading the centre of the fixture to thread next (the rope's bounds: a goal is within its reach);
- ``subgoal``: int64, Threading's stage (how many fixtures are threaded, 0 to 3); always 0 for Pulling and
  Untangle.

Why ``M = 2 G`` rows are enough: every grasp loop is a 3-cycle of the base and an edge between two vertices that are
neighbours along the rope, at least one of them a gripper (:mod:`ropeplan.topology.grasp_loops`), and a gripper has
at most two neighbours. The Pulling scene has no skeleton (S = 0), so its ``signature`` is (4, 0) and only
``signature_loops`` carries information.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ropeplan.sim.scenes import FLOOR_HALF_SIZE, FLOOR_Z
from ropeplan.sim.world import World
from ropeplan.topology import GLSignature

MAX_H = np.iinfo(np.int32).max  # bound of a linking number in the signature's Box (real ones are a handful)
QPOS_MARGIN = 0.05
"""rad: how far the ``qpos`` bounds lie outside the joints' ranges (a soft limit is passed by well under this)."""


def encode_signature(signature: GLSignature, *, rows: int, width: int) -> tuple[NDArray[np.int64], int]:
    """The signature as ``rows`` x ``width`` integers (its sorted elements, then zeros) and its number of loops.

    Raises:
        ValueError: when the signature has more than ``rows`` loops or elements of another width than ``width``.
    """
    elements = signature.elements
    if len(elements) > rows:
        raise ValueError(f"signature: {len(elements)} grasp loops do not fit {rows} rows ({signature})")
    out = np.zeros((rows, width), dtype=np.int64)
    for k, element in enumerate(elements):
        if len(element) != width:
            raise ValueError(f"signature: expected elements of {width} entries, got {element}")
        out[k] = element
    return out, len(elements)


class Observer:
    """Reads observations off one world (a trial: each trial is a world of its own, with the same sizes).

    Args:
        world: the world it reads.
        n_subgoals: Threading's number of fixtures (0 for the point-reaching tasks).
    """

    def __init__(self, world: World, n_subgoals: int = 0) -> None:
        self.world = world
        self.n_subgoals = int(n_subgoals)
        self.max_loops = 2 * len(world.robot.grippers)
        m = world.model
        joint_at = {int(m.jnt_qposadr[j]): j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE}
        joints = [joint_at[int(a)] for a in world.robot_qpos_index]
        # qvel addresses of the robot's hinges, aligned with World.robot_qpos_index
        self.qvel_index = np.array([m.jnt_dofadr[j] for j in joints], dtype=np.intp)
        limited = m.jnt_limited[joints].astype(bool)
        ranges = m.jnt_range[joints]
        self.qpos_low = np.where(limited, ranges[:, 0] - QPOS_MARGIN, -np.inf)
        self.qpos_high = np.where(limited, ranges[:, 1] + QPOS_MARGIN, np.inf)
        reach = float(world.scene.rope.length)
        self.point_low = np.array([-FLOOR_HALF_SIZE, -FLOOR_HALF_SIZE, FLOOR_Z]) - reach
        self.point_high = np.full(3, FLOOR_HALF_SIZE + reach)

    def space(self) -> spaces.Dict:
        """The observation space (see the module's text)."""
        w = self.world
        n_joints = len(w.robot_qpos_index)
        n_rope = len(w.rope_bodies) + 1
        n_grippers = len(w.robot.grippers)

        def points(*shape: int) -> spaces.Box:
            low, high = np.broadcast_to(self.point_low, shape), np.broadcast_to(self.point_high, shape)
            return spaces.Box(low, high, shape=shape, dtype=np.float64)

        return spaces.Dict(
            {
                "qpos": spaces.Box(self.qpos_low, self.qpos_high, shape=(n_joints,), dtype=np.float64),
                "qvel": spaces.Box(-np.inf, np.inf, shape=(n_joints,), dtype=np.float64),
                "rope": points(n_rope, 3),
                "keypoint": points(3),
                "grasped": spaces.MultiBinary(n_grippers),
                "grasp_locs": spaces.Box(0.0, 1.0, shape=(n_grippers,), dtype=np.float64),
                "signature": spaces.Box(0, MAX_H, shape=(self.max_loops, len(w.skeleton)), dtype=np.int64),
                "signature_loops": spaces.Discrete(self.max_loops + 1),
                "goal": points(3),
                "subgoal": spaces.Discrete(self.n_subgoals + 1),
            }
        )

    def observe(self, *, signature: GLSignature, goal: NDArray[np.float64], subgoal: int) -> dict[str, Any]:
        """The observation of the world's current state, given its ``signature`` (computed by the caller, who needs
        it too), the cost's current ``goal`` (3,) and Threading's ``subgoal``. Every array is new."""
        w = self.world
        d = w.data
        locs = w.grasp_locs()
        names = w.robot.gripper_names
        rows, count = encode_signature(signature, rows=self.max_loops, width=len(w.skeleton))
        return {
            "qpos": np.clip(d.qpos[w.robot_qpos_index], self.qpos_low, self.qpos_high).astype(np.float64),
            "qvel": d.qvel[self.qvel_index].astype(np.float64),
            "rope": w.rope_points().astype(np.float64),
            "keypoint": w.keypoint().astype(np.float64),
            "grasped": np.array([locs[g] is not None for g in names], dtype=np.int8),
            "grasp_locs": np.array([locs[g] or 0.0 for g in names], dtype=np.float64),
            "signature": rows,
            "signature_loops": np.int64(count),
            "goal": np.array(goal, dtype=np.float64),
            "subgoal": np.int64(subgoal),
        }


__all__ = ["MAX_H", "QPOS_MARGIN", "Observer", "encode_signature"]
