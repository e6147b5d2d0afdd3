"""The result store: one JSON record per trial, ``<out>/<task>/<method>/seed_<S>.json``.

Writing is atomic (a temporary file in the same directory, renamed into place), so a reader, or a benchmark
resumed after a kill, sees a whole record or none. Reading is defensive: a directory may hold files that are not
records (truncated by a full disk, edited by hand, copied from elsewhere). Such a file never stops a report or a
resume: :func:`load_records` leaves it out and says which file and why (:class:`RecordError`), and a resumed
benchmark moves it aside (:func:`move_aside`) and runs that trial again.

Temporary files carry the pid of the process that made them; :func:`remove_stale` deletes those whose process no
longer exists (what a benchmark killed with SIGKILL leaves behind).
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

TRIAL_DIR_PREFIX = "ropeplan-trial-"
"""The prefix of a trial's temporary directory (in the system's temporary directory): ``ropeplan-trial-<pid>-*``,
the pid being the benchmark's."""

REQUIRED: dict[str, tuple[type, ...]] = {
    "task": (str,),
    "method": (str,),
    "seed": (int,),
    "success": (bool,),
    "wall_time_s": (int, float),
    "sim_time_s": (int, float),
    "grasps": (list,),
}
"""The keys every record has (what the tables read), with their JSON types."""


class RecordError(ValueError):
    """A file in a result directory that is not a valid trial record; ``path`` names it, ``reason`` says why."""

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"{path}: not a trial record ({reason})")
        self.path, self.reason = Path(path), reason


def read_record(path: str | Path, *, task: str | None = None, method: str | None = None) -> dict[str, Any]:
    """The record in ``path``, checked: a JSON object with every :data:`REQUIRED` key of the right type, its seed the
    one in the file name, and its task and method those of its directories (or ``task``/``method`` when given).

    Raises:
        RecordError: naming the file, for anything else (unreadable, not JSON, wrong shape, wrong place).
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordError(path, f"unreadable: {exc}") from None
    except json.JSONDecodeError as exc:
        raise RecordError(path, f"invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    if not isinstance(data, dict):
        raise RecordError(path, f"expected a JSON object, got {type(data).__name__}")
    for key, types in REQUIRED.items():
        if key not in data:
            raise RecordError(path, f"no {key!r}")
        value = data[key]
        if not isinstance(value, types) or (bool not in types and isinstance(value, bool)):
            expected = "/".join(t.__name__ for t in types)
            raise RecordError(path, f"{key!r} is {type(value).__name__}, expected {expected}")
    for key in ("wall_time_s", "sim_time_s"):
        if not (math.isfinite(data[key]) and data[key] >= 0):
            raise RecordError(path, f"{key!r} is {data[key]!r}, expected a non-negative number")
    if not isinstance(data.get("config", {}), dict):
        raise RecordError(path, f"'config' is {type(data['config']).__name__}, expected an object")
    match = re.fullmatch(r"seed_(\d+)\.json", path.name)
    if match is None or int(match.group(1)) != data["seed"]:
        raise RecordError(path, f"holds seed {data['seed']}, which is not the one its name says")
    places = {"task": task or path.parent.parent.name, "method": method or path.parent.name}
    for key, want in places.items():
        if data[key] != want:
            raise RecordError(path, f"{key} {data[key]!r} in the directory of {key} {want!r}")
    return data


def record_files(out: str | Path) -> Iterator[tuple[str, str, list[Path]]]:
    """(task, method, its ``seed_<S>.json`` files in seed order) for each method directory under ``out``."""
    root = Path(out)
    for task_dir in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        for method_dir in sorted(p for p in task_dir.iterdir() if p.is_dir()):
            files = [f for f in method_dir.glob("seed_*.json") if re.fullmatch(r"seed_\d+\.json", f.name)]
            yield task_dir.name, method_dir.name, sorted(files, key=lambda f: int(f.stem.split("_")[1]))


def load_records(
    out: str | Path, *, invalid: bool = False, skipped: list[RecordError] | None = None
) -> dict[tuple[str, str], list[dict[str, Any]]]:
    """(task, method) -> the records under ``out``, in seed order: those of real trials, or with ``invalid`` those of
    seeds that gave no valid trial (``"valid": False``). A file that is not a valid record is left out and, when
    ``skipped`` is given, appended to it as a :class:`RecordError`.

    Raises:
        ValueError: if ``out`` is not a directory.
    """
    root = Path(out)
    if not root.is_dir():
        raise ValueError(f"{out}: not a directory of results")
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for task, method, files in record_files(root):
        recs = []
        for f in files:
            try:
                r = read_record(f)
            except RecordError as exc:
                if skipped is not None:
                    skipped.append(exc)
                continue
            if (r.get("valid") is False) == invalid:
                recs.append(r)
        if recs:
            groups[(task, method)] = recs
    return groups


def write_record(path: Path, record: dict[str, Any]) -> None:
    """Write a record atomically: a reader (or a resumed run) sees the whole record or none."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{path.name}.{os.getpid()}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(record, f, indent=2)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def move_aside(path: Path) -> Path:
    """Rename a file that is not a valid record to ``<name>.corrupt`` (``.corrupt.1``, ... if taken); returns the
    new path. The record is gone from the store, so its trial runs again; the file stays for a person to look at."""
    target = path.with_name(path.name + ".corrupt")
    n = 0
    while target.exists():
        n += 1
        target = path.with_name(f"{path.name}.corrupt.{n}")
    os.replace(path, target)
    return target


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(out: str | Path) -> list[Path]:
    """Delete what dead runs left: record temporaries (``seed_<S>.json.<pid>.*.tmp``) under ``out`` and trial
    directories (``ropeplan-trial-<pid>-*``) in the system's temporary directory, where that pid is no longer a
    process. Returns what was removed."""
    removed = []
    root = Path(out)
    if root.is_dir():
        for tmp in root.glob("*/*/seed_*.json.*.tmp"):
            m = re.fullmatch(r"seed_\d+\.json\.(\d+)\..*\.tmp", tmp.name)
            if m and not _alive(int(m.group(1))):
                tmp.unlink(missing_ok=True)
                removed.append(tmp)
    for d in Path(tempfile.gettempdir()).glob(f"{TRIAL_DIR_PREFIX}*"):
        m = re.match(rf"{re.escape(TRIAL_DIR_PREFIX)}(\d+)-", d.name)
        if m and d.is_dir() and not _alive(int(m.group(1))):
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    return removed


__all__ = [
    "REQUIRED",
    "TRIAL_DIR_PREFIX",
    "RecordError",
    "load_records",
    "move_aside",
    "read_record",
    "record_files",
    "remove_stale",
    "write_record",
]
