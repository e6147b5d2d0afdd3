"""A trajectory keeps what each frame shows (poses, joints, grasps, loops, signature) and reads back the same."""

from __future__ import annotations

import numpy as np
import pytest

from ropeplan.sim import make_trial
from ropeplan.tasks.recording import caption
from ropeplan.tasks.trajectory import Trajectory, TrajectoryRecorder


@pytest.fixture(scope="module")
def recorded():
    # Threading trial 0: a skeleton of three fixtures and the cable held at the start, so that every frame has a
    # grasp loop; the trial is made in a tenth of a second
    world = make_trial("threading", 0).world
    recorder = TrajectoryRecorder(world, task="threading", method="signature", seed=0)
    signatures, qpos, xpos = [], [], []
    for step in range(4):
        if step:
            assert world.step(50)
        shown = caption(step, "start" if step == 0 else "MPPI", world)
        recorder.frame(world, shown)
        signatures.append(shown.signature)
        qpos.append(world.data.qpos.copy())
        xpos.append(world.data.xpos.copy())
    return world, recorder.trajectory(), signatures, np.array(qpos), np.array(xpos)


def test_each_frame_keeps_the_state_and_the_signature(recorded):
    world, trajectory, signatures, qpos, xpos = recorded
    frames = trajectory.frames
    assert [f["iteration"] for f in frames] == [0, 1, 2, 3] and frames[0]["phase"] == "start"
    assert trajectory.qpos.shape == (4, world.model.nq) and trajectory.qpos.dtype == np.float32
    np.testing.assert_allclose(trajectory.qpos, qpos, atol=1e-5)
    np.testing.assert_allclose(trajectory.xpos, xpos, atol=1e-5)
    assert trajectory.xquat.shape == (4, world.model.nbody, 4)
    for k, (frame, signature) in enumerate(zip(frames, signatures, strict=True)):
        assert frame["signature"] == [list(e) for e in signature.elements]
        assert frame["loop_h"] == [list(h) for h in signature.loop_h]
        loops = trajectory.loops(k)
        assert len(loops) == len(signature.loops) >= 1
        for kept, loop in zip(loops, signature.loops, strict=True):
            np.testing.assert_allclose(kept, loop, atol=1e-5)
        assert set(frame["grasps"]) == set(world.robot.gripper_names)
    assert sorted(trajectory.meta["skeleton"]) == sorted(world.skeleton)
    assert trajectory.meta["bodies"][0] == "world"


def test_the_drawn_geoms_are_kept(recorded):
    world, trajectory, *_ = recorded
    geoms = trajectory.meta["geoms"]
    assert {g["type"] for g in geoms} == {"plane", "capsule", "cylinder", "box"}
    assert len(geoms) == world.model.ngeom  # every geom of the paper's scenes is drawn
    rope = [g for g in geoms if trajectory.meta["bodies"][g["body"]].startswith("rope_")]
    rope_bodies = [name for name in trajectory.meta["bodies"] if name.startswith("rope_")]
    assert len(rope) == len(rope_bodies) and {g["type"] for g in rope} == {"capsule"}


def test_a_trajectory_reads_back_the_same(recorded, tmp_path):
    _, trajectory, *_ = recorded
    path = trajectory.save(tmp_path / "trial.traj")  # any suffix: no ".npz" appended
    assert path == tmp_path / "trial.traj" and path.exists()
    again = Trajectory.load(path)
    assert again.meta == trajectory.meta
    for name in ("qpos", "xpos", "xquat", "keypoint", "loop_points", "loop_starts", "frame_loops"):
        np.testing.assert_array_equal(getattr(again, name), getattr(trajectory, name))
    assert path.stat().st_size < 4 * 3000  # compressed float32: a few kB a frame


def test_a_file_that_is_not_a_trajectory_is_refused(tmp_path):
    with pytest.raises(ValueError, match="trajectory: no such file"):
        Trajectory.load(tmp_path / "missing.npz")
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(ValueError, match=r"--trajectory: .* is not a trajectory file"):
        Trajectory.load(other, "--trajectory")
    text = tmp_path / "text.npz"
    text.write_text("hello")
    with pytest.raises(ValueError, match="is not a trajectory file"):
        Trajectory.load(text)
