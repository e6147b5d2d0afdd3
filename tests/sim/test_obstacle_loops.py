"""Skeletons computed from obstacle geoms: handles counted right, loops inside the obstacles, same classes as the
hand-made skeletons on trial states."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from ropeplan.sim import make_world
from ropeplan.sim.obstacle_loops import ObstacleLoopConfig, skeleton_from_model, world_skeleton
from ropeplan.topology import class_disagreement, grasp_loop_signature, h_signature, ring

DATA = Path(__file__).parent.parent / "data"


def _model(geoms: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(f"<mujoco><worldbody>{geoms}</worldbody></mujoco>")


SQUARE_FRAME = """
<body name="frame">
  <geom name="bottom" type="box" pos="0 0 0" size="0.3 0.03 0.03"/>
  <geom name="top" type="box" pos="0 0 0.5" size="0.3 0.03 0.03"/>
  <geom name="left" type="box" pos="-0.27 0 0.25" size="0.03 0.03 0.25"/>
  <geom name="right" type="capsule" fromto="0.27 0 0 0.27 0 0.5" size="0.03"/>
</body>
"""


def _sdf(model: mujoco.MjModel, data: mujoco.MjData, g: int, p: np.ndarray) -> np.ndarray:
    """Exact signed distance (negative inside) of points ``p`` (N, 3) to geom ``g`` (box, capsule, cylinder,
    sphere, plane)."""
    rot = data.geom_xmat[g].reshape(3, 3)
    q = (p - data.geom_xpos[g]) @ rot
    size = model.geom_size[g]
    kind = model.geom_type[g]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        d = np.abs(q) - size
        return np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        z = np.clip(q[:, 2], -size[1], size[1])
        return np.linalg.norm(q - np.stack([0 * z, 0 * z, z], axis=1), axis=1) - size[0]
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        d = np.stack([np.hypot(q[:, 0], q[:, 1]) - size[0], np.abs(q[:, 2]) - size[1]], axis=1)
        return np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.linalg.norm(q, axis=1) - size[0]
    if kind == mujoco.mjtGeom.mjGEOM_PLANE:
        return q[:, 2]
    raise AssertionError(f"no exact distance for geom type {kind}")


def _assert_inside(model: mujoco.MjModel, loops, *, tol: float = 1e-6) -> None:
    """Every point of every loop's segments (sampled densely) lies inside some obstacle geom."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    ids = sorted({g for loop in loops for g in loop.geom_ids})
    for loop in loops:
        a, b = loop.points, np.roll(loop.points, -1, axis=0)
        t = np.linspace(0.0, 1.0, 41)[:, None, None]
        samples = (a[None] + t * (b - a)[None]).reshape(-1, 3)
        depth = np.min([_sdf(model, data, g, samples) for g in ids], axis=0)
        assert depth.max() <= tol, f"{loop.name}: a point {depth.max():.4f} m outside the obstacles"


def test_a_square_frame_has_one_loop_inside_it_that_a_rope_through_the_frame_links():
    model = _model(SQUARE_FRAME)
    computed = skeleton_from_model(model)
    assert [loop.name for loop in computed.loops] == ["frame"]
    assert set(computed.loops[0].geoms) == {"bottom", "top", "left", "right"}
    _assert_inside(model, computed.loops)
    through = ring(center=(0.0, 0.0, 0.0), normal=(1.0, 0.0, 0.0), radius=0.15)  # around the bottom bar
    beside = through + np.array([1.0, 0.0, 0.0])
    assert h_signature(through, computed.skeleton) == (1,)
    assert h_signature(beside, computed.skeleton) == (0,)


def test_three_geoms_with_a_common_point_have_no_handle_but_a_triangle_of_bars_has_one():
    # three boxes meeting in one corner region: pairwise overlaps with a common point, contractible
    corner = """
      <geom name="a" type="box" pos="0 0 0" size="0.2 0.03 0.03"/>
      <geom name="b" type="box" pos="0 0 0" size="0.03 0.2 0.03"/>
      <geom name="c" type="box" pos="0 0 0" size="0.03 0.03 0.2"/>
    """
    assert skeleton_from_model(_model(corner)).loops == ()
    triangle = """
      <geom name="a" type="capsule" fromto="0 0 0 1 0 0" size="0.02"/>
      <geom name="b" type="capsule" fromto="1 0 0 0.5 0.8 0" size="0.02"/>
      <geom name="c" type="capsule" fromto="0.5 0.8 0 0 0 0" size="0.02"/>
    """
    model = _model(triangle)
    computed = skeleton_from_model(model)
    assert len(computed.loops) == 1
    _assert_inside(model, computed.loops)
    assert h_signature(ring(center=(0.5, 0.0, 0.0), normal=(1, 0, 0), radius=0.15), computed.skeleton) == (1,)


