"""Two result directories' records of one method, paired seed by seed: what a change to a method did to its trials
(issue 16's check: the real-time factor went up, and no seed that succeeded before fails now).

    git archive ea62854 docs/results | tar -x -C /tmp/before      # the records as a commit had them
    python benchmarks/paired_records.py /tmp/before/docs/results docs/results --task untangle --method signature
    python benchmarks/paired_records.py BEFORE AFTER --task threading --seeds 0-24 --json pairs.json

Reads ``<dir>/<task>/<method>/seed_<N>.json`` from both directories and, on the seeds both hold, prints per seed
the success, simulated time, wall time and real-time factor (simulated / wall time, planning included) before and
after; then the successes, the seeds that flipped either way, the median real-time factors and the exact
two-sided McNemar p-value of the flips (:func:`ropeplan.bench.stats.mcnemar_exact`). Both directories should have
been made one benchmark at a time for the wall times to compare (the records do not say what ran beside them).
Exit status 1 when a seed that succeeded before fails after.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

from ropeplan.bench.spec import parse_seeds
from ropeplan.bench.stats import mcnemar_exact
from ropeplan.bench.store import read_record


def records(root: Path, task: str, method: str) -> dict[int, dict]:
    """The readable records of ``task``/``method`` under ``root``, by seed."""
    out = {}
    for path in sorted((root / task / method).glob("seed_*.json")):
        record = read_record(path)
        out[int(record["seed"])] = record
    return out


def rtf(record: dict) -> float:
    """Simulated over wall time (infinite for a record of no wall time)."""
    wall = record["wall_time_s"]
    return record["sim_time_s"] / wall if wall > 0 else float("inf")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("before", type=Path, help="result directory of the records before the change")
    parser.add_argument("after", type=Path, help="result directory of the records after it")
    parser.add_argument("--task", required=True, choices=["pulling", "untangle", "threading"])
    parser.add_argument("--method", default="signature")
    parser.add_argument("--seeds", default=None, help="only these seeds, N or N-M (default: every seed both hold)")
    parser.add_argument("--json", type=Path, default=None, help="also write the pairs here")
    args = parser.parse_args()
    try:
        wanted = None if args.seeds is None else set(parse_seeds(args.seeds))
    except ValueError as exc:
        parser.error(str(exc))
    for name in ("before", "after"):
        where = getattr(args, name) / args.task / args.method
        if not where.is_dir():
            parser.error(f"{name}: no records at {where}")
    if args.json is not None and not args.json.parent.is_dir():
        parser.error(f"--json: no directory {args.json.parent}")
    before = records(args.before, args.task, args.method)
    after = records(args.after, args.task, args.method)
    seeds = sorted(set(before) & set(after) & (wanted if wanted is not None else set(before)))
    if not seeds:
        parser.error(
            f"no seed of {args.task}/{args.method} is in both directories"
            + (f" among --seeds {args.seeds}" if wanted is not None else "")
        )
    rows = []
    for s in seeds:
        b, a = before[s], after[s]
        row = {
            "seed": s,
            "before": {"success": bool(b["success"]), "sim_s": b["sim_time_s"], "wall_s": b["wall_time_s"]},
            "after": {"success": bool(a["success"]), "sim_s": a["sim_time_s"], "wall_s": a["wall_time_s"]},
        }
        rows.append(row)
        print(
            f"seed {s:3d}: {'success' if b['success'] else 'failure'} {b['sim_time_s']:6.1f} s sim "
            f"{b['wall_time_s']:6.1f} s wall RTF {rtf(b):4.2f}  ->  {'success' if a['success'] else 'failure'} "
            f"{a['sim_time_s']:6.1f} s sim {a['wall_time_s']:6.1f} s wall RTF {rtf(a):4.2f}"
        )
    gained = [s for s in seeds if after[s]["success"] and not before[s]["success"]]
    lost = [s for s in seeds if before[s]["success"] and not after[s]["success"]]
    for name, side in (("before", before), ("after", after)):
        wins = sum(bool(side[s]["success"]) for s in seeds)
        median_rtf = statistics.median(rtf(side[s]) for s in seeds)
        median_wall = statistics.median(side[s]["wall_time_s"] for s in seeds)
        print(f"{name}: {wins}/{len(seeds)} successes, median RTF {median_rtf:.2f}, median wall {median_wall:.1f} s")
    p = mcnemar_exact(len(gained), len(lost))
    print(f"flipped to success: {gained or 'none'}; flipped to failure: {lost or 'none'}; exact McNemar p {p:.2g}")
    if args.json is not None:
        args.json.write_text(json.dumps({"task": args.task, "method": args.method, "pairs": rows}, indent=1) + "\n")
    return 1 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
