from __future__ import annotations

import pytest

from ropeplan.sim import make_trial


@pytest.fixture(scope="session")
def untangle_trial():
    return make_trial("untangle", 0)
