"""The paper's tables from a directory of trial records: success with Wilson intervals, times, grasp changes, the
Threading stages, where the time went, the paired comparison with ``signature``; Markdown, CSV, plots, and the
blocks of a document that ``ropeplan report --into`` fills."""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

from ropeplan.bench.stats import (
    against_paper,
    markdown_cell,
    paired_rows,
    paired_table,
    paper_table,
    wilson_interval,
)
from ropeplan.bench.store import (
    RecordError,
    load_records,
)
from ropeplan.files import atomic_path, write_atomic

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def software_summary(records: Iterable[dict[str, Any]]) -> str:
    """One line on which MuJoCo and OMPL versions made ``records``, with counts, e.g. ``"mujoco 4.1.0, ompl
    2.0.1: 25 records"``; records from before versions were recorded count as ``"not recorded"``."""
    counts: dict[str, int] = {}
    for r in records:
        sw = (r.get("config") or {}).get("software")
        key = f"mujoco {sw.get('mujoco')}, ompl {sw.get('ompl')}" if sw else "not recorded"
        counts[key] = counts.get(key, 0) + 1
    return "; ".join(f"{key}: {n} record{'s' if n != 1 else ''}" for key, n in sorted(counts.items()))


def records_software(out: str | Path) -> str:
    """:func:`software_summary` of the valid records under ``out``."""
    return software_summary(r for recs in load_records(out).values() for r in recs)


def _made_by(record: dict[str, Any]) -> dict[str, Any]:
    """What a table's rows must share, of one record: its protocol, its code revision and its MuJoCo."""
    config = record.get("config") or {}
    revision = (config.get("provenance") or {}).get("revision") or {}
    return {
        "protocol": config.get("protocol"),
        "revision": revision.get("commit"),
        "mujoco": (config.get("software") or {}).get("mujoco"),
    }


_NOT_RUN = ("crashed", "timed out", "no valid trial")


def table_conflict(records: dict[tuple[str, str], list[dict[str, Any]]]) -> str | None:
    """Why the records of one task cannot stand in one table (None: they can): two of its records were made
    under different protocols (naming the first setting that differs), at different code revisions or with
    different MuJoCo versions. Failure records of trials that never ran a method (a crash, a timeout, a seed without
    a trial: no protocol in their configuration) are left out."""
    from ropeplan.tasks.protocol import protocol_difference

    first: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {}
    for (task, method), recs in sorted(records.items()):
        for r in recs:
            if "protocol" not in (r.get("config") or {}) and r.get("end") in _NOT_RUN:
                continue
            made = _made_by(r)
            where = f"{method} seed {r.get('seed')}"
            if task not in first:
                first[task] = (where, made, r)
                continue
            then_where, then, _ = first[task]
            field = protocol_difference(then["protocol"], made["protocol"])
            if field is not None:
                return f"{task}: {then_where} and {where} ran under different protocols (differing in {field})"
            for key in ("revision", "mujoco"):
                if then[key] != made[key]:
                    return f"{task}: {then_where} ({key} {then[key]}) and {where} ({key} {made[key]}) differ in {key}"
    return None


def protocol_summary(records: dict[tuple[str, str], list[dict[str, Any]]]) -> str:
    """The protocol of each task's records, once, in words (a Markdown list): budget, controller, substrate, revision,
    machines."""
    lines = []
    seen: set[str] = set()
    for (task, _), recs in sorted(records.items()):
        if task in seen:
            continue
        made = next((r for r in recs if (r.get("config") or {}).get("protocol")), None)
        if made is None:
            continue
        seen.add(task)
        p = made["config"]["protocol"]
        loop = p["loop"]
        mppi = loop["mppi"]
        revision = ((made["config"].get("provenance") or {}).get("revision")) or {}
        machines = sorted(
            {
                f"{m.get('cpu')} ({m.get('isa')}, {m.get('cores')} cores)"
                for r in (x for rs in (v for (t, _), v in records.items() if t == task) for x in rs)
                if (m := ((r.get("config") or {}).get("provenance") or {}).get("machine"))
            }
        )
        budget = loop.get("budget_s")
        lines.append(
            f"- {task}: protocol version {p['version']}, trials `{p['trials']}`, budget "
            f"{'none' if budget is None else f'{budget:g} s'} of controller time, MPPI K = {mppi['samples']} at "
            f"{mppi['duration']:g} s over {mppi['horizon']} steps, lazy candidate evaluation "
            f"{'on' if loop['plan_grasp']['lazy'] else 'off'}; revision {revision.get('commit') or 'not recorded'}"
            f"{'' if revision.get('clean', True) else ' (with uncommitted changes)'}; machines: "
            f"{', '.join(machines) or 'not recorded'}"
        )
    return "\n".join(lines)


