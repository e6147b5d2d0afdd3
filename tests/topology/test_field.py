from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ropeplan.topology import (
    biot_savart_field,
    h_integral,
    h_integral_grad,
    h_integral_quadrature,
    linking_number,
)
from tests.shapes import circle

pytestmark = pytest.mark.usefixtures("kernel")

RING = circle((0, 0, 0), 0.5, "yz", n=24)  # the facts' ring: radius 0.5 at the origin, axis +x
SQUARE = np.array([[0, -0.5, -0.5], [0, 0.5, -0.5], [0, 0.5, 0.5], [0, -0.5, 0.5]], float)


def test_field_at_centre_of_regular_polygon():
    # Each side of a regular n-gon of circumradius R is a finite wire at distance R cos(pi/n) seen under
    # half-angle pi/n: |B| = n tan(pi/n) / (2 pi R), along the axis.
    for n, radius in ((4, 0.5), (7, 1.3), (64, 0.2)):
        loop = circle((0, 0, 0), radius, "xy", n=n)
        field = biot_savart_field(loop, [[0, 0, 0]])[0]
        expected = n * np.tan(np.pi / n) / (2 * np.pi * radius)
        assert field[2] == pytest.approx(expected, rel=1e-12)
        assert np.abs(field[:2]).max() < 1e-12


def test_field_direction_right_hand_rule():
    # Counter-clockwise current in the xy plane (seen from +z) makes +z field inside the loop.
    loop = circle((0, 0, 0), 1.0, "xy", n=32)
    assert biot_savart_field(loop, [[0, 0, 0.3]])[0, 2] > 0
    assert biot_savart_field(loop[::-1], [[0, 0, 0.3]])[0, 2] < 0


def test_field_on_the_loop_is_finite_and_near_it_is_the_wire_field():
    # On the top edge, that edge contributes nothing (defined as zero) and the others stay finite; 1e-6 beside
    # it the field is the infinite-wire field 1 / (2 pi d), up to the other edges' contribution.
    field = biot_savart_field(SQUARE, [[0, 0, 0.5], [1e-6, 0, 0.5]])
    assert np.all(np.isfinite(field))
    assert np.linalg.norm(field[0]) < 2.0
    assert np.linalg.norm(field[1]) == pytest.approx(1 / (2 * np.pi * 1e-6), rel=1e-5)


def test_closed_path_integral_is_the_linking_number():
    path = circle((0, 0.5, 0), 0.5, "xy", n=51)
    closed = np.vstack([path, path[:1]])
    lk = linking_number(path, RING)
    assert abs(lk) == pytest.approx(1.0, abs=1e-12)
    assert h_integral(closed, RING) == pytest.approx(lk, abs=1e-12)
    # ... and the paper's quadrature agrees up to its discretisation error.
    assert h_integral_quadrature(closed, RING) == pytest.approx(lk, abs=1e-3)


def test_open_path_matches_fine_quadrature():
    path = circle((0, 0.5, 0), 0.5, "xy", n=51)[:30]
    exact = h_integral(path, RING)
    assert 0.1 < abs(exact) < 0.9
    assert h_integral_quadrature(path, RING, n=40_000) == pytest.approx(exact, rel=1e-3)


def test_facts_reference_vectors_of_the_paper_method():
    # Raw values of the authors' 1000-point method, recorded in the facts (Sec. 2.2).
    triangle = np.array([[-1, 0, 0], [1, 0, 0], [1, 0, 2], [-1, 0, 0]], float)
    assert abs(h_integral_quadrature(triangle, SQUARE)) == pytest.approx(1.00026, abs=2e-5)
    assert abs(h_integral(triangle, SQUARE)) == pytest.approx(1.0, abs=1e-13)
    segment = np.array([[-1, 0, 0], [1, 0, 0]], float)
    assert abs(h_integral_quadrature(segment, SQUARE)) == pytest.approx(0.872, abs=1e-3)
    assert h_integral(segment, SQUARE) == pytest.approx(h_integral_quadrature(segment, SQUARE, n=200_000), abs=1e-4)


@given(seed=st.integers(0, 2**32 - 1))
def test_gradient_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    path = rng.uniform(-1, 1, size=(6, 3)) + [0, 0, 1.5]  # keep clear of the square (z in [-0.5, 0.5])
    grad = h_integral_grad(path, SQUARE)
    eps = 1e-6
    numeric = np.zeros_like(path)
    for i in range(len(path)):
        for k in range(3):
            hi, lo = path.copy(), path.copy()
            hi[i, k] += eps
            lo[i, k] -= eps
            numeric[i, k] = (h_integral(hi, SQUARE) - h_integral(lo, SQUARE)) / (2 * eps)
    np.testing.assert_allclose(grad, numeric, atol=1e-6)
    assert np.abs(grad[1:-1]).max() == 0.0


def test_bad_input():
    with pytest.raises(ValueError, match="path: expected at least 2 points"):
        h_integral([[0, 0, 0]], SQUARE)
    with pytest.raises(ValueError, match="skeleton: a closed loop needs"):
        h_integral([[0, 0, 0], [1, 1, 1]], [[0, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match="points: contains NaN"):
        biot_savart_field(SQUARE, [[np.nan, 0, 0]])
    with pytest.raises(ValueError, match="n: expected at least 2"):
        h_integral_quadrature(SQUARE, SQUARE, n=1)
