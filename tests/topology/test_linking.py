from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ropeplan.topology import linking
from ropeplan.topology.linking import _numba_kernel, linking_number, linking_numbers, use_kernel
from tests.shapes import circle, rotation, torus_link

pytestmark = pytest.mark.usefixtures("kernel")

HOPF_A = circle((0, 0, 0), 1.0, "xy", n=40)
HOPF_B = circle((1, 0, 0), 1.0, "xz", n=40)


def gauss_quadrature(a, b, n=3000):
    """Midpoint-rule Gauss double integral of two closed polylines (independent reference for the sign)."""

    def dense(loop):
        closed = np.vstack([loop, loop[:1]])
        t = np.linspace(0, 1, len(closed))
        s = (np.arange(n) + 0.5) / n
        pts = np.stack([np.interp(s, t, closed[:, i]) for i in range(3)], 1)
        edges = np.stack([np.interp(np.append(s[1:], 1 + s[0]) % 1.0, t, closed[:, i]) for i in range(3)], 1) - pts
        return pts, edges

    pa, da = dense(a)
    pb, db = dense(b)
    r = pa[:, None] - pb[None]
    cross = np.cross(da[:, None], db[None])
    return float((np.einsum("ijk,ijk->ij", r, cross) / np.linalg.norm(r, axis=-1) ** 3).sum() / (4 * np.pi))


def test_hopf_link_is_one_and_sign_matches_gauss_integral():
    lk = linking_number(HOPF_A, HOPF_B)
    assert abs(abs(lk) - 1.0) < 1e-12
    assert np.sign(lk) == np.sign(gauss_quadrature(HOPF_A, HOPF_B))
    assert abs(lk - gauss_quadrature(HOPF_A, HOPF_B)) < 1e-3


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_torus_links(k):
    a, b = torus_link(k)
    lk = linking_number(a, b)
    assert abs(lk) == pytest.approx(k, abs=1e-9)
    assert lk == pytest.approx(gauss_quadrature(a, b, n=800), abs=0.02)


def test_far_apart_loops_are_unlinked():
    assert linking_number(HOPF_A, HOPF_B + [5.0, 0.0, 0.0]) == pytest.approx(0.0, abs=1e-12)


def test_reversal_flips_sign_and_symmetry():
    lk = linking_number(HOPF_A, HOPF_B)
    assert linking_number(HOPF_A[::-1], HOPF_B) == pytest.approx(-lk, abs=1e-12)
    assert linking_number(HOPF_A, HOPF_B[::-1]) == pytest.approx(-lk, abs=1e-12)
    assert linking_number(HOPF_B, HOPF_A) == pytest.approx(lk, abs=1e-12)


def test_coarse_polygons_are_exact():
    # A triangle through a square: the coarsest possible sampling is still exactly 1.
    square = np.array([[0, -0.5, -0.5], [0, 0.5, -0.5], [0, 0.5, 0.5], [0, -0.5, 0.5]], float)
    triangle = np.array([[-1, 0, 0], [1, 0, 0], [1, 0, 2]], float)
    assert abs(linking_number(triangle, square)) == pytest.approx(1.0, abs=1e-13)
    assert linking_number(triangle + [0, 0, 0.6], square) == pytest.approx(0.0, abs=1e-13)


@pytest.mark.parametrize("gap", [1e-3, 1e-4, 1e-6])
def test_near_miss_loops(gap):
    # Segment (-1,0,z)->(1,0,z) of a long thin loop passes `gap` above or below the square's top edge z = 0.5.
    square = np.array([[0, -0.5, -0.5], [0, 0.5, -0.5], [0, 0.5, 0.5], [0, -0.5, 0.5]], float)
    for z, expected in ((0.5 - gap, 1.0), (0.5 + gap, 0.0)):
        loop = np.array([[-1, 0, z], [1, 0, z], [1, 0, 3], [-1, 0, 3]], float)
        assert abs(linking_number(loop, square)) == pytest.approx(expected, abs=1e-9)


def test_repeated_points_and_explicit_closure_are_harmless():
    lk = linking_number(HOPF_A, HOPF_B)
    repeated = np.repeat(HOPF_A, 3, axis=0)
    closed = np.vstack([HOPF_A, HOPF_A[:1]])
    assert linking_number(repeated, HOPF_B) == pytest.approx(lk, abs=1e-12)
    assert linking_number(closed, HOPF_B) == pytest.approx(lk, abs=1e-12)


@given(
    angles=st.tuples(*[st.floats(-np.pi, np.pi)] * 3),
    shift=st.tuples(*[st.floats(-10, 10)] * 3),
    k=st.integers(1, 3),
)
def test_invariant_under_rigid_motion(angles, shift, k):
    a, b = torus_link(k, n=120)
    rot = rotation(angles)
    moved = linking_number(a @ rot.T + shift, b @ rot.T + shift)
    assert abs(moved) == pytest.approx(k, abs=1e-8)


