"""Computed skeletons against the hand-made ones, on trial states: do they split the states into the same classes?

    PYTHONPATH=src python benchmarks/skeleton_validation.py --scenes untangle threading pulling --seeds 0-24 \
        [--states-dir benchmarks/results/skeleton_states] [--json benchmarks/results/skeleton_validation.json]

For each scene and seed it generates the trial (``make_trial``), runs ``ropeplan run``'s trial (method
``signature``) up to its first PlanGrasp call and stops there, keeping:

- the start state;
- every state after an MPPI iteration before that call (only stored, for ``tracked_points.py``);
- the simulated end state of every feasible candidate of that first PlanGrasp call.

For the start state and the candidate end states of each trial it computes the G_L-signature under the scene's
hand-made skeleton and under the skeleton computed from the trial's obstacle geoms
(:func:`ropeplan.sim.obstacle_loops.world_skeleton`), and checks that the two split the states into the same
classes (:func:`ropeplan.topology.class_disagreement`). It prints per trial the number of states, of classes under
each skeleton, whether they agree, and the seconds spent generating, running up to PlanGrasp and in PlanGrasp.

``--states-dir`` writes each trial's states (rope points, grasps, arm paths, base, attachments and both skeletons)
to ``<scene>_seed<N>.npz``, the input of ``benchmarks/tracked_points.py``. The trials run with the library, not
the CLI; the first PlanGrasp call is caught by wrapping ``plan_grasp`` where the task calls it
(Alg. 1: the policies' base).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import ropeplan.tasks.policies.base as point_reaching_module  # Alg. 1's policies call plan_grasp from here
import ropeplan.tasks.threading as threading_module
from ropeplan.sim.obstacle_loops import world_skeleton
from ropeplan.sim.world import World
from ropeplan.tasks.experiment import TrialSpec, run_experiment, timed_prepare
from ropeplan.topology import class_disagreement


class _FirstPlan(Exception):
    """Raised from inside the task after its first PlanGrasp call, to stop the trial there."""


def state_of(world: World) -> dict[str, Any]:
    """The inputs of ``grasp_loop_signature`` for the world's current state (without the skeleton)."""
    return {
        "rope": world.rope_points(),
        "grasps": {g: loc for g, loc in world.grasp_locs().items() if loc is not None},
        "arm_paths": world.arm_paths(),
        "base": world.base_position(),
        "attachments": world.attachments(),
    }


def capture(task: str, seed: int) -> dict[str, Any]:
    """Run ``task``'s trial ``seed`` up to its first PlanGrasp call; its states and timings."""
    spec = TrialSpec(task, "signature", seed)
    t0 = time.perf_counter()
    trial = timed_prepare(spec)
    world = trial.world
    t_generated = time.perf_counter()
    computed = world_skeleton(world)
    t_skeleton = time.perf_counter() - t_generated
    start = state_of(world)
    iterations: list[dict[str, Any]] = []
    ends: list[dict[str, Any]] = []
    timing: dict[str, float] = {}
    module = threading_module if task == "threading" else point_reaching_module
    real_plan = module.plan_grasp

    def first_plan(w: World, **kwargs: Any) -> Any:
        t_plan = time.perf_counter()
        plan = real_plan(w, **kwargs)
        timing["plan_grasp_s"] = time.perf_counter() - t_plan
        here = w.snapshot()
        for r in plan.results:
            if r.end is not None:
                w.restore(r.end)
                ends.append(state_of(w))
        w.restore(here)
        raise _FirstPlan

    def on_iteration(_: Any) -> None:
        iterations.append(state_of(world))

    module.plan_grasp = first_plan  # type: ignore[assignment]
    try:
        run_experiment(spec, trial=trial, on_iteration=on_iteration)
        reached = "no PlanGrasp call (the trial ended first)"
    except _FirstPlan:
        reached = "first PlanGrasp call"
    finally:
        module.plan_grasp = real_plan  # type: ignore[assignment]
    t_end = time.perf_counter()
    plan_s = timing.get("plan_grasp_s", 0.0)
    return {
        "task": task,
        "seed": seed,
        "reached": reached,
        "hand": world.skeleton,
        "computed": computed,
        "start": start,
        "iterations": iterations,
        "ends": ends,
        "generation_s": t_generated - t0,
        "skeleton_s": t_skeleton,
        "to_plan_s": t_end - t_generated - plan_s,
        "plan_grasp_s": plan_s,
    }


