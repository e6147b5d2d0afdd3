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

import dataclasses
import json
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ropeplan.bench.stats import paired_rows, paired_table, wilson_interval
from ropeplan.bench.store import (
    TRIAL_DIR_PREFIX,
    RecordError,
    load_records,
    move_aside,
    read_record,
    remove_stale,
    write_record,
)
from ropeplan.process import NO_TRIAL_EXIT, PARENT_ENV
from ropeplan.provenance import software_versions

ResultCallback = Callable[["TrialSpec", dict[str, Any], bool], None]


@dataclass(frozen=True)
class TrialSpec:
    """One trial to run.

    Attributes:
        scene: scene settings that differ from the task's defaults, as ``(name, JSON value)`` pairs (see
            :func:`ropeplan.sim.configure_scene`), e.g. ``(("route_levels", "[1]"),)``; a record keeps them in
            ``config["scene_settings"]``, and a directory's records must all have been made with the same ones.
        robot: ``"val"`` (the paper's) or ``"openarm"``; a record of another robot says so in ``config["robot"]``,
            and a directory's records must all have been made with the same one.
    """

    task: str
    method: str
    seed: int
    scene: tuple[tuple[str, str], ...] = ()
    robot: str = "val"

    @classmethod
    def with_settings(
        cls, task: str, method: str, seed: int, settings: dict[str, Any] | None = None, robot: str = "val"
    ) -> TrialSpec:
        """A spec whose scene settings are given as a dict of values."""
        pairs = tuple(sorted((k, json.dumps(v)) for k, v in (settings or {}).items()))
        return cls(task, method, seed, pairs, robot)

    @property
    def settings(self) -> dict[str, Any]:
        """The scene settings as a dict of (JSON) values."""
        return {k: json.loads(v) for k, v in self.scene}

    @property
    def label(self) -> str:
        """The method's name in records and directories (a plug-in's class ``name``; ``method`` is its spec)."""
        from ropeplan.tasks.registry import method_label

        return method_label(self.method)

    def path(self, out: Path) -> Path:
        return Path(out) / self.task / self.label / f"seed_{self.seed}.json"


def software_summary(records: Iterable[dict[str, Any]]) -> str:
    """One line on which MuJoCo and OMPL versions made ``records``, with counts, e.g. ``"mujoco 4.1.0, ompl
    2.0.1: 25 records"``; records from before versions were recorded count as ``"not recorded"``."""
    counts: dict[str, int] = {}
    for r in records:
        sw = (r.get("config") or {}).get("software")
        key = f"mujoco {sw.get('mujoco')}, ompl {sw.get('ompl')}" if sw else "not recorded"
        counts[key] = counts.get(key, 0) + 1
    return "; ".join(f"{key}: {n} record{'s' if n != 1 else ''}" for key, n in sorted(counts.items()))


def records_software(out: str | Path) -> str:
    """:func:`software_summary` of the valid records under ``out``."""
    return software_summary(r for recs in load_records(out).values() for r in recs)


def record_settings(record: dict[str, Any]) -> dict[str, Any]:
    """The scene settings a record was made with (``{}``: the task's defaults)."""
    return dict((record.get("config") or {}).get("scene_settings") or {})


def trial_command(spec: TrialSpec, out_file: str | Path, iterations: int | None = None) -> list[str]:
    """The command line that runs one trial (:mod:`ropeplan.bench.worker`) and writes its record to ``out_file``."""
    trial = {
        "task": spec.task,
        "method": spec.method,
        "seed": spec.seed,
        "scene_settings": spec.settings,
        "iterations": iterations,
        "robot": spec.robot,
    }
    return [sys.executable, "-m", "ropeplan.bench.worker", json.dumps(trial), str(out_file)]


