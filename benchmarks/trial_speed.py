"""Whole trials under the task's protocol and under a variant of its substrate, paired on the same seeds: success,
simulated time, wall time and the real-time factor (simulated / wall time, planning included), to see which
substrate settings keep every success at what speed.

    pip install ".[sim]"
    python benchmarks/trial_speed.py --task untangle --seeds 0-3 --profile budget-15k+k16
    python benchmarks/trial_speed.py --task threading --method signature --seeds 0-9 --profile budget-15k

Each trial runs in a fresh interpreter (OMPL's generator is global and seeded once a process, as the CLI seeds it),
first under the task's protocol as ``ropeplan bench`` runs it ("default"), then under the profile's variant of it,
seed after seed, so both see the same machine load. A profile is one or more of these joined by ``+``, each a
change to the protocol's loop configuration (:mod:`ropeplan.tasks.protocol`):

- ``all-goals`` / ``one-goal``: one motion query to all of a grasp's IK solutions, or one query a solution;
- ``budget-15k``: 15,000 validity checks a query and 3,750 for the simplification (default 60,000 and 15,000);
- ``k16``, ``k24``: 16 or 24 MPPI samples (the protocol's 32);
- ``eager``: PlanGrasp simulates every candidate (the protocol's lazy evaluation simulates only those that can
  be chosen);
- ``coarse``: MPPI predicting at 0.3 / 7 s, seven physics steps a control step (``rollout_timestep``; default: the
  world's 0.02 s);
- ``fine5``: MPPI predicting the first 5 control steps at the world's step and the rest at 0.04 s
  (``rollout_timestep``, ``rollout_fine_steps``);
- ``step02``: MPPI's control step 0.2 s with a 15-step horizon (the paper's; the protocol's 0.3 s over 10 look as
  far ahead with the same physics per update).

The default run of a seed makes the same trial as ``ropeplan bench`` (the same record but for timings), so its
success can be checked against docs/results. Printed: a line per seed and setting, the successes, the seeds that
flipped either way and the median real-time factors. Wall times are this machine's: run it with nothing else
running, or compare the pairs only.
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
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ropeplan.bench.spec import parse_seeds

Loop = Any  # the protocol's loop configuration (PointReachingConfig or ThreadingConfig)


def _motion(loop: Loop, **changes: Any) -> Loop:
    pg = loop.plan_grasp
    motion = dataclasses.replace(pg.execution.motion, **changes)
    return dataclasses.replace(
        loop, plan_grasp=dataclasses.replace(pg, execution=dataclasses.replace(pg.execution, motion=motion))
    )


def _mppi(loop: Loop, **changes: Any) -> Loop:
    return dataclasses.replace(loop, mppi=dataclasses.replace(loop.mppi, **changes))


PARTS: dict[str, Callable[[Loop], Loop]] = {
    "all-goals": lambda loop: _motion(loop, all_goals=True),
    "one-goal": lambda loop: _motion(loop, all_goals=False),
    "budget-15k": lambda loop: _motion(loop, max_checks=15_000, simplify_checks=3_750),
    "k16": lambda loop: _mppi(loop, samples=16),
    "k24": lambda loop: _mppi(loop, samples=24),
    "eager": lambda loop: dataclasses.replace(loop, plan_grasp=dataclasses.replace(loop.plan_grasp, lazy=False)),
    "coarse": lambda loop: _mppi(loop, rollout_timestep=0.3 / 7),
    "fine5": lambda loop: _mppi(loop, rollout_timestep=0.04, rollout_fine_steps=5),
    "step02": lambda loop: _mppi(loop, duration=0.2, horizon=15),
}
"""Each profile part's change to the protocol's loop configuration."""


def profile_parts(profile: str) -> list[str]:
    """The parts of ``profile`` ("default": none), each checked."""
    parts = [p for p in profile.split("+") if p and p != "default"]
    for part in parts:
        if part not in PARTS:
            raise ValueError(f"profile: unknown part {part!r}; expected parts of {tuple(PARTS)} joined by '+'")
    return parts


def one_trial(task: str, method: str, seed: int, profile: str, iterations: int | None) -> dict:
    """One trial in this process (run by the fresh interpreter)."""
    from ropeplan.planning import seed_ompl
    from ropeplan.provenance import cpu_seconds
    from ropeplan.tasks.acceptance import make_task_trial
    from ropeplan.tasks.protocol import protocol_for, task_scene
    from ropeplan.tasks.registry import run_task

    seed_ompl(seed)
    protocol = protocol_for(task)
    loop = protocol.loop
    for part in profile_parts(profile):
        loop = PARTS[part](loop)
    world = make_task_trial(task_scene(task), seed).world
    t0, cpu0 = time.perf_counter(), cpu_seconds()
    record = run_task(
        world, task, method, seed=seed, max_iterations=iterations, protocol=dataclasses.replace(protocol, loop=loop)
    )
    wall = time.perf_counter() - t0
    return {
        "seed": seed,
        "profile": profile,
        "success": bool(record.success),
        "sim_s": record.sim_time_s,
        "wall_s": wall,
        "rtf": record.sim_time_s / wall,
        "cpu_s": cpu_seconds() - cpu0,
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
    parser.add_argument("--profile", default="budget-15k+k16", help=f"parts of {tuple(PARTS)} joined by '+'")
    parser.add_argument("--iterations", type=int, default=None, help="iteration limit (default: the scene's)")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(one_trial(*json.loads(args.one))))
        return
    try:
        seeds = parse_seeds(args.seeds)
        profile_parts(args.profile)  # refuses an unknown part before any trial runs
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
