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
    from ropeplan.bench.runner import Interrupted, RecordsNotWritten
    from ropeplan.bench.spec import parse_seeds
    from ropeplan.commands.common import RECORD_NOT_WRITTEN_EXIT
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

    def on_result(spec: TrialSpec, record: dict[str, Any], reused: bool) -> None:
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
            rerun_infrastructure=not args.keep_infrastructure_failures,
            trajectories=args.trajectories,
        )
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    except RecordsNotWritten as exc:
        raise CommandError(RECORD_NOT_WRITTEN_EXIT, str(exc)) from None
    except Interrupted as exc:
        raise CommandError(exc.exit_code, str(exc)) from None
    print(table_of(args.out))
    # a directory that mixes MuJoCo or OMPL versions says so (a trial's course changes between releases)
    print(f"software of the records: {records_software(args.out)}")
    return 0


def table_of(results: str, by: str | None = None) -> str:
    """The table of a result directory; each file in it that is not a valid record is named on stderr."""
    from ropeplan.bench import summarize, table
    from ropeplan.bench.report import infrastructure_failures
    from ropeplan.bench.store import RecordError

    skipped: list[RecordError] = []
    try:
        text = table(summarize(results, by=by, skipped=skipped))
        harness = sum(len(seeds) for _, seeds in infrastructure_failures(results))
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    warn_skipped(skipped)
    if harness:
        text += (
            f"\n\n{harness} trial(s) ended by the harness (timed out, killed) are left out; a resumed bench runs them"
        )
    return text


def warn_skipped(skipped: Sequence[Any]) -> None:
    for exc in skipped:
        print(f"warning: left out {exc}", file=sys.stderr)
    if skipped:
        print(f"warning: {len(skipped)} file(s) left out of the table", file=sys.stderr)


def table(args: argparse.Namespace) -> int:
    print(table_of(args.results, args.by))
    return 0


MAX_DOCUMENT_BYTES = 16 << 20
"""The largest ``--into`` document read."""


def report(args: argparse.Namespace) -> int:
    from ropeplan.bench.report import (
        filled_document,
        protocol_summary,
        report,
        speed_rows,
        speed_table,
        stages,
        summarize,
        table,
        trial_distribution,
    )
    from ropeplan.bench.stats import against_paper, paired_rows
    from ropeplan.bench.store import RecordError, load_records

    if args.out:
        check_dir(args.out, "--out")
    for doc in args.into:
        check_file(doc, "--into")
    skipped: list[RecordError] = []
    try:
        rows = summarize(args.results, skipped=skipped)
        records = load_records(args.results)
        filled: dict[str, Any] = {
            "stage_rows": stages(args.results),
            "pair_rows": paired_rows(records),
            "paper_rows": against_paper(records),
            "protocols": protocol_summary(records),
            "trials": trial_distribution(records),
            "speed": speed_table(speed_rows(records)),
        }
        # every document is checked (markers, block name) before anything is written
        docs = {Path(d): filled_document(_document(d), rows, block=args.block, name=d, **filled) for d in args.into}
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    try:
        written = report(args.results, args.out, with_plots=not args.no_plots)
        if args.html:
            from ropeplan.bench.results_page import results_page

            written = results_page(args.results, args.out or args.results, plots=written) + written
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else ""
        raise CommandError(1, f"could not write the report{where} ({exc.strerror or exc})") from None
    for doc, text in docs.items():
        written.append(_write_document(doc, text))
    warn_skipped(skipped)
    print(table(rows))
    for path in written:
        print(f"wrote {path}")
    return 0


def _document(name: str) -> str:
    """The text of an ``--into`` document, read within :data:`MAX_DOCUMENT_BYTES`."""
    from ropeplan.files import read_bounded

    try:
        return read_bounded(name, limit=MAX_DOCUMENT_BYTES, what="--into").decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"--into: {name} is not UTF-8 text") from None
    except OSError as exc:
        raise ValueError(f"--into: cannot read {name} ({exc.strerror or exc})") from None


def _write_document(doc: Path, text: str) -> Path:
    """Replace ``doc`` with ``text`` whole (a link there, the user's own name, is followed), or exit 1 leaving it as
    it was."""
    from ropeplan.files import write_atomic

    try:
        write_atomic(doc, text, follow=True)
    except OSError as exc:
        raise CommandError(1, f"--into: could not write {doc} ({exc.strerror or exc}); it is unchanged") from None
    return doc


__all__ = ["bench", "report", "table", "table_of", "warn_skipped"]
