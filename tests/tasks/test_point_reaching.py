"""Algorithm 1's regrasp step with and without the signature, in the real Untangle scene."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from ropeplan.planning import seed_ompl
from ropeplan.planning.plan_grasp import PlanGraspConfig
from ropeplan.sim import make_trial
from ropeplan.tasks.point_reaching import METHODS, builtin_policy
from ropeplan.tasks.policies import NoSignaturePolicy, SignaturePolicy, TampPolicy, TrapContext
from tests.scenes import UNTANGLE_ANY


@pytest.mark.slow
def test_signature_avoids_the_grasp_around_the_rack_that_no_signature_takes():
    # Trial 0 starts with the cable through the rack and the right gripper at the tip (geodesic distance 0), so no
    # grasp can get closer to the keypoint: the signature method blocklists the current signature and picks a grasp
    # whose loop does not pass through the rack; without the signature the nearest grasp wins, around the rack.
    seed_ompl(0)
    trial = make_trial(UNTANGLE_ANY, 0)
    start = trial.signature
    chosen = {}
    for name in ("signature", "no-signature"):
        trial.world.restore(trial.initial)
        policy = builtin_policy(METHODS[name])
        policy.start(trial.world)
        context = TrapContext(trial.world, 0, np.random.default_rng(0), PlanGraspConfig(per_strategy=6), 0.025, None)
        plan = policy.at_trap(context)
        assert plan.best is not None
        chosen[name] = (plan.best.signature, policy.blocklist)
    sig, blocked = chosen["signature"]
    assert start in blocked
    assert sig != start
    assert not any(sig.elements[0])  # the new grasp loop links no rack face
    nosig, nosig_blocked = chosen["no-signature"]
    assert len(nosig_blocked) == 0
    assert nosig == start  # the nearest grasp keeps the loop through the rack


def test_the_reach_rule_blocklists_a_class_only_when_the_rope_held_the_keypoint_back():
    from ropeplan.sim import make_trial
    from ropeplan.tasks.policies import class_failed

    world = make_trial(UNTANGLE_ANY, 0).world
    scene = world.scene
    tip = world.keypoint()

    def failed(goal):
        return class_failed(world, goal=goal, radius=scene.goal_radius, keypoint_loc=1.0, near_goal=3.0)

    # the start: the tip 0.56 m from the goal, which the right arm can reach: the class is what failed
    assert float(np.linalg.norm(tip - np.asarray(scene.goal_point))) > 0.5
    assert failed(scene.goal_point)
    # the tip 10 cm from a goal (under 3 goal radii): the class got the keypoint there; the grasp is what failed
    assert not failed(tip + [0.0, 0.0, 0.10])
    # a goal no arm can reach (3 m behind the robot): the trap is the robot's reach, not the class
    assert not failed((0.0, -3.0, 0.5))


def test_each_method_of_the_table_runs_as_its_own_policy():
    kinds = {name: type(builtin_policy(m)) for name, m in METHODS.items()}
    assert kinds == {
        "signature": SignaturePolicy,
        "signature-paper": SignaturePolicy,
        "always-blocklist": SignaturePolicy,
        "no-signature": NoSignaturePolicy,
        "tamp5": TampPolicy,
        "tamp50": TampPolicy,
    }
    # the record keeps what the method decides: a signature method's settings, a TAMP method's horizon, and for
    # no-signature only its name and arm planner
    assert builtin_policy(METHODS["signature-paper"]).config() == {
        "name": "signature-paper",
        "always_blocklist": False,
        "whole_body": False,
        "blocklist_rule": "paper",
        "near_goal": 3.0,
        "hanging": False,
        "one_grasp_classes": False,
        "unlinked_open": False,
        "reach_moves": False,
        "reach_gain": 0.05,
        "reach_attempts": 3,
        "reach_cost": 0.0,
        "relink_cost": 0.0,
    }
    assert builtin_policy(METHODS["tamp50"]).config() == {"name": "tamp50", "whole_body": True, "horizon": 50}
    assert builtin_policy(METHODS["no-signature"]).config() == {"name": "no-signature", "whole_body": True}
    with pytest.raises(TypeError, match="SignaturePolicy needs a SignatureMethod, got TampMethod"):
        SignaturePolicy(METHODS["tamp5"])
    signature = METHODS["signature"]  # ropeplan's reach rule
    assert signature.hanging and signature.one_grasp_classes and signature.unlinked_open
    assert signature.reach_moves and signature.reach_cost == 30.0


# Untangle trap trial 0 (the default trials' seed 0) at iteration 147 of `ropeplan run untangle --seed 0` before the
# hanging target (MuJoCo 4.1.0): the left gripper alone holds the cable at loc 0.26, in the untangled class, the tip
# dangling 1.07 m from the goal. The rule fired there, and with the reach test's ball around the goal the untangled
# class was blocklisted for every grasp (the trial then failed at the limit, 17 cm short).
TRAP0 = Path(__file__).parent.parent / "data" / "untangle_trap0_iteration147.npz"


def _trap_world(path: Path):
    """The world of a captured trap state (its scene's settings, MuJoCo state and equality data)."""
    from ropeplan.sim import UntangleScene
    from ropeplan.sim.world import Snapshot, World

    data = np.load(path)
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in json.loads(str(data["scene"])).items()}
    fields.pop("rope")
    world = World(UntangleScene(**fields))
    world.restore(Snapshot(state=data["state"], eq_data=data["eq_data"], instability=None))
    return world


