"""Benchmarks of the task methods: trials in isolated processes (local pool or Ray), a resumable result store,
the paper's tables and plots."""

from ropeplan.bench.runner import (
    Progress,
    TrialSpec,
    csv_table,
    failed_record,
    load_records,
    plots,
    report,
    run_trial,
    run_trials,
    stage_table,
    stages,
    summarize,
    table,
    update_table,
    wilson_interval,
)

__all__ = [
    "Progress",
    "TrialSpec",
    "csv_table",
    "failed_record",
    "load_records",
    "plots",
    "report",
    "run_trial",
    "run_trials",
    "stage_table",
    "stages",
    "summarize",
    "table",
    "update_table",
    "wilson_interval",
]