DISTRIBUTION_COUNTS = ("route_level", "start_loc")
"""Scene values the trial distribution counts, value by value (the others that vary are given as ranges)."""
_AXES = "xyz"


def _numbers(value: Any, name: str) -> dict[str, float]:
    """The numbers inside a scene value by name (``goal_point x``, ``fixtures[1].z``): a 3-vector's axes x, y, z,
    other lists by index, dicts by key."""
    if isinstance(value, bool):
        return {}
    if isinstance(value, (int, float)):
        return {name: float(value)}
    out: dict[str, float] = {}
    if isinstance(value, dict):
        for key, inner in value.items():
            out.update(_numbers(inner, f"{name}.{key}" if name else str(key)))
    elif isinstance(value, list):
        axes = len(value) == 3 and all(isinstance(x, (int, float)) for x in value)
        for index, inner in enumerate(value):
            out.update(_numbers(inner, f"{name} {_AXES[index]}" if axes else f"{name}[{index}]"))
    return out


def _scene_ranges(scenes: Sequence[dict[str, Any]]) -> list[str]:
    """The numbers that vary between ``scenes`` (every scene's), as ranges, in the scenes' order of keys."""
    numbers = [_numbers({k: v for k, v in s.items() if k not in DISTRIBUTION_COUNTS}, "") for s in scenes]
    out = []
    for name in numbers[0]:
        column = [n[name] for n in numbers if name in n]
        if len(column) == len(numbers) and min(column) != max(column):
            out.append(f"{name} {min(column):.3g} to {max(column):.3g}")
    return out


def trial_distribution(records: dict[tuple[str, str], list[dict[str, Any]]]) -> str:
    """What each task's trials were (a Markdown list), from the scenes its records ran (one per seed): the seeds,
    the counts of :data:`DISTRIBUTION_COUNTS` (Untangle's route level through the rack and start grasp loc) and the
    ranges of the scene's numbers that vary (goal, rack size, rope root; m)."""
    lines = []
    for task in sorted({t for t, _ in records}):
        scenes: dict[int, dict[str, Any]] = {}
        for (t, _), recs in sorted(records.items()):
            for r in recs:
                scene = (r.get("config") or {}).get("scene")
                if t == task and isinstance(scene, dict) and isinstance(r.get("seed"), int):
                    scenes.setdefault(r["seed"], scene)
        if not scenes:
            continue
        parts = [f"{len(scenes)} seeds ({min(scenes)}-{max(scenes)})"]
        ordered = [scenes[s] for s in sorted(scenes)]
        for key in DISTRIBUTION_COUNTS:
            counts = Counter(json.dumps(s[key]) for s in ordered if s.get(key) is not None)
            if counts:
                parts.append(f"{key.replace('_', ' ')} " + ", ".join(f"{v}: {n}" for v, n in sorted(counts.items())))
        ranges = _scene_ranges(ordered)
        parts.append("varying " + "; ".join(ranges) if ranges else "no other scene number varies")
        lines.append(f"- {task}: " + "; ".join(parts))
    return "\n".join(lines)


def invalid_seeds(out: str | Path) -> dict[str, list[int]]:
    """Per task, the seeds whose records say they gave no valid trial (:func:`no_trial_record`), for any method."""
    seeds: dict[str, set[int]] = {}
    for (task, _), recs in load_records(out, invalid=True).items():
        seeds.setdefault(task, set()).update(int(r["seed"]) for r in recs)
    return {task: sorted(v) for task, v in sorted(seeds.items())}


