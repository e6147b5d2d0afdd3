"""What the Untangle trap rule (scene setting ``acceptance="trap"``) does to the trials, and what it costs.

For each seed: the trial of the old distribution (``acceptance="any"``: its attempt, rack level) and the trap trial
(its attempt, level, the reasons of the rejected attempts, the seconds its generation took with an empty cache and
then from the cache). With ``--verify``, MPPI alone (no grasp change, the start grasp held) is run on each trap
trial for the scene's whole iteration limit (300), which is the issue's measure: on how many seeds does MPPI alone
reach the goal although the rule's budget (150 iterations) said it would not?

    PYTHONPATH=src python benchmarks/untangle_acceptance.py --seeds 0-24 --verify \
        --json benchmarks/results/untangle_acceptance.json

Each seed's row is written to the JSON file as soon as it is done, and a seed already in the file is not run again
(the run resumes). The verdicts are cached in a fresh directory of the run's own (``--cache``), so the first
generation is timed with nothing cached.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=_seeds, default=_seeds("0-24"))
    parser.add_argument("--verify", action="store_true", help="run MPPI alone for 300 iterations on each trap trial")
    parser.add_argument("--json", type=Path, default=None, help="write (and resume from) this file")
    parser.add_argument("--cache", type=Path, default=None, help="the verdict cache (default: a new temporary dir)")
    args = parser.parse_args(argv)
    os.environ["ROPEPLAN_CACHE_DIR"] = str(args.cache or tempfile.mkdtemp(prefix="ropeplan-acceptance-"))

    from ropeplan.sim import TrialGenerationError, configure_scene, make_trial, scene_by_name
    from ropeplan.tasks.acceptance import make_task_trial, mppi_alone

    rows: dict[str, dict] = {}
    if args.json is not None and args.json.exists():
        rows = json.loads(args.json.read_text()).get("seeds", {})
    trap_scene = configure_scene(scene_by_name("untangle"), {"acceptance": "trap"})
    for seed in args.seeds:
        if str(seed) in rows:
            continue
        old = make_trial("untangle", seed)
        t0 = time.perf_counter()
        try:
            trial = make_task_trial(trap_scene, seed)
        except TrialGenerationError as exc:  # no trap among the attempts: recorded, the run goes on
            rows[str(seed)] = {
                "old_attempt": old.attempts,
                "old_level": old.scene.route_level,
                "attempt": None,
                "level": None,
                "same_as_old": False,
                "rejected": str(exc).split(": ", 1)[1].split(" | "),
                "generation_s": round(time.perf_counter() - t0, 1),
            }
            print(seed, json.dumps(rows[str(seed)]), flush=True)
            _save(args.json, rows)
            continue
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        again = make_task_trial(trap_scene, seed)
        cached = time.perf_counter() - t0
        assert again.initial.state.tobytes() == trial.initial.state.tobytes(), "the cache gave another trial"
        row = {
            "old_attempt": old.attempts,
            "old_level": old.scene.route_level,
            "attempt": trial.attempts,
            "level": trial.scene.route_level,
            "same_as_old": trial.attempts == old.attempts,
            "rejected": trial.rejected,
            "generation_s": round(first, 1),
            "cached_generation_s": round(cached, 2),
        }
        if args.verify:
            t0 = time.perf_counter()
            record = mppi_alone(trial.world, seed=seed, iterations=trial.scene.max_iterations)
            row["mppi_alone_reached"] = bool(record.success)
            row["mppi_alone_iterations"] = record.iterations
            row["mppi_alone_closest_m"] = round(min(record.distances), 3)
            row["verify_s"] = round(time.perf_counter() - t0, 1)
        rows[str(seed)] = row
        print(seed, json.dumps(row), flush=True)
        _save(args.json, rows)
    summary = _summary(rows)
    print(json.dumps(summary, indent=1))
    return 0


def _save(path: Path | None, rows: dict[str, dict]) -> None:
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"seeds": rows, "summary": _summary(rows)}, indent=1) + "\n")


def _summary(rows: dict[str, dict]) -> dict:
    done = [r for r in rows.values() if r["attempt"] is not None]
    out = {
        "seeds": len(rows),
        "no_trap_found": len(rows) - len(done),
        "kept_old_trial": sum(r["same_as_old"] for r in done),
        "lower_level": sum(r["level"] == 1 for r in done),
        "old_lower_level": sum(r["old_level"] == 1 for r in rows.values()),
        "generation_s_median": sorted(r["generation_s"] for r in done)[len(done) // 2] if done else None,
        "generation_s_total": round(sum(r["generation_s"] for r in done), 1),
    }
    verified = [r for r in done if "mppi_alone_reached" in r]
    if verified:
        out["verified"] = len(verified)
        out["mppi_alone_reached_in_300"] = sum(r["mppi_alone_reached"] for r in verified)
    return out


if __name__ == "__main__":
    sys.exit(main())
