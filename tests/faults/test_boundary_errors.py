"""Where the documentation promises a ValueError for a bad argument, a wrongly typed one gives a ValueError too
(naming the argument), never a TypeError or OverflowError from deep inside."""

from __future__ import annotations

import numpy as np
import pytest

from ropeplan.topology import (
    GLSignature,
    grasp_loop_signature,
    h_integral_quadrature,
    h_signatures,
    linking_number,
    linking_numbers,
    ring,
)
from ropeplan.topology.examples import example_states
from tests.shapes import circle

LOOP = circle((0, 0, 0), 1.0, "xy", n=12)


@pytest.mark.parametrize("attachments", [0.0, None, np.float64(0.0), np.array(0.0), "0", {"attach0": 0.0}])
def test_attachments_must_be_a_sequence_of_locs(attachments):
    s = example_states()["tangled"]
    with pytest.raises(ValueError, match="attachments: expected a sequence of locs in"):
        grasp_loop_signature(
            rope=s.rope, grasps=s.grasps, arm_paths=s.arm_paths, skeletons=s.skeletons, attachments=attachments
        )


@pytest.mark.parametrize("value", [0.0, None, True, np.array(0.0)])
def test_sequences_of_loops_must_be_sequences(value):
    with pytest.raises(ValueError, match="loops: expected a sequence of"):
        linking_numbers(value, [LOOP])
    with pytest.raises(ValueError, match="others: expected a sequence of"):
        linking_numbers([LOOP], value)
    with pytest.raises(ValueError, match="loops: expected a sequence of"):
        h_signatures(value, {"hoop": LOOP})


@pytest.mark.parametrize("n", [None, [16], {"n": 16}, "many"])
def test_counts_must_be_integers(n):
    with pytest.raises(ValueError, match="n: expected an integer"):
        ring(center=(0, 0, 0), normal=(0, 0, 1), radius=1.0, n=n)
    with pytest.raises(ValueError, match="n: expected an integer"):
        h_integral_quadrature([[0, 0, -1], [0, 0, 1]], LOOP, n=n)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: GLSignature(None), "loop_h: expected a sequence of h-signatures"),
        (lambda: GLSignature.from_elements(3), "elements: expected a sequence of h-signatures"),
        (lambda: GLSignature([(1,)], cycles=5), "cycles: expected"),
        (lambda: GLSignature([(1,)], cycles=[7]), r"cycles\[0\]: expected"),
        (lambda: GLSignature.through(["a"], None), "linked: expected a sequence of obstacle loop names"),
        (lambda: GLSignature.through(3, []), "skeleton_names: expected a sequence"),
        (lambda: GLSignature.from_json('{"elements": 5}'), "elements: expected a sequence of h-signatures"),
        (lambda: GLSignature.from_json('{"elements": [1, 2]}'), r"elements\[0\]: expected a sequence"),
        (lambda: GLSignature.from_json('{"elements": [[1]], "loop_h": 7}'), "loop_h: expected a sequence"),
    ],
)
def test_signature_values_of_the_wrong_type(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_numbers_too_large_for_a_float_are_value_errors():
    with pytest.raises(ValueError, match="a: expected an"):
        linking_number([[10**400, 0, 0], [0, 1, 0], [0, 0, 1]], LOOP)
    with pytest.raises(ValueError, match="radius: expected a positive number"):
        ring(center=(0, 0, 0), normal=(0, 0, 1), radius=10**400)
    s = example_states()["tangled"]
    with pytest.raises(ValueError, match=r"grasps\['right'\]: expected a rope location"):
        grasp_loop_signature(rope=s.rope, grasps={"right": 10**400}, arm_paths=s.arm_paths, skeletons=s.skeletons)
