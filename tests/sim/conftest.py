from __future__ import annotations

import pytest

from ropeplan.sim import make_trial
from tests.scenes import UNTANGLE_ANY


@pytest.fixture(scope="session")
def untangle_trial():
    return make_trial(UNTANGLE_ANY, 0)


@pytest.fixture(scope="session")
def threading_trial():
    return make_trial("threading", 0)


@pytest.fixture(scope="session")
def pulling_trial():
    return make_trial("pulling", 0)
