from __future__ import annotations

import numpy as np
import pytest

from ropeplan.topology import GLSignature


def test_multiset_equality():
    a = GLSignature.from_elements([(1, 0, 0), (0, 0, 1)])
    b = GLSignature.from_elements([(0, 0, 1), (1, 0, 0)])
    c = GLSignature.from_elements([(1, 0, 0), (1, 0, 0), (0, 0, 1)])
    assert a == b
    assert hash(a) == hash(b)
    assert a != c
    assert len(c) == 3
    assert c.counts()[(1, 0, 0)] == 2
    assert {a, b, c} == {a, c}
    assert (1, 0, 0) in a


def test_loops_and_names_do_not_take_part_in_equality():
    loop = np.zeros((3, 3))
    with_loops = GLSignature([(1, 0)], loops=[loop], cycles=[("base", "left", "attach0")], skeleton_names=["a", "b"])
    assert with_loops == GLSignature.from_elements([(1, 0)])
    assert with_loops.loops[0].flags.writeable is False


def test_empty_signature():
    empty = GLSignature()
    assert len(empty) == 0
    assert empty == GLSignature.from_elements([])
    assert repr(empty) == "GLSignature({})"
    assert empty.describe() == "no grasp loop"


def test_unlinked_means_no_loop_links_an_obstacle_loop():
    assert GLSignature.from_elements([(0, 0, 0), (0, 0, 0)]).unlinked
    assert GLSignature().unlinked  # no grasp loop links nothing
    assert not GLSignature.from_elements([(0, 0, 0), (0, 1, 0)]).unlinked  # one linked loop is enough
    assert not GLSignature.from_elements([(2, 0)]).unlinked


def test_through_builds_threading_subgoals():
    names = ["loop1", "loop2", "loop3"]
    assert GLSignature.through(names, ["loop1", "loop2"]) == GLSignature.from_elements([(1, 1, 0)])
    assert GLSignature.through(names, []) == GLSignature.from_elements([(0, 0, 0)])
    with pytest.raises(ValueError, match=r"linked: unknown obstacle loops \['loop4'\]"):
        GLSignature.through(names, ["loop4"])


def test_repr_and_describe():
    sig = GLSignature(
        [(0, 1), (0, 1), (2, 0)],
        cycles=[("base", "a", "b"), ("base", "b", "c"), ("base", "c", "d")],
        skeleton_names=["hoop", "post"],
    )
    assert repr(sig) == "GLSignature({(0, 1) x2, (2, 0)})"
    assert sig.describe() == "base-a-b: post; base-b-c: post; base-c-d: hoop x2"


def test_json_round_trip():
    loops = [np.arange(9.0).reshape(3, 3), np.ones((4, 3))]
    sig = GLSignature(
        [(1, 0), (0, 0)],
        loops=loops,
        cycles=[("base", "l", "r"), ("base", "r", "attach0")],
        skeleton_names=["s1", "s2"],
    )
    back = GLSignature.from_json(sig.to_json(include_loops=True))
    assert back == sig
    assert back.cycles == sig.cycles
    assert back.skeleton_names == sig.skeleton_names
    assert back.loop_h == sig.loop_h
    np.testing.assert_array_equal(back.loops[0], loops[0])
    assert GLSignature.from_json(sig.to_json()).loops == ()


@pytest.mark.parametrize(
    ("elements", "message"),
    [
        ([(1, -1)], "expected non-negative integers"),
        ([(1, 0.5)], "expected non-negative integers"),
        ([(1, 0), (1,)], "all h-signatures must have the same length"),
        ([5], "expected a sequence of non-negative integers"),
        ([(True, 0)], "expected non-negative integers"),
    ],
)
def test_bad_elements(elements, message):
    with pytest.raises(ValueError, match=message):
        GLSignature.from_elements(elements)


def test_bad_json():
    with pytest.raises(ValueError, match="signature JSON: not valid JSON"):
        GLSignature.from_json("[")
    with pytest.raises(ValueError, match='expected an object with an "elements" list'):
        GLSignature.from_json("[]")
    with pytest.raises(ValueError, match="loop_h and elements disagree"):
        GLSignature.from_json('{"elements": [[1]], "loop_h": [[0]]}')
