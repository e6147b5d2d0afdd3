from __future__ import annotations

import numpy as np
import pytest

from ropeplan.control import TrapConfig, TrapDetector


def test_free_motion_is_not_trapped():
    det = TrapDetector()
    fired = [det.update(np.full(5, 0.01 * t)) for t in range(30)]
    assert not any(fired)
    assert det.fraction == pytest.approx(1.0)


def test_blocked_motion_is_trapped():
    det = TrapDetector()
    states = [np.full(5, 0.01 * t) for t in range(12)] + [np.full(5, 0.11 + 1e-4 * t) for t in range(12)]
    fired = [det.update(s) for s in states]
    assert not any(fired[:12])
    assert fired[-1]
    assert det.fraction < 0.25


def test_nothing_is_decided_before_the_window_fills():
    det = TrapDetector(TrapConfig(window=8))
    assert [det.update(np.zeros(3)) for _ in range(7)] == [False] * 7
    assert det.fraction is None


def test_running_max_is_capped():
    # one huge motion must not make normal motion look stuck afterwards
    det = TrapDetector()
    for t in range(10):
        det.update(np.full(4, 10.0 * t))
    assert det.max_change == pytest.approx(0.0075)
    fired = [det.update(np.full(4, 100 + 0.01 * t)) for t in range(20)]
    assert not fired[-1]


def test_bad_input():
    det = TrapDetector()
    det.update(np.zeros(3))
    with pytest.raises(ValueError, match="state: expected 3 values"):
        det.update(np.zeros(4))
    with pytest.raises(ValueError, match="state: contains NaN"):
        det.update([0, np.nan, 0])
    with pytest.raises(ValueError, match="threshold"):
        TrapConfig(threshold=1.5)