def infrastructure_failures(out: str | Path) -> list[tuple[tuple[str, str], list[int]]]:
    """Per (task, method), the seeds of records of trials the harness ended
    (:func:`~ropeplan.tasks.record.is_infrastructure`), which the tables leave out."""
    found = load_records(out, infrastructure=True)
    return [(key, [int(r["seed"]) for r in recs]) for key, recs in sorted(found.items())]


def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    if not values:
        return float("nan"), float("nan")
    mean = sum(values) / len(values)
    var = sum((v - mean) ** 2 for v in values) / (len(values) - 1) if len(values) > 1 else 0.0
    return mean, math.sqrt(var)


def summarize(
    out: str | Path, by: str | None = None, *, skipped: list[RecordError] | None = None
) -> list[dict[str, Any]]:
    """One row per (task, method) over the records under ``out``, as in the paper's tables: successes out of
    trials with the 95 % Wilson interval of the rate, and mean and std of wall time, CPU time (the trial's process
    and its workers; over the records that keep it) and simulated time (minutes) and of grasp changes; also the
    median wall time.

    With ``by`` (a scene setting of the records, e.g. ``"route_level"``), one row per (task, method, value), the
    value in ``row["group"]`` and the setting's name in ``row["by"]``; a record without it (a trial that crashed
    before its scene was made) is grouped under ``None``.

    Files that are not valid records are left out (and appended to ``skipped`` when it is given).
    """
    rows = []
    for (task, method), all_recs in load_records(out, skipped=skipped).items():
        for group, recs in _grouped(all_recs, by):
            row = {"task": task, "method": method, **({} if by is None else {"by": by, "group": group})}
            rows.append({**row, **_summary(recs)})
    return rows


def _grouped(recs: list[dict[str, Any]], by: str | None) -> list[tuple[Any, list[dict[str, Any]]]]:
    if by is None:
        return [(None, recs)]
    groups: dict[str, tuple[Any, list[dict[str, Any]]]] = {}
    for r in recs:
        value = ((r.get("config") or {}).get("scene") or {}).get(by)
        groups.setdefault(json.dumps(value), (value, []))[1].append(r)
    return [groups[k] for k in sorted(groups)]


def _summary(recs: list[dict[str, Any]]) -> dict[str, Any]:
    """The numbers of one row of :func:`summarize`."""
    ok = sum(bool(r["success"]) for r in recs)
    lo, hi = wilson_interval(ok, len(recs))
    wall = [r["wall_time_s"] / 60 for r in recs]
    row: dict[str, Any] = {"success": ok, "trials": len(recs)}
    row["rate_low"], row["rate_high"] = lo, hi
    row["wall_mean"], row["wall_std"] = _mean_std(wall)
    row["wall_median"] = statistics.median(wall)
    row["sim_mean"], row["sim_std"] = _mean_std([r["sim_time_s"] / 60 for r in recs])
    row["cpu_mean"], row["cpu_std"] = _mean_std([r["cpu_time_s"] / 60 for r in recs if r.get("cpu_time_s")])
    row["grasps_mean"], row["grasps_std"] = _mean_std([max(len(r["grasps"]) - 1, 0) for r in recs])
    return row


def _subgoal_elements(scene: dict[str, Any]) -> list[list[list[int]]]:
    """The elements of each threading subgoal's signature, from a record's scene settings.

    A Threading scene's obstacle loops are ``loop1 .. loopN``, one per fixture in the order of ``fixtures``
    (``ThreadingScene.skeleton``); subgoal k links the first k + 1 names of ``threading_order`` once each.
    """
    names = [f"loop{k}" for k in range(1, len(scene["fixtures"]) + 1)]
    order = list(scene["threading_order"])
    return [[[1 if n in order[: k + 1] else 0 for n in names]] for k in range(len(order))]