class TrialProcesses:
    """The process groups of the trials running now, so that all of them can be ended at once (:meth:`stop`).

    Each trial runs in a session (and so a process group) of its own; ending a trial ends its whole group, its
    candidate-simulation workers included. After :meth:`stop`, no new trial starts.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._running: set[subprocess.Popen[str]] = set()
        self.stopped = False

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
) -> dict[str, Any] | None:
    """Run one trial in its own process group and return its record (a failure record if it crashed or timed out).

    The trial's temporary files (its record before it is stored, and those of its worker processes, through
    ``TMPDIR``) live in one directory, ``ropeplan-trial-<pid>-*``, removed when the trial ends; when the trial ends,
    by itself or by its time-out, whatever is left of its process group is killed. Returns None when ``processes``
    was stopped (the trial was killed by the stop, or never started): such a trial has no record.
    """
    processes = processes or TrialProcesses()
    with tempfile.TemporaryDirectory(prefix=f"{TRIAL_DIR_PREFIX}{os.getpid()}-") as tmpdir:
        out_file = Path(tmpdir) / "trial.json"
        scratch = Path(tmpdir) / "tmp"
        scratch.mkdir()
        env = {**os.environ, "TMPDIR": str(scratch), PARENT_ENV: str(os.getpid())}
        t0 = time.perf_counter()
        proc = processes.start(trial_command(spec, out_file, iterations), env)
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
                return failed_record(spec, f"timed out after {timeout:.0f} s", time.perf_counter() - t0)
        finally:
            processes.end(proc)
        if out_file.exists():
            return json.loads(out_file.read_text())
        if processes.stopped:
            return None
        tail = (stderr or stdout).strip().splitlines()[-1:] or [""]
        if proc.returncode == NO_TRIAL_EXIT:
            return no_trial_record(spec, tail[0].removeprefix("error: "))
        how = f"killed by signal {-proc.returncode}" if proc.returncode < 0 else f"exit {proc.returncode}"
        return failed_record(spec, f"crashed ({how}): {tail[0]}", time.perf_counter() - t0)


class Interrupted(Exception):
    """A benchmark stopped by SIGINT or SIGTERM: the trials that had finished are recorded, the running ones were
    ended and have no record (a resume runs them). ``exit_code`` is the shell's 128 + signal number."""

    def __init__(self, signum: int, recorded: int) -> None:
        name = signal.Signals(signum).name
        super().__init__(f"stopped by {name}: {recorded} trial(s) recorded by this run; the same command resumes")
        self.signum, self.recorded = signum, recorded
        self.exit_code = 128 + signum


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
    "final_handover": False,
    "hanging": False,
    "one_grasp_classes": False,
    "unlinked_open": False,
    "reach_moves": False,
    "reach_gain": 0.05,
    "reach_attempts": 3,
    "lookahead_noise": None,
    "plan_grasp.motion_frames": 0.0,
}
"""Settings added to a configuration after records were made without them, each with the value that reproduces
the behaviour from before it existed (checked by a person: ``whole_body_closer_to`` = None is the unrestricted
whole-body planner that Threading has always used; a Threading method's ``pass_through`` = 0 aims at the fixture's
centre, ``tip_slack`` = 0 hands over at the tip and ``final_handover`` = False plans nothing after the last fixture,
as before they existed; an Alg. 1 method's ``hanging`` = False is the reach rule's ball around the goal and
``one_grasp_classes`` = False lets a two-gripper trap fail its class, as before either existed, and ``unlinked_open`` =
False lets the untangled class fail as any other and ``reach_moves`` = False plans no reach move (its ``reach_gain``
and ``reach_attempts`` then never matter), as before they existed; a Threading
method's ``lookahead_noise`` = None is PlanGrasp's look-ahead noise, as before; ``plan_grasp.motion_frames`` = 0
records no motion for a video, which never changed a trial). A record that
lacks one of these is compared as if it had that value; any other missing, extra or different setting makes it
another experiment."""


def config_differences(made: dict[str, Any], now: dict[str, Any], prefix: str = "") -> list[str]:
    """The (dotted) settings in which a record's configuration ``made`` differs from ``now``'s (see
    :data:`ADDED_SETTINGS` for settings a record may lack)."""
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
        elif made[key] != now[key]:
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
    if isinstance(sw := config.get("software"), dict):
        here = software_versions()
        diff = [f"{k} {sw.get(k)}" for k in COMPARED_SOFTWARE if sw.get(k) != here.get(k)]
        if diff:
            installed = ", ".join(f"{k} {here.get(k)}" for k in COMPARED_SOFTWARE)
            return f"{', '.join(diff)} (installed here: {installed})"
    return None


