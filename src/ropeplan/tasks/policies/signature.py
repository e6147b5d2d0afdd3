"""The G_L-signature methods of Alg. 1: the paper's (``signature-paper``), ropeplan's (``signature``) and the
Always-Blocklist ablation.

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

import numpy as np
from numpy.typing import ArrayLike

from ropeplan.planning.ik import goal_reach
from ropeplan.planning.plan_grasp import GraspPlan, apply_blocklist_rule, plan_grasp
from ropeplan.sim.world import World
from ropeplan.tasks.policies.base import BuiltinPolicy, TrapContext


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


class SignaturePolicy(BuiltinPolicy):
    """``signature``, ``signature-paper`` and ``always-blocklist`` (see the module's text)."""

    def at_trap(self, context: TrapContext) -> GraspPlan:
        world, method, blocklist = context.world, self.method, self.blocklist
        scene = world.scene
        current = world.signature()
        locs = world.grasp_locs()
        if method.always_blocklist:
            blocklist.add(current, locs)
        plan = plan_grasp(
            world,
            keypoint_loc=scene.keypoint_loc,
            blocklist=blocklist,
            rng=context.rng,
            config=self.plan_config(context),
            pool=context.pool,
        )
        if method.always_blocklist:
            return plan

        def whole_class() -> bool:
            return class_failed(
                world,
                goal=scene.goal_point,
                radius=scene.goal_radius,
                keypoint_loc=scene.keypoint_loc,
                near_goal=method.near_goal,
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
        )


__all__ = ["SignaturePolicy", "class_failed"]