def stages(out: str | Path) -> list[dict[str, Any]]:
    """Per threading (task, method) and fixture, over the records under ``out``: how many trials reached that
    stage (a milestone for the fixture) and in how many the first such milestone had the subgoal's signature
    (the fixture really threaded, the earlier ones still threaded). Records of tasks without fixtures are skipped.

    This is where Wang et al.'s and TAMP's hand-overs go wrong: they count a fixture as done when the hand-over
    at the tip works, whatever the signature.
    """
    rows = []
    for (task, method), recs in load_records(out).items():
        scenes = [(r.get("config") or {}).get("scene") or {} for r in recs]
        known = [sc for sc in scenes if "threading_order" in sc and "fixtures" in sc]
        if not known:
            continue
        order = list(known[0]["threading_order"])
        counts = [{"reached": 0, "threaded": 0} for _ in order]
        for rec, sc in zip(recs, scenes, strict=True):
            if sc not in known:
                continue  # a trial that crashed before it started: it reached no stage
            goals = _subgoal_elements(sc)
            first: dict[int, dict[str, Any]] = {}
            for m in rec.get("milestones", []):
                first.setdefault(int(m["subgoal"]), m)
            for k, m in first.items():
                if 0 <= k < len(counts):
                    counts[k]["reached"] += 1
                    counts[k]["threaded"] += sorted(m["signature"]) == goals[k]
        for k, c in enumerate(counts):
            rows.append({"task": task, "method": method, "stage": k + 1, "fixture": order[k], "trials": len(recs), **c})
    return rows


def phases(out: str | Path) -> list[dict[str, Any]]:
    """Per (task, method), over the records under ``out`` that keep them (``phase_times_s``): the
    mean seconds of work per phase (:mod:`ropeplan.timing`) and the mean wall time of a trial."""
    from ropeplan.timing import PHASES

    rows = []
    for (task, method), recs in load_records(out).items():
        timed = [r for r in recs if isinstance(r.get("phase_times_s"), dict) and r["phase_times_s"]]
        if not timed:
            continue
        names = [p for p in PHASES if any(p in r["phase_times_s"] for r in timed)]
        mean = {p: sum(float(r["phase_times_s"].get(p, 0.0)) for r in timed) / len(timed) for p in names}
        wall = sum(float(r["wall_time_s"]) for r in timed) / len(timed)
        rows.append({"task": task, "method": method, "trials": len(timed), "of": len(recs), "wall": wall, **mean})
    return rows


def phase_table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of :func:`phases` rows (seconds per trial, means)."""
    from ropeplan.timing import PHASES

    names = [p for p in PHASES if any(p in r for r in rows)]
    lines = [
        "| task | method | trials | wall (s) | " + " | ".join(n.replace("_", " ") for n in names) + " |",
        "|---|---|---|---|" + "---|" * len(names),
    ]
    for r in rows:
        cells = " | ".join(f"{r[n]:.1f}" if n in r else "-" for n in names)
        lines.append(
            f"| {markdown_cell(r['task'])} | {markdown_cell(r['method'])} | {r['trials']}/{r['of']} | "
            f"{r['wall']:.1f} | {cells} |"
        )
    return "\n".join(lines)


def speed_rows(records: dict[tuple[str, str], list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Per (task, method), how fast its trials ran: the median whole-trial real-time factor (a trial's simulated
    seconds over its wall seconds, planning included), the median simulated seconds per CPU second (the trial's
    process and its workers: what the machine's load does not change) and the median wall and CPU minutes, each
    over the records that keep the numbers it needs."""
    rows = []
    for (task, method), recs in sorted(records.items()):
        sim = [(float(r.get("sim_time_s") or 0.0), r) for r in recs]
        rtf = [t / float(r["wall_time_s"]) for t, r in sim if float(r.get("wall_time_s") or 0.0) > 0.0]
        per_cpu = [t / float(r["cpu_time_s"]) for t, r in sim if float(r.get("cpu_time_s") or 0.0) > 0.0]
        rows.append(
            {
                "task": task,
                "method": method,
                "trials": len(recs),
                "rtf_median": statistics.median(rtf) if rtf else math.nan,
                "sim_per_cpu_median": statistics.median(per_cpu) if per_cpu else math.nan,
                "wall_median_min": statistics.median(float(r["wall_time_s"]) / 60 for r in recs) if recs else math.nan,
                "cpu_median_min": statistics.median(float(r["cpu_time_s"]) / 60 for r in recs if r.get("cpu_time_s"))
                if any(r.get("cpu_time_s") for r in recs)
                else math.nan,
            }
        )
    return rows


