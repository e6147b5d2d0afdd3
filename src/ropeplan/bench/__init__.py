"""Benchmarks of the task methods: trials in isolated processes, a resumable result store, tables."""

from ropeplan.bench.runner import TrialSpec, run_trials, summarize, table

__all__ = ["TrialSpec", "run_trials", "summarize", "table"]
