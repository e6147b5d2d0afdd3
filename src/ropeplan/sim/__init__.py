"""The simulated world in MuJoCo: robots and ropes built in code, grasps, scenes, trials, snapshots, pictures.

Importing this package sets ``MUJOCO_GL=egl`` unless the variable is already set, because rendering without a
screen needs it before MuJoCo is first imported.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from ropeplan.sim.robot import GripperDescription, RobotDescription, ValRobot
from ropeplan.sim.rope import PULLING_HOSE, PULLING_HOSE_LEAN, THREADING_CABLE, UNTANGLE_CABLE, RopeConfig
from ropeplan.sim.scenes import (
    SCENES,
    PullingScene,
    Scene,
    ThreadingScene,
    UntangleScene,
    configure_scene,
    scene_by_name,
    scene_settings,
)
from ropeplan.sim.trial import Trial, TrialGenerationError, make_trial, make_world
from ropeplan.sim.world import Instability, InstabilityKind, KeptState, SimConfig, SimulationUnstable, Snapshot, World

__all__ = [
    "PULLING_HOSE",
    "PULLING_HOSE_LEAN",
    "SCENES",
    "THREADING_CABLE",
    "UNTANGLE_CABLE",
    "GripperDescription",
    "Instability",
    "InstabilityKind",
    "KeptState",
    "PullingScene",
    "RobotDescription",
    "RopeConfig",
    "Scene",
    "SimConfig",
    "SimulationUnstable",
    "Snapshot",
    "ThreadingScene",
    "Trial",
    "TrialGenerationError",
    "UntangleScene",
    "ValRobot",
    "World",
    "configure_scene",
    "make_trial",
    "make_world",
    "scene_by_name",
    "scene_settings",
]
