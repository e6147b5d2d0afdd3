"""``ropeplan trials build`` and ``ropeplan trials verify`` (the trial bank: :mod:`ropeplan.tasks.bank`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ropeplan.commands.common import CommandError, scene_or_exit

if TYPE_CHECKING:
    from ropeplan.sim import Trial
    from ropeplan.sim.scenes import Scene


def _seeds(text: str) -> range:
    from ropeplan.bench.spec import parse_seeds

    try:
        return parse_seeds(text)
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None


def _directory(given: str | None) -> Path | None:
    if given is None:
        return None
    from ropeplan.validation import writable_dir

    try:
        return writable_dir(given, "--bank")
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None


def build(args: argparse.Namespace) -> int:
    seeds = _seeds(args.seeds)
    directory = _directory(args.bank)
    scene = scene_or_exit(args.task, args.scene_setting)
    from ropeplan.tasks.acceptance import RULE_VERSION, make_task_trial
    from ropeplan.tasks.bank import build as build_bank

    def make(s: Scene, seed: int) -> Trial:
        return make_task_trial(s, seed, bank=False)

    missing: list[int] = []

    def on_seed(seed: int, trial: Trial | None, how: str) -> None:
        if trial is None:
            missing.append(seed)
            print(f"seed {seed}: no trial ({how})", file=sys.stderr)
        else:
            print(f"seed {seed}: {how}, start loc {getattr(trial.scene, 'start_loc', 1.0):.3f}", flush=True)

    path = build_bank(scene, seeds, make, rule=RULE_VERSION, directory=directory, on_seed=on_seed)
    print(f"wrote {path} ({len(seeds) - len(missing)} of {len(seeds)} seeds)")
    return 0 if not missing else 1


def verify(args: argparse.Namespace) -> int:
    seeds = _seeds(args.seeds)
    directory = _directory(args.bank)
    scene = scene_or_exit(args.task, args.scene_setting)
    from ropeplan.tasks.acceptance import RULE_VERSION, retest
    from ropeplan.tasks.bank import verify as verify_bank

    again = None if args.no_retest else retest
    rows = verify_bank(scene, seeds, rule=RULE_VERSION, directory=directory, retest=again)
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
