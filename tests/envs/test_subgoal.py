from __future__ import annotations

import pytest

from ropeplan.envs.subgoal import SubgoalTracker
from ropeplan.topology import GLSignature

NAMES = ["f1", "f2", "f3"]
SUBGOALS = [GLSignature.through(NAMES, NAMES[: k + 1]) for k in range(3)]
NONE = GLSignature.through(NAMES, [])
BACKWARDS = GLSignature.from_elements([(0, 1, 0)])


def test_the_stage_jumps_forward_at_once_and_falls_back_only_after_the_patience():
    t = SubgoalTracker(SUBGOALS, NONE, patience=3)
    assert t.update(NONE) == 0
    assert t.update(SUBGOALS[1]) == 2  # a later subgoal's signature completes the ones before it
    assert t.update(BACKWARDS) == 2  # a signature of no stage leaves it
    assert [t.update(SUBGOALS[0]) for _ in range(3)] == [2, 2, 1]  # the third step of the fall-back counts
    assert t.update(NONE) == 1  # a new fall-back starts its own count
    assert t.update(SUBGOALS[0]) == 1  # back at the stage's signature: the count is cleared
    assert [t.update(NONE) for _ in range(3)] == [1, 1, 0]
    assert not t.done
    assert t.update(SUBGOALS[2]) == 3 and t.done


def test_patience_must_be_a_positive_integer():
    with pytest.raises(ValueError, match="patience: expected a positive integer"):
        SubgoalTracker(SUBGOALS, NONE, patience=0)
