from __future__ import annotations

import json

from ropeplan.bench import TrialSpec, run_trials, summarize, table


def test_trials_run_in_processes_write_records_and_resume(tmp_path):
    specs = [TrialSpec("untangle", "signature", 0), TrialSpec("untangle", "no-signature", 0)]
    seen = []
    records = run_trials(
        specs, tmp_path, iterations=1, timeout=300, on_result=lambda s, r, reused: seen.append((s.method, reused))
    )
    assert seen == [("signature", False), ("no-signature", False)]
    for spec, rec in zip(specs, records, strict=True):
        assert spec.path(tmp_path).exists()
        assert rec["reason"] == "iteration limit"  # one iteration is not enough
        assert rec["seed"] == 0 and rec["method"] == spec.method and rec["task"] == "untangle"
    # a second call keeps the records instead of running again
    seen.clear()
    again = run_trials(specs, tmp_path, iterations=1, on_result=lambda s, r, reused: seen.append(reused))
    assert seen == [True, True]
    assert again == records
    rows = summarize(tmp_path)
    assert [(r["method"], r["success"], r["trials"]) for r in rows] == [("no-signature", 0, 1), ("signature", 0, 1)]
    assert "| untangle | signature | 0/1 |" in table(rows)


def test_a_crashed_trial_is_recorded_not_raised(tmp_path):
    records = run_trials([TrialSpec("untangle", "wang", 0)], tmp_path, timeout=120)
    assert records[0]["success"] is False
    assert records[0]["reason"].startswith("crashed (exit 2)")
    assert json.loads(TrialSpec("untangle", "wang", 0).path(tmp_path).read_text())["reason"] == records[0]["reason"]
