"""Run many trials (task x method x seed), one process each, writing each record as soon as it is done.

Each trial runs as ``python -m ropeplan run TASK --method M --seed S --out FILE`` in a fresh process: OMPL's random
generator can only be seeded once per process, so this is what makes every trial reproducible from its seed, and a
crash or a hung trial (it is killed after ``timeout`` seconds) ends that trial alone, with the reason recorded. A
record that already exists is not run again, so an interrupted benchmark resumes where it stopped, and several
sessions' runs add up in the same directory (``<out>/<task>/<method>/seed_<S>.json``).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class TrialSpec:
    """One trial to run."""

    task: str
    method: str
    seed: int

    def path(self, out: Path) -> Path:
        return out / self.task / self.method / f"seed_{self.seed}.json"


def run_trials(
    specs: Iterable[TrialSpec],
    out: str | Path,
    *,
    iterations: int | None = None,
    timeout: float = 3600.0,
    on_result: Callable[[TrialSpec, dict[str, Any], bool], None] | None = None,
) -> list[dict[str, Any]]:
    """Run each trial that has no record yet; return all records (old and new) in ``specs`` order.

    ``on_result(spec, record, reused)`` is called after each trial (``reused`` when the record was already there).
    """
    out = Path(out)
    records = []
    for spec in specs:
        path = spec.path(out)
        if path.exists():
            record = json.loads(path.read_text())
            records.append(record)
            if on_result is not None:
                on_result(spec, record, True)
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".json.tmp")
        cmd = [
            sys.executable,
            "-m",
            "ropeplan",
            "run",
            spec.task,
            "--method",
            spec.method,
            "--seed",
            str(spec.seed),
            "--out",
            str(tmp),
        ]
        if iterations is not None:
            cmd += ["--iterations", str(iterations)]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
            if tmp.exists():
                record = json.loads(tmp.read_text())
            else:
                tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or [""]
                record = _failed(spec, f"crashed (exit {proc.returncode}): {tail[0]}")
        except subprocess.TimeoutExpired:
            record = _failed(spec, f"timed out after {timeout:.0f} s")
        tmp.unlink(missing_ok=True)
        path.write_text(json.dumps(record, indent=2))
        records.append(record)
        if on_result is not None:
            on_result(spec, record, False)
    return records


def _failed(spec: TrialSpec, reason: str) -> dict[str, Any]:
    return {
        "task": spec.task,
        "method": spec.method,
        "seed": spec.seed,
        "success": False,
        "reason": reason,
        "iterations": 0,
        "sim_time_s": 0.0,
        "wall_time_s": 0.0,
        "grasps": [],
    }


def _mean_std(values: Sequence[float]) -> str:
    if not values:
        return "-"
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{statistics.mean(values):.1f} ({sd:.1f})"


def summarize(out: str | Path) -> list[dict[str, Any]]:
    """One row per (task, method) over the records under ``out``: successes, and mean (std) of wall and simulated
    time in minutes and of the number of grasp changes, as in the paper's tables."""
    rows = []
    for task_dir in sorted(p for p in Path(out).iterdir() if p.is_dir()):
        for method_dir in sorted(p for p in task_dir.iterdir() if p.is_dir()):
            recs = [json.loads(f.read_text()) for f in sorted(method_dir.glob("seed_*.json"))]
            if not recs:
                continue
            rows.append(
                {
                    "task": task_dir.name,
                    "method": method_dir.name,
                    "success": sum(bool(r["success"]) for r in recs),
                    "trials": len(recs),
                    "wall_min": _mean_std([r["wall_time_s"] / 60 for r in recs]),
                    "sim_min": _mean_std([r["sim_time_s"] / 60 for r in recs]),
                    "grasps": _mean_std([max(len(r["grasps"]) - 1, 0) for r in recs]),
                }
            )
    return rows


def table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of :func:`summarize` rows."""
    lines = [
        "| task | method | success | wall time (min) | sim time (min) | grasp changes |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['task']} | {r['method']} | {r['success']}/{r['trials']} | {r['wall_min']} | {r['sim_min']} | "
            f"{r['grasps']} |"
        )
    return "\n".join(lines)
