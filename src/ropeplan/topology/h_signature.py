"""The h-signature of a loop against a skeleton (Bhattacharya et al. 2011, as used by the paper).

:math:`h(\\tau, S_i) = |\\mathrm{Lk}(\\tau, S_i)|`: how many times the loop passes through obstacle loop
:math:`S_i`, without orientation (the paper asserts h is always non-negative). We compute the linking number
exactly (:mod:`ropeplan.topology.linking`) and round it, instead of integrating a resampled loop numerically.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.topology.linking import CurvesTouch, closed_path, path_sums
from ropeplan.topology.skeleton import Skeleton, as_skeleton
from ropeplan.validation import as_loop, as_sequence

# A closed loop's linking number is an integer up to ~1e-6 even at the touch tolerance; further off, the kernel has
# not resolved the configuration, and rounding would hide that.
_INTEGER_SLACK = 1e-2


def signed_linking(
    loops: Sequence[NDArray[np.float64]], skeleton: Skeleton, *, names: Sequence[str] | None = None
) -> NDArray[np.float64]:
    """Signed linking numbers ``(L, S)`` of already validated loops (closure implied) with each obstacle loop.

    Args:
        loops: the closed loops ``(N_k, 3)``.
        skeleton: the obstacle loops.
        names: how error messages name the loops (default ``loops[k]``).

    Raises:
        CurvesTouch: (a ValueError) when a loop passes within the touch tolerance of an obstacle loop (see
            :data:`ropeplan.topology.linking.TOUCH_TOLERANCE`), where the linking number is undefined.
        ValueError: when a sum is not an integer, so that rounding it would give an arbitrary h-signature.
    """
    if len(skeleton) == 0 or not loops:
        return np.zeros((len(loops), len(skeleton)))

    def name(k: int) -> str:
        return names[k] if names is not None else f"loops[{k}]"

    try:
        linking = path_sums([closed_path(loop) for loop in loops], skeleton.pack)
    except CurvesTouch as exc:
        raise exc.named(name(exc.path), f"obstacle loop {skeleton.names[exc.loop]!r}") from None
    off = np.abs(linking - np.rint(linking))
    if not np.all(off <= _INTEGER_SLACK):
        k, s = np.unravel_index(int(np.argmax(np.where(np.isnan(off), np.inf, off))), off.shape)
        raise ValueError(
            f"{name(int(k))}: its linking number with obstacle loop {skeleton.names[s]!r} came out as "
            f"{linking[k, s]:.6g}, not an integer: the curves are too close for double precision"
        )
    return linking


def h_signature(loop: ArrayLike, skeletons: Mapping[str, ArrayLike] | Skeleton) -> tuple[int, ...]:
    """The non-negative h-signature of one closed loop against every obstacle loop.

    Args:
        loop: (N, 3) float, the closed loop (closure implied; a repeated first point is accepted).
        skeletons: mapping name -> (M, 3) obstacle loop, or a :class:`Skeleton` (faster when reused, since its
            packing is cached).

    Returns:
        ``(|Lk(loop, S_1)|, ..., |Lk(loop, S_n)|)`` in the mapping's order; ``()`` for an empty skeleton.

    Raises:
        ValueError: on a bad loop or skeleton, or (:class:`~ropeplan.topology.linking.CurvesTouch`) when the loop
            touches an obstacle loop, where the h-signature is undefined.
    """
    checked = as_loop(loop, "loop")
    skeleton = as_skeleton(skeletons)
    return tuple(int(v) for v in h_from_linking(signed_linking([checked], skeleton, names=["loop"]))[0])


def h_signatures(loops: Sequence[ArrayLike], skeletons: Mapping[str, ArrayLike] | Skeleton) -> NDArray[np.int64]:
    """Batched h-signatures: row ``k`` is ``h_signature(loops[k], skeletons)``.

    The loops may differ in length. All of them are evaluated in a few vectorised kernel calls, which is what MPPI
    needs when it scores the signature of every sample.

    Args:
        loops: sequence of L closed loops ``(N_k, 3)``.
        skeletons: mapping name -> obstacle loop, or a :class:`Skeleton`.

    Returns:
        (L, S) int64 array.
    """
    items = as_sequence(loops, "loops", "a sequence of (N, 3) loops")
    checked = [as_loop(loop, f"loops[{k}]") for k, loop in enumerate(items)]
    return h_from_linking(signed_linking(checked, as_skeleton(skeletons)))


def h_from_linking(linking: NDArray[np.float64]) -> NDArray[np.int64]:
    """h = |round(Lk)| elementwise, as int64 (the paper: h is always non-negative)."""
    return np.abs(np.rint(linking)).astype(np.int64)
