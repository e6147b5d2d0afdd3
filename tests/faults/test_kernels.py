"""Kernels for any input: bounded memory, any units, close and touching curves, both kernels alike."""

from __future__ import annotations

import importlib
import pickle
import tracemalloc

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ropeplan.topology import biot_savart_field, grasp_loop_signature, h_signature, h_signatures, linking_numbers
from ropeplan.topology.examples import example_states
from ropeplan.topology.linking import _numba_kernel, linking_number, use_kernel
from tests.shapes import circle, rotation, torus_link

HOPF_A = circle((0, 0, 0), 1.0, "xy", n=40)
HOPF_B = circle((1, 0, 0), 1.0, "xz", n=40)
SQUARE = np.array([[0, -0.5, -0.5], [0, 0.5, -0.5], [0, 0.5, 0.5], [0, -0.5, 0.5]], float)
needs_numba = pytest.mark.skipif(_numba_kernel() is None, reason="numba not installed")


def through_square(gap: float, y0: float = 0.0, theta: float = 0.0) -> np.ndarray:
    """A rectangle whose bottom edge crosses the plane of SQUARE at (0, y0, 0.5 - gap), heading (cos, sin, 0):
    it links SQUARE once when 0 < gap and |y0| < 0.5, and passes |gap| from the square's top edge."""
    c = np.array([0.0, y0, 0.5 - gap])
    d = np.array([np.cos(theta), np.sin(theta), 0.0])
    p0, p1 = c - 1.3 * d, c + 0.9 * d
    return np.array([p0, p1, p1 + [0, 0, 2.5], p0 + [0, 0, 2.5]])


@pytest.mark.parametrize("scale", [1e100, 1e-100, 1e300, 1e-300])
def test_units_do_not_change_linking_numbers(kernel, scale):
    # 1e100 used to overflow to NaN (an h-signature of -2**63), 1e-100 to underflow to 0
    assert abs(linking_number(HOPF_A * scale, HOPF_B * scale)) == pytest.approx(1.0, abs=1e-9)
    a, b = torus_link(3, n=120)
    np.testing.assert_allclose(np.abs(linking_numbers([a * scale], [b * scale])), [[3.0]], atol=1e-9)
    assert h_signature(HOPF_A * scale, {"b": HOPF_B * scale}) == (1,)
    assert h_signatures([HOPF_A * scale, HOPF_A * scale + 5 * scale], {"b": HOPF_B * scale}).tolist() == [[1], [0]]


def test_units_and_translation_do_not_change_a_signature(kernel):
    s = example_states()["tangled"]
    expected = s.signature()
    for scale, shift in ((1e100, 0.0), (1e-100, 0.0), (1.0, 1e6)):

        def move(x, scale=scale, shift=shift):
            return np.asarray(x) * scale + shift

        sig = grasp_loop_signature(
            rope=move(s.rope),
            grasps=s.grasps,
            arm_paths={k: move(v) for k, v in s.arm_paths.items()},
            skeletons={k: move(v) for k, v in s.skeletons.items()},
            attachments=s.attachments,
            base=move(s.base),
            attach_depth=scale,
        )
        assert sig == expected, (scale, shift)


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.3, 0.2, 0.1)])
def test_a_2nm_obstacle_loop_is_threaded_once(kernel, offset):
    # a 1 m path through a ring of radius 1 nm (it passes 1e-9 of the path's length from every vertex): the kernels
    # used to give 4 (numpy) and 0 (numba); the fan from the closest point resolves it to about 1e-7
    rot = rotation((0.4, -0.3, 1.1))
    ring = circle((0, 0, 0), 1e-9, "yz", n=8) @ rot.T + offset
    path = np.array([[-1, 0, 0], [1, 0, 0], [1, 0, 3], [-1, 0, 3]], float) @ rot.T + offset
    assert abs(linking_number(path, ring)) == pytest.approx(1.0, abs=1e-6)
    assert abs(linking_number(ring, path)) == pytest.approx(1.0, abs=1e-6)
    assert h_signature(path, {"nano": ring}) == (1,)


