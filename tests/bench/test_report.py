"""The report's rows come from the records' methods: an ablation beside ``signature`` is a row like any other."""

from __future__ import annotations

import json

from ropeplan.bench.report import (
    filled_document,
    report,
    speed_rows,
    speed_table,
    summarize,
    table,
    trial_distribution,
)
from ropeplan.bench.spec import TrialSpec


def _record(root, method: str, seed: int, success: bool, wall_s: float, changes: int) -> None:
    path = TrialSpec("untangle", method, seed).path(root)
    path.parent.mkdir(parents=True, exist_ok=True)
    grasps = [{"left": None, "right": 1.0}] * (changes + 1)
    rec = {"task": "untangle", "method": method, "seed": seed, "success": success, "reason": "x"}
    path.write_text(json.dumps({**rec, "wall_time_s": wall_s, "sim_time_s": 60.0, "grasps": grasps}))


def test_the_topology_ablation_is_a_row_and_is_paired_with_signature(tmp_path):
    # seed 0: both succeed; seed 1: only signature-topo does; 3, 2 and 2, 1 grasp changes
    _record(tmp_path, "signature", 0, True, 120.0, 3)
    _record(tmp_path, "signature", 1, False, 240.0, 2)
    _record(tmp_path, "signature-topo", 0, True, 60.0, 2)
    _record(tmp_path, "signature-topo", 1, True, 120.0, 1)
    rows = {r["method"]: r for r in summarize(tmp_path)}
    assert sorted(rows) == ["signature", "signature-topo"]
    topo = rows["signature-topo"]
    assert (topo["success"], topo["trials"], topo["grasps_mean"], topo["wall_mean"]) == (2, 2, 1.5, 1.5)
    assert "| untangle | signature-topo | 2/2 |" in table(list(rows.values()))
    report(tmp_path, tmp_path / "out", with_plots=False)
    text = (tmp_path / "out" / "report.md").read_text()
    # paired with signature seed by seed: 2 seeds both ran, 0 wins and 1 loss for signature (seed 1), 1 tie
    assert "| untangle | signature | signature-topo | 2 | 0 | 1 | 1 |" in text


def _scene_record(task: str, method: str, seed: int, scene: dict) -> dict:
    return {"task": task, "method": method, "seed": seed, "config": {"scene": scene}}


def test_the_trial_distribution_counts_route_levels_and_start_locs_and_gives_the_ranges_that_vary():
    def untangle(seed: int, level: int, loc: float, goal_x: float, width: float) -> dict:
        scene = {"route_level": level, "start_loc": loc, "goal_point": [goal_x, 0.45, 0.835], "half_width": width}
        return {**scene, "name": "untangle", "fixtures": [{"x": 0.1, "z": 0.2}]}

    records = {
        # two methods on the same seeds: one scene per seed
        ("untangle", "a"): [
            _scene_record("untangle", "a", s, untangle(s, 1 + s % 2, 1.0, 0.1 * s, 0.2)) for s in range(3)
        ],
        ("untangle", "b"): [_scene_record("untangle", "b", 0, untangle(0, 1, 1.0, 0.0, 0.2))],
        ("threading", "a"): [
            _scene_record("threading", "a", s, {"fixtures": [{"x": 0.1 * s, "z": 0.3}], "goal_point": [0, 0, 0]})
            for s in (4, 5)
        ],
    }
    lines = trial_distribution(records).splitlines()
    # seeds 0 and 2 go through level 1, seed 1 through level 2; only the goal's x varies (0 to 0.2 m)
    assert lines == [
        "- threading: 2 seeds (4-5); varying fixtures[0].x 0.4 to 0.5",
        "- untangle: 3 seeds (0-2); route level 1: 2, 2: 1; start loc 1.0: 3; varying goal_point x 0 to 0.2",
    ]
    doc = "a\n<!-- ropeplan report -->\n<!-- /ropeplan report -->\n"
    doc += "<!-- ropeplan trials -->\nold\n<!-- /ropeplan trials -->\n"
    filled = filled_document(doc, [], trials="\n".join(lines))
    assert "old" not in filled and lines[1] in filled


def test_the_speed_table_gives_each_rows_median_real_time_factors():
    def rec(seed: int, sim: float, wall: float, cpu: float | None) -> dict:
        out = {"task": "untangle", "method": "signature", "seed": seed, "sim_time_s": sim, "wall_time_s": wall}
        return out if cpu is None else {**out, "cpu_time_s": cpu}

    # real-time factors 2.0, 0.5, 1.0 (median 1.0); simulated per CPU second 1.0 and 4.0 (the third keeps no CPU
    # time: median 2.5); wall minutes 1, 4, 1 (median 1); CPU minutes 2 and 0.5 (median 1.25)
    records = {
        ("untangle", "signature"): [rec(0, 120.0, 60.0, 120.0), rec(1, 120.0, 240.0, 30.0), rec(2, 60.0, 60.0, None)]
    }
    (row,) = speed_rows(records)
    assert row["trials"] == 3 and row["rtf_median"] == 1.0 and row["sim_per_cpu_median"] == 2.5
    assert row["wall_median_min"] == 1.0 and row["cpu_median_min"] == 1.25
    assert speed_table([row]).splitlines()[-1] == "| untangle | signature | 3 | 1.00 | 2.50 | 1.0 | 1.2 |"
    # a row of records without CPU seconds shows none rather than a made-up number
    (bare,) = speed_rows({("pulling", "x"): [rec(0, 30.0, 60.0, None)]})
    assert speed_table([bare]).splitlines()[-1] == "| pulling | x | 1 | 0.50 | - | 1.0 | - |"
    # the speed block of a document is filled like the others
    doc = (
        "<!-- ropeplan report -->\n<!-- /ropeplan report -->\n<!-- ropeplan speed -->\nold\n<!-- /ropeplan speed -->\n"
    )
    filled = filled_document(doc, [], speed=speed_table([row]))
    assert "old" not in filled and "| untangle | signature | 3 | 1.00 |" in filled
