"""Two methods of one result directory, paired seed by seed: success, grasp changes and planning time.

    python benchmarks/method_pairs.py docs/results-ablations/topology --task untangle --methods signature signature-topo
    python benchmarks/method_pairs.py DIR --task threading --methods signature signature-topo --seeds 0-24 --json p.json
    python benchmarks/method_pairs.py DIR --task untangle --methods signature signature-topo --into DOC.md

Reads ``DIR/<task>/<method>/seed_<N>.json`` of both methods and, on the seeds both hold (trials the harness ended,
``infrastructure``, left out), prints per seed each method's outcome, grasp changes (executed changes of the grasps,
reach moves not counted), PlanGrasp calls, planning seconds (the trial's ``planning_times_s``) and CPU seconds;
then per method the successes, the mean grasp changes and PlanGrasp calls, the median and total planning and CPU
seconds; the seeds that flipped either way with the exact two-sided McNemar p-value
(:func:`ropeplan.bench.stats.mcnemar_exact`), and the same exact sign test on the seeds where one method made fewer
grasp changes than the other. Both methods' records should come from one run with the methods interleaved (``ropeplan
bench --methods A,B``), so that the machine's load fell on both alike; CPU seconds compare across loads, wall
seconds do not.

``--into DOC.md`` also writes the summary as a Markdown table and the flips between the lines
``<!-- method_pairs TASK A B -->`` and ``<!-- /method_pairs TASK A B -->`` of that document (which must have them), so
that a document's figures are the records' and are written again as records come.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

from ropeplan.bench.spec import parse_seeds
from ropeplan.bench.stats import mcnemar_exact
from ropeplan.bench.store import read_record
from ropeplan.tasks.record import is_infrastructure


def records(root: Path, task: str, method: str) -> dict[int, dict[str, Any]]:
    """The readable records of ``task``/``method`` under ``root`` that say something about the method, by seed."""
    out = {}
    for path in sorted((root / task / method).glob("seed_*.json")):
        record = read_record(path)
        if not is_infrastructure(record):
            out[int(record["seed"])] = record
    return out


def summary(record: dict[str, Any]) -> dict[str, Any]:
    """What the comparison reads of one record."""
    return {
        "success": bool(record["success"]),
        "grasp_changes": max(len(record.get("grasps") or []) - 1, 0),
        "plan_calls": len(record.get("regrasps") or []),
        "planning_s": float(sum(record.get("planning_times_s") or [])),
        "cpu_s": float(record.get("cpu_time_s") or 0.0),
    }


def _row(s: dict[str, Any]) -> str:
    outcome = "success" if s["success"] else "failure"
    return (
        f"{outcome} {s['grasp_changes']:2d} changes {s['plan_calls']:2d} plans "
        f"{s['planning_s']:6.1f} s planning {s['cpu_s']:6.0f} s CPU"
    )


def markdown(out: dict[str, Any]) -> str:
    """The summary of :func:`main`'s ``out`` as a Markdown table of both methods and a line of the flips."""
    first, second = out["methods"]
    lines = [
        "| method | successes | grasp changes a trial | PlanGrasp calls a trial | planning s, median (total) "
        "| CPU s, median (total) |",
        "|---|---|---|---|---|---|",
    ]
    for method in (first, second):
        s = out[method]
        lines.append(
            f"| {method} | {s['successes']}/{len(out['seeds'])} | {s['mean_grasp_changes']:.2f} | "
            f"{s['mean_plan_calls']:.2f} | {s['median_planning_s']:.1f} ({s['total_planning_s']:.0f}) | "
            f"{s['median_cpu_s']:.0f} ({s['total_cpu_s']:.0f}) |"
        )
    flips, changes = out["flips"], out["grasp_changes"]

    def seeds(xs: list[int]) -> str:  # runs of consecutive seeds as N-M
        runs: list[list[int]] = []
        for x in xs:
            if runs and x == runs[-1][-1] + 1:
                runs[-1].append(x)
            else:
                runs.append([x])
        return ", ".join(f"{r[0]}-{r[-1]}" if len(r) > 2 else ", ".join(map(str, r)) for r in runs) or "none"

    lines += [
        "",
        f"{out['task'].capitalize()} seeds {seeds(out['seeds'])}: {second} against {first} flipped to success on "
        f"{seeds(flips['to_success'])}, to failure on {seeds(flips['to_failure'])} (exact McNemar p = "
        f"{flips['p']:.2g}); fewer grasp changes on {seeds(changes['fewer'])}, more on {seeds(changes['more'])} "
        f"(exact sign test p = {changes['p']:.2g}).",
    ]
    return "\n".join(lines)


