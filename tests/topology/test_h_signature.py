from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from ropeplan.topology import Skeleton, h_integral_quadrature, h_signature, h_signatures, ring
from tests.shapes import circle

pytestmark = pytest.mark.usefixtures("kernel")

RING = {"ring": circle((0, 0, 0), 0.5, "yz", n=14)}
SQUARE = np.array([[0, -0.5, -0.5], [0, 0.5, -0.5], [0, 0.5, 0.5], [0, -0.5, 0.5]], float)
CIRCLE = circle((0, 0.5, 0), 0.5, "xy", n=51)


@pytest.mark.parametrize(
    ("loop", "skeletons", "expected"),
    [
        # The test vectors of the facts (Sec. 2.2), computed there with the authors' own functions.
        (CIRCLE, RING, (1,)),
        (CIRCLE[::-1], RING, (1,)),
        (circle((0, 2, 0), 0.5, "xy", n=51), RING, (0,)),
        (np.vstack([CIRCLE, CIRCLE]), RING, (2,)),
        (CIRCLE, {"square": SQUARE}, (1,)),
        (np.array([[-1, 0, 0], [1, 0, 0], [1, 0, 2]], float), {"square": SQUARE}, (1,)),
        (np.array([[-1, 0, 0.6], [1, 0, 0.6], [1, 0, 2.6]], float), {"square": SQUARE}, (0,)),
        (CIRCLE, {**RING, "square": SQUARE + [5, 0, 0]}, (1, 0)),
        (
            np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]], float),
            {"s": np.array([[0.5, -0.5, 0.5], [0.5, 0.5, 0.5], [0.5, 0.5, 1.5], [0.5, -0.5, 1.5]])},
            (1,),
        ),
    ],
)
def test_reference_vectors(loop, skeletons, expected):
    assert h_signature(loop, skeletons) == expected


def test_order_follows_mapping_and_empty_skeleton():
    sk = {"far": SQUARE + [5, 0, 0], "near": SQUARE}
    assert h_signature(CIRCLE, sk) == (0, 1)
    assert h_signature(CIRCLE, {}) == ()
    assert h_signature(CIRCLE, Skeleton(sk)) == (0, 1)


def test_exact_where_the_quadrature_rounds_wrongly():
    # A loop that passes twice through a frame, 0.1 mm under its top edge: linked twice. The paper's 1000-point
    # quadrature sees ~1.27 and rounds to 1 (the authors' package, with its epsilons, already fails at 0.2 mm;
    # see benchmarks/signature_speed.py).
    z = 0.5 - 1e-4
    loop = np.array(
        [
            [-1, 0, z],
            [1, 0, z],
            [1, 0, 3],
            [-1, 0.02, 3],
            [-1, 0.02, z],
            [1, 0.02, z],
            [1, 0.02, 3.2],
            [-1, 0, 3.2],
        ]
    )
    closed = np.vstack([loop, loop[:1]])
    assert abs(round(h_integral_quadrature(closed, SQUARE))) == 1
    assert h_signature(loop, {"frame": SQUARE}) == (2,)


@given(
    center=st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3)),
    radius=st.floats(0.2, 1.0),
    normal=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.1, 1)),
)
def test_agrees_with_paper_quadrature_on_well_separated_loops(center, radius, normal):
    obstacle = ring(center=(0, 0, 0), normal=(1, 0, 0), radius=0.5, n=16)
    loop = ring(center=center, normal=normal, radius=radius, n=40)
    # Only well-separated pairs: every loop point at least 0.1 from every obstacle point.
    gap = np.linalg.norm(loop[:, None] - obstacle[None], axis=-1).min()
    assume(gap >= 0.1)
    closed = np.vstack([loop, loop[:1]])
    expected = abs(round(h_integral_quadrature(closed, obstacle)))
    assert h_signature(loop, {"o": obstacle}) == (expected,)


def test_batched_matches_single():
    rng = np.random.default_rng(0)
    sk = Skeleton({"ring": RING["ring"], "square": SQUARE, "far": SQUARE + [3, 0, 0]})
    loops = [rng.normal(scale=0.7, size=(rng.integers(3, 25), 3)) for _ in range(50)]
    batch = h_signatures(loops, sk)
    assert batch.shape == (50, 3)
    assert batch.dtype == np.int64
    assert [tuple(row) for row in batch] == [h_signature(loop, sk) for loop in loops]
    assert (batch >= 0).all()


def test_bad_input():
    with pytest.raises(ValueError, match="loop: contains NaN"):
        h_signature([[0, 0, np.inf], [1, 0, 0], [0, 1, 0]], RING)
    with pytest.raises(ValueError, match=r"skeletons\['bad'\]: a closed loop needs"):
        h_signature(CIRCLE, {"bad": [[0, 0, 0], [1, 1, 1]]})
    with pytest.raises(ValueError, match="skeletons: expected a mapping"):
        h_signature(CIRCLE, [SQUARE])
    with pytest.raises(ValueError, match=r"loops\[1\]: expected shape"):
        h_signatures([CIRCLE, np.zeros((4, 2))], RING)
