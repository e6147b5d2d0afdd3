from __future__ import annotations

import pytest

from ropeplan.planning import seed_ompl
from ropeplan.sim import make_trial
from tests.scenes import UNTANGLE_ANY


@pytest.fixture(scope="session", autouse=True)
def _seed_ompl():
    seed_ompl(0)


@pytest.fixture()
def untangle_trial():
    return make_trial(UNTANGLE_ANY, 0)
