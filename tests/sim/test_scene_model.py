"""Scenes from whole MJCF models (``obstacles = {file = ..., body = ...}``): a lab's scene with includes, default
classes, textured materials, a mesh, compiler settings, a robot, a floor, lights and cameras gives the obstacles of
one body's subtree, the same as the bare file of that rack; what is not obstacles is left out, and bad references
are refused naming the file, the element and what to do."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from ropeplan.cli import main
from ropeplan.sim import make_trial
from ropeplan.sim.scene_file import SceneFileError, load_scene_file

LAB = Path(__file__).parent / "data" / "lab_scene"
SCENE = LAB / "lab.toml"
TABLE = 'obstacles = { file = "lab_scene.xml", body = "rack" }'
LOOP = "post_left+crossbar+post_right+floor"


def _lab_copy(tmp_path: Path, old: str = TABLE, new: str = TABLE, **edits: tuple[str, str]) -> Path:
    """A copy of the lab's folder in ``tmp_path``, its scene file as scene.toml with ``old`` replaced by ``new`` and
    each of its MJCF files ``name=(old, new)`` edited; returns scene.toml."""
    folder = tmp_path / "lab"
    shutil.copytree(LAB, folder)
    for name, (before, after) in edits.items():
        xml = folder / f"{name}.xml"
        assert before in xml.read_text()
        xml.write_text(xml.read_text().replace(before, after))
    text = SCENE.read_text()
    assert old in text
    path = folder / "scene.toml"
    path.write_text(text.replace(old, new))
    return path


def test_the_whole_models_rack_has_the_skeleton_of_the_bare_rack_file(tmp_path):
    whole = load_scene_file(SCENE)
    bare = load_scene_file(_lab_copy(tmp_path, TABLE, 'obstacles = "rack_bare.xml"'))
    assert whole.model_body == "rack" and bare.model_body == ""
    a, b = whole.skeleton(), bare.skeleton()
    assert list(a) == list(b) == [LOOP]
    for name in a:
        assert np.asarray(a[name]).shape == np.asarray(b[name]).shape
        np.testing.assert_allclose(a[name], b[name], atol=1e-6)
    # the gate stands where the model puts it: the cell's offset, a frame and the rack's own turn (in radians)
    np.testing.assert_allclose(np.asarray(a[LOOP])[:, :2].min(axis=0), [-0.52, 0.62], atol=1e-6)
    assert whole.start_linked == (LOOP,)


def test_a_placed_model_puts_its_obstacles_and_their_loops_where_its_frame_is_moved_and_turned(tmp_path):
    import mujoco

    placed = 'obstacles = { file = "lab_scene.xml", body = "rack", pos = [0.03, -0.02, 0.0], yaw = 10 }'
    moved = load_scene_file(_lab_copy(tmp_path, TABLE, placed))
    assert moved.model_place == (0.03, -0.02, 0.0, 10.0)
    # the model's frame turned 10 degrees about the vertical through its origin, then moved: every geom with it
    c, s = np.cos(np.radians(10.0)), np.sin(np.radians(10.0))
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    models = [scene.obstacles_spec().compile() for scene in (load_scene_file(SCENE), moved)]
    datas = [mujoco.MjData(m) for m in models]
    for m, d in zip(models, datas, strict=True):
        mujoco.mj_kinematics(m, d)
    assert models[1].ngeom == models[0].ngeom > 0
    np.testing.assert_allclose(datas[1].geom_xpos, datas[0].geom_xpos @ turn.T + [0.03, -0.02, 0.0], atol=1e-9)
    np.testing.assert_allclose(datas[1].geom_xmat.reshape(-1, 3, 3), turn @ datas[0].geom_xmat.reshape(-1, 3, 3))
    # the gate's loop goes with it (computed from the moved geoms; its bottom closes along the world's floor)
    a, b = load_scene_file(SCENE).skeleton()[LOOP], moved.skeleton()[LOOP]
    np.testing.assert_allclose(b, np.asarray(a) @ turn.T + [0.03, -0.02, 0.0], atol=1e-3)


@pytest.mark.parametrize(
    ("new", "message"),
    [
        ('obstacles = { file = "lab_scene.xml", body = "rack", pos = [0, 1] }', "obstacles.pos: expected 3 numbers"),
        ('obstacles = { file = "lab_scene.xml", body = "rack", yaw = "left" }', "obstacles.yaw: expected the model's"),
    ],
)
def test_a_bad_placement_is_refused_naming_the_field(tmp_path, new, message):
    with pytest.raises(SceneFileError, match=message):
        load_scene_file(_lab_copy(tmp_path, TABLE, new))


def test_only_the_named_bodys_subtree_is_obstacles_with_the_assets_it_uses():
    spec = load_scene_file(SCENE).obstacles_spec()
    assert [b.name for b in spec.bodies] == ["world", "rack", "post_left", "post_right", "crossbar"]
    assert [s.name for s in spec.sites] == ["rack_label"]
    for kind in ("lights", "cameras", "keys", "actuators", "sensors", "excludes", "tendons", "equalities"):
        assert len(getattr(spec, kind)) == 0, kind
    assert sorted(m.name.split(":")[-1] for m in spec.materials) == ["dark-wood", "metal"]  # not the floor's grid
    assert [t.name.split(":")[-1] for t in spec.textures] == ["wood"]
    assert [m.name.split(":")[-1] for m in spec.meshes] == ["crossbar"]
    # the geoms keep their classes' values: collision geoms collide, the visual doubles do not
    assert sorted((g.contype, g.group) for g in spec.geoms) == [(0, 2)] * 3 + [(1, 3)] * 3


def test_a_trial_world_has_the_racks_bodies_and_textures_and_none_of_the_lab_s_robot_floor_lights_cameras():
    trial = make_trial(load_scene_file(SCENE), 0)
    m = trial.world.model
    bodies = {m.body(b).name for b in range(m.nbody)}
    assert {"rack", "post_left", "post_right", "crossbar"} <= bodies
    assert not {"cell", "robot_base", "upper_arm", "forearm", "cup"} & bodies
    geoms = [m.geom(g).name for g in range(m.ngeom)]
    assert geoms.count("floor") == 1 and "cell_mat" not in geoms and "upper_arm_link" not in geoms
    assert [m.light(k).name for k in range(m.nlight)] == ["sun"]  # the world's own, not the lab's three
    assert not {"overview", "wrist", "rack_cam"} & {m.camera(k).name for k in range(m.ncam)}
    assert m.nkey == 0 and m.nmesh == 1 and m.ntex == 1 and (m.tex_width[0], m.tex_height[0]) == (8, 8)  # wood.png
    assert trial.signature.elements == ((1,),)  # the start threads the hose through the rack's gate


def test_ropeplan_skeleton_of_the_whole_model_computes_the_racks_loop(capsys):
    assert main(["skeleton", "--scene-file", str(SCENE)]) == 0
    out = capsys.readouterr().out
    assert f"{LOOP}: 4 points" in out and "skipped crossbar/1: does not collide" in out
    assert main(["skeleton", "--scene-file", str(SCENE), "--json"]) == 0
    assert [loop["name"] for loop in json.loads(capsys.readouterr().out)["loops"]] == [LOOP]


@pytest.mark.parametrize(
    ("new", "message"),
    [
        (
            'obstacles = { file = "lab_scene.xml", body = "shelf" }',
            "obstacles.body: lab_scene.xml has no body named 'shelf'; name the body whose subtree holds the "
            "obstacles, one of ['cell', 'rack', 'post_left', 'post_right', 'crossbar', 'robot_base',",
        ),
        ('obstacles = { file = "lab_scene.xml", body = "world" }', "obstacles.body: the world body holds the whole"),
        (
            'obstacles = { file = "lab_scene.xml", body = "robot_base" }',
            "obstacles.body: body 'robot_base' of lab_scene.xml moves (its subtree has joints: ['shoulder', 'elbow']",
        ),
        ('obstacles = { file = "lab_scene.xml", body = "cup" }', "obstacles are fixed: name a body whose subtree"),
        ('obstacles = { file = "missing.xml", body = "rack" }', "obstacles: cannot read "),
        ('obstacles = { file = "../lab_scene.xml", body = "rack" }', "is outside the scene's folder"),
        ('obstacles = { file = "lab_scene.xml" }', 'obstacles.body: missing (obstacles = {file = "model.xml"'),
        (
            'obstacles = { file = "lab_scene.xml", body = "rack", at = 1 }',
            "obstacles.at: unknown field; obstacles = {...} has file, body, pos, yaw",
        ),
        ('obstacles = { file = "lab_scene.xml", body = "" }', "obstacles.body: expected a non-empty string"),
        ("obstacles = 3", "obstacles: expected the path of an MJCF file, or a table {file = "),
        (
            'obstacles = "lab_scene.xml"',  # the whole model as a bare file: its floor is the world's
            "obstacles: lab_scene.xml has a geom named 'floor', the name of a geom of ropeplan's floor (the world has "
            "its own floor, robot and rope); rename the geom in lab_scene.xml, or, if it is a whole model, take only "
            'the obstacles: obstacles = {file = "lab_scene.xml", body = ...}',
        ),
    ],
)
def test_a_bad_model_reference_is_refused_naming_the_file_the_element_and_what_to_do(tmp_path, new, message):
    with pytest.raises(SceneFileError) as info:
        load_scene_file(_lab_copy(tmp_path, TABLE, new))
    assert str(info.value).startswith("scene.toml: ")
    assert message in str(info.value), info.value


def test_a_floor_in_the_named_subtree_or_a_missing_texture_is_refused_naming_the_file(tmp_path):
    # the cell's mat is its floor (the lab's floor called "ground"), and the cell is named as the obstacles
    cell = 'obstacles = { file = "lab_scene.xml", body = "cell" }'
    edits = {"lab_scene": ('name="floor"', 'name="ground"')}
    path = _lab_copy(tmp_path, TABLE, cell, **edits)
    xml = (path.parent / "lab_scene.xml").read_text()
    (path.parent / "lab_scene.xml").write_text(xml.replace('name="cell_mat"', 'name="floor"'))
    with pytest.raises(SceneFileError, match=r"lab_scene\.xml has a geom named 'floor'") as info:
        load_scene_file(path)
    assert "rename the geom in lab_scene.xml, or name a body whose subtree does not hold it instead of 'cell'" in str(
        info.value
    )
    path.write_text(path.read_text().replace(cell, TABLE))
    assert list(load_scene_file(path).skeleton()) == [LOOP]  # the rack alone has no floor of its own
    (path.parent / "textures" / "wood.png").unlink()
    with pytest.raises(SceneFileError, match=r"obstacles: MuJoCo cannot load lab_scene\.xml \(.*wood\.png"):
        load_scene_file(path)


def test_a_model_for_attach_is_refused_and_includes_outside_the_folder_need_the_search_path(tmp_path):
    attach = '<asset><model name="arm" file="arm.xml"/></asset>\n  <worldbody>'
    path = _lab_copy(tmp_path, lab_scene=("  <worldbody>", attach))
    (path.parent / "arm.xml").write_text('<mujoco><worldbody><body name="a"/></worldbody></mujoco>')
    with pytest.raises(SceneFileError, match=r"obstacles: <model file='arm\.xml'>: a scene file does not read models"):
        load_scene_file(path)
    # an include that leaves the scene's folder is refused, and read once the folder is on the search path
    shutil.move(path.parent / "lab_assets.xml", tmp_path / "lab_assets.xml")
    (path.parent / "lab_scene.xml").write_text(
        (LAB / "lab_scene.xml").read_text().replace('file="lab_assets.xml"', 'file="../lab_assets.xml"')
    )
    with pytest.raises(SceneFileError, match=r"<include file='\.\./lab_assets\.xml'>: .* is outside the scene's"):
        load_scene_file(path)
    path.write_text('search_path = [".."]\n' + path.read_text())
    assert list(load_scene_file(path).skeleton()) == [LOOP]


@pytest.mark.slow(group="scenes")
def test_ropeplan_run_on_the_whole_model_reaches_the_goal(capsys, tmp_path):
    # measured: seed 0 reaches the goal after 10 iterations, no grasp change (about 13 s on 2 busy cores)
    out = tmp_path / "trial.json"
    assert main(["run", "--scene-file", str(SCENE), "--seed", "0", "--out", str(out)]) == 0
    assert "success (reached)" in capsys.readouterr().out
    record = json.loads(out.read_text())
    assert record["config"]["scene_file"] == str(SCENE) and record["signatures"][0] == [[1]]
