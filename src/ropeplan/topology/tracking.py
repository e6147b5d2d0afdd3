r"""Signatures from what a rope tracker gives: noisy points, occluded stretches (gaps) and uneven spacing.

:func:`grasp_loop_signature` needs the rope as points evenly spaced in material coordinate (point ``i`` of ``R`` at
``loc = i / (R - 1)``). A tracker gives less: :func:`rope_from_tracked` turns its points into such a rope.

- **Gaps**: an occluded point is a row of NaN. An occluded stretch between visible points :math:`a` and :math:`b`
  is filled (``fill="curve"``, the default) by :func:`gap_curve`: a cubic that leaves :math:`a` and enters
  :math:`b` along the rope's tangents there (one-sided differences with the visible neighbours beyond the gap) and is
  exactly as long as the missing rope, :math:`\ell = L\,\Delta\mathrm{loc}` (an inextensible rope of length
  :math:`L`, given as ``length`` or estimated from the visible neighbours); a straight chord is shorter than the rope
  it replaces and cuts the corner of a rope bent round a bar, which is where it passes on the wrong side of an
  obstacle loop. An occluded end stays at the last visible point (the centre of the ball the end can be in: nothing
  tells which way it went), unless a ``known`` point (the gripper holding it, the fixture it is tied to) closes it.
  ``fill="chord"`` gives the straight chord. A point simply absent (its neighbours' ``locs`` given, no NaN row) is
  not a gap: its interval is interpolated linearly.
- **Uneven spacing**: with ``locs`` each point's material coordinate is given (a tracker that follows fixed points
  of the rope); with ``locs="arclength"`` it is estimated from the arc length along the visible points (a gap's
  length is then unknown and it is filled by its chord); by default the points are taken as evenly spaced in
  material coordinate (a fixed set of tracked nodes).
- **Noise**: ``smoothing`` (a Gaussian kernel's standard deviation, in loc) averages neighbouring points before
  the rope is resampled.

What is guaranteed (and tested): the linking number of a closed curve with an obstacle loop does not change under a
deformation that never meets the obstacle loop.

1. *Noise*: the straight-line deformation from the true grasp loop to the one built from the tracked rope (the same
   arm paths, the rope point at each loc moved to its estimate) meets obstacle loop :math:`S_i` only if some point
   moves at least the true loop's distance to :math:`S_i`. So the signature equals the true one whenever the rope's
   error at every loc is below :func:`clearance`, the distance from the true grasp loops to the skeleton.
2. *Gaps*: the hidden rope of length :math:`\ell` from :math:`a` to :math:`b` lies in the ellipsoid
   :math:`\{x : |x - a| + |x - b| \le \ell\}`, and so does its fill; the ellipsoid is convex, so the straight-line
   deformation between them stays in it. When no obstacle loop meets it (:func:`hidden_clearance` > 0), the fill
   cannot change the signature, whatever the hidden rope did. When one does, nothing the tracker saw tells the two
   sides apart and :func:`hidden_clearance` <= 0 is the caller's flag to call the signature uncertain.

Where it breaks, measured by ``benchmarks/tracked_points.py`` (1 cm noise and a contiguous 20 % gap on 753 states
of Untangle and Threading trials, 10 draws each): 99.5 % of the grasp loops agree with the curve (98.7 % with the
chord); every disagreement but one of 7,560 draws is a loop within 5 cm of an obstacle loop: a rope threaded
through the Threading fixture within 2 cm of its edge (94.7 % agree there, where 1 cm of noise alone flips some),
or bent round a rack bar with the bend hidden (99.2 % at 2 to 5 cm). Loops flagged certain by
:func:`hidden_clearance` agree 99.8 % with the noise and 100 % without it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.topology.skeleton import Skeleton, as_skeleton
from ropeplan.validation import as_loc, as_loop, as_point

_MODES = ("even", "arclength")
_FILLS = ("curve", "chord")
_ARC_SAMPLES = 129  # points on a filling curve when measuring its arc length (relative error below 1e-4)


def rope_from_tracked(
    points: ArrayLike,
    *,
    locs: ArrayLike | str = "even",
    n: int | None = None,
    smoothing: float = 0.0,
    fill: str = "curve",
    length: float | None = None,
    known: Mapping[float, ArrayLike] | None = None,
) -> NDArray[np.float64]:
    """A rope of ``n`` points evenly spaced in material coordinate, from a tracker's points.

    Args:
        points: (K, 3) float, the tracked points in order from loc 0 to loc 1; a row of NaN is an occluded point.
            At least 2 points must be visible or ``known``.
        locs: (K,) float in [0, 1], strictly increasing, each point's material coordinate; or ``"even"`` (the
            points are evenly spaced in material coordinate: ``loc_k = k / (K - 1)``); or ``"arclength"`` (estimated
            from the arc length along the visible points, chords across gaps, scaled to [0, 1]; a gap's missing
            length is then unknown, and it is filled by its chord).
        n: how many points to return, >= 2 (default K).
        smoothing: the standard deviation in loc of a Gaussian kernel averaging the visible points (0: none); 0.01
            to 0.02 suits a 25-point rope with 1 cm of noise.
        fill: how an occluded stretch (a run of NaN rows) is rebuilt: ``"curve"`` (module docs: a cubic leaving
            and entering along the rope's tangents at the gap's ends, as long as the missing rope; an occluded end
            runs straight on along the last tangent for the missing length) or ``"chord"`` (the straight chord; an
            occluded end stays at the last visible point).
        length: the rope's length in metres, for the missing lengths; default: estimated from the visible
            neighbours' distances per loc (1 cm of noise on 9 cm spacing makes it about 3 % long).
        known: loc -> (3,) point known exactly from elsewhere than the tracker: a grasped loc at its gripper's
            tool (the robot's kinematics), an attached loc at its fixture. A known point replaces a tracked point
            at the same loc, is not smoothed, and splits a gap it falls in. Not with ``locs="arclength"``.

    Returns:
        (n, 3) float, point ``i`` at loc ``i / (n - 1)``.

    Raises:
        ValueError: for a bad shape, infinite values, fewer than 2 visible points, bad locs, a bad ``n``, a
            negative ``smoothing``, an unknown ``fill``, a ``length`` that is not positive, or bad ``known``.
    """
    if fill not in _FILLS:
        raise ValueError(f"fill: expected one of {list(_FILLS)}, got {fill!r}")
    seen = _seen(points, locs=locs, smoothing=smoothing, length=length, known=known)
    count = seen.tracked if n is None else n
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 2:
        raise ValueError(f"n: expected an integer >= 2, got {n!r}")
    out = np.linspace(0.0, 1.0, int(count))
    rope = np.stack([np.interp(out, seen.locs, seen.points[:, i]) for i in range(3)], axis=1)
    if fill == "chord":
        return rope
    for j in sorted(seen.gaps):
        lo, hi = seen.locs[j], seen.locs[j + 1]
        inside = (out > lo) & (out < hi)
        if inside.any():
            rope[inside] = gap_curve(
                seen.points[j],
                seen.points[j + 1],
                start_tangent=_tangent(seen.points, j, j - 1, seen.gaps),
                end_tangent=_tangent(seen.points, j + 1, j + 2, seen.gaps),
                length=seen.per_loc * (hi - lo),
                at=(out[inside] - lo) / (hi - lo),
            )
    return rope


def hidden_clearance(
    points: ArrayLike,
    skeletons: Skeleton | dict[str, ArrayLike],
    *,
    locs: ArrayLike | str = "even",
    smoothing: float = 0.0,
    length: float | None = None,
    known: Mapping[float, ArrayLike] | None = None,
    within: tuple[float, float] = (0.0, 1.0),
) -> float:
    r"""How far the obstacle loops stay from everywhere the occluded rope could be (metres; inf without a gap or
    obstacle loop): a lower bound on the distance from ``skeletons`` to the regions below.

    An occluded stretch of missing length :math:`\ell` between visible points :math:`a` and :math:`b` lies in the
    ellipsoid :math:`E = \{x : |x - a| + |x - b| \le \ell\}` (no curve of length :math:`\ell` from :math:`a` to
    :math:`b` leaves it), and so does what :func:`rope_from_tracked` fills it with (its chord or curve); an
    occluded end of missing length :math:`\ell` beyond :math:`a` lies in the ball :math:`|x - a| \le \ell`. A point
    :math:`x` of an obstacle loop is at least :math:`(|x - a| + |x - b| - \ell) / 2` from :math:`E`, and this
    returns the smallest such bound (``|x - a| - ℓ`` for an end). Where it is positive, the straight-line
    deformation between the hidden rope and its fill stays in the convex :math:`E` and meets no obstacle loop, so
    the fill cannot change the signature: what is left is the visible points' error against :func:`clearance`.
    Where it is not, the signature may be wrong and a caller should call it uncertain.

    Args:
        points: as for :func:`rope_from_tracked`.
        locs: as for :func:`rope_from_tracked`.
        smoothing: as for :func:`rope_from_tracked`.
        length: as for :func:`rope_from_tracked` (a ``length`` known is exact; the estimate from noisy points errs
            long, which only makes this bound smaller).
        known: as for :func:`rope_from_tracked`.
        skeletons: the obstacle loops.
        within: (lo, hi) locs: only occluded stretches overlapping it count (the rope of the grasp loops runs
            between the smallest and the largest loc of the grasps and attachments).
    """
    seen = _seen(points, locs=locs, smoothing=smoothing, length=length, known=known)
    skeleton = as_skeleton(skeletons)
    lo_in, hi_in = as_loc(within[0], "within[0]"), as_loc(within[1], "within[1]")
    if not len(skeleton):
        return float("inf")
    s0, s1 = _segments([np.asarray(loop) for loop in skeleton.values()])
    # (a, b, lo, hi, k): foci, loc span, and k times its missing length bounds |x - a| + |x - b| (an end: a = b, k = 2)
    spans = [(seen.points[j], seen.points[j + 1], seen.locs[j], seen.locs[j + 1], 1.0) for j in sorted(seen.gaps)]
    if seen.open_start and seen.locs[0] > 0.0:
        spans.append((seen.points[0], seen.points[0], 0.0, seen.locs[0], 2.0))
    if seen.open_end and seen.locs[-1] < 1.0:
        spans.append((seen.points[-1], seen.points[-1], seen.locs[-1], 1.0, 2.0))
    best = float("inf")
    for a, b, lo, hi, k in spans:
        if hi <= lo_in or lo >= hi_in:  # a gap that only touches the span ends at a visible point outside it
            continue
        # |x - a| + |x - b| is convex along a segment: a golden-section search on every segment at once
        t_lo, t_hi = np.zeros(len(s0)), np.ones(len(s0))
        for _ in range(60):
            m1, m2 = t_hi - _GOLD * (t_hi - t_lo), t_lo + _GOLD * (t_hi - t_lo)
            left = _focal_sum(s0, s1, m1, a, b) < _focal_sum(s0, s1, m2, a, b)
            t_hi, t_lo = np.where(left, m2, t_hi), np.where(left, t_lo, m1)
        reach = float(_focal_sum(s0, s1, 0.5 * (t_lo + t_hi), a, b).min())
        best = min(best, (reach - k * seen.per_loc * (hi - lo)) / 2.0)
    return float(best)


_GOLD = (np.sqrt(5.0) - 1.0) / 2.0


def _focal_sum(
    s0: NDArray[np.float64],
    s1: NDArray[np.float64],
    t: NDArray[np.float64],
    a: NDArray[np.float64],
    b: NDArray[np.float64],
) -> NDArray[np.float64]:
    x = s0 + t[:, None] * (s1 - s0)
    return np.linalg.norm(x - a, axis=1) + np.linalg.norm(x - b, axis=1)


@dataclass(frozen=True)
class _Seen:
    """What the tracker (and ``known``) saw: points in loc order, which neighbour intervals are gaps, whether the
    ends are occluded, and the rope's length per unit loc."""

    tracked: int  # how many points the tracker gave, visible or not
    locs: NDArray[np.float64]
    points: NDArray[np.float64]
    gaps: frozenset[int]
    open_start: bool
    open_end: bool
    per_loc: float


def _seen(
    points: ArrayLike,
    *,
    locs: ArrayLike | str,
    smoothing: float,
    length: float | None,
    known: Mapping[float, ArrayLike] | None,
) -> _Seen:
    pts = _tracked_points(points)
    visible = ~np.isnan(pts[:, 0])
    if isinstance(smoothing, bool) or not isinstance(smoothing, (int, float)) or not 0.0 <= smoothing < np.inf:
        raise ValueError(f"smoothing: expected a finite number >= 0 (a standard deviation in loc), got {smoothing!r}")
    if length is not None and (
        isinstance(length, bool) or not isinstance(length, (int, float)) or not 0.0 < length < np.inf
    ):
        raise ValueError(f"length: expected the rope's length, a positive number of metres, got {length!r}")
    fixed = _known(known, locs)
    if visible.sum() + len(fixed) < 2:
        raise ValueError(f"points: at least 2 visible points are needed, got {int(visible.sum()) + len(fixed)}")
    vis_locs = _locs(locs, pts, visible)
    vis_pts = pts[visible]
    if smoothing > 0.0 and len(vis_pts):
        weights = np.exp(-0.5 * ((vis_locs[:, None] - vis_locs[None, :]) / smoothing) ** 2)
        vis_pts = weights @ vis_pts / weights.sum(axis=1, keepdims=True)
    hidden = _occluded_spans(vis_locs, np.flatnonzero(visible), len(pts))
    if fixed:
        keep = ~np.isin(vis_locs, list(fixed))
        vis_locs = np.concatenate([vis_locs[keep], list(fixed)])
        vis_pts = np.vstack([vis_pts[keep].reshape(-1, 3), np.array(list(fixed.values()))])
        order = np.argsort(vis_locs)
        vis_locs, vis_pts = vis_locs[order], vis_pts[order]
    # an interval between neighbouring points is a gap when it lies in an occluded span of the tracked points
    gaps = {j for j in range(len(vis_locs) - 1) if any(lo <= vis_locs[j] < vis_locs[j + 1] <= hi for lo, hi in hidden)}
    per_loc = float(length) if length is not None else _length_per_loc(vis_pts, vis_locs, gaps)
    return _Seen(
        tracked=len(pts),
        locs=vis_locs,
        points=vis_pts,
        gaps=frozenset(gaps),
        open_start=any(lo == -np.inf for lo, _ in hidden),
        open_end=any(hi == np.inf for _, hi in hidden),
        per_loc=per_loc,
    )


def gap_curve(
    start: ArrayLike,
    end: ArrayLike,
    *,
    start_tangent: ArrayLike | None,
    end_tangent: ArrayLike | None,
    length: float,
    at: ArrayLike,
) -> NDArray[np.float64]:
    """Points on the curve that fills an occluded stretch of rope from ``start`` to ``end``.

    The curve is the cubic Hermite :math:`c(u) = h_{00}(u)\\,a + h_{10}(u)\\,m\\hat t_a + h_{01}(u)\\,b +
    h_{11}(u)\\,m\\hat t_b` (:math:`h_{00} = 2u^3 - 3u^2 + 1`, :math:`h_{10} = u^3 - 2u^2 + u`, :math:`h_{01} =
    3u^2 - 2u^3`, :math:`h_{11} = u^3 - u^2`): it leaves ``start`` along the unit tangent :math:`\\hat t_a` and
    enters ``end`` along :math:`\\hat t_b`, and the one speed :math:`m >= 0` is chosen (by bisection) so that its arc
    length is ``length``, the missing rope's (an inextensible rope's stretch between two points is exactly that
    long, and a straight chord is shorter). Where ``length`` is not longer than the chord (a taut rope, or noise),
    the chord itself is returned; a tangent not known (None) is taken along the chord.

    Args:
        start: (3,) float, the visible point before the gap.
        end: (3,) float, the visible point after the gap.
        start_tangent: (3,) float, the rope's direction (any length > 0) at ``start``, pointing from ``start``
            towards ``end`` along the rope; None for the chord's direction.
        end_tangent: (3,) float, the same at ``end``.
        length: the missing rope's arc length from ``start`` to ``end`` (metres).
        at: (M,) float in [0, 1], the fractions of ``length`` at which to return points (material coordinate
            across the gap).

    Returns:
        (M, 3) float, the points at arc-length fractions ``at`` along the curve.
    """
    a, b = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64)
    frac = np.asarray(at, dtype=np.float64)
    chord = b - a
    c = float(np.linalg.norm(chord))
    if length <= c * (1.0 + 1e-9) or c == 0.0:
        return a + frac[:, None] * chord
    ta = _unit(chord) if start_tangent is None else _unit(np.asarray(start_tangent, dtype=np.float64))
    tb = _unit(chord) if end_tangent is None else _unit(np.asarray(end_tangent, dtype=np.float64))
    u = np.linspace(0.0, 1.0, _ARC_SAMPLES)

    def curve(m: float) -> NDArray[np.float64]:
        h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, 3 * u**2 - 2 * u**3, u**3 - u**2
        return h00[:, None] * a + h10[:, None] * m * ta + h01[:, None] * b + h11[:, None] * m * tb

    def arc(m: float) -> float:
        return float(np.linalg.norm(np.diff(curve(m), axis=0), axis=1).sum())

    lo, hi = 0.0, length
    while arc(hi) < length:
        lo, hi = hi, 2.0 * hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if arc(mid) < length else (lo, mid)
    pts = curve(0.5 * (lo + hi))
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))
    return np.stack([np.interp(frac * s[-1], s, pts[:, i]) for i in range(3)], axis=1)


