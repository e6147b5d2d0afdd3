"""The segment-pair linking kernel compiled with numba (the optional ``ropeplan[fast]`` extra).

Same formulas as :func:`ropeplan.topology.linking._pair_half_angles` and
:func:`ropeplan.topology.linking._fan_half_angles`, written so that it needs no ``(P, V)`` temporaries and almost no
transcendental calls:

- the column loops are stored as separate coordinate arrays, so the inner loop over column segments has only
  contiguous loads and LLVM vectorises it (the distances from each path vertex to every column vertex are computed
  once and reused by the four pairs that share them);
- instead of one ``atan2`` per pair, the pairs' complex numbers :math:`z = D + iN` (whose arguments are the
  half solid angles, each in :math:`(-\\pi, \\pi)`) are multiplied into one running product per (path, loop), and
  the number of times the product's argument wraps across the negative real axis is counted from signs alone. The
  sum of the arguments is then ``atan2`` of the product plus :math:`2\\pi` times the wrap count: one ``atan2`` per
  (path, loop) instead of one per pair, about 3x faster here. The product is rescaled at every step, so it neither
  overflows nor underflows;
- a pair whose direct value is in doubt (segments close compared with their lengths, or a solid angle near
  :math:`\\pm 2\\pi`) takes its :math:`z` from the fan of triangles from the segments' closest point instead, as the
  numpy kernel does.

The tests compare it against the numpy kernel on random, near-miss, touching and degenerate inputs.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True)
def _clip01(x: float) -> float:  # pragma: no cover - compiled
    return min(max(x, 0.0), 1.0)


@numba.njit(cache=True, nogil=True)
def _fan(
    p0x: float,
    p0y: float,
    p0z: float,
    p1x: float,
    p1y: float,
    p1z: float,
    q0x: float,
    q0y: float,
    q0z: float,
    q1x: float,
    q1y: float,
    q1z: float,
) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """``z`` of the pair ``p0 -> p1``, ``q0 -> q1`` from the fan of the closest point, and the closest approach."""
    ux, uy, uz = p1x - p0x, p1y - p0y, p1z - p0z
    vx, vy, vz = q1x - q0x, q1y - q0y, q1z - q0z
    ax, ay, az = p0x - q0x, p0y - q0y, p0z - q0z
    uu = ux * ux + uy * uy + uz * uz
    vv = vx * vx + vy * vy + vz * vz
    uv = ux * vx + uy * vy + uz * vz
    ua = ux * ax + uy * ay + uz * az
    va = vx * ax + vy * ay + vz * az
    # the closest point: the best of the clamped free minimum and the exact minimum along each edge of [0, 1]^2
    det = uu * vv - uv * uv
    best = math.inf
    gx = gy = gz = 0.0
    for k in range(5):
        if k == 0:
            s = _clip01((uv * va - ua * vv) / det) if det > 0.0 else 0.0
            t = _clip01((uv * s + va) / vv) if vv > 0.0 else 0.0
        elif k < 3:
            s = float(k - 1)
            t = _clip01((uv * s + va) / vv) if vv > 0.0 else 0.0
        else:
            t = float(k - 3)
            s = _clip01((uv * t - ua) / uu) if uu > 0.0 else 0.0
        ox = ax + s * ux - t * vx
        oy = ay + s * uy - t * vy
        oz = az + s * uz - t * vz
        length2 = ox * ox + oy * oy + oz * oz
        if length2 < best:
            best = length2
            gx, gy, gz = ox, oy, oz
    gap = math.sqrt(best)
    if gap > 0.0:
        gx, gy, gz = gx / gap, gy / gap, gz / gap
    # corners a, b, c, d and the exact edges between them: a -> b is -v, b -> c is u, c -> d is v, d -> a is -u
    xs = (ax, p0x - q1x, p1x - q1x, p1x - q0x)
    ys = (ay, p0y - q1y, p1y - q1y, p1y - q0y)
    zs = (az, p0z - q1z, p1z - q1z, p1z - q0z)
    wx = (-vx, ux, vx, -ux)
    wy = (-vy, uy, vy, -uy)
    wz = (-vz, uz, vz, -uz)
    zr, zi = 1.0, 0.0
    for k in range(4):
        n = (k + 1) % 4
        x0, y0, z0 = xs[k], ys[k], zs[k]
        x1, y1, z1 = xs[n], ys[n], zs[n]
        l0 = math.sqrt(x0 * x0 + y0 * y0 + z0 * z0)
        l1 = math.sqrt(x1 * x1 + y1 * y1 + z1 * z1)
        den = (
            l0 * l1
            + (gx * x0 + gy * y0 + gz * z0) * l1
            + (gx * x1 + gy * y1 + gz * z1) * l0
            + (x0 * x1 + y0 * y1 + z0 * z1)
        )
        num = gx * (y0 * wz[k] - z0 * wy[k]) + gy * (z0 * wx[k] - x0 * wz[k]) + gz * (x0 * wy[k] - y0 * wx[k])
        zr, zi = zr * den - zi * num, zr * num + zi * den
    return zr, zi, gap


@numba.njit(cache=True, nogil=True)
def _distances(
    px: float,
    py: float,
    pz: float,
    q0x: NDArray[np.float64],
    q0y: NDArray[np.float64],
    q0z: NDArray[np.float64],
    q1x: NDArray[np.float64],
    q1y: NDArray[np.float64],
    q1z: NDArray[np.float64],
    ld: NDArray[np.float64],
    lc: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled
    """The distances of the path point ``p`` to every column segment's ends: ``ld`` to ``q0``, ``lc`` to ``q1``."""
    for j in range(q0x.shape[0]):
        ex = px - q0x[j]
        ey = py - q0y[j]
        ez = pz - q0z[j]
        ld[j] = math.sqrt(ex * ex + ey * ey + ez * ez)
        fx = px - q1x[j]
        fy = py - q1y[j]
        fz = pz - q1z[j]
        lc[j] = math.sqrt(fx * fx + fy * fy + fz * fz)