@needs_numba
def test_both_kernels_agree_on_close_and_extreme_inputs():
    from ropeplan.topology.linking import LoopPack, closed_path, path_sums

    nano = circle((0, 0, 0), 1e-9, "yz", n=8)
    paths = [closed_path(np.array([[-1, 0, 0], [1, 0, 0], [1, 0, 3], [-1, 0, 3]], float))]
    paths += [closed_path(through_square(gap, y0, 0.7)) for gap in (1e-9, -1e-9, 1e-6) for y0 in (0.0, 0.4999, 0.5001)]
    paths.append(closed_path(np.array([[0, 0.5 + 1e-7, 0.5 + 1e-7], [0, 1, 1], [0, 1, 2]], float)))  # by a corner
    paths.append(np.array([[0.0, -2.0, 0.0], [1e-3, 2.0, 1e-9]]))  # an open path past the nano ring's plane
    pack = LoopPack.from_loops([SQUARE, nano])
    with use_kernel("numpy"):
        ref = path_sums(paths, pack)
        big = path_sums([p * 1e200 for p in paths], LoopPack.from_loops([SQUARE * 1e200, nano * 1e200]))
    with use_kernel("numba"):
        fast = path_sums(paths, pack)
    np.testing.assert_allclose(fast, ref, atol=1e-6)
    np.testing.assert_allclose(big, ref, atol=1e-6)
    assert abs(ref[0, 1]) == pytest.approx(1.0, abs=1e-6)


TOUCHING = {
    "a vertex on a vertex": np.array([[0, 0.5, 0.5], [1, 1, 2], [-1, 1, 2]], float),
    "a vertex on an edge": np.array([[0, 0.0, 0.5], [1, 1, 2], [-1, 1, 2]], float),
    "a repeated vertex on an edge": np.array([[0, 0.0, 0.5], [0, 0.0, 0.5], [1, 1, 2], [-1, 1, 2]], float),
    "crossing edges": through_square(0.0, 0.1, 0.3),
    "edges 1e-12 apart": through_square(1e-12, -0.2, -0.5),
    "overlapping collinear edges": np.array([[0, -0.2, 0.5], [0, 0.2, 0.5], [0, 0.2, 2], [0, -0.2, 2]], float),
    "parallel edges 1e-12 apart": np.array([[0, -0.2, 0.5 + 1e-12], [0, 0.2, 0.5 + 1e-12], [0, 0.2, 2], [0, -0.2, 2]]),
}


@pytest.mark.parametrize("name", list(TOUCHING))
def test_touching_curves_are_reported_not_rounded(kernel, name):
    with pytest.raises(ValueError, match=r"^a and b pass within \S+ of each other, closer than 1e-10 times") as exc:
        linking_number(TOUCHING[name], SQUARE)
    assert exc.value.distance < 1e-10 * exc.value.magnitude
    with pytest.raises(ValueError, match="loops\\[1\\] and others\\[0\\] pass within"):
        linking_numbers([HOPF_A + 9, TOUCHING[name]], [SQUARE])
    with pytest.raises(ValueError, match="loop and obstacle loop 'square' pass within"):
        h_signature(TOUCHING[name], {"square": SQUARE})


@given(
    angles=st.tuples(*[st.floats(-np.pi, np.pi)] * 3),
    shift=st.tuples(*[st.floats(-3, 3)] * 3),
    y0=st.floats(-0.49, 0.49),
    theta=st.floats(-1.2, 1.2),
)
def test_the_touch_tolerance_holds_under_rigid_motion(kernel, angles, shift, y0, theta):
    # for any pose: 1e-12 of the coordinates apart is a touch; 1e-8 apart is resolved, linked on one side only
    rot = rotation(angles)
    square = SQUARE @ rot.T + shift
    with pytest.raises(ValueError, match="pass within"):
        linking_number(through_square(1e-12, y0, theta) @ rot.T + shift, square)
    assert abs(linking_number(through_square(1e-8, y0, theta) @ rot.T + shift, square)) == pytest.approx(1, abs=1e-4)
    assert linking_number(through_square(-1e-8, y0, theta) @ rot.T + shift, square) == pytest.approx(0, abs=1e-4)


def test_a_grasp_loop_that_touches_an_obstacle_loop_is_named():
    s = example_states()["tangled"]
    touching = {**s.skeletons, "pin": np.array([s.rope[5], s.rope[5] + [0.1, 0, 0], s.rope[5] + [0, 0, 0.1]])}
    with pytest.raises(ValueError, match="grasp loop base-attach0-right and obstacle loop 'pin' pass within 0 "):
        grasp_loop_signature(
            rope=s.rope,
            grasps=s.grasps,
            arm_paths=s.arm_paths,
            skeletons=touching,
            attachments=s.attachments,
            base=s.base,
        )