def _tracked_points(points: ArrayLike) -> NDArray[np.float64]:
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
    return pts


def _known(known: Mapping[float, ArrayLike] | None, locs: ArrayLike | str) -> dict[float, NDArray[np.float64]]:
    if known is None:
        return {}
    if not isinstance(known, Mapping):
        raise ValueError(f"known: expected a mapping loc -> (3,) point, got {type(known).__name__}")
    if known and isinstance(locs, str) and locs == "arclength":
        raise ValueError("known: needs the tracked points' material coordinates, not locs='arclength'")
    out: dict[float, NDArray[np.float64]] = {}
    for loc, point in known.items():
        out[as_loc(loc, "known")] = as_point(point, f"known[{loc!r}]")
    return out


def _occluded_spans(vis_locs: NDArray[np.float64], index: NDArray[np.int64], count: int) -> list[tuple[float, float]]:
    """The loc spans the tracker did not see: between visible points with occluded points between them, and the
    ends before the first and after the last visible point when those are occluded."""
    spans = [(float(vis_locs[j]), float(vis_locs[j + 1])) for j in range(len(index) - 1) if index[j + 1] > index[j] + 1]
    if len(index) == 0:
        return [(-np.inf, np.inf)]
    if index[0] > 0:
        spans.append((-np.inf, float(vis_locs[0])))
    if index[-1] < count - 1:
        spans.append((float(vis_locs[-1]), np.inf))
    return spans


