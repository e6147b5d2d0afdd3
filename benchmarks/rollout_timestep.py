"""What MPPI's coarser prediction step costs and keeps (``MPPIConfig.rollout_timestep``).

    pip install ".[sim]"
    python benchmarks/rollout_timestep.py [--steps 40] [--timesteps 0.02 0.0286 0.04 0.05] [--json out.json]

For each scene's trial 0 (Untangle: the trap trial) and each rollout step (the world always steps at 0.02 s):

1. prediction error: from the state after 30 MPPI steps (predicting at the world's step), one set of K = 32
   samples is rolled out at the world's step and at the coarser one; printed are the mean distance between the
   two predictions of the rope's points and of the tools after the first control step and after the whole 3 s
   horizon, against the spread of the samples' rope end points (what MPPI tells apart);
2. the wall time of one ``MPPI.command`` (median of 5) and a closed loop of ``--steps`` MPPI steps from the trial's
   start: the keypoint's final distance to the goal and the loop's real-time factor.

Whole trials are what decides a default (docs/performance.md, "Whole trials"); this shows why a step between 0.02
and 0.04 s is where to look. Wall times are this machine's.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from ropeplan import __version__
from ropeplan.control import MPPI, MPPIConfig, MujocoRollout, point_reaching_cost
from ropeplan.sim import scene_by_name
from ropeplan.tasks.acceptance import make_task_trial
from ropeplan.tasks.reach import ReachConfig, reach


def prediction_error(trial, backend: MujocoRollout, timestep: float) -> dict[str, float]:
    w = trial.world
    w.restore(trial.initial)
    warm = ReachConfig(max_steps=30, stop_when_trapped=False, mppi=MPPIConfig(seed=0, rollout_timestep=None))
    reach(w, config=warm, backend=backend)
    controls, durations = MPPI.for_world(w, MPPIConfig(seed=1)).sample()
    fine = backend.rollout(w, controls, durations, None)
    coarse = backend.rollout(w, controls, durations, timestep)
    rope = np.linalg.norm(coarse.rope - fine.rope, axis=-1)
    tools = np.linalg.norm(coarse.tools - fine.tools, axis=-1)
    ends = fine.rope[:, -1]
    w.restore(trial.initial)
    return {
        "rope_error_first_mm": 1e3 * float(rope[:, 1].mean()),
        "rope_error_horizon_mm": 1e3 * float(rope[:, -1].mean()),
        "tool_error_horizon_mm": 1e3 * float(tools[:, -1].mean()),
        "sample_spread_mm": 1e3 * float(np.linalg.norm(ends - ends.mean(axis=0), axis=-1).mean()),
        "unstable": int(coarse.unstable.sum()),
    }


def command_and_loop(trial, backend: MujocoRollout, timestep: float | None, steps: int) -> dict[str, float]:
    w = trial.world
    w.restore(trial.initial)
    cfg = MPPIConfig(seed=0, rollout_timestep=timestep)
    cost = point_reaching_cost(
        goal_point=trial.scene.goal_point, keypoint_loc=trial.scene.keypoint_loc, grippers=w.robot.grippers
    )
    mppi = MPPI.for_world(w, cfg)
    mppi.command(w, cost, backend)
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        mppi.command(w, cost, backend)
        times.append(time.perf_counter() - t0)
    w.restore(trial.initial)
    res = reach(w, config=ReachConfig(max_steps=steps, stop_when_trapped=False, mppi=cfg), backend=backend)
    w.restore(trial.initial)
    ms = 1e3 * statistics.median(times)
    return {"command_ms": ms, "final_distance": res.distance, "loop_rtf": res.real_time_factor}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", nargs="+", default=["untangle", "threading"])
    parser.add_argument("--timesteps", type=float, nargs="+", default=[0.02, 0.2 / 7, 0.04, 0.05])
    parser.add_argument("--steps", type=int, default=40, help="closed-loop MPPI steps")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    out: dict[str, object] = {"version": __version__, "machine": platform.machine(), "steps": args.steps, "scenes": {}}
    print(f"ropeplan {__version__}; the world steps at 0.02 s; K = 32, H = 15; closed loop {args.steps} steps")
    print(
        f"{'scene':<10}{'step (s)':>9}{'rope err 1st':>13}{'rope err 3 s':>13}{'tool err 3 s':>13}{'spread':>8}"
        f"{'command ms':>11}{'final dist':>11}{'loop RTF':>9}"
    )
    with MujocoRollout() as backend:
        for name in args.scenes:
            trial = make_task_trial(scene_by_name(name), 0)
            rows = {}
            for dt in args.timesteps:
                err = prediction_error(trial, backend, dt)
                loop = command_and_loop(trial, backend, dt, args.steps)
                rows[f"{dt:.4f}"] = {**err, **loop}
                print(
                    f"{name:<10}{dt:>9.4f}{err['rope_error_first_mm']:>11.1f}mm{err['rope_error_horizon_mm']:>11.1f}mm"
                    f"{err['tool_error_horizon_mm']:>11.1f}mm{err['sample_spread_mm']:>6.0f}mm"
                    f"{loop['command_ms']:>11.0f}{loop['final_distance']:>11.3f}{loop['loop_rtf']:>9.2f}"
                )
            out["scenes"][name] = rows  # type: ignore[index]
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
