"""The robot's collision model for planning: which geom pairs IK and motion planning keep apart.

Two kinds of pairs are checked for the joints being planned:

- **robot against obstacles**: every robot geom that the planned joints move (the subtrees of their bodies)
  against every environment geom;
- **robot against itself**: geoms of different parts of the robot (each arm is a part, the torso and base are
  one more), where at least one of the two moves. Pairs that already touch in the robot's home pose (a shoulder
  link beside the torso block, say) are left out, as MoveIt's "default" allowed-collision entries are: such a pair
  is part of the robot's design, not a collision a planner could avoid. MuJoCo's own rule (a body never collides
  with its parent) applies too. The simulated robot has no self-collision (the physics lets an arm rest inside
  the torso, and MPPI does drive it there), so a self pair that is already closer than the clearance when the plan
  starts may stay as close, but not get deeper: the planner can always move the robot out of such a state, never
  further in.

The rope is not an obstacle for planning (see :mod:`ropeplan.planning.motion`).
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np
from numpy.typing import NDArray

from ropeplan.sim.robot import ENV_BIT, FINGER_BIT, ROBOT_BIT
from ropeplan.sim.world import World

_ROBOT_BITS = ROBOT_BIT | FINGER_BIT
HOME_CONTACT_DISTANCE = 0.01
"""m: robot geom pairs closer than this in the home pose are part of the design and never checked."""
START_SLACK = 0.001
"""m: how much deeper than at the start a self pair that starts in contact may get (numerical slack)."""


def subtree_bodies(model: mujoco.MjModel, root: int) -> set[int]:
    """Body ``root`` and every body below it."""
    out = {root}
    for b in range(root + 1, model.nbody):  # MuJoCo numbers children after their parents
        if model.body_parentid[b] in out:
            out.add(b)
    return out


def moved_geoms(model: mujoco.MjModel, joints: tuple[str, ...]) -> list[int]:
    """The robot collision geoms (robot or finger bits) that move when any of ``joints`` moves."""
    bodies: set[int] = set()
    for j in joints:
        bodies |= subtree_bodies(model, int(model.jnt_bodyid[model.joint(j).id]))
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies and model.geom_contype[g] & _ROBOT_BITS]


def env_geoms(model: mujoco.MjModel) -> list[int]:
    """The obstacle geoms (the environment's collision bit)."""
    return [g for g in range(model.ngeom) if model.geom_contype[g] & ENV_BIT]


@dataclass(frozen=True)
class RobotParts:
    """The robot's geoms split into parts: one per arm (the subtree of its first joint) and the rest (torso, base)."""

    arms: dict[str, tuple[int, ...]]
    body: tuple[int, ...]

    @classmethod
    def of(cls, world: World) -> RobotParts:
        m = world.model
        arms = {g.name: tuple(moved_geoms(m, (g.arm_joints[0],))) for g in world.robot.grippers}
        in_arm = {x for geoms in arms.values() for x in geoms}
        body = tuple(g for g in range(m.ngeom) if m.geom_contype[g] & _ROBOT_BITS and g not in in_arm)
        return cls(arms, body)

    @cached_property
    def part_of(self) -> dict[int, str]:
        out = {g: "body" for g in self.body}
        for name, geoms in self.arms.items():
            out.update(dict.fromkeys(geoms, name))
        return out


def planning_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``model`` whose collision bits let every robot geom touch every robot and obstacle geom (and
    nothing touch the rope): what IK's collision limits and the motion checker filter their pairs from. MuJoCo
    filters pairs by the bodies' bits too (``body_contype``, the union of their geoms' bits, set when the model is
    compiled), so those are rewritten as well."""
    out = copy.copy(model)
    env = np.array(env_geoms(model), dtype=int)
    robot = np.flatnonzero(model.geom_contype & _ROBOT_BITS)
    out.geom_contype[:] = 0
    out.geom_conaffinity[:] = 0
    out.geom_contype[env], out.geom_conaffinity[env] = ENV_BIT, 0
    out.geom_contype[robot], out.geom_conaffinity[robot] = ROBOT_BIT, ROBOT_BIT | ENV_BIT
    out.body_contype[:] = 0
    out.body_conaffinity[:] = 0
    np.bitwise_or.at(out.body_contype, out.geom_bodyid, out.geom_contype)
    np.bitwise_or.at(out.body_conaffinity, out.geom_bodyid, out.geom_conaffinity)
    return out


def _only_checked_geoms_collide(
    model: mujoco.MjModel, moved: list[int], env: NDArray[np.int_], self_pairs: list[tuple[int, int]]
) -> None:
    """Rewrite a planning model's collision bits (in place) so that ``mj_collision`` looks only at pairs a checker
    may check: moved robot geoms against obstacles, against each other and against the robot geoms of its self
    pairs. A pair it leaves out (an obstacle against a robot geom that does not move, two geoms that do not move)
    is never checked, so the checker's answers stay the same; each pair's contacts are computed alone, so those of
    the pairs kept do not change either."""
    moved_bit, env_bit, other_bit = 1, 2, 4
    partners = {g for pair in self_pairs for g in pair} - set(moved)
    model.geom_contype[:] = 0
    model.geom_conaffinity[:] = 0
    model.geom_contype[moved], model.geom_conaffinity[moved] = moved_bit, moved_bit | env_bit | other_bit
    model.geom_contype[env], model.geom_conaffinity[env] = env_bit, moved_bit
    others = np.array(sorted(partners), dtype=int)
    model.geom_contype[others], model.geom_conaffinity[others] = other_bit, moved_bit
    model.body_contype[:] = 0
    model.body_conaffinity[:] = 0
    np.bitwise_or.at(model.body_contype, model.geom_bodyid, model.geom_contype)
    np.bitwise_or.at(model.body_conaffinity, model.geom_bodyid, model.geom_conaffinity)


def self_collision_pairs(world: World, moved: list[int]) -> list[tuple[int, int]]:
    """Robot geom pairs of different parts, at least one of them in ``moved``, apart in the home pose."""
    m = world.model
    parts = RobotParts.of(world)
    part = parts.part_of
    home = _home_data(world)
    moving = set(moved)
    robot = sorted(part)
    pairs = []
    for i, a in enumerate(robot):
        for b in robot[i + 1 :]:
            if part[a] == part[b] or (a not in moving and b not in moving):
                continue
            if _parent_or_child(m, a, b):
                continue
            if mujoco.mj_geomDistance(m, home, a, b, HOME_CONTACT_DISTANCE, None) < HOME_CONTACT_DISTANCE:
                continue
            pairs.append((a, b))
    return pairs


def _parent_or_child(m: mujoco.MjModel, a: int, b: int) -> bool:
    ba, bb = int(m.geom_bodyid[a]), int(m.geom_bodyid[b])
    return ba == bb or m.body_parentid[ba] == bb or m.body_parentid[bb] == ba


def _home_data(world: World) -> mujoco.MjData:
    """A scratch state with the robot in its home pose (joints not named by the robot at 0)."""
    m = world.model
    d = mujoco.MjData(m)
    d.qpos[:] = world.data.qpos
    d.qpos[world.robot_qpos_index] = 0.0
    for name, value in world.robot.home.items():
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = value
    mujoco.mj_kinematics(m, d)
    return d


class CollisionChecker:
    """Is a configuration of ``joints`` clear, with the rest of the world frozen at its current state?

    Clear means: no checked pair (robot against obstacles; with ``self_collision``, robot against itself) is closer
    than ``clearance``. Works on a private copy of the model whose collision bits let only the moved robot geoms
    touch (the environment, each other, and the robot geoms of their self pairs), with the robot geoms' margin set
    to the clearance, so one ``mj_collision`` finds every pair within reach that could be checked; contacts of the
    pairs among those that are not checked (within one part, touching at home) are ignored through a pair mask.
    Leaving the unmoved geoms out of the collision pass halves the time of a check on the paper's robot and gives
    the same answers (each pair's contacts are computed alone).
    """

    def __init__(self, world: World, joints: tuple[str, ...], clearance: float, *, self_collision: bool = True) -> None:
        m = world.model
        self.joints = tuple(joints)
        self.model = planning_model(m)
        mm = self.model
        robot = np.flatnonzero(m.geom_contype & _ROBOT_BITS)
        env = np.array(env_geoms(m), dtype=int)
        self.moved = moved_geoms(m, self.joints)
        mm.geom_margin[:] = 0.0
        mm.geom_gap[:] = 0.0
        mm.geom_margin[robot] = clearance
        mask = np.zeros((m.ngeom, m.ngeom), dtype=bool)
        mask[np.ix_(np.asarray(self.moved, dtype=int), np.asarray(env, dtype=int))] = True
        self.self_pairs = self_collision_pairs(world, self.moved) if self_collision else []
        for a, b in self.self_pairs:
            mask[a, b] = True
        self.mask = mask | mask.T
        _only_checked_geoms_collide(mm, self.moved, env, self.self_pairs)
        self.clearance = clearance
        self.data = mujoco.MjData(mm)
        self.data.qpos[:] = world.data.qpos
        jids = [m.joint(j).id for j in self.joints]
        self.qadr = m.jnt_qposadr[jids]
        n = len(self.qadr)
        contiguous = n > 0 and np.array_equal(self.qadr, np.arange(self.qadr[0], self.qadr[0] + n))
        self._qpos_index = slice(int(self.qadr[0]), int(self.qadr[0]) + n) if contiguous else self.qadr
        self.low, self.high = m.jnt_range[jids].T
        # the simulated robot has no self-collision, so a trial's state may have an arm resting inside the torso:
        # such a pair may stay as close as it starts (less a millimetre of slack), never get deeper
        self.minimum = np.full((m.ngeom, m.ngeom), clearance)
        start = self.data.qpos[self.qadr].copy()
        for dist, a, b in self._contacts(start):
            if dist < clearance and (a, b) in self._self_set:
                self.minimum[a, b] = self.minimum[b, a] = min(self.minimum[a, b], dist - START_SLACK)
        # one lookup per contact in valid(): the least distance allowed for the pair, -inf for a pair not checked;
        # valid() compares Python floats (the same IEEE doubles): with a handful of joints and contacts a check,
        # NumPy's per-call cost was half of its Python side
        self._limits = np.where(self.mask, self.minimum, -np.inf).ravel().tolist()
        self._ngeom = m.ngeom
        self._ranges = tuple(zip(self.low.tolist(), self.high.tolist(), strict=True))
        self.checks = 0

    @property
    def _self_set(self) -> set[tuple[int, int]]:
        return {p for a, b in self.self_pairs for p in ((a, b), (b, a))}

    def _contacts(self, q: NDArray[np.float64]) -> list[tuple[float, int, int]]:
        d = self.data
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_collision(self.model, d)
        geoms = d.contact.geom[: d.ncon]
        checked = self.mask[geoms[:, 0], geoms[:, 1]]
        dist = d.contact.dist[: d.ncon][checked]
        return [(float(x), int(a), int(b)) for x, (a, b) in zip(dist, geoms[checked], strict=True)]

    def closest(self, q: NDArray[np.float64]) -> tuple[float, tuple[int, int] | None]:
        """The smallest distance (m) of a checked pair within reach, and that pair (``inf, None`` if none)."""
        contacts = self._contacts(q)
        if not contacts:
            return float("inf"), None
        dist, a, b = min(contacts)
        return dist, (a, b)

    def valid(self, q: NDArray[np.float64] | Sequence[float]) -> bool:
        """Within the joint ranges, every checked pair at least ``clearance`` apart (a self pair that started
        closer: no closer than it started). ``q``: the joint values, an array or a sequence of floats."""
        self.checks += 1
        values = q.tolist() if isinstance(q, np.ndarray) else q
        for v, (lo, hi) in zip(values, self._ranges, strict=True):
            if v < lo or v > hi:
                return False
        d = self.data
        d.qpos[self._qpos_index] = values
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_collision(self.model, d)
        ncon = d.ncon
        if not ncon:
            return True
        contact = d.contact
        limits, ngeom = self._limits, self._ngeom
        for (a, b), dist in zip(contact.geom[:ncon].tolist(), contact.dist[:ncon].tolist(), strict=True):
            if not dist >= limits[a * ngeom + b]:  # a NaN distance is not clear
                return False
        return True

    def path_valid(self, path: NDArray[np.float64], resolution: float) -> bool:
        """Re-check a path by linear interpolation at ``resolution`` rad."""
        for a, b in itertools.pairwise(path):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / resolution)))
            for t in np.linspace(0.0, 1.0, n + 1):
                if not self.valid(a + t * (b - a)):
                    return False
        return True


__all__ = ["CollisionChecker", "RobotParts", "env_geoms", "moved_geoms", "planning_model", "self_collision_pairs"]
