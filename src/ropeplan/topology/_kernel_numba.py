"""The segment-pair linking kernel compiled with numba (the optional ``ropeplan[fast]`` extra).

Same formula as :func:`ropeplan.topology.linking._pair_terms`, written so that it needs no ``(P, V)`` temporaries
and almost no transcendental calls:

- the column loops are stored as separate coordinate arrays, so the inner loop over column segments has only
  contiguous loads and LLVM vectorises it (the distances from each path vertex to every column vertex are computed
  once and reused by the four pairs that share them);
- instead of one ``atan2`` per pair, the pairs' complex numbers :math:`z = D + iN` (whose arguments are the
  half solid angles, each in :math:`(-\\pi, \\pi)`) are multiplied into one running product per (path, loop), and
  the number of times the product's argument wraps across the negative real axis is counted from signs alone. The
  sum of the arguments is then ``atan2`` of the product plus :math:`2\\pi` times the wrap count: one ``atan2`` per
  (path, loop) instead of one per pair, about 3x faster here. The product is rescaled at every step, so it neither
  overflows nor underflows.

The tests compare it against the numpy kernel on random, near-miss and degenerate inputs.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True)
def path_sums_numba(
    points: NDArray[np.float64],
    row_starts: NDArray[np.intp],
    row_ends: NDArray[np.intp],
    q0: NDArray[np.float64],
    q1: NDArray[np.float64],
    origin: NDArray[np.float64],
    owner: NDArray[np.intp],
    n_loops: int,
) -> NDArray[np.float64]:  # pragma: no cover - compiled
    """For each path k, the sum of its segments' terms (``points[i] -> points[i+1]`` for ``i`` in
    ``[row_starts[k], row_ends[k])``) against every column segment ``q0[:, j] -> q1[:, j]``, per ``owner[j]``.

    ``q0`` and ``q1`` are ``(3, V)``: coordinates relative to ``origin`` of each column segment's two ends.
    """
    n_paths = row_starts.shape[0]
    n = q0.shape[1]
    q0x, q0y, q0z = q0[0], q0[1], q0[2]
    q1x, q1y, q1z = q1[0], q1[1], q1[2]
    vx = q1x - q0x
    vy = q1y - q0y
    vz = q1z - q0z
    out = np.zeros((n_paths, n_loops))
    scale = 2.0 / (4.0 * math.pi)
    # Distances of the previous path point (la to q0, lb to q1) and of the current one (ld to q0, lc to q1).
    la = np.empty(n)
    lb = np.empty(n)
    lc = np.empty(n)
    ld = np.empty(n)
    re = np.empty(n)
    im = np.empty(n)
    acc_re = np.empty(n_loops)
    acc_im = np.empty(n_loops)
    wraps = np.empty(n_loops, dtype=np.int64)
    for k in range(n_paths):
        acc_re[:] = 1.0
        acc_im[:] = 0.0
        wraps[:] = 0
        for i in range(row_starts[k], row_ends[k] + 1):
            px = points[i, 0] - origin[0]
            py = points[i, 1] - origin[1]
            pz = points[i, 2] - origin[2]
            for j in range(n):
                ex = px - q0x[j]
                ey = py - q0y[j]
                ez = pz - q0z[j]
                ld[j] = math.sqrt(ex * ex + ey * ey + ez * ez)
                fx = px - q1x[j]
                fy = py - q1y[j]
                fz = pz - q1z[j]
                lc[j] = math.sqrt(fx * fx + fy * fy + fz * fz)
            if i > row_starts[k]:
                p0x = points[i - 1, 0] - origin[0]
                p0y = points[i - 1, 1] - origin[1]
                p0z = points[i - 1, 2] - origin[2]
                ux = px - p0x
                uy = py - p0y
                uz = pz - p0z
                for j in range(n):
                    # Corners of the pair's parallelogram: a = p0 - q0, b = p0 - q1, c = p1 - q1, d = p1 - q0.
                    ax = p0x - q0x[j]
                    ay = p0y - q0y[j]
                    az = p0z - q0z[j]
                    bx = p0x - q1x[j]
                    by = p0y - q1y[j]
                    bz = p0z - q1z[j]
                    cx = bx + ux
                    cy = by + uy
                    cz = bz + uz
                    dx = ax + ux
                    dy = ay + uy
                    dz = az + uz
                    num = (
                        ax * (uy * vz[j] - uz * vy[j]) + ay * (uz * vx[j] - ux * vz[j]) + az * (ux * vy[j] - uy * vx[j])
                    )
                    a_ = la[j]
                    b_ = lb[j]
                    c_ = lc[j]
                    d_ = ld[j]
                    ac = ax * cx + ay * cy + az * cz
                    den_abc = (
                        a_ * b_ * c_ + (ax * bx + ay * by + az * bz) * c_ + ac * b_ + (bx * cx + by * cy + bz * cz) * a_
                    )
                    den_acd = (
                        a_ * c_ * d_ + ac * d_ + (ax * dx + ay * dy + az * dz) * c_ + (cx * dx + cy * dy + cz * dz) * a_
                    )
                    # (den_abc + i num)(den_acd + i num): its argument is the pair's half solid angle.
                    re[j] = den_abc * den_acd - num * num
                    im[j] = num * (den_abc + den_acd)
                for j in range(n):
                    x = re[j]
                    y = im[j]
                    if x == 0.0 and y == 0.0:
                        continue  # a degenerate pair contributes nothing (atan2(0, 0) = 0)
                    loop = owner[j]
                    pr = acc_re[loop]
                    pi = acc_im[loop]
                    nr = pr * x - pi * y
                    ni = pr * y + pi * x
                    # Crossing the negative real axis counter-clockwise (y >= 0) or clockwise (y < 0).
                    if y >= 0.0:
                        if pi >= 0.0 and ni < 0.0 and (pr < 0.0 or nr < 0.0):
                            wraps[loop] += 1
                    elif pi < 0.0 and ni >= 0.0 and (pr < 0.0 or nr < 0.0):
                        wraps[loop] -= 1
                    m = max(abs(nr), abs(ni))
                    acc_re[loop] = nr / m
                    acc_im[loop] = ni / m
            la, ld = ld, la
            lb, lc = lc, lb
        for loop in range(n_loops):
            out[k, loop] = (math.atan2(acc_im[loop], acc_re[loop]) + 2.0 * math.pi * wraps[loop]) * scale
    return out
