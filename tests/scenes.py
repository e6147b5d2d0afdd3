"""Scenes the tests share.

``UNTANGLE_ANY`` is the Untangle scene with ``acceptance="any"``: the states the tests of the lower floors need come
from it, since the default trials (``"trap"``) are accepted by running MPPI on each draw (a minute or two per trial,
:mod:`ropeplan.tasks.acceptance`) and the sim layer cannot run that test itself. Its seed 0 is the state the tests
were written for (the default trials before the rule; ``tests/data/untangle_seed0_states.npz``).
"""

from __future__ import annotations

from ropeplan.sim import UntangleScene

UNTANGLE_ANY = UntangleScene(acceptance="any")
ANY = {"acceptance": "any"}
"""The scene setting that makes an Untangle trial of the old distribution (``--scene acceptance=any``)."""
