"""Planning: IK (mink), collision-free arm motion (OMPL), grasp execution; PlanGrasp comes next."""

from ropeplan.planning.execution import ExecutionConfig, GraspOutcome, execute_grasp, follow, release
from ropeplan.planning.ik import ArmIK, IKConfig, IKResult
from ropeplan.planning.motion import MotionConfig, MotionPlan, plan_motion, seed_ompl

__all__ = [
    "ArmIK",
    "ExecutionConfig",
    "GraspOutcome",
    "IKConfig",
    "IKResult",
    "MotionConfig",
    "MotionPlan",
    "execute_grasp",
    "follow",
    "plan_motion",
    "release",
    "seed_ompl",
]