def test_the_hanging_reach_test_keeps_the_untangled_class_where_the_ball_and_the_paper_drop_it():
    from ropeplan.planning.ik import goal_reach
    from ropeplan.tasks.policies import class_failed

    world = _trap_world(TRAP0)
    scene = world.scene
    assert world.grasp_locs() == {"left": pytest.approx(0.2589, abs=1e-4), "right": None}
    untangled = world.signature()
    assert not any(untangled.elements[0])
    ask = {"goal": scene.goal_point, "radius": scene.goal_radius, "keypoint_loc": 1.0}
    # the ball: the left tool gets within 3 mm of the goal, inside its 0.74 m of cable + the goal's radius
    ball = goal_reach(world, scene.goal_point, keypoint_loc=1.0, radius=scene.goal_radius)
    assert ball.reachable and ball.closest["left"] < 0.01 and ball.slack["left"] == pytest.approx(0.781, abs=1e-3)
    # hanging: the point 0.74 m above the goal is beyond the left arm (about 6.6 cm short)
    hang = goal_reach(world, scene.goal_point, keypoint_loc=1.0, radius=scene.goal_radius, hanging=True)
    assert not hang.reachable and hang.closest["left"] > 0.05
    assert class_failed(world, near_goal=3.0, hanging=False, unlinked_open=False, **ask)  # the ball: the class failed
    assert not class_failed(world, near_goal=3.0, hanging=True, unlinked_open=False, **ask)  # hanging: this grasp did
    # and the untangled class, whose loop links nothing, fails only its grasps whatever the reach test says
    assert not class_failed(world, near_goal=3.0, hanging=False, **ask)
    # so the reach rule's entry holds the left gripper alone: the untangled class stays open to the right one;
    # the paper's rule blocklists it for every grasp
    ours, paper = METHODS["signature"].blocklist(), METHODS["signature-paper"].blocklist()
    ours.add(untangled, world.grasp_locs(), any_grasp=class_failed(world, near_goal=3.0, **ask))
    paper.add(untangled, world.grasp_locs())
    assert ours.blocks(untangled, {"left": 0.26, "right": None})
    assert not ours.blocks(untangled, {"left": None, "right": 0.98})
    assert paper.blocks(untangled, {"left": None, "right": 0.98})


def test_the_reach_term_prices_an_untangled_grasp_whose_arm_cannot_reach_the_point_the_tip_hangs_from():
    from ropeplan.planning.grasp_cost import CandidateResult
    from ropeplan.planning.plan_grasp import GraspPlan
    from ropeplan.planning.strategies import GraspCandidate, Strategy
    from ropeplan.tasks.policies.signature import REACH_TERM, reach_scored
    from ropeplan.topology import GLSignature

    # the captured state of the test above: the left grasp at loc 0.26, in the untangled class, gets its tool
    # within 1 cm of the goal (the ball) but 6.6 cm short of the point 0.74 m above it (hanging)
    world = _trap_world(TRAP0)
    end, untangled = world.snapshot(), world.signature()
    linked = GLSignature([[1] + [0] * (len(untangled.elements[0]) - 1)])
    candidate = GraspCandidate({"left": Strategy.STAY, "right": Strategy.STAY}, world.grasp_locs())
    near = CandidateResult(candidate, True, "ok", end, untangled, 0.0, {"geodesic": 5.0})
    tangled = CandidateResult(candidate, True, "ok", end, linked, 0.0, {"geodesic": 20.0})
    failed = CandidateResult(candidate, False, "IK failed", None, None, 0.0, {"infeasible": 1000.0})
    plan = GraspPlan(near, (near, tangled, failed))
    qpos = world.data.qpos.copy()
    hanging = reach_scored(plan, world, weight=30.0, hanging=True)
    assert np.array_equal(world.data.qpos, qpos)  # the world is left where it was
    # only the feasible untangled candidate is asked, and its arm cannot reach: 5 + 30 against the linked one's 20
    assert [r.terms.get(REACH_TERM) for r in hanging.results] == [30.0, None, None]
    assert hanging.best is hanging.results[1]
    # with the ball (its tool within the 0.74 m of cable of the goal) the same grasp is in reach: nothing is added
    ball = reach_scored(plan, world, weight=30.0, hanging=False)
    assert [r.terms for r in ball.results] == [r.terms for r in plan.results] and ball.best is ball.results[0]


