"""Signatures from tracked points: gaps, uneven spacing, noise, and the clearance guarantee."""

from __future__ import annotations

import numpy as np
import pytest

from ropeplan.topology import clearance, gap_curve, grasp_loop_signature, hidden_clearance, rope_from_tracked
from ropeplan.topology.examples import example_states, resample


def _line(n: int) -> np.ndarray:
    return np.stack([np.linspace(0.0, 1.0, n), np.zeros(n), np.zeros(n)], axis=1)


def test_evenly_spaced_points_without_gaps_come_back_unchanged():
    rope = example_states()["tangled"].rope
    assert np.allclose(rope_from_tracked(rope), rope)


def test_an_occluded_stretch_becomes_its_chord_and_an_occluded_end_its_last_visible_point():
    pts = _line(11)
    pts[3:6] = np.nan
    assert np.allclose(rope_from_tracked(pts), _line(11))  # on a straight rope the chord is exact
    pts = _line(11)
    pts[8:] = np.nan
    out = rope_from_tracked(pts)
    assert np.allclose(out[8:], pts[7])


def _arc(n: int, radius: float = 0.3, sweep: float = np.pi) -> np.ndarray:
    """``n`` points evenly spaced in arc length on a circular arc (a rope bent around a bar)."""
    theta = np.linspace(0.0, sweep, n)
    return np.stack([radius * np.cos(theta), radius * np.sin(theta), np.zeros(n)], axis=1)


def _polyline_length(pts: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def test_a_gap_in_a_circular_arc_is_refilled_close_to_the_arc_and_the_chord_is_not():
    # 21 points on a half circle of radius 0.3 m, 5 occluded in the middle: 6 of 20 segments (a 94 cm arc's 28 cm)
    rope = _arc(21)
    seen = rope.copy()
    seen[8:13] = np.nan
    length = np.pi * 0.3
    curve = rope_from_tracked(seen, length=length)
    chord = rope_from_tracked(seen, fill="chord")
    assert np.abs(np.linalg.norm(chord[8:13, :2], axis=1) - 0.3).max() > 0.03  # the chord cuts 3.4 cm inside
    assert np.abs(np.linalg.norm(curve[8:13, :2], axis=1) - 0.3).max() < 0.002  # the curve stays on the circle
    assert np.linalg.norm(curve - rope, axis=1).max() < 0.003  # and at the right material coordinate
    estimated = rope_from_tracked(seen)  # the length from the visible points: a polygon's chords, 0.4 % short
    assert np.linalg.norm(estimated - rope, axis=1).max() < 0.005


def test_the_filled_stretch_has_the_missing_length():
    rope = _arc(21)
    seen = rope.copy()
    seen[8:13] = np.nan
    for length in (np.pi * 0.3, 1.2, 1.6):  # the true length, and ropes with more slack than the arc
        dense = rope_from_tracked(seen, length=length, n=401)  # locs 0.35 to 0.60 are points 140 to 240
        assert _polyline_length(dense[140:241]) == pytest.approx(length * 0.25, rel=2e-3)
        steps = np.linalg.norm(np.diff(dense[140:241], axis=0), axis=1)
        assert steps.max() / steps.min() < 1.05  # evenly spaced in loc (steps are chords: shorter at a sharp bend)


def test_the_gap_curve_leaves_and_enters_along_the_tangents_with_the_given_length():
    a, b = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    up, down = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
    at = np.linspace(0.0, 1.0, 2001)
    pts = gap_curve(a, b, start_tangent=up, end_tangent=down, length=2.0, at=at)
    assert np.allclose(pts[0], a) and np.allclose(pts[-1], b)
    assert _polyline_length(pts) == pytest.approx(2.0, rel=1e-3)
    assert np.allclose((pts[1] - pts[0]) / np.linalg.norm(pts[1] - pts[0]), up, atol=1e-2)
    assert np.allclose((pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2]), down, atol=1e-2)
    assert pts[:, 2].min() >= -1e-12 and pts[:, 1] == pytest.approx(0.0)  # an arch in the tangents' plane
    # no longer than the chord (a taut rope, or noise that made the ends too far apart): the chord itself
    taut = gap_curve(a, b, start_tangent=up, end_tangent=down, length=0.9, at=np.array([0.25, 0.5]))
    assert np.allclose(taut, [[0.25, 0.0, 0.0], [0.5, 0.0, 0.0]])


