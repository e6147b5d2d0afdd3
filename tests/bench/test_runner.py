from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from importlib.metadata import version
from pathlib import Path

import pytest

from ropeplan.bench import (
    Progress,
    TrialSpec,
    csv_table,
    failed_record,
    invalid_seeds,
    record_settings,
    report,
    run_trials,
    software_summary,
    software_versions,
    stage_table,
    stages,
    summarize,
    table,
    update_table,
    wilson_interval,
)
from ropeplan.bench.runner import trial_command
from ropeplan.tasks.record import TrialEnd
from tests.scenes import ANY


def test_trials_run_in_processes_write_records_and_resume(tmp_path):
    specs = [TrialSpec.with_settings("untangle", m, 0, ANY) for m in ("signature", "no-signature")]
    seen = []
    records = run_trials(  # two trial processes at once
        specs,
        tmp_path,
        iterations=1,
        timeout=300,
        workers=2,
        on_result=lambda s, r, reused: seen.append((s.method, reused)),
    )
    assert sorted(seen) == [("no-signature", False), ("signature", False)]
    for spec, rec in zip(specs, records, strict=True):
        assert spec.path(tmp_path).exists()
        assert rec["reason"] == "iteration limit"  # one iteration is not enough
        assert rec["seed"] == 0 and rec["method"] == spec.method and rec["task"] == "untangle"
    assert not list(tmp_path.rglob("*.tmp"))
    # a second call keeps the records instead of running again
    seen.clear()
    again = run_trials(specs, tmp_path, iterations=1, on_result=lambda s, r, reused: seen.append(reused))
    assert seen == [True, True]
    assert again == records  # in specs order, however the trials finished
    with pytest.raises(ValueError, match="workers"):
        run_trials(specs, tmp_path, workers=0)
    for bad in (0, -5.0, float("nan")):
        with pytest.raises(ValueError, match="timeout: expected a positive number"):
            run_trials(specs, tmp_path / "other", timeout=bad)
    with pytest.raises(ValueError, match="iterations"):
        run_trials(specs, tmp_path / "other", iterations=0)
    assert not (tmp_path / "other").exists()
    rows = summarize(tmp_path)
    assert [(r["method"], r["success"], r["trials"]) for r in rows] == [("no-signature", 0, 1), ("signature", 0, 1)]
    assert "| untangle | signature | 0/1 |" in table(rows)


def test_a_crashed_trial_is_recorded_not_raised(tmp_path):
    records = run_trials([TrialSpec("untangle", "wang", 0)], tmp_path, timeout=120)
    assert records[0]["success"] is False
    assert records[0]["reason"].startswith("crashed (exit 2)")
    assert json.loads(TrialSpec("untangle", "wang", 0).path(tmp_path).read_text())["reason"] == records[0]["reason"]


def _trial_pids(parent: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(parent)], capture_output=True, text=True, check=False).stdout
    return [int(p) for p in out.split()]


