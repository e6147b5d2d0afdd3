"""One trial as a library call: from a spec (:class:`~ropeplan.tasks.spec.TrialSpec`: task, method, seed, scene
settings, iteration limit, robot) to a record that says what made it.

:func:`run_experiment` is what ``ropeplan run`` and every benchmark trial (``ropeplan.bench.worker``) call: it
checks the spec, seeds OMPL (once per process: run each trial in a fresh process for reproducible results), generates
the trial from its seed, runs the method, and adds the provenance to the record's ``config``: the package version,
the software versions (:func:`software_versions`), the scene as run and the settings that changed it.

Example:
    >>> spec = TrialSpec("untangle", "signature", seed=7)  # doctest: +SKIP
    >>> record = run_experiment(spec)  # doctest: +SKIP
    >>> record.success, record.config["software"]["mujoco"]  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING

from ropeplan.provenance import SOFTWARE, cpu_seconds, machine, revision, software_versions
from ropeplan.tasks.record import TrialRecord
from ropeplan.tasks.registry import robot_model, run_task
from ropeplan.tasks.robots import DEFAULT_ROBOT
from ropeplan.tasks.spec import TrialSpec
from ropeplan.timing import CLOCK, phase

if TYPE_CHECKING:
    from ropeplan.sim import Trial
    from ropeplan.tasks.recording import Recorder


def prepare(spec: TrialSpec) -> Trial:
    """Seed OMPL with the spec's seed and generate its trial (a :class:`ropeplan.sim.Trial`).

    The method, the robot (:meth:`~ropeplan.tasks.spec.TrialSpec.check`) and the scene settings are checked first, so
    a bad one fails before OMPL's one-time seeding.

    Raises:
        ValueError: for an unknown method or robot, or a bad scene setting.
        ropeplan.sim.TrialGenerationError: when no randomised attempt of the seed passes the trial checks.
    """
    from ropeplan.planning import seed_ompl
    from ropeplan.tasks.acceptance import make_task_trial

    spec.check()
    scene = spec.make_scene()
    robot = robot_model(spec.robot)
    seed_ompl(spec.seed)
    return make_task_trial(scene, spec.seed, robot=robot)


def timed_prepare(spec: TrialSpec) -> Trial:
    """:func:`prepare`, with this process's phase clock restarted and the generation timed (what
    :func:`run_experiment` does when it is not given a trial)."""
    CLOCK.reset()
    with phase("generation"):
        return prepare(spec)


def run_experiment(
    spec: TrialSpec,
    *,
    trial: Trial | None = None,
    on_iteration: Callable[[TrialRecord], None] | None = None,
    recorder: Recorder | None = None,
) -> TrialRecord:
    """Run ``spec`` (on ``trial``, from :func:`timed_prepare`, or on a trial prepared here) and return its record
    with the provenance in ``config``: ``version``, ``software``, ``provenance`` (the code's revision and the
    machine: :mod:`ropeplan.provenance`), ``scene`` (the randomised scene as run),
    ``scene_settings`` and, for a robot other than Val, ``robot``, before the protocol's and the method's
    configuration; the seconds per phase since the trial's generation began (:mod:`ropeplan.timing`) in
    ``phase_times_s``, and the CPU seconds of this process and its candidate workers while the trial ran in
    ``cpu_time_s``. ``recorder``: see :func:`~ropeplan.tasks.registry.run_task`.

    Raises:
        ValueError: for an unknown method or robot (:meth:`~ropeplan.tasks.spec.TrialSpec.check`) or a bad scene
            setting.
        ropeplan.sim.TrialGenerationError: when no randomised attempt of the seed passes the trial checks."""
    from ropeplan import __version__

    if trial is None:
        trial = timed_prepare(spec)
    else:
        spec.check()
    cpu_start = cpu_seconds()  # the trial's own cost: its generation (shared by every method, cached) is not in it
    record = run_task(
        trial.world,
        spec.task,
        spec.method,
        seed=spec.seed,
        max_iterations=spec.iterations,
        on_iteration=on_iteration,
        recorder=recorder,
    )
    record.phase_times_s = CLOCK.totals()
    record.cpu_time_s = cpu_seconds() - cpu_start
    record.config = {
        "version": __version__,
        "software": software_versions(),
        "provenance": {"revision": revision(), "machine": machine()},
        "scene": dataclasses.asdict(trial.scene),
        "scene_settings": dict(spec.scene_settings),
        **({} if spec.scene_file is None else {"scene_file": spec.scene_file}),
        **({} if spec.robot == DEFAULT_ROBOT else {"robot": spec.robot}),
        **record.config,
    }
    return record


__all__ = ["SOFTWARE", "TrialSpec", "prepare", "run_experiment", "software_versions", "timed_prepare"]