def test_a_known_point_splits_a_gap_and_closes_an_occluded_end():
    rope = _arc(21)
    seen = rope.copy()
    seen[15:] = np.nan  # the end is occluded, but the gripper holding loc 1 is known
    out = rope_from_tracked(seen, length=np.pi * 0.3, known={1.0: rope[-1]})
    assert np.allclose(out[-1], rope[-1])
    # the tangent at the gripper is not known (the chord's is used), so not the arc itself, but within 2 cm of it
    assert np.linalg.norm(out - rope, axis=1).max() < 0.02
    assert _polyline_length(rope_from_tracked(seen, length=np.pi * 0.3, known={1.0: rope[-1]}, n=401)[280:]) == (
        pytest.approx(np.pi * 0.3 * 0.3, rel=2e-3)
    )
    assert np.allclose(rope_from_tracked(seen)[15:], rope[14])  # without it the end stays at the last visible point


def test_hidden_clearance_is_the_distance_bound_of_the_ellipsoid_the_hidden_rope_lies_in():
    # visible ends (-1, 0, 0) and (1, 0, 0), 2 sqrt 2 m of rope hidden between them: the ellipsoid's minor semi-axis
    # is 1 m; an obstacle loop's nearest point (0, 2, 0) has |x - a| + |x - b| = 2 sqrt 5
    seen = np.full((5, 3), np.nan)
    seen[0], seen[-1] = [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]
    loop = {"wall": np.array([[0.0, 2.0, -1.0], [0.0, 2.0, 1.0], [0.0, 5.0, 1.0], [0.0, 5.0, -1.0]])}
    margin = hidden_clearance(seen, loop, length=2.0 * np.sqrt(2.0))
    assert margin == pytest.approx(np.sqrt(5.0) - np.sqrt(2.0), abs=1e-9)
    assert 0.0 < margin <= 1.0  # a lower bound on the true distance from the ellipsoid, 1 m
    assert hidden_clearance(seen, loop, length=2.0 * np.sqrt(5.0) + 0.1) < 0.0  # the rope can reach the wall
    assert hidden_clearance(seen, loop, length=2.0 * np.sqrt(2.0), within=(0.0, 0.0)) > margin  # gap not inside
    end = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [np.nan] * 3])  # an occluded end: a ball of 1 m round (0.5, 0, 0)
    assert hidden_clearance(end, loop, length=2.0) == pytest.approx(np.hypot(0.5, 2.0) - 1.0, abs=1e-9)
    assert hidden_clearance(_line(5), loop) == np.inf  # nothing hidden


def test_a_positive_hidden_clearance_means_no_hidden_rope_changes_the_signature():
    """The certificate: any hidden stretch of the missing length (here random ones) gives the fill's signature."""
    state = example_states()["tangled"]
    rope = resample(state.rope, 25)
    clean = grasp_loop_signature(**{**state.inputs(), "rope": rope})
    length = _polyline_length(rope)
    rng = np.random.default_rng(3)  # random gaps and random hidden ropes; each case checked exactly
    checked = 0
    for _ in range(40):
        start = int(rng.integers(1, 20))
        seen = rope.copy()
        seen[start : start + 4] = np.nan
        if hidden_clearance(seen, state.skeletons, length=length) <= 0.0:
            continue
        filled = grasp_loop_signature(**{**state.inputs(), "rope": rope_from_tracked(seen, length=length)})
        assert filled == clean
        checked += 1
    assert checked >= 5


def test_uneven_spacing_is_resampled_by_arc_length_or_by_the_given_locs():
    s = np.array([0.0, 0.05, 0.1, 0.4, 0.45, 0.9, 1.0])
    pts = np.stack([s, np.zeros_like(s), np.zeros_like(s)], axis=1)
    assert np.allclose(rope_from_tracked(pts, locs="arclength", n=11), _line(11))
    assert np.allclose(rope_from_tracked(pts, locs=s, n=11), _line(11))