def test_the_reach_term_asks_only_the_candidates_that_decide_the_best_and_chooses_as_asking_all_would():
    from ropeplan.planning.grasp_cost import CandidateResult
    from ropeplan.planning.plan_grasp import GraspPlan, best_feasible
    from ropeplan.planning.strategies import GraspCandidate, Strategy
    from ropeplan.tasks.policies.signature import REACH_TERM, ReachTerm
    from ropeplan.topology import GLSignature

    world = _trap_world(TRAP0)  # as above: from this end state the left grasp cannot hang the tip at the goal
    untangled = world.signature()
    linked = GLSignature([[1] + [0] * (len(untangled.elements[0]) - 1)])
    candidate = GraspCandidate({"left": Strategy.STAY, "right": Strategy.STAY}, world.grasp_locs())

    def result(signature, geodesic):  # each with an end state of its own (the term remembers answers by it)
        return CandidateResult(candidate, True, "ok", world.snapshot(), signature, 0.0, {"geodesic": geodesic})

    # costs before the term: 5, 6 (untangled), 20 (linked), 25 (untangled); asking every untangled candidate makes
    # them 35, 36 and 55, so the linked one is the best
    plan_results = (result(untangled, 5.0), result(untangled, 6.0), result(linked, 20.0), result(untangled, 25.0))
    everyone = [
        dataclasses.replace(r, terms={**r.terms, REACH_TERM: 30.0}) if r.signature.unlinked else r for r in plan_results
    ]
    term = ReachTerm(world, weight=30.0, hanging=True)
    scored = term(GraspPlan(best_feasible(plan_results), plan_results))
    assert scored.best is scored.results[2] and scored.best.cost == best_feasible(everyone).cost == 20.0
    # the two cheaper untangled candidates were asked; the one at 25, which could not have been chosen, was not
    assert term.asked == 2
    assert [REACH_TERM in r.terms for r in scored.results] == [True, True, False, False]
    # the same plan again (as after the blocklist rule re-scores it): nothing is asked twice
    again = term(scored)
    assert term.asked == 2 and again.best.cost == 20.0
    # a re-scoring that prices the linked candidate out (a blocklisted signature: +100) needs the last one asked
    priced = tuple(
        dataclasses.replace(r, terms={**r.terms, "blocklisted": 100.0}) if not r.signature.unlinked else r
        for r in again.results
    )
    last = term(GraspPlan(best_feasible(priced), priced))
    assert term.asked == 3 and last.best is last.results[0] and last.best.cost == 35.0


def test_a_trap_with_two_grippers_holding_fails_only_its_grasps():
    from types import SimpleNamespace

    from ropeplan.tasks.policies import class_failed

    # the tip 30 cm from the goal (beyond 3 goal radii), both grippers holding: no IK is asked, the grasps failed
    world = SimpleNamespace(grasp_locs=lambda: {"left": 0.6, "right": 1.0}, keypoint=lambda: np.array([0.3, 0, 0]))
    assert not class_failed(world, goal=(0, 0, 0), radius=0.04, keypoint_loc=1.0, near_goal=3.0)  # type: ignore[arg-type]


# Untangle trap trial 6 at iteration 150 of `ropeplan run untangle --seed 6` before reach moves (MuJoCo 4.1.0): the
# left gripper holds the tip in the untangled class, 0.90 m from the goal, for 60 iterations. Nothing touches (no
# contact at all): MPPI's samples, which move the tool straight at the goal above, do not find the way out from under
# the rack's shelf. The trial then failed at the limit.
TRAP6 = Path(__file__).parent.parent / "data" / "untangle_trap6_iteration150.npz"


