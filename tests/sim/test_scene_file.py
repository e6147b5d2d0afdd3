"""Scenes from files: the example scene reads, computes its skeleton, generates and solves; bad files are refused
naming the field."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from ropeplan.sim import make_trial
from ropeplan.sim.obstacle_loops import world_skeleton
from ropeplan.sim.scene_file import FileScene, SceneFileError, load_scene_file, threading_oriented
from ropeplan.topology import GLSignature, Skeleton
from ropeplan.topology.field import biot_savart_field

EXAMPLE = Path(__file__).parents[2] / "examples" / "scenes" / "hose_gate.toml"
HOOPS = EXAMPLE.with_name("cable_hoops.toml")


def test_the_example_scene_reads_with_its_skeleton_computed_through_the_gate_and_the_floor():
    scene = load_scene_file(EXAMPLE)
    assert isinstance(scene, FileScene) and scene.task == "point_reaching" and scene.name == "hose_gate"
    assert list(scene.skeleton()) == ["pillar_a+beam+pillar_b+floor"]
    assert scene.rope.length == 1.4 and scene.rope.n_segments == 14
    assert scene.start_linked == ("pillar_a+beam+pillar_b+floor",)


def test_a_trial_of_the_example_starts_threaded_through_the_gate_and_the_world_has_the_files_bodies():
    trial = make_trial(load_scene_file(EXAMPLE), 0)
    assert trial.signature.elements == ((1,),)
    names = {trial.world.model.body(b).name for b in range(trial.world.model.nbody)}
    assert {"pillar_a", "pillar_b", "beam", "stand"} <= names
    # the randomised pillar moved, and the skeleton follows it: computed from the world's own geoms, the same loop
    assert trial.scene.body_offsets[0][0] == "pillar_b" and trial.scene.body_offsets[0][1] != (0.0, 0.0, 0.0)
    assert [loop.name for loop in world_skeleton(trial.world).loops] == list(trial.world.skeleton)


def test_the_example_is_solved_end_to_end_by_the_signature_method():
    from ropeplan.tasks.experiment import TrialSpec, run_experiment

    record = run_experiment(TrialSpec("point_reaching", "signature", 0, scene_file=str(EXAMPLE)))
    assert record.success and record.reason == "reached"
    assert record.config["scene_file"] == str(EXAMPLE)


def _edited(tmp_path: Path, old: str, new: str, example: Path = EXAMPLE) -> Path:
    """A copy of ``example`` (with its MJCF) in ``tmp_path`` as scene.toml, ``old`` replaced by ``new``."""
    shutil.copy(example.with_suffix(".xml"), tmp_path / example.with_suffix(".xml").name)
    text = example.read_text()
    assert old in text
    path = tmp_path / "scene.toml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("tool = [0.1, 0.35, 0.1]", "tool = [0.1, 0.35]", "start.tool: expected 3 numbers"),
        ("tool = [0.1, 0.35, 0.1]", 'tool = [0.1, "a", 0.1]', "start.tool: expected a finite number"),
        ("radius = 0.05", "radius = 2.0", "goal.radius: expected a number in (0, 0.5] m"),
        ("loc = 1.0", "loc = 1.5", "start.loc: expected a loc in [0, 1]"),
        ('gripper = "right"', 'gripper = "middle"', "start.gripper: expected 'left' or 'right'"),
        ("n_segments = 14", "n_segments = 1", "rope.n_segments: a rope needs at least 2 segments"),
        ("mass = 0.5", "weight = 0.5", "rope.weight: unknown field"),
        ('task = "point_reaching"', 'task = "pouring"', "task: expected one of ['point_reaching', 'threading']"),
        ('task = "point_reaching"', 'task = "threading"', "goal.through: missing"),
        ("keypoint_loc = 1.0", 'keypoint_loc = 1.0\nthrough = ["pillar_a+beam+pillar_b+floor"]', "goal.through: only"),
        ('obstacles = "hose_gate.xml"', 'obstacles = "missing.xml"', "obstacles: cannot read"),
        ("[attach]\npoint = [-0.78, 0.85, 0.08]", "[attach]", "attach.point: missing"),
        ("point = [-0.78, 0.85, 0.08]", "point = [-0.78, 0.85, -3.0]", "attach.point: expected a point"),
        ('linked = ["pillar_a+beam+pillar_b+floor"]', 'linked = ["gate"]', "start.linked: no obstacle loop named"),
        ("pillar_b = [0.02, 0.0, 0.0]", "pillar_c = [0.02, 0.0, 0.0]", "randomize.bodies.pillar_c: no such body"),
        ("goal = [0.03, 0.03, 0.02]", "goal = [-0.03, 0.03, 0.02]", "randomize.goal: expected non-negative"),
        ("max_iterations = 120", "max_iterations = 120\ncolour = 1", "colour: unknown field"),
        ("max_iterations = 120", "max_iterations = [", "not valid TOML"),
    ],
)
def test_a_bad_scene_file_is_refused_naming_the_file_and_the_field(tmp_path, old, new, message):
    with pytest.raises(SceneFileError) as info:
        load_scene_file(_edited(tmp_path, old, new))
    assert str(info.value).startswith("scene.toml: ")
    assert message in str(info.value)


def test_given_skeleton_loops_replace_the_computed_ones(tmp_path):
    path = _edited(
        tmp_path,
        'linked = ["pillar_a+beam+pillar_b+floor"]',
        "[skeleton]\nloops = { gate = [[-0.52, 0.62, -0.45], [-0.52, 0.62, 0.38], [-0.08, 0.62, 0.38], "
        "[-0.08, 0.62, -0.45]] }",
    )
    assert list(load_scene_file(path).skeleton()) == ["gate"]
    with pytest.raises(SceneFileError, match="cannot read the scene file"):
        load_scene_file(tmp_path / "nothing.toml")


def test_the_threading_example_reads_with_a_loop_per_hoop_and_the_subgoals_in_its_order():
    scene = load_scene_file(HOOPS)
    assert scene.task == "threading" and scene.threading_order == ("hoop_a", "hoop_b")
    assert list(scene.skeleton()) == ["hoop_a", "hoop_b"]  # the posts touch the hoops but close no handle
    assert scene.subgoals() == (GLSignature([[1, 0]]), GLSignature([[1, 1]]))
    with pytest.raises(ValueError, match="a point_reaching scene has no threading subgoals"):
        load_scene_file(EXAMPLE).subgoals()


@pytest.mark.parametrize(
    ("new", "message"),
    [
        ('through = ["hoop_a", "hoop_c"]', "goal.through: no obstacle loop named 'hoop_c'; the skeleton's loops are"),
        ('through = ["hoop_a", "hoop_a"]', "goal.through: expected distinct obstacle loop names"),
        ("through = []", "goal.through: expected distinct obstacle loop names, at least one"),
        ('through = "hoop_a"', "goal.through: expected a list"),
    ],
)
def test_a_bad_threading_order_is_refused_naming_goal_through(tmp_path, new, message):
    with pytest.raises(SceneFileError, match=r"^scene\.toml: ") as info:
        load_scene_file(_edited(tmp_path, 'through = ["hoop_a", "hoop_b"]', new, HOOPS))
    assert message in str(info.value)


def _square(x: float) -> np.ndarray:
    """A 0.2 m square loop in the plane x = ``x``, centred at (x, 0, 0) (closure implied)."""
    return np.array([[x, -0.1, -0.1], [x, 0.1, -0.1], [x, 0.1, 0.1], [x, -0.1, 0.1]])


def test_threading_loops_are_oriented_so_the_field_points_from_the_attachment_towards_the_goal():
    # two loops in the planes x = 0.3 and x = 0; the cable comes from x = 1 and goes to x = -1, so both fields must
    # point along -x. The corners (y, z) run counter-clockwise seen from +x: the field at the centre points +x
    # (right-hand rule), so loop "a" must be reversed and loop "b", given the other way round, kept.
    a, b = _square(0.3), _square(0.0)[::-1]
    assert biot_savart_field(a, np.array([[0.3, 0.0, 0.0]]))[0][0] > 0
    assert biot_savart_field(b, np.array([[0.0, 0.0, 0.0]]))[0][0] < 0
    oriented = threading_oriented(Skeleton({"a": a, "b": b, "c": _square(-0.5)}), ("a", "b"), (1, 0, 0), (-1, 0, 0))
    assert np.array_equal(oriented["a"], a[::-1]) and np.array_equal(oriented["b"], b)
    assert np.array_equal(oriented["c"], _square(-0.5))  # not threaded: as it was
    for name, x in (("a", 0.3), ("b", 0.0)):
        field = biot_savart_field(oriented[name], np.array([[x, 0.0, 0.0]]))[0]
        assert field[0] < 0 and abs(field[0]) > 10 * np.abs(field[1:]).max()


def test_a_way_through_a_loop_in_its_own_plane_is_refused():
    with pytest.raises(ValueError, match=r"goal\.through: the way through 'a' .* runs almost in the loop's plane"):
        threading_oriented(Skeleton({"a": _square(0.0)}), ("a",), (0, -1, 0), (0, 1, 0))
    with pytest.raises(ValueError, match=r"goal\.through: this trial's skeleton has no loop named 'b'"):
        threading_oriented(Skeleton({"a": _square(0.0)}), ("b",), (1, 0, 0), (-1, 0, 0))


def test_the_threading_task_refuses_a_scene_without_loops_to_thread():
    from ropeplan.tasks.threading import THREADING_METHODS, threading

    world = make_trial(load_scene_file(EXAMPLE), 0).world
    with pytest.raises(ValueError, match="the threading task needs a threading scene"):
        threading(world, method=THREADING_METHODS["signature"], seed=0)


@pytest.mark.slow
def test_the_threading_example_is_threaded_through_both_hoops_and_reaches_the_goal():
    # measured: seed 0 threads hoop A at iteration 47 and hoop B at 101 and reaches the goal at 111 (3 grasp changes)
    from ropeplan.tasks.experiment import TrialSpec, run_experiment

    record = run_experiment(TrialSpec("threading", "signature", 0, scene_file=str(HOOPS)))
    assert record.success and record.reason == "reached"
    assert [m["fixture"] for m in record.milestones] == ["hoop_a", "hoop_b"]
    assert record.signatures[-1] == [[1, 1]]
