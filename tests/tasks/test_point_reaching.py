"""Algorithm 1's regrasp step with and without the signature, in the real Untangle scene."""

from __future__ import annotations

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
    # the record keeps the method's settings as before the policies existed: the configuration is the method's
    assert builtin_policy(METHODS["signature-paper"]).config() == {
        "name": "signature-paper",
        "use_signature": True,
        "always_blocklist": False,
        "tamp_horizon": 0,
        "whole_body": False,
        "blocklist_rule": "paper",
        "near_goal": 3.0,
    }
    # a trial starts with an empty blocklist, whatever the policy's last trial left in it
    policy = builtin_policy(METHODS["signature"])
    policy.blocklist.add(make_trial(UNTANGLE_ANY, 0).signature, {"left": None, "right": 1.0})
    policy.start(make_trial(UNTANGLE_ANY, 0).world)
    assert len(policy.blocklist) == 0
