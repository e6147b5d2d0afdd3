"""A recorder sees every control step and the executed grasp change, and recording changes nothing in the trial."""

from __future__ import annotations

from pathlib import Path

from ropeplan.sim import make_trial
from ropeplan.tasks.registry import run_task

ROOT = Path(__file__).resolve().parents[2]
TIMINGS = ("wall_time_s", "planning_times_s", "mpc_times_s", "phase_times_s")


class Frames:
    def __init__(self) -> None:
        self.captions: list[str] = []
        self.times: list[float] = []

    def frame(self, world, caption) -> None:
        self.captions.append(str(caption))
        self.times.append(float(world.data.time))


def test_the_video_shows_the_grasp_change_and_the_trial_is_the_same(monkeypatch):
    # Pulling trial 0 starts with nothing grasped: the example plug-in's one random grasp change is made at the
    # first iteration, in the candidate workers (as every benchmark trial plans)
    monkeypatch.chdir(ROOT)
    spec = "examples/random_regrasp.py:RandomRegrasp"
    plain = run_task(make_trial("pulling", 0).world, "pulling", spec, seed=0, max_iterations=3).to_dict()
    frames = Frames()
    shown = run_task(make_trial("pulling", 0).world, "pulling", spec, seed=0, max_iterations=3, recorder=frames)
    recorded = shown.to_dict()
    assert len(recorded["grasps"]) == 2, "the grasp change was executed"
    # recording is not part of the protocol: both records name the same one, and the trial is the same
    assert recorded["config"]["protocol"] == plain["config"]["protocol"]
    assert {k: v for k, v in recorded.items() if k not in TIMINGS} == {
        k: v for k, v in plain.items() if k not in TIMINGS
    }
    captions = frames.captions
    assert captions[0].startswith("iteration 0 | start")
    changes = [c for c in captions if "| grasp change |" in c]
    assert len(changes) > 10  # the release, the arm's motion, the grasp, the settling: one frame per 0.2 s
    assert [c.split(" | ")[1] for c in captions[-3:]] == ["MPPI"] * 3  # then one frame per control step
    assert captions.index(changes[0]) == 1 and all("G_L [" in c for c in captions)
    change_times = frames.times[1 : 1 + len(changes)]
    assert change_times == sorted(change_times) and change_times[-1] - change_times[0] > 2.0  # seconds of motion
