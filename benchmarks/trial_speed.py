"""Whole trials under a method's own settings and under speed settings, paired on the same seeds: success, simulated
time, wall time and the real-time factor (simulated / wall time, planning included), for issue 16's question of
which speed settings keep every success.

    pip install ".[sim]"
    python benchmarks/trial_speed.py --task untangle --seeds 0-3 --profile all-goals+budget-15k+k16
    python benchmarks/trial_speed.py --task threading --method signature --seeds 0-9 --profile budget-15k

Each trial runs in a fresh interpreter (OMPL's generator is global and seeded once a process, as the CLI seeds it),
first with the method as ``ropeplan bench`` runs it ("default"), then with the profile's settings, seed after seed,
so both see the same machine load. A profile is one or more of these joined by ``+``:

- ``all-goals``: one motion query to all of a grasp's IK solutions (``MotionConfig(all_goals=True)``);
- ``budget-15k``: 15,000 validity checks a query and 3,750 for the simplification (default 60,000 and 15,000);
- ``k16``: 16 MPPI samples (default 32);
- ``lazy``: seeded plans, and PlanGrasp simulating only the candidates that can be chosen (``lazy_planning``);
- ``coarse``: MPPI predicting at 0.2 / 7 s, seven physics steps a control step (``rollout_timestep``; default: the
  world's 0.02 s);
- ``k24``: 24 MPPI samples;
- ``fine5``: MPPI predicting the first 5 control steps at the world's step and the rest at 0.04 s
  (``rollout_timestep``, ``rollout_fine_steps``);
- ``step03``: MPPI's control step 0.3 s with a 10-step horizon (``control_duration``, ``mppi_horizon``; default
  0.2 s and 15 steps: the same 3 s look-ahead and physics per update);
- ``relink``: the relink term at 100 (``relink_cost``; a change to the method, not a speed setting; Pulling and
  Untangle only).

The parts are set on the method (``PointReachingMethod``'s or ``ThreadingMethod``'s settings, which the loop's
configuration gets from it); on Threading, the motion budgets, which its methods do not have, on the loop's
configuration. The default run of
a seed makes the same trial as ``ropeplan bench`` (the same record but for timings), so its success can be checked
against docs/results. Printed: a line per seed and setting, the successes, the seeds that flipped either way and
the median real-time factors. Wall times are this machine's: run it with nothing else running to compare with the
README's figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from ropeplan.bench.spec import parse_seeds

SETTINGS: dict[str, dict[str, Any]] = {
    "all-goals": {"all_goals": True},
    "budget-15k": {"motion_checks": 15_000, "simplify_checks": 3_750},
    "k16": {"mppi_samples": 16},
    "lazy": {"lazy_planning": True},
    "coarse": {"rollout_timestep": 0.2 / 7},
    "k24": {"mppi_samples": 24},
    "fine5": {"rollout_timestep": 0.04, "rollout_fine_steps": 5},
    "relink": {"relink_cost": 100.0},
    "step03": {"control_duration": 0.3, "mppi_horizon": 10},
}
"""Each profile part's speed settings (those of ``PointReachingMethod`` and ``with_speed_settings``)."""


def profile_settings(profile: str) -> dict[str, Any]:
    """The speed settings of ``profile``'s parts ("default": none), each part checked."""
    settings: dict[str, Any] = {}
    for part in (p for p in profile.split("+") if p and p != "default"):
        if part not in SETTINGS:
            raise ValueError(f"profile: unknown part {part!r}; expected parts of {tuple(SETTINGS)} joined by '+'")
        settings.update(SETTINGS[part])
    return settings


