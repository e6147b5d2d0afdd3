"""Ablation: a Threading method whose disc test waits until the tip is ``--min-depth`` past the fixture's plane.

    pip install ".[sim]"
    python benchmarks/threading_disc_depth.py --method wang --min-depth 0.03 --seeds 0-9 [--out DIR]

The authors' disc test (facts 6.4; :func:`ropeplan.control.costs.disc_penetrated`) fires on the first iteration
with the tip past the plane, so the tip is one MPPI step deep when a hand-over is planned: 0.0-4.3 cm in the
replayed baseline failures (docs/tasks.md, "Where the baselines lose fixture 3"). This runs the registered method
with the test replaced by one that also asks for ``--min-depth`` (m) along the disc's normal, each seed in a fresh
process as ``ropeplan run`` makes it, and prints per seed the outcome and each fixture's milestone with its
signature. Nothing of the library changes; the records (``--out``) are the trials' own, with the ablation named in
their ``config["ablation"]``. ``--min-depth 0`` runs the method as registered (the same trials as ``ropeplan bench``).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ropeplan.bench.spec import parse_seeds
from ropeplan.control import costs
from ropeplan.tasks import threading as threading_task
from ropeplan.tasks.experiment import TrialSpec, run_experiment
from ropeplan.topology import biot_savart_field


def deeper_disc_test(min_depth: float):
    """The authors' disc test, and the tip at least ``min_depth`` (m) past the plane."""

    def penetrated(tip, skeleton_loop, *, depth: float | None = None) -> bool:
        if not costs.disc_penetrated(tip, skeleton_loop, depth=depth):
            return False
        loop = np.asarray(skeleton_loop, dtype=np.float64)
        centre = loop.mean(axis=0)
        normal = biot_savart_field(loop, centre[None])[0]
        normal /= np.linalg.norm(normal)
        return float((np.asarray(tip, dtype=np.float64) - centre) @ normal) >= min_depth

    return penetrated


def run_one(method: str, seed: int, min_depth: float) -> dict:
    """One trial in this (fresh) process, as ``ropeplan run`` makes it, with the deeper disc test."""
    if min_depth > 0:
        threading_task.disc_penetrated = deeper_disc_test(min_depth)
    record = run_experiment(TrialSpec("threading", method, seed=seed)).to_dict()
    record["config"]["ablation"] = {"min_disc_depth": min_depth}
    return record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--method", default="wang", choices=sorted(threading_task.THREADING_METHODS))
    parser.add_argument("--min-depth", type=float, default=0.03, help="m past the fixture's plane (default 0.03)")
    parser.add_argument("--seeds", default="0-9", help="N or N-M (default 0-9)")
    parser.add_argument("--out", type=Path, default=None, help="a directory for the records (seed_<N>.json)")
    args = parser.parse_args()
    if not 0.0 <= args.min_depth < 0.5:
        parser.error(f"--min-depth: expected a depth in [0, 0.5) m, got {args.min_depth}")
    seeds = parse_seeds(args.seeds)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
    successes = 0
    spawn = multiprocessing.get_context("spawn")
    for seed in seeds:
        # a process per trial: OMPL's generator is global and seeded once a process, as a benchmark's trials are
        with ProcessPoolExecutor(max_workers=1, mp_context=spawn) as pool:
            record = pool.submit(run_one, args.method, seed, args.min_depth).result()
        successes += record["success"]
        milestones = ", ".join(
            f"{m['fixture']}@{m['iteration']} {tuple(m['signature'][0])}" for m in record["milestones"]
        )
        print(
            f"{args.method} min depth {args.min_depth:.3f} m seed {seed}: {record['reason']}; {milestones}", flush=True
        )
        if args.out is not None:
            (args.out / f"seed_{seed}.json").write_text(json.dumps(record, default=str) + "\n")
    print(f"{args.method} min depth {args.min_depth:.3f} m: {successes}/{len(seeds)}")


if __name__ == "__main__":
    main()
