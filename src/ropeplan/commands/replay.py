"""``ropeplan replay``: a trial's record and trajectory as one self-contained HTML page."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ropeplan.commands.common import CommandError, check_file


def replay(args: argparse.Namespace) -> int:
    check_file(args.out, "--out")  # before reading: a bad path is told at once
    record = _record(args.record)
    trajectory_path = _trajectory_path(record, args.record, args.trajectory)
    from ropeplan.bench.replay import write_replay
    from ropeplan.tasks.trajectory import Trajectory

    option = "--trajectory" if args.trajectory else "the record's trajectory"
    try:
        trajectory = Trajectory.load(trajectory_path, option)
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    made = (trajectory.meta.get("scene"), trajectory.meta.get("seed"))
    if made != (record["task"], record["seed"]):
        raise CommandError(
            2,
            f"{option}: {trajectory_path} is of {made[0]} trial {made[1]}, the record of {record['task']} trial "
            f"{record['seed']}",
        )
    try:
        path = write_replay(record, trajectory, args.out)
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    size = path.stat().st_size / 1e6
    print(f"wrote {path} ({len(trajectory.meta['frames'])} frames, {size:.1f} MB)")
    return 0


def _record(path: str) -> dict[str, Any]:
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise CommandError(2, f"RECORD: no such file {path}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CommandError(2, f"RECORD: {path} is not a trial record ({exc})") from None
    if not isinstance(data, dict) or not {"task", "method", "seed"} <= set(data):
        raise CommandError(2, f"RECORD: {path} is not a trial record (no task, method and seed)")
    return data


def _trajectory_path(record: dict[str, Any], record_path: str, given: str | None) -> Path:
    """The trajectory file: ``--trajectory`` when given, else the record's, relative to the record's directory."""
    if given:
        return Path(given)
    named = record.get("trajectory") or ""
    if not named:
        raise CommandError(
            2,
            f"RECORD: {record_path} names no trajectory; run the trial with `ropeplan run ... --trajectory "
            "TRIAL.npz --out TRIAL.json`, or give the file with --trajectory",
        )
    path = Path(named)
    return path if path.is_absolute() else Path(record_path).resolve().parent / path


__all__ = ["replay"]
