"""``ropeplan bench`` (trials of methods over seeds, resumed), ``ropeplan table`` and ``ropeplan report`` (tables,
plots and documents from a result directory)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ropeplan.commands.common import CommandError, check_dir, check_file, scene_or_exit


def bench(args: argparse.Namespace) -> int:
    from ropeplan.bench import Progress, TrialSpec, run_trials
    from ropeplan.bench.report import records_software
    from ropeplan.bench.runner import Interrupted
    from ropeplan.bench.spec import parse_seeds
    from ropeplan.tasks.registry import check_method

    try:
        if args.trials is not None:
            seeds = parse_seeds(f"0-{args.trials - 1}", "--trials")
        else:
            seeds = parse_seeds(args.seeds)
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    methods = [m for arg in args.methods for m in arg.split(",") if m]
    for m in methods:
        try:
            check_method(args.task, m)
        except ValueError as exc:
            raise CommandError(2, str(exc)) from None
    if args.workers < 1:
        raise CommandError(2, f"--workers: expected at least 1, got {args.workers}")
    settings = dict(args.scene_setting)
    if settings:
        scene_or_exit(args.task, args.scene_setting)  # checked here, before any trial runs
    check_dir(args.out, "--out")
    from ropeplan.tasks.robots import DEFAULT_ROBOT

    if args.robot != DEFAULT_ROBOT:
        from ropeplan.tasks.registry import robot_model

        try:
            robot_model(args.robot)  # its model package is there, before any trial runs
        except ValueError as exc:
            raise CommandError(2, str(exc)) from None
    # seed by seed, every method in turn: load on the machine (other jobs, its clock) falls on all methods alike
    by_seed = args.order == "seed"
    order = [(m, s) for s in seeds for m in methods] if by_seed else [(m, s) for m in methods for s in seeds]
    specs = [TrialSpec.with_settings(args.task, m, s, settings, args.robot) for m, s in order]
    progress = Progress(len(specs))

    def on_result(spec: Any, record: dict[str, Any], reused: bool) -> None:
        progress.update(spec, record, reused)

    try:
        run_trials(
            specs,
            args.out,
            iterations=args.iterations,
            timeout=args.timeout,
            workers=args.workers,
            ray_address=args.ray,
            on_result=on_result,
            trajectories=args.trajectories,
        )
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    except Interrupted as exc:
        raise CommandError(exc.exit_code, str(exc)) from None
    print(table_of(args.out))
    # a directory that mixes MuJoCo or OMPL versions says so (a trial's course changes between releases)
    print(f"software of the records: {records_software(args.out)}")
    return 0


def table_of(results: str, by: str | None = None) -> str:
    """The table of a result directory; each file in it that is not a valid record is named on stderr."""
    from ropeplan.bench import summarize, table
    from ropeplan.bench.store import RecordError

    skipped: list[RecordError] = []
    try:
        text = table(summarize(results, by=by, skipped=skipped))
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    warn_skipped(skipped)
    return text


def warn_skipped(skipped: Sequence[Any]) -> None:
    for exc in skipped:
        print(f"warning: left out {exc}", file=sys.stderr)
    if skipped:
        print(f"warning: {len(skipped)} file(s) left out of the table", file=sys.stderr)


def table(args: argparse.Namespace) -> int:
    print(table_of(args.results, args.by))
    return 0


def report(args: argparse.Namespace) -> int:
    from ropeplan.bench.report import filled_document, protocol_summary, report, stages, summarize, table
    from ropeplan.bench.stats import against_paper, paired_rows
    from ropeplan.bench.store import RecordError, load_records

    if args.out:
        check_dir(args.out, "--out")
    for doc in args.into:
        check_file(doc, "--into")
    skipped: list[RecordError] = []
    try:
        rows = summarize(args.results, skipped=skipped)
        stage_rows = stages(args.results)
        records = load_records(args.results)
        pair_rows = paired_rows(records)
        paper_rows, protocols = against_paper(records), protocol_summary(records)
        # every document is checked (markers, block name) before anything is written
        docs = {
            Path(d): filled_document(
                Path(d).read_text(),
                rows,
                stage_rows,
                block=args.block,
                name=d,
                pair_rows=pair_rows,
                paper_rows=paper_rows,
                protocols=protocols,
            )
            for d in args.into
        }
        written = report(args.results, args.out, with_plots=not args.no_plots)
        if args.html:
            from ropeplan.bench.results_page import results_page

            written = results_page(args.results, args.out or args.results, plots=written) + written
        for doc, text in docs.items():
            doc.write_text(text)
            written.append(doc)
    except (ValueError, OSError) as exc:
        raise CommandError(2, str(exc)) from None
    warn_skipped(skipped)
    print(table(rows))
    for path in written:
        print(f"wrote {path}")
    return 0


__all__ = ["bench", "report", "table", "table_of", "warn_skipped"]
