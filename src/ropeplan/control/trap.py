r"""Trap detection (the paper, after TAMPC; facts Sec. 7): notice when MPPI stops making progress.

Over a window of the last :math:`T` states :math:`q_1, \dots, q_T` (the robot's joint angles and, weighted by 0.5,
the rope's joint coordinates), the average one-step change is
:math:`\bar q = \operatorname{mean}_d |q_T - q_1|_d / T`. A running maximum :math:`\bar q^+` (capped at 0.0075, so
one fast motion does not make all later motion look stuck) normalises it, and the controller is trapped when
:math:`\bar q / \bar q^+ < 0.25`. Nothing is decided until the window is full.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ropeplan.validation import check_fields


@dataclass(frozen=True)
class TrapConfig:
    """Attributes: window (T, 8), threshold (0.25), max_reference (cap of the running max, 0.0075)."""

    window: int = 8
    threshold: float = 0.25
    max_reference: float = 0.0075

    def __post_init__(self) -> None:
        if self.window < 2:
            raise ValueError(f"window: needs at least 2 states, got {self.window}")
        if not 0 < self.threshold < 1:
            raise ValueError(f"threshold: expected a value in (0, 1), got {self.threshold}")
        check_fields(self, positive=("max_reference",), counts=("window",))


class TrapDetector:
    """Feed it one state per executed control step with :meth:`update`; it answers whether MPPI is trapped."""

    def __init__(self, config: TrapConfig | None = None) -> None:
        self.config = config or TrapConfig()
        self.reset()

    def reset(self) -> None:
        """Clear the window and the running maximum (after every regrasp)."""
        self._window: deque[NDArray[np.float64]] = deque(maxlen=self.config.window)
        self.max_change = 0.0
        self.fraction: float | None = None

    def update(self, state: ArrayLike) -> bool:
        """Add a state vector; return True when trapped (never before the window is full)."""
        q = np.asarray(state, dtype=np.float64).ravel()
        if not np.all(np.isfinite(q)):
            raise ValueError("state: contains NaN or infinite values")
        if self._window and q.shape != self._window[0].shape:
            raise ValueError(f"state: expected {self._window[0].shape[0]} values, got {q.shape[0]}")
        self._window.append(q)
        if len(self._window) < self.config.window:
            return False
        change = float(np.mean(np.abs(self._window[-1] - self._window[0]))) / self.config.window
        self.max_change = min(max(self.max_change, change), self.config.max_reference)
        self.fraction = min(change / self.max_change, 1.0) if self.max_change > 0 else 0.0
        return self.fraction < self.config.threshold
