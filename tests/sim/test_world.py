from __future__ import annotations

import pickle

import numpy as np
import pytest

from ropeplan.sim import PullingScene, SimulationUnstable, ThreadingScene, UntangleScene, World, make_world
from ropeplan.sim.rope import RopeConfig, chain_quaternions, loc_to_body, resample_chain
from ropeplan.sim.world import InstabilityKind
from ropeplan.topology import biot_savart_field


@pytest.mark.parametrize("scene", [PullingScene(), UntangleScene(), ThreadingScene()])
def test_each_scene_builds(scene):
    world = World(scene)
    m = world.model
    assert m.nu == 18
    assert len(world.rope_bodies) == scene.rope.n_segments
    # one inactive grasp constraint per (gripper, rope body), one attach per rope body, the two finger mimics
    assert m.neq == 3 * scene.rope.n_segments + 2
    assert not world.data.eq_active[world._all_grasp_eq].any()
    assert world.rope_points().shape == (scene.rope.n_segments + 1, 3)
    rope_len = np.linalg.norm(np.diff(world.rope_points(), axis=0), axis=1).sum()
    assert rope_len == pytest.approx(scene.rope.length, rel=1e-9)


def test_robot_kinematics_match_the_papers_robot():
    world = make_world("untangle")
    assert world.joint_positions(("joint42", "joint2")).tolist() == [0.15, -0.15]  # the paper's q_home
    world.set_joint_positions({"joint42": 0.0, "joint2": 0.0})
    # facts Sec. 3: tool sites at q = 0
    np.testing.assert_allclose(world.tool_position("left"), [-0.226, 0.593, 0.262], atol=1e-9)
    np.testing.assert_allclose(world.tool_position("right"), [0.220, 0.593, 0.262], atol=1e-9)
    paths = world.arm_paths()
    assert set(paths) == {"left", "right"}
    np.testing.assert_allclose(paths["right"][0], [0, 0, 0])
    assert len(paths["right"]) == 11  # base, 2 torso links, 7 arm links, tool


def test_scene_skeletons():
    assert len(PullingScene().skeleton()) == 0
    untangle = UntangleScene().skeleton()
    assert len(untangle) == 8
    threading = ThreadingScene().skeleton()
    assert list(threading) == ["loop1", "loop2", "loop3"]
    # the facts' loop1 corners (HEAD default), to 1 mm, listed in reverse (see ThreadingScene.skeleton)
    np.testing.assert_allclose(
        threading["loop1"][::-1],
        [[0.2029, 0.5071, 0.42], [0.2029, 0.5071, 0.26], [0.2940, 0.6739, 0.26], [0.2940, 0.6739, 0.42]],
        atol=1e-3,
    )
    # so that the physical field at the fixture's centre points the way the authors' (sign-flipped) field does:
    # from the cable's attachment (+x) towards the goal (-x)
    b = biot_savart_field(threading["loop1"], threading["loop1"].mean(axis=0)[None])[0]
    np.testing.assert_allclose(b / np.linalg.norm(b), [-0.8776, 0.4794, 0.0], atol=1e-4)


def test_loc_to_body():
    assert loc_to_body(0.0, 10) == (0, 0.0)
    assert loc_to_body(1.0, 10) == (9, pytest.approx(1.0))
    i, frac = loc_to_body(0.55, 10)
    assert i == 5 and frac == pytest.approx(0.5)
    with pytest.raises(ValueError, match="loc: expected a rope location"):
        loc_to_body(1.2, 10)


def test_chain_follows_a_route_with_exact_segments():
    route = np.array([[0, 0, 0], [0.5, 0, 0], [0.5, 0.5, 0.2]])
    pts = resample_chain(route, 6, 0.15)
    np.testing.assert_allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), 0.15)
    quats = chain_quaternions(pts)
    assert quats.shape == (6, 4)
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0)


def test_rope_config_validation():
    with pytest.raises(ValueError, match="n_segments: a rope needs at least 2"):
        RopeConfig(n_segments=1)
    with pytest.raises(ValueError, match=r"radius: .* too thick"):
        RopeConfig(n_segments=10, length=0.1, radius=0.01)
    with pytest.raises(ValueError, match="length: expected a positive number"):
        RopeConfig(length=-1.0)


def test_unknown_names_are_rejected():
    world = make_world("untangle")
    with pytest.raises(ValueError, match=r"gripper: unknown gripper 'middle'; this robot has \('left', 'right'\)"):
        world.grasp("middle", 0.5)
    with pytest.raises(ValueError, match="scene: unknown scene 'kitchen'"):
        make_world("kitchen")
    with pytest.raises(ValueError, match="joint: unknown joint 'elbow'"):
        world.set_joint_positions({"elbow": 0.1})
    with pytest.raises(ValueError, match=r"ctrl: expected shape \(18,\)"):
        world.control_step(np.zeros(3))
    with pytest.raises(ValueError, match="ctrl: contains NaN"):
        world.control_step(np.full(18, np.nan))


