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
