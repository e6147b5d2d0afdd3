"""What a trial did, as a JSON-ready record: :class:`TrialRecord` and the helpers that fill it."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Any

from ropeplan.topology import GLSignature

if TYPE_CHECKING:
    from ropeplan.planning.plan_grasp import GraspPlan
    from ropeplan.sim.world import World


def elements_of(signature: GLSignature) -> list[list[int]]:
    """A signature's elements as JSON-ready lists (how trial records store signatures)."""
    return [list(e) for e in signature.elements]


@dataclass
class TrialRecord:
    """What happened in a trial (JSON-ready with :meth:`to_dict`).

    ``grasps`` and ``signatures`` hold the start and each executed grasp change; ``blocklist`` the blocklisted
    signatures and, for a per-grasp blocklist, ``blocklist_grasps`` each entry with the grippers it holds for (None:
    whatever grasps it);
    ``distances`` the keypoint's distance to the target at each iteration; ``regrasps`` a summary of each PlanGrasp
    call; ``milestones`` the threading subgoals reached (iteration, fixture, how); ``events`` what else changed the
    course of a trial (a signature change without a grasp change, a subgoal lost); ``phase_times_s`` the seconds
    of work per phase (:mod:`ropeplan.timing`; filled by :func:`ropeplan.tasks.experiment.run_experiment`, the
    candidate workers' seconds included).
    """

    task: str
    method: str
    seed: int
    success: bool = False
    reason: str = ""
    iterations: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    planning_times_s: list[float] = field(default_factory=list)
    mpc_times_s: list[float] = field(default_factory=list)
    grasps: list[dict[str, float | None]] = field(default_factory=list)
    signatures: list[list[list[int]]] = field(default_factory=list)
    blocklist: list[list[list[int]]] = field(default_factory=list)
    blocklist_grasps: list[dict[str, Any]] = field(default_factory=list)
    distances: list[float] = field(default_factory=list)
    regrasps: list[dict[str, Any]] = field(default_factory=list)
    milestones: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    phase_times_s: dict[str, float] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def start(cls, world: World, method: str, seed: int) -> TrialRecord:
        """A record of a trial about to run on ``world``: its start grasps and signature."""
        record = cls(task=world.scene.name, method=method, seed=seed)
        record.grasps.append(dict(world.grasp_locs()))
        record.signatures.append(elements_of(world.signature()))
        return record

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrialRecord:
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"trial record: unknown keys {sorted(unknown)}")
        return cls(**data)


def regrasp_summary(iteration: int, plan: GraspPlan) -> dict[str, Any]:
    """What a PlanGrasp call did, for the trial record: candidates, their outcomes by kind, the best cost."""
    reasons: dict[str, int] = {}
    for r in plan.results:
        reasons[r.outcome] = reasons.get(r.outcome, 0) + 1
    return {
        "iteration": iteration,
        "candidates": len(plan.results),
        "outcomes": reasons,
        "best_cost": None if plan.best is None else plan.best.cost,
        "best_signature": None
        if plan.best is None or plan.best.signature is None
        else elements_of(plan.best.signature),
    }


__all__ = ["TrialRecord", "elements_of", "regrasp_summary"]
