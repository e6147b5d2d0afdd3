"""One benchmark trial: task, method, seed and scene settings, as the runner, its workers and a resumed
benchmark's compatibility check see it."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class TrialSpec:
    """One trial to run.

    Attributes:
        scene: scene settings that differ from the task's defaults, as ``(name, JSON value)`` pairs (see
            :func:`ropeplan.sim.configure_scene`), e.g. ``(("route_levels", "[1]"),)``; a record keeps them in
            ``config["scene_settings"]``, and a directory's records must all have been made with the same ones.
        robot: ``"val"`` (the paper's) or ``"openarm"``; a record of another robot says so in ``config["robot"]``,
            and a directory's records must all have been made with the same one.
    """

    task: str
    method: str
    seed: int
    scene: tuple[tuple[str, str], ...] = ()
    robot: str = "val"

    @classmethod
    def with_settings(
        cls, task: str, method: str, seed: int, settings: dict[str, Any] | None = None, robot: str = "val"
    ) -> TrialSpec:
        """A spec whose scene settings are given as a dict of values."""
        pairs = tuple(sorted((k, json.dumps(v)) for k, v in (settings or {}).items()))
        return cls(task, method, seed, pairs, robot)

    @property
    def settings(self) -> dict[str, Any]:
        """The scene settings as a dict of (JSON) values."""
        return {k: json.loads(v) for k, v in self.scene}

    @property
    def label(self) -> str:
        """The method's name in records and directories (a plug-in's class ``name``; ``method`` is its spec)."""
        from ropeplan.tasks.registry import method_label

        return method_label(self.method)

    def path(self, out: Path) -> Path:
        return Path(out) / self.task / self.label / f"seed_{self.seed}.json"


__all__ = ["TrialSpec"]
