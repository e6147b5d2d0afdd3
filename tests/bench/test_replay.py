"""The replay page: its markers come from the record and the trajectory's phases; it is one file with its data,
three.js (and its licence) inline and nothing to fetch. (In a real browser: tests/commands/test_replay.py.)"""

from __future__ import annotations

import json
import re

import pytest

from ropeplan.bench.replay import grasp_change_runs, markers, replay_html
from ropeplan.sim import make_trial
from ropeplan.tasks.recording import caption
from ropeplan.tasks.trajectory import TrajectoryRecorder


def frame(iteration: int, phase: str) -> dict:
    return {"iteration": iteration, "phase": phase}


FRAMES = [
    frame(0, "start"),
    frame(0, "MPPI"),
    frame(1, "grasp change"),
    frame(1, "grasp change"),
    frame(1, "MPPI"),
    frame(2, "MPPI"),
    frame(3, "hand-over"),
    frame(3, "MPPI to loop2"),
    frame(4, "grasp change"),  # a change the trial ended on
]
RECORD = {
    "task": "untangle",
    "method": "signature",
    "seed": 7,
    "grasps": [{"left": None, "right": 0.9}, {"left": 0.3, "right": 0.9}, {"left": 0.3, "right": None}, {}],
    "signatures": [[[1, 0]], [[0, 0]], [[0, 1]], [[0, 0]]],
    "regrasps": [{"iteration": 1, "candidates": 17, "best_cost": 3.5}, {"iteration": 3, "candidates": 4}],
    "milestones": [{"iteration": 3, "fixture": "loop2", "how": "signature"}],
    "events": [{"iteration": 2, "what": "signature changed"}],
}


def test_each_run_of_grasp_change_frames_is_one_change():
    assert grasp_change_runs(FRAMES) == [(2, 3), (6, 6), (8, 8)]
    assert grasp_change_runs([frame(1, "grasp change"), frame(2, "grasp change")]) == [(0, 0), (1, 1)]


def test_the_markers_follow_the_record():
    found = markers(RECORD, FRAMES)
    changes = [m for m in found if m["kind"] == "grasp-change"]
    # on the first frame after each change's motion (the last frame for a change the trial ended on)
    assert [(m["frame"], m["change"]) for m in changes] == [(4, 1), (7, 2), (8, 3)]
    assert changes[0]["label"] == "iteration 1: grasp change 1 to left 0.30, right 0.90, G_L [[0, 0]]"
    assert changes[1]["label"].startswith("iteration 3: hand-over 2 to left 0.30, right free")
    calls = [m for m in found if m["kind"] == "plan-grasp"]
    # on the state each call planned from: the frame before its iteration's
    assert [m["frame"] for m in calls] == [1, 5] and "none feasible" in calls[1]["label"]
    assert [m["frame"] for m in found if m["kind"] == "milestone"] == [6]
    assert [m["frame"] for m in found if m["kind"] == "event"] == [5]
    assert [m["frame"] for m in found] == sorted(m["frame"] for m in found)


@pytest.fixture(scope="module")
def page():
    world = make_trial("threading", 0).world  # made in a tenth of a second, with a skeleton and a grasp loop
    recorder = TrajectoryRecorder(world, task="threading", method="signature", seed=0)
    recorder.frame(world, caption(0, "start", world))
    record = {"task": "threading", "method": "signature", "seed": 0, "signatures": [[[0, 0, 0]]], "success": False}
    record["regrasps"] = [{"iteration": 0, "candidates": 1, "best_cost": float("inf"), "results": []}]
    return replay_html(record, recorder.trajectory())


def test_the_page_is_one_file_with_nothing_to_fetch(page):
    assert page.count("<script") == 3 and not re.search(r"""(src|href)\s*=\s*["']?(https?:|//)""", page)
    assert "default-src 'none'" in page  # the content security policy refuses any request
    assert "Copyright 2010-2026 three.js authors" in page and "SPDX-License-Identifier: MIT" in page
    data = json.loads(re.search(r'<script id="trial" type="application/json">(.*?)</script>', page, re.S)[1])
    assert len(data["frames"]) == 1 and data["regrasps"][0]["best_cost"] is None  # JSON has no infinity
    assert sorted(data["skeleton"]) == ["loop1", "loop2", "loop3"]
