"""What a trial did, as a JSON-ready record: :class:`TrialRecord` and the helpers that fill it."""

from __future__ import annotations

import copy
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

from ropeplan.files import write_atomic
from ropeplan.topology import GLSignature

if TYPE_CHECKING:
    from ropeplan.planning.plan_grasp import GraspPlan
    from ropeplan.sim.world import World


Elements = list[list[int]]
"""A G_L-signature as a record stores it: its elements, each a list of linking numbers (:func:`elements_of`)."""


class Milestone(TypedDict):
    """A threading subgoal reached (a record's ``milestones``): the iteration, the subgoal's index and fixture, how it
    was reached (``"signature reached"``, ``"hand-over after penetration"``, ...) and the live signature then."""

    iteration: int
    subgoal: int
    fixture: str
    how: str
    signature: Elements


Event = TypedDict(
    "Event",
    {
        "iteration": int,
        "what": str,
        "distance": float,
        "keep": float,
        "hand_over": float,
        "from": Elements,
        "to": Elements,
    },
    total=False,
)
"""What else changed a trial's course (a record's ``events``): always the ``iteration`` and ``what`` happened (a
reach move; ``"signature changed by motion"`` with the signatures ``from`` and ``to``; a subgoal lost, ``to`` the
signature it fell back to; the goal look-ahead's final distances ``keep`` and ``hand_over``; a reach move's
``distance``)."""


class CandidateSummary(TypedDict):
    """One candidate of a PlanGrasp call, as a record keeps it (:func:`regrasp_summary`)."""

    strategy: dict[str, str]
    locs: dict[str, float | None]
    handover: bool
    status: str
    reason: str
    cost: float | None
    terms: dict[str, float | None]
    signature: Elements | None
    chosen: bool


class RegraspSummary(TypedDict):
    """What one PlanGrasp call did, as a record keeps it (a record's ``regrasps``; :func:`regrasp_summary`)."""

    iteration: int
    candidates: int
    outcomes: dict[str, int]
    best_cost: float | None
    best_signature: Elements | None
    results: list[CandidateSummary]


def elements_of(signature: GLSignature) -> list[list[int]]:
    """A signature's elements as JSON-ready lists (how trial records store signatures)."""
    return [list(e) for e in signature.elements]


class TrialEnd(StrEnum):
    """How a trial ended: a record's ``end`` (its ``reason`` says the same in words, with the details: the
    instability, the fixtures threaded, the crash's last line).

    A trial's own loop ends it with ``REACHED`` (the only success), ``BUDGET_SPENT`` (the protocol's simulated
    seconds, :mod:`ropeplan.tasks.protocol`), ``ITERATION_LIMIT`` or ``UNSTABLE``; the
    benchmark's runner records ``NO_TRIAL`` (the seed gives no valid trial, for any method), ``TIMED_OUT`` and
    ``CRASHED`` for a trial that produced no record of its own.
    """

    REACHED = "reached"
    BUDGET_SPENT = "budget spent"
    ITERATION_LIMIT = "iteration limit"
    UNSTABLE = "unstable"
    NO_TRIAL = "no valid trial"
    TIMED_OUT = "timed out"
    CRASHED = "crashed"

    @classmethod
    def of(cls, record: dict[str, Any]) -> TrialEnd | None:
        """The end of a record (a JSON object): its ``end``; for a record written before ``end`` existed, the
        member its ``reason`` starts with (they began with the member's words then too); None for a trial still
        running or a reason that names none."""
        stored = record.get("end")
        if stored:
            return cls(stored)
        reason = str(record.get("reason", ""))
        return next((e for e in cls if reason.startswith(e.value)), None)


def is_infrastructure(record: dict[str, Any]) -> bool:
    """Whether a record (a JSON object) is of a trial the harness ended, not its method: it timed out, its process
    was killed or could not run the method (``"infrastructure": true``). Such a record says nothing about the
    method: the tables leave it out and count it apart, and a resumed benchmark runs its trial again."""
    return record.get("infrastructure") is True or record.get("end") == TrialEnd.TIMED_OUT.value


