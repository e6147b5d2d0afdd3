"""The ``ropeplan`` command: parses the arguments and calls the subcommand's body (:mod:`ropeplan.commands`),
nothing more."""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

from ropeplan import __version__
from ropeplan.commands.common import RECORD_NOT_WRITTEN_EXIT, CommandError
from ropeplan.tasks.methods import Algorithm, builtin_names
from ropeplan.tasks.names import TASKS
from ropeplan.tasks.robots import DEFAULT_ROBOT, robot_names
from ropeplan.validation import MAX_ITERATIONS, MAX_SEED, MAX_SEEDS, MAX_WORKERS, SEED_RANGE

MIN_PIXELS, MAX_PIXELS = 16, 4096
"""The sizes of a picture ``show`` draws (MuJoCo's offscreen buffer grows to it)."""
MAX_SAMPLES = 100_000
"""The most MPPI samples per step ``reach`` takes."""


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
    for add in (
        _signature_parser,
        _show_parser,
        _skeleton_parser,
        _reach_parser,
        _run_parser,
        _bench_parser,
        _replay_parser,
        _table_parser,
        _report_parser,
        _trials_parser,
    ):
        add(sub)
    return parser


def _signature_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``signature`` command's arguments."""
    sig = sub.add_parser(
        "signature",
        help="compute a G_L-signature",
        description="Compute the G_L-signature of example states (--demo), of a state given as JSON (--input), or of "
        "each message of a rope tracker's recording (--bag, a ROS 1 or ROS 2 bag read without ROS: one JSON line "
        "per message, the rope from the message and the rest of the state from a scene's trial; docs/scenes.md).",
    )
    src = sig.add_mutually_exclusive_group(required=True)
    src.add_argument("--demo", action="store_true", help="the Untangle example states")
    src.add_argument(
        "--input",
        metavar="STATE.json",
        help='a JSON object with "rope", "grasps", "arm_paths", "skeletons", optional "attachments" and "base"',
    )
    src.add_argument(
        "--bag",
        metavar="BAG",
        help="a ROS 1 .bag file or a ROS 2 bag folder (metadata.yaml with .db3 or .mcap); needs --topic and a scene "
        "(its name or --scene-file) whose trial gives the obstacle loops, grasps, arms and attachments",
    )
    sig.add_argument("--json", action="store_true", help="print JSON instead of text")
    rec = sig.add_argument_group("tracker recordings (--bag)")
    rec.add_argument("--topic", help="the tracker's topic: sensor_msgs/PointCloud2 or visualization_msgs/MarkerArray")
    rec.add_argument("scene", nargs="?", choices=TASKS, help="the built-in scene the recording is of")
    _add_scene_file_option(rec)
    rec.add_argument("--seed", type=_seed, default=0, help="the scene's trial seed (default 0)")
    _add_robot_option(rec)
    _add_scene_option(rec)
    rec.add_argument(
        "--transform",
        metavar="X,Y,Z,QW,QX,QY,QZ|FILE",
        help="the rigid transform from the messages' frame to the scene's (p_scene = R p + t): a translation in metres "
        "and a scalar-first quaternion, or a text file of a 4 x 4 matrix (default: none)",
    )
    rec.add_argument("--reverse", action="store_true", help="the tracker's first point is loc 1, not loc 0")
    rec.add_argument(
        "--locs",
        choices=("even", "arclength"),
        default="even",
        help="the points' material coordinates: evenly spaced (default) or by arc length",
    )
    rec.add_argument(
        "--smoothing", type=float, default=0.0, help="std. dev. in loc of the smoothing kernel (default 0: none)"
    )
    rec.add_argument(
        "--fill", choices=("curve", "chord"), default="curve", help="how an occluded stretch is filled (default curve)"
    )
    rec.add_argument("--length", type=float, default=None, help="the rope's length in metres (default: estimated)")
    rec.add_argument(
        "--max-messages",
        type=_positive,
        default=None,
        help="read at most this many messages (default and upper limit: ropeplan.bag.MAX_MESSAGES, 100000)",
    )
    sig.set_defaults(command_impl=("signature", "signature"))


def _show_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``show`` command's arguments."""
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
    show.add_argument("--width", type=_pixels, default=800, help=f"pixels, {MIN_PIXELS}-{MAX_PIXELS} (default 800)")
    show.add_argument("--height", type=_pixels, default=600, help=f"pixels, {MIN_PIXELS}-{MAX_PIXELS} (default 600)")
    _add_scene_option(show)
    show.set_defaults(command_impl=("scenes", "show"))


def _skeleton_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``skeleton`` command's arguments."""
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
        type=_bounded(1, 1000),
        default=6,
        help="with --check: locs sampled per grasp strategy (default 6, about 18 grasp changes; PlanGrasp's is 17)",
    )
    skel.add_argument("--gap", type=float, default=0.001, help="metres: geoms closer than this touch (default 0.001)")
    skel.add_argument(
        "--meshes",
        choices=("hull", "solid"),
        default="hull",
        help="a mesh geom as MuJoCo collides it, its convex hull (default), or as the solid it bounds, holes "
        "included (the skeleton of the real object)",
    )
    skel.add_argument(
        "--mesh-pitch", type=float, default=0.01, help="metres: the grid of --meshes solid (default 0.01)"
    )
    _add_scene_option(skel)
    skel.set_defaults(command_impl=("scenes", "skeleton"))


