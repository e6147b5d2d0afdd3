"""What a PlanGrasp call costs with each way of planning to a grasp's IK solutions, and what it finds.

    pip install ".[sim]"
    python benchmarks/motion_goals.py [--tasks untangle threading] [--seeds 0 1 2] [--json out.json]

For each task and seed, the trial runs as ``ropeplan run TASK --method signature-paper`` does until its first
PlanGrasp call (``benchmarks/whole_body_speed.py``); that call's candidates are then simulated one after another
from its start state under each motion setting, each in a fresh process that builds the world from the scene and
restores the state (as PlanGrasp's workers do), with OMPL seeded alike, and each candidate with the same generator
seed under every setting. The settings (``ExecutionConfig(whole_body=True)`` as ``signature`` runs it, with):

- ``each``: the default, one RRTConnect query per IK solution, nearest first, 60,000 validity checks each
  (``MotionConfig()``); a grasp that no solution reaches spends the budget once per solution;
- ``each-15k``: the same with 15,000 checks a query and 3,750 for the simplification;
- ``all``: one query to all the solutions (``MotionConfig(all_goals=True)``), 60,000 checks in all;
- ``all-15k``: the same with 15,000 checks and 3,750 for the simplification;
- ``all-15k-2ik``: the same with two IK solutions a grasp for one arm (``IKConfig(n_solutions=2)``; the default
  looks for 4, and the whole-body IK for 2).

Printed per setting: the call's wall time, its split by phase (:mod:`ropeplan.timing`), the feasible candidates,
and against ``each`` how many candidates became feasible or infeasible (RRTConnect is randomised, so some flip
either way under any change of its random stream).
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ropeplan import __version__
from ropeplan.planning import seed_ompl
from ropeplan.planning.execution import ExecutionConfig
from ropeplan.planning.ik import IKConfig
from ropeplan.planning.motion import MotionConfig
from ropeplan.planning.plan_grasp import simulate_candidate
from ropeplan.sim.world import World
from ropeplan.timing import CLOCK
from whole_body_speed import first_plan_grasp_state  # benchmarks/, beside this file

SETTINGS = {
    "each": (MotionConfig(), IKConfig()),
    "each-15k": (MotionConfig(max_checks=15_000, simplify_checks=3_750), IKConfig()),
    "all": (MotionConfig(all_goals=True), IKConfig()),
    "all-15k": (MotionConfig(all_goals=True, max_checks=15_000, simplify_checks=3_750), IKConfig()),
    "all-15k-2ik": (MotionConfig(all_goals=True, max_checks=15_000, simplify_checks=3_750), IKConfig(n_solutions=2)),
}


def first_call(task: str, seed: int) -> dict:
    """What the first PlanGrasp call of ``task`` seed ``seed`` starts from, to send to fresh processes."""
    world, start, candidates = first_plan_grasp_state(task, seed)
    return {"scene": world.scene, "robot": world.robot_model, "sim": world.sim, "start": start, "cands": candidates}


def simulate_all(task: str, seed: int, call: dict, setting: str) -> dict:
    """The call's candidates under ``setting``, in this (fresh) process."""
    seed_ompl(seed)
    world = World(call["scene"], robot=call["robot"], sim=call["sim"])
    closer_to = None if task == "threading" else world.scene.keypoint_loc
    motion, ik = SETTINGS[setting]
    cfg = ExecutionConfig(whole_body=True, whole_body_closer_to=closer_to, motion=motion, ik=ik)
    seeds = np.random.default_rng(seed).integers(0, 2**62, size=len(call["cands"]))
    CLOCK.reset()
    t0 = time.perf_counter()
    feasible = []
    for cand, s in zip(call["cands"], seeds, strict=True):
        r = simulate_candidate(world, call["start"], cand, rng=np.random.default_rng(int(s)), config=cfg)
        feasible.append(bool(r.feasible))
    return {
        "wall_s": time.perf_counter() - t0,
        "phases_s": {k: round(v, 2) for k, v in CLOCK.totals().items()},
        "feasible": feasible,
    }


def in_fresh_process(fn, *args):
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=["untangle", "threading"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    if args.json is not None and not args.json.parent.is_dir():
        parser.error(f"--json: no directory {args.json.parent}")
    results = []
    for task, seed in itertools.product(args.tasks, args.seeds):
        call = in_fresh_process(first_call, task, seed)
        runs = {name: in_fresh_process(simulate_all, task, seed, call, name) for name in args.settings}
        results.append({"task": task, "seed": seed, "candidates": len(call["cands"]), "settings": runs})
        print(f"{task} seed {seed}: {len(call['cands'])} candidates of the first PlanGrasp call")
        base = runs[args.settings[0]]["feasible"]
        for name, r in runs.items():
            gained = sum(b and not a for a, b in zip(base, r["feasible"], strict=True))
            lost = sum(a and not b for a, b in zip(base, r["feasible"], strict=True))
            phases = ", ".join(f"{k} {v:.1f}" for k, v in r["phases_s"].items())
            print(
                f"  {name:8s} {r['wall_s']:6.1f} s ({phases}), feasible {sum(r['feasible'])}"
                f" (vs {args.settings[0]}: +{gained} -{lost})"
            )
    total = {n: sum(r["settings"][n]["wall_s"] for r in results) for n in args.settings}
    feas = {n: sum(sum(r["settings"][n]["feasible"]) for r in results) for n in args.settings}
    print("all calls: " + "; ".join(f"{n} {total[n]:.1f} s, feasible {feas[n]}" for n in args.settings))
    if args.json is not None:
        meta = {"ropeplan": __version__, "python": platform.python_version(), "machine": platform.machine()}
        args.json.write_text(json.dumps({"meta": meta, "results": results}, indent=1) + "\n")


if __name__ == "__main__":
    main()
