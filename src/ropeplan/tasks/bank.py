"""The trial bank: the accepted draw of each seed, kept so that a trial starts in seconds.

Untangle's trials are the states that MPPI alone cannot solve (:mod:`ropeplan.tasks.acceptance`), so finding a
seed's trial runs MPPI for up to 300 iterations on each of its draws: minutes. Pulling's and Threading's trials need
only the scene's checks, but a seed may still take several draws. The bank keeps, for each seed, which attempt was
accepted and the state of the seed's generator before it; :func:`~ropeplan.sim.make_trial` then makes that attempt
alone (``draw=``), with no test: the same trial in the time of one set-up. A bank belongs to one scene (the task's
scene with its settings and robot: :func:`bank_key`) and one version of the acceptance rule; a scene or rule with no
bank runs the test as before. The packaged bank of a task's protocol scene is ``<task>.json``; another scene's bank,
built beside it, is ``<task>-<key>.json`` (:func:`bank_file`), so building one never replaces another.

A seed none of whose draws is accepted is kept too, with the reason (``no_trial``): asking for it again fails at
once instead of testing its draws again (:func:`no_trial`).

Each entry also keeps the start state's rope points, so that :func:`verify` can say how far this machine's start
state is from the bank's (about 1e-15 m on another CPU, 0 on the same machine type and software), and whether the
trap test, run again here, still accepts the draw.

The bank ships with the package (``ropeplan/tasks/trial_bank/<task>.json``); ``ropeplan trials build`` adds seeds to
it and ``ropeplan trials verify`` checks them.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ropeplan.files import read_bounded, write_atomic
from ropeplan.provenance import machine, software_versions
from ropeplan.sim import Trial, World, make_trial
from ropeplan.sim.robot import RobotModel, robot_key
from ropeplan.sim.scenes import Scene

Retest = Callable[[Scene, int, World], "str | None"]
"""The acceptance test of one draw, run afresh: (scene, seed, world in the draw's start state) -> None to accept,
or the reason to reject (:func:`ropeplan.tasks.acceptance.retest`)."""

_T = TypeVar("_T")

BANK_DIR = Path(__file__).resolve().parent / "trial_bank"
"""Where the package keeps its trial banks, one file per task."""


def bank_key(scene: Scene, robot: RobotModel | None = None, *, rule: int) -> str:
    """Which bank a scene's trials belong to: a digest of the scene as configured (before randomisation), the
    robot and the acceptance rule's version ``rule``."""
    data = {
        "rule": rule,
        "scene": json.loads(json.dumps(dataclasses.asdict(scene), default=str)),
        "robot": robot_key(robot),
    }
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def bank_path(scene: Scene, directory: Path | None = None) -> Path:
    """The main bank file of ``scene``'s task (``<task>.json``: the packaged bank of the task's protocol scene)."""
    return (directory or BANK_DIR) / f"{scene.name}.json"


def bank_file(scene: Scene, robot: RobotModel | None = None, *, rule: int, directory: Path | None = None) -> Path:
    """Where ``scene``'s bank under acceptance rule ``rule`` is kept in ``directory`` (default: the package's): the
    task's main file (:func:`bank_path`) when it is this scene's or there is none yet, else ``<task>-<key>.json``
    (:func:`bank_key`), so that the banks of several scenes (another rack, another robot) live side by side and a
    build for one never replaces another's."""
    main = bank_path(scene, directory)
    key = bank_key(scene, robot, rule=rule)
    if not main.exists() or read_bank(main).get("key") == key:
        return main
    return main.with_name(f"{main.stem}-{key}.json")


def _bank_of(scene: Scene, robot: RobotModel | None, *, rule: int, directory: Path | None) -> dict[str, Any]:
    """The contents of ``scene``'s bank under ``rule`` (``{}`` when there is none)."""
    key = bank_key(scene, robot, rule=rule)
    main = bank_path(scene, directory)
    data = read_bank(main)  # read once: the task's main file is the one most scenes have
    if data.get("key") != key:
        data = read_bank(main.with_name(f"{main.stem}-{key}.json"))
    return data if data.get("key") == key else {}


MAX_BANK_BYTES = 64 << 20
"""The largest bank file read."""


def read_bank(path: Path) -> dict[str, Any]:
    """A bank file's contents (``{}`` when there is none or it cannot be read: the test then runs as before)."""
    try:
        data = json.loads(read_bounded(path, limit=MAX_BANK_BYTES, what="a trial bank", regular=True).decode("utf-8"))
    except (OSError, ValueError, RecursionError):
        return {}
    return data if isinstance(data, dict) else {}


def lookup(
    scene: Scene, seed: int, robot: RobotModel | None = None, *, rule: int, directory: Path | None = None
) -> dict[str, Any] | None:
    """The banked draw of ``seed`` for ``scene`` under acceptance rule ``rule`` (None: not in the bank)."""
    data = _bank_of(scene, robot, rule=rule, directory=directory)
    entry = (data.get("seeds") or {}).get(str(int(seed)))
    return entry if isinstance(entry, dict) else None


def no_trial(
    scene: Scene, seed: int, robot: RobotModel | None = None, *, rule: int, directory: Path | None = None
) -> str | None:
    """Why ``seed`` has no trial for ``scene`` under acceptance rule ``rule``, as the bank's build found (None: the
    bank holds no such verdict)."""
    reasons = _bank_of(scene, robot, rule=rule, directory=directory).get("no_trial")
    reason = reasons.get(str(int(seed))) if isinstance(reasons, dict) else None
    return reason if isinstance(reason, str) else None


def banked_seeds(
    scene: Scene, robot: RobotModel | None = None, *, rule: int, directory: Path | None = None
) -> list[int]:
    """The seeds whose draws ``scene``'s bank holds under acceptance rule ``rule``, in increasing order (empty when
    the bank is of another scene or rule, or there is none)."""
    seeds = _bank_of(scene, robot, rule=rule, directory=directory).get("seeds")
    if not isinstance(seeds, dict):
        return []
    return sorted(int(k) for k, v in seeds.items() if k.isdigit() and isinstance(v, dict))


def banked_trial(
    scene: Scene, seed: int, robot: RobotModel | None = None, *, rule: int, directory: Path | None = None
) -> Trial | None:
    """The trial of ``seed`` made from the bank (None: not in the bank)."""
    entry = lookup(scene, seed, robot, rule=rule, directory=directory)
    if entry is None:
        return None
    return make_trial(scene, seed, robot=robot, draw=entry)


def _rope(trial: Trial) -> list[list[float]]:
    return [[float(x) for x in p] for p in trial.world.rope_points()]


@dataclasses.dataclass(frozen=True)
class SeedResult:
    """What a build found for one seed.

    Attributes:
        seed: the seed.
        entry: what the bank keeps of its trial (the accepted draw and the start state's rope points); None when
            no draw was accepted.
        how: ``"attempt N"`` (the accepted attempt), or why no draw was accepted.
        start_loc: the start grasp's loc of the trial (None without a trial, or for a scene that has none).
    """

    seed: int
    entry: dict[str, Any] | None
    how: str
    start_loc: float | None = None


def find(make: Callable[[Scene, int], Trial], scene: Scene, seed: int) -> SeedResult:
    """Run ``make`` (trial generation with the acceptance test) for one seed and keep what the bank needs of it."""
    from ropeplan.sim import TrialGenerationError

    try:
        trial = make(scene, seed)
    except TrialGenerationError as exc:
        return SeedResult(seed, None, str(exc))
    loc = getattr(trial.scene, "start_loc", None)
    return SeedResult(
        seed, {**trial.draw, "rope": _rope(trial)}, f"attempt {trial.attempts}", None if loc is None else float(loc)
    )


def _worker_start(parent: int) -> None:
    """A build worker: it dies with the build and draws no progress bars of its own (the build shows one)."""
    import os

    from ropeplan.process import die_with_parent
    from ropeplan.progress import PROGRESS_ENV

    os.environ[PROGRESS_ENV] = "0"
    die_with_parent(parent)


def _in_workers(task: Callable[[int], _T], seeds: list[int], workers: int) -> Iterator[_T]:
    """``task`` of each seed: in order in this process, or as they finish in ``workers`` processes (``task`` must
    then pickle)."""
    if workers == 1 or len(seeds) < 2:
        yield from map(task, seeds)
        return
    import multiprocessing
    import os

    ctx = multiprocessing.get_context("spawn")  # no fork of a process that runs MuJoCo threads
    pool = ctx.Pool(min(workers, len(seeds)), initializer=_worker_start, initargs=(os.getpid(),))
    try:
        yield from pool.imap_unordered(task, seeds)
    except BaseException:
        pool.terminate()  # an interrupted or failed run stops its other seeds at once (a build keeps those written)
        raise
    else:
        pool.close()
    finally:
        pool.join()


def _check_workers(workers: int) -> None:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: expected a whole number of processes of at least 1, got {workers!r}")


def build(
    scene: Scene,
    seeds: Iterable[int],
    make: Callable[[Scene, int], Trial],
    *,
    rule: int,
    robot: RobotModel | None = None,
    directory: Path | None = None,
    on_seed: Callable[[SeedResult], None] | None = None,
    workers: int = 1,
) -> Path:
    """Add the accepted draws of ``seeds`` to ``scene``'s bank (``make`` generates a trial with the acceptance test:
    :func:`~ropeplan.tasks.acceptance.make_task_trial`), writing the file after each seed so that an interrupted
    build keeps what it found. Another scene's or rule's bank is left as it is (:func:`bank_file`). A seed with no
    trial is kept apart with the reason (``no_trial``; :func:`no_trial`). ``on_seed`` sees each seed's
    :class:`SeedResult`.

    With ``workers`` above 1 the seeds are tested in that many processes at once (``make`` and ``scene`` must then
    pickle, e.g. a module-level function or a :func:`functools.partial` of one), each seed's result written as it
    finishes, so not in seed order; a seed's trial does not depend on which process found it. Returns the file."""
    _check_workers(workers)
    path = bank_file(scene, robot, rule=rule, directory=directory)
    data = read_bank(path)
    key = bank_key(scene, robot, rule=rule)
    if data.get("key") != key:  # a new bank (or an unreadable one, written anew)
        data = {
            "task": scene.name,
            "key": key,
            "rule": rule,
            "scene": json.loads(json.dumps(dataclasses.asdict(scene), default=str)),
            "seeds": {},
        }
    data["software"] = software_versions()
    data["machine"] = machine()
    for result in _in_workers(functools.partial(find, make, scene), [int(s) for s in seeds], workers):
        seed = str(result.seed)
        if result.entry is None:
            data["seeds"].pop(seed, None)
            data.setdefault("no_trial", {})[seed] = result.how
        else:
            data["seeds"][seed] = result.entry
            (data.get("no_trial") or {}).pop(seed, None)
        _write(path, data)
        if on_seed is not None:
            on_seed(result)
    return path


def verify(
    scene: Scene,
    seeds: Iterable[int],
    *,
    rule: int,
    robot: RobotModel | None = None,
    directory: Path | None = None,
    retest: Retest | None = None,
    workers: int = 1,
) -> list[dict[str, Any]]:
    """For each banked seed of ``seeds``: how far the start state made here is from the bank's (``deviation_m``,
    the largest distance of a rope point) and, with ``retest``, whether the acceptance test run here again accepts
    the draw (``accepted``: True, or the reason it would be rejected now). Seeds not in the bank are reported as
    such (``in_bank`` False), with the bank's reason where its build found no trial (``no_trial``; not tested
    again). With ``workers`` above 1 the seeds are checked in that many processes at once (``retest`` must then
    pickle); the rows come in the order of ``seeds`` either way."""
    _check_workers(workers)
    order = [int(s) for s in seeds]
    check = functools.partial(_verify_seed, scene, robot=robot, rule=rule, directory=directory, retest=retest)
    rows = {row["seed"]: row for row in _in_workers(check, order, workers)}
    return [rows[seed] for seed in order]


def _verify_seed(
    scene: Scene,
    seed: int,
    *,
    robot: RobotModel | None,
    rule: int,
    directory: Path | None,
    retest: Retest | None,
) -> dict[str, Any]:
    """:func:`verify`'s row of one seed."""
    entry = lookup(scene, seed, robot, rule=rule, directory=directory)
    if entry is None:
        reason = no_trial(scene, seed, robot, rule=rule, directory=directory)
        return {"seed": seed, "in_bank": False, **({} if reason is None else {"no_trial": reason})}
    trial = make_trial(scene, seed, robot=robot, draw=entry)
    deviation = float(np.max(np.linalg.norm(trial.world.rope_points() - np.asarray(entry["rope"]), axis=1)))
    row: dict[str, Any] = {"seed": seed, "in_bank": True, "attempt": entry["attempt"], "deviation_m": deviation}
    if retest is not None:
        trial.world.restore(trial.initial)
        reason = retest(scene, seed, trial.world)
        row["accepted"] = True if reason is None else reason
    return row


def _write(path: Path, data: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(data, indent=1, sort_keys=True) + "\n")


__all__ = [
    "BANK_DIR",
    "Retest",
    "SeedResult",
    "bank_file",
    "bank_key",
    "bank_path",
    "banked_seeds",
    "banked_trial",
    "build",
    "find",
    "lookup",
    "no_trial",
    "read_bank",
    "verify",
]
