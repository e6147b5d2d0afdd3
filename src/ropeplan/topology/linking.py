r"""Exact Gauss linking numbers of polygons.

For two closed curves :math:`\gamma_1, \gamma_2` the Gauss linking integral is

.. math::  \mathrm{Lk}(\gamma_1, \gamma_2) = \frac{1}{4\pi} \oint_{\gamma_1}\oint_{\gamma_2}
           \frac{(r_1 - r_2)\cdot(\mathrm{d}r_1 \times \mathrm{d}r_2)}{\lVert r_1 - r_2\rVert^3}.

For polygons the double integral splits into one term per pair of straight segments, and each term has a closed
form (Levitt 1986; Klenin & Langowski 2000; Arai 2013): it is the signed solid angle :math:`\Omega_{ij}`
subtended at the origin by the parallelogram of difference vectors
:math:`a = p_i - q_j,\ b = p_i - q_{j+1},\ c = p_{i+1} - q_{j+1},\ d = p_{i+1} - q_j`, divided by :math:`4\pi`.
We split the parallelogram along the diagonal ``a-c`` and evaluate each triangle with the Van Oosterom &
Strackee (1983) formula

.. math::  \tan\frac{\Omega_{abc}}{2} = \frac{a\cdot(b\times c)}
           {|a||b||c| + (a\cdot b)|c| + (a\cdot c)|b| + (b\cdot c)|a|},

using ``atan2`` so that solid angles beyond a hemisphere are right. Both triangles share the numerator
:math:`a\cdot(u\times v)` with :math:`u = p_{i+1} - p_i`, :math:`v = q_{j+1} - q_j`, and since the parallelogram is
planar and convex its solid angle stays below :math:`2\pi`, so the two half-angles are added with a single ``atan2``
of the product :math:`(D_1 + iN)(D_2 + iN)`. The sum over all segment pairs of two closed polygons is an integer up
to floating-point error, whatever the sampling and however close the curves pass (as long as they do not intersect,
where the linking number is undefined). Zero-length segments contribute exactly zero.

The same per-pair terms summed over the segments of an *open* path give the exact line integral of the obstacle
loop's Biot–Savart field along that path (see :mod:`ropeplan.topology.field`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.validation import as_loop, as_points

_FOUR_PI = 4.0 * np.pi
# Pairs per kernel call in the batched form: bounds the (rows, cols, 3) temporaries to a few tens of MB.
_MAX_PAIRS_PER_CHUNK = 400_000


@dataclass(frozen=True)
class LoopPack:
    """Closed loops packed into one vertex array, the column side of the pair kernel.

    Attributes:
        vertices: (V, 3) float, the loops' vertices one loop after another, closure implied.
        nxt: (V,) int, for each vertex the index of the next vertex of the same loop (wrapping).
        starts: (L,) int, the index of each loop's first vertex.
        owner: (V,) int, the loop each vertex (and the segment starting there) belongs to.
        segment: (V, 3) float, ``vertices[nxt] - vertices``.
        origin: (3,) float, the centroid of the vertices; the kernel works in coordinates relative to it so that
            the triple-product numerator does not lose digits to cancellation.
        centered: (V, 3) float, ``vertices - origin``.
        moment: (V, 3) float, ``centered x segment``.
        ends0: (3, V) float, ``centered`` by coordinate (the compiled kernel's layout).
        ends1: (3, V) float, ``centered[nxt]`` by coordinate.
    """

    vertices: NDArray[np.float64]
    nxt: NDArray[np.intp]
    starts: NDArray[np.intp]
    owner: NDArray[np.intp]
    segment: NDArray[np.float64]
    origin: NDArray[np.float64]
    centered: NDArray[np.float64]
    moment: NDArray[np.float64]
    ends0: NDArray[np.float64]
    ends1: NDArray[np.float64]

    @classmethod
    def from_loops(cls, loops: Sequence[NDArray[np.float64]]) -> LoopPack:
        """Pack already validated loops ``(N_k, 3)`` (closure implied)."""
        sizes = np.array([len(loop) for loop in loops], dtype=np.intp)
        starts = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.intp)
        vertices = np.concatenate(loops, axis=0)
        nxt = np.arange(len(vertices), dtype=np.intp) + 1
        ends = starts + sizes - 1
        nxt[ends] = starts
        segment = vertices[nxt] - vertices
        origin = vertices.mean(axis=0)
        centered = vertices - origin
        return cls(
            vertices=vertices,
            nxt=nxt,
            starts=starts,
            owner=np.repeat(np.arange(len(loops), dtype=np.intp), sizes),
            segment=segment,
            origin=origin,
            centered=centered,
            moment=_cross(centered, segment),
            ends0=np.ascontiguousarray(centered.T),
            ends1=np.ascontiguousarray(centered[nxt].T),
        )

    @property
    def n_loops(self) -> int:
        return len(self.starts)


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row-wise cross product of (K, 3) arrays (np.cross costs ~10x more at these sizes)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _pair_terms(path: NDArray[np.float64], cols: LoopPack) -> NDArray[np.float64]:
    """Exact Gauss-integral term of every (path segment, column segment) pair.

    Args:
        path: (P, 3) float, a polyline whose segments are ``path[i] -> path[i + 1]``.
        cols: the packed closed loops on the other side.

    Returns:
        (P - 1, V) float: term ``[i, j]`` for path segment ``i`` and column segment ``j -> nxt[j]``.
    """
    p = path - cols.origin
    w = cols.centered
    u = p[1:] - p[:-1]
    # a . (u x v) = (p_i x u_i) . v_j + u_i . (q_j x v_j), as two small matrix products.
    num = _cross(p[:-1], u) @ cols.segment.T + u @ cols.moment.T

    # Difference vectors p_i - q_j by component, (P, V) each: all later work is on 2-D arrays.
    nxt = cols.nxt
    dx = p[:, 0:1] - w[:, 0]
    dy = p[:, 1:2] - w[:, 1]
    dz = p[:, 2:3] - w[:, 2]
    ex, ey, ez = dx[:, nxt], dy[:, nxt], dz[:, nxt]  # p_i - q_{j+1}
    dist = np.sqrt(dx * dx + dy * dy + dz * dz)
    dist_n = dist[:, nxt]
    dot_de = dx * ex + dy * ey + dz * ez
    ad = dx[:-1] * dx[1:] + dy[:-1] * dy[1:] + dz[:-1] * dz[1:]
    ac = dx[:-1] * ex[1:] + dy[:-1] * ey[1:] + dz[:-1] * ez[1:]

    # Corners of each pair's parallelogram: a = D[:-1], b = E[:-1], c = E[1:], d = D[1:].
    la, lb, lc, ld = dist[:-1], dist_n[:-1], dist_n[1:], dist[1:]
    la_lc = la * lc
    den_abc = la_lc * lb + dot_de[:-1] * lc + ac * lb + ad[:, nxt] * la
    den_acd = la_lc * ld + ac * ld + ad * lc + dot_de[1:] * la
    # atan2(num, den_abc) + atan2(num, den_acd) as one atan2 of the complex product: the parallelogram is planar
    # and convex, so its solid angle is below 2 pi and the half-angle sum stays in (-pi, pi).
    re = den_abc * den_acd
    re -= num * num
    den_abc += den_acd
    den_abc *= num
    omega_half = np.arctan2(den_abc, re)
    # omega_half is Omega / 2, so a term is Omega / (4 pi) (sign checked against the Gauss integral in tests).
    omega_half *= 2.0 / _FOUR_PI
    return omega_half


def closed_path(loop: NDArray[np.float64]) -> NDArray[np.float64]:
    """The loop as a polyline that repeats its first point at the end."""
    return np.concatenate((loop, loop[:1]), axis=0)


KERNELS = ("numpy", "numba")


@cache
def _numba_kernel() -> Callable[..., NDArray[np.float64]] | None:
    try:
        from ropeplan.topology._kernel_numba import path_sums_numba
    except ImportError:
        return None
    return path_sums_numba


def _default_kernel() -> str:
    wanted = os.environ.get("ROPEPLAN_KERNEL", "auto")
    if wanted not in (*KERNELS, "auto"):
        raise ValueError(f"ROPEPLAN_KERNEL: expected one of {[*KERNELS, 'auto']}, got {wanted!r}")
    if wanted == "auto":
        return "numba" if _numba_kernel() is not None else "numpy"
    return wanted


_kernel: str | None = None


def current_kernel() -> str:
    """The kernel in use: ``"numba"`` when the ``fast`` extra is installed, else ``"numpy"``.

    The environment variable ``ROPEPLAN_KERNEL`` (``auto``, ``numpy`` or ``numba``) overrides the choice.
    """
    global _kernel
    if _kernel is None:
        _kernel = _default_kernel()
    return _kernel


@contextmanager
def use_kernel(name: str) -> Iterator[None]:
    """Run a block with the given linking kernel (``"numpy"`` or ``"numba"``); for tests and benchmarks."""
    global _kernel
    if name not in KERNELS:
        raise ValueError(f"kernel: expected one of {list(KERNELS)}, got {name!r}")
    if name == "numba" and _numba_kernel() is None:
        raise ValueError("kernel: 'numba' needs the optional dependency: pip install 'ropeplan[fast]'")
    previous = current_kernel()
    _kernel = name
    try:
        yield
    finally:
        _kernel = previous


def path_sums(paths: Sequence[NDArray[np.float64]], cols: LoopPack) -> NDArray[np.float64]:
    """Sum the pair terms of each path's segments against each packed loop.

    Args:
        paths: polylines ``(P_k, 3)`` with at least 2 points each (closed loops must repeat their first point).
        cols: packed closed loops.

    Returns:
        (len(paths), cols.n_loops) float: for closed paths the signed linking numbers, for open ones the line
        integral of each loop's field.
    """
    if not paths:
        return np.zeros((0, cols.n_loops))
    if current_kernel() == "numba":
        kernel = _numba_kernel()
        assert kernel is not None
        sizes = np.fromiter((len(p) for p in paths), dtype=np.intp, count=len(paths))
        starts = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.intp)
        return kernel(
            np.concatenate(paths, axis=0),
            starts,
            starts + sizes - 1,
            cols.ends0,
            cols.ends1,
            cols.origin,
            cols.owner,
            cols.n_loops,
        )
    return _path_sums_numpy(paths, cols)


def _path_sums_numpy(paths: Sequence[NDArray[np.float64]], cols: LoopPack) -> NDArray[np.float64]:
    out = np.empty((len(paths), cols.n_loops))
    n_cols = len(cols.vertices)
    first = 0
    while first < len(paths):
        # Take paths until the chunk's (rows, cols) temporaries would exceed the budget.
        last, rows = first, 0
        while last < len(paths) and (last == first or (rows + len(paths[last])) * n_cols <= _MAX_PAIRS_PER_CHUNK):
            rows += len(paths[last])
            last += 1
        chunk = paths[first:last]
        sizes = np.fromiter((len(c) for c in chunk), dtype=np.intp, count=len(chunk))
        starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
        terms = _pair_terms(np.concatenate(chunk, axis=0), cols)
        # One zero row at the end lets reduceat close the last path's range.
        terms = np.concatenate((terms, np.zeros((1, n_cols))), axis=0)
        bounds = np.empty(2 * len(chunk), dtype=np.intp)
        bounds[0::2] = starts
        bounds[1::2] = starts + sizes - 1
        per_path = np.add.reduceat(terms, bounds, axis=0)[0::2]
        out[first:last] = np.add.reduceat(per_path, cols.starts, axis=1)
        first = last
    return out


def linking_number(a: ArrayLike, b: ArrayLike) -> float:
    """Exact Gauss linking number of two closed polygons.

    Args:
        a: (N, 3) float, vertices of the first loop. The closing segment from the last point back to the first is
            implied; a repeated first point at the end is accepted.
        b: (M, 3) float, vertices of the second loop, same conventions.

    Returns:
        The signed linking number, an integer up to floating-point error (about 1e-12). It flips sign when either
        loop is reversed and is symmetric in ``a`` and ``b``. It is undefined when the loops intersect.

    Raises:
        ValueError: on a bad shape, NaN/inf, or a loop with fewer than 3 distinct points.
    """
    loop_a = as_loop(a, "a")
    loop_b = as_loop(b, "b")
    return float(path_sums([closed_path(loop_a)], LoopPack.from_loops([loop_b]))[0, 0])


def linking_numbers(loops: Sequence[ArrayLike], others: Sequence[ArrayLike]) -> NDArray[np.float64]:
    """Batched exact linking numbers: entry ``[k, s]`` is ``linking_number(loops[k], others[s])``.

    Args:
        loops: sequence of L closed polygons ``(N_k, 3)``, which may differ in length.
        others: sequence of S closed polygons ``(M_s, 3)``.

    Returns:
        (L, S) float array of signed linking numbers.
    """
    checked = [closed_path(as_loop(loop, f"loops[{k}]")) for k, loop in enumerate(loops)]
    pack = LoopPack.from_loops([as_loop(o, f"others[{s}]") for s, o in enumerate(others)])
    if not checked:
        return np.zeros((0, pack.n_loops))
    return path_sums(checked, pack)


def open_path(path: ArrayLike, name: str = "path") -> NDArray[np.float64]:
    """Validate an open polyline ``(P, 3)`` with at least 2 points."""
    return as_points(path, name, min_points=2)