SCHEMA_VERSION = 6
"""The version of :class:`TrialRecord`'s layout. 6: a PlanGrasp candidate's ``cost`` and cost terms are ``null`` where
they are not finite (a candidate that was not simulated), so that a record is strict JSON. 5: Threading's
``disc_cooldown`` (the signature methods') and ``tool_distance`` (Wang et al.'s) in ``config["method"]``, not the
protocol. 4: ``config["method"]`` holds only what its method decides (its policy's configuration: a TAMP method's
``horizon``, none of the signature methods' settings). 3: the protocol's look-ahead settings in
``config["protocol"]["loop"]["lookahead"]`` (``weight``, ``mppi``), none among PlanGrasp's. 2: ``config["protocol"]``
apart from ``config["method"]``, the provenance (``config["provenance"]``: revision, machine, software) and the CPU and
controller seconds. A record without ``schema_version`` is of version 1 (the loop's settings in
``config["point_reaching"]`` or ``config["threading"]``, no protocol), which no migration reaches: its trials ran under
no shared protocol."""


def _lookahead_apart(record: dict[str, Any]) -> None:
    """2 -> 3: PlanGrasp's ``tamp_weight`` and ``tamp_mppi`` become the protocol's ``lookahead``; its
    ``tamp_horizon`` and ``tamp_fixture`` (0 and None in every protocol: a TAMP method's horizon is its own) go."""
    loop = ((record.get("config") or {}).get("protocol") or {}).get("loop")
    plan = loop.get("plan_grasp") if isinstance(loop, dict) else None
    if isinstance(loop, dict) and isinstance(plan, dict) and "tamp_mppi" in plan:
        weight, mppi = plan.pop("tamp_weight", 20.0), plan.pop("tamp_mppi", None)
        plan.pop("tamp_horizon", None)
        plan.pop("tamp_fixture", None)
        loop["lookahead"] = {"weight": weight, "mppi": mppi}


_SIGNATURE_ONLY = (
    "always_blocklist",
    "blocklist_rule",
    "near_goal",
    "hanging",
    "one_grasp_classes",
    "unlinked_open",
    "reach_moves",
    "reach_gain",
    "reach_attempts",
    "reach_cost",
    "relink_cost",
)
_SIGNATURE_THREADING_ONLY = ("tip_slack", "final_handover", "goal_lookahead")


def _own_settings(record: dict[str, Any]) -> None:
    """3 -> 4: ``config["method"]`` keeps only the settings its method's policy reads. Layout 3 stored every
    method of an algorithm with one configuration of all their settings, told apart by flags: of Alg. 1
    ``use_signature`` (False: ``no-signature``) and ``tamp_horizon`` (above 0: a TAMP method, whose ``horizon`` it
    is), of Alg. 2 ``planner`` (``"signature"``, ``"wang"``, ``"tamp"``) with ``tamp_horizon`` and
    ``lookahead_noise``. The flags go, and with them the settings of the other methods; a plug-in's own settings
    (Alg. 1) and any a registered method adds (``topology_*``) stay."""
    config = record.get("config") or {}
    method = config.get("method")
    if not isinstance(method, dict):
        return
    if record.get("task") == "threading":
        horizon = method.pop("tamp_horizon", 0) or 0
        planner = method.pop("planner", "signature")
        noise = method.pop("lookahead_noise", None)
        if planner != "signature" or "spec" in method:
            for key in _SIGNATURE_THREADING_ONLY:
                method.pop(key, None)
        if planner == "tamp":
            method.update(horizon=horizon, lookahead_noise=noise)
        return
    if "spec" in method:  # a plug-in's settings are its own already
        return
    horizon = method.pop("tamp_horizon", 0) or 0
    signature = method.pop("use_signature", True)
    if horizon or not signature:
        for key in _SIGNATURE_ONLY:
            method.pop(key, None)
    if horizon:
        method["horizon"] = horizon


def _threading_settings_to_methods(record: dict[str, Any]) -> None:
    """4 -> 5: the Threading protocol's ``disc_cooldown`` and ``wang_tool_distance`` go to the methods that read
    them: ``disc_cooldown`` to a signature method's configuration (it has ``tip_slack``), ``tool_distance`` to
    ``wang``'s; the other methods read neither."""
    if record.get("task") != "threading":
        return
    config = record.get("config") or {}
    loop = (config.get("protocol") or {}).get("loop")
    method = config.get("method")
    if not isinstance(loop, dict) or "disc_cooldown" not in loop:
        return
    cooldown, distance = loop.pop("disc_cooldown"), loop.pop("wang_tool_distance", 0.08)
    if not isinstance(method, dict) or "spec" in method:
        return
    if "tip_slack" in method:
        method["disc_cooldown"] = cooldown
    elif record.get("method") == "wang":
        method["tool_distance"] = distance


