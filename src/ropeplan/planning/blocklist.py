"""The blocklist B of Alg. 1: the G_L-signatures (with the grasps, for a per-grasp blocklist) in which the
planner failed to reach the goal."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping

from ropeplan.topology import GLSignature


class Blocklist:
    """The G_L-signatures in which the planner failed to reach the goal (the paper's B).

    With ``per_grasp`` (ropeplan's rule), an entry is a signature *together with the grippers that held the rope*
    when it failed: a candidate is blocklisted only if it has that signature with those same grippers grasping. The
    paper's rule (``per_grasp=False``) blocklists the signature whatever grasps it: after a regrasp into the
    untangled class with a gripper that cannot bring the tip to the goal, it forbids the untangled class itself
    and forces the planner back into the tangled one (docs/tasks.md).
    """

    def __init__(self, signatures: Iterable[GLSignature] = (), *, per_grasp: bool = False) -> None:
        self.per_grasp = per_grasp
        self._set: set[tuple[GLSignature, frozenset[str] | None]] = {(s, None) for s in signatures}

    def _key(
        self, signature: GLSignature, locs: Mapping[str, float | None] | None
    ) -> tuple[GLSignature, frozenset[str] | None]:
        if not self.per_grasp:
            return signature, None
        if locs is None:
            raise ValueError("locs: a per-grasp blocklist needs the grasps of the signature")
        return signature, frozenset(g for g, loc in locs.items() if loc is not None)

    def add(
        self, signature: GLSignature, locs: Mapping[str, float | None] | None = None, *, any_grasp: bool = False
    ) -> bool:
        """Add a signature (with the grasps ``locs`` it was failed with, for a per-grasp blocklist, unless
        ``any_grasp``: then the signature is blocklisted whatever grasps it); returns False when it was already
        blocklisted for those grasps."""
        key = (signature, None) if any_grasp else self._key(signature, locs)
        if (signature, None) in self._set:
            return False
        if key in self._set:
            return False
        self._set.add(key)
        return True

    def blocks(self, signature: GLSignature, locs: Mapping[str, float | None]) -> bool:
        """Whether a candidate with ``signature`` and grasps ``locs`` is blocklisted."""
        return self._key(signature, locs) in self._set or (signature, None) in self._set

    def __contains__(self, signature: object) -> bool:
        """Whether ``signature`` is blocklisted with some grasp."""
        return any(s == signature for s, _ in self._set)

    def __len__(self) -> int:
        return len(self._set)

    def __iter__(self) -> Iterator[GLSignature]:
        """The blocklisted signatures (each once)."""
        return iter(sorted({s for s, _ in self._set}, key=repr))

    def entries(self) -> list[tuple[GLSignature, tuple[str, ...] | None]]:
        """Every entry: a signature and the grippers it was failed with (None: with any grasp)."""
        out = [(s, None if g is None else tuple(sorted(g))) for s, g in self._set]
        return sorted(out, key=repr)


__all__ = ["Blocklist"]