def one_trial(task: str, method: str, seed: int, profile: str, iterations: int | None) -> dict:
    """One trial in this process (run by the fresh interpreter)."""
    from ropeplan.planning import seed_ompl
    from ropeplan.sim import scene_by_name
    from ropeplan.tasks.acceptance import make_task_trial

    seed_ompl(seed)
    world = make_task_trial(scene_by_name(task), seed).world
    t0 = time.perf_counter()
    if task == "threading":
        from ropeplan.tasks.policies.base import with_speed_settings
        from ropeplan.tasks.threading import THREADING_METHODS, ThreadingConfig, threading

        settings = profile_settings(profile)
        own = {f.name for f in dataclasses.fields(THREADING_METHODS[method])}
        loop = {k: v for k, v in settings.items() if k not in own}
        if "relink_cost" in loop:
            raise ValueError("profile: relink is a setting of the Pulling and Untangle methods")
        chosen = dataclasses.replace(THREADING_METHODS[method], **{k: v for k, v in settings.items() if k in own})
        cfg = with_speed_settings(ThreadingConfig(max_iterations=iterations), **loop)
        record = threading(world, method=chosen, seed=seed, config=cfg)
    else:
        from ropeplan.tasks.point_reaching import PointReachingConfig, methods_of, point_reaching

        chosen = dataclasses.replace(methods_of(task)[method], **profile_settings(profile))
        record = point_reaching(world, method=chosen, seed=seed, config=PointReachingConfig(max_iterations=iterations))
    wall = time.perf_counter() - t0
    return {
        "seed": seed,
        "profile": profile,
        "success": bool(record.success),
        "sim_s": record.sim_time_s,
        "wall_s": wall,
        "rtf": record.sim_time_s / wall,
        "planning_s": sum(record.planning_times_s),
        "mpc_s": sum(record.mpc_times_s),
        "grasps": len(record.grasps),
        "reason": record.reason,
    }


def run_fresh(task: str, method: str, seed: int, profile: str, iterations: int | None) -> dict:
    args = json.dumps([task, method, seed, profile, iterations])
    done = subprocess.run([sys.executable, __file__, "--one", args], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        return {"seed": seed, "profile": profile, "error": done.stderr.strip().splitlines()[-1:]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=["pulling", "untangle", "threading"], default="untangle")
    parser.add_argument("--method", default="signature")
    parser.add_argument("--seeds", default="0-3", help="N or N-M")
    parser.add_argument(
        "--profile", default="all-goals+budget-15k+k16", help=f"parts of {tuple(SETTINGS)} joined by '+'"
    )
    parser.add_argument("--iterations", type=int, default=None, help="iteration limit (default: the scene's)")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(one_trial(*json.loads(args.one))))
        return
    try:
        seeds = parse_seeds(args.seeds)
        profile_settings(args.profile)  # refuses an unknown part before any trial runs
    except ValueError as e:
        parser.error(str(e))
    if args.json is not None and not args.json.parent.is_dir():
        parser.error(f"--json: no directory {args.json.parent}")
    rows = []
    for seed in seeds:
        for profile in ("default", args.profile):
            r = run_fresh(args.task, args.method, seed, profile, args.iterations)
            rows.append(r)
            if "error" in r:
                print(f"seed {seed} {profile}: error {r['error']}", flush=True)
                continue
            print(
                f"seed {seed} {profile}: {'success' if r['success'] else 'failure'}, {r['sim_s']:.1f} s simulated, "
                f"{r['wall_s']:.1f} s wall (MPPI {r['mpc_s']:.1f}, planning {r['planning_s']:.1f}), "
                f"RTF {r['rtf']:.2f}, {r['grasps']} grasps",
                flush=True,
            )
    ok = [r for r in rows if "error" not in r]
    for profile in ("default", args.profile):
        mine = [r for r in ok if r["profile"] == profile]
        if mine:
            rtf = statistics.median(r["rtf"] for r in mine)
            wins = sum(r["success"] for r in mine)
            print(f"{profile}: {wins}/{len(mine)} successes, median RTF {rtf:.2f}")
    by = {(r["seed"], r["profile"]): r["success"] for r in ok}
    gained = [s for s in seeds if by.get((s, args.profile)) and by.get((s, "default")) is False]
    lost = [s for s in seeds if by.get((s, "default")) and by.get((s, args.profile)) is False]
    print(f"flipped to success: {gained or 'none'}; flipped to failure: {lost or 'none'}")
    if args.json is not None:
        meta = {"python": platform.python_version(), "task": args.task, "method": args.method}
        args.json.write_text(json.dumps({"meta": meta, "profile": args.profile, "trials": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
