"""The registry of methods: every method's name, algorithm, policy class and settings, in one table.

The command line, the benchmark, the reports and the docs take their lists of methods from here, and a run makes
its policy from here: the built-in methods of the paper's tables are entries like any other, and a user's method
is registered the same way (:func:`register`), or named by a plug-in spec (``module:Class``, ``file.py:Class``:
:mod:`ropeplan.tasks.policies.plugins`).

The module imports nothing that simulates, so that ``ropeplan --help`` works without MuJoCo: an entry names its
policy as ``"module:Class"``, imported when the method runs (:func:`policy_class`).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType
from typing import Any

from ropeplan.tasks.names import POLICY_TASKS, TASKS


class Algorithm(StrEnum):
    """The paper's two episode loops: which tasks a method runs on, and which configuration it takes."""

    POINT_REACHING = "point_reaching"
    """Alg. 1 (Pulling, Untangle, a scene file's point reaching): a :class:`~ropeplan.tasks.policies.RegraspPolicy`
    configured by a :class:`~ropeplan.tasks.policies.PointReachingMethod`."""
    THREADING = "threading"
    """Alg. 2 (Threading): a :class:`~ropeplan.tasks.policies.ThreadingPolicy` configured by a
    :class:`~ropeplan.tasks.policies.ThreadingMethod`."""


def algorithm_of(task: str) -> Algorithm:
    """The episode loop of ``task`` (a scene file's task ``point_reaching`` included).

    Raises:
        ValueError: for an unknown task.
    """
    if task == "threading":
        return Algorithm.THREADING
    if task in POLICY_TASKS:
        return Algorithm.POINT_REACHING
    raise ValueError(f"task: unknown task {task!r}; known tasks are {list(TASKS)}")


@dataclass(frozen=True)
class MethodEntry:
    """One method of the registry.

    Attributes:
        name: the method's name in records, tables and result directories.
        algorithm: the episode loop it runs in.
        policy: its policy class, as ``"module:Class"``.
        settings: the keyword arguments of its configuration (beside ``name``), where they differ from that
            configuration's defaults.
        summary: one line saying what the method does, for help texts and docs.
        configuration: its configuration class, as ``"module:Class"`` ("": the policy's own, its ``method_class``):
            what the method decides, a subclass of the policy's configuration (e.g. one with a setting of its own,
            for a policy subclass that reads it).
    """

    name: str
    algorithm: Algorithm
    policy: str
    settings: Mapping[str, Any] = field(default_factory=dict)
    summary: str = ""
    configuration: str = ""

    def __post_init__(self) -> None:
        if not self.name or not all(ch.isalnum() or ch in "-_" for ch in self.name):
            raise ValueError(f"name: expected letters, digits, '-' and '_', got {self.name!r}")
        if ":" not in self.policy:
            raise ValueError(f"policy: expected 'module:Class', got {self.policy!r}")
        if self.configuration and ":" not in self.configuration:
            raise ValueError(f"configuration: expected 'module:Class' or '', got {self.configuration!r}")
        object.__setattr__(self, "algorithm", Algorithm(self.algorithm))
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))


_PR = Algorithm.POINT_REACHING
_TH = Algorithm.THREADING
_POLICIES = "ropeplan.tasks.policies"
_SIGNATURE_POLICY = f"{_POLICIES}.signature:SignaturePolicy"
_PAPER = {"whole_body": False, "blocklist_rule": "paper"}
_THREADING_NOISE = math.radians(1.0)  # the paper's MPPI noise for threading (facts 8.6)
_SIGNATURE: dict[str, Any] = {
    "hanging": True,
    "one_grasp_classes": True,
    "unlinked_open": True,
    "reach_moves": True,
    "reach_cost": 30.0,
    "relink_cost": 100.0,
}
_SIGNATURE_THREADING_SETTINGS: dict[str, Any] = {"goal_lookahead": 6}

BUILTIN: tuple[MethodEntry, ...] = (
    MethodEntry(
        "signature",
        _PR,
        _SIGNATURE_POLICY,
        _SIGNATURE,
        "the paper's method with whole-body grasp changes, reach moves and ropeplan's blocklist rule and costs",
    ),
    MethodEntry("signature-paper", _PR, _SIGNATURE_POLICY, _PAPER, "the paper's method"),
    MethodEntry(
        "always-blocklist",
        _PR,
        _SIGNATURE_POLICY,
        {"always_blocklist": True, "blocklist_rule": "paper"},
        "the current signature blocklisted at every trap, whatever grasps it",
    ),
    MethodEntry(
        "no-signature",
        _PR,
        f"{_POLICIES}.no_signature:NoSignaturePolicy",
        {},
        "PlanGrasp's cost without the signature terms",
    ),
    MethodEntry(
        "tamp5",
        _PR,
        f"{_POLICIES}.tamp:TampPolicy",
        {"horizon": 5},
        "each candidate scored by the keypoint's distance after 5 MPPI steps",
    ),
    MethodEntry(
        "tamp50",
        _PR,
        f"{_POLICIES}.tamp:TampPolicy",
        {"horizon": 50},
        "each candidate scored by the keypoint's distance after 50 MPPI steps",
    ),
    MethodEntry(
        "signature",
        _TH,
        f"{_POLICIES}.signature:SignatureThreading",
        _SIGNATURE_THREADING_SETTINGS,
        "the paper's method with whole-body hand-overs and a look-ahead towards the goal signature",
    ),
    MethodEntry(
        "signature-paper",
        _TH,
        f"{_POLICIES}.signature:SignatureThreading",
        {"whole_body": False},
        "the paper's method",
    ),
    MethodEntry("wang", _TH, f"{_POLICIES}.wang:WangThreading", {}, "Wang et al.'s threading"),
    MethodEntry(
        "tamp5",
        _TH,
        f"{_POLICIES}.tamp:TampThreading",
        {"horizon": 5, "lookahead_noise": _THREADING_NOISE},
        "hand-overs scored by a 5-step MPPI look-ahead",
    ),
    MethodEntry(
        "tamp50",
        _TH,
        f"{_POLICIES}.tamp:TampThreading",
        {"horizon": 50, "lookahead_noise": _THREADING_NOISE},
        "hand-overs scored by a 50-step MPPI look-ahead",
    ),
)
"""The methods of the paper's tables (ours and the baselines), in table order per algorithm."""

