"""MPPI costs as declared, weighted terms, vectorised over samples and time (in the style of mujoco_mpc).

A :class:`Cost` is a list of :class:`CostTerm` (a name, a weight and a function of the rollout result returning one
unweighted value per sample). :meth:`Cost.evaluate` returns the total and the weighted value of every term, so a run
can show which term drives the behaviour.

:func:`point_reaching_cost` is the paper's Eq. (pointReachingCost) with the supporting terms of the authors' code
(facts 6.3); :func:`threading_cost` adds the magnetic-field term of Wang et al. (facts 6.4). :func:`disc_penetrated`
is the threading planner's test that the tip has passed through the current fixture.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.control.rollout import RolloutResult
from ropeplan.sim.robot import GripperDescription
from ropeplan.topology import Skeleton, biot_savart_field
from ropeplan.topology.grasp_loops import rope_point
from ropeplan.validation import as_loc, as_point, check_fields

TermFn = Callable[[RolloutResult], NDArray[np.float64]]


@dataclass(frozen=True)
class CostTerm:
    """One weighted term: ``weight * fn(result)``, fn giving (K,) unweighted costs."""

    name: str
    weight: float
    fn: TermFn


@dataclass(frozen=True)
class Cost:
    """A sum of weighted terms."""

    terms: tuple[CostTerm, ...]

    def evaluate(self, result: RolloutResult) -> tuple[NDArray[np.float64], dict[str, NDArray[np.float64]]]:
        """The (K,) total and each term's (K,) weighted contribution. Non-finite values become a large cost."""
        per_term = {}
        total = np.zeros(len(result.unstable))
        for term in self.terms:
            value = term.weight * np.asarray(term.fn(result), dtype=np.float64)
            value = np.where(np.isfinite(value), value, 1e6)
            per_term[term.name] = value
            total += value
        return total, per_term

    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.terms)


@dataclass(frozen=True)
class PointReachingWeights:
    """Weights and constants of the point-reaching cost (facts 6.3 / 6.6; the paper's alpha_1..3)."""

    keypoint: float = 1.0
    gripper_to_goal: float = 1.0  # alpha_1
    contact: float = 3.0  # alpha_2, on min((n / 6)^0.5, 1)
    smoothness: float = 0.02  # alpha_3, on the change of consecutive commands
    unstable: float = 100.0
    grasp_finger: float = 0.5
    grasp_pos: float = 1.0
    idle_rope_distance: float = 0.3
    max_expected_contacts: float = 6.0
    contact_exponent: float = 0.5
    idle_squared_distance: float = 0.10  # m^2: an idle gripper keeps about 0.32 m from the rope

    def __post_init__(self) -> None:
        check_fields(self, non_negative=tuple(f.name for f in fields(self) if f.name != "max_expected_contacts"))
        check_fields(self, positive=("max_expected_contacts",))


@dataclass(frozen=True)
class GraspGoal:
    """The grasps the controller should hold: gripper -> loc, or None for "keep free".

    A gripper that holds a different loc than asked (by more than ``loc_tolerance``) or should be free is driven to
    open its fingers; one that should grasp is driven to close them and to bring its tool to the loc.
    """

    locs: Mapping[str, float | None] = field(default_factory=dict)
    loc_tolerance: float = 0.025


def _contact_shaping(n: NDArray[np.float64], w: PointReachingWeights) -> NDArray[np.float64]:
    return np.minimum((n / w.max_expected_contacts) ** w.contact_exponent, 1.0)


def _finger_targets(
    result: RolloutResult, goal: GraspGoal, grippers: Sequence[GripperDescription], w: PointReachingWeights
) -> NDArray[np.float64]:
    """Desired finger angle per gripper: open (1.5 x the open threshold) or closed."""
    targets = []
    for i, g in enumerate(grippers):
        want = goal.locs.get(g.name)
        holding = bool(result.grasping[i])
        held = result.grasp_locs[i]
        should_open = want is None or (holding and abs(held - want) >= goal.loc_tolerance)
        targets.append(1.5 * g.finger_open if should_open else g.finger_closed)
    return np.array(targets)


def _grasp_pos(r: RolloutResult, grippers: Sequence[GripperDescription], goal: GraspGoal | None) -> NDArray[np.float64]:
    """Per sample: the tools' distances to the rope points their grippers should grasp, summed over the states."""
    total = np.zeros(r.rope.shape[0])
    if goal is None:
        return total
    for i, g in enumerate(grippers):
        want = goal.locs.get(g.name)
        if want is not None:
            total += np.linalg.norm(r.tools[:, :, i] - rope_point(r.rope, want), axis=-1).sum(axis=1)
    return total


