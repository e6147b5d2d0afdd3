"""The tasks and their methods by name, as the command line and the benchmark runner use them."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from ropeplan.sim.scene_file import FILE_TASKS
from ropeplan.sim.world import World
from ropeplan.tasks.point_reaching import METHODS, PointReachingConfig, TrialRecord, point_reaching
from ropeplan.tasks.threading import THREADING_METHODS, ThreadingConfig, threading

TASKS = ("pulling", "untangle", "threading")
ROBOTS = ("val", "openarm")
"""The robots a trial can run on: the paper's dual-arm Val (default) and OpenArm (``pip install
'ropeplan[openarm]'``)."""


def robot_model(name: str) -> Any:
    """The robot model for a name of :data:`ROBOTS` (None for Val, the worlds' default).

    Raises:
        ValueError: for an unknown name, or OpenArm's model package missing.
    """
    if name == "val":
        return None
    if name == "openarm":
        try:
            from ropeplan.sim.openarm import OpenArmRobot
        except ImportError as exc:
            raise ValueError(
                f"robot: OpenArm needs its model package ({exc}): pip install 'ropeplan[openarm]'"
            ) from None
        return OpenArmRobot()
    raise ValueError(f"robot: expected one of {list(ROBOTS)}, got {name!r}")


def methods_for(task: str) -> dict[str, Any]:
    """The methods of a task: Alg. 1's for Pulling and Untangle, Alg. 2's for Threading.

    Raises:
        ValueError: for an unknown task.
    """
    if task in ("pulling", "untangle", "point_reaching"):  # point_reaching: a scene file's task
        return METHODS
    if task == "threading":
        return THREADING_METHODS
    raise ValueError(f"task: unknown task {task!r}; known tasks are {list(TASKS)}")


def check_method(task: str, method: str) -> None:
    """Raise a ValueError naming the available methods when ``method`` is not one of ``task``'s."""
    known = methods_for(task)
    if method not in known:
        raise ValueError(f"method: {method!r} is not a method of {task}; available: {sorted(known)}")


def run_task(
    world: World,
    task: str,
    method: str,
    *,
    seed: int,
    max_iterations: int | None = None,
    on_iteration: Callable[[TrialRecord], None] | None = None,
) -> TrialRecord:
    """Run ``method`` on ``world`` (a trial of ``task``); the record's ``config`` holds the method and settings."""
    check_method(task, method)
    m = methods_for(task)[method]
    if task == "threading":
        tcfg = ThreadingConfig(max_iterations=max_iterations)
        record = threading(world, method=m, seed=seed, config=tcfg, on_iteration=on_iteration)
        settings = {"threading": dataclasses.asdict(tcfg)}
    else:
        pcfg = PointReachingConfig(max_iterations=max_iterations)
        record = point_reaching(world, method=m, seed=seed, config=pcfg, on_iteration=on_iteration)
        settings = {"point_reaching": dataclasses.asdict(pcfg)}
    record.config = {"method": dataclasses.asdict(m), **settings}
    return record


__all__ = ["FILE_TASKS", "ROBOTS", "TASKS", "check_method", "methods_for", "robot_model", "run_task"]
