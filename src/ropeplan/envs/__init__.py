"""Gymnasium environments of the paper's tasks (``pip install 'ropeplan[gym]'``).

Importing this package registers ``ropeplan/Pulling-v0``, ``ropeplan/Untangle-v0`` and ``ropeplan/Threading-v0``
(:class:`RopeEnv`; actions, observations, rewards and episodes in :mod:`ropeplan.envs.environment`)::

    import gymnasium
    import ropeplan.envs  # registers the environments

    env = gymnasium.make("ropeplan/Untangle-v0", render_mode="rgb_array")
    obs, info = env.reset(options={"trial": 7})  # the trial of `ropeplan run untangle --seed 7`

Keyword arguments of :class:`RopeEnv` pass through ``gymnasium.make`` (``robot``, ``scene_settings``,
``max_iterations``, ``grasp_dynamics``, ...). ``gymnasium.make("ropeplan.envs:ropeplan/Untangle-v0")`` imports this
package itself. No other part of ropeplan imports it.
"""

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - depends on the installed extras
    raise ImportError(f"ropeplan.envs needs Gymnasium ({exc}): pip install 'ropeplan[gym]'") from exc

from ropeplan.envs.environment import ENV_IDS, STEP_DURATION, TRIAL_CACHE, RopeEnv
from ropeplan.envs.observation import Observer, encode_signature
from ropeplan.envs.subgoal import SubgoalTracker
from ropeplan.envs.transition import Readout, transition_result

for _id, _task in ENV_IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point="ropeplan.envs.environment:RopeEnv", kwargs={"task": _task})

__all__ = [
    "ENV_IDS",
    "STEP_DURATION",
    "TRIAL_CACHE",
    "Observer",
    "Readout",
    "RopeEnv",
    "SubgoalTracker",
    "encode_signature",
    "transition_result",
]
