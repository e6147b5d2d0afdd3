"""The environments need the `gym` extra (in `.[test]`); without Gymnasium these tests are skipped, saying so."""

from __future__ import annotations

import pytest

pytest.importorskip("gymnasium", reason="the environments need the gym extra: pip install '.[gym]'")
