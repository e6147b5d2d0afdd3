"""A store that reads anything: a record or cache file that is malformed, foreign or hostile is skipped (or
repaired) with a warning naming it, and the rest is used; a trial the harness ended is no result."""

from __future__ import annotations

import json
import os

import pytest

from ropeplan.bench import TrialSpec, failed_record, report, summarize
from ropeplan.bench.runner import folder_conflict, run_trials
from ropeplan.bench.store import load_records, read_record
from ropeplan.cli import main
from ropeplan.tasks.record import TrialEnd

from .records import fake_trials, record, store

HOSTILE = {
    "nested 200,000 deep": lambda: '{"a": ' * 200_000 + "1" + "}" * 200_000,
    "wall time 1e308": lambda: json.dumps({**record(seed=1), "wall_time_s": 1e308}),
    "a 5,000-digit seed": lambda: json.dumps(record(seed=1)).replace('"seed": 1', '"seed": ' + "9" * 5000),
    "software as a string": lambda: json.dumps({**record(seed=1), "config": {"software": "mujoco 4"}}),
    "protocol as a list": lambda: json.dumps({**record(seed=1), "config": {"protocol": [1]}}),
    "an unknown end": lambda: json.dumps({**record(seed=1), "end": "exploded"}),
    "grasps of numbers": lambda: json.dumps({**record(seed=1), "grasps": [1, 2]}),
}
REASONS = {
    "nested 200,000 deep": "nested too deeply",
    "wall time 1e308": "'wall_time_s' is 1e+308, expected a number of seconds in [0, 1e+09]",
    "a 5,000-digit seed": "an integer of 5000 digits",
    "software as a string": "config 'software' is str, expected dict",
    "protocol as a list": "config 'protocol' is list, expected dict",
    "an unknown end": "'end' is 'exploded'",
    "grasps of numbers": "'grasps' holds an item that is not an object",
}


