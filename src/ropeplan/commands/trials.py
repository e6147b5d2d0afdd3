"""``ropeplan run`` (one trial of a task with a method) and ``ropeplan reach`` (MPPI alone towards the goal)."""

from __future__ import annotations

import argparse
import os
import sys
from typing import TYPE_CHECKING, cast

from ropeplan.commands.common import (
    RECORD_NOT_WRITTEN_EXIT,
    CommandError,
    Video,
    check_file,
    scene_or_exit,
    trial_or_exit,
)
from ropeplan.process import NO_TRIAL_EXIT

if TYPE_CHECKING:
    from ropeplan.sim.scene_file import FileScene
    from ropeplan.tasks.spec import TrialSpec


def reach(args: argparse.Namespace) -> int:
    if args.video:
        check_file(args.video, "--video")
    trial = trial_or_exit(args.scene, args.seed, settings=args.scene_setting)
    from ropeplan.control import MPPIConfig
    from ropeplan.tasks.reach import ReachConfig, StepReport, reach

    world = trial.world
    held = {g: loc for g, loc in world.grasp_locs().items() if loc is not None}
    print(f"{trial.scene.name} trial {trial.seed}: {trial.signature}; grasps {held or 'none'}")
    for gripper, _ in args.grasp:
        if gripper not in world.robot.gripper_names:
            raise CommandError(2, f"--grasp: unknown gripper {gripper!r}; the robot has {world.robot.gripper_names}")
    if args.grasp:
        import numpy as np

        from ropeplan.planning import execute_grasp, seed_ompl

        seed_ompl(args.seed)
        rng = np.random.default_rng(args.seed)
        for gripper, loc in args.grasp:
            outcome = execute_grasp(world, gripper, loc, rng=rng)
            state = "done" if outcome.success else "failed"
            print(f"grasp {gripper} at {loc}: {state} ({outcome.reason}; {outcome.sim_time:.1f} s simulated)")
            if not outcome.success:
                return 1
        print(f"  signature now {world.signature()}")
    config = ReachConfig(max_steps=args.steps, mppi=MPPIConfig(samples=args.samples, seed=args.seed))
    video = Video(world, args.video)
    video.frame(world, "step 0 | reach")
    limit = args.steps or trial.scene.max_iterations
    tty = sys.stdout.isatty()

    def progress(s: StepReport) -> None:
        bar = "#" * int(20 * s.step / limit)
        line = (
            f"step {s.step:4d}/{limit} [{bar:<20}] keypoint {s.distance:.3f} m  cost {s.cost:7.2f}  "
            f"MPC {s.mpc_time * 1e3:4.0f} ms"
        )
        print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)
        video.frame(world, f"step {s.step} | reach | keypoint {s.distance:.3f} m")

    try:
        result = reach(world, config=config, on_step=progress)
    finally:
        if tty:
            print()
        video.close()
    print(
        f"{'reached' if result.success else 'not reached'} ({result.reason}) after {result.steps} steps: keypoint "
        f"{result.distance:.3f} m from the goal (radius {trial.scene.goal_radius} m); {result.sim_time:.1f} s "
        f"simulated in {result.wall_time:.1f} s (real-time factor {result.real_time_factor:.2f})"
    )
    return 0 if result.success else 1


def _spec_of(args: argparse.Namespace) -> TrialSpec:
    """The trial ``ropeplan run``'s arguments name, checked (exit status 2 for a bad one)."""
    from ropeplan.tasks.spec import TrialSpec

    if (args.task is None) == (args.scene_file is None):
        raise CommandError(2, "give a task (pulling, untangle, threading) or --scene-file FILE, one of them")
    task = args.task
    if args.scene_file is not None:
        task = cast("FileScene", scene_or_exit(None, (), args.scene_file)).task  # the file says which task
    try:
        spec = TrialSpec(
            task,
            args.method,
            args.seed,
            scene_settings=dict(args.scene_setting),
            iterations=args.iterations,
            robot=args.robot,
            scene_file=args.scene_file,
        )
        spec.check()
    except ValueError as exc:
        raise CommandError(2, str(exc)) from None
    return spec


def run(args: argparse.Namespace) -> int:
    from ropeplan.sim import TrialGenerationError
    from ropeplan.tasks.experiment import run_experiment, timed_prepare
    from ropeplan.tasks.progress import TrialPrinter, summary
    from ropeplan.tasks.record import RecordNotWritten, save_record

    spec = _spec_of(args)
    task = spec.task
    for option, path in (("--out", args.out), ("--video", args.video), ("--trajectory", args.trajectory)):
        if path:
            check_file(path, option)  # before the trial: a finished trial is never lost to a bad path
    scene_or_exit(args.task, args.scene_setting, args.scene_file)  # a bad setting stops here, before OMPL's seeding
    try:
        trial = timed_prepare(spec)
    except TrialGenerationError as exc:
        raise CommandError(NO_TRIAL_EXIT, str(exc)) from exc
    world = trial.world
    video = Video(world, args.video)
    states = None
    if args.trajectory:
        from ropeplan.tasks.trajectory import TrajectoryRecorder

        states = TrajectoryRecorder(world, task=task, method=args.method, seed=args.seed)
    title = args.task or f"{trial.scene.name} ({args.scene_file}, {task})"
    print(f"{title} trial {args.seed}, method {args.method}: start signature {trial.signature}")
    target = "the current fixture or the goal" if task == "threading" else "the goal"
    print(f"  (keypoint: the tip's distance to {target})")
    printer = TrialPrinter(limit=spec.iterations or trial.scene.max_iterations)
    from ropeplan.tasks.recording import recorders

    try:
        record = run_experiment(spec, trial=trial, on_iteration=printer, recorder=recorders(video.recorder, states))
    finally:
        printer.close()
        video.close()
        if states is not None:  # what was kept of a trial that failed is kept too
            states.save(args.trajectory)
            print(f"wrote {args.trajectory} ({len(states.trajectory().frames)} frames)")
    if args.trajectory:
        record.trajectory = trajectory_reference(args.trajectory, args.out)
    print(summary(record))
    if args.out:
        try:
            save_record(record, args.out, f"{trial.scene.name}-{args.method}")
        except RecordNotWritten as exc:
            raise CommandError(RECORD_NOT_WRITTEN_EXIT, str(exc)) from None
        print(f"wrote {args.out}")
    return 0 if record.success else 1


def trajectory_reference(trajectory: str, record: str | None) -> str:
    """How a record names its trajectory file: relative to the record's directory (the two move together), or as
    given when there is no record file."""
    if record is None:
        return trajectory
    return os.path.relpath(os.path.abspath(trajectory), os.path.dirname(os.path.abspath(record)))


__all__ = ["reach", "run", "trajectory_reference"]