def _finite_costs(record: dict[str, Any]) -> None:
    """5 -> 6: a PlanGrasp candidate's cost and cost terms that are not finite (``Infinity``, ``NaN``) become
    ``None``."""
    for regrasp in record.get("regrasps") or ():
        for result in (regrasp.get("results") or ()) if isinstance(regrasp, dict) else ():
            if not isinstance(result, dict):
                continue
            if isinstance(result.get("cost"), float):
                result["cost"] = _finite(result["cost"])
            terms = result.get("terms")
            if isinstance(terms, dict):
                for k, v in terms.items():
                    if isinstance(v, float):
                        terms[k] = _finite(v)


def _finite(value: float) -> float | None:
    """``value`` as a float, or None where it is not finite (JSON has no infinity)."""
    value = float(value)
    return value if math.isfinite(value) else None


MIGRATIONS: dict[int, Callable[[dict[str, Any]], None]] = {
    2: _lookahead_apart,
    3: _own_settings,
    4: _threading_settings_to_methods,
    5: _finite_costs,
}
"""Per layout version v, the function that turns a record of version v into one of v + 1 (in place)."""


def migrate(record: dict[str, Any]) -> dict[str, Any]:
    """``record`` (a JSON object) in this installation's layout (:data:`SCHEMA_VERSION`): a copy, each migration from
    its version on applied in turn; a record already of this layout, or of one no migration reaches (version 1), is
    returned as it is."""
    version = record.get("schema_version", 1)
    if not isinstance(version, int) or version not in MIGRATIONS:
        return record
    out = copy.deepcopy(record)
    while version in MIGRATIONS:
        MIGRATIONS[version](out)
        version += 1
    out["schema_version"] = version
    return out


def iteration_limit(scene_limit: int, max_iterations: int | None, budget_s: float | None) -> int:
    """The iterations a loop may run: ``max_iterations`` when given; else the scene's limit when there is no budget
    in simulated seconds, and no limit of its own when there is one (the budget ends the trial: every control
    step takes simulated time)."""
    if max_iterations is not None:
        return max_iterations
    return scene_limit if budget_s is None else 10**9


def budget_spent(spent_s: float, budget_s: float | None) -> bool:
    """Whether ``spent_s`` simulated seconds of the controller use up ``budget_s`` (None: no budget); to a
    microsecond, so that a budget of whole control steps is not missed by floating-point sums."""
    return budget_s is not None and spent_s >= budget_s - 1e-6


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
    candidate workers' seconds included); ``controller_time_s`` the simulated seconds the protocol's budget counts
    (:mod:`ropeplan.tasks.protocol`); ``cpu_time_s`` the CPU seconds of the trial's process and all its workers
    (filled by :func:`~ropeplan.tasks.experiment.run_experiment`); ``end`` how it ended (a :class:`TrialEnd` value,
    set with :meth:`finish`) and ``reason`` the same in words; ``trajectory`` the file of the trial's states
    (:mod:`ropeplan.tasks.trajectory`), relative to the record's directory, or "" when none was kept.
    """

    task: str
    method: str
    seed: int
    success: bool = False
    reason: str = ""
    end: str = ""
    iterations: int = 0
    sim_time_s: float = 0.0
    controller_time_s: float = 0.0
    wall_time_s: float = 0.0
    cpu_time_s: float = 0.0
    planning_times_s: list[float] = field(default_factory=list)
    mpc_times_s: list[float] = field(default_factory=list)
    grasps: list[dict[str, float | None]] = field(default_factory=list)
    signatures: list[list[list[int]]] = field(default_factory=list)
    blocklist: list[list[list[int]]] = field(default_factory=list)
    blocklist_grasps: list[dict[str, Any]] = field(default_factory=list)
    distances: list[float] = field(default_factory=list)
    regrasps: list[RegraspSummary] = field(default_factory=list)
    milestones: list[Milestone] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    phase_times_s: dict[str, float] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    trajectory: str = ""
    schema_version: int = SCHEMA_VERSION

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def start(cls, world: World, method: str, seed: int) -> TrialRecord:
        """A record of a trial about to run on ``world``: its start grasps and signature."""
        record = cls(task=world.scene.name, method=method, seed=seed)
        record.grasps.append(dict(world.grasp_locs()))
        record.signatures.append(elements_of(world.signature()))
        return record

    def finish(self, end: TrialEnd, detail: str = "") -> None:
        """End the trial: ``end``, success exactly when it is :attr:`TrialEnd.REACHED`, and the reason in words
        (the end's, followed by ``detail``: e.g. ``"unstable: qacc"``, ``"iteration limit (2 of 3 ...)"``)."""
        self.end = TrialEnd(end).value
        self.success = end is TrialEnd.REACHED
        self.reason = f"{end.value}{detail}"

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrialRecord:
        """A record from its JSON object, losslessly (:meth:`to_dict`'s inverse); one written before ``end``
        existed, without the key, gets it from :meth:`TrialEnd.of`."""
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"trial record: unknown keys {sorted(unknown)}")
        if "end" not in data:
            end = TrialEnd.of(data)
            data = {**data, "end": "" if end is None else end.value}
        if "schema_version" not in data:
            data = {**data, "schema_version": 1}
        return cls(**data)


