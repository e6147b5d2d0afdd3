"""A method of one's own for Pulling and Untangle: regrasp at a random loc whenever the controller is trapped.

    ropeplan bench untangle --methods signature,examples/random_regrasp.py:RandomRegrasp --seeds 0-1 --out DIR
    ropeplan report DIR

A policy subclasses :class:`ropeplan.tasks.policies.RegraspPolicy`, names itself, and answers ``at_trap``: the
episode loop (MPPI, the trap detector, the candidate workers) calls it when the controller is trapped or the robot
holds nothing, and executes the best candidate of the plan it returns. This one is the honest floor of the table:
no signature, no blocklist, no look-ahead. It picks one gripper and one loc along the cable uniformly at random
(from the trial's generator, so a seed gives the same trial on any machine) and lets PlanGrasp simulate that one
grasp change (release, arm motion, grasp, settle); the other gripper keeps what it holds. If the change is
infeasible, nothing changes and MPPI goes on until the detector fires again.
"""

from __future__ import annotations

from ropeplan.planning.plan_grasp import GraspPlan
from ropeplan.planning.strategies import GraspCandidate, Strategy
from ropeplan.tasks.policies import RegraspPolicy, TrapContext


class RandomRegrasp(RegraspPolicy):
    """At a trap, one gripper (chosen at random) grasps the cable at a uniformly random loc."""

    name = "random-regrasp"

    def at_trap(self, context: TrapContext) -> GraspPlan:
        locs = context.world.grasp_locs()
        grippers = sorted(locs)
        gripper = grippers[int(context.rng.integers(len(grippers)))]
        loc = float(context.rng.uniform(0.0, 1.0))
        strategy = {g: Strategy.STAY for g in grippers}
        strategy[gripper] = Strategy.GRASP if locs[gripper] is None else Strategy.MOVE
        candidate = GraspCandidate(strategy, {**locs, gripper: loc})
        return context.plan(candidates=[candidate])
