"""The graph of grasp loops and the G_L-signature of a state (paper Sec. III-B).

Vertices are the robot base, the grasping grippers and the attach points. The base connects to every other vertex
(to grippers through the robot, to attach points through the environment); grippers and attach points connect when
they are adjacent along the DOO, that is, when no other gripper or attach point lies strictly between their locs.
Attach points do not connect to each other: the planner cannot change them, and no such edge can close a 3-cycle
through a gripper. Every 3-cycle that contains a gripper becomes a closed grasp loop, and the signature is the
multiset of the loops' h-signatures. A loop through two grippers that links nothing means the second gripper adds
no topological information, so one of them (the later name in sorted order) is removed and the construction
restarts.

The paths along the edges:

- base -> gripper: the gripper's arm path (robot skeleton, base to tool), then the grasped rope point;
- gripper/attach -> gripper/attach: the rope between their locs;
- base -> attach point: the fixed path ``[base, base lowered, attach lowered, attach]``, down to a horizontal
  plane ``attach_depth`` below the lowest of the base, the attach points and the skeleton, across, and up. It
  depends only on things fixed in the world, so it is the same for every state of a scene, as the paper requires,
  and it passes under the obstacle loops instead of through them.

Rope points are assumed evenly spaced in material coordinate: point ``i`` of ``R`` is at ``loc = i / (R - 1)``,
as for a chain of equal capsules; the point at any loc is interpolated linearly between neighbours.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.topology.h_signature import h_from_linking, signed_linking
from ropeplan.topology.signature import GLSignature
from ropeplan.topology.skeleton import Skeleton, as_skeleton
from ropeplan.validation import as_loc, as_point, as_points, as_positive, as_sequence

BASE = "base"
ATTACH_PREFIX = "attach"


@dataclass(frozen=True)
class GraspVertex:
    """A vertex of the grasp-loop graph: a gripper or an attach point at ``loc`` along the DOO."""

    name: str
    kind: str  # "gripper" or "attach"
    loc: float


def rope_point(rope: NDArray[np.float64], loc: float) -> NDArray[np.float64]:
    """The point at ``loc`` in [0, 1] of a rope given as ``(..., R, 3)`` points evenly spaced in material coordinate
    (leading dimensions, e.g. samples and time, are kept)."""
    n = rope.shape[-2] - 1
    s = loc * n
    i = min(int(np.floor(s)), n - 1)
    frac = s - i
    return (1.0 - frac) * rope[..., i, :] + frac * rope[..., i + 1, :]


def rope_between(rope: NDArray[np.float64], loc_a: float, loc_b: float) -> NDArray[np.float64]:
    """The rope polyline from ``loc_a`` to ``loc_b`` (either order): both end points and the points between."""
    lo, hi = min(loc_a, loc_b), max(loc_a, loc_b)
    n = len(rope) - 1
    inner = np.arange(int(np.floor(lo * n)) + 1, int(np.ceil(hi * n)))
    inner = inner[(inner / n > lo) & (inner / n < hi)]
    path = np.vstack([rope_point(rope, lo), rope[inner], rope_point(rope, hi)])
    return path if loc_a <= loc_b else path[::-1]


def grasp_loop_graph(vertices: Sequence[GraspVertex]) -> nx.Graph:
    """The paper's graph: the base joined to all vertices, DOO neighbours joined (no attach-attach edges).

    Node attributes: ``kind`` (``"base"``, ``"gripper"`` or ``"attach"``) and ``loc`` (``None`` for the base).
    """
    graph = nx.Graph()
    graph.add_node(BASE, kind="base", loc=None)
    for v in vertices:
        graph.add_node(v.name, kind=v.kind, loc=v.loc)
        graph.add_edge(BASE, v.name)
    for i, vi in enumerate(vertices):
        for vj in vertices[i + 1 :]:
            if vi.kind == "attach" and vj.kind == "attach":
                continue
            lo, hi = min(vi.loc, vj.loc), max(vi.loc, vj.loc)
            if not any(lo < vk.loc < hi for vk in vertices if vk is not vi and vk is not vj):
                graph.add_edge(vi.name, vj.name)
    return graph


def grasp_cycles(graph: nx.Graph) -> list[tuple[str, str, str]]:
    """The 3-cycles through the base that contain a gripper, as ``(base, x, y)`` with ``(loc_x, x) <= (loc_y, y)``.

    A 3-cycle through the base is the base plus an edge between two of its neighbours, so we list those edges
    instead of running ``nx.simple_cycles(graph, length_bound=3)`` (the same cycles, about 20x cheaper here; the
    tests check the equivalence). Sorted by locs, then names, so the loop order is deterministic.
    """
    nodes = graph.nodes
    cycles = []
    for x, y in graph.subgraph(graph.adj[BASE]).edges:
        if "gripper" not in (nodes[x]["kind"], nodes[y]["kind"]):
            continue
        if (nodes[x]["loc"], x) > (nodes[y]["loc"], y):
            x, y = y, x
        cycles.append((BASE, x, y))
    return sorted(cycles, key=lambda c: (nodes[c[1]]["loc"], nodes[c[2]]["loc"], c))


@dataclass(frozen=True)
class _State:
    rope: NDArray[np.float64]
    base: NDArray[np.float64]
    arm_paths: dict[str, NDArray[np.float64]]
    attach_paths: dict[str, NDArray[np.float64]]


def _loop(state: _State, graph: nx.Graph, cycle: tuple[str, str, str]) -> NDArray[np.float64]:
    """Concatenate the edge paths of ``(base, x, y)``: base -> x, along the rope to y, y -> base."""
    _, x, y = cycle

    def to_vertex(name: str) -> NDArray[np.float64]:
        if graph.nodes[name]["kind"] == "gripper":
            return state.arm_paths[name]
        return state.attach_paths[name]

    rope = rope_between(state.rope, graph.nodes[x]["loc"], graph.nodes[y]["loc"])
    return np.vstack([to_vertex(x), rope, to_vertex(y)[::-1]])


def grasp_loop_signature(
    *,
    rope: ArrayLike,
    grasps: Mapping[str, float],
    arm_paths: Mapping[str, ArrayLike],
    skeletons: Mapping[str, ArrayLike] | Skeleton,
    attachments: Sequence[float] = (),
    base: ArrayLike | None = None,
    attach_depth: float = 1.0,
    collapse: bool = True,
) -> GLSignature:
    """The :math:`\\mathcal{G}_L`-signature of a state (paper Sec. III-B).

    Args:
        rope: (R, 3) float, R >= 2, points along the DOO from loc 0 to loc 1, evenly spaced in material coordinate.
        grasps: gripper name -> loc in [0, 1], for each gripper that grasps the DOO now.
        arm_paths: gripper name -> (K, 3) float, the robot skeleton from the base to that gripper's tool. Every
            grasping gripper needs one; others are ignored.
        skeletons: the environment's obstacle loops, name -> (M, 3) loop, or a :class:`Skeleton`.
        attachments: locs in [0, 1] of the DOO points fixed to the environment; they become vertices
            ``attach0``, ``attach1``, ... in the given order.
        base: (3,) float, the robot base. Defaults to the first point of the arm path of the first grasping
            gripper in sorted order. Arm paths that do not start at the base are joined to it.
        attach_depth: how far below the lowest fixed point the base-to-attach path runs, > 0 (metres).
        collapse: apply the paper's rule that drops a gripper from a two-gripper loop linking nothing.

    Returns:
        The signature; with no grasp at all, the empty signature.

    Raises:
        ValueError: on NaN/inf, a bad shape or type, a loc outside [0, 1], a grasping gripper without an arm path, a
            gripper name that collides with ``"base"`` or an attach-point name, or (as
            :class:`~ropeplan.topology.linking.CurvesTouch`) a grasp loop that touches an obstacle loop, where the
            signature is undefined.
    """
    rope_pts = as_points(rope, "rope", min_points=2)
    skeleton = as_skeleton(skeletons)
    if not isinstance(grasps, Mapping):
        raise ValueError(f"grasps: expected a mapping gripper name -> loc, got {type(grasps).__name__}")
    if not isinstance(arm_paths, Mapping):
        raise ValueError(f"arm_paths: expected a mapping gripper name -> (K, 3) path, got {type(arm_paths).__name__}")
    vertices = _vertices(grasps, arm_paths, as_sequence(attachments, "attachments", "a sequence of locs in [0, 1]"))
    depth = as_positive(attach_depth, "attach_depth")
    grippers = [v for v in vertices if v.kind == "gripper"]
    arms = {v.name: as_points(arm_paths[v.name], f"arm_paths[{v.name!r}]") for v in grippers}
    if base is not None:
        base_pt = as_point(base, "base")
    elif grippers:
        base_pt = arms[grippers[0].name][0]
    else:
        return GLSignature(skeleton_names=skeleton.names)

    arm_to_grasp = {}
    for v in grippers:
        path = arms[v.name]
        if not np.array_equal(path[0], base_pt):
            path = np.vstack([base_pt, path])
        arm_to_grasp[v.name] = path
    attach_pts = {v.name: rope_point(rope_pts, v.loc) for v in vertices if v.kind == "attach"}
    fixed_z = [base_pt[2], *(p[2] for p in attach_pts.values())]
    if len(skeleton):
        fixed_z.append(float(skeleton.pack.vertices[:, 2].min()))
    low = min(fixed_z) - depth
    attach_paths = {
        name: np.array([base_pt, [base_pt[0], base_pt[1], low], [p[0], p[1], low], p]) for name, p in attach_pts.items()
    }
    state = _State(rope=rope_pts, base=base_pt, arm_paths=arm_to_grasp, attach_paths=attach_paths)
    return _signature(state, vertices, skeleton, collapse=collapse)


def _vertices(
    grasps: Mapping[str, float], arm_paths: Mapping[str, ArrayLike], attachments: Sequence[float]
) -> list[GraspVertex]:
    """The graph's gripper vertices (in sorted name order) and attach vertices (``attach0``, ... in the given
    order), each checked."""
    attach_names = [f"{ATTACH_PREFIX}{i}" for i in range(len(attachments))]
    vertices: list[GraspVertex] = []
    for name in sorted(grasps):
        if not isinstance(name, str) or not name:
            raise ValueError(f"grasps: gripper names must be non-empty strings, got {name!r}")
        if name == BASE or name in attach_names:
            raise ValueError(f"grasps: gripper name {name!r} collides with a vertex name ({BASE!r} or attach points)")
        if name not in arm_paths:
            raise ValueError(
                f"arm_paths: grasping gripper {name!r} has no arm path; paths given for {sorted(arm_paths)}"
            )
        vertices.append(GraspVertex(name, "gripper", as_loc(grasps[name], f"grasps[{name!r}]")))
    attach_locs = [as_loc(loc, f"attachments[{i}]") for i, loc in enumerate(attachments)]
    for i, loc in enumerate(attach_locs):
        if loc in attach_locs[:i]:
            raise ValueError(
                f"attachments[{i}]: loc {loc} is already attachments[{attach_locs.index(loc)}]; an attachment point "
                "is given once"
            )
    for name, loc in zip(attach_names, attach_locs, strict=True):
        vertices.append(GraspVertex(name, "attach", loc))
    return vertices


def _signature(state: _State, vertices: list[GraspVertex], skeleton: Skeleton, *, collapse: bool) -> GLSignature:
    while True:
        graph = grasp_loop_graph(vertices)
        cycles = grasp_cycles(graph)
        loops = [_loop(state, graph, c) for c in cycles]
        names = [f"grasp loop {'-'.join(c)}" for c in cycles]
        hs = h_from_linking(signed_linking(loops, skeleton, names=names))
        if collapse:
            dropped = _gripper_to_drop(graph, cycles, hs)
            if dropped is not None:
                vertices = [v for v in vertices if v.name != dropped]
                continue
        return GLSignature(
            [tuple(int(v) for v in h) for h in hs], loops=loops, cycles=cycles, skeleton_names=skeleton.names
        )


def _gripper_to_drop(graph: nx.Graph, cycles: list[tuple[str, str, str]], hs: NDArray[np.int64]) -> str | None:
    """The gripper to remove under the collapse rule, or None when no two-gripper loop is unlinked."""
    for cycle, h in zip(cycles, hs, strict=True):
        _, x, y = cycle
        if graph.nodes[x]["kind"] == "gripper" and graph.nodes[y]["kind"] == "gripper" and not h.any():
            return max(x, y)
    return None