class RecordNotWritten(OSError):
    """A finished trial's record could not be written where asked; it is in ``fallback`` instead (None: no file could
    be written anywhere, and the record was printed on stderr)."""

    def __init__(self, path: Path, fallback: Path | None, cause: OSError) -> None:
        where = f"the record is in {fallback}" if fallback is not None else "the record is printed above, on stderr"
        super().__init__(f"could not write {path} ({cause.strerror or cause}); {where}")
        self.path, self.fallback = path, fallback


def file_safe(name: str, *, limit: int = 60) -> str:
    """``name`` as a piece of a file name: letters, digits, ``-``, ``_`` and ``.`` kept, anything else (a plug-in
    spec's ``/`` and ``:``) as ``_``, at most ``limit`` characters."""
    safe = "".join(c if c.isascii() and (c.isalnum() or c in "-_.") else "_" for c in name)
    return safe.lstrip(".")[:limit] or "trial"


def keep_unsaved(text: str, stem: str) -> Path | None:
    """Write ``text`` to a new file ``ropeplan-unsaved-<stem>-*.json`` in the system's temporary directory (the stem
    made :func:`file_safe`) and return it; when even that fails, print ``text`` on stderr and return None."""
    try:
        fd, name = tempfile.mkstemp(prefix=f"ropeplan-unsaved-{file_safe(stem)}-", suffix=".json")
    except OSError:
        fd, name = -1, ""
    if fd >= 0:
        try:
            with os.fdopen(fd, "w") as fallback:
                fallback.write(text)
                fallback.flush()
                os.fsync(fallback.fileno())
            return Path(name)
        except OSError:
            Path(name).unlink(missing_ok=True)
    print(text, file=sys.stderr, flush=True)
    return None


def save_record(record: TrialRecord | dict[str, Any], path: str | os.PathLike[str], stem: str = "trial") -> Path:
    """Write a finished trial's record (as JSON) to ``path`` atomically (a symbolic link there, the user's own name
    for the file, is followed) and return it; when that fails (the directory went away, the disk is full), keep it
    with :func:`keep_unsaved` and raise :class:`RecordNotWritten` naming where: a finished record is never lost, and
    the file at ``path`` is left as it was."""
    data = record.to_dict() if isinstance(record, TrialRecord) else record
    text = json.dumps(data, indent=2, default=str)
    target = Path(path)
    try:
        write_atomic(target, text, follow=True)
    except OSError as exc:
        raise RecordNotWritten(target, keep_unsaved(text, stem), exc) from None
    return target


def regrasp_summary(iteration: int, plan: GraspPlan) -> RegraspSummary:
    """What a PlanGrasp call did, for the trial record: candidates, their outcomes by kind, the best cost, and each
    candidate (``results``: the strategy and locs of each gripper, its status, reason, cost and cost terms, its
    signature when simulated, and whether it was chosen)."""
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
        "results": [
            {
                "strategy": {g: s.value for g, s in r.candidate.strategy.items()},
                "locs": dict(r.candidate.locs),
                "handover": r.candidate.handover,
                "status": r.status.value,
                "reason": r.outcome,
                "cost": _finite(r.cost),
                "terms": {str(k): _finite(v) for k, v in r.terms.items()},
                "signature": None if r.signature is None else elements_of(r.signature),
                "chosen": r is plan.best,
            }
            for r in plan.results
        ],
    }


__all__ = [
    "MIGRATIONS",
    "SCHEMA_VERSION",
    "CandidateSummary",
    "Elements",
    "Event",
    "Milestone",
    "RecordNotWritten",
    "RegraspSummary",
    "TrialEnd",
    "TrialRecord",
    "budget_spent",
    "elements_of",
    "file_safe",
    "is_infrastructure",
    "iteration_limit",
    "keep_unsaved",
    "migrate",
    "regrasp_summary",
    "save_record",
]