def test_a_linking_number_that_is_not_an_integer_is_not_rounded(monkeypatch):
    # a kernel result off an integer means the configuration was not resolved: no h-signature rather than a guess
    module = importlib.import_module("ropeplan.topology.h_signature")  # the package's name is the function
    monkeypatch.setattr(module, "path_sums", lambda paths, cols: np.full((len(paths), cols.n_loops), 0.5))
    with pytest.raises(ValueError, match=r"loop: its linking number with obstacle loop 'b' came out as 0\.5, not an"):
        h_signature(HOPF_A, {"b": HOPF_B})
    monkeypatch.setattr(module, "path_sums", lambda paths, cols: np.full((len(paths), cols.n_loops), np.nan))
    with pytest.raises(ValueError, match="came out as nan"):
        h_signatures([HOPF_A], {"b": HOPF_B})


def test_the_touch_error_survives_a_process_boundary():
    with pytest.raises(ValueError) as exc:
        linking_number(TOUCHING["crossing edges"], SQUARE)
    copy = pickle.loads(pickle.dumps(exc.value))
    assert type(copy) is type(exc.value) and str(copy) == str(exc.value) and copy.distance == exc.value.distance


def test_numpy_kernel_memory_is_bounded_for_long_loops():
    # two 1000-point loops used to allocate their 10^6 pairs at once (130 MiB); blocks of 32,768 pairs need ~5 MiB
    a = circle((0, 0, 0), 1.0, "xy", n=1000)
    b = circle((1, 0, 0), 1.0, "xz", n=1000)
    with use_kernel("numpy"):
        tracemalloc.start()
        try:
            lk = linking_number(a, b)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
    assert abs(lk) == pytest.approx(1.0, abs=1e-9)
    assert peak < 16 * 2**20


@pytest.mark.parametrize("scale", [1e100, 1e-100])
def test_the_field_does_not_depend_on_units(scale):
    # B is 1 / length: scaled coordinates give the field divided by the scale (it used to overflow or underflow to 0)
    loop = circle((0, 0, 0), 1.0, "xy", n=16)
    points = np.array([[0.2, 0.1, 0.3], [1.5, 0.0, -0.2]])
    expected = biot_savart_field(loop, points)
    np.testing.assert_allclose(biot_savart_field(loop * scale, points * scale) * scale, expected, rtol=1e-9, atol=1e-12)


_LONG_LOOPS_CHILD = """
import resource, sys
import numpy as np
from ropeplan.topology.linking import current_kernel, linking_number
n = int(sys.argv[1])
t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
a = np.stack([np.cos(t), np.sin(t), np.zeros(n)], axis=1)
b = np.stack([1 + np.cos(t), np.zeros(n), np.sin(t)], axis=1)
print(current_kernel(), repr(linking_number(a, b)), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
"""


@pytest.mark.slow
def test_two_long_loops_stay_far_under_a_gigabyte_and_both_kernels_agree():
    # 20,000 points each: 4 * 10^8 segment pairs (the unblocked kernel asked for 3 GiB of pairs here; ~35 s of numpy);
    # benchmarks/kernel_memory.py runs the 100,000 points (29 MiB traced, 124 MiB resident, about 15 min)
    import os
    import subprocess
    import sys

    n = 20_000
    results = {}
    for kernel in ("numpy", "numba"):
        if kernel == "numba" and importlib.util.find_spec("numba") is None:
            continue
        env = {**os.environ, "ROPEPLAN_KERNEL": kernel, "OPENBLAS_NUM_THREADS": "1"}
        out = subprocess.run(
            [sys.executable, "-c", _LONG_LOOPS_CHILD, str(n)], capture_output=True, text=True, check=True, env=env
        ).stdout.split()
        assert out[0] == kernel
        results[kernel] = (float(out[1]), int(out[2]))
    lk, resident = results["numpy"]
    assert lk == pytest.approx(-1.0, abs=1e-9)  # two circles through each other's centres link once
    assert resident < 2**30  # the whole process, interpreter and numpy included
    if "numba" in results:
        assert results["numba"][0] == pytest.approx(lk, abs=1e-9)
