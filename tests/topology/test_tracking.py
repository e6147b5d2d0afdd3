"""Signatures from tracked points: gaps, uneven spacing, noise, and the clearance guarantee."""

from __future__ import annotations

import numpy as np
import pytest

from ropeplan.topology import clearance, grasp_loop_signature, rope_from_tracked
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
    with pytest.raises(ValueError, match="n: expected an integer >= 2"):
        rope_from_tracked(pts, n=1)
    with pytest.raises(ValueError, match="smoothing"):
        rope_from_tracked(pts, smoothing=-1.0)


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