@given(seed=st.integers(0, 2**32 - 1), extra=st.integers(1, 200))
def test_invariant_under_resampling(seed, extra):
    rng = np.random.default_rng(seed)
    a, b = torus_link(2, n=60)
    # Insert `extra` points at random positions along random segments of a (same polygon, new sampling).
    closed = np.vstack([a, a[:1]])
    seg = np.sort(rng.integers(0, len(a), size=extra))
    t = rng.uniform(0, 1, size=extra)
    new = closed[seg] + t[:, None] * (closed[seg + 1] - closed[seg])
    order = np.argsort(np.concatenate([np.arange(len(a)), seg + t]), kind="stable")
    resampled = np.vstack([a, new])[order]
    assert linking_number(resampled, b) == pytest.approx(linking_number(a, b), abs=1e-9)
    assert abs(linking_number(a, b)) == pytest.approx(2.0, abs=1e-9)


@given(seed=st.integers(0, 2**32 - 1))
def test_random_polygons_give_integers(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(rng.integers(3, 30), 3))
    b = rng.normal(size=(rng.integers(3, 30), 3))
    lk = linking_number(a, b)
    assert abs(lk - round(lk)) < 1e-8
    assert linking_number(b, a) == pytest.approx(lk, abs=1e-9)
    assert linking_number(a[::-1], b) == pytest.approx(-lk, abs=1e-9)


def test_batched_matches_single_and_chunks(monkeypatch):
    rng = np.random.default_rng(3)
    loops = [rng.normal(size=(rng.integers(3, 20), 3)) for _ in range(30)]
    others = [circle((0, 0, 0), 1.0, "xy", n=12), circle((1, 0, 0), 1.0, "xz", n=7)]
    expected = np.array([[linking_number(lp, o) for o in others] for lp in loops])
    np.testing.assert_allclose(linking_numbers(loops, others), expected, atol=1e-9)
    monkeypatch.setattr(linking, "_MAX_PAIRS_PER_CHUNK", 50)
    np.testing.assert_allclose(linking_numbers(loops, others), expected, atol=1e-9)
    assert linking_numbers([], others).shape == (0, 2)


@pytest.mark.parametrize(
    ("a", "message"),
    [
        (np.full((5, 3), np.nan), "a: contains NaN"),
        (np.zeros((5, 2)), r"a: expected shape \(N, 3\)"),
        (np.zeros(3), r"a: expected shape \(N, 3\)"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0]], float), "a: a closed loop needs at least 3 distinct"),
        ([[0, 0, 0], [1, 0, 0]], "a: a closed loop needs at least 3 distinct"),
        ("loop", "a: expected an"),
    ],
)
def test_bad_input(a, message):
    with pytest.raises(ValueError, match=message):
        linking_number(a, HOPF_B)
    with pytest.raises(ValueError, match=message.replace("a:", "b:", 1)):
        linking_number(HOPF_B, a)


@pytest.mark.skipif(_numba_kernel() is None, reason="numba not installed")
def test_numba_kernel_matches_numpy_kernel():
    from ropeplan.topology.linking import LoopPack, closed_path, path_sums

    rng = np.random.default_rng(7)
    square = np.array([[0, -0.5, -0.5], [0, 0.5, -0.5], [0, 0.5, 0.5], [0, -0.5, 0.5]], float)
    paths = []
    for _ in range(40):  # random closed and open polylines
        a = rng.normal(size=(rng.integers(3, 40), 3))
        paths += [closed_path(a), a[: rng.integers(2, len(a) + 1)]]
    for gap in (1e-3, 1e-6, -1e-6):  # near misses of the square's top edge
        paths.append(closed_path(np.array([[-1, 0, 0.5 - gap], [1, 0, 0.5 - gap], [1, 0, 3], [-1, 0, 3]])))
    paths.append(closed_path(np.repeat(rng.normal(size=(6, 3)), 3, axis=0)))  # zero-length segments
    paths += [closed_path(c) for c in torus_link(5, n=200)]  # many wraps of the running product
    pack = LoopPack.from_loops([square, rng.normal(size=(7, 3)), torus_link(5, n=200)[0] + [0, 0, 0.01]])
    with use_kernel("numpy"):
        ref = path_sums(paths, pack)
    with use_kernel("numba"):
        fast = path_sums(paths, pack)
    np.testing.assert_allclose(fast, ref, atol=1e-10)
    assert abs(ref[-1, 2]) == pytest.approx(5.0, abs=1e-9)  # T(2, 10): the product wraps many times


def test_unknown_kernel_is_rejected():
    with pytest.raises(ValueError, match="kernel: expected one of"), use_kernel("cuda"):
        pass
