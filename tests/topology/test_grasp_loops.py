from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ropeplan.topology import (
    GLSignature,
    GraspVertex,
    grasp_cycles,
    grasp_loop_graph,
    grasp_loop_signature,
    rope_point,
)
from ropeplan.topology.examples import example_states
from ropeplan.topology.grasp_loops import rope_between
from tests.shapes import rotation

pytestmark = pytest.mark.usefixtures("kernel")

STATES = example_states()
ZERO = (0,) * 8
RACK2_LEFT_FRONT = (0, 0, 0, 0, 1, 0, 1, 0)


def _inputs(name):
    return STATES[name].inputs()


@pytest.mark.parametrize(
    ("name", "elements", "cycles"),
    [
        ("tangled", [RACK2_LEFT_FRONT], [("base", "attach0", "right")]),
        ("untangled", [ZERO], [("base", "attach0", "right")]),
        ("two-grippers", [ZERO, RACK2_LEFT_FRONT], [("base", "attach0", "left"), ("base", "left", "right")]),
        ("collapse", [ZERO], [("base", "attach0", "left")]),
    ],
)
def test_example_states(name, elements, cycles):
    sig = STATES[name].signature()
    assert sig == GLSignature.from_elements(elements)
    assert list(sig.cycles) == cycles
    assert sig.skeleton_names[4] == "rack2_left"
    assert len(sig.loops) == len(elements)


def test_collapse_can_be_switched_off():
    sig = grasp_loop_signature(**_inputs("collapse"), collapse=False)
    assert sig == GLSignature.from_elements([ZERO, ZERO])
    assert ("base", "left", "right") in sig.cycles


def test_no_grasp_gives_the_empty_signature():
    inputs = _inputs("tangled")
    inputs["grasps"] = {}
    assert len(grasp_loop_signature(**inputs)) == 0
    inputs["attachments"] = ()
    inputs["base"] = None
    assert grasp_loop_signature(**inputs) == GLSignature()


def test_two_loops_through_the_same_obstacle_keep_multiplicity():
    # A vertical hoop; the rope goes up through it, comes back down outside, and up through it again.
    hoop = {"hoop": np.array([[-0.2, 1, 0.3], [0.2, 1, 0.3], [0.2, 1, 0.7], [-0.2, 1, 0.7]], float)}
    rope = np.array([[0, 1.5, 0.5], [0, 0.5, 0.5], [0, 0.5, 1.2], [0, 1.5, 1.2], [0, 1.5, 0.45], [0, 0.5, 0.45]])
    arm = np.array([[0, 0, 0], [0, 0.3, 0.5]])
    sig = grasp_loop_signature(
        rope=rope,
        grasps={"left": 0.2, "right": 1.0},
        arm_paths={"left": arm, "right": arm},
        skeletons=hoop,
        attachments=(0.0,),
        base=(0, 0, 0),
    )
    assert sig == GLSignature.from_elements([(1,), (1,)])
    assert len(sig) == 2


def test_graph_matches_the_papers_figure():
    # g1 and g2 adjacent, g2 and a1 adjacent, g1 and a1 not (the paper's Fig. 3).
    vertices = [
        GraspVertex("g1", "gripper", 0.2),
        GraspVertex("g2", "gripper", 0.5),
        GraspVertex("a1", "attach", 0.9),
    ]
    graph = grasp_loop_graph(vertices)
    assert set(map(frozenset, graph.edges)) == {
        frozenset(e) for e in [("base", "g1"), ("base", "g2"), ("base", "a1"), ("g1", "g2"), ("g2", "a1")]
    }
    assert grasp_cycles(graph) == [("base", "g1", "g2"), ("base", "g2", "a1")]


