"""What made a result: the software a trial's course depends on, the machine it ran on and the code's revision
(MuJoCo-free).

A trial is bit-identical only on the same machine type with the same software: MuJoCo's and NumPy's floating point
follows the instruction set they dispatch to, so another CPU gives the same start states to about 1e-15 and trials
that may diverge from there. A record therefore names its machine (:func:`machine`) beside its software and the
revision of the code that made it (:func:`revision`).
"""

from __future__ import annotations

import os
import platform
import resource
import subprocess
import sys
from pathlib import Path
from typing import Any

SOFTWARE = ("mujoco", "ompl", "mink", "numpy", "networkx")
"""The distributions whose versions a trial record keeps (``config["software"]``): physics and planning results
change between their releases (MuJoCo 4.1 changed which of a fixed seed's MPPI runs get trapped)."""


def software_versions() -> dict[str, str]:
    """The versions of Python and :data:`SOFTWARE` installed here (``"not installed"`` where absent)."""
    from importlib.metadata import PackageNotFoundError, version

    found = {"python": ".".join(map(str, sys.version_info[:3]))}
    for name in SOFTWARE:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "not installed"
    return found


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux; else what :func:`platform.processor` says)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Model", "cpu model"):
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def instruction_sets() -> str:
    """The best SIMD feature group NumPy dispatches to on this CPU (e.g. ``X86_V3``: AVX2; ``X86_V4``: AVX-512),
    or the architecture where NumPy does not say."""
    try:
        from numpy._core import _multiarray_umath as umath  # type: ignore[attr-defined]

        features = umath.__cpu_features__
        groups = [g for g in (*umath.__cpu_baseline__, *umath.__cpu_dispatch__) if features.get(g)]
        return groups[-1] if groups else platform.machine()
    except (ImportError, AttributeError):
        return platform.machine()


def machine() -> dict[str, Any]:
    """The machine a trial runs on: CPU model, architecture, the instruction set NumPy dispatches to, and cores."""
    return {
        "cpu": cpu_model(),
        "arch": platform.machine(),
        "isa": instruction_sets(),
        "cores": os.cpu_count() or 1,
        "system": platform.system(),
    }


def revision() -> dict[str, Any]:
    """The code's revision: the git commit of the checkout this package was imported from and whether its tree was
    clean (tracked files unchanged), or ``{"commit": None}`` for an installed copy outside a checkout."""
    here = Path(__file__).resolve().parent
    try:
        top = subprocess.run(
            ["git", "rev-parse", "--show-toplevel"], cwd=here, capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        if not (Path(top) / "src" / "ropeplan").resolve() == here:
            return {"commit": None}
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=top, capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=top,
            capture_output=True,
            text=True,
            timeout=30,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return {"commit": None}
    return {"commit": commit, "clean": not dirty}


def cpu_seconds() -> float:
    """The CPU seconds (user and system) of this process and of every child it has waited for (a trial's candidate
    workers, once closed)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


__all__ = ["SOFTWARE", "cpu_model", "cpu_seconds", "instruction_sets", "machine", "revision", "software_versions"]