_TOPOLOGY = f"{_POLICIES}.signature_topo"

ABLATIONS: tuple[MethodEntry, ...] = (
    MethodEntry(
        "signature-topo",
        _PR,
        f"{_TOPOLOGY}:SignatureTopoPolicy",
        _SIGNATURE,
        "signature with the G_L-signature of every MPPI sample in the controller's cost",
    ),
    MethodEntry(
        "signature-topo",
        _TH,
        f"{_TOPOLOGY}:SignatureTopoThreading",
        _SIGNATURE_THREADING_SETTINGS,
        "signature with the G_L-signature of every MPPI sample in the controller's cost, towards the subgoal",
    ),
)
"""Registered methods beyond the paper's tables: ``signature`` with a topology term in MPPI's cost
(:mod:`ropeplan.control.topology_cost`), an ablation row beside ``signature``."""

_REGISTRY: dict[tuple[Algorithm, str], MethodEntry] = {(e.algorithm, e.name): e for e in (*BUILTIN, *ABLATIONS)}


def register(entry: MethodEntry, *, replace: bool = False) -> MethodEntry:
    """Add ``entry`` to the registry, so that ``ropeplan run`` and ``bench`` (in this process) and
    :func:`~ropeplan.tasks.registry.run_task` know it by name. Returns it.

    Raises:
        ValueError: when a method of that name and algorithm is registered already (unless ``replace``; a built-in
            method is never replaced).
    """
    key = (entry.algorithm, entry.name)
    if key in _REGISTRY and (not replace or _REGISTRY[key] in BUILTIN):
        raise ValueError(f"method: {entry.name!r} is a registered {entry.algorithm} method already; rename it")
    _REGISTRY[key] = entry
    return entry


def entries(task: str) -> tuple[MethodEntry, ...]:
    """The registered methods of ``task``, built-in ones first in table order.

    Raises:
        ValueError: for an unknown task.
    """
    algorithm = algorithm_of(task)
    return tuple(e for (a, _), e in _REGISTRY.items() if a is algorithm)


def method_names(task: str) -> tuple[str, ...]:
    """The names of ``task``'s registered methods (see :func:`entries`)."""
    return tuple(e.name for e in entries(task))


def builtin_names(algorithm: Algorithm) -> tuple[str, ...]:
    """The built-in methods of ``algorithm``, in table order."""
    return tuple(e.name for e in BUILTIN if e.algorithm is algorithm)


def entry(task: str, name: str) -> MethodEntry:
    """The registered method ``name`` of ``task``.

    Raises:
        ValueError: naming the available methods, for an unknown one.
    """
    found = _REGISTRY.get((algorithm_of(task), name))
    if found is None:
        raise ValueError(f"method: {name!r} is not a method of {task}; available: {sorted(method_names(task))}")
    return found


def policy_class(found: MethodEntry) -> type:
    """The policy class an entry names (imported now).

    Raises:
        ValueError: when its module or class cannot be imported.
    """
    return _imported(found, found.policy, "policy")


def configuration_class(found: MethodEntry, default: type) -> type:
    """The configuration class of an entry (imported now): the one it names, else its policy's ``method_class``,
    else ``default`` (the algorithm's: :class:`~ropeplan.tasks.policies.PointReachingMethod` or
    :class:`~ropeplan.tasks.policies.ThreadingMethod`).

    Raises:
        ValueError: when its module or class cannot be imported, or it is not a subclass of ``default`` and of the
            policy's configuration.
    """
    policy = policy_class(found)
    own: type = getattr(policy, "method_class", default)
    cls = _imported(found, found.configuration, "configuration") if found.configuration else own
    for base in (default, own):
        if not (isinstance(cls, type) and issubclass(cls, base)):
            name = getattr(cls, "__name__", repr(cls))
            raise ValueError(f"method: {found.name!r}: its configuration {name} is not a {base.__name__}")
    return cls


def _imported(found: MethodEntry, spec: str, what: str) -> type:
    module, _, cls = spec.partition(":")
    try:
        found_class: type = getattr(importlib.import_module(module), cls)
        return found_class
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"method: {found.name!r}: cannot import its {what} {spec!r} ({exc})") from None


__all__ = [
    "ABLATIONS",
    "BUILTIN",
    "Algorithm",
    "MethodEntry",
    "algorithm_of",
    "builtin_names",
    "configuration_class",
    "entries",
    "entry",
    "method_names",
    "policy_class",
    "register",
]