@given(
    locs=st.lists(st.floats(0, 1), min_size=1, max_size=6),
    kinds=st.lists(st.booleans(), min_size=6, max_size=6),
)
def test_cycles_equal_networkx_simple_cycles(locs, kinds):
    pairs = zip(locs, kinds[: len(locs)], strict=True)
    vertices = [GraspVertex(f"v{i}", "gripper" if kind else "attach", loc) for i, (loc, kind) in enumerate(pairs)]
    graph = grasp_loop_graph(vertices)
    expected = set()
    for cycle in nx.simple_cycles(graph, length_bound=3):
        kinds_in = {graph.nodes[n]["kind"] for n in cycle}
        if len(cycle) == 3 and "base" in cycle and "gripper" in kinds_in:
            expected.add(frozenset(cycle))
    assert {frozenset(c) for c in grasp_cycles(graph)} == expected


def test_fan_graph_worst_case_has_n_minus_one_loops():
    # The paper: n_a grippers/attach points on the DOO make a fan graph with n_a - 1 grasp loops.
    vertices = [GraspVertex(f"g{i}", "gripper", i / 5) for i in range(5)] + [GraspVertex("a", "attach", 1.0)]
    assert len(grasp_cycles(grasp_loop_graph(vertices))) == 5


@given(
    angle=st.floats(-np.pi, np.pi),
    shift=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-2, 2)),
    name=st.sampled_from(sorted(STATES)),
)
def test_invariant_under_rigid_motion_about_vertical(angle, shift, name):
    rot = rotation((angle, 0.0, 0.0))
    s = STATES[name]

    def move(p):
        return np.asarray(p) @ rot.T + shift

    moved = grasp_loop_signature(
        rope=move(s.rope),
        grasps=s.grasps,
        arm_paths={k: move(v) for k, v in s.arm_paths.items()},
        skeletons={k: move(v) for k, v in s.skeletons.items()},
        attachments=s.attachments,
        base=move(s.base),
    )
    assert moved == s.signature()


def test_deterministic():
    a, b = STATES["two-grippers"].signature(), STATES["two-grippers"].signature()
    assert a == b
    assert a.cycles == b.cycles
    for la, lb in zip(a.loops, b.loops, strict=True):
        np.testing.assert_array_equal(la, lb)


def test_rope_point_and_between():
    rope = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float)
    np.testing.assert_allclose(rope_point(rope, 0.25), [0.5, 0, 0])
    np.testing.assert_allclose(rope_point(rope, 1.0), [2, 0, 0])
    np.testing.assert_allclose(rope_between(rope, 0.25, 1.0), [[0.5, 0, 0], [1, 0, 0], [2, 0, 0]])
    np.testing.assert_allclose(rope_between(rope, 1.0, 0.25), [[2, 0, 0], [1, 0, 0], [0.5, 0, 0]])
    np.testing.assert_allclose(rope_between(rope, 0.5, 0.5), [[1, 0, 0], [1, 0, 0]])


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"rope": np.full((5, 3), np.nan)}, "rope: contains NaN"),
        ({"rope": np.zeros((1, 3))}, "rope: expected at least 2 points"),
        ({"grasps": {"right": 1.5}}, r"grasps\['right'\]: expected a rope location in \[0, 1\]"),
        ({"grasps": {"right": float("nan")}}, r"grasps\['right'\]: expected a rope location"),
        ({"grasps": {"left": 0.5}}, "arm_paths: grasping gripper 'left' has no arm path"),
        ({"grasps": {"base": 0.5}}, "collides with a vertex name"),
        ({"attachments": (2.0,)}, r"attachments\[0\]: expected a rope location"),
        ({"arm_paths": {"right": np.zeros((3, 2))}}, r"arm_paths\['right'\]: expected shape \(N, 3\)"),
        ({"base": (0, 0)}, r"base: expected shape \(3,\)"),
        ({"grasps": [("right", 1.0)]}, "grasps: expected a mapping"),
        ({"attach_depth": 0.0}, "attach_depth: expected a positive number"),
    ],
)
def test_bad_input(change, message):
    inputs = {**_inputs("tangled"), **change}
    with pytest.raises(ValueError, match=message):
        grasp_loop_signature(**inputs)
