"""Process lifetimes: a child process that must not outlive the process that started it.

A benchmark runs each trial in a process of its own, and a trial runs its candidate simulations in worker processes.
When a parent dies without cleaning up (``kill -9``, an out-of-memory kill), its children would keep running and
holding memory. On Linux the kernel can send a child a signal when its parent dies (``PR_SET_PDEATHSIG``); that is
what :func:`die_with_parent` asks for. Elsewhere it does nothing (the benchmark still ends each trial's process
group itself when it can: :func:`ropeplan.bench.runner.run_trial`).
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

_PR_SET_PDEATHSIG = 1

NO_TRIAL_EXIT = 3
"""The exit status of a trial process (``ropeplan run``, ``python -m ropeplan.bench.worker``) whose seed gives no
valid trial (every randomised attempt failed its checks)."""

PARENT_ENV = "ROPEPLAN_PARENT_PID"
"""Set in a trial process's environment to the benchmark's pid: the trial then dies with the benchmark
(:func:`die_with_parent`), even when the benchmark is killed outright."""


CORES_ENV = "ROPEPLAN_CORES"
"""Environment variable: how many cores a trial process may use for its candidate workers (a benchmark that runs
several trials at once gives each its share)."""


def available_cores() -> int:
    """The cores this process may use: :data:`CORES_ENV` when it is set, else its CPU affinity (or the machine's
    core count where the platform has no affinity)."""
    if (value := os.environ.get(CORES_ENV)) is not None:
        try:
            cores = int(value)
        except ValueError:
            cores = 0
        if cores < 1:
            raise ValueError(f"{CORES_ENV}: expected a whole number of cores of at least 1, got {value!r}")
        return cores
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return max(1, os.cpu_count() or 1)


def die_with_parent(parent: int | None = None) -> bool:
    """Ask the kernel to kill this process (SIGKILL) when its parent dies; returns whether that is in place.

    ``parent`` is the pid the caller expects as its parent: if the parent already died before the request took
    effect (so this process has been re-parented), the process exits at once rather than run orphaned.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) != 0:
            return False
    except (OSError, AttributeError):
        return False
    if parent is not None and os.getppid() != parent:
        os._exit(1)
    return True


__all__ = ["CORES_ENV", "NO_TRIAL_EXIT", "PARENT_ENV", "available_cores", "die_with_parent"]
