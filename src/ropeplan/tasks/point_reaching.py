"""DOO point reaching with the G_L-signature (the paper's Algorithm 1) and its ablations, as method objects.

Each iteration runs one MPPI command towards the goal. When the trap detector fires (or nothing is grasped),
PlanGrasp samples and simulates grasp changes; if the best one cannot get meaningfully closer to the keypoint
(geodesic distance not below the current one by 0.025), the current signature is blocklisted and the same
candidates are re-scored (lines 8-12), and the chosen change is executed (its simulated end state becomes the
world's state: the deterministic simulator would reproduce it exactly). The trial succeeds when the keypoint is
inside the goal radius and fails at the iteration limit or on instability, with the reason recorded.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ropeplan.control import MPPI, GraspGoal, MPPIConfig, MujocoRollout, RolloutBackend, TrapConfig, TrapDetector
from ropeplan.control.costs import point_reaching_cost
from ropeplan.planning.candidate_pool import CandidatePool
from ropeplan.planning.ik import goal_reach
from ropeplan.planning.plan_grasp import Blocklist, GraspPlan, PlanGraspConfig, apply_blocklist_rule, plan_grasp
from ropeplan.sim.world import World
from ropeplan.timing import phase
from ropeplan.topology import GLSignature
from ropeplan.validation import check_fields


@dataclass(frozen=True)
class PointReachingMethod:
    """A method of the paper's Untangle/Pulling table.

    Attributes:
        name: ``"signature"`` (ropeplan's: the paper's method with whole-body grasp changes that bring a gripper
            nearer the keypoint, and the reach blocklist rule), ``"signature-paper"`` (the paper's rules exactly),
            ``"always-blocklist"``, ``"no-signature"``, ``"tamp5"``, ``"tamp50"``.
        use_signature: whether blocklisted signatures are penalised in the grasp cost.
        always_blocklist: blocklist the current signature at every regrasp, not only when no closer grasp exists.
        tamp_horizon: 0, or the TAMP baseline's look-ahead (TAMP5, TAMP50): each candidate is also run H MPPI steps
            and scored by its final keypoint distance; no signature terms.
        whole_body: grasp changes that one arm cannot make while the other holds the rope are planned with the torso
            and both arms (:class:`~ropeplan.planning.execution.ExecutionConfig`); False: one arm at a time, as the
            paper's planner.
        blocklist_rule: ``"paper"`` (the signature whatever grasps it), ``"per-grasp"`` (the signature together
            with the grippers that failed in it) or ``"reach"`` (the paper's, unless no grasping gripper can bring
            the keypoint to the goal: a trap that comes from the robot's reach, not from the rope, blocklists the
            signature only with the grippers that failed; :func:`~ropeplan.planning.ik.goal_reach`; so does a
            trap with the keypoint within ``near_goal`` goal radii of the goal); see
            :class:`~ropeplan.planning.blocklist.Blocklist` and docs/tasks.md.
        near_goal: for the reach rule, in goal radii (3: 12 cm on Untangle).
    """

    name: str = "signature"
    use_signature: bool = True
    always_blocklist: bool = False
    tamp_horizon: int = 0
    whole_body: bool = True
    blocklist_rule: str = "reach"
    near_goal: float = 3.0

    def __post_init__(self) -> None:
        if self.blocklist_rule not in BLOCKLIST_RULES:
            raise ValueError(f"blocklist_rule: expected one of {BLOCKLIST_RULES}, got {self.blocklist_rule!r}")
        check_fields(self, non_negative=("near_goal",))

    def blocklist(self) -> Blocklist:
        """An empty blocklist with this method's rule."""
        return Blocklist(per_grasp=self.blocklist_rule != "paper")


BLOCKLIST_RULES = ("paper", "per-grasp", "reach")
PAPER: dict[str, Any] = {"whole_body": False, "blocklist_rule": "paper"}
METHODS = {
    "signature": PointReachingMethod(),
    "signature-paper": PointReachingMethod("signature-paper", **PAPER),
    "always-blocklist": PointReachingMethod("always-blocklist", always_blocklist=True),
    "no-signature": PointReachingMethod("no-signature", use_signature=False),
    "tamp5": PointReachingMethod("tamp5", use_signature=False, tamp_horizon=5),
    "tamp50": PointReachingMethod("tamp50", use_signature=False, tamp_horizon=50),
}


@dataclass(frozen=True)
class PointReachingConfig:
    """Attributes: max_iterations (None: the scene's limit), improvement (how much closer, in loc, a new grasp must
    get to avoid blocklisting), planning_workers (processes simulating grasp candidates; 1 simulates them in the
    trial's own world; the count is part of the trial's random stream, since OMPL is seeded per worker, so it is a
    fixed 2 rather than the core count: the same seed gives the same trial on any machine), mppi, trap,
    plan_grasp."""

    max_iterations: int | None = None
    planning_workers: int = 2
    improvement: float = 0.025
    mppi: MPPIConfig = field(default_factory=MPPIConfig)
    trap: TrapConfig = field(default_factory=TrapConfig)
    plan_grasp: PlanGraspConfig = field(default_factory=PlanGraspConfig)

    def __post_init__(self) -> None:
        if self.max_iterations is not None:
            check_fields(self, counts=("max_iterations",))
        check_fields(self, non_negative=("improvement",), counts=("planning_workers",))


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


def point_reaching(
    world: World,
    *,
    method: PointReachingMethod,
    seed: int,
    config: PointReachingConfig | None = None,
    backend: RolloutBackend | None = None,
    on_iteration: Callable[[TrialRecord], None] | None = None,
    planning: bool = True,
) -> TrialRecord:
    """Algorithm 1 on ``world`` (advanced in place) towards its scene's goal; with ``planning=False``, MPPI alone
    with the grasps the world holds (no PlanGrasp call: the Untangle trap test, :mod:`ropeplan.tasks.acceptance`)."""
    cfg = config or PointReachingConfig()
    scene = world.scene
    goal = np.asarray(scene.goal_point, dtype=float)
    rng = np.random.default_rng(seed)
    record = TrialRecord.start(world, method.name, seed)
    mppi = MPPI.for_world(world, MPPIConfig(**{**cfg.mppi.__dict__, "seed": seed}))
    trap = TrapDetector(cfg.trap)
    blocklist = method.blocklist()
    held = GraspGoal(dict(world.grasp_locs()))
    own_backend = backend is None
    rollouts = backend or MujocoRollout()
    limit = scene.max_iterations if cfg.max_iterations is None else cfg.max_iterations
    workers = cfg.planning_workers
    pool = (
        CandidatePool(scene, world.robot_model, world.sim, workers=workers, seed=seed)
        if workers > 1 and planning
        else None
    )
    t_start, sim_start = time.perf_counter(), world.data.time
    trapped = False

    def cost_for(g: GraspGoal):
        return point_reaching_cost(
            goal_point=goal, keypoint_loc=scene.keypoint_loc, grippers=world.robot.grippers, grasp_goal=g
        )

    cost = cost_for(held)
    try:
        for itr in range(limit):
            record.iterations = itr
            distance = float(np.linalg.norm(world.keypoint() - goal))
            record.distances.append(distance)
            if distance < scene.goal_radius:
                record.success, record.reason = True, "reached"
                break
            if planning and (trapped or all(loc is None for loc in world.grasp_locs().values())):
                t0 = time.perf_counter()
                plan = _regrasp(world, method, blocklist, rng, cfg, pool)
                record.planning_times_s.append(time.perf_counter() - t0)
                record.blocklist = [elements_of(s) for s in blocklist]
                if blocklist.per_grasp:
                    record.blocklist_grasps = [
                        {"signature": elements_of(s), "grippers": None if g is None else list(g)}
                        for s, g in blocklist.entries()
                    ]
                record.regrasps.append(regrasp_summary(itr, plan))
                if plan.best is not None and plan.best.end is not None:
                    world.restore(plan.best.end)
                    held = GraspGoal(dict(world.grasp_locs()))
                    cost = cost_for(held)
                    record.grasps.append(dict(held.locs))
                    record.signatures.append(elements_of(world.signature()))
                    mppi.reset()
                # with no feasible change, as in the authors' code, MPPI goes on and the detector may fire again
                trap.reset()
                trapped = False
            t0 = time.perf_counter()
            command = mppi.command(world, cost, rollouts)
            record.mpc_times_s.append(time.perf_counter() - t0)
            with phase("physics"):
                stepped = world.control_step(command.ctrl, command.duration)
            if not stepped:
                record.reason = f"unstable: {world.instability}"
                break
            world.update_grasps()
            mppi.roll()
            trapped = trap.update(world.trap_state())
            if on_iteration is not None:
                on_iteration(record)
        else:
            record.iterations = limit
            record.reason = "iteration limit"
    finally:
        if own_backend:
            rollouts.close()
        if pool is not None:
            pool.close()
        record.sim_time_s = world.data.time - sim_start
        record.wall_time_s = time.perf_counter() - t_start
    return record


def regrasp_summary(iteration: int, plan: GraspPlan) -> dict[str, Any]:
    """What a PlanGrasp call did, for the trial record: candidates, their outcomes by kind, the best cost."""
    reasons: dict[str, int] = {}
    for r in plan.results:
        key = r.reason.split(" (")[0].split(":")[0]
        reasons[key] = reasons.get(key, 0) + 1
    return {
        "iteration": iteration,
        "candidates": len(plan.results),
        "outcomes": reasons,
        "best_cost": None if plan.best is None else plan.best.cost,
        "best_signature": None
        if plan.best is None or plan.best.signature is None
        else elements_of(plan.best.signature),
    }


def class_failed(world: World, *, goal: ArrayLike, radius: float, keypoint_loc: float, near_goal: float) -> bool:
    """The reach rule's question at a trap: did the signature class fail, or only the grasps in it?

    The class failed when the keypoint was held back short of the goal although the robot could reach it: the
    keypoint is further than ``near_goal`` goal radii from the goal, and some grasping gripper could bring it there
    (:func:`~ropeplan.planning.ik.goal_reach`). A trap within ``near_goal`` radii, or one where no grasp can reach the
    goal, is the grasps' failure: the class stays open to other grasps.
    """
    target = np.asarray(goal, dtype=float)
    if float(np.linalg.norm(world.keypoint() - target)) <= near_goal * radius:
        return False
    return goal_reach(world, target, keypoint_loc=keypoint_loc, radius=radius).reachable


def _regrasp(
    world: World,
    method: PointReachingMethod,
    blocklist: Blocklist,
    rng: np.random.Generator,
    cfg: PointReachingConfig,
    pool: CandidatePool | None,
) -> GraspPlan:
    """Alg. 1 lines 8-12."""
    scene = world.scene
    used = blocklist if method.use_signature else method.blocklist()
    current = world.signature()
    locs = world.grasp_locs()
    if method.always_blocklist and method.use_signature:
        blocklist.add(current, locs)
    plan_cfg = cfg.plan_grasp
    if method.tamp_horizon:
        plan_cfg = replace(plan_cfg, tamp_horizon=method.tamp_horizon)
    execution = replace(plan_cfg.execution, whole_body=method.whole_body, whole_body_closer_to=scene.keypoint_loc)
    plan_cfg = replace(plan_cfg, execution=execution)
    plan = plan_grasp(world, keypoint_loc=scene.keypoint_loc, blocklist=used, rng=rng, config=plan_cfg, pool=pool)
    if method.use_signature and not method.always_blocklist:

        def whole_class() -> bool:
            return class_failed(
                world,
                goal=scene.goal_point,
                radius=scene.goal_radius,
                keypoint_loc=scene.keypoint_loc,
                near_goal=method.near_goal,
            )

        plan = apply_blocklist_rule(
            plan,
            current=current,
            current_locs=locs,
            keypoint_loc=scene.keypoint_loc,
            blocklist=blocklist,
            weights=cfg.plan_grasp.weights,
            improvement=cfg.improvement,
            whole_class=whole_class if method.blocklist_rule == "reach" else None,
        )
    return plan
