"""``ropeplan trials build`` and ``ropeplan trials verify`` (the trial bank: :mod:`ropeplan.tasks.bank`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ropeplan.commands.common import CommandError, scene_or_exit


def _seeds(text: str) -> range:
    from ropeplan.bench.spec import parse_seeds

    try:
        return parse_seeds(text)
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None


def _directory(given: str | None, *, written: bool = False) -> Path | None:
    """The ``--bank`` directory, checked (None: the package's, checked too when the command will write in it)."""
    from ropeplan.validation import writable_dir

    try:
        if given is None:
            if written:  # before the first seed's minutes of testing, not after them
                from ropeplan.tasks.bank import BANK_DIR

                writable_dir(BANK_DIR, "--bank (default: the package's trial bank directory; give another)")
            return None
        return writable_dir(given, "--bank")
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None


def build(args: argparse.Namespace) -> int:
    seeds = _seeds(args.seeds)
    directory = _directory(args.bank, written=True)
    scene = scene_or_exit(args.task, args.scene_setting)
    import functools

    from ropeplan.progress import bar
    from ropeplan.tasks.acceptance import RULE_VERSION, make_task_trial
    from ropeplan.tasks.bank import SeedResult
    from ropeplan.tasks.bank import build as build_bank

    make = functools.partial(make_task_trial, bank=False)  # a module-level function: the workers can take it
    missing: list[int] = []
    progress = bar(len(seeds), desc=f"{args.task} bank", unit="seed") if args.workers > 1 else None

    def on_seed(result: SeedResult) -> None:
        if result.entry is None:
            missing.append(result.seed)
            line, stream = f"seed {result.seed}: no trial ({result.how})", sys.stderr
        else:
            loc = 1.0 if result.start_loc is None else result.start_loc
            line, stream = f"seed {result.seed}: {result.how}, start loc {loc:.3f}", sys.stdout
        if progress is None:
            print(line, file=stream, flush=True)
        else:  # above the bar
            progress.write(line, file=stream)
            progress.update(1)

    try:
        path = build_bank(
            scene, seeds, make, rule=RULE_VERSION, directory=directory, on_seed=on_seed, workers=args.workers
        )
    finally:
        if progress is not None:
            progress.close()
    print(f"wrote {path} ({len(seeds) - len(missing)} of {len(seeds)} seeds)")
    return 0 if not missing else 1


def verify(args: argparse.Namespace) -> int:
    seeds = _seeds(args.seeds)
    directory = _directory(args.bank)
    scene = scene_or_exit(args.task, args.scene_setting)
    from ropeplan.tasks.acceptance import RULE_VERSION, retest
    from ropeplan.tasks.bank import verify as verify_bank

    again = None if args.no_retest else retest
    rows = verify_bank(scene, seeds, rule=RULE_VERSION, directory=directory, retest=again, workers=args.workers)
    disagree = 0
    for r in rows:
        if "no_trial" in r:
            print(f"seed {r['seed']}: no trial, the bank's verdict (not tested again): {_first_draws(r['no_trial'])}")
            continue
        if not r["in_bank"]:
            print(f"seed {r['seed']}: not in the bank")
            disagree += 1
            continue
        verdict = r.get("accepted", "not retested")
        agrees = verdict is True or verdict == "not retested"
        disagree += not agrees
        shown = "accepted again" if verdict is True else verdict
        print(f"seed {r['seed']}: attempt {r['attempt']}, start state within {r['deviation_m']:.1e} m; {shown}")
    print(f"{len(rows) - disagree} of {len(rows)} seeds agree with the bank")
    return 0 if disagree == 0 else 1


def _first_draws(reason: str, shown: int = 2) -> str:
    """A no-trial verdict (the draws' reasons joined by " | ") with its first ``shown`` draws and how many more."""
    draws = reason.split(" | ")
    more = len(draws) - shown
    return " | ".join(draws[:shown]) + (f" | ... ({more} more draws)" if more > 0 else "")


__all__ = ["build", "verify"]