def speed_table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of :func:`speed_rows`."""

    def number(x: float, digits: int) -> str:
        return "-" if math.isnan(x) else f"{x:.{digits}f}"

    lines = [
        "| task | method | trials | median real-time factor | median simulated s per CPU s | median wall (min) "
        "| median CPU (min) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {markdown_cell(r['task'])} | {markdown_cell(r['method'])} | {r['trials']} | "
            f"{number(r['rtf_median'], 2)} | {number(r['sim_per_cpu_median'], 2)} | "
            f"{number(r['wall_median_min'], 1)} | {number(r['cpu_median_min'], 1)} |"
        )
    return "\n".join(lines)


def stage_table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of :func:`stages` rows."""
    lines = [
        "| task | method | stage | fixture | trials that reached it | of which threaded (subgoal signature) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {markdown_cell(r['task'])} | {markdown_cell(r['method'])} | {r['stage']} | "
            f"{markdown_cell(r['fixture'])} | {r['reached']}/{r['trials']} | "
            f"{r['threaded']}/{r['reached']} |"
        )
    return "\n".join(lines)


def table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of :func:`summarize` rows, in the paper's format."""
    by = next((r["by"] for r in rows if "by" in r), None)
    lines = [
        f"| task | method |{f' {by} |' if by else ''} success | 95 % interval | wall time (min) | median wall (min) "
        "| CPU time (min) | sim time (min) | grasp changes |",
        "|---|---|---|---|---|---|---|---|---|" + ("---|" if by else ""),
    ]
    for r in rows:
        group = f" {markdown_cell(json.dumps(r.get('group')))} |" if by else ""
        cpu = "-" if math.isnan(r["cpu_mean"]) else f"{r['cpu_mean']:.1f} ({r['cpu_std']:.1f})"
        lines.append(
            f"| {markdown_cell(r['task'])} | {markdown_cell(r['method'])} |{group} {r['success']}/{r['trials']} | "
            f"{100 * r['rate_low']:.0f}-{100 * r['rate_high']:.0f} % | {r['wall_mean']:.1f} ({r['wall_std']:.1f}) | "
            f"{r['wall_median']:.1f} | {cpu} | {r['sim_mean']:.1f} ({r['sim_std']:.1f}) | "
            f"{r['grasps_mean']:.1f} ({r['grasps_std']:.1f}) |"
        )
    return "\n".join(lines)


CSV_COLUMNS = (
    "task",
    "method",
    "success",
    "trials",
    "rate_low",
    "rate_high",
    "wall_mean",
    "wall_std",
    "wall_median",
    "cpu_mean",
    "cpu_std",
    "sim_mean",
    "sim_std",
    "grasps_mean",
    "grasps_std",
)


def csv_table(rows: Sequence[dict[str, Any]]) -> str:
    """The :func:`summarize` rows as CSV (times in minutes; a name with a comma or a quote is quoted)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for r in rows:
        writer.writerow([str(r[c]) if isinstance(r[c], str | int) else f"{r[c]:.4f}" for c in CSV_COLUMNS])
    return out.getvalue()


def plots(out: str | Path, dest: str | Path) -> list[Path]:
    """Per task, two PNGs in ``dest``: the success rate per method with its 95 % interval, and the wall-time
    distribution per method. Needs matplotlib (``pip install 'ropeplan[report]'``)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ValueError(f"plots need matplotlib ({exc}): pip install 'ropeplan[report]'") from None
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    groups = load_records(out)
    rows = summarize(out)
    written = []
    for task in sorted({t for t, _ in groups}):
        task_rows = [r for r in rows if r["task"] == task]
        names = [r["method"] for r in task_rows]
        rate = [r["success"] / r["trials"] for r in task_rows]
        err = [
            [max(0.0, p - r["rate_low"]) for p, r in zip(rate, task_rows, strict=True)],
            [max(0.0, r["rate_high"] - p) for p, r in zip(rate, task_rows, strict=True)],
        ]
        fig, ax = plt.subplots(figsize=(max(3.6, 1.2 + 1.1 * len(names)), 3.2))
        ax.bar(names, rate, yerr=err, capsize=4, color="#4a7ab0")
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("success rate (95 % interval)")
        ax.set_title(f"{task}: success per method")
        for i, r in enumerate(task_rows):
            ax.text(i, 0.02, f"{r['success']}/{r['trials']}", ha="center", color="white")
        fig.tight_layout()
        written.append(_save_figure(plt, fig, dest / f"{task}_success.png"))
        fig, ax = plt.subplots(figsize=(max(3.6, 1.2 + 1.1 * len(names)), 3.2))
        walls = [[r["wall_time_s"] / 60 for r in groups[(task, m)]] for m in names]
        ax.boxplot(walls, showmeans=True)
        ax.set_xticks(range(1, len(names) + 1), names)
        ax.set_ylabel("wall time per trial (min)")
        ax.set_title(f"{task}: wall time per method")
        fig.tight_layout()
        written.append(_save_figure(plt, fig, dest / f"{task}_wall_time.png"))
        pairs = [r for r in paired_rows(groups) if r["task"] == task]
        if pairs:
            written.append(_paired_plot(plt, task, pairs, dest / f"{task}_paired.png"))
    return written


