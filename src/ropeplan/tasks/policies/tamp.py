"""The TAMP baselines of Alg. 1 (TAMP5, TAMP50): grasp changes chosen by looking ahead, without the signature.

At a trap, each sampled grasp change that is feasible is also followed by H MPPI steps towards the goal (H = 5 or
50; the look-ahead's MPPI is seeded with 0, as in the authors' code) and scored by 20 x the keypoint's final distance
to the goal on top of PlanGrasp's cost without signature terms (facts 8.6). No blocklist is kept. The look-ahead
itself is :func:`ropeplan.planning.simulate.lookahead`, run by PlanGrasp after each candidate's simulation (in the
candidate workers when there are some).
"""

from __future__ import annotations

from ropeplan.planning.plan_grasp import GraspPlan, plan_grasp
from ropeplan.tasks.policies.base import BuiltinPolicy, TrapContext


class TampPolicy(BuiltinPolicy):
    """``tamp5`` and ``tamp50`` (see the module's text); the horizon is the method's ``tamp_horizon``."""

    def at_trap(self, context: TrapContext) -> GraspPlan:
        return plan_grasp(
            context.world,
            keypoint_loc=context.world.scene.keypoint_loc,
            blocklist=self.method.blocklist(),  # always empty: TAMP has no signature terms
            rng=context.rng,
            config=self.plan_config(context, tamp_horizon=self.method.tamp_horizon),
            pool=context.pool,
        )


__all__ = ["TampPolicy"]
