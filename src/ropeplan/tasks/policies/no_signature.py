"""The No-signature baseline of Alg. 1: PlanGrasp's grasp cost without any signature term.

At a trap it samples, simulates and scores the same grasp changes as the signature methods, but keeps no blocklist,
so nothing ever forbids the grasp around the wrong side of an obstacle: the nearest feasible grasp to the keypoint
wins, whatever loop it makes (the paper's ablation "No signature", facts 8.6).
"""

from __future__ import annotations

from ropeplan.planning.plan_grasp import GraspPlan, plan_grasp
from ropeplan.tasks.policies.base import BuiltinPolicy, TrapContext


class NoSignaturePolicy(BuiltinPolicy):
    """``no-signature`` (see the module's text)."""

    def at_trap(self, context: TrapContext) -> GraspPlan:
        return plan_grasp(
            context.world,
            keypoint_loc=context.world.scene.keypoint_loc,
            blocklist=self.method.blocklist(),  # always empty: no signature is ever blocklisted
            rng=context.rng,
            config=self.plan_config(context),
            pool=context.pool,
        )


__all__ = ["NoSignaturePolicy"]