def _paired_plot(plt: ModuleType, task: str, pairs: Sequence[dict[str, Any]], path: Path) -> Path:
    """Per baseline, the seeds the reference won and lost against it, with the exact McNemar p-value."""
    fig, ax = plt.subplots(figsize=(max(3.6, 1.2 + 1.4 * len(pairs)), 3.2))
    x = range(len(pairs))
    ax.bar([i - 0.2 for i in x], [r["wins"] for r in pairs], width=0.4, color="#4a9a5a", label="wins")
    ax.bar([i + 0.2 for i in x], [r["losses"] for r in pairs], width=0.4, color="#b04a4a", label="losses")
    labels = [f"{r['method']}\np = {r['p_value']:.2g} ({r['seeds']} seeds)" for r in pairs]
    ax.set_xticks(list(x), labels, fontsize=8)
    ax.set_ylabel("seeds")
    ax.set_title(f"{task}: {pairs[0]['reference']}, paired", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save_figure(plt, fig, path)


def _save_figure(plt: ModuleType, fig: Figure, path: Path) -> Path:
    """Save a figure as a PNG atomically (a link in its place is replaced, not written through) and close it."""
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, format="png")
    finally:
        plt.close(fig)
    return path


def update_table(
    path: str | Path,
    rows: Sequence[dict[str, Any]],
    stage_rows: Sequence[dict[str, Any]] = (),
    *,
    block: str | None = None,
    pair_rows: Sequence[dict[str, Any]] = (),
) -> None:
    """Replace the table between the ``<!-- ropeplan report -->`` and ``<!-- /ropeplan report -->`` lines of a
    Markdown file with :func:`table` of ``rows``; and, when the file also has ``<!-- ropeplan stages -->`` ...
    ``<!-- /ropeplan stages -->`` lines, the table between those with :func:`stage_table` of ``stage_rows``; and
    likewise between ``<!-- ropeplan paired -->`` lines the :func:`~ropeplan.bench.stats.paired_table` of
    ``pair_rows``.

    With ``block``, the markers carry that name (``<!-- ropeplan report NAME -->`` ... ``<!-- /ropeplan report
    NAME -->``), so one document can hold the tables of several result directories.

    Raises:
        ValueError: if the file lacks the report markers, or ``block`` is not a plain name.
    """
    path = Path(path)
    text = filled_document(path.read_text(), rows, stage_rows, block=block, name=str(path), pair_rows=pair_rows)
    write_atomic(path, text, follow=True)