def _bench(tmp_path, seeds: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "ropeplan", "bench", "untangle", "--seeds", seeds, "--iterations", "1"]
    cmd += ["--scene", "acceptance=any"]
    return subprocess.Popen(
        [*cmd, "--out", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )


def _wait_for(predicate, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not predicate():
        if time.monotonic() - t0 > timeout:
            raise AssertionError("timed out waiting")
        time.sleep(0.2)


def _kill_a_running_trial(bench: subprocess.Popen) -> None:
    """SIGKILL the trial process the benchmark is running now (on a loaded machine the one seen may end first)."""
    while True:
        _wait_for(lambda: bool(_trial_pids(bench.pid)))
        try:
            os.kill(_trial_pids(bench.pid)[0], signal.SIGKILL)
            return
        except (ProcessLookupError, IndexError):
            continue  # it ended between the look and the kill: take the next one


def test_a_killed_worker_is_recorded_and_an_interrupted_benchmark_resumes(tmp_path):
    spec = [TrialSpec.with_settings("untangle", "signature", s, ANY) for s in range(4)]
    bench = _bench(tmp_path, "0-3")
    try:
        # a trial runs; its worker process is killed mid-trial: recorded as a crash, the benchmark goes on
        _kill_a_running_trial(bench)
        _wait_for(lambda: any("killed" in s.path(tmp_path).read_text() for s in spec if s.path(tmp_path).exists()))
        k = next(
            i for i, s in enumerate(spec) if s.path(tmp_path).exists() and "killed" in s.path(tmp_path).read_text()
        )
        assert k <= 1, "two 1-iteration trials ended before the kill could land"
        # the next trial completes; then the whole benchmark is interrupted while the one after runs
        _wait_for(lambda: spec[k + 1].path(tmp_path).exists())
        _wait_for(lambda: bool(_trial_pids(bench.pid)))
    finally:
        os.killpg(bench.pid, signal.SIGKILL)
        bench.wait()
    killed = json.loads(spec[k].path(tmp_path).read_text())
    assert killed["success"] is False and killed["reason"].startswith("crashed (killed by signal 9)")
    assert killed["infrastructure"] is True  # the harness's failure, not the method's
    assert all(json.loads(s.path(tmp_path).read_text())["reason"] == "iteration limit" for s in spec[:k])
    finished = spec[k + 1].path(tmp_path).read_text()
    assert json.loads(finished)["reason"] == "iteration limit"
    software = json.loads(finished)["config"]["software"]
    assert software["mujoco"] == version("mujoco") and software["ompl"] == version("ompl")
    assert not spec[k + 2].path(tmp_path).exists()
    # the same command again runs the missing trials and the killed one (a harness failure is run again)
    kept = sum(s.path(tmp_path).exists() for s in spec) - 1
    again = _bench(tmp_path, "0-3")
    output, _ = again.communicate(timeout=300)
    assert again.returncode == 0, output
    assert spec[k + 1].path(tmp_path).read_text() == finished
    assert all(json.loads(s.path(tmp_path).read_text())["reason"] == "iteration limit" for s in spec)
    assert "4/4 trials" in output and output.count("kept") == kept
    here = f"mujoco {version('mujoco')}, ompl {version('ompl')}"
    assert f"software of the records: {here}: 4 records" in output


def _record(tmp_path, method: str, seed: int, success: bool, wall_s: float, sim_s: float, changes: int) -> None:
    path = TrialSpec("untangle", method, seed).path(tmp_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    grasps = [{"left": None, "right": 0.5}] * (changes + 1)
    rec = {"task": "untangle", "method": method, "seed": seed, "success": success, "reason": "x"}
    path.write_text(json.dumps({**rec, "wall_time_s": wall_s, "sim_time_s": sim_s, "grasps": grasps}))


def test_report_numbers_on_hand_made_records(tmp_path):
    # signature: 2 of 3 succeed, wall 60/120/180 s, sim 30/30/90 s, 1/2/3 grasp changes
    for seed, (ok, wall, sim, n) in enumerate([(True, 60, 30, 1), (True, 120, 30, 2), (False, 180, 90, 3)]):
        _record(tmp_path, "signature", seed, ok, wall, sim, n)
    _record(tmp_path, "tamp5", 0, False, 600, 120, 0)
    _record(tmp_path, "always-blocklist", 0, True, 60, 60, 1)  # 1/1: the interval's top is the rate itself
    rows = summarize(tmp_path)
    always, sig, tamp = rows
    assert always["rate_high"] == pytest.approx(1.0)
    assert (sig["method"], sig["success"], sig["trials"]) == ("signature", 2, 3)
    assert sig["wall_mean"] == pytest.approx(2.0) and sig["wall_std"] == pytest.approx(1.0)
    assert sig["wall_median"] == pytest.approx(2.0)
    assert sig["sim_mean"] == pytest.approx(0.5 * 5 / 3) and sig["sim_std"] == pytest.approx(0.5 * 3**0.5 / 3 * 2)
    assert sig["grasps_mean"] == pytest.approx(2.0) and sig["grasps_std"] == pytest.approx(1.0)
    assert (sig["rate_low"], sig["rate_high"]) == pytest.approx(wilson_interval(2, 3))
    assert (tamp["success"], tamp["trials"], tamp["wall_std"]) == (0, 1, 0.0)
    assert "| untangle | signature | 2/3 | 21-94 % | 2.0 (1.0) | 2.0 | - | 0.8 (0.6) | 2.0 (1.0) |" in table(rows)
    csv = csv_table(rows).splitlines()
    assert csv[0].startswith("task,method,success,trials,rate_low,rate_high,wall_mean")
    assert csv[2].startswith("untangle,signature,2,3,0.2077,0.9385,2.0000,1.0000,2.0000")
    written = report(tmp_path, tmp_path / "out")
    assert "Software of the records: not recorded: 5 records." in (tmp_path / "out" / "report.md").read_text()
    names = sorted(p.name for p in written)
    assert names == ["report.csv", "report.md", "untangle_paired.png", "untangle_success.png", "untangle_wall_time.png"]
    # seed 0: signature solved it, tamp5 did not (a win), always-blocklist did too (a tie)
    text = (tmp_path / "out" / "report.md").read_text()
    assert "| untangle | signature | tamp5 | 1 | 1 | 0 | 0 | 1 | 0 | - |" in text
    assert "| untangle | signature | always-blocklist | 1 | 0 | 0 | 1 | 1 | - | - |" in text
    for p in written:
        if p.suffix == ".png":
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_has_the_cpu_time_of_the_records_that_keep_it(tmp_path):
    # 60 s and 180 s of CPU: 2.0 (1.4) min; a record without it (made before CPU time was kept) is left out of it
    for seed, cpu in ((0, 60.0), (1, 180.0), (2, None)):
        _record(tmp_path, "tamp5", seed, False, 600, 120, 0)
        if cpu is not None:
            path = TrialSpec("untangle", "tamp5", seed).path(tmp_path)
            path.write_text(json.dumps({**json.loads(path.read_text()), "cpu_time_s": cpu}))
    (row,) = summarize(tmp_path)
    assert row["cpu_mean"] == pytest.approx(2.0) and row["cpu_std"] == pytest.approx(2**0.5)
    assert "| untangle | tamp5 | 0/3 | 0-56 % | 10.0 (0.0) | 10.0 | 2.0 (1.4) | 2.0 (0.0) | 0.0 (0.0) |" in table([row])


def test_software_summary_counts_the_versions_that_made_the_records():
    made = {"mujoco": "4.1.0", "ompl": "2.0.1", "numpy": "2.4.6"}
    recs = [{"config": {"software": made}}] * 2 + [{"config": {"software": {**made, "mujoco": "4.0.1"}}}, {}]
    assert software_summary(recs) == (
        "mujoco 4.0.1, ompl 2.0.1: 1 record; mujoco 4.1.0, ompl 2.0.1: 2 records; not recorded: 1 record"
    )
    here = software_versions()
    assert here["mujoco"] == version("mujoco") and here["python"].count(".") == 2


def test_wilson_interval_matches_known_values_and_checks_input():
    assert wilson_interval(7, 10) == pytest.approx((0.3968, 0.8922), abs=1e-4)
    assert wilson_interval(0, 5) == pytest.approx((0.0, 0.4345), abs=1e-4)
    with pytest.raises(ValueError, match="trials"):
        wilson_interval(0, 0)
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(4, 3)


def test_progress_line_counts_successes_and_estimates_time(capsys):
    p = Progress(4, width=8)
    p.update(TrialSpec("untangle", "signature", 0), {"success": True, "wall_time_s": 5.0}, True)
    line = p.update(TrialSpec("untangle", "signature", 1), {"success": False, "reason": "iteration limit"}, False)
    assert line.startswith("[####....] 2/4 trials, 1 successes, ETA ")
    assert "failure (iteration limit)" in line
    assert capsys.readouterr().out.count("\n") == 2


@pytest.mark.slow
def test_two_tiny_trials_on_ray(tmp_path):
    pytest.importorskip("ray")
    import ray

    specs = [TrialSpec.with_settings("untangle", "signature", s, ANY) for s in (0, 1)]
    try:
        records = run_trials(specs, tmp_path, iterations=1, timeout=300, ray_address="local")
    finally:
        ray.shutdown()
    assert [r["seed"] for r in records] == [0, 1]
    assert all(r["reason"] == "iteration limit" for r in records)
    assert all(s.path(tmp_path).exists() for s in specs)


def test_report_table_goes_between_the_markers_of_a_document(tmp_path):
    _record(tmp_path, "signature", 0, True, 60, 30, 1)
    doc = tmp_path / "README.md"
    doc.write_text("# x\n\n<!-- ropeplan report -->\n| old |\n<!-- /ropeplan report -->\n\nafter\n")
    update_table(doc, summarize(tmp_path))
    text = doc.read_text()
    assert "| old |" not in text and text.endswith("<!-- /ropeplan report -->\n\nafter\n")
    assert "| untangle | signature | 1/1 |" in text
    (tmp_path / "plain.md").write_text("no markers\n")
    with pytest.raises(ValueError, match="no '<!-- ropeplan report -->'"):
        update_table(tmp_path / "plain.md", [])
    # a named block: one document, several result directories
    doc.write_text(text + "<!-- ropeplan report lower -->\n<!-- /ropeplan report lower -->\n")
    _record(tmp_path, "signature", 1, False, 60, 30, 1)
    update_table(doc, summarize(tmp_path), block="lower")
    named = doc.read_text()
    assert named.startswith(text) and named.endswith(
        "| untangle | signature | 1/2 | 9-91 % | 1.0 (0.0) | 1.0 | - | 0.5 (0.0) | 1.0 (0.0) |\n"
        "<!-- /ropeplan report lower -->\n"
    )
    for bad in ("", "a b", "x-->"):
        with pytest.raises(ValueError, match="block: expected a name"):
            update_table(doc, [], block=bad)
    with pytest.raises(ValueError, match="no '<!-- ropeplan report upper -->'"):
        update_table(doc, [], block="upper")
    assert doc.read_text() == named


def _threading_record(tmp_path, method, seed, milestones):
    path = tmp_path / "threading" / method / f"seed_{seed}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    scene = {"fixtures": [{"x": 0.2}, {"x": 0.0}, {"x": -0.2}], "threading_order": ["loop1", "loop2", "loop3"]}
    rec = {"task": "threading", "method": method, "seed": seed, "success": False, "reason": "x", "grasps": []}
    ms = [{"subgoal": k, "fixture": f"loop{k + 1}", "signature": sig} for k, sig in milestones]
    path.write_text(
        json.dumps({**rec, "wall_time_s": 60, "sim_time_s": 60, "milestones": ms, "config": {"scene": scene}})
    )


def test_threading_stages_count_milestones_with_the_subgoal_signature(tmp_path):
    # seed 0 threads 1 and 2, then calls 3 done with fixture 3 unlinked; seed 1 gets 1 wrong and stops there;
    # seed 2 reaches 1 twice (only the first counts: wrong) and nothing else
    _threading_record(tmp_path, "wang", 0, [(0, [[1, 0, 0]]), (1, [[1, 1, 0]]), (2, [[1, 1, 0]])])
    _threading_record(tmp_path, "wang", 1, [(0, [[0, 0, 0]])])
    _threading_record(tmp_path, "wang", 2, [(0, [[-1, 0, 0]]), (0, [[1, 0, 0]])])
    _record(tmp_path, "signature", 0, True, 60, 30, 1)  # an Untangle record has no stages
    crashed = failed_record(TrialSpec("threading", "wang", 3), TrialEnd.CRASHED, " (exit 1): boom", 1.0)
    (tmp_path / "threading" / "wang" / "seed_3.json").write_text(json.dumps(crashed))
    rows = stages(tmp_path)
    got = [(r["method"], r["fixture"], r["reached"], r["threaded"], r["trials"]) for r in rows]
    assert got == [("wang", "loop1", 3, 1, 4), ("wang", "loop2", 1, 1, 4), ("wang", "loop3", 1, 0, 4)]
    assert "| threading | wang | 3 | loop3 | 1/4 | 0/1 |" in stage_table(rows)
    report(tmp_path, tmp_path / "out", with_plots=False)
    assert "## Threading stages" in (tmp_path / "out" / "report.md").read_text()
    doc = tmp_path / "RESULTS.md"
    doc.write_text(
        "<!-- ropeplan report -->\n<!-- /ropeplan report -->\ntext\n<!-- ropeplan stages -->\n| old |\n"
        "<!-- /ropeplan stages -->\nend\n"
    )
    update_table(doc, summarize(tmp_path), rows)
    text = doc.read_text()
    assert "| old |" not in text and "| threading | wang | 1 | loop1 | 3/4 | 1/3 |" in text
    assert text.index("| untangle | signature | 1/1 |") < text.index("text") < text.index("loop1") < text.index("end")


def test_scene_settings_travel_with_the_trial_and_a_directory_keeps_one_set(tmp_path):
    spec = TrialSpec.with_settings("untangle", "signature", 4, {"route_levels": [1]})
    assert spec == TrialSpec("untangle", "signature", 4, {"route_levels": [1]})
    assert hash(spec) == hash(TrialSpec("untangle", "signature", 4, {"route_levels": [1]}))
    assert spec.settings == {"route_levels": [1]} and spec.path(tmp_path) == TrialSpec("untangle", "signature", 4).path(
        tmp_path
    )
    cmd = trial_command(spec, tmp_path / "t.json")
    assert cmd[1:3] == ["-m", "ropeplan.bench.worker"] and cmd[-1] == str(tmp_path / "t.json")
    assert json.loads(cmd[3]) == {
        "task": "untangle",
        "method": "signature",
        "seed": 4,
        "scene_settings": {"route_levels": [1]},
        "iterations": None,
        "robot": "val",
    }
    crashed = failed_record(spec, TrialEnd.CRASHED, " (exit 1): boom")
    assert record_settings(crashed) == {"route_levels": [1]}
    assert record_settings({"task": "untangle"}) == {}
    # a record made with other settings is not silently mixed in: nothing runs, nothing is overwritten
    plain = TrialSpec("untangle", "signature", 4)
    plain.path(tmp_path).parent.mkdir(parents=True)
    plain.path(tmp_path).write_text(json.dumps({**failed_record(plain, TrialEnd.CRASHED), "config": {}}))
    before = plain.path(tmp_path).read_text()
    with pytest.raises(ValueError, match=r"made with scene settings \{\}, not \{'route_levels': \[1\]\}"):
        run_trials([spec], tmp_path)
    assert plain.path(tmp_path).read_text() == before
    assert run_trials([plain], tmp_path)[0]["reason"] == "crashed"  # the same settings: kept


def test_summaries_by_a_scene_setting(tmp_path):
    for seed, (level, ok) in enumerate([(1, True), (2, True), (1, False), (2, True), (1, False)]):
        _record(tmp_path, "signature", seed, ok, 60, 60, 1)
        path = TrialSpec("untangle", "signature", seed).path(tmp_path)
        rec = json.loads(path.read_text())
        path.write_text(json.dumps({**rec, "config": {"scene": {"route_level": level}}}))
    _record(tmp_path, "signature", 5, False, 60, 60, 0)  # crashed before its scene existed: no config
    rows = summarize(tmp_path, by="route_level")
    assert [(r["group"], r["success"], r["trials"]) for r in rows] == [(1, 1, 3), (2, 2, 2), (None, 0, 1)]
    assert all(r["by"] == "route_level" for r in rows)
    text = table(rows)
    assert text.splitlines()[0].startswith("| task | method | route_level | success |")
    assert "| untangle | signature | 1 | 1/3 |" in text and "| untangle | signature | null | 0/1 |" in text
    assert [r["trials"] for r in summarize(tmp_path)] == [6]


def test_a_seed_without_a_valid_trial_is_kept_but_left_out_of_the_tables(tmp_path):
    # the rack of lower-level seed 6 leaves no route of the cable's length: every attempt fails its checks
    spec = TrialSpec.with_settings("untangle", "signature", 6, {"route_levels": [1], **ANY})
    [rec] = run_trials([spec], tmp_path, timeout=300)
    assert rec["valid"] is False and rec["success"] is False
    assert rec["reason"].startswith("no valid trial: no valid untangle trial for seed 6: attempt 1:")
    assert json.loads(spec.path(tmp_path).read_text()) == rec  # kept: a resumed benchmark does not retry it
    assert summarize(tmp_path) == [] and stages(tmp_path) == []
    assert invalid_seeds(tmp_path) == {"untangle": [6]}
    with pytest.raises(ValueError, match="no records"):
        report(tmp_path, with_plots=False)
    _record(tmp_path, "no-signature", 0, True, 60, 30, 1)
    report(tmp_path, with_plots=False)
    text = (tmp_path / "report.md").read_text()
    assert "| untangle | no-signature | 1/1 |" in text and "signature | 0/" not in text
    assert "Seeds that gave no valid trial, left out of the table (the same for every method): untangle: 6." in text


def test_seeds_are_parsed_from_n_or_n_m_and_a_bad_range_is_named():
    from ropeplan.bench.spec import parse_seeds
    from ropeplan.validation import MAX_SEED

    assert parse_seeds("7") == range(7, 8) and parse_seeds("0-24") == range(25)
    for text, message in [
        ("a-3", "--seeds: expected N or N-M, got 'a-3'"),
        ("5-3", "--seeds: '5-3' is an empty range"),
        (f"0-{MAX_SEED + 1}", f"got up to {MAX_SEED + 1}"),
    ]:
        with pytest.raises(ValueError, match="--seeds") as exc:
            parse_seeds(text)
        assert message in str(exc.value)


def test_a_trial_gets_its_share_of_the_cores_for_its_candidate_workers(tmp_path, monkeypatch):
    from ropeplan.bench import runner
    from ropeplan.process import CORES_ENV

    seen: list[str | None] = []

    class Watching(runner.TrialProcesses):
        def start(self, cmd, env):
            seen.append(env.get(CORES_ENV))
            return None  # as if stopped before it started: no record

    spec = TrialSpec("untangle", "signature", 0)
    assert runner.run_trial(spec, processes=Watching(), cores=3) is None
    monkeypatch.delenv(CORES_ENV, raising=False)
    assert runner.run_trial(spec, processes=Watching()) is None
    assert seen == ["3", None]
    # concurrent local trials split the machine's cores; one trial alone gets them all (no variable)
    shares: list[int | None] = []
    monkeypatch.setattr(runner, "available_cores", lambda: 16)
    monkeypatch.setattr(runner, "run_trial", lambda spec, **kw: shares.append(kw["cores"]))
    specs = [TrialSpec("untangle", "signature", s) for s in range(4)]
    for workers in (1, 4):
        runner._run_locally(specs[:workers], workers, None, 60.0, lambda s, r: None, runner.TrialProcesses())
    assert shares == [None, 4, 4, 4, 4]


def test_a_trials_trajectory_is_kept_beside_its_record(tmp_path):
    from ropeplan.bench import runner

    class Pretending(runner.TrialProcesses):
        """A worker that writes a record and a trajectory where the command says, and exits."""

        def start(self, cmd, env):
            record, states = Path(cmd[-2]), Path(cmd[-1])
            record.write_text(json.dumps({"task": "pulling", "method": "signature", "seed": 0, "trajectory": ""}))
            states.write_bytes(b"the states")
            return super().start([sys.executable, "-c", "pass"], env)

    spec = TrialSpec("pulling", "signature", 0)
    kept = spec.path(tmp_path).with_suffix(".npz")
    record = runner.run_trial(spec, processes=Pretending(), trajectory=kept)
    assert record is not None and record["trajectory"] == "seed_0.npz"  # named as beside the record
    assert kept.read_bytes() == b"the states"
    assert runner.trial_command(spec, "t.json")[-1] == "t.json"  # no trajectory asked, none made
    with pytest.raises(ValueError, match="trajectories: not kept for trials on Ray"):
        run_trials([spec], tmp_path, trajectories=True, ray_address="auto")
