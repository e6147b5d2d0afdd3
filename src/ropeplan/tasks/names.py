"""The names of the tasks, without importing what runs them (the methods' are in :mod:`ropeplan.tasks.methods`,
the robots' in :mod:`ropeplan.tasks.robots`).

The command line takes its choices from here, so that ``ropeplan --help`` and the commands that need no simulator
work without MuJoCo; :mod:`ropeplan.tasks.registry` maps the same names to what runs them.
"""

from __future__ import annotations

TASKS = ("pulling", "untangle", "threading")
"""The paper's tasks."""
POLICY_TASKS = ("pulling", "untangle", "point_reaching", "threading")
"""The tasks whose methods are policies (:mod:`ropeplan.tasks.policies`), so that a plug-in method can run on them:
Alg. 1's (a scene file's task is ``point_reaching``) with a ``RegraspPolicy``, Threading with a
``ThreadingPolicy``."""


__all__ = ["POLICY_TASKS", "TASKS"]
