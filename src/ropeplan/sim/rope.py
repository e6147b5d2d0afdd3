"""The deformable one-dimensional object (DOO): a chain of capsules joined by ball joints.

MuJoCo 4 removed ``<composite>``, so the chain is built here with `MjSpec`: body ``i`` carries a capsule from its
origin along its local +x axis, and body ``i + 1`` sits at the capsule's end on a ball joint with the rope's
stiffness and damping. The first body hangs on a ball joint at the root (the attach point); a ball root instead of
a free joint plus a connect constraint is what keeps Euler stable at dt = 0.02 s (physics budget).

Locations along the rope are ``loc`` in [0, 1]: body ``i`` of ``n`` starts at ``loc = i / n`` and the tip is
``loc = 1``, so the ``n + 1`` rope points (body origins and the tip) are evenly spaced in material coordinate, as
:func:`ropeplan.topology.grasp_loop_signature` expects.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from ropeplan.sim.robot import CONTACT
from ropeplan.validation import as_loc

MAX_SEGMENTS = 500
"""The most capsule bodies a rope may have."""
ROPE_RANGES: dict[str, tuple[float, float, str]] = {
    "length": (0.0, 100.0, "m"),
    "radius": (0.0, 1.0, "m"),
    "mass": (0.0, 1000.0, "kg"),
    "stiffness": (0.0, 1e6, "N m / rad"),
    "damping": (0.0, 1e6, "N m s / rad"),
    "friction": (0.0, 100.0, ""),
    "armature": (0.0, 1e3, "kg m^2"),
}
"""The range of each number of a :class:`RopeConfig` (beyond them MuJoCo's model is no rope, or cannot be built)."""


@dataclass(frozen=True)
class RopeConfig:
    """A rope, cable or hose (facts Sec. 4).

    Attributes:
        n_segments: number of capsule bodies.
        length: total length, m.
        radius: capsule radius, m.
        stiffness: ball-joint stiffness, N m / rad.
        damping: ball-joint damping, N m s / rad.
        mass: total mass, kg (spread evenly over the segments).
        friction: sliding friction of the capsules.
        armature: ball-joint armature, kg m^2; a little keeps the light segments from jittering in contact at
            dt = 0.02 s.
        rgba: colour.
    """

    n_segments: int = 11
    length: float = 1.0
    radius: float = 0.01
    stiffness: float = 0.04
    damping: float = 0.015
    mass: float = 0.36
    friction: float = 1.0
    armature: float = 0.001
    rgba: tuple[float, float, float, float] = (0.85, 0.45, 0.1, 1.0)

    def __post_init__(self) -> None:
        if int(self.n_segments) < 2:
            raise ValueError(f"n_segments: a rope needs at least 2 segments, got {self.n_segments}")
        if int(self.n_segments) > MAX_SEGMENTS:
            raise ValueError(f"n_segments: a rope has at most {MAX_SEGMENTS} segments, got {self.n_segments}")
        for name, (low, high, unit) in ROPE_RANGES.items():
            value = float(getattr(self, name))
            positive = name in ("length", "radius", "mass")
            if not (low <= value <= high and (value > 0 or not positive)):
                kind = "a positive number" if positive else "a number"
                raise ValueError(f"{name}: expected {kind} in [{low:g}, {high:g}] {unit}, got {getattr(self, name)!r}")
        if self.radius * 2 >= self.segment_length:
            raise ValueError(
                f"radius: {self.radius} m is too thick for segments of {self.segment_length:.4f} m (need 2r < segment)"
            )

    @property
    def segment_length(self) -> float:
        return self.length / self.n_segments


UNTANGLE_CABLE = RopeConfig(n_segments=11, length=1.0, radius=0.01, stiffness=0.04, damping=0.015, mass=0.36)
THREADING_CABLE = RopeConfig(n_segments=14, length=2.0, radius=0.01, stiffness=0.1, damping=0.015, mass=0.69)
PULLING_HOSE = RopeConfig(
    n_segments=34, length=3.0, radius=0.018, stiffness=0.2, damping=0.02, mass=3.88, rgba=(0.1, 0.5, 0.2, 1.0)
)
# The same hose with half the segments: about half the floor contacts and 4.4x the physics speed (measured with
# /tmp-style random commands on trial 0: 6,231 vs 1,427 steps/s on one core). Pulling has no skeleton, so the
# coarser chain changes no signature.
PULLING_HOSE_LEAN = RopeConfig(
    n_segments=17, length=3.0, radius=0.018, stiffness=0.2, damping=0.02, mass=3.88, rgba=(0.1, 0.5, 0.2, 1.0)
)


def rope_body_name(i: int) -> str:
    return f"rope_{i}"


def build_rope(spec: mujoco.MjSpec, config: RopeConfig, *, root: NDArray[np.float64]) -> list[str]:
    """Add the rope to ``spec`` with its first body on a ball joint at ``root`` (3,), pointing along +x.

    Returns:
        the rope's body names, root first.
    """
    seg = config.segment_length
    mass = config.mass / config.n_segments
    contype, conaffinity = CONTACT["rope"]
    parent = spec.worldbody
    names = []
    for i in range(config.n_segments):
        body = parent.add_body(name=rope_body_name(i), pos=list(root) if i == 0 else [seg, 0, 0])
        body.add_joint(
            name=f"rope_joint_{i}",
            type=mujoco.mjtJoint.mjJNT_BALL,
            stiffness=config.stiffness if i > 0 else 0.0,
            damping=config.damping,
            armature=config.armature,
        )
        body.add_geom(
            name=f"rope_geom_{i}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, seg, 0, 0],
            size=[config.radius, 0, 0],
            mass=mass,
            friction=[config.friction, 0.005, 0.0001],
            condim=3,
            contype=contype,
            conaffinity=conaffinity,
            rgba=list(config.rgba),
        )
        names.append(body.name)
        parent = body
    return names


def loc_to_body(loc: float, n_segments: int) -> tuple[int, float]:
    """The rope body holding ``loc`` and the loc's offset along that body's x axis as a fraction of a segment.

    The tip (loc 1) belongs to the last body at fraction 1.
    """
    loc = as_loc(loc, "loc")
    s = loc * n_segments
    i = min(int(np.floor(s)), n_segments - 1)
    return i, s - i


def chain_quaternions(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Ball-joint quaternions (n, 4) that lay a chain along ``points`` (n + 1, 3) (equal segment lengths assumed).

    Joint ``i`` holds body ``i``'s orientation relative to its parent (the world for ``i = 0``); body ``i``'s x axis
    points from ``points[i]`` to ``points[i + 1]``. The roll about the axis is chosen by minimal rotation, so the
    result is deterministic.
    """
    dirs = np.diff(points, axis=0)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    out = np.empty((len(dirs), 4))
    world = np.array([1.0, 0.0, 0.0, 0.0])
    prev_axis = np.array([1.0, 0.0, 0.0])
    prev_world = world
    for i, d in enumerate(dirs):
        # minimal rotation taking the parent's x axis (prev_axis, in world) to d, composed on the parent's frame
        turn = _rotation_between(prev_axis, d)
        body_world = np.empty(4)
        mujoco.mju_mulQuat(body_world, turn, prev_world)
        inv = np.empty(4)
        mujoco.mju_negQuat(inv, prev_world)
        rel = np.empty(4)
        mujoco.mju_mulQuat(rel, inv, body_world)
        out[i] = rel / np.linalg.norm(rel)
        prev_world, prev_axis = body_world, d
    return out


def _rotation_between(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """The quaternion of the smallest rotation taking unit vector ``a`` to unit vector ``b``."""
    c = float(np.dot(a, b))
    if c < -1.0 + 1e-12:
        helper = np.eye(3)[int(np.argmin(np.abs(a)))]
        axis = np.cross(a, helper)
        axis /= np.linalg.norm(axis)
        return np.array([0.0, *axis])
    q = np.array([1.0 + c, *np.cross(a, b)])
    return q / np.linalg.norm(q)


def resample_chain(waypoints: NDArray[np.float64], n_segments: int, segment: float) -> NDArray[np.float64]:
    """``n_segments + 1`` points, consecutive ones exactly ``segment`` apart, walking along the polyline ``waypoints``.

    Each next point is where a sphere of radius ``segment`` around the current point first leaves the polyline; past
    the polyline's end the chain continues straight in the last direction.
    """
    pts = [np.asarray(waypoints[0], dtype=float)]
    k = 0  # current polyline segment
    wp = np.asarray(waypoints, dtype=float)
    for _ in range(n_segments):
        p = pts[-1]
        found = None
        while k < len(wp) - 1:
            a, b = wp[k], wp[k + 1]
            d = b - a
            # solve |a + t d - p| = segment for the largest t in [0, 1]
            f = a - p
            qa, qb, qc = d @ d, 2 * f @ d, f @ f - segment**2
            disc = qb * qb - 4 * qa * qc
            if qa > 0 and disc >= 0:
                t = (-qb + np.sqrt(disc)) / (2 * qa)
                if 0.0 <= t <= 1.0 and np.linalg.norm(a + t * d - p) > 0:
                    found = a + t * d
                    break
            k += 1
        if found is None:
            direction = wp[-1] - wp[-2] if len(wp) > 1 else np.array([1.0, 0, 0])
            direction = direction / np.linalg.norm(direction)
            found = p + segment * direction
        pts.append(found)
    return np.array(pts)