@pytest.mark.parametrize("kind", sorted(HOSTILE))
def test_a_hostile_record_is_named_and_left_out_and_nothing_stops(tmp_path, capsys, kind):
    store(tmp_path, record(seed=0), record(seed=2, success=False))
    bad = tmp_path / "untangle" / "signature" / "seed_1.json"
    bad.write_text(HOSTILE[kind]())
    skipped: list = []
    assert [r["seed"] for r in load_records(tmp_path, skipped=skipped)[("untangle", "signature")]] == [0, 2]
    assert [e.path for e in skipped] == [bad] and REASONS[kind] in skipped[0].reason
    assert main(["table", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert "| untangle | signature | 1/2 |" in captured.out and f"warning: left out {bad}" in captured.err
    assert main(["report", str(tmp_path), "--no-plots"]) == 0
    assert REASONS[kind] in (tmp_path / "report.md").read_text()


@pytest.mark.parametrize("kind", ["/dev/zero", "a FIFO", "a directory"])
def test_a_record_that_is_no_regular_file_is_refused_without_reading_it(tmp_path, kind):
    store(tmp_path, record(seed=0))
    bad = tmp_path / "untangle" / "signature" / "seed_1.json"
    if kind == "/dev/zero":
        bad.symlink_to("/dev/zero")
    elif kind == "a FIFO":
        os.mkfifo(bad)  # opening it for reading would wait for a writer forever
    else:
        bad.mkdir()
    skipped: list = []
    assert list(load_records(tmp_path, skipped=skipped)) == [("untangle", "signature")]
    assert [str(e.path) for e in skipped] == [str(bad)] and "not a regular file" in skipped[0].reason


def test_a_huge_record_file_is_refused_at_its_size(tmp_path, monkeypatch):
    from ropeplan.bench import store as store_module

    monkeypatch.setattr(store_module, "MAX_RECORD_BYTES", 1000)
    path = tmp_path / "untangle" / "signature" / "seed_0.json"
    store(tmp_path, {**record(seed=0), "distances": [0.5] * 1000})
    with pytest.raises(ValueError, match=r"more than the limit of 1000 bytes"):
        read_record(path)


def _harness_failure(spec, end=TrialEnd.TIMED_OUT):
    return failed_record(spec, end, " after 60 s", 60.0, infrastructure=True)


def test_harness_failures_are_left_out_of_the_rates_counted_apart_and_run_again(tmp_path, monkeypatch, capsys):
    specs = [TrialSpec("untangle", "signature", s) for s in range(4)]
    store(tmp_path, record(seed=0), record(seed=1, success=False))
    store(
        tmp_path,
        _harness_failure(specs[2]),
        failed_record(specs[3], TrialEnd.CRASHED, " (killed)", 1.0, infrastructure=True),
    )
    [row] = summarize(tmp_path)
    assert (row["success"], row["trials"]) == (1, 2)  # 1/2, not 1/4
    report(tmp_path, with_plots=False)
    assert "Trials the harness ended (timed out, killed" in (tmp_path / "report.md").read_text()
    assert "untangle signature: seeds 2, 3" in (tmp_path / "report.md").read_text()
    assert main(["table", str(tmp_path)]) == 0
    assert "2 trial(s) ended by the harness" in capsys.readouterr().out
    ran: list[int] = []
    fake_trials(monkeypatch, ran)
    kept = run_trials(specs, tmp_path, handle_signals=False, rerun_infrastructure=False)
    assert ran == [] and kept[2]["end"] == "timed out"
    run_trials(specs, tmp_path, handle_signals=False)  # by default a resume runs them again
    assert ran == [2, 3] and [r["trials"] for r in summarize(tmp_path)] == [4]


def test_a_timed_out_trial_is_recorded_as_the_harnesss_failure(tmp_path, monkeypatch):
    from ropeplan.bench import runner as runner_module

    monkeypatch.setattr(runner_module, "trial_command", lambda *a, **k: ["sleep", "30"])
    rec = runner_module.run_trial(TrialSpec("untangle", "signature", 0), timeout=0.5)
    assert rec is not None and rec["end"] == "timed out" and rec["infrastructure"] is True


def test_one_experiment_per_folder_whatever_the_seeds(tmp_path, monkeypatch):
    ran: list[int] = []
    fake_trials(monkeypatch, ran)
    first = [TrialSpec("untangle", "signature", s) for s in (0, 1)]
    run_trials(first, tmp_path, iterations=2, handle_signals=False)
    later = [TrialSpec("untangle", "signature", s) for s in (2, 3)]
    with pytest.raises(ValueError) as exc:
        run_trials(later, tmp_path, iterations=3, handle_signals=False)
    assert "seed_0.json: this record was made with --iterations 2, not --iterations 3" in str(exc.value)
    assert ran == [0, 1]
    # another method of the same task in the same folder must share the protocol too
    why = folder_conflict(tmp_path, [TrialSpec("untangle", "tamp5", 0)], None)
    assert why is not None and "--iterations 2, not the protocol's budget" in why
    assert folder_conflict(tmp_path, [TrialSpec("untangle", "tamp5", 0)], 2) is None


def test_the_verdict_cache_is_checked_and_a_broken_one_is_rewritten(tmp_path, capsys):
    pytest.importorskip("mujoco")
    from ropeplan.tasks import acceptance

    key = {"rule": 2, "seed": 0}
    path = tmp_path / "verdict.json"
    for text in ("null", "[1]", '{"verdicts": {"0": null}}', "{" * 100_000):
        path.write_text(text)
        assert acceptance._read(path, key) == {}
        assert f"warning: {path}: verdict cache not used" in capsys.readouterr().err
    verdicts = {"0": "not a trap: MPPI alone reached the goal at iteration 47", "1": None}
    acceptance._write(path, {"key": key, "verdicts": verdicts, "check": acceptance._check(key, verdicts)})
    assert acceptance._read(path, key) == verdicts
    forged = json.loads(path.read_text())
    forged["verdicts"]["0"] = None  # a draw MPPI solved, made a trial by hand
    path.write_text(json.dumps(forged))
    assert acceptance._read(path, key) == {}
    assert "do not match its check" in capsys.readouterr().err
