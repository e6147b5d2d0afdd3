r"""The Biot–Savart field of an obstacle loop and its line integral along paths (the paper's Eq. (1)).

An obstacle loop :math:`S` carrying a unit current creates the field

.. math::  B(r) = \frac{1}{4\pi}\sum_j \Phi(s_j, s_{j'}, r),

where each straight segment :math:`s_j \to s_{j'}` contributes the finite-wire field. We evaluate it in the form

.. math::  \Phi(s_j, s_{j'}, r) = \frac{(|a| + |b|)\,(a \times b)}{|a|\,|b|\,(|a||b| + a\cdot b)},
           \quad a = s_j - r,\ b = s_{j'} - r,

which equals the paper's expression (its ``p' = s^{j'}`` is a typo for ``s^{j'} - r``) but has no separate
division by the distance to the segment's line. The field is defined as zero on the segment itself.
The sign is the one for which :math:`\oint_\tau B\cdot\mathrm{d}r = \mathrm{Lk}(\tau, S)` (Ampère's law).

:func:`h_integral` is the line integral :math:`\int_\tau B\cdot\mathrm{d}r` along a path that may be open (the
paper's Discussion: incomplete loops take real values and have gradients). We do not integrate numerically: the
integral over each straight path segment is exactly the segment-pair Gauss term of
:mod:`ropeplan.topology.linking`, so the result is exact for polygonal paths. Since :math:`B` is curl-free away
from the obstacle loop, it is locally the gradient of the solid-angle potential, which gives the exact gradient
used by :func:`h_integral_grad`: :math:`B` at the last point, :math:`-B` at the first, zero in between.

:func:`h_integral_quadrature` is the paper's numerical method (resample to 1000 points uniform in vertex index,
left Riemann sum), kept as the reference the tests and the benchmark compare against.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.topology.linking import CurvesTouch, LoopPack, open_path, path_sums
from ropeplan.validation import as_int, as_loop, as_points

_FOUR_PI = 4.0 * np.pi


# Coordinates whose largest magnitude lies outside [2**-_SAFE_BITS, 2**_SAFE_BITS] are rescaled first: the
# denominator is a fourth power of lengths, which overflows beyond about 1e77 and underflows below 1e-77.
_SAFE_BITS = 64


def _field(loop: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Field of a validated closed loop ``(M, 3)`` at validated ``points`` ``(P, 3)``; returns ``(P, 3)``."""
    magnitude = max(float(np.abs(loop).max()), float(np.abs(points).max()) if len(points) else 0.0)
    exponent = -math.frexp(magnitude)[1]
    if abs(exponent) > _SAFE_BITS:
        # B has units of 1 / length, and a power of two scales exactly: B(x) = B(x 2^e) 2^e.
        return np.ldexp(_field(np.ldexp(loop, exponent), np.ldexp(points, exponent)), exponent)
    a = loop[None, :, :] - points[:, None, :]  # (P, M, 3)
    b = np.roll(a, -1, axis=1)
    la = np.sqrt(np.einsum("ijk,ijk->ij", a, a))
    lb = np.sqrt(np.einsum("ijk,ijk->ij", b, b))
    den = la * lb * (la * lb + np.einsum("ijk,ijk->ij", a, b))
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(den > 0.0, (la + lb) / den, 0.0)
    # Convention: the integral of this field around a closed path equals linking_number(path, loop).
    return np.einsum("ij,ijk->ik", scale, np.cross(a, b)) / _FOUR_PI


def biot_savart_field(skeleton: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    r"""The field :math:`B(r) = \sum_j \Phi(s_j, s_{j'}, r) / 4\pi` of a closed obstacle loop (paper Eq. (1)).

    Args:
        skeleton: (M, 3) float, the obstacle loop's vertices; closure implied, a repeated first point accepted.
        points: (P, 3) float, where to evaluate the field.

    Returns:
        (P, 3) float, in units of 1/length (unit current, :math:`\mu = 1`). Zero for points on the loop itself.
    """
    loop = as_loop(skeleton, "skeleton")
    pts = as_points(points, "points")
    return _field(loop, pts)


def h_integral(path: ArrayLike, skeleton: ArrayLike) -> float:
    r"""Exact signed line integral :math:`\int_\tau B_S\cdot\mathrm{d}r` of an obstacle loop's field along a path.

    Args:
        path: (P, 3) float, a polyline with at least 2 points; it may be open. Pass the first point again at the
            end to integrate around a closed loop, which gives the signed linking number.
        skeleton: (M, 3) float, the obstacle loop (closure implied).

    Returns:
        The real-valued integral. For a closed path it is the signed linking number (an integer up to
        floating-point error).

    Raises:
        CurvesTouch: (a ValueError) when the path passes through the obstacle loop, or within
            :data:`~ropeplan.topology.linking.TOUCH_TOLERANCE` times the largest coordinate of it: the field is
            singular there and the integral jumps.
    """
    pts = open_path(path)
    loop = as_loop(skeleton, "skeleton")
    try:
        return float(path_sums([pts], LoopPack.from_loops([loop]))[0, 0])
    except CurvesTouch as exc:
        raise exc.named("path", "skeleton") from None


def h_integral_grad(path: ArrayLike, skeleton: ArrayLike) -> NDArray[np.float64]:
    """Gradient of :func:`h_integral` with respect to the path's points.

    The integrand is curl-free off the obstacle loop, so moving an interior point does not change the integral
    (as long as the path does not sweep through the obstacle loop); moving an end point ``r`` by ``dr`` changes it
    by ``B(r) . dr``.

    Args:
        path: (P, 3) float, the polyline (at least 2 points).
        skeleton: (M, 3) float, the obstacle loop.

    Returns:
        (P, 3) float: ``B(path[-1])`` in the last row, ``-B(path[0])`` in the first, zeros between.
    """
    pts = open_path(path)
    loop = as_loop(skeleton, "skeleton")
    grad = np.zeros_like(pts)
    ends = _field(loop, pts[[0, -1]])
    grad[0] -= ends[0]
    grad[-1] += ends[1]
    return grad


def h_integral_quadrature(path: ArrayLike, skeleton: ArrayLike, *, n: int = 1000) -> float:
    """The paper's numerical h-integral: resample to ``n`` points uniformly in vertex index, left Riemann sum.

    This is the method of the authors' ``h-signature`` package (without its epsilon terms), kept as a reference.
    It is accurate for well-separated curves and wrong when the path passes close to the obstacle loop relative
    to the resampled spacing.

    Args:
        path: (P, 3) float polyline (closed loops repeat their first point).
        skeleton: (M, 3) float obstacle loop.
        n: number of resampled points, at least 2.
    """
    pts = open_path(path)
    loop = as_loop(skeleton, "skeleton")
    count = as_int(n, "n")
    if count < 2:
        raise ValueError(f"n: expected at least 2 resampled points, got {n}")
    t = np.linspace(0.0, 1.0, len(pts))
    t_new = np.linspace(0.0, 1.0, count)
    dense = np.stack([np.interp(t_new, t, pts[:, i]) for i in range(3)], axis=1)
    field = _field(loop, dense[:-1])
    return float(np.einsum("ij,ij->", field, np.diff(dense, axis=0)))