def into(path: Path, out: dict[str, Any]) -> None:
    """Put :func:`markdown` of ``out`` between the document's ``method_pairs`` markers of this task and these
    methods."""
    tag = f"method_pairs {out['task']} {' '.join(out['methods'])}"
    start, end = f"<!-- {tag} -->", f"<!-- /{tag} -->"
    text = path.read_text()
    i, j = text.find(start), text.find(end)
    if i < 0 or j < i:
        raise ValueError(f"--into: {path} has no '{start}' ... '{end}' lines")
    path.write_text(text[: i + len(start)] + "\n" + markdown(out) + "\n" + text[j:])


def _arguments() -> tuple[argparse.ArgumentParser, argparse.Namespace, set[int] | None]:
    """The command line, checked: the parser (for errors found later), the arguments and the seeds asked for."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", type=Path, help="the result directory holding both methods' records")
    parser.add_argument("--task", required=True, choices=["pulling", "untangle", "threading"])
    parser.add_argument("--methods", nargs=2, required=True, metavar=("A", "B"), help="the two methods, A first")
    parser.add_argument("--seeds", default=None, help="only these seeds, N or N-M (default: every seed both hold)")
    parser.add_argument("--json", type=Path, default=None, help="also write the pairs and the summary here")
    parser.add_argument(
        "--into", type=Path, default=None, metavar="DOC.md", help="also write the summary between its markers there"
    )
    args = parser.parse_args()
    try:
        wanted = None if args.seeds is None else set(parse_seeds(args.seeds))
    except ValueError as exc:
        parser.error(str(exc))
    first, second = args.methods
    if first == second:
        parser.error("--methods: give two different methods")
    for method in (first, second):
        if not (args.results / args.task / method).is_dir():
            parser.error(f"--methods: no records at {args.results / args.task / method}")
    if args.json is not None and not args.json.parent.is_dir():
        parser.error(f"--json: no directory {args.json.parent}")
    if args.into is not None and not args.into.is_file():
        parser.error(f"--into: no file {args.into}")
    return parser, args, wanted


def main() -> int:
    parser, args, wanted = _arguments()
    first, second = args.methods
    a, b = records(args.results, args.task, first), records(args.results, args.task, second)
    seeds = sorted(set(a) & set(b) & (wanted if wanted is not None else set(a)))
    if not seeds:
        parser.error(f"no seed of {args.task} has records of both {first} and {second}")
    pairs = [{"seed": s, first: summary(a[s]), second: summary(b[s])} for s in seeds]
    for pair in pairs:
        print(f"seed {pair['seed']:3d}: {_row(pair[first])}  |  {_row(pair[second])}")
    out: dict[str, Any] = {"task": args.task, "methods": [first, second], "seeds": seeds, "pairs": pairs}
    for method in (first, second):
        rows = [p[method] for p in pairs]
        stats = {
            "successes": sum(r["success"] for r in rows),
            "mean_grasp_changes": statistics.fmean(r["grasp_changes"] for r in rows),
            "mean_plan_calls": statistics.fmean(r["plan_calls"] for r in rows),
            "median_planning_s": statistics.median(r["planning_s"] for r in rows),
            "total_planning_s": sum(r["planning_s"] for r in rows),
            "median_cpu_s": statistics.median(r["cpu_s"] for r in rows),
            "total_cpu_s": sum(r["cpu_s"] for r in rows),
        }
        out[method] = stats
        print(
            f"{method}: {stats['successes']}/{len(rows)} successes, {stats['mean_grasp_changes']:.2f} grasp changes "
            f"and {stats['mean_plan_calls']:.2f} PlanGrasp calls a trial, planning {stats['median_planning_s']:.1f} s "
            f"median ({stats['total_planning_s']:.0f} s in all), CPU {stats['median_cpu_s']:.0f} s median "
            f"({stats['total_cpu_s']:.0f} s in all)"
        )
    gained = [p["seed"] for p in pairs if p[second]["success"] and not p[first]["success"]]
    lost = [p["seed"] for p in pairs if p[first]["success"] and not p[second]["success"]]
    fewer = [p["seed"] for p in pairs if p[second]["grasp_changes"] < p[first]["grasp_changes"]]
    more = [p["seed"] for p in pairs if p[second]["grasp_changes"] > p[first]["grasp_changes"]]
    out["flips"] = {"to_success": gained, "to_failure": lost, "p": mcnemar_exact(len(gained), len(lost))}
    out["grasp_changes"] = {"fewer": fewer, "more": more, "p": mcnemar_exact(len(fewer), len(more))}
    print(
        f"{second} against {first}: flipped to success {gained or 'none'}, to failure {lost or 'none'} "
        f"(exact McNemar p {out['flips']['p']:.2g}); fewer grasp changes on {fewer or 'none'}, more on "
        f"{more or 'none'} (exact sign test p {out['grasp_changes']['p']:.2g})"
    )
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    if args.into is not None:
        try:
            into(args.into, out)
        except ValueError as exc:
            parser.error(str(exc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
