"""One benchmark trial: task, method, seed and scene settings, as the runner, its workers and a resumed
benchmark's compatibility check see it."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ropeplan.tasks.robots import DEFAULT_ROBOT
from ropeplan.validation import MAX_SEED, SEED_RANGE


@dataclass(frozen=True)
class TrialSpec:
    """One trial to run.

    Attributes:
        scene: scene settings that differ from the task's defaults, as ``(name, JSON value)`` pairs (see
            :func:`ropeplan.sim.configure_scene`), e.g. ``(("route_levels", "[1]"),)``; a record keeps them in
            ``config["scene_settings"]``, and a directory's records must all have been made with the same ones.
        robot: a robot of :mod:`ropeplan.tasks.robots` (``"val"``, the paper's, or another name or spec); a record
            of another robot says so in ``config["robot"]``, and a directory's records must all have been made with
            the same one.
    """

    task: str
    method: str
    seed: int
    scene: tuple[tuple[str, str], ...] = ()
    robot: str = DEFAULT_ROBOT

    @classmethod
    def with_settings(
        cls, task: str, method: str, seed: int, settings: dict[str, Any] | None = None, robot: str = DEFAULT_ROBOT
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


def parse_seeds(text: str, option: str = "--seeds") -> range:
    """The seeds ``"N-M"`` names (N to M, both included) or ``"N"`` (N alone). A seed reaches OMPL, whose seed is an
    unsigned 64-bit integer, as seed + 1 in a trial's process and as seed * 1000 + k + 1 in candidate worker k,
    hence the bound :data:`~ropeplan.validation.MAX_SEED`.

    Raises:
        ValueError: naming ``option``, for text of another form, an empty range or a seed above
            :data:`~ropeplan.validation.MAX_SEED`.
    """
    lo, _, hi = str(text).partition("-")
    try:
        seeds = range(int(lo), int(hi or lo) + 1)
    except ValueError:
        raise ValueError(f"{option}: expected N or N-M, got {text!r}") from None
    if not seeds:
        raise ValueError(f"{option}: {text!r} is an empty range (expected N-M with N <= M)")
    if seeds[-1] > MAX_SEED:
        raise ValueError(f"{option} {text}: expected seeds in {SEED_RANGE}, got up to {seeds[-1]}")
    return seeds


__all__ = ["TrialSpec", "parse_seeds"]
