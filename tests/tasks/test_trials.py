"""Whole trials of Algorithms 1 and 2 (slow: one to three minutes each; cheap solved trials of each scene).

Each runs as the benchmark runs it, ``python -m ropeplan run`` in a fresh process: OMPL's generator can be seeded
only once per process, so a trial run inside the test process would depend on which tests ran before it. The
outcome of one seed is chaotic (MuJoCo 4.1 changed which seeds of a method succeed, not how many): these seeds
succeeded with MuJoCo 4.0.1 and 4.1.0 alike.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest


def _run(tmp_path: Path, task: str, seed: int, method: str = "signature", scene: str | None = None) -> dict[str, Any]:
    out = tmp_path / f"{task}_{method}_{seed}.json"
    cmd = [sys.executable, "-m", "ropeplan", "run", task, "--method", method, "--seed", str(seed), "--out", str(out)]
    cmd += [] if scene is None else ["--scene", scene]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    assert proc.returncode in (0, 1), proc.stdout[-2000:] + proc.stderr[-2000:]  # 1: the trial failed
    record = json.loads(out.read_text())
    assert (proc.returncode == 0) == record["success"]
    return record


@pytest.mark.slow(group="untangle trial")
def test_untangle_trial_3_succeeds_with_the_signature_method(tmp_path):
    record = _run(tmp_path, "untangle", 3, scene="acceptance=any")  # the old distribution's seed 3
    assert record["success"], record["reason"]
    assert record["distances"][-1] < record["config"]["scene"]["goal_radius"]


@pytest.mark.slow(group="pulling trial")
def test_pulling_trial_0_succeeds_with_the_signature_method(tmp_path):
    # the head starts out of reach: grasp as far down as possible, pull, regrasp nearer the head (the paper's story)
    record = _run(tmp_path, "pulling", 0)
    assert record["success"], record["reason"]
    assert len(record["grasps"]) >= 3
    assert any(loc is not None for loc in record["grasps"][-1].values())


@pytest.mark.slow(group="threading trial")
def test_threading_trial_10_succeeds_with_whole_body_handovers(tmp_path):
    # the paper's one-arm planner never hands over on this trial (its free arm misses every hand-over point by
    # 9-21 cm, docs/results-mujoco41); with the torso and both arms, three fixtures are threaded by hand-overs,
    # each accepted only with its subgoal's signature
    record = _run(tmp_path, "threading", 10)
    assert record["success"], record["reason"]
    assert record["config"]["method"]["whole_body"]
    # each fixture is reached in order, with its subgoal's signature; a fixture whose signature an arm's motion
    # took away for 10 iterations is threaded again (as on this trial with the 0.2 s MPPI steps of the method before)
    subgoal = {"loop1": [[1, 0, 0]], "loop2": [[1, 1, 0]], "loop3": [[1, 1, 1]]}
    fixtures = [m["fixture"] for m in record["milestones"]]
    assert list(dict.fromkeys(fixtures)) == ["loop1", "loop2", "loop3"]
    assert all(m["signature"] == subgoal[m["fixture"]] for m in record["milestones"])
    assert record["signatures"][-1] == [[1, 1, 1]]
    assert record["distances"][-1] < record["config"]["scene"]["goal_radius"]


@pytest.mark.slow(group="threading trial")
def test_threading_trial_2_succeeds_with_the_papers_planner(tmp_path):
    # three fixtures threaded by one-arm hand-overs, each accepted only with its subgoal's signature
    record = _run(tmp_path, "threading", 2, method="signature-paper")
    assert record["success"], record["reason"]
    assert not record["config"]["method"]["whole_body"]
    assert [m["fixture"] for m in record["milestones"]] == ["loop1", "loop2", "loop3"]
    assert [m["signature"] for m in record["milestones"]] == [[[1, 0, 0]], [[1, 1, 0]], [[1, 1, 1]]]
    assert record["signatures"][-1] == [[1, 1, 1]]
    assert record["distances"][-1] < record["config"]["scene"]["goal_radius"]
