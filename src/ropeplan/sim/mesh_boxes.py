"""The interior of a closed triangle mesh as a few axis-aligned boxes, so that a non-convex mesh (a ring, a bracket
made as one mesh) can take part in :mod:`ropeplan.sim.obstacle_loops` with its holes.

MuJoCo collides a mesh as its convex hull, so in simulation a ring mesh has no hole; a real workcell's ring does, and
a skeleton for a real robot's signatures (tracked rope points against a CAD model of the cell) needs its loop. The
interior is sampled on a grid of cubes of side ``pitch``: a cube is inside when the mesh's generalized winding number
at its centre is at least 1/2 in magnitude (Jacobson et al. 2013; exact for a closed mesh, whichever way its faces
are wound, and robust to small cracks). The inside cubes are merged greedily into boxes (runs along x, then rows
along y, then slabs along z), which cover them exactly and touch where the cubes do. The union of the boxes is the
union of the cubes, so its handles are the mesh's, at the grid's resolution: a hole or a bar thinner than about one
pitch may be missed or closed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.validation import as_points, as_positive

_CHUNK = 2_000_000  # point-triangle pairs per batch of the winding number (about 150 MB of float64 temporaries)


def winding_numbers(vertices: ArrayLike, faces: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """The generalized winding number of a triangle mesh at each of ``points`` (N, 3): the solid angle its triangles
    subtend, signed by their winding, over 4 pi. About +-1 inside a closed mesh (the sign follows the faces'
    orientation), 0 outside.

    Args:
        vertices: (V, 3) float. faces: (F, 3) int, indices into ``vertices``. points: (N, 3) float.

    Raises:
        ValueError: on a bad shape, a non-finite value or a face index out of range.
    """
    verts = as_points(vertices, "vertices", min_points=3)
    tri = np.asarray(faces)
    if tri.ndim != 2 or tri.shape[1] != 3 or len(tri) == 0 or not np.issubdtype(tri.dtype, np.integer):
        raise ValueError(f"faces: expected an (F, 3) array of vertex indices, F >= 1, got shape {tri.shape}")
    if tri.min() < 0 or tri.max() >= len(verts):
        raise ValueError(f"faces: vertex indices must lie in [0, {len(verts) - 1}], got {tri.min()}..{tri.max()}")
    pts = as_points(points, "points", min_points=1)
    corners = verts[tri]  # (F, 3, 3)
    out = np.empty(len(pts))
    step = max(1, _CHUNK // len(tri))
    for s in range(0, len(pts), step):
        rel = corners[None, :, :, :] - pts[s : s + step, None, None, :]  # (n, F, 3, 3)
        a, b, c = rel[:, :, 0], rel[:, :, 1], rel[:, :, 2]
        la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
        det = np.einsum("nfi,nfi->nf", a, np.cross(b, c))
        dot = lambda u, v: np.einsum("nfi,nfi->nf", u, v)  # noqa: E731
        denom = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb
        out[s : s + step] = (2.0 * np.arctan2(det, denom)).sum(axis=1) / (4.0 * np.pi)
    return out


def inside_cubes(vertices: ArrayLike, faces: ArrayLike, pitch: float) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """The grid cubes of side ``pitch`` whose centres lie inside the mesh: a boolean (nx, ny, nz) array and the
    grid's lower corner (3,). The grid is centred on the mesh's bounding box and covers it with the fewest cubes, so
    a box-shaped mesh whose sides are whole multiples of the pitch is covered exactly (no cube centre lies on one of
    its faces, where the winding number is 1/2)."""
    verts = as_points(vertices, "vertices", min_points=3)
    h = as_positive(pitch, "pitch")
    low, high = verts.min(axis=0), verts.max(axis=0)
    shape = np.maximum(1, np.ceil((high - low) / h - 1e-9).astype(int))
    lo = 0.5 * (low + high) - 0.5 * shape * h
    if int(np.prod(shape)) > 2_000_000:
        raise ValueError(
            f"pitch: {h} m gives a grid of {shape.tolist()} cubes over the mesh's bounding box; use a larger pitch"
        )
    axes = [lo[k] + (np.arange(shape[k]) + 0.5) * h for k in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = np.abs(winding_numbers(verts, faces, centres)) >= 0.5
    return inside.reshape(tuple(shape)), lo


def merged_boxes(filled: NDArray[np.bool_]) -> list[tuple[tuple[int, int, int], tuple[int, int, int]]]:
    """Disjoint boxes of grid cells, ``(start, stop)`` index triples (stop exclusive), that cover exactly the true
    cells of ``filled`` (3-D): from each uncovered true cell in index order, the longest run along x, then as many
    such rows along y, then as many such slabs along z as stay true and uncovered."""
    grid = np.asarray(filled, dtype=bool)
    if grid.ndim != 3:
        raise ValueError(f"filled: expected a 3-D boolean array, got {grid.ndim} dimensions")
    free = grid.copy()
    nx, ny, nz = grid.shape
    boxes = []
    for i, j, k in zip(*np.nonzero(grid), strict=True):
        if not free[i, j, k]:
            continue
        i2 = i + 1
        while i2 < nx and free[i2, j, k]:
            i2 += 1
        j2 = j + 1
        while j2 < ny and free[i:i2, j2, k].all():
            j2 += 1
        k2 = k + 1
        while k2 < nz and free[i:i2, j:j2, k2].all():
            k2 += 1
        free[i:i2, j:j2, k:k2] = False
        boxes.append(((int(i), int(j), int(k)), (int(i2), int(j2), int(k2))))
    return boxes


def mesh_boxes(
    vertices: ArrayLike, faces: ArrayLike, pitch: float
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """The interior of a closed triangle mesh as axis-aligned boxes ``(low corner, high corner)`` in the vertices'
    frame (see the module's docstring). Empty for a mesh with no cube centre inside (thinner than ``pitch``)."""
    filled, lo = inside_cubes(vertices, faces, pitch)
    h = float(pitch)
    return [(lo + np.asarray(a) * h, lo + np.asarray(b) * h) for a, b in merged_boxes(filled)]


__all__ = ["inside_cubes", "merged_boxes", "mesh_boxes", "winding_numbers"]