def _limit(n: Any) -> str:
    return "the paper's iteration limit" if n is None else f"--iterations {n}"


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
) -> list[dict[str, Any]]:
    """Run each trial that has no record yet; return all records (old and new) in ``specs`` order.

    ``on_result(spec, record, reused)`` is called for each kept record first, then as each new trial ends
    (``reused`` is True for a record that was already there). A file in a trial's place that is not a valid record
    is moved aside (``<name>.corrupt``) and its trial runs again; ``on_warning`` (default: stderr) hears of it.
    Leftovers of killed runs (:func:`~ropeplan.bench.store.remove_stale`) are removed first.

    With ``handle_signals`` (when called from the main thread), SIGINT and SIGTERM stop the benchmark: no new trial
    starts, the running trials are ended (their process groups killed; they get no record), and
    :class:`Interrupted` is raised once every finished trial is recorded.

    Raises:
        ValueError: for bad arguments, or a kept record made with other settings (:func:`resume_conflict`).
        Interrupted: on SIGINT or SIGTERM.
    """
    out = Path(out)
    specs = list(specs)
    warn = on_warning or (lambda message: print(f"warning: {message}", file=sys.stderr))
    if workers < 1:
        raise ValueError(f"workers: expected at least 1, got {workers}")
    if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
        raise ValueError(f"timeout: expected a positive number of seconds, got {timeout!r}")
    if iterations is not None and (not isinstance(iterations, int) or iterations < 1):
        raise ValueError(f"iterations: expected a positive integer or None, got {iterations!r}")
    remove_stale(out)
    records: dict[TrialSpec, dict[str, Any]] = {}
    kept: list[tuple[TrialSpec, dict[str, Any]]] = []
    corrupt: list[Path] = []
    todo = []
    for spec in specs:
        path = spec.path(out)
        if not path.exists():
            todo.append(spec)
            continue
        try:
            record = read_record(path, task=spec.task, method=spec.label)
        except RecordError as exc:
            corrupt.append(path)
            warn(f"{exc}; it is moved aside and its trial runs again")
            todo.append(spec)
            continue
        if (why := resume_conflict(record, spec, iterations)) is not None:
            raise ValueError(f"{path}: this record was made with {why}; give each experiment its own result directory")
        kept.append((spec, record))
    for path in corrupt:  # only once every kept record is known to fit: a refused resume changes nothing
        warn(f"moved {path} to {move_aside(path)}")
    for spec, record in kept:
        records[spec] = record
        if on_result is not None:
            on_result(spec, record, True)
    recorded = 0

    def done(spec: TrialSpec, record: dict[str, Any] | None) -> None:
        nonlocal recorded
        if record is None:
            return
        write_record(spec.path(out), record)
        records[spec] = record
        recorded += 1
        if on_result is not None:
            on_result(spec, record, False)

    processes = TrialProcesses()
    caught: list[int] = []

    def on_signal(signum: int, _frame: Any) -> None:
        caught.append(signum)
        processes.stop()

    previous = {}
    if handle_signals and threading.current_thread() is threading.main_thread():
        previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        if ray_address is not None:
            _run_on_ray(todo, ray_address, iterations, timeout, done, processes)
        else:
            _run_locally(todo, workers, iterations, timeout, done, processes)
    finally:
        processes.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if caught:
        raise Interrupted(caught[0], recorded)
    return [records[s] for s in specs]


