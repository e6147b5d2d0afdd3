"""The ``ropeplan`` command: parses arguments and calls the library, nothing more."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ropeplan import __version__
from ropeplan.process import NO_TRIAL_EXIT
from ropeplan.tasks.names import POINT_REACHING_METHODS, ROBOTS, TASKS, THREADING_METHODS
from ropeplan.validation import MAX_SEED, writable_dir, writable_file

# A seed reaches OMPL, whose seed is an unsigned 64-bit integer other than 0, as seed + 1 in a trial's process and as
# seed * 1000 + k + 1 in candidate-simulation worker k (ropeplan.planning.candidate_pool): this bound keeps all of
# them in range for up to 1000 workers. NumPy's generators, the others a seed reaches, take any non-negative integer.
_SEED_RANGE = f"[0, {MAX_SEED}] (OMPL's 64-bit seed is made from a seed)"


def _signature(args: argparse.Namespace) -> int:
    from ropeplan.topology import grasp_loop_signature
    from ropeplan.topology.examples import example_states
    from ropeplan.topology.linking import current_kernel

    if args.input is not None:
        from ropeplan.topology.state import state_from_json

        try:
            text = Path(args.input).read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise _Fail(2, f"cannot read {args.input}: {exc}") from None
        try:
            given = state_from_json(text)
        except ValueError as exc:
            raise _Fail(2, f"{args.input}: {exc}") from None
        try:
            sig = grasp_loop_signature(**given)
        except ValueError as exc:
            raise _Fail(2, f"{args.input}: {exc}") from None
        print(sig.to_json() if args.json else f"{sig}\n  {sig.describe()}")
        return 0

    states = example_states()
    if args.json:
        print(json.dumps({name: s.signature().to_dict() for name, s in states.items()}, indent=2))
        return 0
    print("Untangle scene (8 obstacle loops: the rack's faces), signatures of four example states:")
    for name, state in states.items():
        t0 = time.perf_counter()
        sig = state.signature()
        ms = (time.perf_counter() - t0) * 1e3
        print(f"\n{name}: {state.description}")
        print(f"  G_L = {sig}")
        print(f"  {sig.describe()}")
        print(f"  {len(sig)} grasp loop(s), {sum(len(loop) for loop in sig.loops)} loop points, {ms:.2f} ms")
    print(f"\nlinking kernel: {current_kernel()} (first call includes any compilation)")
    return 0


class _Fail(Exception):
    """Ends a command with an exit status and a message on stderr."""

    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code = code


def _scene(name: str | None, settings: Sequence[tuple[str, Any]] = (), scene_file: str | None = None) -> Any:
    """The named scene (or the one read from ``scene_file``) with ``settings`` changed, turning a missing simulator,
    a bad scene file or a bad setting into an exit status."""
    given: dict[str, Any] = {}
    for key, value in settings:
        if key in given and given[key] != value:
            raise _Fail(2, f"--scene: {key} is given twice, as {given[key]!r} and {value!r}")
        given[key] = value
    try:
        from ropeplan.sim import configure_scene, scene_by_name
    except ImportError as exc:
        raise _Fail(2, f"the simulator is not installed ({exc}): pip install 'ropeplan[sim]'") from exc
    if scene_file is not None:
        from ropeplan.sim.scene_file import load_scene_file

        try:
            base = load_scene_file(scene_file)
        except ValueError as exc:
            raise _Fail(2, f"--scene-file: {exc}") from None
    elif name is None:
        raise _Fail(2, "a scene name or --scene-file FILE is needed")
    else:
        base = None
    try:
        return configure_scene(base if base is not None else scene_by_name(name or ""), given)
    except ValueError as exc:
        raise _Fail(2, f"--scene: {exc}" if settings else str(exc)) from None


def _trial(
    scene: str | None,
    seed: int,
    robot: Any = None,
    settings: Sequence[tuple[str, Any]] = (),
    scene_file: str | None = None,
) -> Any:
    """Generate a trial (of the named scene, or the one read from ``scene_file``, with ``settings`` changed), turning
    a missing simulator, a bad scene file or setting, or a failed generation into an exit status."""
    if scene is not None and scene_file is not None:
        raise _Fail(2, f"give a scene name ({scene}) or --scene-file, not both")
    configured = _scene(scene, settings, scene_file)
    from ropeplan.sim import TrialGenerationError
    from ropeplan.tasks.acceptance import make_task_trial

    try:
        return make_task_trial(configured, seed, robot=robot)
    except TrialGenerationError as exc:
        raise _Fail(NO_TRIAL_EXIT, str(exc)) from exc
    except ValueError as exc:
        raise _Fail(2, str(exc)) from exc


class _Video:
    """A captioned video of a trial (:class:`ropeplan.sim.render.EpisodeVideo`), or nothing when ``path`` is None;
    a machine without offscreen rendering is exit status 1."""

    def __init__(self, world: Any, path: str | None, *, fps: float = 5.0) -> None:
        self.path = path
        self.recorder: Any = None
        if path is None:
            return
        from ropeplan.sim.render import EpisodeVideo, RenderingUnavailable

        try:
            self.recorder = EpisodeVideo(world, path, fps=fps)
        except RenderingUnavailable as exc:
            raise _Fail(1, str(exc)) from exc

    def frame(self, world: Any, caption: str) -> None:
        if self.recorder is not None:
            self.recorder.frame(world, caption)

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()
            print(f"wrote {self.path}")


def _show(args: argparse.Namespace) -> int:
    from ropeplan.tasks.registry import robot_model

    try:
        robot = robot_model(args.robot)
    except ValueError as exc:
        raise _Fail(2, str(exc)) from None
    _writable_file(args.out, "--out")
    trial = _trial(args.scene, args.seed, robot, args.scene_setting, args.scene_file)
    from ropeplan.sim.render import RenderingUnavailable, WorldRenderer, save_png

    world = trial.world
    print(f"{trial.scene.name} trial, seed {trial.seed} ({trial.attempts} attempt(s))")
    print(f"  signature: {trial.signature}  ({trial.signature.describe()})")
    grasps = {g: loc for g, loc in world.grasp_locs().items() if loc is not None}
    print(
        f"  grasps: {grasps or 'none'}; keypoint {world.keypoint().round(3).tolist()}, "
        f"goal {list(trial.scene.goal_point)} r = {trial.scene.goal_radius} m"
    )
    try:
        with WorldRenderer(world, width=args.width, height=args.height) as renderer:
            image = renderer.render()
    except RenderingUnavailable as exc:
        raise _Fail(1, str(exc)) from exc
    save_png(image, args.out)
    print(f"  wrote {args.out}")
    return 0


def _skeleton(args: argparse.Namespace) -> int:
    trial = _trial(args.scene, args.seed, None, args.scene_setting, args.scene_file)
    from ropeplan.sim.obstacle_loops import ObstacleLoopConfig, world_skeleton

    try:
        config = ObstacleLoopConfig(gap=args.gap)
    except ValueError as exc:
        raise _Fail(2, f"--gap: {exc}") from None
    computed = world_skeleton(trial.world, config)
    check = None
    if args.check:
        from ropeplan.planning import seed_ompl
        from ropeplan.planning.skeleton_check import check_skeleton

        seed_ompl(args.seed)
        check = check_skeleton(trial.world, computed.skeleton, seed=args.seed, per_strategy=args.candidates)
    if args.json:
        out = {"scene": trial.scene.name, "seed": trial.seed, **computed.to_dict()}
        out["scene_skeleton"] = list(trial.world.skeleton)
        if check is not None:
            out["check"] = {
                "agree": check.agree,
                "states": check.states,
                "classes_scene": check.classes_scene,
                "classes_computed": check.classes_other,
                "reason": check.reason,
                "seconds": round(check.seconds, 1),
            }
        print(json.dumps(out, indent=2))
    else:
        print(
            f"{trial.scene.name} trial, seed {trial.seed}: {len(computed.loops)} obstacle loop(s) computed from "
            f"{len(computed.geoms)} obstacle geoms ({len(computed.contacts)} touching pairs); the scene's skeleton "
            f"has {len(trial.world.skeleton)}: {list(trial.world.skeleton)}"
        )
        for loop in computed.loops:
            print(f"  {loop.name}: {len(loop.points)} points, {loop.length:.3f} m, through {', '.join(loop.geoms)}")
            for point in loop.points:
                print(f"    [{point[0]:+.4f}, {point[1]:+.4f}, {point[2]:+.4f}]")
        for skipped in computed.skipped:
            print(f"  skipped {skipped}")
    if check is None:
        return 0
    verdict = "same classes" if check.agree else "different classes"
    print(
        f"check: {verdict} as the scene's skeleton: {check.reason} ({check.classes_scene} classes under the scene's, "
        f"{check.classes_other} under the computed; {check.seconds:.0f} s)",
        file=sys.stderr if args.json else sys.stdout,
    )
    return 0 if check.agree else 1


def _reach(args: argparse.Namespace) -> int:
    if args.video:
        _writable_file(args.video, "--video")
    trial = _trial(args.scene, args.seed, settings=args.scene_setting)
    from ropeplan.control import MPPIConfig
    from ropeplan.tasks.reach import ReachConfig, StepReport, reach

    world = trial.world
    held = {g: loc for g, loc in world.grasp_locs().items() if loc is not None}
    print(f"{trial.scene.name} trial {trial.seed}: {trial.signature}; grasps {held or 'none'}")
    for gripper, _ in args.grasp:
        if gripper not in world.robot.gripper_names:
            raise _Fail(2, f"--grasp: unknown gripper {gripper!r}; the robot has {world.robot.gripper_names}")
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
    video = _Video(world, args.video)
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


def _run(args: argparse.Namespace) -> int:
    from ropeplan.sim import TrialGenerationError
    from ropeplan.tasks.experiment import ExperimentSpec, run_experiment, timed_prepare
    from ropeplan.tasks.progress import TrialPrinter, summary
    from ropeplan.tasks.record import RecordNotWritten, save_record

    if (args.task is None) == (args.scene_file is None):
        raise _Fail(2, "give a task (pulling, untangle, threading) or --scene-file FILE, one of them")
    task = args.task
    if args.scene_file is not None:
        task = _scene(None, (), args.scene_file).task  # the file says which task
    try:
        spec = ExperimentSpec(
            task,
            args.method,
            args.seed,
            scene_settings=dict(args.scene_setting),
            iterations=args.iterations,
            robot=args.robot,
            scene_file=args.scene_file,
        )
    except ValueError as exc:
        raise _Fail(2, str(exc)) from None
    for option, path in (("--out", args.out), ("--video", args.video)):
        if path:
            _writable_file(path, option)  # before the trial: a finished trial is never lost to a bad path
    _scene(args.task, args.scene_setting, args.scene_file)  # a bad setting stops here, before OMPL's seeding
    try:
        trial = timed_prepare(spec)
    except TrialGenerationError as exc:
        raise _Fail(NO_TRIAL_EXIT, str(exc)) from exc
    world = trial.world
    video = _Video(world, args.video)
    title = args.task or f"{trial.scene.name} ({args.scene_file}, {task})"
    print(f"{title} trial {args.seed}, method {args.method}: start signature {trial.signature}")
    target = "the current fixture or the goal" if task == "threading" else "the goal"
    print(f"  (keypoint: the tip's distance to {target})")
    try:
        record = run_experiment(spec, trial=trial, on_iteration=TrialPrinter(), recorder=video.recorder)
    finally:
        video.close()
    print(summary(record))
    if args.out:
        try:
            save_record(record, args.out, f"{trial.scene.name}-{args.method}")
        except RecordNotWritten as exc:
            raise _Fail(RECORD_NOT_WRITTEN_EXIT, str(exc)) from None
        print(f"wrote {args.out}")
    return 0 if record.success else 1


RECORD_NOT_WRITTEN_EXIT = 4
"""The exit status of ``ropeplan run`` when the trial ran but its record could not be written to ``--out`` (it was
written to a fallback file instead, named on stderr: :func:`ropeplan.tasks.record.save_record`)."""


def _writable_file(path: str, option: str) -> None:
    try:
        writable_file(path, option)
    except ValueError as exc:
        raise _Fail(2, str(exc)) from None


def _writable_dir(path: str, option: str) -> None:
    try:
        writable_dir(path, option)
    except ValueError as exc:
        raise _Fail(2, str(exc)) from None


def _bench(args: argparse.Namespace) -> int:
    from ropeplan.bench import Progress, TrialSpec, run_trials
    from ropeplan.bench.report import records_software
    from ropeplan.bench.runner import Interrupted
    from ropeplan.bench.spec import parse_seeds
    from ropeplan.tasks.registry import check_method

    try:
        if args.trials is not None:
            seeds = parse_seeds(f"0-{args.trials - 1}", "--trials")
        else:
            seeds = parse_seeds(args.seeds)
    except ValueError as exc:
        raise _Fail(2, str(exc)) from None
    methods = [m for arg in args.methods for m in arg.split(",") if m]
    for m in methods:
        try:
            check_method(args.task, m)
        except ValueError as exc:
            raise _Fail(2, str(exc)) from None
    if args.workers < 1:
        raise _Fail(2, f"--workers: expected at least 1, got {args.workers}")
    settings = dict(args.scene_setting)
    if settings:
        _scene(args.task, args.scene_setting)  # checked here, before any trial runs
    _writable_dir(args.out, "--out")
    if args.robot != "val":
        from ropeplan.tasks.registry import robot_model

        try:
            robot_model(args.robot)  # its model package is there, before any trial runs
        except ValueError as exc:
            raise _Fail(2, str(exc)) from None
    specs = [TrialSpec.with_settings(args.task, m, s, settings, args.robot) for m in methods for s in seeds]
    progress = Progress(len(specs))

    def on_result(spec: Any, record: dict[str, Any], reused: bool) -> None:
        progress.update(spec, record, reused)

    try:
        run_trials(
            specs,
            args.out,
            iterations=args.iterations,
            timeout=args.timeout,
            workers=args.workers,
            ray_address=args.ray,
            on_result=on_result,
        )
    except ValueError as exc:
        raise _Fail(2, str(exc)) from None
    except Interrupted as exc:
        raise _Fail(exc.exit_code, str(exc)) from None
    print(_table_of(args.out))
    # a directory that mixes MuJoCo or OMPL versions says so (a trial's course changes between releases)
    print(f"software of the records: {records_software(args.out)}")
    return 0


def _table_of(results: str, by: str | None = None) -> str:
    """The table of a result directory; each file in it that is not a valid record is named on stderr."""
    from ropeplan.bench import summarize, table
    from ropeplan.bench.store import RecordError

    skipped: list[RecordError] = []
    try:
        text = table(summarize(results, by=by, skipped=skipped))
    except ValueError as exc:
        raise _Fail(2, str(exc)) from None
    _warn_skipped(skipped)
    return text


def _warn_skipped(skipped: Sequence[Any]) -> None:
    for exc in skipped:
        print(f"warning: left out {exc}", file=sys.stderr)
    if skipped:
        print(f"warning: {len(skipped)} file(s) left out of the table", file=sys.stderr)


def _table(args: argparse.Namespace) -> int:
    print(_table_of(args.results, args.by))
    return 0


def _report(args: argparse.Namespace) -> int:
    from ropeplan.bench.report import filled_document, report, stages, summarize, table
    from ropeplan.bench.stats import paired_rows
    from ropeplan.bench.store import RecordError, load_records

    if args.out:
        _writable_dir(args.out, "--out")
    for doc in args.into:
        _writable_file(doc, "--into")
    skipped: list[RecordError] = []
    try:
        rows = summarize(args.results, skipped=skipped)
        stage_rows = stages(args.results)
        pair_rows = paired_rows(load_records(args.results))
        # every document is checked (markers, block name) before anything is written
        docs = {
            Path(d): filled_document(
                Path(d).read_text(), rows, stage_rows, block=args.block, name=d, pair_rows=pair_rows
            )
            for d in args.into
        }
        written = report(args.results, args.out, with_plots=not args.no_plots)
        for doc, text in docs.items():
            doc.write_text(text)
            written.append(doc)
    except (ValueError, OSError) as exc:
        raise _Fail(2, str(exc)) from None
    _warn_skipped(skipped)
    print(table(rows))
    for path in written:
        print(f"wrote {path}")
    return 0


class _VersionAction(argparse.Action):
    """``--version``: ropeplan's and the software's versions, looked up only when asked for."""

    def __call__(self, parser: argparse.ArgumentParser, *_: object) -> None:
        from ropeplan.provenance import software_versions

        software = ", ".join(f"{name} {v}" for name, v in software_versions().items())
        print(f"ropeplan {__version__} ({software})")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ropeplan",
        description="Topology-aware manipulation planning with ropes, cables and hoses (the Grasp Loop Signature).",
    )
    parser.add_argument("--version", action=_VersionAction, nargs=0, help="show the versions and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    sig = sub.add_parser(
        "signature",
        help="compute a G_L-signature",
        description="Compute the G_L-signature of example states (--demo) or of a state given as JSON (--input).",
    )
    src = sig.add_mutually_exclusive_group(required=True)
    src.add_argument("--demo", action="store_true", help="the Untangle example states")
    src.add_argument(
        "--input",
        metavar="STATE.json",
        help='a JSON object with "rope", "grasps", "arm_paths", "skeletons", optional "attachments" and "base"',
    )
    sig.add_argument("--json", action="store_true", help="print JSON instead of text")
    sig.set_defaults(func=_signature)

    show = sub.add_parser(
        "show",
        help="generate a trial and write its picture",
        description="Generate a randomised, checked trial of a scene and render it offscreen with the skeleton "
        "loops, the grasp loops coloured by h-signature and the goal region.",
    )
    show.add_argument("scene", nargs="?", choices=TASKS)
    _add_scene_file_option(show)
    show.add_argument("--seed", type=_seed, default=0, help="trial seed (default 0)")
    _add_robot_option(show)
    show.add_argument("--out", default="scene.png", help="PNG file to write (default scene.png)")
    show.add_argument("--width", type=int, default=800)
    show.add_argument("--height", type=int, default=600)
    _add_scene_option(show)
    show.set_defaults(func=_show)

    skel = sub.add_parser(
        "skeleton",
        help="compute a trial's skeleton from its obstacle geoms (and check it against the scene's)",
        description="Compute the obstacle loops of a trial's obstacle geoms: one loop per handle of the obstacle set, "
        "inside the obstacles, named after the bodies it passes through (ropeplan.sim.obstacle_loops). With --check, "
        "compare it with the scene's skeleton on the trial's start state and the end states of the grasp changes one "
        "PlanGrasp call samples from it: exit status 0 when both split these states into the same signature classes, "
        "1 (and the two states that differ) when not.",
    )
    skel.add_argument("scene", nargs="?", choices=TASKS)
    _add_scene_file_option(skel)
    skel.add_argument("--seed", type=_seed, default=0, help="trial seed (default 0)")
    skel.add_argument("--json", action="store_true", help="print JSON instead of text")
    skel.add_argument("--check", action="store_true", help="compare with the scene's skeleton (exit 0 or 1)")
    skel.add_argument(
        "--candidates",
        type=_positive,
        default=6,
        help="with --check: locs sampled per grasp strategy (default 6, about 18 grasp changes; PlanGrasp's is 17)",
    )
    skel.add_argument("--gap", type=float, default=0.001, help="metres: geoms closer than this touch (default 0.001)")
    _add_scene_option(skel)
    skel.set_defaults(func=_skeleton)

    rch = sub.add_parser(
        "reach",
        help="run MPPI until the keypoint reaches the goal",
        description="From a generated trial, run MPPI with the current grasp until the keypoint reaches the goal, "
        "the robot is trapped, or the step limit. Exit status 0 when the goal is reached, 1 when not.",
    )
    rch.add_argument("scene", choices=TASKS)
    rch.add_argument("--seed", type=_seed, default=0, help="trial and controller seed (default 0)")
    rch.add_argument("--steps", type=_positive, default=None, help="MPPI steps at most (default: the scene's limit)")
    rch.add_argument("--samples", type=_positive, default=32, help="MPPI samples per step (default 32)")
    rch.add_argument(
        "--grasp",
        type=_grasp,
        action="append",
        default=[],
        metavar="GRIPPER=LOC",
        help="plan (IK + OMPL) and execute this grasp first, e.g. right=0.9; may repeat",
    )
    rch.add_argument("--video", metavar="OUT.mp4", help="write a video of the run")
    _add_scene_option(rch)
    rch.set_defaults(func=_reach)

    run = sub.add_parser(
        "run",
        help="run a task with a method (the paper's Algorithm 1 or, for threading, 2)",
        description="Run a generated trial of a task with a planning method and write its record. Exit status 0 on "
        "success, 1 on task failure, 2 for bad arguments (an output path that cannot be written included, checked "
        "before the trial), 3 when no valid trial can be generated for the seed, 4 when the record could not be "
        "written to --out at the end (it is then in the fallback file named on stderr).",
    )
    run.add_argument("task", nargs="?", choices=TASKS)
    _add_scene_file_option(run)
    run.add_argument(
        "--method",
        default="signature",
        help="signature (ropeplan's: the paper's method with whole-body grasp changes and the reach blocklist rule; "
        "default), signature-paper (the paper's rules exactly); "
        f"pulling/untangle: {', '.join(POINT_REACHING_METHODS[2:])}, or a method of one's own, module:Class or "
        "path/to/file.py:Class (a RegraspPolicy; examples/random_regrasp.py); "
        f"threading: {', '.join(THREADING_METHODS[2:])}",
    )
    run.add_argument("--seed", type=_seed, default=0)
    run.add_argument("--iterations", type=_positive, default=None, help="iteration limit (default: the paper's)")
    run.add_argument("--out", metavar="TRIAL.json", help="write the trial record here")
    run.add_argument("--video", metavar="OUT.mp4", help="write a video of the run")
    _add_robot_option(run)
    _add_scene_option(run)
    run.set_defaults(func=_run)

    bench = sub.add_parser(
        "bench",
        help="run trials of a task with several methods (resumable) and print the table",
        description="Run TASK for each method and seed in its own process, writing <out>/<task>/<method>/"
        "seed_<S>.json as each trial ends; existing records are kept, so an interrupted run resumes (a file that is "
        "not a valid record is moved aside and its trial runs again; records made with other settings, iterations, "
        "method configuration or MuJoCo/OMPL/mink versions are refused). SIGINT or SIGTERM stops the benchmark: "
        "running trials are ended with their processes, finished ones are recorded, exit status 130 or 143.",
    )
    bench.add_argument("task", choices=TASKS)
    bench.add_argument(
        "--methods",
        nargs="+",
        default=["signature"],
        help="methods, space- or comma-separated (default signature); pulling and untangle also take a method of "
        "one's own, module:Class or path/to/file.py:Class (examples/random_regrasp.py)",
    )
    bench.add_argument("--trials", type=_positive, default=None, help="seeds 0..N-1 (overrides --seeds)")
    bench.add_argument("--seeds", default="0-4", help="N or N-M (default 0-4)")
    bench.add_argument("--out", default="results", help="result directory (default results/)")
    _add_robot_option(bench)
    bench.add_argument("--workers", type=int, default=1, help="trials at once on this machine (default 1)")
    bench.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run the trials as Ray tasks: 'auto' (a running cluster), 'local' (start one here) or an address; "
        "needs ropeplan[ray]",
    )
    bench.add_argument("--iterations", type=_positive, default=None)
    bench.add_argument(
        "--timeout", type=_positive_seconds, default=3600.0, help="seconds per trial before it is killed"
    )
    _add_scene_option(bench)
    bench.set_defaults(func=_bench)

    tab = sub.add_parser("table", help="print the table of a result directory")
    tab.add_argument("results")
    tab.add_argument(
        "--by", metavar="SETTING", default=None, help="one row per value of this scene setting, e.g. route_level"
    )
    tab.set_defaults(func=_table)

    rep = sub.add_parser(
        "report",
        help="write the paper-style table (Markdown, CSV) and plots of a result directory",
        description="One row per task and method: success k/N with a 95%% Wilson interval, wall and sim time "
        "mean (std) in minutes, grasp changes mean (std); report.md, report.csv and PNG plots (success rate with "
        "its interval, wall-time distribution) per task.",
    )
    rep.add_argument("results")
    rep.add_argument("--out", default=None, help="where to write (default: the result directory)")
    rep.add_argument("--no-plots", action="store_true", help="skip the PNG plots (no matplotlib needed)")
    rep.add_argument(
        "--into",
        action="append",
        default=[],
        metavar="DOC.md",
        help="also put the table between the '<!-- ropeplan report -->' markers of this Markdown file; may repeat",
    )
    rep.add_argument(
        "--block",
        metavar="NAME",
        default=None,
        help="with --into: use the markers '<!-- ropeplan report NAME -->' ... '<!-- /ropeplan report NAME -->' "
        "(one document, several result directories)",
    )
    rep.set_defaults(func=_report)
    return parser


def _grasp(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        loc = float(value)
    except ValueError:
        loc = float("nan")
    if not sep or not name or not 0.0 <= loc <= 1.0:
        raise argparse.ArgumentTypeError(f"expected GRIPPER=LOC with LOC in [0, 1], got {text!r}")
    return name, loc


def _positive(text: str) -> int:
    value = _count(text)
    if value == 0:
        raise argparse.ArgumentTypeError("expected a positive integer, got 0")
    return value


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def _add_robot_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--robot",
        choices=ROBOTS,
        default="val",
        help="the paper's dual-arm robot (default) or OpenArm (needs ropeplan[openarm])",
    )


def _add_scene_file_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scene-file",
        metavar="SCENE.toml",
        default=None,
        help="a scene of your own: a TOML file naming an MJCF file of obstacles, the rope, the start, the goal and the "
        "task (docs/scenes.md; examples/scenes/hose_gate.toml); instead of a scene name",
    )


def _add_scene_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scene",
        dest="scene_setting",
        type=_scene_setting,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="change a scene setting (a JSON value), e.g. route_levels=[1] for Untangle through the rack's lower "
        "level only; may repeat",
    )


def _scene_setting(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        return key.strip(), json.loads(value)
    except json.JSONDecodeError:
        return key.strip(), value  # a plain string, e.g. grasp_type=weld


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def _seed(text: str) -> int:
    value = _count(text)
    if value > MAX_SEED:
        raise argparse.ArgumentTypeError(f"expected a seed in {_SEED_RANGE}, got {value}")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except _Fail as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.code


if __name__ == "__main__":
    sys.exit(main())
