"""The committed results name one software version, and docs/results/constraints.txt installs exactly it."""

from __future__ import annotations

from pathlib import Path

from ropeplan.bench.resume import CONSTRAINTS
from ropeplan.bench.store import load_records
from ropeplan.provenance import SOFTWARE

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"


def _pins(path: Path) -> dict[str, str]:
    pins = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            pins[name.strip()] = version.strip()
    return pins


def test_records_have_one_software_version_and_the_constraints_pin_it():
    records = [r for recs in load_records(RESULTS).values() for r in recs]
    assert len(records) > 100  # the grid, not an empty directory
    made = {tuple((k, r["config"]["software"][k]) for k in SOFTWARE) for r in records}
    assert len(made) == 1, f"docs/results mixes software versions: {sorted(made)}"
    assert _pins(RESULTS / CONSTRAINTS) == dict(made.pop())
