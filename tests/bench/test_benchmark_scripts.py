"""The scripts in ``benchmarks/`` still start: each imports and parses ``--help``, and the functions that
``whole_body_speed.py`` intercepts are the ones the tasks call (a refactor that moved ``plan_grasp`` once left that
benchmark failing on Untangle while every test passed)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
SCRIPTS = sorted(BENCHMARKS.glob("*.py"))


def test_the_benchmarks_are_found() -> None:
    assert "whole_body_speed.py" in {p.name for p in SCRIPTS}


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_benchmark_parses_its_arguments(script: Path) -> None:
    done = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "usage:" in done.stdout


def test_whole_body_speed_intercepts_the_calls_the_tasks_make() -> None:
    pytest.importorskip("mujoco")
    from ropeplan.planning.plan_grasp import plan_grasp

    spec = importlib.util.spec_from_file_location("whole_body_speed", BENCHMARKS / "whole_body_speed.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    # first_plan_grasp_state replaces these module attributes; the task code must look plan_grasp up there
    assert module.threading_task.plan_grasp is plan_grasp
    assert module.point_reaching_policies.plan_grasp is plan_grasp


def test_paired_records_pairs_two_directories_seed_by_seed_and_fails_on_a_lost_success(tmp_path: Path) -> None:
    import json

    results = BENCHMARKS.parent / "docs" / "results-per-method" / "threading" / "signature"
    for side in ("before", "after"):
        (tmp_path / side / "threading" / "signature").mkdir(parents=True)
    for seed in (0, 1, 2):  # three committed records, all successes; "after" loses seed 1 and lacks seed 2
        record = json.loads((results / f"seed_{seed}.json").read_text())
        assert record["success"]
        (tmp_path / "before" / "threading" / "signature" / f"seed_{seed}.json").write_text(json.dumps(record))
        if seed < 2:
            record["success"] = seed != 1
            record["wall_time_s"] = record["sim_time_s"] / 2.0  # a real-time factor of exactly 2
            (tmp_path / "after" / "threading" / "signature" / f"seed_{seed}.json").write_text(json.dumps(record))
    script = str(BENCHMARKS / "paired_records.py")
    args = [sys.executable, script, str(tmp_path / "before"), str(tmp_path / "after"), "--task", "threading"]
    done = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1, done.stderr[-2000:]  # a success was lost
    lines = done.stdout.splitlines()
    assert len([x for x in lines if x.startswith("seed")]) == 2  # only the seeds both directories hold
    assert "after: 1/2 successes, median RTF 2.00" in done.stdout
    assert "flipped to success: none; flipped to failure: [1]" in done.stdout
    same = subprocess.run([*args[:3], str(tmp_path / "before"), "--task", "threading"], capture_output=True, text=True)
    assert same.returncode == 0 and "flipped to failure: none" in same.stdout
    missing = subprocess.run(
        [*args[:3], str(tmp_path / "nowhere"), "--task", "threading"], capture_output=True, text=True
    )
    assert missing.returncode == 2 and "after: no records at" in missing.stderr


def _committed(seed: int) -> dict:
    import json

    path = BENCHMARKS.parent / "docs" / "results" / "untangle" / "signature" / f"seed_{seed}.json"
    return json.loads(path.read_text())


def test_method_pairs_pairs_two_methods_of_one_directory(tmp_path: Path) -> None:
    import json

    for method in ("a", "b"):
        (tmp_path / "untangle" / method).mkdir(parents=True)
    for seed in (1, 2):  # two committed records (successes); b fails seed 2 and makes one grasp change fewer on 1
        record = _committed(seed)
        assert record["success"]
        (tmp_path / "untangle" / "a" / f"seed_{seed}.json").write_text(json.dumps({**record, "method": "a"}))
        changed = {**record, "method": "b", "success": seed != 2}
        if seed == 1:
            changed["grasps"] = record["grasps"][:-1]
        (tmp_path / "untangle" / "b" / f"seed_{seed}.json").write_text(json.dumps(changed))
    args = [sys.executable, str(BENCHMARKS / "method_pairs.py"), str(tmp_path), "--task", "untangle"]
    done = subprocess.run([*args, "--methods", "a", "b"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "a: 2/2 successes" in done.stdout and "b: 1/2 successes" in done.stdout
    assert "flipped to success none, to failure [2]" in done.stdout and "fewer grasp changes on [1]" in done.stdout
    same = subprocess.run([*args, "--methods", "a", "a"], capture_output=True, text=True, timeout=120)
    assert same.returncode == 2 and "give two different methods" in same.stderr
    # --into writes the summary between the document's markers of this task and these methods, nowhere else
    doc = tmp_path / "doc.md"
    doc.write_text("before\n<!-- method_pairs untangle a b -->\nold\n<!-- /method_pairs untangle a b -->\nafter\n")
    done = subprocess.run(
        [*args, "--methods", "a", "b", "--into", str(doc)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    text = doc.read_text()
    assert text.startswith("before\n") and text.endswith("<!-- /method_pairs untangle a b -->\nafter\n")
    assert "old" not in text and "| a | 2/2 |" in text and "| b | 1/2 |" in text
    assert "b against a flipped to success on none, to failure on 2" in text and "fewer grasp changes on 1," in text
    wrong = subprocess.run(
        [*args, "--methods", "b", "a", "--into", str(doc)], capture_output=True, text=True, timeout=120
    )
    assert wrong.returncode == 2 and "has no '<!-- method_pairs untangle b a -->'" in wrong.stderr


def test_same_records_against_another_directory_names_the_field_that_differs(tmp_path: Path) -> None:
    import json

    for side in ("made", "other"):
        (tmp_path / side / "untangle" / "signature").mkdir(parents=True)
    record = _committed(1)
    (tmp_path / "made" / "untangle" / "signature" / "seed_1.json").write_text(json.dumps(record))
    later = {**record, "wall_time_s": 1.0, "iterations": record["iterations"] + 1}  # a timing and a real difference
    (tmp_path / "other" / "untangle" / "signature" / "seed_1.json").write_text(json.dumps(later))
    script = str(BENCHMARKS / "same_records.py")
    args = [sys.executable, script, str(tmp_path / "made"), "--task", "untangle", "--method", "signature"]
    done = subprocess.run(
        [*args, "--seeds", "1", "--against", str(tmp_path / "other")], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 1 and "untangle signature seed 1: DIFFERENT in iterations (" in done.stdout
    same = subprocess.run(
        [*args, "--seeds", "1", "--against", str(tmp_path / "made")], capture_output=True, text=True, timeout=120
    )
    assert same.returncode == 0 and "seed 1: same" in same.stdout
