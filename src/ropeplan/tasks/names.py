"""The names of the tasks, robots and built-in methods, without importing what runs them.

The command line takes its choices from here, so that ``ropeplan --help`` and the commands that need no simulator
work without MuJoCo; :mod:`ropeplan.tasks.registry` maps the same names to their classes and configurations (a test
checks that the two agree).
"""

from __future__ import annotations

TASKS = ("pulling", "untangle", "threading")
"""The paper's tasks."""
ROBOTS = ("val", "openarm")
"""The robots a trial can run on: the paper's dual-arm Val (default) and OpenArm (``pip install
'ropeplan[openarm]'``)."""
POINT_REACHING_METHODS = ("signature", "signature-paper", "always-blocklist", "no-signature", "tamp5", "tamp50")
"""Alg. 1's methods (Pulling, Untangle), in the paper's table order (:data:`ropeplan.tasks.point_reaching.METHODS`)."""
THREADING_METHODS = ("signature", "signature-paper", "wang", "tamp5", "tamp50")
"""Alg. 2's methods (:data:`ropeplan.tasks.threading.THREADING_METHODS`)."""
POLICY_TASKS = ("pulling", "untangle", "point_reaching", "threading")
"""The tasks whose methods are policies (:mod:`ropeplan.tasks.policies`), so that a plug-in method can run on them:
Alg. 1's (a scene file's task is ``point_reaching``) with a ``RegraspPolicy``, Threading with a
``ThreadingPolicy``."""


def method_names(task: str) -> tuple[str, ...]:
    """The built-in methods of a task (a scene file's ``point_reaching`` has Alg. 1's).

    Raises:
        ValueError: for an unknown task.
    """
    if task == "threading":
        return THREADING_METHODS
    if task in POLICY_TASKS:
        return POINT_REACHING_METHODS
    raise ValueError(f"task: unknown task {task!r}; known tasks are {list(TASKS)}")


__all__ = ["POINT_REACHING_METHODS", "POLICY_TASKS", "ROBOTS", "TASKS", "THREADING_METHODS", "method_names"]
