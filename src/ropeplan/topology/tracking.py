"""Signatures from what a rope tracker gives: noisy points, occluded stretches (gaps) and uneven spacing.

:func:`grasp_loop_signature` needs the rope as points evenly spaced in material coordinate (point ``i`` of ``R`` at
``loc = i / (R - 1)``). A tracker gives less: :func:`rope_from_tracked` turns its points into such a rope.

- **Gaps**: an occluded point is a row of NaN (or is simply absent when its neighbours' ``locs`` are given); the
  occluded stretch is replaced by the straight chord between the visible points on either side, and an occluded
  end by the last visible point.
- **Uneven spacing**: with ``locs`` each point's material coordinate is given (a tracker that follows fixed points
  of the rope); with ``locs="arclength"`` it is estimated from the arc length along the visible points; by default
  the points are taken as evenly spaced in material coordinate (a fixed set of tracked nodes).
- **Noise**: ``smoothing`` (a Gaussian kernel's standard deviation, in loc) averages neighbouring points before
  the rope is resampled.

What is guaranteed (and tested): the linking number of a closed curve with an obstacle loop does not change under a
deformation that never meets the obstacle loop. The straight-line deformation from the true grasp loop to the one
built from the tracked rope (the same arm paths, the rope point at each loc moved to its estimate) meets obstacle
loop :math:`S_i` only if some point moves at least the true loop's distance to :math:`S_i`. So the signature from
the tracked points equals the true one whenever the rope's error at every loc (noise left after smoothing, and the
chord's distance from the occluded stretch it replaces) is below :func:`clearance`, the distance from the true
grasp loops to the skeleton. Where it breaks: a rope that passes within the error of an obstacle loop, which is where
a rope is threaded through one (in a bracket, 1 cm noise flips signatures that pass within a few cm of its edges),
and an occluded stretch that itself passes through an obstacle loop (the chord may pass outside it).
``benchmarks/tracked_points.py`` measures the agreement on trial states.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.topology.skeleton import Skeleton, as_skeleton
from ropeplan.validation import as_loop

_MODES = ("even", "arclength")


def rope_from_tracked(
    points: ArrayLike,
    *,
    locs: ArrayLike | str = "even",
    n: int | None = None,
    smoothing: float = 0.0,
) -> NDArray[np.float64]:
    """A rope of ``n`` points evenly spaced in material coordinate, from a tracker's points.

    Args:
        points: (K, 3) float, the tracked points in order from loc 0 to loc 1; a row of NaN is an occluded point.
            At least 2 must be visible.
        locs: (K,) float in [0, 1], strictly increasing, each point's material coordinate; or ``"even"`` (the
            points are evenly spaced in material coordinate: ``loc_k = k / (K - 1)``); or ``"arclength"`` (estimated
            from the arc length along the visible points, chords across gaps, scaled to [0, 1]).
        n: how many points to return, >= 2 (default K).
        smoothing: the standard deviation in loc of a Gaussian kernel averaging the visible points (0: none); 0.01
            to 0.02 suits a 25-point rope with 1 cm of noise.

    Returns:
        (n, 3) float, point ``i`` at loc ``i / (n - 1)``.

    Raises:
        ValueError: for a bad shape, infinite values, fewer than 2 visible points, bad locs, a bad ``n`` or a
            negative ``smoothing``.
    """
    try:
        pts = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"points: expected a (K, 3) array of numbers, NaN rows for occluded points ({exc})") from None
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points: expected shape (K, 3), got {pts.shape}")
    if np.isinf(pts).any():
        raise ValueError("points: contains infinite values (mark an occluded point with a row of NaN)")
    partial = np.isnan(pts).any(axis=1) & ~np.isnan(pts).all(axis=1)
    if partial.any():
        raise ValueError(f"points: point {int(np.argmax(partial))} is partly NaN (an occluded point is a row of NaN)")
    visible = ~np.isnan(pts[:, 0])
    if visible.sum() < 2:
        raise ValueError(f"points: at least 2 visible points are needed, got {int(visible.sum())}")
    count = len(pts) if n is None else n
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 2:
        raise ValueError(f"n: expected an integer >= 2, got {n!r}")
    if isinstance(smoothing, bool) or not isinstance(smoothing, (int, float)) or not 0.0 <= smoothing < np.inf:
        raise ValueError(f"smoothing: expected a finite number >= 0 (a standard deviation in loc), got {smoothing!r}")
    vis_pts = pts[visible]
    vis_locs = _locs(locs, pts, visible)
    if smoothing > 0.0:
        weights = np.exp(-0.5 * ((vis_locs[:, None] - vis_locs[None, :]) / smoothing) ** 2)
        vis_pts = weights @ vis_pts / weights.sum(axis=1, keepdims=True)
    out = np.linspace(0.0, 1.0, int(count))
    return np.stack([np.interp(out, vis_locs, vis_pts[:, i]) for i in range(3)], axis=1)


def _locs(locs: ArrayLike | str, pts: NDArray[np.float64], visible: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The visible points' material coordinates."""
    if isinstance(locs, str):
        if locs not in _MODES:
            raise ValueError(f"locs: expected an array of locs or one of {list(_MODES)}, got {locs!r}")
        if locs == "even":
            return np.linspace(0.0, 1.0, len(pts))[visible]
        seg = np.linalg.norm(np.diff(pts[visible], axis=0), axis=1)
        s = np.concatenate(([0.0], np.cumsum(seg)))
        if s[-1] <= 0.0:
            raise ValueError("points: the visible points all coincide, so no arc length can be measured")
        return s / s[-1]
    try:
        arr = np.asarray(locs, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"locs: expected {len(pts)} numbers in [0, 1], got {type(locs).__name__}") from None
    if arr.shape != (len(pts),):
        raise ValueError(f"locs: expected shape ({len(pts)},), one loc per point, got {arr.shape}")
    if not np.all(np.isfinite(arr)) or arr.min() < 0.0 or arr.max() > 1.0:
        raise ValueError("locs: expected finite numbers in [0, 1]")
    if np.any(np.diff(arr) <= 0.0):
        k = int(np.argmax(np.diff(arr) <= 0.0))
        raise ValueError(f"locs: expected strictly increasing locs, but locs[{k + 1}] = {arr[k + 1]} <= {arr[k]}")
    return arr[visible]


