"""Physics speed of each scene: one thread, `mujoco.rollout` on all cores, and snapshot/restore.

    pip install ".[sim]"
    python benchmarks/sim_speed.py [--quick] [--json benchmarks/results/sim_speed.json]

For each scene's trial (seed 0, in its initial grasping state) it measures:

1. single-thread ``mj_step`` throughput while the robot follows random joint-velocity commands (uniform in 20 % of
   each actuator's range, a new command per 0.2 s control step, with the paper's wind-up clamp): steps per second
   and the real-time factor (simulated seconds per wall second);
2. ``mujoco.rollout`` of 32 samples x 15 control steps (an MPPI iteration's worth of physics) on a persistent pool
   with one thread per core, grasps carried through ``mjSTATE_EQ_ACTIVE``: steps per second and real-time factor;
3. ``World.snapshot`` / ``World.restore`` (with and without the forward pass) in microseconds.

Times are medians over repeats on whatever machine runs this; docs/performance.md lists the last figures.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from ropeplan import __version__
from ropeplan.sim import scene_by_name
from ropeplan.tasks.acceptance import make_task_trial


def random_commands(world, rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = world.model.actuator_ctrlrange[world.actuator_ids].T
    return rng.uniform(0.2 * lo, 0.2 * hi, size=(n, len(lo)))


def single_thread(world, rng, sim_seconds: float) -> float:
    """Steps per second of the world's own control loop (mj_step one at a time)."""
    n_ctrl = max(1, round(sim_seconds / world.sim.control_duration))
    commands = random_commands(world, rng, n_ctrl)
    t0 = time.perf_counter()
    for c in commands:
        if not world.control_step(c):
            raise RuntimeError(f"{world.scene.name} went unstable: {world.instability}")
    return n_ctrl * world.sim.steps_per_control / (time.perf_counter() - t0)


def rollouts(world, rng, *, samples: int, horizon: int, repeat: int, nthread: int) -> float:
    """Steps per second of `mujoco.rollout` over ``samples`` x ``horizon`` control steps."""
    m, d = world.model, world.data
    spc = world.sim.steps_per_control
    nstep = horizon * spc
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(m, full))
    mujoco.mj_getState(m, d, x0, full)
    spec = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_EQ_ACTIVE
    width = mujoco.mj_stateSize(m, spec)
    control = np.empty((samples, nstep, width))
    control[..., m.nu :] = d.eq_active  # keep the current grasps in every sample
    for k in range(samples):
        per_ctrl = np.zeros((horizon, m.nu))
        per_ctrl[:, world.actuator_ids] = random_commands(world, rng, horizon)
        control[k, :, : m.nu] = np.repeat(per_ctrl, spc, axis=0)
    datas = [mujoco.MjData(m) for _ in range(nthread)]
    state = np.empty((samples, nstep, mujoco.mj_stateSize(m, full)))
    times = []
    with rollout.Rollout(nthread=nthread) as pool:
        pool.rollout(m, datas, np.tile(x0, (samples, 1)), control, control_spec=spec, state=state)  # warm up
        for _ in range(repeat):
            t0 = time.perf_counter()
            pool.rollout(m, datas, np.tile(x0, (samples, 1)), control, control_spec=spec, state=state)
            times.append(time.perf_counter() - t0)
    final_time = state[:, -1, 0]
    if not np.all(np.isfinite(state)) or np.any(final_time < x0[0] + 0.99 * nstep * m.opt.timestep):
        raise RuntimeError(f"{world.scene.name}: a rollout sample diverged")
    return samples * nstep / statistics.median(times)


def snapshot_cost(world, repeat: int = 2000) -> dict[str, float]:
    snap = world.snapshot()
    t0 = time.perf_counter()
    for _ in range(repeat):
        world.snapshot()
    t_snap = (time.perf_counter() - t0) / repeat
    t0 = time.perf_counter()
    for _ in range(repeat):
        world.restore(snap, forward=False)
    t_restore = (time.perf_counter() - t0) / repeat
    t0 = time.perf_counter()
    for _ in range(repeat // 4):
        world.restore(snap)
    t_forward = (time.perf_counter() - t0) / (repeat // 4)
    return {"snapshot_us": t_snap * 1e6, "restore_us": t_restore * 1e6, "restore_forward_us": t_forward * 1e6}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="shorter runs (a smoke run)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    sim_seconds = 4.0 if args.quick else 20.0
    repeat = 2 if args.quick else 5
    nthread = os.cpu_count() or 1
    results: dict[str, object] = {
        "version": __version__,
        "mujoco": mujoco.__version__,
        "machine": f"{platform.machine()}, {nthread} cpus",
        "scenes": {},
    }
    print(f"ropeplan {__version__}, MuJoCo {mujoco.__version__}, {results['machine']}")
    header = (
        f"{'scene':<10}{'dt':>6}{'nv':>5}{'1-thread steps/s':>18}{'RTF':>7}"
        f"{'rollout steps/s':>17}{'RTF':>7}{'snapshot':>10}{'restore':>9}{'+forward':>10}"
    )
    print(header)
    for name in ("pulling", "untangle", "threading"):
        trial = make_task_trial(scene_by_name(name), 0)  # Untangle: the default (trap) trial 0, cached
        world = trial.world
        dt = world.sim.timestep
        rng = np.random.default_rng(0)
        one = []
        for _ in range(repeat):
            world.restore(trial.initial)
            one.append(single_thread(world, rng, sim_seconds / repeat))
        one_sps = statistics.median(one)
        world.restore(trial.initial)
        multi_sps = rollouts(world, rng, samples=32, horizon=15, repeat=repeat, nthread=nthread)
        snap = snapshot_cost(world)
        row = {
            "timestep": dt,
            "nv": world.model.nv,
            "single_thread_steps_per_s": one_sps,
            "single_thread_rtf": one_sps * dt,
            "rollout_steps_per_s": multi_sps,
            "rollout_rtf": multi_sps * dt,
            "rollout_threads": nthread,
            **snap,
        }
        results["scenes"][name] = row  # type: ignore[index]
        print(
            f"{name:<10}{dt:>6.3f}{world.model.nv:>5}{one_sps:>18,.0f}{one_sps * dt:>7.0f}"
            f"{multi_sps:>17,.0f}{multi_sps * dt:>7.0f}{snap['snapshot_us']:>8.1f}us{snap['restore_us']:>7.1f}us"
            f"{snap['restore_forward_us']:>8.0f}us"
        )
    print("RTF = simulated seconds per wall-clock second (single thread / all threads in total).")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
