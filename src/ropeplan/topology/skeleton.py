"""The environment's skeleton: named obstacle loops, and builders for the common ones.

The paper decomposes the environment into a skeleton :math:`\\mathbf{S} = \\{S_1, \\dots, S_n\\}` of obstacle loops,
each a closed polygon. A :class:`Skeleton` is an immutable, ordered mapping ``name -> (M, 3) loop``; the order is
the order of the entries of every h-signature computed against it.
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict
from collections.abc import Iterator, Mapping
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.topology.linking import LoopPack
from ropeplan.validation import as_int, as_loop, as_point, as_points, as_positive


class Skeleton(Mapping[str, NDArray[np.float64]]):
    """An ordered, immutable set of named obstacle loops.

    Each loop is stored as ``(M, 3)`` float vertices with the closure implied (a repeated first point given at
    construction is dropped). The arrays are read-only.

    Example:
        >>> sk = Skeleton({"hoop": ring(center=(0, 0, 1), normal=(1, 0, 0), radius=0.2)})
        >>> list(sk)
        ['hoop']
    """

    def __init__(self, loops: Mapping[str, ArrayLike] | None = None) -> None:
        loops = {} if loops is None else loops
        if not isinstance(loops, Mapping):
            raise ValueError(f"skeletons: expected a mapping name -> (M, 3) loop, got {type(loops).__name__}")
        checked: dict[str, NDArray[np.float64]] = {}
        for name, loop in loops.items():
            if not isinstance(name, str) or not name:
                raise ValueError(f"skeletons: loop names must be non-empty strings, got {name!r}")
            arr = np.array(as_loop(loop, f"skeletons[{name!r}]"))
            arr.flags.writeable = False
            checked[name] = arr
        self._loops = checked

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        try:
            return self._loops[name]
        except KeyError:
            raise KeyError(f"no obstacle loop named {name!r}; loops are {list(self._loops)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._loops)

    def __len__(self) -> int:
        return len(self._loops)

    def __repr__(self) -> str:
        inner = ", ".join(f"{name!r}: {len(loop)} points" for name, loop in self._loops.items())
        return f"Skeleton({{{inner}}})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Skeleton):
            return NotImplemented
        return list(self._loops) == list(other._loops) and all(
            np.array_equal(self._loops[k], other._loops[k]) for k in self._loops
        )

    __hash__ = None  # type: ignore[assignment]

    @cached_property
    def pack(self) -> LoopPack:
        """The loops packed for the linking kernel (computed once per skeleton)."""
        return LoopPack.from_loops(list(self._loops.values()))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._loops)

    def to_dict(self) -> dict[str, list[list[float]]]:
        return {name: loop.tolist() for name, loop in self._loops.items()}

    def to_json(self) -> str:
        """Serialise as ``{"loops": {name: [[x, y, z], ...]}}`` (closure implied)."""
        return json.dumps({"loops": self.to_dict()})

    @classmethod
    def from_json(cls, text: str) -> Skeleton:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"skeleton JSON: not valid JSON ({exc})") from exc
        if not isinstance(data, dict) or not isinstance(data.get("loops"), dict):
            raise ValueError('skeleton JSON: expected an object {"loops": {name: [[x, y, z], ...]}}')
        return cls(data["loops"])

    def save(self, path: str | Path) -> None:
        """Write the skeleton as JSON to ``path``, whole or not at all (:func:`ropeplan.files.write_atomic`)."""
        from ropeplan.files import write_atomic

        write_atomic(path, self.to_json(), follow=True)

    @classmethod
    def load(cls, path: str | Path) -> Skeleton:
        return cls.from_json(Path(path).read_text())


def as_skeleton(skeletons: Mapping[str, ArrayLike] | Skeleton) -> Skeleton:
    """Return ``skeletons`` as a :class:`Skeleton` (no copy when it already is one).

    A plain mapping of loops is validated and packed once per distinct content: the Skeleton made from it is kept
    in a small cache keyed by the names and the exact bytes of the loops, so calling ``h_signature(loop, dict)``
    again and again with the same dict (as the authors' ``h-signature`` is called) costs a lookup, not a
    validation. A mapping whose contents change gives a new key, so the cache never answers for stale loops.
    """
    if isinstance(skeletons, Skeleton):
        return skeletons
    key = _content_key(skeletons)
    if key is None:
        return Skeleton(skeletons)  # not plain numeric loops: Skeleton says what is wrong
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
        if hit is not None:
            _CACHE.move_to_end(key)
            return hit
    made = Skeleton(skeletons)
    with _CACHE_LOCK:
        _CACHE[key] = made
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return made


_CACHE: OrderedDict[tuple[object, ...], Skeleton] = OrderedDict()
_CACHE_SIZE = 32
_CACHE_LOCK = threading.Lock()


def _content_key(skeletons: object) -> tuple[object, ...] | None:
    """Names, shapes and float64 bytes of a mapping's loops, or None where it is not a mapping of numeric arrays."""
    if not isinstance(skeletons, Mapping) or not all(isinstance(name, str) for name in skeletons):
        return None
    try:
        arrays = [np.asarray(loop, dtype=np.float64) for loop in skeletons.values()]
    except (TypeError, ValueError, OverflowError):
        return None
    return (tuple(skeletons), tuple([a.shape for a in arrays]), tuple([a.tobytes() for a in arrays]))


def _plane_axes(normal: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two unit vectors spanning the plane perpendicular to ``normal``, chosen deterministically."""
    n = normal / np.linalg.norm(normal)
    helper = np.eye(3)[int(np.argmin(np.abs(n)))]
    x = np.cross(n, helper)
    x /= np.linalg.norm(x)
    return x, np.cross(n, x)


def ring(*, center: ArrayLike, normal: ArrayLike, radius: float, n: int = 16) -> NDArray[np.float64]:
    """A circular obstacle loop (a hoop, a ring fixture) as a regular ``n``-gon.

    Unlike the authors' helper, the in-plane phase is deterministic (no global random generator).

    Args:
        center: (3,) float, the ring's centre.
        normal: (3,) float, the axis through the ring (need not be unit length, must not be zero).
        radius: the ring's radius, > 0.
        n: number of vertices, >= 3.

    Returns:
        (n, 3) float vertices, closure implied.
    """
    c = as_point(center, "center")
    nrm = as_point(normal, "normal")
    if np.linalg.norm(nrm) == 0.0:
        raise ValueError("normal: must not be the zero vector")
    r = as_positive(radius, "radius")
    count = as_int(n, "n")
    if count < 3:
        raise ValueError(f"n: a ring needs at least 3 vertices, got {n}")
    x, y = _plane_axes(nrm)
    angles = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    return c + r * (np.cos(angles)[:, None] * x + np.sin(angles)[:, None] * y)


def rectangle(corners: ArrayLike) -> NDArray[np.float64]:
    """A rectangular obstacle loop (a shelf opening, a doorway) from its corners.

    Args:
        corners: (4, 3) float, the corners in order around the rectangle; or (3, 3) float ``(p0, p1, p2)`` with
            ``p1`` adjacent to both ``p0`` and ``p2``, the fourth corner being ``p0 + p2 - p1``.

    Returns:
        (4, 3) float vertices, closure implied.
    """
    pts = as_points(corners, "corners")
    if pts.shape[0] == 3:
        pts = np.vstack([pts, pts[0] + pts[2] - pts[1]])
    if pts.shape[0] != 4:
        raise ValueError(f"corners: expected 3 or 4 corners, got {pts.shape[0]}")
    return as_loop(pts, "corners")


def frame(edges: ArrayLike) -> NDArray[np.float64]:
    """An obstacle loop for an open frame such as a 3-sided bracket on a wall.

    The physical part is the polyline ``edges``; the loop is closed by a *virtual back edge* from the last point to
    the first (through the wall the frame is mounted on), so that a cable passing between the frame and the wall
    links it once.

    Args:
        edges: (K, 3) float, K >= 3, the frame's physical polyline, e.g. the 4 corners of a U-shaped bracket, the
            first and last on the wall.

    Returns:
        (K, 3) float vertices, closure (the virtual back edge) implied.
    """
    pts = as_points(edges, "edges", min_points=3)
    return as_loop(pts, "edges")


def box_opening(*, center: ArrayLike, normal: ArrayLike, width: float, height: float) -> NDArray[np.float64]:
    """A rectangle of ``width`` x ``height`` centred at ``center`` in the plane perpendicular to ``normal``.

    The ``height`` direction is the world z axis projected onto the plane when possible (so openings in vertical
    walls stand upright), else a deterministic in-plane axis.
    """
    c = as_point(center, "center")
    nrm = as_point(normal, "normal")
    if np.linalg.norm(nrm) == 0.0:
        raise ValueError("normal: must not be the zero vector")
    w = as_positive(width, "width") / 2.0
    h = as_positive(height, "height") / 2.0
    n = nrm / np.linalg.norm(nrm)
    up = np.array([0.0, 0.0, 1.0]) - n[2] * n
    if np.linalg.norm(up) < 1e-9:
        up = _plane_axes(n)[1]
    up /= np.linalg.norm(up)
    side = np.cross(up, n)
    corners = [c - w * side - h * up, c + w * side - h * up, c + w * side + h * up, c - w * side + h * up]
    return as_points(corners, "corners")
