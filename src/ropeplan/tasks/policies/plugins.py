"""A method of one's own: a :class:`~ropeplan.tasks.policies.base.RegraspPolicy` (Pulling, Untangle) or
:class:`~ropeplan.tasks.policies.threading_base.ThreadingPolicy` (Threading) subclass named by a spec.

A spec is ``module:Class`` (an importable module, e.g. ``mypkg.mymethod:MyPolicy``) or ``path/to/file.py:Class`` (a
Python file, relative to the working directory or absolute). :func:`load_policy` imports it and checks that it is a
policy class that can be made without arguments; each trial makes a fresh instance. In results the method is called
by the class's ``name``; the record's ``config["method"]`` keeps the spec beside the policy's settings, so a resumed
benchmark can tell it from another method of the same name.

Example:
    >>> cls = load_policy("examples/random_regrasp.py:RandomRegrasp")  # doctest: +SKIP
    >>> cls.name  # doctest: +SKIP
    'random-regrasp'
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import re
import sys
from pathlib import Path
from types import ModuleType

from ropeplan.tasks.policies.base import RegraspPolicy
from ropeplan.tasks.policies.threading_base import ThreadingPolicy

NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")


def is_plugin_spec(method: str) -> bool:
    """Whether ``method`` names a plug-in (``module:Class`` or ``file.py:Class``) rather than a built-in method."""
    return ":" in method


def load_module(target: str, spec: str, *, option: str = "method") -> ModuleType:
    """The module ``target`` of a plug-in spec: an importable module's name, or a Python file (relative to the
    working directory or absolute), imported once a process. Errors name ``option`` and the spec.

    Raises:
        ValueError: for a file that does not exist or a module that cannot be imported.
    """
    if target.endswith(".py"):
        path = Path(target).expanduser().resolve()
        if not path.is_file():
            raise ValueError(f"{option}: {spec!r}: no file {target!r} (from {Path.cwd()})")
        name = f"ropeplan_plugin_{path.stem}_{hashlib.sha1(str(path).encode()).hexdigest()[:8]}"
        if name in sys.modules:
            return sys.modules[name]
        loader_spec = importlib.util.spec_from_file_location(name, path)
        if loader_spec is None or loader_spec.loader is None:
            raise ValueError(f"{option}: {spec!r}: {target!r} cannot be imported")
        module = importlib.util.module_from_spec(loader_spec)
        sys.modules[name] = module
        try:
            loader_spec.loader.exec_module(module)
        except Exception:
            del sys.modules[name]
            raise
        return module
    try:
        return importlib.import_module(target)
    except ImportError as exc:
        raise ValueError(f"{option}: {spec!r}: cannot import {target!r} ({exc})") from None


def load_policy(spec: str) -> type[RegraspPolicy] | type[ThreadingPolicy]:
    """The policy class a spec names (see the module's text).

    Raises:
        ValueError: naming the spec, for a malformed spec, a module or file that cannot be imported, a missing
            class, a class that is neither a :class:`RegraspPolicy` nor a :class:`ThreadingPolicy`, or one without
            a valid ``name``.
    """
    target, sep, cls_name = spec.rpartition(":")
    if not sep or not target or not cls_name.isidentifier():
        raise ValueError(f"method: {spec!r}: expected 'module:Class' or 'path/to/file.py:Class'")
    module = load_module(target, spec)
    cls = getattr(module, cls_name, None)
    if cls is None:
        raise ValueError(f"method: {spec!r}: {target!r} has no {cls_name!r}")
    if not (isinstance(cls, type) and issubclass(cls, RegraspPolicy | ThreadingPolicy)):
        raise ValueError(
            f"method: {spec!r}: {cls_name} is not a ropeplan.tasks.policies.RegraspPolicy or ThreadingPolicy subclass"
        )
    name = getattr(cls, "name", "")
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise ValueError(
            f"method: {spec!r}: {cls_name}.name must be a name of letters, digits, '-' and '_', got {name!r}"
        )
    return cls


def make_policy(spec: str) -> RegraspPolicy | ThreadingPolicy:
    """A fresh instance of the policy a spec names, for one trial.

    Raises:
        ValueError: as :func:`load_policy`, or when the class cannot be made without arguments.
    """
    cls = load_policy(spec)
    try:
        return cls()
    except TypeError as exc:
        raise ValueError(
            f"method: {spec!r}: {cls.__name__}() failed ({exc}); a plug-in is made without arguments"
        ) from None


__all__ = ["is_plugin_spec", "load_module", "load_policy", "make_policy"]