def _reach_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``reach`` command's arguments."""
    rch = sub.add_parser(
        "reach",
        help="run MPPI until the keypoint reaches the goal",
        description="From a generated trial, run MPPI with the current grasp until the keypoint reaches the goal, "
        "the robot is trapped, or the step limit. Exit status 0 when the goal is reached, 1 when not.",
    )
    rch.add_argument("scene", choices=TASKS)
    rch.add_argument("--seed", type=_seed, default=0, help="trial and controller seed (default 0)")
    rch.add_argument("--steps", type=_iterations, default=None, help="MPPI steps at most (default: the scene's limit)")
    rch.add_argument("--samples", type=_bounded(1, MAX_SAMPLES), default=32, help="MPPI samples per step (default 32)")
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
    rch.set_defaults(command_impl=("trials", "reach"))


def _run_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``run`` command's arguments."""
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
        "default), signature-paper (the paper's rules exactly), signature-topo (signature with the G_L-signature "
        "of every MPPI sample in the controller's cost); "
        f"pulling/untangle: {', '.join(builtin_names(Algorithm.POINT_REACHING)[2:])}, or a method of one's own, "
        "module:Class or "
        "path/to/file.py:Class (a RegraspPolicy; examples/random_regrasp.py); "
        f"threading: {', '.join(builtin_names(Algorithm.THREADING)[2:])}",
    )
    run.add_argument("--seed", type=_seed, default=0)
    run.add_argument("--iterations", type=_iterations, default=None, help="iteration limit (default: the paper's)")
    run.add_argument("--out", metavar="TRIAL.json", help="write the trial record here")
    run.add_argument("--video", metavar="OUT.mp4", help="write a video of the run")
    run.add_argument(
        "--trajectory",
        metavar="TRIAL.npz",
        help="keep the trial's states (a frame per control step and along each grasp change, as a video's) in this "
        "file, named in the record, for ropeplan replay",
    )
    _add_robot_option(run)
    _add_scene_option(run)
    run.set_defaults(command_impl=("trials", "run"))


def _bench_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``bench`` command's arguments."""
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
    bench.add_argument("--trials", type=_bounded(1, MAX_SEEDS), default=None, help="seeds 0..N-1 (overrides --seeds)")
    bench.add_argument("--seeds", default="0-4", help="N or N-M (default 0-4)")
    bench.add_argument("--out", default="results", help="result directory (default results/)")
    _add_robot_option(bench)
    bench.add_argument(
        "--workers", type=_bounded(1, MAX_WORKERS), default=1, help="trials at once on this machine (default 1)"
    )
    bench.add_argument(
        "--order",
        choices=("seed", "method"),
        default="seed",
        help="run the trials seed by seed, every method in turn (default: load falls on all methods alike), or "
        "method by method",
    )
    bench.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run the trials as Ray tasks: 'auto' (a running cluster), 'local' (start one here) or an address; "
        "needs ropeplan[ray]",
    )
    bench.add_argument(
        "--trajectories",
        action="store_true",
        help="keep each new trial's states beside its record (seed_<S>.npz, for ropeplan replay); not with --ray",
    )
    bench.add_argument("--iterations", type=_iterations, default=None)
    bench.add_argument(
        "--timeout",
        type=_positive_seconds,
        default=3600.0,
        help="seconds per trial before it is killed (a harness failure: left out of the tables, run again on resume)",
    )
    bench.add_argument(
        "--keep-infrastructure-failures",
        action="store_true",
        help="on resume, keep the records of trials the harness ended (timed out, killed, the method could not be "
        "made) instead of running them again",
    )
    _add_scene_option(bench)
    bench.set_defaults(command_impl=("results", "bench"))


def _replay_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``replay`` command's arguments."""
    rpl = sub.add_parser(
        "replay",
        help="write a trial's replay: one HTML page that shows it in 3D with its topology",
        description="Write one self-contained HTML page (no network needed to view it) from a trial record and the "
        "trajectory it names (ropeplan run ... --trajectory): the robot, the rope and the obstacles in 3D, the "
        "obstacle and grasp loops, the live G_L-signature, a timeline with the grasp changes, PlanGrasp calls and "
        "milestones, and each PlanGrasp call's candidates with their costs.",
    )
    rpl.add_argument("record", metavar="RECORD", help="a trial record (ropeplan run --out)")
    rpl.add_argument("--out", default="trial.html", help="HTML file to write (default trial.html)")
    rpl.add_argument(
        "--trajectory", metavar="TRIAL.npz", default=None, help="the trajectory, instead of the one the record names"
    )
    rpl.set_defaults(command_impl=("replay", "replay"))