def test_a_ring_of_convex_parts_has_one_handle_and_two_frames_side_by_side_two():
    # a ring decomposed into 12 cylinders (how a ring mesh collides in MuJoCo: as convex parts)
    parts = []
    for k in range(12):
        a0, a1 = 2 * np.pi * k / 12, 2 * np.pi * (k + 1.1) / 12
        p0 = (0.3 * np.cos(a0), 0.3 * np.sin(a0), 0.5)
        p1 = (0.3 * np.cos(a1), 0.3 * np.sin(a1), 0.5)
        parts.append(
            f'<geom name="r{k}" type="cylinder" fromto="{p0[0]} {p0[1]} {p0[2]} {p1[0]} {p1[1]} {p1[2]}" size="0.03"/>'
        )
    model = _model(f'<body name="ring">{"".join(parts)}</body>')
    computed = skeleton_from_model(model)
    assert len(computed.loops) == 1
    _assert_inside(model, computed.loops)
    assert h_signature(ring(center=(0.3, 0.0, 0.5), normal=(0, 1, 0), radius=0.1), computed.skeleton) == (1,)
    second = SQUARE_FRAME.replace('name="', 'name="b_').replace(
        '<body name="b_frame"', '<body name="b_frame" pos="2 0 0"'
    )
    two = skeleton_from_model(_model(SQUARE_FRAME + second))
    assert [loop.name for loop in two.loops] == ["b_frame", "frame"]


def test_an_arch_on_the_floor_closes_its_loop_through_the_floor_and_is_named_after_its_bodies():
    arch = """
      <geom name="floor" type="plane" size="5 5 0.1"/>
      <body name="pillar_a" pos="-0.3 0 0"><geom type="cylinder" fromto="0 0 -0.01 0 0 0.6" size="0.04"/></body>
      <body name="pillar_b" pos="0.3 0 0"><geom type="cylinder" fromto="0 0 -0.01 0 0 0.6" size="0.04"/></body>
      <body name="beam" pos="0 0 0.6"><geom type="box" size="0.36 0.04 0.03"/></body>
    """
    model = _model(arch)
    computed = skeleton_from_model(model)
    (loop,) = computed.loops
    assert set(loop.bodies) == {"pillar_a", "pillar_b", "beam", "floor"}
    assert loop.name == "+".join(loop.bodies)
    _assert_inside(model, computed.loops)
    assert loop.points[:, 2].min() < 0.0  # through the floor
    around_the_beam = ring(center=(0.0, 0.0, 0.6), normal=(1, 0, 0), radius=0.15)
    assert h_signature(around_the_beam, computed.skeleton) == (1,)
    without_floor = skeleton_from_model(model, config=ObstacleLoopConfig(planes=False))
    assert without_floor.loops == ()


def test_geoms_apart_by_less_than_the_gap_touch():
    gapped = SQUARE_FRAME.replace('pos="0 0 0.5"', 'pos="0 0 0.545"')  # the top bar 1.5 cm above the left bar
    assert skeleton_from_model(_model(gapped)).loops == ()
    assert len(skeleton_from_model(_model(gapped), config=ObstacleLoopConfig(gap=0.02)).loops) == 1


def test_non_colliding_geoms_are_skipped_and_bad_arguments_are_named():
    model = _model(SQUARE_FRAME.replace('name="top"', 'name="top" contype="0" conaffinity="0"'))
    computed = skeleton_from_model(model)
    assert computed.loops == ()
    assert any(s.startswith("top: does not collide") for s in computed.skipped)
    with pytest.raises(ValueError, match="bodies: no body named 'rack'"):
        skeleton_from_model(model, bodies=["rack"])
    with pytest.raises(ValueError, match="gap"):
        ObstacleLoopConfig(gap=0.0)
    with pytest.raises(ValueError, match="directions"):
        ObstacleLoopConfig(directions=3)