def test_smoothing_reduces_the_noise_of_a_tracked_rope():
    clean = resample(np.array([[0, 0, 0], [0.3, 0.2, 0.1], [0.6, 0.1, 0.3], [1.0, 0.3, 0.2]], dtype=float), 25)
    rng = np.random.default_rng(0)  # any seed: the noise is averaged over 25 points and 20 draws
    raw, smooth = [], []
    for _ in range(20):
        noisy = clean + rng.normal(0.0, 0.01, clean.shape)
        raw.append(np.abs(rope_from_tracked(noisy) - clean).mean())
        smooth.append(np.abs(rope_from_tracked(noisy, smoothing=0.03) - clean).mean())
    assert np.mean(smooth) < 0.8 * np.mean(raw)


def test_bad_tracked_points_are_refused_naming_the_argument():
    pts = _line(5)
    with pytest.raises(ValueError, match="points: expected shape"):
        rope_from_tracked(pts[:, :2])
    part = pts.copy()
    part[2, 1] = np.nan
    with pytest.raises(ValueError, match="point 2 is partly NaN"):
        rope_from_tracked(part)
    gone = np.full((5, 3), np.nan)
    gone[0] = 0.0
    with pytest.raises(ValueError, match="at least 2 visible"):
        rope_from_tracked(gone)
    with pytest.raises(ValueError, match="strictly increasing"):
        rope_from_tracked(pts, locs=[0.0, 0.5, 0.4, 0.8, 1.0])
    with pytest.raises(ValueError, match="locs: expected shape"):
        rope_from_tracked(pts, locs=[0.0, 1.0])
    with pytest.raises(ValueError, match="locs: expected an array of locs or one of"):
        rope_from_tracked(pts, locs="uniform")
    with pytest.raises(ValueError, match=r"n: expected an integer in \[2, 100000\]"):
        rope_from_tracked(pts, n=1)
    with pytest.raises(ValueError, match="smoothing"):
        rope_from_tracked(pts, smoothing=-1.0)
    with pytest.raises(ValueError, match="fill: expected one of"):
        rope_from_tracked(pts, fill="spline")
    with pytest.raises(ValueError, match="length: expected the rope's length"):
        rope_from_tracked(pts, length=0.0)
    with pytest.raises(ValueError, match="not locs='arclength'"):
        rope_from_tracked(pts, locs="arclength", known={1.0: [0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match=r"known\[1.0\]"):
        rope_from_tracked(pts, known={1.0: [0.0, 0.0]})


def test_clearance_is_the_distance_between_the_closest_segments():
    rng = np.random.default_rng(1)  # random polygons; the brute force samples every segment densely
    t = np.linspace(0.0, 1.0, 401)[:, None]

    def dense(p: np.ndarray) -> np.ndarray:
        q = np.roll(p, -1, axis=0)
        return np.vstack([p[i] + t * (q[i] - p[i]) for i in range(len(p))])

    for _ in range(5):
        a = rng.normal(size=(5, 3))
        b = {"s": rng.normal(size=(4, 3)) + 2.0}

        brute = np.min(np.linalg.norm(dense(a)[:, None] - dense(b["s"])[None], axis=-1))
        assert clearance([a], b) == pytest.approx(brute, abs=2e-3)
        assert clearance([a], b) <= brute + 1e-12
    assert clearance([], b) == np.inf


@pytest.mark.parametrize("name", ["tangled", "untangled", "two-grippers"])
def test_a_rope_error_below_the_clearance_never_changes_the_signature(name):
    """The guarantee of ropeplan.topology.tracking: the straight-line homotopy from the true rope to the estimate
    cannot cross an obstacle loop when every rope point moves less than the grasp loops' clearance."""
    state = example_states()[name]
    clean = state.signature()
    margin = clearance(clean.loops, state.skeletons)
    assert 0.0 < margin < np.inf
    rng = np.random.default_rng(2)  # 50 random perturbations of each state, each just under the margin
    for _ in range(50):
        step = rng.normal(size=state.rope.shape)
        step *= 0.99 * margin / np.linalg.norm(step, axis=1, keepdims=True)
        moved = grasp_loop_signature(**{**state.inputs(), "rope": state.rope + step})
        assert moved == clean
