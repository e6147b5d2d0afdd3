"""The results page of a result directory (``ropeplan report DIR --html``): the table, the plots and a row per
trial, each linking its replay (:mod:`ropeplan.bench.replay`) when the trial kept its trajectory
(``ropeplan bench --trajectories``)."""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ropeplan.bench.replay import write_replay
from ropeplan.bench.report import summarize, table
from ropeplan.bench.store import RecordError, read_record, record_files
from ropeplan.tasks.trajectory import Trajectory

REPLAYS = "replays"
"""The folder (under the page's) of the replays: ``replays/<task>/<method>/seed_<S>.html``."""


def results_page(out: str | Path, dest: str | Path, *, plots: Sequence[Path] = ()) -> list[Path]:
    """Write ``report.html`` (and the replay of each trial that kept its trajectory) into ``dest`` for the results
    under ``out``; ``plots``: pictures in ``dest`` to show. Returns the written paths, the page first.

    Raises:
        ValueError: when ``out`` holds no records.
    """
    rows = summarize(out)
    if not rows:
        raise ValueError(f"{out}: no records (<task>/<method>/seed_<S>.json) to report")
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    trials: list[str] = []
    for task, method, files in record_files(out):
        for path in files:
            try:
                record = read_record(path)
            except RecordError:
                continue
            if record.get("valid") is False:
                continue
            link = _replay(record, path, dest / REPLAYS / task / method / f"{path.stem}.html")
            if link is not None:
                written.append(link)
            trials.append(_trial_row(task, method, record, None if link is None else link.relative_to(dest)))
    page = dest / "report.html"
    pictures = "".join(
        f'<figure><img src="{html.escape(p.relative_to(dest).as_posix())}" alt="{html.escape(p.stem)}"></figure>'
        for p in plots
        if p.suffix == ".png" and p.is_relative_to(dest)
    )
    page.write_text(
        _PAGE.format(
            title=html.escape(f"ropeplan results: {Path(out).name}"),
            summary=_html_table(table(rows)),
            plots=pictures,
            trials="".join(trials),
        ),
        encoding="utf-8",
    )
    return [page, *written]


def _replay(record: dict[str, Any], record_path: Path, target: Path) -> Path | None:
    """Write the trial's replay to ``target``; None when the record names no trajectory or its file is gone."""
    named = record.get("trajectory") or ""
    if not named:
        return None
    source = Path(named) if Path(named).is_absolute() else record_path.parent / named
    try:
        trajectory = Trajectory.load(source)
    except ValueError:
        return None
    target.parent.mkdir(parents=True, exist_ok=True)
    return write_replay(record, trajectory, target)


def _trial_row(task: str, method: str, record: dict[str, Any], replay: Path | None) -> str:
    cells = [
        task,
        method,
        str(record.get("seed", "")),
        "success" if record.get("success") else "failure",
        str(record.get("reason", "")),
        str(record.get("iterations", "")),
        str(max(len(record.get("grasps", [])) - 1, 0)),
        f"{float(record.get('sim_time_s') or 0.0):.1f}",
        f"{float(record.get('wall_time_s') or 0.0) / 60:.1f}",
    ]
    link = "" if replay is None else f'<a href="{html.escape(replay.as_posix())}">replay</a>'
    return "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + f"<td>{link}</td></tr>"


def _html_table(markdown: str) -> str:
    """A Markdown table (:func:`ropeplan.bench.report.table`) as HTML."""
    lines = [line.strip().strip("|").split("|") for line in markdown.splitlines() if line.strip()]
    head, body = lines[0], lines[2:]
    out = "<tr>" + "".join(f"<th>{html.escape(c.strip())}</th>" for c in head) + "</tr>"
    for cells in body:
        out += "<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in cells) + "</tr>"
    return f"<table>{out}</table>"


_PAGE = """<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ font: 14px system-ui, sans-serif; margin: 20px; color: #222; }}
  table {{ border-collapse: collapse; margin: 8px 0 20px; }}
  td, th {{ padding: 2px 8px; border-bottom: 1px solid #ddd; text-align: left; }}
  figure {{ display: inline-block; margin: 0 12px 12px 0; }} img {{ max-width: 560px; }}
</style>
</head>
<body>
<h1>{title}</h1>
<p>Success k/N with the 95 % Wilson interval of the rate; times in minutes, mean (std); grasp changes per trial,
mean (std). The full report, with its statistics: report.md.</p>
{summary}
{plots}
<h2>Trials</h2>
<table>
<tr><th>task</th><th>method</th><th>seed</th><th>outcome</th><th>reason</th><th>iterations</th><th>grasp changes</th>
<th>sim time (s)</th><th>wall time (min)</th><th>replay</th></tr>
{trials}
</table>
</body>
</html>
"""


__all__ = ["REPLAYS", "results_page"]
