"""``ropeplan report DIR --html``: a row per trial, linking the replay of each one that kept its trajectory."""

from __future__ import annotations

import json

from ropeplan.cli import main
from ropeplan.sim import make_trial
from ropeplan.tasks.record import TrialEnd, TrialRecord
from ropeplan.tasks.recording import caption
from ropeplan.tasks.trajectory import TrajectoryRecorder


def test_the_page_links_the_replay_of_each_trial_with_a_trajectory(tmp_path):
    world = make_trial("threading", 0).world  # made in a tenth of a second
    trials = tmp_path / "results" / "threading" / "signature"
    trials.mkdir(parents=True)
    for seed in (0, 1):
        record = TrialRecord.start(world, "signature", seed)
        record.finish(TrialEnd.ITERATION_LIMIT)
        if seed == 0:  # seed 1 kept no trajectory
            states = TrajectoryRecorder(world, task="threading", method="signature", seed=seed)
            states.frame(world, caption(0, "start", world))
            states.save(trials / "seed_0.npz")
            record.trajectory = "seed_0.npz"
        (trials / f"seed_{seed}.json").write_text(json.dumps(record.to_dict()))
    out = tmp_path / "report"
    assert main(["report", str(tmp_path / "results"), "--out", str(out), "--no-plots", "--html"]) == 0
    page = (out / "report.html").read_text()
    assert page.count('<a href="replays/threading/signature/seed_0.html">replay</a>') == 1
    assert page.count("<td>threading</td><td>signature</td>") == 3  # the table's row and two trials
    replay = out / "replays" / "threading" / "signature" / "seed_0.html"
    assert replay.exists() and not (replay.parent / "seed_1.html").exists()