def _length_per_loc(pts: NDArray[np.float64], locs: NDArray[np.float64], gaps: set[int] | frozenset[int]) -> float:
    """The rope's length estimated from neighbouring points that are not across a gap (all of them if every pair
    is): their total distance over their total loc difference."""
    pairs = [j for j in range(len(locs) - 1) if j not in gaps] or list(range(len(locs) - 1))
    dist = np.linalg.norm(pts[[j + 1 for j in pairs]] - pts[pairs], axis=1).sum()
    return float(dist / (locs[[j + 1 for j in pairs]] - locs[pairs]).sum())


def _tangent(pts: NDArray[np.float64], at: int, neighbour: int, gaps: frozenset[int]) -> NDArray[np.float64] | None:
    """The rope's direction at point ``at`` (pointing from lower to higher loc) from its visible ``neighbour`` on the
    far side from the gap: the one-sided difference, None where there is no such neighbour."""
    if not 0 <= neighbour < len(pts) or min(at, neighbour) in gaps:
        return None
    step = pts[at] - pts[neighbour] if neighbour < at else pts[neighbour] - pts[at]
    return None if not np.any(step) else step


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 0.0 else v


def _locs(locs: ArrayLike | str, pts: NDArray[np.float64], visible: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The visible points' material coordinates."""
    if isinstance(locs, str):
        if locs not in _MODES:
            raise ValueError(f"locs: expected an array of locs or one of {list(_MODES)}, got {locs!r}")
        if locs == "even":
            return np.linspace(0.0, 1.0, len(pts))[visible]
        seg = np.linalg.norm(np.diff(pts[visible], axis=0), axis=1)
        s = np.concatenate(([0.0], np.cumsum(seg)))
        if len(s) < 2 or s[-1] <= 0.0:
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


__all__ = ["clearance", "gap_curve", "hidden_clearance", "rope_from_tracked"]
