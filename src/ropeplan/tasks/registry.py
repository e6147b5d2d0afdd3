"""The tasks and their methods by name, as the command line and the benchmark runner use them."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from ropeplan.sim.scene_file import FILE_TASKS
from ropeplan.sim.world import World
from ropeplan.tasks.methods import Algorithm, algorithm_of
from ropeplan.tasks.names import POLICY_TASKS, TASKS
from ropeplan.tasks.point_reaching import PointReachingMethod, methods_of, point_reaching
from ropeplan.tasks.policies.base import RegraspPolicy
from ropeplan.tasks.policies.plugins import is_plugin_spec, load_policy, make_policy
from ropeplan.tasks.policies.threading_base import ThreadingPolicy
from ropeplan.tasks.protocol import TaskProtocol, protocol_for
from ropeplan.tasks.record import TrialRecord
from ropeplan.tasks.recording import Recorder, recording
from ropeplan.tasks.robots import robot_model, robot_names
from ropeplan.tasks.threading import ThreadingConfig, ThreadingMethod, threading, threading_methods


def methods_for(task: str) -> dict[str, Any]:
    """The registered methods of a task (:mod:`ropeplan.tasks.methods`), configured: Alg. 1's for Pulling,
    Untangle and a scene file's point reaching, Alg. 2's for Threading.

    Raises:
        ValueError: for an unknown task.
    """
    if algorithm_of(task) is Algorithm.THREADING:
        return dict(threading_methods())
    return dict(methods_of(task))


def check_method(task: str, method: str) -> None:
    """Raise a ValueError naming the available methods when ``method`` is not one of ``task``'s, or, for a plug-in
    spec (``module:Class``, ``file.py:Class``; :mod:`ropeplan.tasks.policies.plugins`), when it cannot be loaded,
    ``task`` takes no plug-ins, or its name is a built-in method's."""
    known = methods_for(task)
    if is_plugin_spec(method):
        if task not in POLICY_TASKS:
            raise ValueError(f"method: {method!r}: plug-in methods run on {list(POLICY_TASKS)}, not {task}")
        cls = load_policy(method)
        base = ThreadingPolicy if task == "threading" else RegraspPolicy
        if not issubclass(cls, base):
            raise ValueError(
                f"method: {method!r}: the methods of {task} are ropeplan.tasks.policies.{base.__name__} "
                f"subclasses, {cls.__name__} is not"
            )
        name = cls.name
        if name in known:
            raise ValueError(f"method: {method!r} is named {name!r}, the name of a built-in method; rename it")
        return
    if method not in known:
        raise ValueError(f"method: {method!r} is not a method of {task}; available: {sorted(known)}")


def method_label(method: str) -> str:
    """The name a method's records, tables and result directories carry: a built-in method's own, a plug-in's
    class ``name``."""
    return load_policy(method).name if is_plugin_spec(method) else method


def method_config(task: str, method: str) -> dict[str, Any]:
    """The configuration of ``method`` as a record stores it (``config["method"]``): a built-in method's settings;
    a plug-in's :meth:`~ropeplan.tasks.policies.RegraspPolicy.config` and its ``spec``.

    Raises:
        ValueError: as :func:`check_method`.
    """
    check_method(task, method)
    if is_plugin_spec(method):
        return {**make_policy(method).config(), "spec": method}
    return dataclasses.asdict(methods_for(task)[method])


def run_task(
    world: World,
    task: str,
    method: str,
    *,
    seed: int,
    max_iterations: int | None = None,
    on_iteration: Callable[[TrialRecord], None] | None = None,
    recorder: Recorder | None = None,
    protocol: TaskProtocol | None = None,
) -> TrialRecord:
    """Run ``method`` on ``world`` (a trial of ``task``) under ``protocol`` (None: the task's,
    :func:`~ropeplan.tasks.protocol.protocol_for`), at most ``max_iterations`` iterations when given; the record's
    ``config`` holds the protocol and the method apart. With a ``recorder`` (:mod:`ropeplan.tasks.recording`),
    PlanGrasp also records the states of each candidate's motion (its ``motion_frames`` in the record), so that the
    executed grasp changes are shown."""
    check_method(task, method)
    protocol = (protocol or protocol_for(task)).with_limits(max_iterations=max_iterations)
    if protocol.task != task:
        raise ValueError(f"protocol: the {protocol.task} protocol cannot run a {task} trial")
    loop = dataclasses.replace(protocol.loop, plan_grasp=recording(protocol.loop.plan_grasp, recorder))
    chosen = make_policy(method) if is_plugin_spec(method) else methods_for(task)[method]
    if isinstance(loop, ThreadingConfig):
        assert not isinstance(chosen, (RegraspPolicy, PointReachingMethod))  # check_method refused Alg. 1's here
        record = threading(world, method=chosen, seed=seed, config=loop, on_iteration=on_iteration, recorder=recorder)
    else:
        assert not isinstance(chosen, (ThreadingPolicy, ThreadingMethod))  # check_method refused Alg. 2's here
        record = point_reaching(
            world, method=chosen, seed=seed, config=loop, on_iteration=on_iteration, recorder=recorder
        )
    record.config = {"protocol": protocol.to_dict(), "method": method_config(task, method)}
    return record


__all__ = [
    "FILE_TASKS",
    "POLICY_TASKS",
    "TASKS",
    "check_method",
    "method_config",
    "method_label",
    "methods_for",
    "robot_model",
    "robot_names",
    "run_task",
]