def test_a_mesh_counts_as_its_convex_hull_as_in_mujoco():
    verts = " ".join(f"{x} {y} {z}" for x in (-0.03, 0.03) for y in (-0.03, 0.03) for z in (-0.25, 0.25))
    xml = f"""<mujoco><asset><mesh name="post" vertex="{verts}"/></asset><worldbody>
      {
        SQUARE_FRAME.replace(
            '<geom name="left" type="box" pos="-0.27 0 0.25" size="0.03 0.03 0.25"/>',
            '<geom name="left" type="mesh" mesh="post" pos="-0.27 0 0.25"/>',
        )
    }
    </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    computed = skeleton_from_model(model)
    assert len(computed.loops) == 1 and "left" in computed.loops[0].geoms


def test_the_untangle_rack_has_three_handles_per_level_and_the_threading_wall_one_per_bracket():
    untangle = world_skeleton(make_world("untangle"))
    assert len(untangle.loops) == 6  # 2 slabs joined by 4 posts, per level: 4 - 1 handles
    threading = world_skeleton(make_world("threading"))
    assert len(threading.loops) == 3
    assert [sorted({g.split("_")[0] for g in loop.geoms} - {"wall"}) for loop in threading.loops] == [
        ["loop1"],
        ["loop2"],
        ["loop3"],
    ]
    assert len(world_skeleton(make_world("pulling")).loops) == 0


def test_a_loop_runs_along_the_bars_axes_where_the_deepest_point_is_not_unique():
    # the threading brackets' top and bottom bars end half-way into the front bar: the largest ball in that overlap
    # (1 cm deep, 2 cm wide) can slide 1 cm across the bars; the loop's corner is the middle, on the bars' axes, as
    # the hand-made skeleton's corners are (trial states with the grasped rope inside a bar, 4 mm off its axis,
    # had a different signature under a corner 5 mm off the axis: Threading seeds 18 and 24)
    world = make_world("threading")
    m, d = world.model, world.data
    loop = world_skeleton(world).loops[0]
    bars = {name: d.geom_xpos[m.geom(name).id][2] for name in ("loop1_top", "loop1_bottom")}
    np.testing.assert_allclose(sorted(set(np.round(loop.points[:, 2], 9))), sorted(bars.values()), atol=1e-6)
    front = d.geom_xpos[m.geom("loop1_front").id]
    corners = loop.points[np.argsort(np.linalg.norm(loop.points[:, :2] - front[:2], axis=1))[:2]]
    # the middle of the 1 cm overlap: 5 mm from the front bar's axis, towards the wall
    assert np.linalg.norm(corners[:, :2] - front[:2], axis=1).max() < 0.006


@pytest.mark.parametrize("task", ["untangle", "threading"])
def test_computed_and_hand_made_skeletons_split_trial_states_into_the_same_classes(task):
    """A few states of seed 0 (its start state and the end states of the candidates of its first PlanGrasp call,
    stored by ``benchmarks/skeleton_validation.py``), on the scene as randomised for that seed."""
    from ropeplan.sim import make_trial
    from tests.scenes import UNTANGLE_ANY

    trial = make_trial(UNTANGLE_ANY if task == "untangle" else task, 0)  # the states were stored from these trials
    computed = world_skeleton(trial.world).skeleton
    stored = np.load(DATA / f"{task}_seed0_states.npz")
    grippers = [str(g) for g in stored["grippers"]]
    hand, comp = [], []
    for k in range(len(stored["kind"])):
        state = {
            "rope": stored["rope"][k],
            "grasps": {g: float(stored[f"grasp_{g}"][k]) for g in grippers if np.isfinite(stored[f"grasp_{g}"][k])},
            "arm_paths": {g: stored[f"arm_{g}"][k] for g in grippers},
            "base": stored["base"][k],
            "attachments": [a for a in stored["attachments"][k] if np.isfinite(a)],
        }
        hand.append(grasp_loop_signature(skeletons=trial.world.skeleton, **state))
        comp.append(grasp_loop_signature(skeletons=computed, **state))
    # The stored start is this trial's: equal to rounding, since the trial is built by MuJoCo's floating point on
    # this CPU and the states were stored on another (they differ by ~1e-15 m across CPU types; a different draw
    # would differ by centimetres). The check below is about classes, which such differences cannot change.
    np.testing.assert_allclose(stored["rope"][0], trial.world.rope_points(), rtol=0, atol=1e-9)
    assert len(set(hand)) >= 2  # the states are not all in one class, so the check can fail
    assert class_disagreement(hand, comp) is None
