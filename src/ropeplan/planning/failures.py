"""Why a grasp change failed, as a type: a :class:`FailureKind` and the message a record keeps.

Every way a candidate grasp change can fail (facts 8.2-8.3) is one kind: the IK found no solution, no motion plan
reached any solution, the tracking controller stalled at a waypoint, a held tool moved beyond its tolerance during a
whole-body motion, the grasp slipped or was lost after closing, or the simulation went unstable. A
:class:`Failure` holds its kind, a ``head`` (what the record's ``regrasps[].outcomes`` count, e.g.
``"tracking stalled at waypoint 4 of 12"``) and a ``detail`` (the rest of the message: numbers, the reasons of
the solver); ``str(failure)`` is the whole message, as in the trial records. Callers branch on ``kind``, never on
the text.

Example:
    >>> f = Failure(FailureKind.IK_FAILED, "IK failed", ": closest 0.12 m")
    >>> str(f), f.kind.value
    ('IK failed: closest 0.12 m', 'IK failed')
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class FailureKind(Enum):
    """The kinds of failure of a grasp change."""

    IK_FAILED = "IK failed"
    NO_MOTION_PLAN = "no motion plan"
    TRACKING_STALLED = "tracking stalled"
    HELD_TOOL_MOVED = "a held tool moved"
    GRASP_SLIPPED = "grasp slipped"
    GRASP_LOST = "grasp lost"
    UNSTABLE = "unstable"


@dataclass(frozen=True)
class Failure:
    """A failed grasp change: its ``kind``, the ``head`` of its message (the outcome records count) and the
    ``detail`` that follows it."""

    kind: FailureKind
    head: str
    detail: str = ""

    def __str__(self) -> str:
        return self.head + self.detail

    def then(self, other: Failure) -> Failure:
        """This failure followed by ``other`` (a whole-body attempt after the arm's): the first names the kind."""
        return Failure(self.kind, self.head, f"{self.detail}; {other}")

    @classmethod
    def unstable(cls, instability: object) -> Failure:
        """The simulation went unstable (``instability``: the world's description of it)."""
        return cls(FailureKind.UNSTABLE, "unstable", f": {instability}")


__all__ = ["Failure", "FailureKind"]