def clearance(loops: Sequence[ArrayLike], skeletons: Skeleton | dict[str, ArrayLike]) -> float:
    """The smallest distance between any of the closed ``loops`` and any obstacle loop of ``skeletons`` (metres;
    inf for no loops or an empty skeleton). A rope error below it cannot change the h-signatures (module docs).

    Args:
        loops: closed polygons (N_k, 3), closure implied, e.g. ``signature.loops`` of a :class:`GLSignature`.
        skeletons: the obstacle loops.
    """
    skeleton = as_skeleton(skeletons)
    if not loops or not len(skeleton):
        return float("inf")
    a0, a1 = _segments([as_loop(loop, f"loops[{k}]") for k, loop in enumerate(loops)])
    b0, b1 = _segments([np.asarray(loop) for loop in skeleton.values()])
    return float(_segment_distances(a0, a1, b0, b1).min())


def _segments(loops: Sequence[NDArray[np.float64]]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    starts = np.vstack(loops)
    ends = np.vstack([np.roll(loop, -1, axis=0) for loop in loops])
    return starts, ends


def _segment_distances(
    a0: NDArray[np.float64], a1: NDArray[np.float64], b0: NDArray[np.float64], b1: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(A, B) distances between segments a0[i]-a1[i] and b0[j]-b1[j] (closest points clamped to the segments)."""
    d1 = (a1 - a0)[:, None, :]
    d2 = (b1 - b0)[None, :, :]
    r = a0[:, None, :] - b0[None, :, :]
    a = (d1 * d1).sum(-1)
    e = (d2 * d2).sum(-1)
    f = (d2 * r).sum(-1)
    c = (d1 * r).sum(-1)
    b = (d1 * d2).sum(-1)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-18, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e > 1e-18, (b * s + f) / e, 0.0)
        s = np.where(t < 0.0, np.where(a > 1e-18, np.clip(-c / a, 0.0, 1.0), 0.0), s)
        s = np.where(t > 1.0, np.where(a > 1e-18, np.clip((b - c) / a, 0.0, 1.0), 0.0), s)
    t = np.clip(t, 0.0, 1.0)
    diff = r + s[..., None] * d1 - t[..., None] * d2
    return np.sqrt((diff * diff).sum(-1))


__all__ = ["clearance", "rope_from_tracked"]
