"""Run many trials (task x method x seed), one process each, writing each record as soon as it is done.

Each trial runs as ``python -m ropeplan.bench.worker SPEC FILE`` (:mod:`ropeplan.bench.worker`, which calls
:func:`ropeplan.tasks.experiment.run_experiment`, as ``ropeplan run`` does) in a fresh process: OMPL's random
generator can only be seeded once per process, so this is what makes every trial reproducible from its seed, and a
crash, a killed worker or a hung trial (it is killed after ``timeout`` seconds) ends that trial alone, with the
reason recorded. Each record is written atomically (a temporary file renamed into place) to
``<out>/<task>/<method>/seed_<S>.json`` when its trial ends; a record that already exists is not run again, so an
interrupted benchmark resumes where it stopped, and several sessions' (or machines') runs add up in the same
directory. (One small file per trial rather than one appended file: a rename is atomic on every file system, and
results from separate runs merge as plain files, also in git.)

Trials run on a local pool of ``workers`` concurrent trial processes (default 1: a trial already uses both cores of
a small machine, for its rollouts and its candidate pool), or on Ray (``pip install 'ropeplan[ray]'``) with
``ray_address`` (``"auto"``, ``"local"`` for a new local instance, or a cluster address): each trial is a Ray task
that runs the same command on a cluster node and returns its record; a task whose worker dies is retried by Ray
once and then recorded as a failure.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

from ropeplan.bench.resume import CONSTRAINTS, resume_conflict, software_conflict
from ropeplan.bench.spec import TrialSpec
from ropeplan.bench.store import (
    TRIAL_DIR_PREFIX,
    RecordError,
    move_aside,
    read_record,
    record_files,
    remove_stale,
    write_record,
)
from ropeplan.files import inside
from ropeplan.process import CORES_ENV, NO_TRIAL_EXIT, PARENT_ENV, available_cores
from ropeplan.progress import bar as progress_bar
from ropeplan.tasks.record import SCHEMA_VERSION, TrialEnd, is_infrastructure, keep_unsaved
from ropeplan.tasks.robots import DEFAULT_ROBOT
from ropeplan.validation import MAX_ITERATIONS, MAX_WORKERS

ResultCallback = Callable[["TrialSpec", dict[str, Any], bool], None]


def trial_command(
    spec: TrialSpec, out_file: str | Path, iterations: int | None = None, trajectory: str | Path | None = None
) -> list[str]:
    """The command line that runs one trial (:mod:`ropeplan.bench.worker`) and writes its record to ``out_file``
    (and its trajectory to ``trajectory``, when given)."""
    trial = spec.to_json() if iterations is None else {**spec.to_json(), "iterations": iterations}
    command = [sys.executable, "-m", "ropeplan.bench.worker", json.dumps(trial), str(out_file)]
    return command if trajectory is None else [*command, str(trajectory)]


class TrialProcesses:
    """The process groups of the trials running now, so that all of them can be ended at once (:meth:`stop`).

    Each trial runs in a session (and so a process group) of its own; ending a trial ends its whole group, its
    candidate-simulation workers included. After :meth:`stop`, no new trial starts.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._running: set[subprocess.Popen[str]] = set()
        self.stopped = False
        self.draining = False

    def start(self, cmd: list[str], env: dict[str, str]) -> subprocess.Popen[str] | None:
        """Start ``cmd`` in a new session (None once stopped)."""
        with self._lock:
            if self.stopped:
                return None
            proc = subprocess.Popen(
                cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True
            )
            self._running.add(proc)
            return proc

    def end(self, proc: subprocess.Popen[str]) -> None:
        """Kill what is left of ``proc``'s process group (workers the trial left behind) and forget it."""
        _kill_group(proc)
        with self._lock:
            self._running.discard(proc)

    def stop(self) -> None:
        """Start no more trials and kill every running one's process group."""
        with self._lock:
            self.stopped = True
            running = list(self._running)
        for proc in running:
            _kill_group(proc)