def _run_locally(
    todo: Sequence[TrialSpec],
    workers: int,
    iterations: int | None,
    timeout: float,
    done: Callable[[TrialSpec, dict[str, Any] | None], None],
    processes: TrialProcesses,
) -> None:
    with ThreadPoolExecutor(workers) as pool:  # threads that each wait on one trial process
        futures: dict[Future[dict[str, Any] | None], TrialSpec] = {}
        queue = list(todo)
        while queue or futures:
            while queue and len(futures) < workers and not processes.stopped:
                spec = queue.pop(0)
                job = pool.submit(run_trial, spec, iterations=iterations, timeout=timeout, processes=processes)
                futures[job] = spec
            if not futures:
                return
            finished, _ = wait(futures, return_when=FIRST_COMPLETED)
            for f in finished:
                done(futures.pop(f), f.result())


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
    remote = ray.remote(num_cpus=1, max_retries=1)(run_trial)
    pending = {remote.remote(spec, iterations=iterations, timeout=timeout): spec for spec in todo}
    try:
        while pending and not processes.stopped:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            for ref in ready:
                spec = pending.pop(ref)
                try:
                    record = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the worker died (twice) or the task could not run
                    record = failed_record(spec, f"crashed (Ray worker lost): {type(exc).__name__}")
                done(spec, record)
    finally:
        for ref in pending:  # stopped: the remaining tasks are cancelled, their trials killed with their workers
            ray.cancel(ref, force=True)


def failed_record(spec: TrialSpec, reason: str, wall_time: float = 0.0) -> dict[str, Any]:
    """The record of a trial that produced none of its own."""
    return {
        "task": spec.task,
        "method": spec.label,
        "seed": spec.seed,
        "success": False,
        "reason": reason,
        "iterations": 0,
        "sim_time_s": 0.0,
        "wall_time_s": wall_time,
        "grasps": [],
        "config": {"scene_settings": spec.settings, **({} if spec.robot == "val" else {"robot": spec.robot})},
    }


def no_trial_record(spec: TrialSpec, reason: str) -> dict[str, Any]:
    """The record of a seed that gives no valid trial (``ropeplan run`` exit status 3): kept, so that a resumed
    benchmark does not try again, but marked ``"valid": False``, which leaves it out of every summary (it says
    nothing about the method; the same seed has no trial for any method)."""
    return {**failed_record(spec, f"no valid trial: {reason}"), "valid": False}


class Progress:
    """A one-line progress bar over trials: done/total, successes so far, and the ETA from the mean trial time of
    this run (kept records count as done but not in the ETA)."""

    def __init__(self, total: int, *, width: int = 24, stream: Any = None) -> None:
        self.total, self.width = total, width
        self.stream = stream or sys.stdout
        self.done = self.successes = self.ran = 0
        self.t0 = time.perf_counter()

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
        print(line, file=self.stream, flush=True)
        return line


def _minutes(seconds: float) -> str:
    return f"{seconds / 60:.1f} min"


def invalid_seeds(out: str | Path) -> dict[str, list[int]]:
    """Per task, the seeds whose records say they gave no valid trial (:func:`no_trial_record`), for any method."""
    seeds: dict[str, set[int]] = {}
    for (task, _), recs in load_records(out, invalid=True).items():
        seeds.setdefault(task, set()).update(int(r["seed"]) for r in recs)
    return {task: sorted(v) for task, v in sorted(seeds.items())}


def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    if not values:
        return float("nan"), float("nan")
    mean = sum(values) / len(values)
    var = sum((v - mean) ** 2 for v in values) / (len(values) - 1) if len(values) > 1 else 0.0
    return mean, math.sqrt(var)


def summarize(
    out: str | Path, by: str | None = None, *, skipped: list[RecordError] | None = None
) -> list[dict[str, Any]]:
    """One row per (task, method) over the records under ``out``, as in the paper's tables: successes out of
    trials with the 95 % Wilson interval of the rate, and mean and std of wall time and simulated time (minutes)
    and of grasp changes; also the median wall time.

    With ``by`` (a scene setting of the records, e.g. ``"route_level"``), one row per (task, method, value), the
    value in ``row["group"]`` and the setting's name in ``row["by"]``; a record without it (a trial that crashed
    before its scene was made) is grouped under ``None``.

    Files that are not valid records are left out (and appended to ``skipped`` when it is given).
    """
    rows = []
    for (task, method), all_recs in load_records(out, skipped=skipped).items():
        for group, recs in _grouped(all_recs, by):
            row = {"task": task, "method": method, **({} if by is None else {"by": by, "group": group})}
            rows.append({**row, **_summary(recs)})
    return rows