_REACH_MOVE = """
import json, sys
import numpy as np
from ropeplan.planning import seed_ompl
from ropeplan.planning.plan_grasp import PlanGraspConfig
from ropeplan.tasks.point_reaching import METHODS, PointReachingMethod, builtin_policy
from ropeplan.tasks.policies import TrapContext
from tests.tasks.test_point_reaching import TRAP6, _trap_world

assert seed_ompl(0)
world = _trap_world(TRAP6)
goal = np.asarray(world.scene.goal_point)
out = {"before": float(np.linalg.norm(world.keypoint() - goal)), "locs": world.grasp_locs()}
out["unlinked"] = world.signature().unlinked
policy = builtin_policy(METHODS["signature"])
policy.start(world)
context = TrapContext(world, 150, np.random.default_rng(0), PlanGraspConfig(motion_frames=0.2), 0.025, None)
start = world.data.qpos.copy()
move = policy.reach_move(context)
out["frames"] = len(move.motion)
out["left_alone"] = bool(np.array_equal(world.data.qpos, start))
out["feasible"], out["reason"] = move.feasible, move.reason
out["term"] = move.terms.get("reach move")
if move.end is not None:
    world.restore(move.end)
    out["after"] = float(np.linalg.norm(world.keypoint() - goal))
    out["locs_after"] = world.grasp_locs()
out["again"] = policy.reach_move(context) is None
print(json.dumps(out))
"""


@pytest.mark.slow
def test_a_reach_move_takes_the_tip_out_from_under_the_shelf_where_mppi_stayed():
    import subprocess
    import sys

    # in a process of its own: OMPL's generator can be seeded once per process, and its paths decide where the cable
    # catches (the same state, other seeds: a move ending 0.35 m farther from the goal, or 0.54 m from it)
    root = Path(__file__).parent.parent.parent
    run = subprocess.run([sys.executable, "-c", _REACH_MOVE], capture_output=True, text=True, cwd=root, check=True)
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["locs"] == {"left": 1.0, "right": None} and out["unlinked"]
    assert out["before"] == pytest.approx(0.904, abs=1e-3)
    assert out["left_alone"]  # the trapped state is left as it was
    # the move is kept as a candidate: the tip at least reach_gain nearer the goal, no grasp changed
    assert out["feasible"] and out["reason"] == "reach move"
    assert out["after"] == pytest.approx(out["term"], abs=0.002)  # the restored state, as the move measured it
    assert out["after"] < out["before"] - METHODS["signature"].reach_gain
    assert out["locs_after"] == {"left": 1.0, "right": None}
    assert out["frames"] > 10  # a video shows the motion: a state every 0.2 s of it (seconds of motion)
    assert out["again"]  # once per grasp: the same grasp is not tried again in this trial


def test_reach_moves_are_the_signature_methods_own():
    assert METHODS["signature"].reach_moves
    # of the other methods, the signature ones have the setting off; the baselines' configurations have none
    assert not any(getattr(m, "reach_moves", False) for name, m in METHODS.items() if name != "signature")
    assert not any(hasattr(METHODS[name], "reach_moves") for name in ("no-signature", "tamp5", "tamp50"))


def test_signature_is_the_same_method_on_every_point_reaching_task():
    """``signature`` decides the same on Untangle, Pulling and a scene file's point reaching (its reach rule, reach
    moves, the reach and relink terms); the controller and the planning substrate are the task's protocol."""
    from ropeplan.tasks.point_reaching import methods_of
    from ropeplan.tasks.registry import method_config

    for task in ("untangle", "pulling", "point_reaching"):
        # the registry's entries, configured alike for each task: the paper's table, then the ablation beside it
        assert {k: v for k, v in methods_of(task).items() if k != "signature-topo"} == METHODS
        assert list(methods_of(task))[len(METHODS) :] == ["signature-topo"]
        assert method_config("untangle", "signature") == method_config("pulling", "signature")
    assert method_config("pulling", "signature")["relink_cost"] == 100.0
    for name, method in METHODS.items():  # the paper's and the baselines' costs have no relink term
        if name != "signature":
            assert getattr(method, "relink_cost", 0.0) == 0.0, name
