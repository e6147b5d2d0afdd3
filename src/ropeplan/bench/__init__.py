"""Benchmarks of the task methods: trials in isolated processes (local pool or Ray; :mod:`~ropeplan.bench.runner`),
a resumable result store (:mod:`~ropeplan.bench.store`, :mod:`~ropeplan.bench.resume`), the paper's tables, plots
and paired statistics (:mod:`~ropeplan.bench.report`, :mod:`~ropeplan.bench.stats`)."""

from ropeplan.bench.report import (
    csv_table,
    filled_document,
    invalid_seeds,
    plots,
    report,
    software_summary,
    stage_table,
    stages,
    summarize,
    table,
    update_table,
)
from ropeplan.bench.resume import record_settings
from ropeplan.bench.runner import Progress, failed_record, no_trial_record, run_trial, run_trials
from ropeplan.bench.spec import TrialSpec
from ropeplan.bench.stats import mcnemar_exact, paired, paired_rows, paired_table, wilson_interval
from ropeplan.bench.store import load_records
from ropeplan.provenance import software_versions

__all__ = [
    "Progress",
    "TrialSpec",
    "csv_table",
    "failed_record",
    "filled_document",
    "invalid_seeds",
    "load_records",
    "mcnemar_exact",
    "no_trial_record",
    "paired",
    "paired_rows",
    "paired_table",
    "plots",
    "record_settings",
    "report",
    "run_trial",
    "run_trials",
    "software_summary",
    "software_versions",
    "stage_table",
    "stages",
    "summarize",
    "table",
    "update_table",
    "wilson_interval",
]
