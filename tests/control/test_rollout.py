from __future__ import annotations

import numpy as np
import pytest

from ropeplan.control import MujocoRollout


@pytest.fixture(scope="module")
def backend():
    b = MujocoRollout()
    yield b
    b.close()


def test_rollouts_match_stepping_by_hand(backend, untangle_trial):
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    rng = np.random.default_rng(0)
    controls = rng.uniform(-0.1, 0.1, size=(3, 4, 18))
    durations = np.array([0.2, 0.1, 0.3])
    res = backend.rollout(w, controls, durations)
    assert res.rope.shape == (3, 5, 12, 3)
    assert res.tools.shape == (3, 5, 2, 3)
    assert not res.unstable.any()
    layout = w.sensor_layout()
    for k in range(3):
        w.restore(untangle_trial.initial)
        steps = round(durations[k] / w.sim.timestep)
        for t in range(4):
            w.data.ctrl[w.actuator_ids] = controls[k, t]
            w.step(steps)
            by_hand = w.data.sensordata[layout["rope"]].reshape(-1, 3)
            np.testing.assert_allclose(res.rope[k, t + 1], by_hand, atol=1e-12)
    w.restore(untangle_trial.initial)


def test_coarse_rollouts_match_stepping_a_coarse_copy_by_hand(backend, untangle_trial):
    """At ``timestep`` = 2x the world's, a rollout is what stepping a copy of the model at that step gives (half as
    many steps per control step), with the grasp anchors the world has now; the world's own model keeps its step."""
    import copy

    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    w.release("right")
    w.grasp("right", 0.9)  # new anchors after the copy was first made
    backend.rollout(w, np.zeros((1, 2, 18)), np.array([0.2]), timestep=2 * w.sim.timestep)
    w.grasp("right", 0.8)
    start = w.snapshot()
    rng = np.random.default_rng(1)
    controls = rng.uniform(-0.1, 0.1, size=(2, 3, 18))
    res = backend.rollout(w, controls, np.array([0.2, 0.2]), timestep=2 * w.sim.timestep)
    assert w.model.opt.timestep == w.sim.timestep
    np.testing.assert_allclose(res.durations, [0.2, 0.2])
    coarse = copy.copy(w.model)
    coarse.opt.timestep = 2 * w.sim.timestep
    layout = w.sensor_layout()
    import mujoco

    for k in range(2):
        w.restore(start)
        d = copy.copy(w.data)
        for t in range(3):
            d.ctrl[w.actuator_ids] = controls[k, t]
            mujoco.mj_step(coarse, d, nstep=5)
            np.testing.assert_allclose(res.rope[k, t + 1], d.sensordata[layout["rope"]].reshape(-1, 3), atol=1e-12)
    fine = backend.rollout(w, controls, np.array([0.2, 0.2]))
    assert np.abs(fine.rope[:, -1] - res.rope[:, -1]).max() > 0  # another prediction, not the world's
    with pytest.raises(ValueError, match="timestep: expected a positive number"):
        backend.rollout(w, controls, np.array([0.2, 0.2]), timestep=0.0)
    w.restore(untangle_trial.initial)


def test_fine_then_coarse_rollouts_match_stepping_by_hand(backend, untangle_trial):
    """With ``fine_steps``, the first control steps are the world's own prediction (the same as a rollout without a
    coarse step) and the rest what a copy of the model at the coarse step gives from where they ended (its solver
    started from the world's warm start, as every rollout call is)."""
    import copy

    import mujoco

    from ropeplan.control.rollout import WARMSTART

    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    start = w.snapshot()
    rng = np.random.default_rng(2)
    controls = rng.uniform(-0.1, 0.1, size=(2, 4, 18))
    durations = np.array([0.2, 0.2])
    res = backend.rollout(w, controls, durations, timestep=2 * w.sim.timestep, fine_steps=2)
    own = backend.rollout(w, controls, durations)
    np.testing.assert_array_equal(res.rope[:, :3], own.rope[:, :3])  # the fine stretch: the world's prediction
    np.testing.assert_array_equal(res.durations, own.durations)
    assert np.abs(res.rope[:, -1] - own.rope[:, -1]).max() > 0  # the coarse stretch predicts otherwise
    coarse = copy.copy(w.model)
    coarse.opt.timestep = 2 * w.sim.timestep
    layout = w.sensor_layout()
    for k in range(2):
        w.restore(start)
        d = copy.copy(w.data)
        warm = getattr(d, WARMSTART).copy()
        for t in range(4):
            d.ctrl[w.actuator_ids] = controls[k, t]
            if t == 2:
                getattr(d, WARMSTART)[:] = warm
            mujoco.mj_step(w.model if t < 2 else coarse, d, nstep=10 if t < 2 else 5)
            np.testing.assert_allclose(res.rope[k, t + 1], d.sensordata[layout["rope"]].reshape(-1, 3), atol=1e-12)
    assert not res.unstable.any()
    # fine_steps matter only with a coarse step; all of the horizon fine is the world's prediction
    np.testing.assert_array_equal(backend.rollout(w, controls, durations, fine_steps=2).rope, own.rope)
    whole = backend.rollout(w, controls, durations, timestep=2 * w.sim.timestep, fine_steps=4)
    np.testing.assert_array_equal(whole.rope, own.rope)
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="fine_steps: expected a whole number"):
            backend.rollout(w, controls, durations, timestep=2 * w.sim.timestep, fine_steps=bad)
    w.restore(untangle_trial.initial)


def test_grasp_is_carried_into_rollouts(backend, untangle_trial):
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    controls = np.zeros((2, 6, 18))
    controls[:, :, w.robot.actuators.index("joint1_vel")] = -0.3
    res = backend.rollout(w, controls, np.array([0.2, 0.2]))
    assert res.grasping.tolist() == [False, True]
    tip, tool = res.rope[:, -1, -1], res.tools[:, -1, 1]
    assert np.linalg.norm(tool - res.tools[:, 0, 1], axis=-1).min() > 0.05  # the gripper moved
    assert np.linalg.norm(tip - tool, axis=-1).max() < 0.03  # and the tip came along
    # released, the tip does not follow
    w.release("right")
    res = backend.rollout(w, controls, np.array([0.2, 0.2]))
    assert res.grasping.tolist() == [False, False]
    assert np.linalg.norm(res.rope[:, -1, -1] - res.tools[:, -1, 1], axis=-1).min() > 0.05
    w.restore(untangle_trial.initial)


def test_unstable_samples_are_flagged(backend, untangle_trial):
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    dof = w.model.jnt_dofadr[w.model.joint("rope_joint_5").id]
    w.data.qvel[dof] = 1e7  # an absurd start state diverges in every sample
    res = backend.rollout(w, np.zeros((2, 3, 18)), np.array([0.2, 0.2]))
    assert res.unstable.all()
    w.restore(untangle_trial.initial)
    assert not backend.rollout(w, np.zeros((2, 3, 18)), np.array([0.2, 0.2])).unstable.any()
    w.restore(untangle_trial.initial)


def test_bad_shapes(backend, untangle_trial):
    w = untangle_trial.world
    with pytest.raises(ValueError, match=r"controls: expected shape \(K, H, 18\)"):
        backend.rollout(w, np.zeros((2, 3, 5)), np.array([0.2, 0.2]))
    with pytest.raises(ValueError, match=r"durations: expected shape \(2,\)"):
        backend.rollout(w, np.zeros((2, 3, 18)), np.array([0.2]))
