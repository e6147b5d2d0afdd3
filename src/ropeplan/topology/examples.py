"""Example states of the Untangle scene built from numbers alone (no simulator).

They use the paper's scene geometry (``mjregrasping`` facts, Sec. 5.1): the robot base at the origin facing +y,
a two-level computer rack whose 8 vertical faces are the obstacle loops, and a 1 m cable attached to the wall on
the left of the rack. The robot skeleton is a 13-point polyline per arm, like the authors' Val robot. They serve
the ``ropeplan signature --demo`` command, the benchmarks and the tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ropeplan.topology.grasp_loops import grasp_loop_signature
from ropeplan.topology.signature import GLSignature
from ropeplan.topology.skeleton import Skeleton, rectangle

RACK_Y = (0.51, 1.01)
RACK_LEVELS_Z = ((-0.415, 0.085), (0.085, 0.585))
ATTACH_POINT = (-0.665, 0.71, 0.23)
BASE_POINT = (0.0, 0.0, 0.0)


def untangle_skeleton(half_width: float = 0.3) -> Skeleton:
    """The rack's 8 obstacle loops: per level, the side faces (x = -h, x = +h), then front (y = 0.51) and back.

    Args:
        half_width: the rack's half-width h in x (randomised in U(0.20, 0.40) by the paper's trials).
    """
    h = float(half_width)
    y0, y1 = RACK_Y
    loops = {}
    for level, (z0, z1) in enumerate(RACK_LEVELS_Z, start=1):
        for side, x in (("left", -h), ("right", h)):
            loops[f"rack{level}_{side}"] = rectangle([(x, y0, z0), (x, y1, z0), (x, y1, z1)])
        for face, y in (("front", y0), ("back", y1)):
            loops[f"rack{level}_{face}"] = rectangle([(-h, y, z0), (h, y, z0), (h, y, z1)])
    return Skeleton(loops)


def resample(waypoints: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """``n`` points evenly spaced in arc length along the polyline through ``waypoints`` (K, 3)."""
    seg = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(seg)))
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, waypoints[:, i]) for i in range(3)], axis=1)


def _arm(waypoints: list[tuple[float, float, float]], n: int = 13) -> NDArray[np.float64]:
    return resample(np.array([BASE_POINT, *waypoints]), n)


@dataclass(frozen=True)
class ExampleState:
    """The inputs of :func:`grasp_loop_signature` for one state, with a description."""

    name: str
    description: str
    rope: NDArray[np.float64]
    grasps: dict[str, float]
    arm_paths: dict[str, NDArray[np.float64]]
    skeletons: Skeleton
    attachments: tuple[float, ...] = (0.0,)
    base: NDArray[np.float64] = field(default_factory=lambda: np.array(BASE_POINT))

    def inputs(self) -> dict[str, Any]:
        """The keyword arguments of :func:`grasp_loop_signature` for this state."""
        return {
            "rope": self.rope,
            "grasps": self.grasps,
            "arm_paths": self.arm_paths,
            "skeletons": self.skeletons,
            "attachments": self.attachments,
            "base": self.base,
        }

    def signature(self) -> GLSignature:
        return grasp_loop_signature(**self.inputs())


def _cable(waypoints: list[tuple[float, float, float]], n: int = 25) -> NDArray[np.float64]:
    return resample(np.array([ATTACH_POINT, *waypoints]), n)


_THROUGH_RACK = [(-0.30, 0.74, 0.30), (-0.12, 0.76, 0.32), (-0.05, 0.51, 0.33), (0.02, 0.35, 0.33)]
_AROUND_RACK = [(-0.55, 0.45, 0.30), (-0.35, 0.36, 0.32), (-0.10, 0.33, 0.33), (0.02, 0.30, 0.33)]
_RIGHT_ARM = [(0.0, 0.0, 0.35), (0.18, 0.02, 0.45), (0.30, 0.15, 0.40), (0.12, 0.28, 0.36)]
_LEFT_ARM = [(0.0, 0.0, 0.35), (-0.18, 0.02, 0.45), (-0.40, 0.20, 0.40), (-0.50, 0.50, 0.32)]


def example_states(half_width: float = 0.3) -> dict[str, ExampleState]:
    """Four Untangle states covering the construction's cases.

    - ``tangled``: the cable runs into the rack's upper level through its left face and out of its front face; the
      right gripper holds the tip. One grasp loop, linked with those two obstacle loops.
    - ``untangled``: the cable runs around the front of the rack to the right gripper. One loop, linked with
      nothing.
    - ``two-grippers``: as ``tangled``, plus the left gripper holding the cable before it enters the rack: two
      loops, the left-attach loop unlinked and the left-right loop through the rack.
    - ``collapse``: as ``untangled`` with both grippers: the left-right loop links nothing, so the right gripper is
      dropped (the paper's rule) and one unlinked loop remains.
    """
    skeleton = untangle_skeleton(half_width)
    tangled = _cable(_THROUGH_RACK)
    free = _cable(_AROUND_RACK)
    right = _arm(_RIGHT_ARM)
    left_tangled = np.vstack([_arm(_LEFT_ARM)[:-1], tangled[5]])
    left_free = np.vstack([_arm(_LEFT_ARM)[:-1], free[5]])
    right_tip = {"right": np.vstack([right[:-1], tangled[-1]])}
    right_free = {"right": np.vstack([right[:-1], free[-1]])}
    loc_left = 5 / 24
    return {
        "tangled": ExampleState(
            "tangled",
            "right gripper at the tip, cable through the upper rack level",
            tangled,
            {"right": 1.0},
            right_tip,
            skeleton,
        ),
        "untangled": ExampleState(
            "untangled",
            "right gripper at the tip, cable around the rack",
            free,
            {"right": 1.0},
            right_free,
            skeleton,
        ),
        "two-grippers": ExampleState(
            "two-grippers",
            "left gripper before the rack, right at the tip, cable through the rack",
            tangled,
            {"left": loc_left, "right": 1.0},
            {"left": left_tangled, **right_tip},
            skeleton,
        ),
        "collapse": ExampleState(
            "collapse",
            "both grippers on a cable that runs around the rack (collapse rule)",
            free,
            {"left": loc_left, "right": 1.0},
            {"left": left_free, **right_free},
            skeleton,
        ),
    }
