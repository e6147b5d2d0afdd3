"""Algorithm 1's regrasp step with and without the signature, in the real Untangle scene."""

from __future__ import annotations

import numpy as np
import pytest

from ropeplan.planning import seed_ompl
from ropeplan.planning.plan_grasp import Blocklist, PlanGraspConfig
from ropeplan.sim import make_trial
from ropeplan.tasks.point_reaching import METHODS, PointReachingConfig, _regrasp


@pytest.mark.slow
def test_signature_avoids_the_grasp_around_the_rack_that_no_signature_takes():
    # Trial 0 starts with the cable through the rack and the right gripper at the tip (geodesic distance 0), so no
    # grasp can get closer to the keypoint: the signature method blocklists the current signature and picks a grasp
    # whose loop does not pass through the rack; without the signature the nearest grasp wins, around the rack.
    seed_ompl(0)
    trial = make_trial("untangle", 0)
    start = trial.signature
    cfg = PointReachingConfig(plan_grasp=PlanGraspConfig(per_strategy=6))
    chosen = {}
    for name in ("signature", "no-signature"):
        trial.world.restore(trial.initial)
        blocklist = Blocklist()
        plan = _regrasp(trial.world, METHODS[name], blocklist, np.random.default_rng(0), cfg, None)
        assert plan.best is not None
        chosen[name] = (plan.best.signature, blocklist)
    sig, blocked = chosen["signature"]
    assert start in blocked
    assert sig != start
    assert not any(sig.elements[0])  # the new grasp loop links no rack face
    nosig, nosig_blocked = chosen["no-signature"]
    assert len(nosig_blocked) == 0
    assert nosig == start  # the nearest grasp keeps the loop through the rack
