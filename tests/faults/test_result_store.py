"""A result directory with files that are not records (truncated, hand-edited, foreign) is never blocked by them, and
a resume never mixes records made with other settings."""

from __future__ import annotations

import json
import os
import tempfile

import pytest

from ropeplan.bench import TrialSpec, failed_record, report, summarize
from ropeplan.bench import resume as resume_module
from ropeplan.bench import runner as runner_module
from ropeplan.bench.resume import resume_conflict
from ropeplan.bench.runner import run_trials
from ropeplan.bench.store import RecordError, load_records, read_record, remove_stale, write_record
from ropeplan.cli import main
from ropeplan.tasks.record import TrialEnd


def _record(task="untangle", method="signature", seed=0, *, success=True, **config):
    """A record; ``config`` goes into its ``config`` (``config_method``: as ``config["method"]``)."""
    if "config_method" in config:
        config["method"] = config.pop("config_method")
    return {
        "task": task,
        "method": method,
        "seed": seed,
        "success": success,
        "reason": "reached" if success else "iteration limit",
        "iterations": 10,
        "sim_time_s": 12.0,
        "wall_time_s": 30.0,
        "grasps": [{"left": None, "right": 1.0}],
        "config": {"scene_settings": {}, **config},
        "schema_version": 2,
    }


def _store(root, *records):
    for r in records:
        write_record(TrialSpec(r["task"], r["method"], r["seed"]).path(root), r)


BAD_FILES = {
    "truncated": lambda: json.dumps(_record(seed=1))[:57],
    "a list": lambda: "[1, 2, 3]",
    "null": lambda: "null",
    "no success": lambda: json.dumps({k: v for k, v in _record(seed=1).items() if k != "success"}),
    "success as text": lambda: json.dumps({**_record(seed=1), "success": "yes"}),
    "negative time": lambda: json.dumps({**_record(seed=1), "wall_time_s": -1}),
    "another seed": lambda: json.dumps(_record(seed=7)),
    "another method": lambda: json.dumps(_record(method="tamp5", seed=1)),
    "not UTF-8": lambda: "\udcff",
}
REASONS = {
    "truncated": "invalid JSON",
    "a list": "expected a JSON object, got list",
    "null": "expected a JSON object, got NoneType",
    "no success": "no 'success'",
    "success as text": "'success' is str, expected bool",
    "negative time": "'wall_time_s' is -1",
    "another seed": "holds seed 7",
    "another method": "method 'tamp5' in the directory of method 'signature'",
    "not UTF-8": "unreadable",
}


def _write_bad(path, kind):
    path.parent.mkdir(parents=True, exist_ok=True)
    text = BAD_FILES[kind]()
    path.write_bytes(text.encode("utf-8", "surrogateescape"))


@pytest.mark.parametrize("kind", sorted(BAD_FILES))
def test_a_file_that_is_not_a_record_is_named_and_left_out(tmp_path, kind):
    _store(tmp_path, _record(seed=0), _record(seed=2, success=False))
    bad = tmp_path / "untangle" / "signature" / "seed_1.json"
    _write_bad(bad, kind)
    with pytest.raises(RecordError) as exc:
        read_record(bad)
    assert exc.value.path == bad and REASONS[kind] in exc.value.reason
    skipped: list[RecordError] = []
    groups = load_records(tmp_path, skipped=skipped)
    assert [r["seed"] for r in groups[("untangle", "signature")]] == [0, 2]
    assert [e.path for e in skipped] == [bad]
    (row,) = summarize(tmp_path)
    assert (row["success"], row["trials"]) == (1, 2)