def _idle_rope_distance(
    r: RolloutResult, grippers: Sequence[GripperDescription], goal: GraspGoal | None, squared_distance: float
) -> NDArray[np.float64]:
    """Per sample: each idle gripper's ``|min_i |r_i - tool|^2 - squared_distance|``, summed over the states."""
    total = np.zeros(r.rope.shape[0])
    for i, g in enumerate(grippers):
        idle = (goal.locs.get(g.name) is None) if goal is not None else not r.grasping[i]
        if idle:
            d2 = ((r.rope - r.tools[:, :, i : i + 1]) ** 2).sum(-1).min(axis=-1)  # (K, T)
            total += np.abs(d2 - squared_distance).sum(axis=1)
    return total


def point_reaching_cost(
    *,
    goal_point: ArrayLike,
    keypoint_loc: float,
    grippers: Sequence[GripperDescription],
    grasp_goal: GraspGoal | None = None,
    weights: PointReachingWeights | None = None,
) -> Cost:
    """The paper's point-reaching cost (Eq. pointReachingCost) plus the supporting terms of facts 6.3.

    Terms (summed over the H + 1 states unless noted):

    - ``keypoint``: ``|p(l_k) - p_goal|`` over t = 1..H;
    - ``gripper_to_goal``: sum over grasping grippers of ``|tool - p_goal|`` (alpha_1);
    - ``contact``: ``min((n_con / 6)^0.5, 1)`` of the robot's contacts with obstacles and floor (alpha_2);
    - ``smoothness``: ``sum_t |u_{t+1} - u_t|`` (alpha_3; the authors' form of the velocity penalty);
    - ``unstable``: 1 for a sample that went unstable;
    - ``grasp_finger``: finger angles' distance to open/closed as the grasp goal asks;
    - ``grasp_pos``: tool distance to the rope point each gripper should grasp;
    - ``idle_rope_distance``: an idle gripper's ``|min_i |r_i - tool|^2 - 0.1|``, keeping it away from the rope.

    Args:
        goal_point: (3,) the goal's centre.
        keypoint_loc: the keypoint's loc.
        grippers: the robot's :class:`~ropeplan.sim.robot.GripperDescription` s, in order.
        grasp_goal: the grasps to hold (default: whatever is held at the start of each rollout).
        weights: the weights (default: the paper's).
    """
    goal = as_point(goal_point, "goal_point")
    loc = as_loc(keypoint_loc, "keypoint_loc")
    w = weights or PointReachingWeights()

    def keypoint(r: RolloutResult) -> NDArray[np.float64]:
        kp = rope_point(r.rope[:, 1:], loc)
        return np.linalg.norm(kp - goal, axis=-1).sum(axis=1)

    def gripper_to_goal(r: RolloutResult) -> NDArray[np.float64]:
        dist = np.linalg.norm(r.tools - goal, axis=-1)  # (K, T, G)
        return (dist * r.grasping).sum(axis=(1, 2))

    def contact(r: RolloutResult) -> NDArray[np.float64]:
        return _contact_shaping(r.contacts, w).sum(axis=1)

    def smoothness(r: RolloutResult) -> NDArray[np.float64]:
        return np.linalg.norm(np.diff(r.controls, axis=1), axis=-1).sum(axis=1)

    def unstable(r: RolloutResult) -> NDArray[np.float64]:
        return r.unstable.astype(np.float64)

    def grasp_finger(r: RolloutResult) -> NDArray[np.float64]:
        gg = grasp_goal or GraspGoal(
            {g.name: (None if np.isnan(x) else x) for g, x in zip(grippers, r.grasp_locs, strict=True)}
        )
        targets = _finger_targets(r, gg, grippers, w)
        return np.abs(r.fingers - targets).sum(axis=(1, 2))

    def grasp_pos(r: RolloutResult) -> NDArray[np.float64]:
        return _grasp_pos(r, grippers, grasp_goal)

    def idle_rope_distance(r: RolloutResult) -> NDArray[np.float64]:
        return _idle_rope_distance(r, grippers, grasp_goal, w.idle_squared_distance)

    return Cost(
        (
            CostTerm("keypoint", w.keypoint, keypoint),
            CostTerm("gripper_to_goal", w.gripper_to_goal, gripper_to_goal),
            CostTerm("contact", w.contact, contact),
            CostTerm("smoothness", w.smoothness, smoothness),
            CostTerm("unstable", w.unstable, unstable),
            CostTerm("grasp_finger", w.grasp_finger, grasp_finger),
            CostTerm("grasp_pos", w.grasp_pos, grasp_pos),
            CostTerm("idle_rope_distance", w.idle_rope_distance, idle_rope_distance),
        )
    )