@numba.njit(cache=True, nogil=True)
def _pair_terms(
    p0: tuple[float, float, float],
    u: tuple[float, float, float],
    q0x: NDArray[np.float64],
    q0y: NDArray[np.float64],
    q0z: NDArray[np.float64],
    q1x: NDArray[np.float64],
    q1y: NDArray[np.float64],
    q1z: NDArray[np.float64],
    v: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    dist: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    cond_floor: float,
    re: NDArray[np.float64],
    im: NDArray[np.float64],
    size: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled
    """The direct ``z = re + i im`` of the path segment ``p0 -> p0 + u`` against every column segment, and the size
    below which it is in doubt. ``dist`` holds the corner distances (to ``q0`` and ``q1`` from ``p0``, then from
    ``p1``: ``la``, ``lb``, ``ld``, ``lc``)."""
    p0x, p0y, p0z = p0
    ux, uy, uz = u
    vx, vy, vz = v
    la, lb, ld, lc = dist
    for j in range(q0x.shape[0]):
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
        num = ax * (uy * vz[j] - uz * vy[j]) + ay * (uz * vx[j] - ux * vz[j]) + az * (ux * vy[j] - uy * vx[j])
        a_ = la[j]
        b_ = lb[j]
        c_ = lc[j]
        d_ = ld[j]
        ac = ax * cx + ay * cy + az * cz
        den_abc = a_ * b_ * c_ + (ax * bx + ay * by + az * bz) * c_ + ac * b_ + (bx * cx + by * cy + bz * cz) * a_
        den_acd = a_ * c_ * d_ + ac * d_ + (ax * dx + ay * dy + az * dz) * c_ + (cx * dx + cy * dy + cz * dz) * a_
        # (den_abc + i num)(den_acd + i num): its argument is the pair's half solid angle.
        re[j] = den_abc * den_acd - num * num
        im[j] = num * (den_abc + den_acd)
        size[j] = cond_floor * (a_ * c_) * (a_ * c_) * b_ * d_


@numba.njit(cache=True, nogil=True)
def _accumulate(
    k: int,
    p0: tuple[float, float, float],
    p1: tuple[float, float, float],
    q0x: NDArray[np.float64],
    q0y: NDArray[np.float64],
    q0z: NDArray[np.float64],
    q1x: NDArray[np.float64],
    q1y: NDArray[np.float64],
    q1z: NDArray[np.float64],
    re: NDArray[np.float64],
    im: NDArray[np.float64],
    size: NDArray[np.float64],
    owner: NDArray[np.intp],
    acc: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]],
    nearest: NDArray[np.float64],
    touch: float,
    branch_floor: float,
) -> None:  # pragma: no cover - compiled
    """Multiply path ``k``'s segment ``p0 -> p1``'s pair terms into its loops' running products ``acc`` (real and
    imaginary parts, wrap counts), a doubtful pair's ``z`` from the fan; the closest approach below ``touch`` goes
    into ``nearest``."""
    acc_re, acc_im, wraps = acc
    p0x, p0y, p0z = p0
    px, py, pz = p1
    for j in range(q0x.shape[0]):
        x = re[j]
        y = im[j]
        if x * x + y * y <= size[j] * size[j] or (x < 0.0 and abs(y) < -branch_floor * x):
            x, y, gap = _fan(p0x, p0y, p0z, px, py, pz, q0x[j], q0y[j], q0z[j], q1x[j], q1y[j], q1z[j])
            if gap < touch and gap < nearest[0]:
                nearest[0] = gap
                nearest[1] = k
                nearest[2] = j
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


