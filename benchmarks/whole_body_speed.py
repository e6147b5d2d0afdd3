"""Wall time of a grasp candidate with whole-body planning against the paper's one-arm planning.

    pip install ".[sim]"
    python benchmarks/whole_body_speed.py [--tasks threading untangle] [--seed 0 3 10] [--json out.json]

For each task and seed (``--seed``, one or more; default 10, where the paper's planner cannot make a single Threading
hand-over; on seeds 0 and 3 the free arm alone reaches most hand-overs), the trial
runs as ``ropeplan run TASK --method signature-paper`` does until its first PlanGrasp call. That call's candidates
are then simulated one after another from its start state twice, each time in a fresh process seeded alike (OMPL's
generator is global and seeded once a process): with the paper's planner (one arm at a time,
``ExecutionConfig(whole_body=False)``) and with ropeplan's (``whole_body=True``: the arm alone first, then the torso
and both arms with the holding tool kept in place when the arm alone finds no IK solution or no plan; on Untangle
only for a grasp nearer the keypoint, as ``signature`` runs it). Printed: per
planner, the median wall time of a candidate, the feasible candidates, the wall time per feasible candidate, and the
ratio of the medians. Each candidate gets the same generator seed under both planners. Where the arm alone fails,
its candidates fail fast (an IK that gives up), so the whole-body planner's extra time buys feasible grasps: the
time per feasible candidate says what a usable grasp change costs.
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing
import platform
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ropeplan import __version__
from ropeplan.planning import seed_ompl
from ropeplan.planning.execution import ExecutionConfig
from ropeplan.planning.plan_grasp import PlanGraspConfig, sample_candidates, simulate_candidate
from ropeplan.sim import scene_by_name
from ropeplan.tasks import threading as threading_task
from ropeplan.tasks.acceptance import make_task_trial
from ropeplan.tasks.policies import base as point_reaching_policies
from ropeplan.tasks.registry import run_task


class _FirstCall(Exception):
    pass


def first_plan_grasp_state(task: str, seed: int):
    """The world, its state and the candidates of the trial's first PlanGrasp call (the paper's method)."""
    world = make_task_trial(scene_by_name(task), seed).world
    module = threading_task if task == "threading" else point_reaching_policies
    original = module.plan_grasp
    found = {}

    def capture(w, **kwargs):
        found["start"] = w.snapshot()
        candidates = kwargs.get("candidates")
        if candidates is None:
            rng = np.random.default_rng(seed)
            cfg = kwargs.get("config") or PlanGraspConfig()
            candidates = sample_candidates(
                w.grasp_locs(), kwargs["keypoint_loc"], per_strategy=cfg.per_strategy, rng=rng
            )
        found["candidates"] = list(candidates)
        raise _FirstCall

    module.plan_grasp = capture
    try:
        run_task(world, task, "signature-paper", seed=seed)
    except _FirstCall:
        pass
    finally:
        module.plan_grasp = original
    if "start" not in found:
        raise RuntimeError(f"{task} seed {seed}: the trial ended without a PlanGrasp call")
    return world, found["start"], found["candidates"]


def measure_planner(task: str, seed: int, whole_body: bool) -> dict:
    """One planner on the first PlanGrasp call of ``task`` seed ``seed``, in a process of its own: OMPL's generator
    is global and can be seeded only once a process, so each planner starts from the same OMPL seed."""
    seed_ompl(seed)
    world, start, candidates = first_plan_grasp_state(task, seed)
    seeds = np.random.default_rng(seed).integers(0, 2**62, size=len(candidates))
    # as the methods run it: on Pulling and Untangle a whole-body motion only for a grasp nearer the keypoint
    closer_to = None if task == "threading" else world.scene.keypoint_loc
    cfg = ExecutionConfig(whole_body=whole_body, whole_body_closer_to=closer_to)
    times, feasible, reasons = [], 0, {}
    for cand, s in zip(candidates, seeds, strict=True):
        t0 = time.perf_counter()
        r = simulate_candidate(world, start, cand, rng=np.random.default_rng(int(s)), config=cfg)
        times.append(time.perf_counter() - t0)
        feasible += r.feasible
        key = r.reason.split(" (")[0].split(":")[0]
        reasons[key] = reasons.get(key, 0) + 1
    return {
        "candidates": len(candidates),
        "median_s": statistics.median(times),
        "mean_s": statistics.fmean(times),
        "total_s": sum(times),
        "feasible": feasible,
        "per_feasible_s": sum(times) / feasible if feasible else None,
        "outcomes": reasons,
    }


def measure(task: str, seed: int) -> dict:
    out = {"task": task, "seed": seed, "planners": {}}
    for name, whole_body in (("one-arm", False), ("whole-body", True)):
        spawn = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=1, mp_context=spawn) as pool:
            out["planners"][name] = pool.submit(measure_planner, task, seed, whole_body).result()
    p = out["planners"]
    out["candidates"] = p["one-arm"].pop("candidates")
    p["whole-body"].pop("candidates")
    out["ratio_of_medians"] = p["whole-body"]["median_s"] / p["one-arm"]["median_s"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=["threading", "untangle"])
    parser.add_argument("--seed", type=int, nargs="+", default=[10])
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    results = []
    for task, seed in itertools.product(args.tasks, args.seed):
        r = measure(task, seed)
        results.append(r)
        print(f"{task} seed {seed}: {r['candidates']} candidates of the first PlanGrasp call")
        for name, p in r["planners"].items():
            per = "-" if p["per_feasible_s"] is None else f"{p['per_feasible_s']:.2f} s"
            print(
                f"  {name:10s} median {p['median_s']:.2f} s, mean {p['mean_s']:.2f} s, "
                f"feasible {p['feasible']}/{r['candidates']}, per feasible candidate {per}"
            )
            print(f"  {'':10s} outcomes {p['outcomes']}")
        print(f"  whole-body / one-arm, medians: {r['ratio_of_medians']:.2f}")
    if args.json is not None:
        meta = {"ropeplan": __version__, "python": platform.python_version(), "machine": platform.machine()}
        args.json.write_text(json.dumps({"meta": meta, "results": results}, indent=1) + "\n")


if __name__ == "__main__":
    main()