def filled_document(
    text: str,
    rows: Sequence[dict[str, Any]],
    stage_rows: Sequence[dict[str, Any]] = (),
    *,
    block: str | None = None,
    name: str = "document",
    pair_rows: Sequence[dict[str, Any]] = (),
    paper_rows: Sequence[dict[str, Any]] = (),
    protocols: str = "",
    trials: str = "",
    speed: str = "",
) -> str:
    """The Markdown ``text`` with its report (and stages, paired, paper, protocol, trials, speed) blocks filled, as
    :func:`update_table` writes it: ``paper_rows`` from :func:`~ropeplan.bench.stats.against_paper`, ``protocols``
    from :func:`protocol_summary`, ``trials`` from :func:`trial_distribution`, ``speed`` from :func:`speed_table`."""
    if block is not None and (not block or not all(c.isalnum() or c in "-_" for c in block)):
        raise ValueError(f"block: expected a name of letters, digits, '-' or '_', got {block!r}")
    tag = "" if block is None else f" {block}"
    report_start, report_end = f"<!-- ropeplan report{tag} -->", f"<!-- /ropeplan report{tag} -->"
    stages_start, stages_end = f"<!-- ropeplan stages{tag} -->", f"<!-- /ropeplan stages{tag} -->"
    start, end = text.find(report_start), text.find(report_end)
    if start < 0 or end < start:
        raise ValueError(f"{name}: no '{report_start}' ... '{report_end}' block to put the table in")
    text = text[: start + len(report_start)] + "\n" + table(rows) + "\n" + text[end:]
    start, end = text.find(stages_start), text.find(stages_end)
    if 0 <= start < end:
        text = text[: start + len(stages_start)] + "\n" + stage_table(stage_rows) + "\n" + text[end:]
    paired_start, paired_end = f"<!-- ropeplan paired{tag} -->", f"<!-- /ropeplan paired{tag} -->"
    start, end = text.find(paired_start), text.find(paired_end)
    if 0 <= start < end:
        text = text[: start + len(paired_start)] + "\n" + paired_table(pair_rows) + "\n" + text[end:]
    for kind, body in (
        ("paper", paper_table(paper_rows)),
        ("protocol", protocols),
        ("trials", trials),
        ("speed", speed),
    ):
        begin, finish = f"<!-- ropeplan {kind}{tag} -->", f"<!-- /ropeplan {kind}{tag} -->"
        start, end = text.find(begin), text.find(finish)
        if 0 <= start < end:
            text = text[: start + len(begin)] + "\n" + body + "\n" + text[end:]
    return text


def report(out: str | Path, dest: str | Path | None = None, *, with_plots: bool = True) -> list[Path]:
    """Write ``report.md``, ``report.csv`` and (with matplotlib) the plots for the results under ``out`` into
    ``dest`` (default: ``out``); returns the written paths."""
    not_records: list[RecordError] = []
    # before anything is written: a wrong directory raises and leaves no trace
    rows = summarize(out, skipped=not_records)
    if not rows:
        raise ValueError(f"{out}: no records (<task>/<method>/seed_<S>.json) to report")
    everything = load_records(out)
    if (conflict := table_conflict(everything)) is not None:
        raise ValueError(f"{out}: rows of one table must share one protocol, revision and MuJoCo: {conflict}")
    dest = Path(dest or out)
    dest.mkdir(parents=True, exist_ok=True)
    md = dest / "report.md"
    write_atomic(md, report_text(out, rows, everything, not_records))
    csv_file = dest / "report.csv"
    write_atomic(csv_file, csv_table(rows))
    written = [md, csv_file]
    if with_plots:
        written += plots(out, dest)
    return written


