"""Records and stand-in trials for the fault tests: what is tested is the store, the runner and the reports, not the
planner, so trials finish at once with a made-up record."""

from __future__ import annotations

from ropeplan.bench import TrialSpec
from ropeplan.bench import resume as resume_module
from ropeplan.bench import runner as runner_module
from ropeplan.bench.store import write_record


def record(task="untangle", method="signature", seed=0, *, success=True, **config):
    """A valid record of ``method`` on ``seed``; ``config`` goes into its ``config``."""
    return {
        "task": task,
        "method": method,
        "seed": seed,
        "success": success,
        "reason": "reached" if success else "iteration limit",
        "end": "reached" if success else "iteration limit",
        "iterations": 10,
        "sim_time_s": 12.0,
        "wall_time_s": 30.0,
        "grasps": [{"left": None, "right": 1.0}],
        "config": {"scene_settings": {}, "software": resume_module.software_versions(), **config},
        "schema_version": 2,
    }


def store(root, *records):
    for r in records:
        write_record(TrialSpec(r["task"], r["method"], r["seed"]).path(root), r)


def fake_trials(monkeypatch, ran, *, make=None):
    """Replace the trial process by one that returns ``make(spec, iterations)`` (default: a success made with the
    run's iteration cap) at once; ``ran`` collects the seeds run."""

    def fake(spec, *, iterations=None, timeout=0.0, processes=None, cores=None, trajectory=None):
        ran.append(spec.seed)
        if make is not None:
            return make(spec, iterations)
        protocol = resume_module.protocol_config(spec.task, iterations)
        return record(spec.task, spec.label, spec.seed, scene_settings=spec.settings, protocol=protocol)

    monkeypatch.setattr(runner_module, "run_trial", fake)
