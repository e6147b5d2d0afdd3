"""Scenes from files: the example scene reads, computes its skeleton, generates and solves; bad files are refused
naming the field."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from ropeplan.sim import make_trial
from ropeplan.sim.obstacle_loops import world_skeleton
from ropeplan.sim.scene_file import FileScene, SceneFileError, load_scene_file

EXAMPLE = Path(__file__).parents[2] / "examples" / "scenes" / "hose_gate.toml"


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
    from ropeplan.tasks.experiment import ExperimentSpec, run_experiment

    record = run_experiment(ExperimentSpec("point_reaching", "signature", 0, scene_file=str(EXAMPLE)))
    assert record.success and record.reason == "reached"
    assert record.config["scene_file"] == str(EXAMPLE)


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    shutil.copy(EXAMPLE.with_suffix(".xml"), tmp_path / "hose_gate.xml")
    text = EXAMPLE.read_text()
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
        ('task = "point_reaching"', 'task = "threading"', "task: expected one of ['point_reaching']"),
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
