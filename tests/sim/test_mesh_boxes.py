"""Non-convex meshes as solids: winding numbers, the interior as boxes, and the handles of a ring mesh and of an
arch mesh on the floor (``ObstacleLoopConfig(meshes="solid")``)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from ropeplan.cli import main
from ropeplan.sim.mesh_boxes import inside_cubes, merged_boxes, mesh_boxes, winding_numbers
from ropeplan.sim.obstacle_loops import ObstacleLoopConfig, skeleton_from_model
from ropeplan.topology import h_signature

CUBE_VERTS = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
# the 12 triangles of the unit cube, wound outwards (vertex i = 4x + 2y + z)
CUBE_FACES = np.array(
    [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4],
     [1, 5, 7], [1, 7, 3]]
)  # fmt: skip


def _tube(centre_line: np.ndarray, r: float, m: int, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """A tube of radius ``r`` (``m`` sides) around a planar centre line in the x-z plane (points (n, 3)), as a
    closed triangle mesh: a torus when ``closed``, else capped at both ends."""
    n = len(centre_line)
    v = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
    pts = []
    for p in centre_line:
        radial = np.array([p[0], 0.0, p[2]]) / np.hypot(p[0], p[2])  # the centre line is a circle about the origin
        pts += [p + r * (np.cos(a) * radial + np.sin(a) * np.array([0.0, 1.0, 0.0])) for a in v]
    faces = []
    for i in range(n if closed else n - 1):
        for j in range(m):
            a, b = i * m + j, ((i + 1) % n) * m + j
            c, d = ((i + 1) % n) * m + (j + 1) % m, i * m + (j + 1) % m
            faces += [[a, b, c], [a, c, d]]
    if not closed:
        pts += [centre_line[0], centre_line[-1]]
        c0, c1 = len(pts) - 2, len(pts) - 1
        for j in range(m):
            faces += [[c0, (j + 1) % m, j], [c1, (n - 1) * m + j, (n - 1) * m + (j + 1) % m]]
    return np.array(pts), np.array(faces)


def _circle(radius: float, start: float, stop: float, n: int, endpoint: bool) -> np.ndarray:
    u = np.linspace(start, stop, n, endpoint=endpoint)
    return np.stack([radius * np.cos(u), 0.0 * u, radius * np.sin(u)], axis=1)


def _mesh_model(verts: np.ndarray, faces: np.ndarray, body: str, pos, floor: bool) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.add_mesh(name=body, uservert=verts.ravel().tolist(), userface=faces.ravel().tolist())
    if floor:
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1], pos=[0, 0, 0.01])
    spec.worldbody.add_body(name=body, pos=list(pos)).add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=body)
    return spec.compile()


def test_the_winding_number_is_one_inside_a_closed_mesh_and_zero_outside_whichever_way_it_is_wound():
    points = np.array([[0.5, 0.5, 0.5], [0.1, 0.9, 0.2], [1.5, 0.5, 0.5], [0.5, -0.2, 0.5], [-3.0, 2.0, 1.0]])
    w = winding_numbers(CUBE_VERTS, CUBE_FACES, points)
    np.testing.assert_allclose(w, [1.0, 1.0, 0.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(winding_numbers(CUBE_VERTS, CUBE_FACES[:, ::-1], points), -w, atol=1e-9)
    with pytest.raises(ValueError, match="faces: vertex indices must lie in"):
        winding_numbers(CUBE_VERTS, CUBE_FACES + 1, points)


def test_merged_boxes_cover_exactly_the_filled_cells_once():
    filled = np.zeros((4, 3, 2), dtype=bool)
    filled[:, 0, 0] = True  # an L in the bottom layer, and a column on its corner
    filled[0, :, 0] = True
    filled[3, 0, :] = True
    cover = np.zeros(filled.shape, dtype=int)
    boxes = merged_boxes(filled)
    for (i, j, k), (i2, j2, k2) in boxes:
        cover[i:i2, j:j2, k:k2] += 1
    assert np.array_equal(cover, filled.astype(int))
    assert len(boxes) == 3  # the x run (with the column's foot), the rest of the y run, the column's top cell


def test_a_cube_mesh_is_one_box_of_its_own_size():
    filled, lo = inside_cubes(CUBE_VERTS, CUBE_FACES, 0.25)
    assert filled.shape == (4, 4, 4) and filled.all()  # 4 x 4 x 4 cells, centred on the cube, all inside
    np.testing.assert_allclose(lo, [0.0, 0.0, 0.0])
    (box,) = mesh_boxes(CUBE_VERTS, CUBE_FACES, 0.25)
    np.testing.assert_allclose(box[0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(box[1], [1.0, 1.0, 1.0])
    filled, _ = inside_cubes(CUBE_VERTS, CUBE_FACES, 0.3)  # 4 cells of 0.3 m over 1 m: the outer centres at 0.05
    assert filled.shape == (4, 4, 4) and filled.all()


def test_a_ring_mesh_has_no_handle_as_its_hull_and_one_as_a_solid_that_a_rope_through_it_links():
    verts, faces = _tube(_circle(0.1, 0.0, 2.0 * np.pi, 32, endpoint=False), 0.025, 12, closed=True)
    model = _mesh_model(verts, faces, "ring", (0.3, 0.5, 0.4), floor=False)
    assert skeleton_from_model(model).loops == ()  # MuJoCo's convex hull: a disc
    solid = skeleton_from_model(model, config=ObstacleLoopConfig(meshes="solid", mesh_pitch=0.0125))
    assert [loop.name for loop in solid.loops] == ["ring"]
    # the ring stands in the plane y = 0.5 around (0.3, 0.5, 0.4); a rope along y through its centre links it
    through = np.array([[0.3, -0.5, 0.4], [0.3, 1.5, 0.4], [3.0, 1.5, 0.4], [3.0, -0.5, 0.4]])
    assert h_signature(through, solid.skeleton) == (1,)
    assert h_signature(through + [0.0, 0.0, 0.3], solid.skeleton) == (0,)  # passing above the ring
    points = solid.loops[0].points
    dist = np.hypot(np.hypot(points[:, 0] - 0.3, points[:, 2] - 0.4) - 0.1, points[:, 1] - 0.5)
    assert dist.max() < 0.025 + 0.0125  # the loop runs inside the tube, to within the grid


def test_an_arch_mesh_on_the_floor_closes_its_handle_through_the_floor():
    verts, faces = _tube(_circle(0.12, 0.0, np.pi, 17, endpoint=True), 0.02, 10, closed=False)
    model = _mesh_model(verts, faces, "arch", (0.3, 0.5, 0.0), floor=True)
    assert skeleton_from_model(model).loops == ()
    solid = skeleton_from_model(model, config=ObstacleLoopConfig(meshes="solid", mesh_pitch=0.0125))
    assert [loop.name for loop in solid.loops] == ["arch+floor"]  # the bodies in the order the loop passes them
    under = np.array([[0.3, 1.0, 0.06], [0.3, -0.5, 0.06], [0.3, -0.5, 3.0], [0.3, 1.0, 3.0]])
    assert h_signature(under, solid.skeleton) == (1,)
    assert h_signature(under + [0.0, 0.0, 0.3], solid.skeleton) == (0,)


def test_bad_mesh_settings_are_named():
    with pytest.raises(ValueError, match="meshes: expected 'hull' or 'solid'"):
        ObstacleLoopConfig(meshes="convex")
    with pytest.raises(ValueError, match="mesh_pitch"):
        ObstacleLoopConfig(mesh_pitch=0.0)
    with pytest.raises(ValueError, match="pitch: 1e-05 m gives a grid of"):
        inside_cubes(CUBE_VERTS, CUBE_FACES, 1e-5)


def test_ropeplan_skeleton_finds_a_ring_mesh_of_a_scene_file_only_as_a_solid(tmp_path, capsys):
    example = Path(__file__).parents[2] / "examples" / "scenes" / "hose_gate.toml"
    verts, faces = _tube(_circle(0.08, 0.0, 2.0 * np.pi, 24, endpoint=False), 0.02, 10, closed=True)
    ring = (
        f'<asset><mesh name="ring" vertex="{" ".join(map(str, verts.ravel().round(6)))}" '
        f'face="{" ".join(map(str, faces.ravel()))}"/></asset>\n  <worldbody>\n'
        '    <body name="ring" pos="0.7 1.0 0.3"><geom type="mesh" mesh="ring"/></body>'
    )
    xml = example.with_suffix(".xml").read_text().replace("<worldbody>", ring, 1)
    (tmp_path / "hose_gate.xml").write_text(xml)
    shutil.copy(example, tmp_path / "scene.toml")
    names = {}
    for meshes in ("hull", "solid"):
        args = ["skeleton", "--scene-file", str(tmp_path / "scene.toml"), "--json", "--meshes", meshes]
        assert main([*args, "--mesh-pitch", "0.0125"]) == 0
        names[meshes] = [loop["name"] for loop in json.loads(capsys.readouterr().out)["loops"]]
    assert names == {"hull": ["pillar_a+beam+pillar_b+floor"], "solid": ["pillar_a+beam+pillar_b+floor", "ring"]}
    assert main(["skeleton", "--scene-file", str(tmp_path / "scene.toml"), "--mesh-pitch", "-1"]) == 2
    assert "--mesh-pitch: mesh_pitch: expected a positive number" in capsys.readouterr().err