def _grouped(recs: list[dict[str, Any]], by: str | None) -> list[tuple[Any, list[dict[str, Any]]]]:
    if by is None:
        return [(None, recs)]
    groups: dict[str, tuple[Any, list[dict[str, Any]]]] = {}
    for r in recs:
        value = ((r.get("config") or {}).get("scene") or {}).get(by)
        groups.setdefault(json.dumps(value), (value, []))[1].append(r)
    return [groups[k] for k in sorted(groups)]


def _summary(recs: list[dict[str, Any]]) -> dict[str, Any]:
    """The numbers of one row of :func:`summarize`."""
    ok = sum(bool(r["success"]) for r in recs)
    lo, hi = wilson_interval(ok, len(recs))
    wall = [r["wall_time_s"] / 60 for r in recs]
    row: dict[str, Any] = {"success": ok, "trials": len(recs)}
    row["rate_low"], row["rate_high"] = lo, hi
    row["wall_mean"], row["wall_std"] = _mean_std(wall)
    row["wall_median"] = statistics.median(wall)
    row["sim_mean"], row["sim_std"] = _mean_std([r["sim_time_s"] / 60 for r in recs])
    row["grasps_mean"], row["grasps_std"] = _mean_std([max(len(r["grasps"]) - 1, 0) for r in recs])
    return row


def _subgoal_elements(scene: dict[str, Any]) -> list[list[list[int]]]:
    """The elements of each threading subgoal's signature, from a record's scene settings.

    A Threading scene's obstacle loops are ``loop1 .. loopN``, one per fixture in the order of ``fixtures``
    (``ThreadingScene.skeleton``); subgoal k links the first k + 1 names of ``threading_order`` once each.
    """
    names = [f"loop{k}" for k in range(1, len(scene["fixtures"]) + 1)]
    order = list(scene["threading_order"])
    return [[[1 if n in order[: k + 1] else 0 for n in names]] for k in range(len(order))]


def stages(out: str | Path) -> list[dict[str, Any]]:
    """Per threading (task, method) and fixture, over the records under ``out``: how many trials reached that
    stage (a milestone for the fixture) and in how many the first such milestone had the subgoal's signature
    (the fixture really threaded, the earlier ones still threaded). Records of tasks without fixtures are skipped.

    This is where Wang et al.'s and TAMP's hand-overs go wrong: they count a fixture as done when the hand-over
    at the tip works, whatever the signature.
    """
    rows = []
    for (task, method), recs in load_records(out).items():
        scenes = [(r.get("config") or {}).get("scene") or {} for r in recs]
        known = [sc for sc in scenes if "threading_order" in sc and "fixtures" in sc]
        if not known:
            continue
        order = list(known[0]["threading_order"])
        counts = [{"reached": 0, "threaded": 0} for _ in order]
        for rec, sc in zip(recs, scenes, strict=True):
            if sc not in known:
                continue  # a trial that crashed before it started: it reached no stage
            goals = _subgoal_elements(sc)
            first: dict[int, dict[str, Any]] = {}
            for m in rec.get("milestones", []):
                first.setdefault(int(m["subgoal"]), m)
            for k, m in first.items():
                if 0 <= k < len(counts):
                    counts[k]["reached"] += 1
                    counts[k]["threaded"] += sorted(m["signature"]) == goals[k]
        for k, c in enumerate(counts):
            rows.append({"task": task, "method": method, "stage": k + 1, "fixture": order[k], "trials": len(recs), **c})
    return rows


