"""A trial as a library call: the spec is checked at the boundary, and the record carries its provenance."""

from __future__ import annotations

import pytest

from ropeplan import __version__
from ropeplan.provenance import machine, revision, software_versions
from ropeplan.tasks.experiment import TrialSpec, run_experiment
from ropeplan.tasks.record import SCHEMA_VERSION
from tests.scenes import ANY

pytest.importorskip("mujoco")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"task": "knotting"}, "task: expected one of"),
        ({"method": "wang"}, "method: 'wang' is not a method of untangle"),
        ({"seed": -1}, r"seed: expected an integer seed in \[0, "),
        ({"iterations": 0}, "iterations: expected a positive integer or None, got 0"),
        ({"scene_settings": [("route_levels", [1])]}, "scene_settings: expected a mapping"),
    ],
)
def test_a_bad_spec_is_refused_naming_the_field(kwargs, message):
    # the spec's own fields when it is made; the method (a registry's) when it is checked, before any trial runs
    with pytest.raises(ValueError, match=message):
        TrialSpec(**{"task": "untangle", "method": "signature", "seed": 0, **kwargs}).check()
    with pytest.raises(ValueError, match=message):
        run_experiment(TrialSpec(**{"task": "untangle", "method": "signature", "seed": 0, **kwargs}))


def test_a_library_caller_gets_the_record_with_its_provenance():
    spec = TrialSpec("untangle", "signature", 0, scene_settings={"goal_radius": 0.05, **ANY}, iterations=2)
    record = run_experiment(spec)
    assert (record.task, record.method, record.seed, record.iterations) == ("untangle", "signature", 0, 2)
    config = record.config
    assert list(config) == ["version", "software", "provenance", "scene", "scene_settings", "protocol", "method"]
    assert config["version"] == __version__ and config["software"] == software_versions()
    assert config["scene_settings"] == {"goal_radius": 0.05, **ANY} and config["scene"]["goal_radius"] == 0.05
    assert config["protocol"]["loop"]["max_iterations"] == 2 and config["method"]["name"] == "signature"
    assert config["protocol"]["loop"]["budget_s"] == 90.0  # the protocol's budget, capped here at 2 iterations
    # where it ran: this machine, and the revision of this checkout (a clean tree or not)
    assert config["provenance"]["machine"] == machine()
    assert config["provenance"]["revision"] == revision()
    assert record.schema_version == SCHEMA_VERSION == 6
    assert record.cpu_time_s > 0  # its cost (how CPU seconds are counted: tests/faults/test_processes.py)
    assert record.controller_time_s == pytest.approx(2 * 0.3)  # two control steps of the protocol's 0.3 s


def test_the_phase_clock_counts_each_second_once_under_the_innermost_phase(monkeypatch):
    import ropeplan.timing as timing

    now = [0.0]
    monkeypatch.setattr(timing.time, "perf_counter", lambda: now[0])
    clock = timing.PhaseClock()
    with clock.phase("candidate_execution"):
        now[0] += 1.0
        with clock.phase("ik"):
            now[0] += 2.0
        now[0] += 0.5
        with clock.phase("motion_planning"):
            now[0] += 3.0
    now[0] += 10.0  # outside every phase: not counted
    clock.add({"ik": 1.0, "signature": 0.25})  # a worker's totals
    assert clock.totals() == {"signature": 0.25, "ik": 3.0, "motion_planning": 3.0, "candidate_execution": 1.5}


def test_a_record_says_where_its_time_went(tmp_path):
    import json

    from ropeplan.bench.report import phase_table, phases

    spec = TrialSpec("untangle", "signature", 0, scene_settings=ANY, iterations=2)
    record = run_experiment(spec)
    times = record.phase_times_s
    assert {"generation", "mppi", "physics", "signature"} <= set(times) and all(t >= 0 for t in times.values())
    assert times["mppi"] <= record.wall_time_s  # no candidate was planned in two iterations: no worker seconds
    path = tmp_path / "untangle" / "signature" / "seed_0.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(record.to_dict()))
    (row,) = phases(tmp_path)
    assert row["trials"] == row["of"] == 1 and row["mppi"] == pytest.approx(times["mppi"])
    assert phase_table([row]).splitlines()[0].startswith("| task | method | trials | wall (s) | generation | mppi |")


