"""One benchmark trial in its own process: ``python -m ropeplan.bench.worker SPEC OUT [TRAJECTORY]``.

``SPEC`` is the trial as JSON (:meth:`ropeplan.tasks.spec.TrialSpec.to_json`); the record of
:func:`ropeplan.tasks.experiment.run_experiment` is written to the file ``OUT``, and with ``TRAJECTORY`` its states
to that file (:mod:`ropeplan.tasks.trajectory`; the record names it). The benchmark runner
(:func:`ropeplan.bench.runner.run_trial`) starts one worker per trial, since OMPL's random generator can only be
seeded once per process.

Exit status: 0 when the record was written (whatever the trial's outcome), 2 for a bad spec (a method that cannot
be made included: the benchmark records that as the harness's failure, not the method's), 3
(:data:`NO_TRIAL_EXIT`) when the seed gives no valid trial; the reason is the last line on stderr. When the
environment names the benchmark's pid (``ROPEPLAN_PARENT_PID``), the worker dies with the benchmark.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from ropeplan.files import write_atomic
from ropeplan.process import NO_TRIAL_EXIT, PARENT_ENV, die_with_parent


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) not in (2, 3):
        print("usage: python -m ropeplan.bench.worker SPEC_JSON OUT_FILE [TRAJECTORY_FILE]", file=sys.stderr)
        return 2
    if parent := os.environ.get(PARENT_ENV):
        die_with_parent(int(parent))
    from ropeplan.sim import TrialGenerationError
    from ropeplan.tasks.experiment import run_experiment, timed_prepare
    from ropeplan.tasks.spec import TrialSpec

    try:
        spec = TrialSpec(**json.loads(args[0]))
        trial = timed_prepare(spec)
    except TrialGenerationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return NO_TRIAL_EXIT
    except (ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if len(args) == 3:
        from ropeplan.tasks.trajectory import TrajectoryRecorder

        states = TrajectoryRecorder(trial.world, task=spec.task, method=spec.method, seed=spec.seed)
        record = run_experiment(spec, trial=trial, recorder=states)
        states.save(args[2])
        record.trajectory = args[2]
    else:
        record = run_experiment(spec, trial=trial)
    write_atomic(Path(args[1]), json.dumps(record.to_dict(), indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