def report_text(
    out: str | Path,
    rows: Sequence[dict[str, Any]],
    everything: dict[tuple[str, str], list[dict[str, Any]]],
    not_records: Sequence[RecordError] = (),
) -> str:
    """``report.md``'s text for the records under ``out`` (``rows`` from :func:`summarize`, ``everything`` from
    :func:`~ropeplan.bench.store.load_records`, ``not_records`` the files that are not records): the table, what the
    trials cost, what was left out, the software, protocol and trials, then the sections on where the time goes,
    the paired and the paper's comparisons and Threading's stages."""
    text = (
        "Success k/N with the 95 % Wilson interval of the rate; times in minutes, mean (std); grasp changes per "
        "trial, mean (std).\n\n" + table(rows) + "\n"
    )
    made = [r for recs in everything.values() for r in recs]
    wall_h = sum(float(r.get("wall_time_s") or 0.0) for r in made) / 3600
    cpu_h = sum(float(r.get("cpu_time_s") or 0.0) for r in made) / 3600
    text += f"\nWhat the {len(made)} trials cost: {wall_h:.2f} h of wall time, {cpu_h:.2f} h of CPU time.\n"
    if harness := infrastructure_failures(out):
        listed = "; ".join(f"{task} {method}: seeds {', '.join(map(str, seeds))}" for (task, method), seeds in harness)
        text += (
            f"\nTrials the harness ended (timed out, killed, or the method could not be made), left out of the table "
            f"and run again by a resumed benchmark: {listed}.\n"
        )
    skipped = invalid_seeds(out)
    if skipped:
        listed = "; ".join(f"{task}: {', '.join(map(str, seeds))}" for task, seeds in skipped.items())
        text += f"\nSeeds that gave no valid trial, left out of the table (the same for every method): {listed}.\n"
    if not_records:
        listed = "; ".join(f"{e.path} ({e.reason})" for e in not_records)
        text += f"\n{len(not_records)} file(s) in the directory are not valid records and are left out: {listed}.\n"
    text += f"\nSoftware of the records: {records_software(out)}.\n"
    if protocols := protocol_summary(everything):
        text += f"\nProtocol (every method of a task shares it):\n\n{protocols}\n"
    if trials := trial_distribution(everything):
        text += f"\nTrials (from the scenes the records ran, one per seed; lengths in m):\n\n{trials}\n"
    return text + _sections(out, everything)


def _sections(out: str | Path, everything: dict[tuple[str, str], list[dict[str, Any]]]) -> str:
    """The report's sections after its table: where the time goes, the paired and the paper's comparisons, Threading's
    stages (each only where the records have something for it)."""
    text = ""
    phase_rows = phases(out)
    if phase_rows:
        text += (
            "\n## Where the time goes\n\nSeconds of work per trial and phase, means over the records that keep them "
            "(the candidate workers' seconds included, so phases can add up to more than the wall time; each second "
            "counted under the innermost phase: docs of ropeplan.timing).\n\n" + phase_table(phase_rows) + "\n"
        )
    if everything:
        text += (
            "\n## How fast the trials ran\n\nThe whole-trial real-time factor is a trial's simulated seconds (the "
            "robot's time, grasp changes' motions included) over its wall seconds (planning included); it depends "
            "on what else loaded the machine, so compare it only between rows made interleaved on one machine. "
            "Simulated seconds per CPU second (the trial's process and its workers) do not depend on the load.\n\n"
            + speed_table(speed_rows(everything))
            + "\n"
        )
    pair_rows = paired_rows(everything)
    if pair_rows:
        text += (
            "\n## Paired comparison with signature\n\nEvery method runs the same trials (the seed makes the trial), so "
            "each baseline is compared with `signature` seed by seed on the seeds both ran: wins (signature solved "
            "it, the baseline did not), losses, ties, and the exact two-sided McNemar p-value (a sign test on the "
            "wins and losses; docs of ropeplan.bench.stats).\n\n" + paired_table(pair_rows) + "\n"
        )
    paper_rows = against_paper(everything)
    if paper_rows:
        text += (
            "\n## Against the paper's counts\n\nThe paper's trials are another sample, so each row of ours that is "
            "one of the paper's methods is compared with its published count by a two-sided Fisher exact test "
            "(docs of ropeplan.bench.stats); the paper's own method is our `signature-paper`.\n\n"
            + paper_table(paper_rows)
            + "\n"
        )
    stage_rows = stages(out)
    if stage_rows:
        text += (
            "\n## Threading stages\n\nPer fixture: the trials whose method counted it as done (a milestone), and "
            "how many of those had the subgoal's signature at that moment.\n\n" + stage_table(stage_rows) + "\n"
        )
    return text


__all__ = [
    "CSV_COLUMNS",
    "DISTRIBUTION_COUNTS",
    "csv_table",
    "filled_document",
    "infrastructure_failures",
    "invalid_seeds",
    "phase_table",
    "phases",
    "plots",
    "protocol_summary",
    "records_software",
    "report",
    "report_text",
    "software_summary",
    "speed_rows",
    "speed_table",
    "stage_table",
    "stages",
    "summarize",
    "table",
    "table_conflict",
    "trial_distribution",
    "update_table",
]
