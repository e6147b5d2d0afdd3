from __future__ import annotations

import numpy as np
import pytest

from ropeplan.topology import Skeleton, box_opening, frame, h_signature, rectangle, ring


def test_ring_geometry_is_deterministic():
    loop = ring(center=(1, 2, 3), normal=(0, 0, 2), radius=0.5, n=12)
    assert loop.shape == (12, 3)
    np.testing.assert_allclose(np.linalg.norm(loop - [1, 2, 3], axis=1), 0.5)
    np.testing.assert_allclose(loop[:, 2], 3.0)
    np.testing.assert_array_equal(loop, ring(center=(1, 2, 3), normal=(0, 0, 2), radius=0.5, n=12))


def test_rectangle_from_three_or_four_corners():
    four = rectangle([(0, 0, 0), (1, 0, 0), (1, 0, 2), (0, 0, 2)])
    three = rectangle([(0, 0, 0), (1, 0, 0), (1, 0, 2)])
    np.testing.assert_array_equal(four, three)
    with pytest.raises(ValueError, match="corners: expected 3 or 4 corners"):
        rectangle([(0, 0, 0), (1, 0, 0), (1, 0, 2), (0, 0, 2), (0, 0, 1)])


def test_frame_closes_through_the_wall():
    # A U-shaped bracket sticking out of the wall x = 0; a cable between bracket and wall links it.
    bracket = frame([(0, 0, 0), (0.2, 0, 0), (0.2, 0, 0.2), (0, 0, 0.2)])
    cable = np.array([[0.1, -1, 0.1], [0.1, 1, 0.1], [0.1, 1, 5], [0.1, -1, 5]])
    outside = cable + [0.3, 0, 0]
    assert h_signature(cable, {"bracket": bracket}) == (1,)
    assert h_signature(outside, {"bracket": bracket}) == (0,)


def test_box_opening_stands_upright():
    loop = box_opening(center=(0, 1, 0.5), normal=(0, 1, 0), width=0.4, height=0.2)
    np.testing.assert_allclose(loop[:, 1], 1.0)
    np.testing.assert_allclose(np.ptp(loop[:, 2]), 0.2)
    np.testing.assert_allclose(np.ptp(loop[:, 0]), 0.4)


def test_json_round_trip(tmp_path):
    sk = Skeleton(
        {
            "b": ring(center=(0, 0, 0), normal=(1, 0, 0), radius=0.3),
            "a": rectangle([(0, 0, 0), (1, 0, 0), (1, 1, 0)]),
        }
    )
    assert Skeleton.from_json(sk.to_json()) == sk
    path = tmp_path / "sk.json"
    sk.save(path)
    loaded = Skeleton.load(path)
    assert loaded == sk
    assert loaded.names == ("b", "a")


def test_closed_input_is_stored_without_repeat_and_read_only():
    square = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 0)]
    sk = Skeleton({"s": square})
    assert sk["s"].shape == (4, 3)
    with pytest.raises(ValueError, match="read-only"):
        sk["s"][0, 0] = 5.0


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: ring(center=(0, 0, 0), normal=(0, 0, 0), radius=1), "normal: must not be the zero vector"),
        (lambda: ring(center=(0, 0, 0), normal=(0, 0, 1), radius=-1), "radius: expected a positive number"),
        (lambda: ring(center=(0, 0), normal=(0, 0, 1), radius=1), r"center: expected shape \(3,\)"),
        (lambda: ring(center=(0, 0, 0), normal=(0, 0, 1), radius=1, n=2), "n: a ring needs at least 3"),
        (lambda: Skeleton({"": [(0, 0, 0), (1, 0, 0), (0, 1, 0)]}), "loop names must be non-empty strings"),
        (lambda: Skeleton([(0, 0, 0)]), "skeletons: expected a mapping"),
        (lambda: Skeleton.from_json("{"), "skeleton JSON: not valid JSON"),
        (lambda: Skeleton.from_json('{"x": 1}'), 'expected an object {"loops"'),
        (lambda: frame([(0, 0, 0), (1, 0, 0)]), "edges: expected at least 3 points"),
    ],
)
def test_bad_input(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_unknown_name_lists_the_known_ones():
    sk = Skeleton({"hoop": ring(center=(0, 0, 0), normal=(1, 0, 0), radius=0.3)})
    with pytest.raises(KeyError, match="no obstacle loop named 'loop'; loops are \\['hoop'\\]"):
        sk["loop"]


def test_a_plain_dict_is_validated_once_per_content_and_never_answers_for_stale_loops():
    from ropeplan.topology import h_signature
    from ropeplan.topology.skeleton import as_skeleton

    frame = np.array([[0.0, -0.5, -0.5], [0.0, 0.5, -0.5], [0.0, 0.5, 0.5], [0.0, -0.5, 0.5]])
    loops = {"frame": frame.copy()}
    through = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 2.0], [-1.0, 0.0, 2.0]])
    first = as_skeleton(loops)
    assert as_skeleton(loops) is first  # the same content: the cached Skeleton
    assert as_skeleton({"frame": frame.tolist()}) is first  # the same loops as lists
    assert h_signature(through, loops) == (1,)
    loops["frame"] += [0.0, 0.0, 3.0]  # moved in place, above the loop: the cache must not answer for the old one
    moved = as_skeleton(loops)
    assert moved is not first and np.array_equal(moved["frame"], frame + [0.0, 0.0, 3.0])
    assert h_signature(through, loops) == (0,)
    assert as_skeleton({"other": frame}) is not first  # names are part of the content
    with pytest.raises(ValueError, match="NaN"):
        as_skeleton({"frame": np.full((4, 3), np.nan)})