def _kill_group(proc: subprocess.Popen[str]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def run_trial(
    spec: TrialSpec,
    *,
    iterations: int | None = None,
    timeout: float = 3600.0,
    processes: TrialProcesses | None = None,
    cores: int | None = None,
    trajectory: Path | None = None,
) -> dict[str, Any] | None:
    """Run one trial in its own process group and return its record (a failure record if it crashed or timed out).
    ``cores``: the cores its candidate workers may use where its plans are seeded (None: every core of the
    machine; :func:`~ropeplan.planning.candidate_pool.planning_worker_count`), passed as ``ROPEPLAN_CORES``.
    ``trajectory``: where to keep the trial's states (:mod:`ropeplan.tasks.trajectory`), moved there when the
    trial ends with its record, which then names the file (as beside it: give a path in the record's directory).

    The trial's temporary files (its record before it is stored, and those of its worker processes, through
    ``TMPDIR``) live in one directory, ``ropeplan-trial-<pid>-*``, removed when the trial ends; when the trial ends,
    by itself or by its time-out, whatever is left of its process group is killed. Returns None when ``processes``
    was stopped (the trial was killed by the stop, or never started): such a trial has no record.
    """
    processes = processes or TrialProcesses()
    with tempfile.TemporaryDirectory(prefix=f"{TRIAL_DIR_PREFIX}{os.getpid()}-") as tmpdir:
        out_file = Path(tmpdir) / "trial.json"
        states = None if trajectory is None else Path(tmpdir) / "trial.npz"
        scratch = Path(tmpdir) / "tmp"
        scratch.mkdir()
        env = {**os.environ, "TMPDIR": str(scratch), PARENT_ENV: str(os.getpid())}
        if cores is not None:
            env[CORES_ENV] = str(cores)
        t0 = time.perf_counter()
        proc = processes.start(trial_command(spec, out_file, iterations, states), env)
        if proc is None:
            return None
        try:
            try:
                stdout, stderr = proc.communicate(timeout=timeout)
            except subprocess.TimeoutExpired:
                _kill_group(proc)
                proc.communicate()
                if processes.stopped:
                    return None
                took = time.perf_counter() - t0
                return failed_record(spec, TrialEnd.TIMED_OUT, f" after {timeout:.0f} s", took, infrastructure=True)
        finally:
            processes.end(proc)
        if out_file.exists():
            record: dict[str, Any] = json.loads(out_file.read_text())
            if trajectory is not None and states is not None and states.exists():
                trajectory.parent.mkdir(parents=True, exist_ok=True)
                shutil.move(states, trajectory)
                record["trajectory"] = trajectory.name
            return record
        if processes.stopped:
            return None
        tail = (stderr or stdout).strip().splitlines()[-1:] or [""]
        if proc.returncode == NO_TRIAL_EXIT:
            return no_trial_record(spec, tail[0].removeprefix("error: "))
        how = f"killed by signal {-proc.returncode}" if proc.returncode < 0 else f"exit {proc.returncode}"
        # killed from outside, or the worker could not make the trial's method: the harness's failure, not the method's
        harness = proc.returncode < 0 or proc.returncode == 2
        took = time.perf_counter() - t0
        return failed_record(spec, TrialEnd.CRASHED, f" ({how}): {tail[0]}", took, infrastructure=harness)


class Interrupted(Exception):
    """A benchmark stopped by SIGINT or SIGTERM: the trials that had finished are recorded, the running ones were
    ended and have no record (a resume runs them). ``exit_code`` is the shell's 128 + signal number."""

    def __init__(self, signum: int, recorded: int) -> None:
        name = signal.Signals(signum).name
        super().__init__(f"stopped by {name}: {recorded} trial(s) recorded by this run; the same command resumes")
        self.signum, self.recorded = signum, recorded
        self.exit_code = 128 + signum


class RecordsNotWritten(OSError):
    """Finished trials whose records could not be written to the result directory (a full disk): each is kept in a
    fallback file (``fallbacks``, None for one printed on stderr), and no new trial was started after the first."""

    def __init__(self, unsaved: list[tuple[Path, Path | None]]) -> None:
        kept = "; ".join(f"{path} in {fallback or 'stderr'}" for path, fallback in unsaved)
        super().__init__(
            f"{len(unsaved)} finished record(s) could not be written, so no new trial was started; they are kept: "
            f"{kept}. Copy them into place (or free space) and the same command resumes"
        )
        self.unsaved = unsaved


def run_trials(
    specs: Iterable[TrialSpec],
    out: str | Path,
    *,
    iterations: int | None = None,
    timeout: float = 3600.0,
    workers: int = 1,
    ray_address: str | None = None,
    on_result: ResultCallback | None = None,
    on_warning: Callable[[str], None] | None = None,
    handle_signals: bool = True,
    rerun_infrastructure: bool = True,
    trajectories: bool = False,
) -> list[dict[str, Any]]:
    """Run each trial that has no record yet; return all records (old and new) in ``specs`` order. With
    ``trajectories``, each new trial's states are kept beside its record (``seed_<S>.npz``, named in the record;
    not on Ray).

    ``on_result(spec, record, reused)`` is called for each kept record first, then as each new trial ends
    (``reused`` is True for a record that was already there). A file in a trial's place that is not a valid record
    is moved aside (``<name>.corrupt``) and its trial runs again; ``on_warning`` (default: stderr) hears of it. A
    record of a trial the harness ended (:func:`~ropeplan.tasks.record.is_infrastructure`: a time-out, a killed
    process) is run again too, unless ``rerun_infrastructure`` is False. Leftovers of killed runs
    (:func:`~ropeplan.bench.store.remove_stale`) are removed first.

    One directory holds one experiment: every record already under ``out`` of the tasks in ``specs`` must have
    been made with the settings of this run (:func:`folder_conflict`), whichever seeds and methods this run covers.

    With ``handle_signals`` (when called from the main thread), SIGINT and SIGTERM stop the benchmark: no new trial
    starts, the running trials are ended (their process groups killed; they get no record), and
    :class:`Interrupted` is raised once every finished trial is recorded.

    Raises:
        ValueError: for bad arguments, or a record under ``out`` made with other settings (:func:`folder_conflict`).
        RecordsNotWritten: when a finished trial's record could not be written (it is kept in a fallback file; the
            trials running then finish and are kept likewise, and no new one starts).
        Interrupted: on SIGINT or SIGTERM.
    """
    out = Path(out)
    specs = list(specs)
    warn = on_warning or (lambda message: print(f"warning: {message}", file=sys.stderr))
    _check_arguments(workers, timeout, iterations)
    if trajectories and ray_address is not None:
        raise ValueError("trajectories: not kept for trials on Ray (run the benchmark without --ray)")
    remove_stale(out)
    _check_places(specs, out)
    if (conflict := folder_conflict(out, specs, iterations)) is not None:
        raise ValueError(conflict)
    kept, todo, corrupt = _kept(specs, out, warn, rerun_infrastructure)
    for path in corrupt:  # only once every kept record is known to fit: a refused resume changes nothing
        warn(f"moved {path} to {move_aside(path)}")
    records: dict[TrialSpec, dict[str, Any]] = {}
    for spec, record in kept:
        records[spec] = record
        if on_result is not None:
            on_result(spec, record, True)
    processes = TrialProcesses()
    unsaved: list[tuple[Path, Path | None]] = []

    def done(spec: TrialSpec, record: dict[str, Any] | None) -> None:
        if record is None:
            return
        if (fallback := _store(spec.path(out), record, warn)) is not None:
            unsaved.append(fallback)
            processes.draining = True  # the disk is full or the directory gone: no new trial, the running ones end
        records[spec] = record
        if on_result is not None:
            on_result(spec, record, False)

    caught = _run_all(
        todo, out, iterations, timeout, workers, ray_address, done, processes, handle_signals, trajectories
    )
    if unsaved:
        raise RecordsNotWritten(unsaved)
    if caught:
        recorded = sum(1 for s in todo if s in records)
        raise Interrupted(caught[0], recorded)
    return [records[s] for s in specs]


def _check_arguments(workers: int, timeout: float, iterations: int | None) -> None:
    if not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers: expected an integer in [1, {MAX_WORKERS}], got {workers!r}")
    if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
        raise ValueError(f"timeout: expected a positive number of seconds, got {timeout!r}")
    if iterations is not None and (not isinstance(iterations, int) or not 1 <= iterations <= MAX_ITERATIONS):
        raise ValueError(f"iterations: expected an integer in [1, {MAX_ITERATIONS}] or None, got {iterations!r}")


def _check_places(specs: Sequence[TrialSpec], out: Path) -> None:
    """Refuse a record's directory that a symbolic link leads out of the result directory: records are written only
    where the user named."""
    for parent in sorted({spec.path(out).parent for spec in specs}):
        if parent.exists() and not inside(parent, out):
            raise ValueError(f"{parent}: a symbolic link leads out of the result directory {out}; records stay in it")


def _kept(
    specs: Sequence[TrialSpec], out: Path, warn: Callable[[str], None], rerun_infrastructure: bool
) -> tuple[list[tuple[TrialSpec, dict[str, Any]]], list[TrialSpec], list[Path]]:
    """The records already there that are kept, the trials to run, and the files to move aside."""
    kept, todo, corrupt = [], [], []
    for spec in specs:
        path = spec.path(out)
        if not path.exists() and not path.is_symlink():
            todo.append(spec)
            continue
        try:
            record = read_record(path, task=spec.task, method=spec.label)
        except RecordError as exc:
            corrupt.append(path)
            warn(f"{exc}; it is moved aside and its trial runs again")
            todo.append(spec)
            continue
        if rerun_infrastructure and is_infrastructure(record):
            todo.append(spec)  # the harness ended it (time-out, killed): it says nothing of the method
            continue
        kept.append((spec, record))
    return kept, todo, corrupt


def folder_conflict(out: Path, specs: Sequence[TrialSpec], iterations: int | None) -> str | None:
    """Why the records already under ``out`` cannot stand beside the trials of ``specs`` (None: they can): the first
    record, in path order, of a task of ``specs`` made with other scene settings, robot, protocol (iteration cap
    included), configuration of its method (for a method of ``specs``) or MuJoCo/OMPL/mink versions
    (:func:`~ropeplan.bench.resume.resume_conflict`), naming the file and the first setting that differs. Files
    that are not records are left to the resume (those in a trial's place) and to the tables."""
    if not out.is_dir() or not specs:
        return None
    by_label: dict[tuple[str, str], TrialSpec] = {(s.task, s.label): s for s in specs}
    first = {s.task: s for s in specs}
    for task, method, files in record_files(out):
        if task not in first:
            continue
        spec = by_label.get((task, method))
        for f in files:
            try:
                record = read_record(f)
            except RecordError:
                continue
            like = spec or first[task]
            if (why := resume_conflict(record, like, iterations, same_method=spec is not None)) is not None:
                return _refusal(f, why, record, out)
    return None


def _refusal(path: Path, why: str, record: dict[str, Any], out: Path) -> str:
    advice = "give each experiment its own result directory"
    if (pins := out / CONSTRAINTS).is_file() and software_conflict(record) is not None:
        advice += f", or install the software these records were made with: pip install ... -c {pins}"
    return f"{path}: this record was made with {why}; {advice}"


def _store(path: Path, record: dict[str, Any], warn: Callable[[str], None]) -> tuple[Path, Path | None] | None:
    """Write a finished record in its place; when that fails, keep it in a fallback file, say where, and return
    (its place, the fallback)."""
    try:
        write_record(path, record)
        return None
    except OSError as exc:
        stem = f"{record.get('task')}-{record.get('method')}-seed_{record.get('seed')}"
        fallback = keep_unsaved(json.dumps(record, indent=2), stem)
        warn(f"could not write {path} ({exc.strerror or exc}); the record is kept in {fallback or 'stderr, above'}")
        return path, fallback


def _run_all(
    todo: Sequence[TrialSpec],
    out: Path,
    iterations: int | None,
    timeout: float,
    workers: int,
    ray_address: str | None,
    done: Callable[[TrialSpec, dict[str, Any] | None], None],
    processes: TrialProcesses,
    handle_signals: bool,
    trajectories: bool = False,
) -> list[int]:
    """Run ``todo`` locally or on Ray; returns the signals that stopped it (none: it ran to the end)."""
    caught: list[int] = []

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        caught.append(signum)
        processes.stop()

    previous = {}
    if handle_signals and threading.current_thread() is threading.main_thread():
        previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        if ray_address is not None:
            _run_on_ray(todo, ray_address, iterations, timeout, done, processes)
        else:
            _run_locally(todo, workers, iterations, timeout, done, processes, out if trajectories else None)
    finally:
        processes.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return caught


def _run_locally(
    todo: Sequence[TrialSpec],
    workers: int,
    iterations: int | None,
    timeout: float,
    done: Callable[[TrialSpec, dict[str, Any] | None], None],
    processes: TrialProcesses,
    trajectories: Path | None = None,
) -> None:
    """Run ``todo`` on ``workers`` concurrent trial processes; with ``trajectories`` (the result directory), each
    trial's states beside its record."""
    cores = max(1, available_cores() // workers) if workers > 1 else None  # concurrent trials share the cores
    with ThreadPoolExecutor(workers) as pool:  # threads that each wait on one trial process
        futures: dict[Future[dict[str, Any] | None], TrialSpec] = {}
        queue = list(todo)
        while queue or futures:
            while queue and len(futures) < workers and not (processes.stopped or processes.draining):
                spec = queue.pop(0)
                job = pool.submit(
                    run_trial,
                    spec,
                    iterations=iterations,
                    timeout=timeout,
                    processes=processes,
                    cores=cores,
                    trajectory=None if trajectories is None else spec.path(trajectories).with_suffix(".npz"),
                )
                futures[job] = spec
            if not futures:
                return
            finished, _ = wait(futures, return_when=FIRST_COMPLETED)
            for f in finished:
                done(futures.pop(f), f.result())


def _trial_on_ray(spec: TrialSpec, iterations: int | None, timeout: float) -> dict[str, Any] | None:
    """:func:`run_trial` with positional arguments, as a Ray task takes them; the trial's candidate workers get two
    cores, a trial's share on a node started with ``ray start --num-cpus <cores / 2>`` (docs/performance.md)."""
    return run_trial(spec, iterations=iterations, timeout=timeout, cores=2)


def _run_on_ray(
    todo: Sequence[TrialSpec],
    address: str,
    iterations: int | None,
    timeout: float,
    done: Callable[[TrialSpec, dict[str, Any] | None], None],
    processes: TrialProcesses,
) -> None:
    try:
        import ray
    except ImportError as exc:
        raise ValueError(f"ray_address: Ray is not installed ({exc}); pip install 'ropeplan[ray]'") from None
    if not ray.is_initialized():
        ray.init(address=None if address == "local" else address, log_to_driver=False)
    remote = ray.remote(num_cpus=1, max_retries=1)(_trial_on_ray)
    pending = {remote.remote(spec, iterations, timeout): spec for spec in todo}
    try:
        while pending and not processes.stopped:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            for ref in ready:
                spec = pending.pop(ref)
                try:
                    record = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the worker died (twice) or the task could not run
                    lost = f" (Ray worker lost): {type(exc).__name__}"
                    record = failed_record(spec, TrialEnd.CRASHED, lost, infrastructure=True)
                done(spec, record)
    finally:
        for ref in pending:  # stopped: the remaining tasks are cancelled, their trials killed with their workers
            ray.cancel(ref, force=True)


def failed_record(
    spec: TrialSpec, end: TrialEnd, detail: str = "", wall_time: float = 0.0, *, infrastructure: bool = False
) -> dict[str, Any]:
    """The record of a trial that produced none of its own: it ended with ``end`` (``reason``: its words, then
    ``detail``). With ``infrastructure`` (a time-out, a killed process, a method the trial's process could not make)
    the record says ``"infrastructure": true``: the harness ended the trial, not its method
    (:func:`~ropeplan.tasks.record.is_infrastructure`)."""
    return {
        "task": spec.task,
        "method": spec.label,
        "seed": spec.seed,
        "success": False,
        "reason": f"{end.value}{detail}",
        "end": end.value,
        "iterations": 0,
        "sim_time_s": 0.0,
        "wall_time_s": wall_time,
        "grasps": [],
        "config": {"scene_settings": spec.settings, **({} if spec.robot == DEFAULT_ROBOT else {"robot": spec.robot})},
        "schema_version": SCHEMA_VERSION,
        **({"infrastructure": True} if infrastructure else {}),
    }


def no_trial_record(spec: TrialSpec, reason: str) -> dict[str, Any]:
    """The record of a seed that gives no valid trial (``ropeplan run`` exit status 3): kept, so that a resumed
    benchmark does not try again, but marked ``"valid": False``, which leaves it out of every summary (it says
    nothing about the method; the same seed has no trial for any method)."""
    return {**failed_record(spec, TrialEnd.NO_TRIAL, f": {reason}"), "valid": False}


class Progress:
    """What a benchmark reports per trial: one line per finished trial (done/total, successes so far, the ETA from
    the mean trial time of this run, kept records counting as done but not in the ETA, and the trial's outcome),
    under a :func:`ropeplan.progress.bar` over the trials when ``stream`` is a terminal."""

    def __init__(self, total: int, *, width: int = 24, stream: TextIO | None = None) -> None:
        self.total, self.width = total, width
        self.stream = stream or sys.stdout
        self.done = self.successes = self.ran = 0
        self.t0 = time.perf_counter()
        self.bar = progress_bar(total, desc="trials", unit="trial", stream=self.stream)

    def update(self, spec: TrialSpec, record: dict[str, Any], reused: bool) -> str:
        self.done += 1
        self.successes += bool(record.get("success"))
        self.ran += not reused
        elapsed = time.perf_counter() - self.t0
        left = self.total - self.done
        eta = "-" if not self.ran else _minutes(elapsed / self.ran * left)
        filled = round(self.width * self.done / max(self.total, 1))
        outcome = "success" if record.get("success") else f"failure ({record.get('reason', '')})"
        line = (
            f"[{'#' * filled}{'.' * (self.width - filled)}] {self.done}/{self.total} trials, {self.successes} "
            f"successes, ETA {eta} | {'kept' if reused else 'ran '} {spec.task} {spec.label} seed {spec.seed}: "
            f"{outcome}, {record.get('wall_time_s', 0.0):.0f} s"
        )
        if self.bar is None:
            print(line, file=self.stream, flush=True)
        else:
            self.bar.write(line.split("| ", 1)[1], file=self.stream)
            self.bar.set_postfix_str(f"{self.successes} successes")
            self.bar.update(1)
            if self.done >= self.total:
                self.bar.close()
        return line


def _minutes(seconds: float) -> str:
    return f"{seconds / 60:.1f} min"


__all__ = [
    "Interrupted",
    "Progress",
    "RecordsNotWritten",
    "TrialProcesses",
    "TrialSpec",
    "failed_record",
    "folder_conflict",
    "no_trial_record",
    "run_trial",
    "run_trials",
    "trial_command",
]
