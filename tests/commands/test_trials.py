"""``ropeplan run --trajectory``: the path is checked before the trial, and the record names the file relative to
itself."""

from __future__ import annotations

import os

from ropeplan.cli import main
from ropeplan.commands.trials import trajectory_reference


def test_a_trajectory_path_that_cannot_be_written_stops_the_run_at_once(tmp_path, capsys):
    assert main(["run", "pulling", "--trajectory", str(tmp_path / "missing" / "trial.npz")]) == 2
    assert "--trajectory" in capsys.readouterr().err


def test_the_record_names_its_trajectory_relative_to_itself(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    assert trajectory_reference("out/trial.npz", "out/trial.json") == "trial.npz"
    assert trajectory_reference(str(tmp_path / "t.npz"), "out/trial.json") == os.path.join("..", "t.npz")
    assert trajectory_reference("trial.npz", None) == "trial.npz"
