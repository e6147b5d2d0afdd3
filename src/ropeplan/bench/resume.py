"""Whether a kept record may stand beside the trials a benchmark runs now: the same scene settings, iteration
limit, method and loop configuration (a setting added since counts with the value that reproduces the old
behaviour: :data:`ADDED_SETTINGS`) and MuJoCo/OMPL/mink versions."""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from ropeplan.bench.spec import TrialSpec
from ropeplan.provenance import software_versions


def record_settings(record: dict[str, Any]) -> dict[str, Any]:
    """The scene settings a record was made with (``{}``: the task's defaults)."""
    return dict((record.get("config") or {}).get("scene_settings") or {})


def method_config(task: str, method: str) -> dict[str, Any] | None:
    """The configuration of ``method`` as a record stores it (``config["method"]``), or None for a method this
    installation does not know."""
    from ropeplan.tasks.registry import method_config as configured

    try:
        return json.loads(json.dumps(configured(task, method)))
    except ValueError:
        return None


ADDED_SETTINGS: dict[str, Any] = {
    "plan_grasp.execution.whole_body_closer_to": None,
    "pass_through": 0.0,
    "tip_slack": 0.0,
    "pass_through_free": None,
    "pass_through_on_rejection": False,
    "final_handover": False,
    "goal_lookahead": 0,
    "hanging": False,
    "one_grasp_classes": False,
    "unlinked_open": False,
    "reach_moves": False,
    "reach_gain": 0.05,
    "reach_attempts": 3,
    "reach_cost": 0.0,
    "lookahead_noise": None,
    "plan_grasp.motion_frames": 0.0,
    "plan_grasp.execution.motion.all_goals": False,
    "mppi_samples": None,
    "all_goals": False,
    "motion_checks": None,
    "simplify_checks": None,
    "lazy_planning": False,
    "rollout_timestep": None,
    "mppi.rollout_timestep": None,
    "plan_grasp.tamp_mppi.rollout_timestep": None,
    "plan_grasp.lazy": False,
    "plan_grasp.execution.seeded_plans": False,
    "replan_every": None,
    "mppi.replan_every": 1,
    "plan_grasp.tamp_mppi.replan_every": 1,
    "rollout_fine_steps": None,
    "mppi.rollout_fine_steps": 0,
    "plan_grasp.tamp_mppi.rollout_fine_steps": 0,
    "relink_cost": 0.0,
    "plan_grasp.weights.relink": 0.0,
    "control_duration": None,
    "mppi_horizon": None,
}
"""Settings added to a configuration after records were made without them, each with the value that reproduces
the behaviour from before it existed (checked by a person): ``whole_body_closer_to`` = None is the unrestricted
whole-body planner that Threading has always used; a Threading method's ``pass_through`` = 0 aims at the fixture's
centre, ``pass_through_free`` = None keeps the pass-through's old condition (half the tip slack),
``pass_through_on_rejection`` = False applies it whatever the disc plans found, ``tip_slack`` = 0 hands over at the
tip, ``final_handover`` = False plans nothing after the last fixture and ``lookahead_noise`` =
None is PlanGrasp's look-ahead noise; an Alg. 1 method's ``hanging`` = False is the reach rule's ball around the
goal, ``one_grasp_classes`` = False lets a two-gripper trap fail its class, ``unlinked_open`` = False lets the
untangled class fail as any other, ``reach_moves`` = False plans no reach move (its ``reach_gain`` and
``reach_attempts`` then never matter) and ``reach_cost`` = 0 adds no reach term to the grasp cost;
``plan_grasp.motion_frames`` = 0 records no motion for a video, which never changed a trial;
``plan_grasp.execution.motion.all_goals`` = False plans to a grasp's IK solutions one query each, nearest first;
an Alg. 1 method's ``mppi_samples``, ``motion_checks`` and ``simplify_checks`` = None and ``all_goals`` = False
keep the loop's settings, as every method ran before methods had speed settings of their own; so do its
``lazy_planning`` = False and ``rollout_timestep`` = None, and in the loop's configuration MPPI's (and the
look-ahead's) ``rollout_timestep`` = None predicts at the world's step, ``plan_grasp.lazy`` = False simulates every
candidate and ``plan_grasp.execution.seeded_plans`` = False plans on the process's OMPL sequence, as before
(2026-12-21); a method's ``replan_every`` and ``rollout_fine_steps`` = None keep the loop's, and the loop's MPPI
(and look-ahead) ``replan_every`` = 1 updates the plan before every control step and ``rollout_fine_steps`` = 0
(which matters only with a ``rollout_timestep``) simulates every control step at the one step, as before; a
Threading method's ``mppi_samples``, ``rollout_timestep``, ``rollout_fine_steps`` = None and ``all_goals``,
``lazy_planning`` = False are the same as a Point-reaching method's
(2026-12-21); an Alg. 1 method's ``relink_cost`` = 0 and the grasp cost's ``relink`` weight = 0 add no relink term,
the paper's cost (2026-12-21); a method's ``control_duration`` and ``mppi_horizon`` = None keep the loop's MPPI
control step and horizon (2026-12-21).
A record that lacks one of these is compared as if it had that value; any other missing, extra or different
setting makes it another experiment."""