def field_angle(
    rope: NDArray[np.float64], skeleton_loop: NDArray[np.float64], keypoint_loc: float, *, sharpness: float = 20.0
) -> NDArray[np.float64]:
    """Wang et al.'s magnetic-field cost: for each rope point and step, the angle between its displacement over the
    step and the obstacle loop's field at its position, weighted by ``exp(-sharpness |loc_i - loc_k|)``.

    Args:
        rope: (K, T, R, 3) rope points over time.
        skeleton_loop: (M, 3) the fixture's obstacle loop.
        keypoint_loc: loc where the weights peak (the tip).

    Returns:
        (K,) the summed weighted angles (rad).
    """
    k, t, n, _ = rope.shape
    pts = rope[:, :-1].reshape(-1, 3)
    field = biot_savart_field(skeleton_loop, pts).reshape(k, t - 1, n, 3)
    disp = np.diff(rope, axis=1)
    dot = (disp * field).sum(-1)
    norms = np.linalg.norm(disp, axis=-1) * np.linalg.norm(field, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        angle = np.arccos(np.clip(dot / norms, -1.0, 1.0))
    angle = np.where(norms > 1e-12, angle, 0.0)
    locs = np.linspace(0.0, 1.0, n)
    weights = np.exp(-sharpness * np.abs(locs - keypoint_loc))
    return (angle * weights).sum(axis=(1, 2))


def threading_cost(
    *,
    skeleton: Skeleton,
    fixture: str,
    keypoint_loc: float,
    grippers: Sequence,
    grasp_goal: GraspGoal | None = None,
    weights: PointReachingWeights | None = None,
    field_weight: float = 0.25,
    torso_weight: float = 0.75,
    torso_joint: int = 1,
    torso_target: float = 0.2,
    pass_through: float = 0.0,
) -> Cost:
    """The threading cost (facts 6.4): point reaching towards the fixture's centre plus the magnetic-field term and
    a torso posture term, ``torso_weight * sum_t |q_torso[torso_joint] - torso_target|`` (Val's pitch joint57 at
    0.2 rad; no term for a robot with fewer torso joints). With ``pass_through`` (m), the point reached is that far
    past the centre along the disc's normal (the field at the centre, :func:`disc_penetrated`)."""
    if fixture not in skeleton:
        raise ValueError(f"fixture: unknown obstacle loop {fixture!r}; known are {list(skeleton)}")
    if not (np.isfinite(pass_through) and pass_through >= 0):
        raise ValueError(f"pass_through: expected a non-negative distance, got {pass_through}")
    loop = skeleton[fixture]
    goal = loop.mean(axis=0)
    if pass_through > 0:
        normal = biot_savart_field(loop, goal[None])[0]
        goal = goal + pass_through * normal / np.linalg.norm(normal)
    base = point_reaching_cost(
        goal_point=goal,
        keypoint_loc=keypoint_loc,
        grippers=grippers,
        grasp_goal=grasp_goal,
        weights=weights,
    )
    terms = [*base.terms, CostTerm("field", field_weight, lambda r: field_angle(r.rope, loop, keypoint_loc))]

    def torso(r: RolloutResult) -> NDArray[np.float64]:
        if r.torso.shape[-1] <= torso_joint:
            return np.zeros(r.torso.shape[0])
        return np.abs(r.torso[:, 1:, torso_joint] - torso_target).sum(axis=1)

    terms.append(CostTerm("torso", torso_weight, torso))
    return Cost(tuple(terms))


def disc_penetrated(tip: ArrayLike, skeleton_loop: ArrayLike, *, depth: float | None = None) -> bool:
    """Whether the tip has passed through the disc spanned by an obstacle loop (facts 6.4).

    The disc: centre = mean of the loop's vertices, normal = the loop's field at the centre, radius = the largest
    distance from the centre to a vertex. Penetrated iff the tip's projection onto the disc's plane lies within the
    radius and the tip is past the plane in the field's direction, by at most ``depth`` (default: the radius).

    The authors' test has no depth limit: a half-cylinder behind the disc. In the Threading scene the fixtures sit
    side by side along the field direction, so a tip that has just threaded fixture 1 is "past" fixture 2's disc as
    well (0.3 m behind it) whenever the two are at similar heights, and the planner would be triggered at every
    iteration of the next stage.
    """
    p = as_point(tip, "tip")
    loop = np.asarray(skeleton_loop, dtype=np.float64)
    centre = loop.mean(axis=0)
    normal = biot_savart_field(loop, centre[None])[0]
    normal /= np.linalg.norm(normal)
    radius = float(np.linalg.norm(loop - centre, axis=1).max())
    offset = p - centre
    along = float(offset @ normal)
    in_plane = offset - along * normal
    limit = radius if depth is None else float(depth)
    return bool(np.linalg.norm(in_plane) < radius and 0.0 < along <= limit)


__all__ = [
    "Cost",
    "CostTerm",
    "GraspGoal",
    "PointReachingWeights",
    "disc_penetrated",
    "field_angle",
    "point_reaching_cost",
    "threading_cost",
]