def test_the_robot_is_part_of_the_spec_and_of_the_experiment():
    from ropeplan.bench import failed_record
    from ropeplan.bench.resume import resume_conflict
    from ropeplan.bench.runner import trial_command
    from ropeplan.tasks.record import TrialEnd

    with pytest.raises(
        ValueError, match=r"robot: expected one of \['val', 'openarm'\] or a 'module:name' spec, got 'ur5'"
    ):
        TrialSpec("untangle", "signature", 0, robot="ur5").check()
    spec = TrialSpec.with_settings("untangle", "signature", 3, None, "openarm")
    import json

    assert json.loads(trial_command(spec, "t.json")[3])["robot"] == "openarm"
    made_with_val = {
        **failed_record(TrialSpec("untangle", "signature", 3), TrialEnd.CRASHED),
        "config": {"scene_settings": {}},
    }
    assert resume_conflict(made_with_val, spec, None) == "the robot 'val', not 'openarm'"
    assert resume_conflict(failed_record(spec, TrialEnd.CRASHED), spec, None) is None


def test_a_trial_runs_on_openarm():
    pytest.importorskip("openarm_mujoco", reason="OpenArm's model package (ropeplan[openarm])")
    record = run_experiment(TrialSpec("untangle", "signature", 0, scene_settings=ANY, iterations=2, robot="openarm"))
    assert record.config["robot"] == "openarm" and record.iterations == 2
    assert record.config["scene"]["name"] == "untangle"


def test_a_trial_end_is_typed_and_old_records_get_theirs_from_their_reason():
    from ropeplan.tasks.record import TrialEnd, TrialRecord

    record = TrialRecord("untangle", "signature", 0)
    record.finish(TrialEnd.ITERATION_LIMIT, " (2 of 3 fixtures threaded)")
    assert (record.success, record.end, record.reason) == (
        False,
        "iteration limit",
        "iteration limit (2 of 3 fixtures threaded)",
    )
    record.finish(TrialEnd.REACHED)
    assert (record.success, record.end, record.reason) == (True, "reached", "reached")
    again = TrialRecord.from_dict(record.to_dict())
    assert again == record and TrialEnd.of(again.to_dict()) is TrialEnd.REACHED
    # a record written before `end` existed (every record in docs/results/ of 2026-12-16): its reason names the end
    old = {k: v for k, v in record.to_dict().items() if k != "end"}
    for reason, end in [
        ("unstable: mjWARN_BADQACC", TrialEnd.UNSTABLE),
        ("iteration limit", TrialEnd.ITERATION_LIMIT),
        ("timed out after 3 s", TrialEnd.TIMED_OUT),
        ("crashed (exit 1): boom", TrialEnd.CRASHED),
        ("no valid trial: 15 attempts", TrialEnd.NO_TRIAL),
    ]:
        assert TrialEnd.of({**old, "reason": reason}) is end
        assert TrialRecord.from_dict({**old, "reason": reason, "success": False}).end == end.value
    assert TrialEnd.of({"reason": ""}) is None  # a trial still running names none


def test_one_spec_is_a_benchmarks_key_its_workers_json_and_a_record_file():
    from ropeplan.bench import TrialSpec as BenchSpec

    assert BenchSpec is TrialSpec  # one trial spec for the library, ropeplan run and the benchmark
    spec = TrialSpec("threading", "wang", 3, {"b": 1, "a": [2]}, iterations=5)
    # the settings are kept read-only, in one order: equal specs are one key
    assert list(spec.scene_settings) == ["a", "b"]
    assert {spec: 1}[TrialSpec("threading", "wang", 3, {"a": [2], "b": 1}, 5)] == 1
    with pytest.raises(TypeError):
        spec.scene_settings["a"] = 0  # type: ignore[index]
    assert TrialSpec(**spec.to_json()) == spec
    assert spec.path("out").as_posix() == "out/threading/wang/seed_3.json"
    with pytest.raises(ValueError, match="scene_settings: expected JSON values"):
        TrialSpec("untangle", "signature", 0, {"goal_radius": float("nan")})
    with pytest.raises(ValueError, match="task: a scene file's task is one of"):
        TrialSpec("untangle", "signature", 0, scene_file="scene.toml")
