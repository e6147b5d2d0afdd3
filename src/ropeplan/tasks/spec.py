"""One trial as data: task, method, seed, scene settings, iteration limit, robot and scene file.

:class:`TrialSpec` is what ``ropeplan run`` and :func:`ropeplan.tasks.experiment.run_experiment` run, what the
benchmark plans, resumes and hands to its worker processes, and what names a record's file. It is hashable (a
benchmark keys its records by spec) and imports nothing that simulates: what needs the registry of methods and
robots is checked by :meth:`TrialSpec.check`, which :func:`~ropeplan.tasks.experiment.run_experiment` calls.

Example:
    >>> spec = TrialSpec("untangle", "signature", 7, {"goal_radius": 0.05})
    >>> spec.path("results").as_posix()
    'results/untangle/signature/seed_7.json'
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from ropeplan.tasks.names import TASKS
from ropeplan.tasks.robots import DEFAULT_ROBOT
from ropeplan.validation import MAX_ITERATIONS, as_seed

if TYPE_CHECKING:
    from ropeplan.sim.scenes import Scene

SCENE_FILE_TASKS = ("point_reaching", "threading")
"""The tasks a scene file can name (:data:`ropeplan.sim.scene_file.FILE_TASKS`)."""


@dataclass(frozen=True)
class TrialSpec:
    """One trial: ``task`` with ``method`` on the trial generated from ``seed``.

    Attributes:
        task: ``"pulling"``, ``"untangle"`` or ``"threading"``; with ``scene_file``, the task the file names
            (``"point_reaching"`` or ``"threading"``).
        method: a registered method's name (:mod:`ropeplan.tasks.methods`) or a plug-in spec (``module:Class``,
            ``file.py:Class``).
        seed: the trial's seed (its start state, and every random choice of the run).
        scene_settings: scene setting -> JSON value, changing the task's scene beneath the protocol's trial settings
            (:func:`ropeplan.sim.configure_scene`), e.g. ``{"route_levels": [1]}``; a record keeps them in
            ``config["scene_settings"]``, and a result directory's records must all have been made with the same
            ones. Kept read-only.
        iterations: at most this many iterations (None: the protocol's budget and the scene's limit).
        robot: a robot of :mod:`ropeplan.tasks.robots` (``"val"``, the paper's, another registered name or a spec);
            a record of another robot says so in ``config["robot"]``.
        scene_file: a scene file (:func:`ropeplan.sim.scene_file.load_scene_file`) to read the scene from.

    Raises:
        ValueError: naming the field, for a task, seed, iteration limit or scene settings of the wrong kind
            (the method and robot are checked by :meth:`check`).
    """

    task: str
    method: str
    seed: int
    scene_settings: Mapping[str, Any] = field(default_factory=dict)
    iterations: int | None = None
    robot: str = DEFAULT_ROBOT
    scene_file: str | None = None

    def __post_init__(self) -> None:
        if self.scene_file is None and self.task not in TASKS:
            raise ValueError(f"task: expected one of {sorted(TASKS)}, got {self.task!r}")
        if self.scene_file is not None and self.task not in SCENE_FILE_TASKS:
            raise ValueError(f"task: a scene file's task is one of {list(SCENE_FILE_TASKS)}, got {self.task!r}")
        if not isinstance(self.method, str) or not self.method:
            raise ValueError(f"method: expected a method's name or a plug-in spec, got {self.method!r}")
        as_seed(self.seed)
        if self.iterations is not None and (
            isinstance(self.iterations, bool) or not isinstance(self.iterations, int) or self.iterations < 1
        ):
            raise ValueError(f"iterations: expected a positive integer or None, got {self.iterations!r}")
        if self.iterations is not None and self.iterations > MAX_ITERATIONS:
            raise ValueError(f"iterations: expected at most {MAX_ITERATIONS}, got {self.iterations!r}")
        if not isinstance(self.scene_settings, Mapping):
            raise ValueError(f"scene_settings: expected a mapping name -> value, got {self.scene_settings!r}")
        try:
            settings = {str(k): v for k, v in sorted(self.scene_settings.items())}
            json.dumps(settings, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"scene_settings: expected JSON values, got {dict(self.scene_settings)!r} ({exc})"
            ) from None
        object.__setattr__(self, "scene_settings", MappingProxyType(settings))

    def __hash__(self) -> int:
        settings = json.dumps(dict(self.scene_settings), sort_keys=True)
        return hash((self.task, self.method, self.seed, settings, self.iterations, self.robot, self.scene_file))

    @classmethod
    def with_settings(
        cls, task: str, method: str, seed: int, settings: Mapping[str, Any] | None = None, robot: str = DEFAULT_ROBOT
    ) -> TrialSpec:
        """A spec of ``task``, ``method`` and ``seed`` with the scene settings ``settings`` (None: none) on
        ``robot``."""
        return cls(task, method, seed, dict(settings or {}), robot=robot)

    @property
    def settings(self) -> dict[str, Any]:
        """The scene settings, as a dict (a copy)."""
        return dict(self.scene_settings)

    @property
    def label(self) -> str:
        """The method's name in records and directories (a plug-in's class ``name``; ``method`` is its spec)."""
        from ropeplan.tasks.registry import method_label

        return method_label(self.method)

    def path(self, out: str | Path) -> Path:
        """The file of this trial's record in the result directory ``out``: ``TASK/METHOD/seed_SEED.json``."""
        return Path(out) / self.task / self.label / f"seed_{self.seed}.json"

    def to_json(self) -> dict[str, Any]:
        """The spec as a JSON object (``TrialSpec(**spec.to_json())`` is the spec again); what a benchmark hands
        its worker processes."""
        out: dict[str, Any] = {
            "task": self.task,
            "method": self.method,
            "seed": self.seed,
            "scene_settings": self.settings,
            "iterations": self.iterations,
            "robot": self.robot,
        }
        if self.scene_file is not None:
            out["scene_file"] = self.scene_file
        return out

    def check(self) -> None:
        """Check what needs the registries (imported now): the method is one of the task's, or a plug-in that loads;
        the robot is registered or a valid spec.

        Raises:
            ValueError: naming the field and what is available.
        """
        from ropeplan.tasks.registry import check_method
        from ropeplan.tasks.robots import robot_entry

        check_method(self.task, self.method)
        robot_entry(self.robot)

    def make_scene(self) -> Scene:
        """The task's scene with the protocol's trial settings and then this spec's applied (a scene file's scene
        with this spec's settings).

        Raises:
            ValueError: for a bad scene setting or scene file.
        """
        from ropeplan.sim import configure_scene

        if self.scene_file is not None:
            from ropeplan.sim.scene_file import load_scene_file

            return configure_scene(load_scene_file(self.scene_file), self.settings)
        from ropeplan.tasks.protocol import task_scene

        return task_scene(self.task, self.settings)


__all__ = ["SCENE_FILE_TASKS", "TrialSpec"]