def test_table_and_report_warn_and_say_how_many_were_left_out(tmp_path, capsys):
    _store(tmp_path, _record(seed=0))
    bad = tmp_path / "untangle" / "signature" / "seed_1.json"
    _write_bad(bad, "truncated")
    assert main(["table", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert "| untangle | signature | 1/1 |" in captured.out
    assert f"warning: left out {bad}: not a trial record (invalid JSON" in captured.err
    assert "1 file(s) left out of the table" in captured.err
    written = report(tmp_path, with_plots=False)
    text = written[0].read_text()
    assert f"1 file(s) in the directory are not valid records and are left out: {bad} (invalid JSON" in text


def _fake_trials(monkeypatch, ran):
    """Trials that finish at once with a record (the store's logic is what is tested, not the planner)."""

    def fake(spec, *, iterations=None, timeout=0.0, processes=None, cores=None, trajectory=None):
        ran.append(spec.seed)
        return {**_record(spec.task, spec.method, spec.seed), "config": {"scene_settings": spec.settings}}

    monkeypatch.setattr(runner_module, "run_trial", fake)


def test_a_resume_moves_a_corrupt_record_aside_and_runs_its_trial_again(tmp_path, monkeypatch):
    _store(tmp_path, _record(seed=0, software=resume_module.software_versions()))
    bad = tmp_path / "untangle" / "signature" / "seed_1.json"
    _write_bad(bad, "truncated")
    ran: list[int] = []
    warnings: list[str] = []
    _fake_trials(monkeypatch, ran)
    specs = [TrialSpec("untangle", "signature", s) for s in range(3)]
    records = run_trials(specs, tmp_path, on_warning=warnings.append, handle_signals=False)
    assert ran == [1, 2] and [r["seed"] for r in records] == [0, 1, 2]
    aside = bad.with_name("seed_1.json.corrupt")
    assert aside.read_text() == BAD_FILES["truncated"]()
    assert read_record(bad)["seed"] == 1
    assert any(str(bad) in w and "moved aside" in w for w in warnings)
    assert any(f"moved {bad} to {aside}" == w for w in warnings)


def _protocol(task, iterations):
    return {"protocol": resume_module.protocol_config(task, iterations)}


@pytest.mark.parametrize(
    ("made", "iterations", "message"),
    [
        (lambda: _protocol("untangle", 5), None, "--iterations 5, not the protocol's budget"),
        (lambda: _protocol("untangle", None), 5, "the protocol's budget, not --iterations 5"),
        (lambda: _protocol("untangle", 40), 50, "--iterations 40, not --iterations 50"),
        (lambda: {"software": {"mujoco": "2.3.7", "ompl": "1.6.0", "mink": "0.0.5"}}, None, "mujoco 2.3.7, ompl 1.6.0"),
    ],
)
def test_a_resume_refuses_records_made_with_other_settings(tmp_path, monkeypatch, made, iterations, message):
    _store(tmp_path, _record(seed=0, **made()))
    bad = tmp_path / "untangle" / "signature" / "seed_1.json"
    _write_bad(bad, "truncated")
    ran: list[int] = []
    _fake_trials(monkeypatch, ran)
    specs = [TrialSpec("untangle", "signature", s) for s in range(2)]
    with pytest.raises(ValueError, match=r"seed_0\.json: this record was made with") as exc:
        run_trials(specs, tmp_path, iterations=iterations, handle_signals=False)
    assert message in str(exc.value)
    assert ran == [] and bad.exists() and not bad.with_name("seed_1.json.corrupt").exists()  # nothing changed


def test_a_refused_resume_names_the_directory_constraints_when_the_software_differs(tmp_path, monkeypatch):
    _store(tmp_path, _record(seed=0, software={"mujoco": "2.3.7", "ompl": "1.6.0", "mink": "0.0.5"}))
    specs = [TrialSpec("untangle", "signature", 0)]
    ran: list[int] = []
    _fake_trials(monkeypatch, ran)
    with pytest.raises(ValueError, match=r"own result directory$"):  # no constraints file: no install advice
        run_trials(specs, tmp_path, handle_signals=False)
    (tmp_path / "constraints.txt").write_text("mujoco==2.3.7\n")
    with pytest.raises(ValueError, match=r"mujoco 2\.3\.7.*-c .*constraints\.txt$"):
        run_trials(specs, tmp_path, handle_signals=False)
    assert ran == []


def test_a_record_of_another_method_configuration_is_refused():
    pytest.importorskip("mujoco")
    now = resume_module.method_config("untangle", "signature")
    assert now is not None and now["whole_body"] is True
    spec = TrialSpec("untangle", "signature", 0)
    assert resume_conflict(_record(**{"config_method": now}), spec, None) is None
    old = {**now, "whole_body": False, "blocklist_rule": "paper"}
    why = resume_conflict(_record(**{"config_method": old}), spec, None)
    assert why == "another configuration of signature (differing in blocklist_rule, whole_body)"
    # a crash record has no configuration to compare: its scene settings decide
    assert resume_conflict(failed_record(spec, TrialEnd.CRASHED, " (exit 1): boom"), spec, 5) is None


def test_what_killed_runs_left_behind_is_removed(tmp_path):
    dead = 2**22 + 12345  # above Linux's default pid_max: no such process
    method_dir = tmp_path / "untangle" / "signature"
    method_dir.mkdir(parents=True)
    stale = method_dir / f"seed_3.json.{dead}.abcd.tmp"
    live = method_dir / f"seed_4.json.{os.getpid()}.abcd.tmp"
    stale.write_text("{")
    live.write_text("{")
    trial_dir = tempfile.mkdtemp(prefix=f"ropeplan-trial-{dead}-")
    mine = tempfile.mkdtemp(prefix=f"ropeplan-trial-{os.getpid()}-")
    try:
        removed = remove_stale(tmp_path)
        assert set(map(str, removed)) == {str(stale), trial_dir}
        assert live.exists() and os.path.isdir(mine) and not os.path.exists(trial_dir)
    finally:
        os.rmdir(mine)


def test_a_record_of_another_protocol_or_layout_is_refused_naming_what_differs():
    pytest.importorskip("mujoco")
    spec = TrialSpec("threading", "signature", 0)
    now = resume_module.protocol_config("threading", None)
    method = resume_module.method_config("threading", "signature")
    record = _record(task="threading", **{"config_method": method, "protocol": now})
    assert resume_conflict(record, spec, None) is None

    def made_with(protocol):
        return {**record, "config": {**record["config"], "protocol": protocol}}

    # another motion clearance is another experiment, and the refusal says where it differs
    other = json.loads(json.dumps(now))
    other["loop"]["plan_grasp"]["execution"]["motion"]["clearance"] = 0.005
    why = resume_conflict(made_with(other), spec, None)
    assert why == "another threading protocol (differing in loop.plan_grasp.execution.motion.clearance)"
    # a setting that is missing is a difference too
    missing = json.loads(json.dumps(now))
    del missing["loop"]["plan_grasp"]["execution"]["motion"]["self_collision"]
    assert resume_conflict(made_with(missing), spec, None).endswith(
        "(differing in loop.plan_grasp.execution.motion.self_collision)"
    )
    # the candidate workers' count changes no trial of a protocol with seeded plans: the same experiment
    workers = json.loads(json.dumps(now))
    workers["loop"]["planning_workers"] = 3
    assert resume_conflict(made_with(workers), spec, None) is None
    # a record of the layout before protocols (its loop's settings under "threading") is another experiment
    old = {k: v for k, v in record.items() if k != "schema_version"}
    assert resume_conflict(old, spec, None).startswith("an earlier record layout (schema 1")
