"""The G_L-signature methods: of Alg. 1, the paper's (``signature-paper``), ropeplan's (``signature``) and the
Always-Blocklist ablation (:class:`SignaturePolicy`); of Alg. 2, the paper's and ropeplan's
(:class:`SignatureThreading`).

At a trap, the current signature goes into the blocklist B when no grasp change gets meaningfully closer to the
keypoint (lines 8-12 of Alg. 1: the best candidate's geodesic distance is not below the current one by 0.025; the
same candidates are then re-scored, not re-simulated), and every candidate whose signature is in B costs 100 more.
Always-Blocklist adds the current signature to B at every trap, before planning.

ropeplan's rule (``blocklist_rule="reach"``) differs from the paper's in what B holds: the signature *with the
grippers that failed in it*, unless the class itself failed (:func:`class_failed`). After a regrasp into the
untangled class with a gripper that cannot then bring the tip to the goal, the paper's rule blocklists the untangled
class itself and forces the planner back into the tangled one; ropeplan's keeps it open to the other gripper.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.planning.blocklist import Blocklist
from ropeplan.planning.execution import reach_towards
from ropeplan.planning.failures import Failure, FailureKind
from ropeplan.planning.grasp_cost import CandidateResult, GraspCostWeights, geodesic
from ropeplan.planning.ik import goal_reach
from ropeplan.planning.plan_grasp import GraspPlan, PlanGraspConfig, signature_distance
from ropeplan.planning.simulate import MotionFrames
from ropeplan.planning.strategies import GraspCandidate, Strategy
from ropeplan.sim.world import Snapshot, World
from ropeplan.tasks.policies.base import BuiltinPolicy, PointReachingMethod, TrapContext
from ropeplan.tasks.policies.threading_base import ThreadingEpisode, ThreadingMethod, ThreadingPolicy
from ropeplan.topology import GLSignature
from ropeplan.validation import check_fields

BLOCKLIST_RULES = ("paper", "per-grasp", "reach")
"""The blocklist rules of :class:`SignatureMethod`."""


@dataclass(frozen=True)
class SignatureMethod(PointReachingMethod):
    """What an Alg. 1 signature method decides (``signature``, ``signature-paper``, ``always-blocklist``), beside
    its name and arm planner (:class:`~ropeplan.tasks.policies.base.PointReachingMethod`).

    Attributes:
        always_blocklist: blocklist the current signature at every trap, not only when no closer grasp exists
            (Always-Blocklist).
        blocklist_rule: ``"paper"`` (the signature whatever grasps it), ``"per-grasp"`` (the signature together
            with the grippers that failed in it) or ``"reach"`` (the paper's, unless no grasping gripper can bring
            the keypoint to the goal: a trap that comes from the robot's reach, not from the rope, blocklists the
            signature only with the grippers that failed; :func:`~ropeplan.planning.ik.goal_reach`; so does a
            trap with the keypoint within ``near_goal`` goal radii of the goal); see
            :class:`~ropeplan.planning.blocklist.Blocklist` and docs/tasks.md.
        near_goal: for the reach rule, in goal radii (3: 12 cm on Untangle).
        hanging: for the reach rule, a grasp can bring the keypoint to the goal only if its tool reaches the point
            its rope would hang from, the rope's length between grasp and keypoint above the goal
            (:func:`~ropeplan.planning.ik.goal_reach` with ``hanging=True``; ``signature``'s); False: if its tool
            gets within that length of the goal, which every grasp far from the keypoint does (docs/tasks.md).
        one_grasp_classes: for the reach rule, only a trap with one gripper holding the rope can fail the class; with
            two, the grasps may be what holds the keypoint back (one arm cannot follow the other), so the
            signature is blocklisted with those grippers only (``signature``'s); False: as with one (docs/tasks.md).
        unlinked_open: for the reach rule, a class whose grasp loops link no obstacle loop (the untangled class) is
            never blocklisted for every grasp, only with the grippers that failed in it (``signature``'s); False: it
            can fail as any other class (docs/tasks.md).
        reach_moves: at a trap in a class whose grasp loops link no obstacle loop, with one gripper holding the
            rope, first try a planned motion of that gripper to where the keypoint would be at the goal
            (:func:`~ropeplan.planning.execution.reach_towards`: IK, OMPL, tracking, no grasp change), once per
            grasp; it is kept when the keypoint ends at least ``reach_gain`` m nearer the goal (``signature``'s;
            docs/tasks.md). False: the trap goes to PlanGrasp at once, as in the paper.
        reach_gain: m, see ``reach_moves``.
        reach_attempts: motions tried per reach move (each planned afresh by OMPL); the best is kept.
        reach_cost: added to the cost of every feasible candidate that ends in a class whose grasp loops link no
            obstacle loop while no gripper it leaves holding the rope could bring the keypoint to the goal
            (:func:`~ropeplan.planning.ik.goal_reach`, its ``hanging`` target; ``signature``'s: 30, the geodesic
            term of a whole rope length); 0: the paper's cost, which does not know which arm can reach the goal
            (docs/tasks.md).
        relink_cost: added to the cost of every feasible candidate whose signature links an obstacle loop that the
            trap's signature does not (:attr:`~ropeplan.planning.grasp_cost.GraspCostWeights.relink`): a grasp
            change that tangles the cable somewhere new. 0: the paper's cost, which prices only the classes that
            failed (the blocklist), so a change from the untangled class, or from a blocklisted one, into a class
            tangled elsewhere costs no more than one that stays untangled (docs/tasks.md).
    """

    always_blocklist: bool = False
    blocklist_rule: str = "reach"
    near_goal: float = 3.0
    hanging: bool = False
    one_grasp_classes: bool = False
    unlinked_open: bool = False
    reach_moves: bool = False
    reach_gain: float = 0.05
    reach_attempts: int = 3
    reach_cost: float = 0.0
    relink_cost: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.blocklist_rule not in BLOCKLIST_RULES:
            raise ValueError(f"blocklist_rule: expected one of {BLOCKLIST_RULES}, got {self.blocklist_rule!r}")
        check_fields(
            self, non_negative=("near_goal", "reach_gain", "reach_cost", "relink_cost"), counts=("reach_attempts",)
        )

    def blocklist(self) -> Blocklist:
        """An empty blocklist with this method's rule."""
        return Blocklist(per_grasp=self.blocklist_rule != "paper")


@dataclass(frozen=True)
class SignatureThreadingMethod(ThreadingMethod):
    """What an Alg. 2 signature method decides (``signature``, ``signature-paper``), beside its name and arm planner
    (:class:`~ropeplan.tasks.policies.threading_base.ThreadingMethod`).

    Attributes:
        tip_slack: on penetration, hand-over candidates for a fixture before the last are centred (and their
            geodesic term measured) at loc ``1 - tip_slack`` instead of the tip, so the new grasp leaves that much
            cable free for the next fixture (0: at the tip, as the paper). A gripper holding the very tip has to
            put its own fingers through the next fixture before any other grasp can be past it.
        final_handover: once every fixture is threaded, a trap hands the tip over to the other gripper (the
            best hand-over at the tip, executed only if it keeps the final signature). The paper plans nothing
            after the last fixture, but the goal lies at the far end of the workcell, beyond the left arm's side:
            of 50 ``signature`` trials without it, the 45 that ended holding with the left gripper needed
            5-21 iterations from the last fixture to the goal, and of the two that ended with the right one, one
            needed 74 and one stopped 8 cm short at the limit.
        goal_lookahead: once every fixture is threaded (at the first iteration in the final signature), the
            best hand-over of the tip to the other gripper that keeps that signature (as ``final_handover``
            plans it) is weighed against keeping the grasp: this many MPPI steps towards the goal are simulated
            from each (the loop's MPPI settings, without grasp dynamics, from a generator of their own), and the
            hand-over is executed if its keypoint ends at least one goal radius nearer the goal (0: never, as the
            paper). The goal lies beyond the left arm's side of the workcell: a tip threaded through the last
            fixture by the right gripper needs the torso to turn and the right arm to cross the workcell, which
            MPPI did in 5 of 6 trials not within the iteration limit (0.3 s control steps, seeds 0-49), while the
            left arm, handed the tip one iteration after the last fixture (seed 32), brought it to the goal in 8
            MPPI steps.
        disc_cooldown: iterations without a new plan at the disc after one that executed nothing (0: a plan at
            every iteration, as the authors', which on trial 1 cost 193 plans and 80 % of the wall time).
    """

    tip_slack: float = 0.0
    final_handover: bool = False
    goal_lookahead: int = 0
    disc_cooldown: int = 3

    def __post_init__(self) -> None:
        super().__post_init__()
        check_fields(self, non_negative_counts=("goal_lookahead", "disc_cooldown"))
        if not 0.0 <= self.tip_slack < 1.0:
            raise ValueError(f"tip_slack: expected a loc offset in [0, 1), got {self.tip_slack}")


def class_failed(
    world: World,
    *,
    goal: ArrayLike,
    radius: float,
    keypoint_loc: float,
    near_goal: float,
    hanging: bool = True,
    one_grasp: bool = True,
    unlinked_open: bool = True,
) -> bool:
    """The reach rule's question at a trap: did the signature class fail, or only the grasps in it?

    The class failed when the keypoint was held back short of the goal although the robot could reach it: the
    keypoint is further than ``near_goal`` goal radii from the goal, and some grasping gripper could bring it there
    (:func:`~ropeplan.planning.ik.goal_reach`; with ``hanging``, its tool must reach the point the keypoint would hang
    from). A trap within ``near_goal`` radii, or one where no grasp can reach the
    goal, is the grasps' failure: the class stays open to other grasps. So is, with ``one_grasp``, a trap with two or
    more grippers holding the rope: the grasps themselves can hold the keypoint back; and so is, with
    ``unlinked_open``, a trap in a class whose grasp loops link no obstacle loop
    (:attr:`~ropeplan.topology.GLSignature.unlinked`): what holds the keypoint back there is not the rope's topology
    but the geometry (an arm under a shelf, a cable on a corner), which another grasp in the class may not meet.
    """
    target = np.asarray(goal, dtype=float)
    if one_grasp and sum(loc is not None for loc in world.grasp_locs().values()) > 1:
        return False
    if unlinked_open and world.signature().unlinked:
        return False
    if float(np.linalg.norm(world.keypoint() - target)) <= near_goal * radius:
        return False
    return goal_reach(world, target, keypoint_loc=keypoint_loc, radius=radius, hanging=hanging).reachable


REACH_TERM = "goal out of reach"
"""The cost term of :func:`reach_scored`."""


class ReachTerm:
    """The reach term of ``signature`` (``SignatureMethod.reach_cost``): ``weight`` added (term
    :data:`REACH_TERM`) to a feasible candidate that ends in a class whose grasp loops link no obstacle loop
    (:attr:`~ropeplan.topology.GLSignature.unlinked`) while no gripper it leaves holding the rope can bring the
    keypoint to the goal from its end state (:func:`~ropeplan.planning.ik.goal_reach`, the ``hanging`` target). In
    that class nothing topological holds the keypoint back, so what decides is whether the arm that holds the rope
    reaches the goal; the paper's cost prefers the grasp nearest the keypoint whichever arm makes it (Untangle seed
    14: the left arm grasps mid-cable, cannot reach the point the tip would hang from, and the right arm, which
    could, is never chosen).

    Calling it on a plan asks only the candidates that decide the plan's best: the cheapest is asked, and when its
    cost rose, the next cheapest, until the cheapest is one already asked or one the term does not concern. The
    term only adds, so that candidate is the one that asking every candidate would choose (ties too: the first of
    equal costs); the candidates never asked keep their terms without it, and the trial is the same as with every
    candidate asked (each ``goal_reach`` is an IK of the torso and an arm, in the trial's own process, 0.1-0.5 s).
    An instance remembers its answers (by the candidate's end state), so a plan re-scored after the blocklist rule
    asks only the candidates it has not asked. The world is left in the state it was in; ``goal_reach`` draws from
    a generator of its own, so the trial's random stream does not change.
    """

    def __init__(self, world: World, *, weight: float, hanging: bool = True) -> None:
        self.world = world
        self.weight = float(weight)
        self.hanging = hanging
        self._answers: dict[int, tuple[Snapshot, bool]] = {}  # by id; the end is kept, so its id stays its own

    @property
    def asked(self) -> int:
        """How many candidates this instance has asked ``goal_reach`` about."""
        return len(self._answers)

    def _concerns(self, r: CandidateResult) -> bool:
        return r.feasible and r.end is not None and r.signature is not None and r.signature.unlinked

    def __call__(self, plan: GraspPlan) -> GraspPlan:
        world, scene = self.world, self.world.scene
        start = world.snapshot()
        try:
            while (best := plan.best) is not None:
                if not self._concerns(best) or id(best.end) in self._answers:
                    break
                assert best.end is not None
                world.restore(best.end)
                reach = goal_reach(
                    world,
                    scene.goal_point,
                    keypoint_loc=scene.keypoint_loc,
                    radius=scene.goal_radius,
                    hanging=self.hanging,
                )
                self._answers[id(best.end)] = (best.end, reach.reachable)
                if not reach.reachable:
                    results = list(plan.results)
                    i = next(k for k, r in enumerate(results) if r is best)
                    results[i] = dataclasses.replace(best, terms={**best.terms, REACH_TERM: self.weight})
                    plan = plan.revised(results)
        finally:
            world.restore(start)
        return plan


def reach_scored(plan: GraspPlan, world: World, *, weight: float, hanging: bool = True) -> GraspPlan:
    """``plan`` with the reach term (:class:`ReachTerm`) on the candidates that decide its best."""
    return ReachTerm(world, weight=weight, hanging=hanging)(plan)


def apply_blocklist_rule(
    plan: GraspPlan,
    *,
    current: GLSignature,
    current_locs: Mapping[str, float | None],
    keypoint_loc: float,
    blocklist: Blocklist,
    weights: GraspCostWeights,
    improvement: float = 0.025,
    whole_class: Callable[[], bool] | None = None,
    then: Callable[[GraspPlan], GraspPlan] | None = None,
) -> GraspPlan:
    """Alg. 1 lines 8-12: when the best candidate cannot get meaningfully closer to the keypoint than the current
    grasps (its geodesic distance is not below the current one minus ``improvement``), blocklist the current
    signature and re-score the same candidates, then apply ``then`` to the re-scored plan (the :class:`ReachTerm`,
    which the new best may need). Returns the (possibly re-scored) plan.

    For a per-grasp blocklist the entry holds the current grasps, unless ``whole_class()`` (asked only when the rule
    fires) says the signature itself failed: then it is blocklisted whatever grasps it, as by the paper's rule.
    """
    d0 = geodesic(current_locs, keypoint_loc)
    best = plan.best
    if best is None or not geodesic(best.candidate.locs, keypoint_loc) < d0 - improvement:
        every = blocklist.per_grasp and whole_class is not None and whole_class()
        if blocklist.add(current, current_locs, any_grasp=every):
            rescored = plan.rescore(blocklist, weights)
            return rescored if then is None else then(rescored)
    return plan


class SignaturePolicy(BuiltinPolicy):
    """``signature``, ``signature-paper`` and ``always-blocklist`` (see the module's text), configured by a
    :class:`SignatureMethod`."""

    method_class: ClassVar[type[PointReachingMethod]] = SignatureMethod
    method: SignatureMethod

    def __init__(self, method: PointReachingMethod) -> None:
        super().__init__(method)
        self._reach_tried: set[tuple[str, float]] = set()

    def new_blocklist(self) -> Blocklist:
        return self.method.blocklist()

    def plan_config(self, context: TrapContext) -> PlanGraspConfig:
        """PlanGrasp's settings for this method: its arm planner and its relink term."""
        cfg = super().plan_config(context)
        if self.method.relink_cost:
            cfg = replace(cfg, weights=replace(cfg.weights, relink=self.method.relink_cost))
        return cfg

    def start(self, world: World) -> None:
        super().start(world)
        self._reach_tried = set()

    def at_trap(self, context: TrapContext) -> GraspPlan:
        world, method, blocklist = context.world, self.method, self.blocklist
        scene = world.scene
        current = world.signature()
        locs = world.grasp_locs()
        tried: tuple[CandidateResult, ...] = ()
        if method.reach_moves and current.unlinked:
            move = self.reach_move(context)
            if move is not None and move.feasible:
                return GraspPlan(move, (move,))
            tried = () if move is None else (move,)
        if method.always_blocklist:
            blocklist.add(current, locs)
        plan = context.plan(blocklist=blocklist, config=self.plan_config(context))
        reach = ReachTerm(world, weight=method.reach_cost, hanging=method.hanging) if method.reach_cost > 0 else None
        if reach is not None:
            plan = reach(plan)
        if tried:
            plan = GraspPlan(plan.best, tried + plan.results, plan.search)
        if method.always_blocklist:
            return plan

        def whole_class() -> bool:
            return class_failed(
                world,
                goal=scene.goal_point,
                radius=scene.goal_radius,
                keypoint_loc=scene.keypoint_loc,
                near_goal=method.near_goal,
                hanging=method.hanging,
                one_grasp=method.one_grasp_classes,
                unlinked_open=method.unlinked_open,
            )

        return apply_blocklist_rule(
            plan,
            current=current,
            current_locs=locs,
            keypoint_loc=scene.keypoint_loc,
            blocklist=blocklist,
            weights=context.plan_grasp.weights,
            improvement=context.improvement,
            whole_class=whole_class if method.blocklist_rule == "reach" else None,
            then=reach,
        )

    def reach_move(self, context: TrapContext) -> CandidateResult | None:
        """The reach move of ``reach_moves`` (:class:`SignatureMethod`): with one
        gripper holding the rope, a planned motion of its tool to the point the keypoint would hang at the goal
        from (the goal itself when it holds the keypoint), simulated from the trapped state, which the world is
        left in; up to ``reach_attempts`` motions (OMPL's paths differ, and with them where the cable catches),
        the one that ends with the keypoint nearest the goal kept. Returns None when there is nothing to try (two
        grippers or none hold the rope, or this grasp was tried already), else the move as a candidate result:
        feasible (reason ``"reach move"``, its end state, the keypoint's final distance as its one cost term) when
        it brought the keypoint ``reach_gain`` nearer the goal, infeasible with the reason otherwise."""
        world, scene = context.world, context.world.scene
        locs = world.grasp_locs()
        holders = [g for g, loc in locs.items() if loc is not None]
        if len(holders) != 1:
            return None
        gripper = holders[0]
        loc = float(locs[gripper])  # type: ignore[arg-type]
        key = (gripper, round(loc, 3))
        if key in self._reach_tried:
            return None
        self._reach_tried.add(key)
        goal = np.asarray(scene.goal_point, dtype=float)
        gravity = np.asarray(world.model.opt.gravity, dtype=float)
        up = -gravity / np.linalg.norm(gravity) if np.linalg.norm(gravity) > 0 else np.array([0.0, 0.0, 1.0])
        target = goal + up * abs(loc - scene.keypoint_loc) * scene.rope.length
        before = float(np.linalg.norm(world.keypoint() - goal))
        start = world.snapshot()
        candidate = GraspCandidate(dict.fromkeys(locs, Strategy.STAY), dict(locs))
        best: tuple[float, Snapshot, GLSignature, tuple[Snapshot, ...]] | None = None
        sim_time = 0.0
        last: Failure | None = None
        for _ in range(self.method.reach_attempts):  # OMPL's paths differ: where the cable catches differs with them
            world.restore(start)
            t0 = world.data.time
            failure, states = self._reach_attempt(context, gripper, target)
            sim_time += world.data.time - t0
            if failure is not None:
                last = failure
                if failure.kind in (FailureKind.IK_FAILED, FailureKind.NO_MOTION_PLAN):
                    break  # the same query again finds nothing new
                continue
            after = float(np.linalg.norm(world.keypoint() - goal))
            if best is None or after < best[0]:
                best = (after, world.snapshot(), world.signature(), states)
            if after < scene.goal_radius:
                break
        world.restore(start)
        if best is not None and best[0] <= before - self.method.reach_gain:
            terms = {"reach move": best[0]}
            return CandidateResult(candidate, True, "reach move", best[1], best[2], sim_time, terms, motion=best[3])
        if best is not None:
            reason = f"reach move: {before - best[0]:.3f} m nearer"
            return CandidateResult(candidate, False, reason, None, None, sim_time)
        assert last is not None
        failure = dataclasses.replace(last, head=f"reach move: {last.head}")
        return CandidateResult(candidate, False, str(failure), None, None, sim_time, failure=failure)

    def _reach_attempt(
        self, context: TrapContext, gripper: str, target: NDArray[np.float64]
    ) -> tuple[Failure | None, tuple[Snapshot, ...]]:
        """One planned motion of ``gripper``'s tool towards ``target``, executed in the world: how it failed (None
        when it ran) and, when the plan records motion frames for a video, the states along it."""
        world, scene = context.world, context.world.scene
        every = context.plan_grasp.motion_frames
        frames = MotionFrames(every) if every > 0 else None
        if frames is not None:
            world.step_observers.append(frames)
        try:
            outcome = reach_towards(
                world,
                gripper,
                target,
                rng=context.rng,
                config=self.plan_config(context).execution,
                tolerance=scene.goal_radius / 2,
            )
        finally:
            if frames is not None:
                world.step_observers.remove(frames)
        return outcome.failure, () if frames is None else tuple(frames.states)


class SignatureThreading(ThreadingPolicy):
    """Alg. 2 with the G_L-signature (``signature``, ``signature-paper``): every hand-over is scored towards the
    current subgoal's signature, and a fixture counts when the live signature is its subgoal's.

    - **At the disc**: hand-over candidates at the tip (or ``1 - tip_slack`` before the last fixture); the best is
      executed only if its signature is the subgoal's. If none is feasible (typically the tip is a few cm from the
      holding hand, too close for the other one), the MPPI keypoint scootches 5 mm back and the trapped planner's
      hand-over behind the held loc is tried. After a plan that executed nothing, ``disc_cooldown`` iterations pass
      before the next one (the authors replan at every iteration).
    - **At a trap**: hand-overs around ``l - 0.05`` (l: the held loc), executed unless the best would move the
      signature away from the subgoal, farther than the threading achieved so far (the authors execute it anyway,
      which can unthread a fixture); if none is executed, scootch.
    - **After the last fixture**: with ``goal_lookahead``, at once, the tip is handed over to the other gripper if
      that keeps the final signature and MPPI's look-ahead towards the goal ends a goal radius nearer from there
      than from the grasp held; with ``final_handover``, a trap hands the tip over if that keeps the final
      signature.
    """

    tracks_signature = True
    method_class: ClassVar[type[ThreadingMethod]] = SignatureThreadingMethod
    method: SignatureThreadingMethod

    def __init__(self, method: ThreadingMethod | None = None) -> None:
        super().__init__(method)
        self.disc_wait = 0

    def _plan(self, episode: ThreadingEpisode, key_loc: float) -> GraspPlan:
        goal = episode.subgoals[min(episode.stage, len(episode.subgoals) - 1)]  # after the last: keep the final one
        return episode.plan(key_loc, goal_signature=goal)

    def at_disc(self, episode: ThreadingEpisode) -> bool:
        if self.disc_wait > 0:
            self.disc_wait -= 1
            return False
        last = episode.stage == len(episode.subgoals) - 1
        plan = self._plan(episode, 1.0 if last else 1.0 - self.method.tip_slack)
        if plan.best is None:
            episode.do_scootch()
            done = self.back_off(episode)
        elif plan.best.signature != episode.subgoals[episode.stage]:
            done = False  # a grasp that does not thread the fixture: rejected, MPPI goes on
            episode.disc_plan_rejected()
        else:
            done = episode.execute(plan)
        if not done:
            self.disc_wait = self.method.disc_cooldown
        return done

    def at_trap(self, episode: ThreadingEpisode) -> bool:
        done = self.back_off(episode)
        if not done:
            episode.do_scootch()
        return done

    def back_off(self, episode: ThreadingEpisode) -> bool:
        """The hand-over behind the held loc (l - 0.05), scored towards the subgoal, executed unless its signature
        is farther from the subgoal's than the threading achieved so far. Returns whether it was executed."""
        plan = self._plan(episode, max(episode.held_loc() - episode.back_off_distance, 0.0))
        goal = episode.subgoals[episode.stage]
        best = plan.best
        if best is None or best.signature is None:
            return False
        if signature_distance(best.signature, goal) > signature_distance(episode.achieved(), goal):
            return False
        return episode.execute(plan)

    def at_final_trap(self, episode: ThreadingEpisode) -> bool:
        if not self.method.final_handover:
            return False
        plan = self._final_handover(episode)
        return plan is not None and episode.execute(plan)

    def at_goal(self, episode: ThreadingEpisode) -> bool:
        """With ``goal_lookahead``: the tip handed to the other gripper if MPPI's look-ahead from there ends at
        least one goal radius nearer the goal than from the grasp held now."""
        horizon = self.method.goal_lookahead
        if horizon == 0:
            return False
        plan = self._final_handover(episode)
        if plan is None:
            return False
        assert plan.best is not None
        after = episode.lookahead(horizon, plan.best.end)
        now = episode.lookahead(horizon)
        episode.note("goal look-ahead", keep=now, hand_over=after)
        if not after <= now - episode.world.scene.goal_radius:
            return False
        return episode.execute(plan)

    def _final_handover(self, episode: ThreadingEpisode) -> GraspPlan | None:
        """The best hand-over at the tip, if it keeps the final signature (else None)."""
        plan = self._plan(episode, 1.0)
        best = plan.best
        if best is None or best.end is None or best.signature != episode.subgoals[-1]:
            return None
        return plan


__all__ = [
    "BLOCKLIST_RULES",
    "REACH_TERM",
    "ReachTerm",
    "SignatureMethod",
    "SignaturePolicy",
    "SignatureThreading",
    "SignatureThreadingMethod",
    "apply_blocklist_rule",
    "class_failed",
    "reach_scored",
]
