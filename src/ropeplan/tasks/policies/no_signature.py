"""The No-signature baseline of Alg. 1: PlanGrasp's grasp cost without any signature term.

At a trap it samples, simulates and scores the same grasp changes as the signature methods, but keeps no blocklist,
so nothing ever forbids the grasp around the wrong side of an obstacle: the nearest feasible grasp to the keypoint
wins, whatever loop it makes (the paper's ablation "No signature", facts 8.6).
"""

from __future__ import annotations

from ropeplan.planning.plan_grasp import GraspPlan
from ropeplan.tasks.policies.base import BuiltinPolicy, TrapContext


class NoSignaturePolicy(BuiltinPolicy):
    """``no-signature`` (see the module's text)."""

    def at_trap(self, context: TrapContext) -> GraspPlan:
        # an empty blocklist: no signature is ever blocklisted
        return context.plan(blocklist=self.new_blocklist(), config=self.plan_config(context))


__all__ = ["NoSignaturePolicy"]