def signature_of(state: dict[str, Any], skeleton: Any) -> Any:
    from ropeplan.topology import grasp_loop_signature

    return grasp_loop_signature(skeletons=skeleton, **state)


def compare(captured: dict[str, Any]) -> dict[str, Any]:
    """The start and candidate end states' signatures under both skeletons, and whether the classes agree."""
    states = [captured["start"], *captured["ends"]]
    hand = [signature_of(s, captured["hand"]) for s in states]
    computed = [signature_of(s, captured["computed"].skeleton) for s in states]
    bad = class_disagreement(hand, computed)
    out = {
        "states": len(states),
        "classes_hand": len(set(hand)),
        "classes_computed": len(set(computed)),
        "agree": bad is None,
    }
    if bad is not None:
        i, j = bad
        out["disagreement"] = {
            "states": [i, j],
            "hand": [str(hand[i]), str(hand[j])],
            "computed": [str(computed[i]), str(computed[j])],
        }
    return out


def save_states(captured: dict[str, Any], path: Path) -> None:
    """The trial's states as arrays: ``kind`` (0 start, 1 iteration, 2 candidate end), rope (S, R, 3), grasps,
    arm paths (per gripper, S x K x 3; NaN-free), base, attachments, and both skeletons as JSON."""
    states = [captured["start"], *captured["iterations"], *captured["ends"]]
    kinds = [0] + [1] * len(captured["iterations"]) + [2] * len(captured["ends"])
    grippers = sorted(states[0]["arm_paths"])
    arrays: dict[str, Any] = {
        "kind": np.array(kinds),
        "rope": np.stack([s["rope"] for s in states]),
        "base": np.stack([s["base"] for s in states]),
        "grippers": np.array(grippers),
        "hand_skeleton": np.array(captured["hand"].to_json()),
        "computed_skeleton": np.array(captured["computed"].skeleton.to_json()),
    }
    for g in grippers:
        arrays[f"arm_{g}"] = np.stack([s["arm_paths"][g] for s in states])
        arrays[f"grasp_{g}"] = np.array([s["grasps"].get(g, np.nan) for s in states])
    width = max((len(s["attachments"]) for s in states), default=0)
    arrays["attachments"] = np.array(
        [list(s["attachments"]) + [np.nan] * (width - len(s["attachments"])) for s in states]
    ).reshape(len(states), width)
    np.savez_compressed(path, **arrays)