def test_injected_instability_is_reported_not_reset():
    world = make_world("untangle")
    world.step(5)
    t0 = world.data.time
    rope_dof = world.model.jnt_dofadr[world.model.joint("rope_joint_3").id]
    world.data.qvel[rope_dof] = np.nan
    assert world.step(3) is False
    assert world.instability is not None
    # a NaN velocity is either MuJoCo's warning or the guard's own non-finite check, and the text says which, when
    assert world.instability.kind in (InstabilityKind.WARNING, InstabilityKind.NON_FINITE)
    assert world.instability.time == world.data.time
    # not silently reset to the initial state; stepping stopped at the step that diverged (stepping on from a NaN
    # state crashes MuJoCo 4.1)
    assert world.data.time == pytest.approx(t0 + world.model.opt.timestep)
    assert str(world.instability).endswith(f"t = {world.data.time:.3f} s")
    with pytest.raises(SimulationUnstable, match="went unstable earlier"):
        world.step(1)
    with pytest.raises(SimulationUnstable, match="no signature of an unstable state"):
        world.signature()
    with pytest.raises(SimulationUnstable, match="went unstable earlier"):
        world.set_joint_positions({world.robot.gripper("left").arm_joints[0]: 0.1})


def test_a_diverged_snapshot_restores_without_recomputing_and_a_good_one_recovers():
    world = make_world("untangle")
    good = world.snapshot()
    world.data.qvel[:] = np.nan
    assert world.step(2) is False
    bad = world.snapshot()
    world.restore(good)
    assert world.instability is None
    world.restore(bad)  # no forward pass over the NaN pose
    assert world.instability == bad.instability
    assert not np.all(np.isfinite(world.data.qpos))
    world.restore(good)
    assert world.step(3) is True
    assert np.all(np.isfinite(world.data.qpos))


def test_a_kept_state_continues_bit_for_bit_and_carries_the_grasps():
    """A kept state resumes as the world it was kept from continues (derived quantities, warm start and the grasp
    anchors included), in that world or, pickled, in another world of the same scene (a candidate worker): the TAMP
    look-ahead runs from kept states and must give what it gave run at once."""
    world = make_world("untangle")
    world.grasp("left", 0.5)
    world.control_step(np.full(len(world.robot.actuators), 0.05))
    kept = world.keep()

    def go_on(w) -> np.ndarray:
        for _ in range(3):
            w.control_step(np.full(len(w.robot.actuators), -0.05))
            w.update_grasps()
        return np.concatenate([w.data.qpos, w.data.qvel, [w.data.time]])

    ahead = go_on(world)
    world.grasp("left", 0.52)  # the same rope body as 0.5, another anchor: resume() puts the anchor back
    world.resume(kept)
    assert world.grasp_locs()["left"] is not None
    np.testing.assert_array_equal(go_on(world), ahead)
    elsewhere = make_world("untangle")
    elsewhere.resume(pickle.loads(pickle.dumps(kept)))
    np.testing.assert_array_equal(go_on(elsewhere), ahead)
    other = make_world("pulling")
    with pytest.raises(ValueError, match="kept"):
        other.resume(kept)


def test_absurd_force_is_reported():
    world = make_world("untangle")
    body = world.model.body("rope_6").id
    world.data.xfrc_applied[body, :3] = 1e12
    ok = all(world.step(1) for _ in range(20))
    assert not ok
    assert world.instability is not None


def test_attach_points_are_constraints_to_the_world():
    world = make_world("untangle")
    world.set_joint_positions({})
    world.settle(max_time=1.0)
    assert world.attachments() == (0.0,)
    held = world.rope_point(0.5).copy()
    world.attach(0.5)
    assert world.attachments() == (0.0, pytest.approx(0.5))
    world.settle(max_time=1.0)
    assert np.linalg.norm(world.rope_point(0.5) - held) < 0.01
    with pytest.raises(ValueError, match="already carries an attach point"):
        world.attach(0.5)
    world.detach(0.5)
    assert world.attachments() == (0.0,)


def test_threading_subgoals():
    goals = ThreadingScene().subgoals()
    assert [g.elements for g in goals] == [((1, 0, 0),), ((1, 1, 0),), ((1, 1, 1),)]


def test_absurd_speed_is_reported():
    world = make_world("threading")
    world.data.qvel[world.model.jnt_dofadr[world.model.joint("rope_joint_5").id]] = 1e6
    assert world.step(1) is False
    assert world.instability is not None