CHANGED_DEFAULTS: dict[str, tuple[Any, Any]] = {"planning_workers": (2, None)}
"""Settings whose default changed to a value that makes the same trials: a record made with the first value counts
as made with the second (checked by a person). A loop's ``planning_workers`` = None runs 2 candidate workers when
the trial's plans are not seeded, as every record made with the fixed 2 did, and every core when they are seeded,
where the count cannot change the trial (``tests/tasks/test_threading.py`` runs one at 1, 2 and 3 workers)
(2026-12-21)."""


def config_differences(made: dict[str, Any], now: dict[str, Any], prefix: str = "") -> list[str]:
    """The (dotted) settings in which a record's configuration ``made`` differs from ``now``'s (see
    :data:`ADDED_SETTINGS` for settings a record may lack and :data:`CHANGED_DEFAULTS` for defaults that changed
    without changing the trials)."""
    out = []
    for key in sorted(set(made) | set(now)):
        name = prefix + key
        if key not in made:
            if not (name in ADDED_SETTINGS and now[key] == ADDED_SETTINGS[name]):
                out.append(name)
        elif key not in now:
            out.append(name)
        elif isinstance(made[key], dict) and isinstance(now[key], dict):
            out += config_differences(made[key], now[key], f"{name}.")
        elif made[key] != now[key] and CHANGED_DEFAULTS.get(name) != (made[key], now[key]):
            out.append(name)
    return out


def loop_config(task: str, iterations: int | None) -> dict[str, Any] | None:
    """The configuration of ``task``'s loop (Alg. 1 or 2, with PlanGrasp's, IK's and the motion planner's settings)
    as a record stores it, for a run with ``iterations``; None for a task this installation does not know."""
    from ropeplan.tasks.point_reaching import PointReachingConfig
    from ropeplan.tasks.threading import ThreadingConfig

    if task == "threading":
        made: Any = ThreadingConfig(max_iterations=iterations)
    elif task in ("pulling", "untangle"):
        made = PointReachingConfig(max_iterations=iterations)
    else:
        return None
    return json.loads(json.dumps(dataclasses.asdict(made), default=str))


CONSTRAINTS = "constraints.txt"
"""A pip constraints file a result directory may hold: the versions its records were made with (docs/results has
one), so ``pip install ".[sim]" -c DIR/constraints.txt`` installs what resumes or reproduces them."""

COMPARED_SOFTWARE = ("mujoco", "ompl", "mink")
"""The software whose versions must match for a resumed benchmark to add to a directory's records: a trial's course
changes between their releases."""


def resume_conflict(record: dict[str, Any], spec: TrialSpec, iterations: int | None) -> str | None:
    """Why the kept ``record`` cannot stand beside new trials of ``spec`` run with ``iterations`` (None: it can).

    A record made with other scene settings, another iteration limit, another configuration of its method, or other
    versions of :data:`COMPARED_SOFTWARE` than this run would use describes a different experiment. A failure
    record without a configuration (a crash before its trial started) is compared on its scene settings only.
    """
    config = record.get("config") or {}
    if (made := record_settings(record)) != spec.settings:
        return f"scene settings {made}, not {spec.settings}"
    if (robot := config.get("robot", "val")) != spec.robot:
        return f"the robot {robot!r}, not {spec.robot!r}"
    loop = config.get("threading") or config.get("point_reaching")
    if isinstance(loop, dict) and loop.get("max_iterations") != iterations:
        return f"{_limit(loop.get('max_iterations'))}, not {_limit(iterations)}"
    method = config.get("method")
    if isinstance(method, dict) and (now := method_config(spec.task, spec.method)) is not None:
        if changed := config_differences(method, now):
            return f"another configuration of {spec.label} (differing in {', '.join(changed)})"
    if isinstance(loop, dict) and (now_loop := loop_config(spec.task, iterations)) is not None:
        if changed := config_differences(loop, now_loop):
            return f"another configuration of the {spec.task} loop (differing in {', '.join(changed)})"
    return software_conflict(record)


def software_conflict(record: dict[str, Any]) -> str | None:
    """Which of :data:`COMPARED_SOFTWARE` made ``record`` in other versions than are installed here, with the
    installed ones (None: the same, or a record that does not say)."""
    sw = (record.get("config") or {}).get("software")
    if isinstance(sw, dict):
        here = software_versions()
        diff = [f"{k} {sw.get(k)}" for k in COMPARED_SOFTWARE if sw.get(k) != here.get(k)]
        if diff:
            installed = ", ".join(f"{k} {here.get(k)}" for k in COMPARED_SOFTWARE)
            return f"{', '.join(diff)} (installed here: {installed})"
    return None


def _limit(n: Any) -> str:
    return "the paper's iteration limit" if n is None else f"--iterations {n}"


__all__ = [
    "ADDED_SETTINGS",
    "CHANGED_DEFAULTS",
    "COMPARED_SOFTWARE",
    "CONSTRAINTS",
    "config_differences",
    "loop_config",
    "method_config",
    "record_settings",
    "resume_conflict",
    "software_conflict",
]
