from __future__ import annotations

import numpy as np
import pytest

from ropeplan.control import MPPI, MPPIConfig, MujocoRollout, point_reaching_cost
from ropeplan.control.costs import disc_penetrated, field_angle
from ropeplan.sim import ThreadingScene
from ropeplan.tasks.reach import ReachConfig, reach


def test_mppi_lowers_the_cost(untangle_trial):
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    cost = point_reaching_cost(goal_point=untangle_trial.scene.goal_point, keypoint_loc=1.0, grippers=w.robot.grippers)
    mppi = MPPI.for_world(w, MPPIConfig(samples=16, horizon=10, seed=1))
    start = np.linalg.norm(w.keypoint() - untangle_trial.scene.goal_point)
    with MujocoRollout() as backend:
        costs = []
        for _ in range(8):
            cmd = mppi.command(w, cost, backend)
            costs.append(cmd.cost)
            assert set(cmd.terms) == set(cost.names())
            assert w.control_step(cmd.ctrl, cmd.duration)
            mppi.roll()
    assert costs[-1] < costs[0]
    assert np.linalg.norm(w.keypoint() - untangle_trial.scene.goal_point) < start - 0.05
    w.restore(untangle_trial.initial)


def test_mppi_is_reproducible(untangle_trial):
    w = untangle_trial.world
    cost = point_reaching_cost(goal_point=untangle_trial.scene.goal_point, keypoint_loc=1.0, grippers=w.robot.grippers)
    out = []
    with MujocoRollout() as backend:
        for _ in range(2):
            w.restore(untangle_trial.initial)
            mppi = MPPI.for_world(w, MPPIConfig(samples=8, horizon=4, seed=3))
            out.append(mppi.command(w, cost, backend).ctrl)
    np.testing.assert_array_equal(out[0], out[1])
    w.restore(untangle_trial.initial)


def test_reach_stops_when_trapped_in_the_rack(untangle_trial):
    # the initial cable runs through the rack: MPPI alone gets closer, then the trap detector fires
    w = untangle_trial.world
    w.restore(untangle_trial.initial)
    res = reach(w, config=ReachConfig(max_steps=60, mppi=MPPIConfig(samples=12, horizon=8)))
    assert res.reason in ("trapped", "step limit")
    assert not res.success
    assert res.distances[-1] < res.distances[0]
    w.restore(untangle_trial.initial)


def test_mppi_config_validation():
    with pytest.raises(ValueError, match="temperature"):
        MPPIConfig(temperature=0)
    with pytest.raises(ValueError, match="duration"):
        MPPIConfig(duration=0.5)
    with pytest.raises(ValueError, match="ctrl_range"):
        MPPI(np.zeros((3, 3)))


def test_field_angle_prefers_motion_along_the_field():
    loop = ThreadingScene().skeleton()["loop1"]
    centre = loop.mean(axis=0)
    from ropeplan.topology import biot_savart_field

    b = biot_savart_field(loop, centre[None])[0]
    b /= np.linalg.norm(b)
    start = np.tile(centre - 0.1 * b, (3, 1))  # (R=3, 3)
    along = np.stack([start, start + 0.02 * b])[None]  # (K=1, T=2, R, 3)
    against = np.stack([start, start - 0.02 * b])[None]
    assert field_angle(along, loop, 1.0)[0] < 0.2
    assert field_angle(against, loop, 1.0)[0] > 2.0


def test_disc_penetration():
    loop = ThreadingScene().skeleton()["loop1"]
    centre = loop.mean(axis=0)
    from ropeplan.topology import biot_savart_field

    b = biot_savart_field(loop, centre[None])[0]
    b /= np.linalg.norm(b)
    assert disc_penetrated(centre + 0.05 * b, loop)
    assert not disc_penetrated(centre - 0.05 * b, loop)
    assert not disc_penetrated(centre + 0.05 * b + np.array([0, 0, 1.0]), loop)
    radius = np.linalg.norm(loop - centre, axis=1).max()
    assert not disc_penetrated(centre + 1.5 * radius * b, loop)  # far behind the disc: not just through it
    assert disc_penetrated(centre + 1.5 * radius * b, loop, depth=2 * radius)