@numba.njit(cache=True, nogil=True)
def path_sums_numba(
    points: NDArray[np.float64],
    row_starts: NDArray[np.intp],
    row_ends: NDArray[np.intp],
    q0: NDArray[np.float64],
    q1: NDArray[np.float64],
    owner: NDArray[np.intp],
    n_loops: int,
    touch: float,
    cond_floor: float,
    branch_floor: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # pragma: no cover - compiled
    """For each path k, the sum of its segments' terms (``points[i] -> points[i+1]`` for ``i`` in
    ``[row_starts[k], row_ends[k])``) against every column segment ``q0[:, j] -> q1[:, j]``, per ``owner[j]``.

    ``points``, ``q0`` and ``q1`` are normalised coordinates (:func:`ropeplan.topology.linking.path_sums`);
    ``q0`` and ``q1`` are ``(3, V)``: each column segment's two ends. Returns the sums and
    ``[closest approach below touch (or inf), its path, its column segment]``.
    """
    n_paths = row_starts.shape[0]
    n = q0.shape[1]
    q0x, q0y, q0z = q0[0], q0[1], q0[2]
    q1x, q1y, q1z = q1[0], q1[1], q1[2]
    v = (q1x - q0x, q1y - q0y, q1z - q0z)
    out = np.zeros((n_paths, n_loops))
    nearest = np.array([math.inf, -1.0, -1.0])
    scale = 2.0 / (4.0 * math.pi)
    # Distances of the previous path point (la to q0, lb to q1) and of the current one (ld to q0, lc to q1).
    la = np.empty(n)
    lb = np.empty(n)
    lc = np.empty(n)
    ld = np.empty(n)
    re = np.empty(n)
    im = np.empty(n)
    size = np.empty(n)
    acc = (np.empty(n_loops), np.empty(n_loops), np.empty(n_loops, dtype=np.int64))
    for k in range(n_paths):
        acc[0][:] = 1.0
        acc[1][:] = 0.0
        acc[2][:] = 0
        for i in range(row_starts[k], row_ends[k] + 1):
            p1 = (points[i, 0], points[i, 1], points[i, 2])
            _distances(p1[0], p1[1], p1[2], q0x, q0y, q0z, q1x, q1y, q1z, ld, lc)
            if i > row_starts[k]:
                p0 = (points[i - 1, 0], points[i - 1, 1], points[i - 1, 2])
                u = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
                _pair_terms(p0, u, q0x, q0y, q0z, q1x, q1y, q1z, v, (la, lb, ld, lc), cond_floor, re, im, size)
                _accumulate(
                    k, p0, p1, q0x, q0y, q0z, q1x, q1y, q1z, re, im, size, owner, acc, nearest, touch, branch_floor
                )
            la, ld = ld, la
            lb, lc = lc, lb
        for loop in range(n_loops):
            out[k, loop] = (math.atan2(acc[1][loop], acc[0][loop]) + 2.0 * math.pi * acc[2][loop]) * scale
    return out, nearest
