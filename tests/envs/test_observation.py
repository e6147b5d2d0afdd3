from __future__ import annotations

import numpy as np
import pytest

from ropeplan.envs.observation import Observer, encode_signature
from ropeplan.sim import make_world
from ropeplan.topology import GLSignature


def test_a_signature_is_its_sorted_elements_then_zero_rows_and_a_count():
    sig = GLSignature.from_elements([(1, 0, 0), (0, 2, 0), (0, 0, 0)])
    rows, count = encode_signature(sig, rows=4, width=3)
    assert count == 3
    np.testing.assert_array_equal(rows, [[0, 0, 0], [0, 2, 0], [1, 0, 0], [0, 0, 0]])
    assert rows.dtype == np.int64


def test_no_grasp_loop_and_no_skeleton_encode_as_empty():
    rows, count = encode_signature(GLSignature(), rows=4, width=0)
    assert rows.shape == (4, 0) and count == 0


def test_a_signature_that_does_not_fit_is_refused_with_its_reason():
    with pytest.raises(ValueError, match="signature: 3 grasp loops do not fit 2 rows"):
        encode_signature(GLSignature.from_elements([(0,), (1,), (0,)]), rows=2, width=1)
    with pytest.raises(ValueError, match="signature: expected elements of 2 entries"):
        encode_signature(GLSignature.from_elements([(0, 1, 0)]), rows=2, width=2)


def test_the_observation_of_a_world_lies_in_its_space_and_reads_the_world():
    world = make_world("threading")
    world.grasp("right", 0.75)
    observer = Observer(world, n_subgoals=3)
    obs = observer.observe(signature=world.signature(), goal=np.zeros(3), subgoal=2)
    assert obs in observer.space()
    np.testing.assert_array_equal(obs["rope"], world.rope_points())
    np.testing.assert_array_equal(obs["grasped"], [0, 1])
    assert obs["grasp_locs"][1] == pytest.approx(0.75)
    assert obs["subgoal"] == 2 and obs["signature_loops"] == len(world.signature())
    # qvel is read at the same hinges as qpos: set one hinge's velocity and find it at the same index
    k = 3
    world.data.qvel[observer.qvel_index[k]] = 0.5
    again = observer.observe(signature=world.signature(), goal=np.zeros(3), subgoal=0)
    assert again["qvel"][k] == 0.5 and np.count_nonzero(again["qvel"]) == 1