def phases(out: str | Path) -> list[dict[str, Any]]:
    """Per (task, method), over the records under ``out`` that keep them (``phase_times_s``, since 2026-12-16): the
    mean seconds of work per phase (:mod:`ropeplan.timing`) and the mean wall time of a trial."""
    from ropeplan.timing import PHASES

    rows = []
    for (task, method), recs in load_records(out).items():
        timed = [r for r in recs if isinstance(r.get("phase_times_s"), dict) and r["phase_times_s"]]
        if not timed:
            continue
        names = [p for p in PHASES if any(p in r["phase_times_s"] for r in timed)]
        mean = {p: sum(float(r["phase_times_s"].get(p, 0.0)) for r in timed) / len(timed) for p in names}
        wall = sum(float(r["wall_time_s"]) for r in timed) / len(timed)
        rows.append({"task": task, "method": method, "trials": len(timed), "of": len(recs), "wall": wall, **mean})
    return rows


def phase_table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of :func:`phases` rows (seconds per trial, means)."""
    from ropeplan.timing import PHASES

    names = [p for p in PHASES if any(p in r for r in rows)]
    lines = [
        "| task | method | trials | wall (s) | " + " | ".join(n.replace("_", " ") for n in names) + " |",
        "|---|---|---|---|" + "---|" * len(names),
    ]
    for r in rows:
        cells = " | ".join(f"{r[n]:.1f}" if n in r else "-" for n in names)
        lines.append(f"| {r['task']} | {r['method']} | {r['trials']}/{r['of']} | {r['wall']:.1f} | {cells} |")
    return "\n".join(lines)


def stage_table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of :func:`stages` rows."""
    lines = [
        "| task | method | stage | fixture | trials that reached it | of which threaded (subgoal signature) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['task']} | {r['method']} | {r['stage']} | {r['fixture']} | {r['reached']}/{r['trials']} | "
            f"{r['threaded']}/{r['reached']} |"
        )
    return "\n".join(lines)


def table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table of :func:`summarize` rows, in the paper's format."""
    by = next((r["by"] for r in rows if "by" in r), None)
    lines = [
        f"| task | method |{f' {by} |' if by else ''} success | 95 % interval | wall time (min) | median wall (min) "
        "| sim time (min) | grasp changes |",
        "|---|---|---|---|---|---|---|---|" + ("---|" if by else ""),
    ]
    for r in rows:
        group = f" {json.dumps(r.get('group'))} |" if by else ""
        lines.append(
            f"| {r['task']} | {r['method']} |{group} {r['success']}/{r['trials']} | "
            f"{100 * r['rate_low']:.0f}-{100 * r['rate_high']:.0f} % | {r['wall_mean']:.1f} ({r['wall_std']:.1f}) | "
            f"{r['wall_median']:.1f} | {r['sim_mean']:.1f} ({r['sim_std']:.1f}) | "
            f"{r['grasps_mean']:.1f} ({r['grasps_std']:.1f}) |"
        )
    return "\n".join(lines)


CSV_COLUMNS = (
    "task",
    "method",
    "success",
    "trials",
    "rate_low",
    "rate_high",
    "wall_mean",
    "wall_std",
    "wall_median",
    "sim_mean",
    "sim_std",
    "grasps_mean",
    "grasps_std",
)


def csv_table(rows: Sequence[dict[str, Any]]) -> str:
    """The :func:`summarize` rows as CSV (times in minutes)."""
    lines = [",".join(CSV_COLUMNS)]
    for r in rows:
        lines.append(",".join(str(r[c]) if isinstance(r[c], str | int) else f"{r[c]:.4f}" for c in CSV_COLUMNS))
    return "\n".join(lines) + "\n"