def recheck(path: Path) -> dict[str, Any]:
    """The comparison of :func:`compare` for a trial's stored states (``--states-dir``), with the skeleton computed by
    the code as it stands: the trial is generated again for its world (its states do not depend on the computed
    skeleton, since the trial runs with the hand-made one), the stored start and candidate end states are
    classified under both skeletons, and the stored computed skeleton is replaced."""
    from ropeplan.topology import Skeleton

    task, seed = path.stem.split("_seed")[0], int(path.stem.split("_seed")[1])
    data = dict(np.load(path))
    world = timed_prepare(TrialSpec(task, "signature", int(seed))).world
    computed = world_skeleton(world)
    grippers = [str(g) for g in data["grippers"]]
    states = [
        {
            "rope": data["rope"][k],
            "grasps": {g: float(data[f"grasp_{g}"][k]) for g in grippers if np.isfinite(data[f"grasp_{g}"][k])},
            "arm_paths": {g: data[f"arm_{g}"][k] for g in grippers},
            "base": data["base"][k],
            "attachments": [float(a) for a in data["attachments"][k] if np.isfinite(a)],
        }
        for k in range(len(data["kind"]))
        if data["kind"][k] != 1
    ]
    captured = {"start": states[0], "ends": states[1:], "hand": Skeleton.from_json(str(data["hand_skeleton"]))}
    row = compare({**captured, "computed": computed})
    data["computed_skeleton"] = np.array(computed.skeleton.to_json())
    np.savez_compressed(path, **data)
    return {"task": task, "seed": seed, "loops_computed": len(computed.loops), **row}


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", nargs="+", default=["pulling", "untangle", "threading"])
    parser.add_argument("--seeds", default="0-24", help="N, N-M or a comma-separated list of them")
    parser.add_argument("--states-dir", type=Path, default=None)
    parser.add_argument("--json", type=Path, default=None, help="write the results here (updated after each trial)")
    parser.add_argument(
        "--recheck",
        action="store_true",
        help="classify the states stored in --states-dir again with the computed skeleton as it stands (no trial "
        "is run; the rows of --json are updated)",
    )
    args = parser.parse_args(argv)
    if args.recheck:
        if args.states_dir is None or args.json is None:
            parser.error("--recheck needs --states-dir and --json")
        return _recheck_all(args)
    if args.states_dir is not None:
        args.states_dir.mkdir(parents=True, exist_ok=True)
    results: list[dict[str, Any]] = []
    if args.json is not None and args.json.exists():
        results = json.loads(args.json.read_text()).get("trials", [])
    done = {(r["task"], r["seed"]) for r in results}
    for task in args.scenes:
        for seed in _seeds(args.seeds):
            if (task, seed) in done:
                continue
            captured = capture(task, seed)
            row = {
                "task": task,
                "seed": seed,
                "reached": captured["reached"],
                "loops_hand": len(captured["hand"]),
                "loops_computed": len(captured["computed"].loops),
                "iteration_states": len(captured["iterations"]),
                **compare(captured),
                **{k: round(captured[k], 2) for k in ("generation_s", "skeleton_s", "to_plan_s", "plan_grasp_s")},
            }
            results.append(row)
            if args.states_dir is not None:
                save_states(captured, args.states_dir / f"{task}_seed{seed}.npz")
            print(
                f"{task:9s} seed {seed:2d}: {row['states']:3d} states, classes {row['classes_hand']:2d} hand / "
                f"{row['classes_computed']:2d} computed, {'agree' if row['agree'] else 'DISAGREE'}; "
                f"{row['iteration_states']} MPPI states; generation {row['generation_s']:.0f} s, to PlanGrasp "
                f"{row['to_plan_s']:.0f} s, PlanGrasp {row['plan_grasp_s']:.0f} s"
                + ("" if row["agree"] else f"  {row['disagreement']}"),
                flush=True,
            )
            if args.json is not None:
                args.json.write_text(json.dumps({"trials": results}, indent=1))
    agree = sum(r["agree"] for r in results)
    states = sum(r["states"] for r in results)
    print(f"\n{agree}/{len(results)} trials agree ({states} states compared)")
    return 0 if agree == len(results) else 1


def _recheck_all(args: argparse.Namespace) -> int:
    rows = json.loads(args.json.read_text()).get("trials", []) if args.json.exists() else []
    index = {(r["task"], r["seed"]): r for r in rows}
    wanted = set(_seeds(args.seeds))
    for path in sorted(args.states_dir.glob("*_seed*.npz")):
        task, seed = path.stem.split("_seed")[0], int(path.stem.split("_seed")[1])
        if task not in args.scenes or seed not in wanted or (task, seed) not in index:
            continue
        row = index[(task, seed)]
        for key in ("disagreement",):
            row.pop(key, None)
        row.update(recheck(path), rechecked=True)
        state = "agree" if row["agree"] else f"DISAGREE  {row['disagreement']}"
        print(f"{task:9s} seed {seed:2d}: {row['states']:3d} states, rechecked: {state}", flush=True)
        args.json.write_text(json.dumps({"trials": rows}, indent=1))
    agree = sum(r["agree"] for r in rows)
    print(f"{agree}/{len(rows)} trials agree ({sum(r['states'] for r in rows)} states compared)")
    return 0 if agree == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