def _table_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``table`` command's arguments."""
    tab = sub.add_parser("table", help="print the table of a result directory")
    tab.add_argument("results")
    tab.add_argument(
        "--by", metavar="SETTING", default=None, help="one row per value of this scene setting, e.g. route_level"
    )
    tab.set_defaults(command_impl=("results", "table"))


def _report_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``report`` command's arguments."""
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
        "--html",
        action="store_true",
        help="also write report.html: the table, the plots and a row per trial linking its replay (written under "
        "replays/ for each record with a trajectory: ropeplan bench --trajectories)",
    )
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
    rep.set_defaults(command_impl=("results", "report"))


def _trials_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``trials`` command's arguments."""
    trials = sub.add_parser(
        "trials",
        help="the trial bank: each seed's accepted draw, so that a trial starts in seconds",
        description="A task's trials are drawn and accepted by a rule (Untangle's: MPPI alone cannot solve them, "
        "which takes minutes to test). The bank keeps each seed's accepted draw (ropeplan.tasks.bank); run, show, "
        "bench and the Gymnasium environments make a banked seed's trial from it at once.",
    )
    trial_sub = trials.add_subparsers(dest="trials_command", required=True)
    for verb, help_text in (
        ("build", "find the accepted draw of each seed (running the acceptance test) and add it to the bank"),
        ("verify", "make each banked seed's trial here, run the acceptance test again and report agreement"),
    ):
        cmd = trial_sub.add_parser(verb, help=help_text)
        cmd.add_argument("task", choices=TASKS)
        cmd.add_argument("--seeds", default="0-24", help="N or N-M (default 0-24)")
        cmd.add_argument(
            "--bank",
            metavar="DIR",
            default=None,
            help="the bank's directory (default: the one inside the package, which run and bench read)",
        )
        if verb == "verify":
            cmd.add_argument("--no-retest", action="store_true", help="compare start states only")
        cmd.add_argument(
            "--workers",
            type=_bounded(1, MAX_WORKERS),
            default=1,
            help="seeds tested at once, each in a process of its own (default 1)",
        )
        _add_scene_option(cmd)
        cmd.set_defaults(command_impl=("bank", verb))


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


def _bounded(low: int, high: int) -> Callable[[str], int]:
    """An argument type: an integer in [low, high]."""

    def parse(text: str) -> int:
        value = _count(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected an integer in [{low}, {high}], got {value}")
        return value

    parse.__name__ = f"integer in [{low}, {high}]"
    return parse


_iterations = _bounded(1, MAX_ITERATIONS)
_pixels = _bounded(MIN_PIXELS, MAX_PIXELS)


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def _add_robot_option(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    parser.add_argument(
        "--robot",
        default=DEFAULT_ROBOT,
        metavar="ROBOT",
        help=f"one of {', '.join(robot_names())} (default {DEFAULT_ROBOT}, the paper's; openarm needs "
        "ropeplan[openarm]), or a robot of one's own: module:name or path/to/file.py:name (docs/robots.md)",
    )


def _add_scene_file_option(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    parser.add_argument(
        "--scene-file",
        metavar="SCENE.toml",
        default=None,
        help="a scene of your own: a TOML file naming an MJCF file of obstacles, the rope, the start, the goal and the "
        "task (docs/scenes.md; examples/scenes/hose_gate.toml); instead of a scene name",
    )


def _add_scene_option(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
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
    if len(text) > 30:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {len(text)} characters")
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
        raise argparse.ArgumentTypeError(f"expected a seed in {SEED_RANGE}, got {value}")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    """The ``ropeplan`` command; returns its exit status: 0, 1 (the task failed), 2 (bad input), 130 (Ctrl-C),
    141 (the reader of its output went away, as ``| head -1``), or a command's own."""
    try:
        code = _dispatch(argv)
        sys.stdout.flush()
        return code
    except KeyboardInterrupt:
        print(file=sys.stderr)
        return 128 + signal.SIGINT
    except ImportError as exc:
        if not _interrupted(exc):
            raise
        print(file=sys.stderr)  # Ctrl-C inside an extension module's initialisation (MuJoCo's, say)
        return 128 + signal.SIGINT
    except BrokenPipeError:
        _quiet_stdout()
        return 128 + signal.SIGPIPE


def _interrupted(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt is among the causes of ``exc`` (an import that Ctrl-C cut short)."""
    seen: set[int] = set()
    cause: BaseException | None = exc
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return True
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return False


def _dispatch(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    module, name = args.command_impl
    try:
        command = getattr(importlib.import_module(f"ropeplan.commands.{module}"), name)
        return int(command(args))
    except CommandError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.code
    except RuntimeError as exc:
        if "MUJOCO_GL" not in str(exc):
            raise
        print(f"error: {exc} (expected egl, osmesa or glfw; unset it for ropeplan's default, egl)", file=sys.stderr)
        return 2


def _quiet_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's last flush does not fail on the closed pipe again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


__all__ = ["RECORD_NOT_WRITTEN_EXIT", "build_parser", "main"]


if __name__ == "__main__":
    sys.exit(main())