def plots(out: str | Path, dest: str | Path) -> list[Path]:
    """Per task, two PNGs in ``dest``: the success rate per method with its 95 % interval, and the wall-time
    distribution per method. Needs matplotlib (``pip install 'ropeplan[report]'``)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ValueError(f"plots need matplotlib ({exc}): pip install 'ropeplan[report]'") from None
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    groups = load_records(out)
    rows = summarize(out)
    written = []
    for task in sorted({t for t, _ in groups}):
        task_rows = [r for r in rows if r["task"] == task]
        names = [r["method"] for r in task_rows]
        rate = [r["success"] / r["trials"] for r in task_rows]
        err = [
            [max(0.0, p - r["rate_low"]) for p, r in zip(rate, task_rows, strict=True)],
            [max(0.0, r["rate_high"] - p) for p, r in zip(rate, task_rows, strict=True)],
        ]
        fig, ax = plt.subplots(figsize=(max(3.6, 1.2 + 1.1 * len(names)), 3.2))
        ax.bar(names, rate, yerr=err, capsize=4, color="#4a7ab0")
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("success rate (95 % interval)")
        ax.set_title(f"{task}: success per method")
        for i, r in enumerate(task_rows):
            ax.text(i, 0.02, f"{r['success']}/{r['trials']}", ha="center", color="white")
        fig.tight_layout()
        path = dest / f"{task}_success.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
        fig, ax = plt.subplots(figsize=(max(3.6, 1.2 + 1.1 * len(names)), 3.2))
        walls = [[r["wall_time_s"] / 60 for r in groups[(task, m)]] for m in names]
        ax.boxplot(walls, showmeans=True)
        ax.set_xticks(range(1, len(names) + 1), names)
        ax.set_ylabel("wall time per trial (min)")
        ax.set_title(f"{task}: wall time per method")
        fig.tight_layout()
        path = dest / f"{task}_wall_time.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
        pairs = [r for r in paired_rows(groups) if r["task"] == task]
        if pairs:
            written.append(_paired_plot(plt, task, pairs, dest / f"{task}_paired.png"))
    return written


def _paired_plot(plt: Any, task: str, pairs: Sequence[dict[str, Any]], path: Path) -> Path:
    """Per baseline, the seeds the reference won and lost against it, with the exact McNemar p-value."""
    fig, ax = plt.subplots(figsize=(max(3.6, 1.2 + 1.4 * len(pairs)), 3.2))
    x = range(len(pairs))
    ax.bar([i - 0.2 for i in x], [r["wins"] for r in pairs], width=0.4, color="#4a9a5a", label="wins")
    ax.bar([i + 0.2 for i in x], [r["losses"] for r in pairs], width=0.4, color="#b04a4a", label="losses")
    labels = [f"{r['method']}\np = {r['p_value']:.2g} ({r['seeds']} seeds)" for r in pairs]
    ax.set_xticks(list(x), labels, fontsize=8)
    ax.set_ylabel("seeds")
    ax.set_title(f"{task}: {pairs[0]['reference']}, paired", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def update_table(
    path: str | Path,
    rows: Sequence[dict[str, Any]],
    stage_rows: Sequence[dict[str, Any]] = (),
    *,
    block: str | None = None,
    pair_rows: Sequence[dict[str, Any]] = (),
) -> None:
    """Replace the table between the ``<!-- ropeplan report -->`` and ``<!-- /ropeplan report -->`` lines of a
    Markdown file with :func:`table` of ``rows``; and, when the file also has ``<!-- ropeplan stages -->`` ...
    ``<!-- /ropeplan stages -->`` lines, the table between those with :func:`stage_table` of ``stage_rows``; and
    likewise between ``<!-- ropeplan paired -->`` lines the :func:`~ropeplan.bench.stats.paired_table` of
    ``pair_rows``.

    With ``block``, the markers carry that name (``<!-- ropeplan report NAME -->`` ... ``<!-- /ropeplan report
    NAME -->``), so one document can hold the tables of several result directories.

    Raises:
        ValueError: if the file lacks the report markers, or ``block`` is not a plain name.
    """
    path = Path(path)
    text = filled_document(path.read_text(), rows, stage_rows, block=block, name=str(path), pair_rows=pair_rows)
    path.write_text(text)


def filled_document(
    text: str,
    rows: Sequence[dict[str, Any]],
    stage_rows: Sequence[dict[str, Any]] = (),
    *,
    block: str | None = None,
    name: str = "document",
    pair_rows: Sequence[dict[str, Any]] = (),
) -> str:
    """The Markdown ``text`` with its report (and stages, paired) blocks filled, as :func:`update_table` writes
    it."""
    if block is not None and (not block or not all(c.isalnum() or c in "-_" for c in block)):
        raise ValueError(f"block: expected a name of letters, digits, '-' or '_', got {block!r}")
    tag = "" if block is None else f" {block}"
    report_start, report_end = f"<!-- ropeplan report{tag} -->", f"<!-- /ropeplan report{tag} -->"
    stages_start, stages_end = f"<!-- ropeplan stages{tag} -->", f"<!-- /ropeplan stages{tag} -->"
    start, end = text.find(report_start), text.find(report_end)
    if start < 0 or end < start:
        raise ValueError(f"{name}: no '{report_start}' ... '{report_end}' block to put the table in")
    text = text[: start + len(report_start)] + "\n" + table(rows) + "\n" + text[end:]
    start, end = text.find(stages_start), text.find(stages_end)
    if 0 <= start < end:
        text = text[: start + len(stages_start)] + "\n" + stage_table(stage_rows) + "\n" + text[end:]
    paired_start, paired_end = f"<!-- ropeplan paired{tag} -->", f"<!-- /ropeplan paired{tag} -->"
    start, end = text.find(paired_start), text.find(paired_end)
    if 0 <= start < end:
        text = text[: start + len(paired_start)] + "\n" + paired_table(pair_rows) + "\n" + text[end:]
    return text


def report(out: str | Path, dest: str | Path | None = None, *, with_plots: bool = True) -> list[Path]:
    """Write ``report.md``, ``report.csv`` and (with matplotlib) the plots for the results under ``out`` into
    ``dest`` (default: ``out``); returns the written paths."""
    not_records: list[RecordError] = []
    # before anything is written: a wrong directory raises and leaves no trace
    rows = summarize(out, skipped=not_records)
    if not rows:
        raise ValueError(f"{out}: no records (<task>/<method>/seed_<S>.json) to report")
    dest = Path(dest or out)
    dest.mkdir(parents=True, exist_ok=True)
    md = dest / "report.md"
    text = (
        "Success k/N with the 95 % Wilson interval of the rate; times in minutes, mean (std); grasp changes per "
        "trial, mean (std).\n\n" + table(rows) + "\n"
    )
    skipped = invalid_seeds(out)
    if skipped:
        listed = "; ".join(f"{task}: {', '.join(map(str, seeds))}" for task, seeds in skipped.items())
        text += f"\nSeeds that gave no valid trial, left out of the table (the same for every method): {listed}.\n"
    if not_records:
        listed = "; ".join(f"{e.path} ({e.reason})" for e in not_records)
        text += f"\n{len(not_records)} file(s) in the directory are not valid records and are left out: {listed}.\n"
    text += f"\nSoftware of the records: {records_software(out)}.\n"
    phase_rows = phases(out)
    if phase_rows:
        text += (
            "\n## Where the time goes\n\nSeconds of work per trial and phase, means over the records that keep them "
            "(the candidate workers' seconds included, so phases can add up to more than the wall time; each second "
            "counted under the innermost phase: docs of ropeplan.timing).\n\n" + phase_table(phase_rows) + "\n"
        )
    pair_rows = paired_rows(load_records(out))
    if pair_rows:
        text += (
            "\n## Paired comparison with signature\n\nEvery method runs the same trials (the seed makes the trial), so "
            "each baseline is compared with `signature` seed by seed on the seeds both ran: wins (signature solved "
            "it, the baseline did not), losses, ties, and the exact two-sided McNemar p-value (a sign test on the "
            "wins and losses; docs of ropeplan.bench.stats).\n\n" + paired_table(pair_rows) + "\n"
        )
    stage_rows = stages(out)
    if stage_rows:
        text += (
            "\n## Threading stages\n\nPer fixture: the trials whose method counted it as done (a milestone), and "
            "how many of those had the subgoal's signature at that moment.\n\n" + stage_table(stage_rows) + "\n"
        )
    md.write_text(text)
    csv = dest / "report.csv"
    csv.write_text(csv_table(rows))
    written = [md, csv]
    if with_plots:
        written += plots(out, dest)
    return written
