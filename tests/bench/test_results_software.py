"""The committed results name one software version, and each directory's constraints.txt installs exactly it; the
rows of one table share one protocol and one revision."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ropeplan.bench.report import table_conflict
from ropeplan.bench.resume import CONSTRAINTS
from ropeplan.bench.store import load_records
from ropeplan.provenance import SOFTWARE
from ropeplan.tasks.record import SCHEMA_VERSION

DOCS = Path(__file__).resolve().parents[2] / "docs"
RESULTS = DOCS / "results"
"""The records made under one protocol, at one revision."""
EARLIER = DOCS / "results-per-method"
"""The earlier grid, each method on its own settings (MuJoCo 4.1.0)."""


def _pins(path: Path) -> dict[str, str]:
    pins = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            pins[name.strip()] = version.strip()
    return pins


@pytest.mark.parametrize(("where", "at_least"), [(RESULTS, 1), (EARLIER, 300)])
def test_records_have_one_software_version_and_the_constraints_pin_it(where, at_least):
    records = [r for recs in load_records(where).values() for r in recs]
    assert len(records) >= at_least  # a grid, not an empty directory
    made = {tuple((k, r["config"]["software"][k]) for k in SOFTWARE) for r in records}
    assert len(made) == 1, f"{where} mixes software versions: {sorted(made)}"
    assert _pins(where / CONSTRAINTS) == dict(made.pop())


def test_every_table_of_the_committed_results_has_one_protocol_and_one_revision():
    records = load_records(RESULTS)
    assert table_conflict(records) is None
    made = [r for recs in records.values() for r in recs]
    # read in this installation's layout (the grid's records, of layout 2, migrated as they are read)
    assert all(r["schema_version"] == SCHEMA_VERSION and r["config"]["provenance"]["revision"]["clean"] for r in made)


def test_the_table_check_names_the_protocol_setting_or_the_revision_that_differs():
    records = load_records(RESULTS)
    # Untangle's first row by name ("always-blocklist" sorts before "other", so the message names it first)
    task, method = "untangle", "always-blocklist"
    one = records[(task, method)][0]
    other = json.loads(json.dumps(one))
    other["seed"] = 99
    other["config"]["protocol"]["loop"]["budget_s"] = 60.0  # the records have the protocol's 90 s
    assert table_conflict({(task, method): [one], (task, "other"): [other]}) == (
        f"{task}: {method} seed {one['seed']} and other seed 99 ran under different protocols (differing in "
        "loop.budget_s)"
    )
    later = json.loads(json.dumps(one))
    later["config"]["provenance"]["revision"]["commit"] = "0" * 40
    why = table_conflict({(task, method): [one], (task, "later"): [later]})
    assert why is not None and why.endswith("differ in revision")
    # another task's table may have its own protocol
    elsewhere = {**other, "task": "elsewhere"}
    assert table_conflict({(task, method): [one], ("elsewhere", method): [elsewhere]}) is None


def test_every_committed_record_holds_its_methods_configuration_and_its_tasks_protocol_in_this_layout():
    pytest.importorskip("mujoco")
    from ropeplan.bench.resume import method_config, protocol_config
    from ropeplan.tasks.protocol import protocol_difference

    # records of an earlier layout (the grid's are of layout 2) are migrated as they are read: what they ran with
    # is what this installation's registry configures for their method, setting for setting, under the protocol
    # this installation gives their task
    made = [r for recs in load_records(RESULTS).values() for r in recs]
    assert made
    for record in made:
        task, seed = record["task"], record["seed"]
        assert record["config"]["method"] == method_config(task, record["method"]), seed
        assert protocol_difference(record["config"]["protocol"], protocol_config(task, None)) is None, seed
