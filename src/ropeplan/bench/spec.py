"""The benchmark's trials: :class:`~ropeplan.tasks.spec.TrialSpec` (one trial; ``ropeplan run`` and the library run
the same spec) and the seeds a command line names (:func:`parse_seeds`)."""

from __future__ import annotations

from ropeplan.tasks.spec import TrialSpec
from ropeplan.validation import MAX_SEED, MAX_SEEDS, SEED_RANGE


def parse_seeds(text: str, option: str = "--seeds") -> range:
    """The seeds ``"N-M"`` names (N to M, both included) or ``"N"`` (N alone), at most
    :data:`~ropeplan.validation.MAX_SEEDS` of them. A seed reaches OMPL, whose seed is an unsigned 64-bit integer, as
    seed + 1 in a trial's process and as seed * 1000 + k + 1 in candidate worker k, hence the bound
    :data:`~ropeplan.validation.MAX_SEED`.

    Raises:
        ValueError: naming ``option``, for text of another form (``"3-"`` included), an empty range, more than
            :data:`~ropeplan.validation.MAX_SEEDS` seeds or a seed above :data:`~ropeplan.validation.MAX_SEED`.
    """
    text = str(text)
    lo, dash, hi = text.partition("-")
    bounds = (lo, hi) if dash else (lo,)
    if len(text) > 50 or not all(b.strip().isascii() and b.strip().isdigit() for b in bounds):
        raise ValueError(f"{option}: expected N or N-M, got {text[:50]!r} (N and M whole numbers, N <= M)")
    first, last = int(lo), int(hi if dash else lo)
    if last < first:
        raise ValueError(f"{option}: {text!r} is an empty range (expected N-M with N <= M)")
    if last > MAX_SEED:
        raise ValueError(f"{option} {text}: expected seeds in {SEED_RANGE}, got up to {last}")
    if last - first + 1 > MAX_SEEDS:
        raise ValueError(
            f"{option} {text}: {last - first + 1} seeds, more than the limit of {MAX_SEEDS} for one command; run "
            "several ranges into the same result directory"
        )
    return range(first, last + 1)


__all__ = ["TrialSpec", "parse_seeds"]
