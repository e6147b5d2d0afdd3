"""Records of earlier layouts are migrated to this one as they are read."""

from __future__ import annotations

import copy
import math

import pytest

from ropeplan.tasks.record import SCHEMA_VERSION, migrate

_SIGNATURE_V3 = {
    "use_signature": True,
    "always_blocklist": False,
    "tamp_horizon": 0,
    "whole_body": True,
    "blocklist_rule": "reach",
    "near_goal": 3.0,
    "hanging": True,
    "one_grasp_classes": True,
    "unlinked_open": True,
    "reach_moves": True,
    "reach_gain": 0.05,
    "reach_attempts": 3,
    "reach_cost": 30.0,
    "relink_cost": 100.0,
}
_THREADING_V3 = {
    "planner": "signature",
    "tamp_horizon": 0,
    "whole_body": True,
    "tip_slack": 0.0,
    "final_handover": False,
    "goal_lookahead": 0,
    "lookahead_noise": None,
}


def _v3(task: str, method: dict) -> dict:
    return {"task": task, "method": method["name"], "schema_version": 3, "config": {"method": method}}


@pytest.mark.parametrize(
    ("task", "made", "now"),
    [
        # Alg. 1: the signature methods keep their settings, less the two flags
        (
            "untangle",
            {"name": "signature", **_SIGNATURE_V3},
            {
                "name": "signature",
                **{k: v for k, v in _SIGNATURE_V3.items() if k not in ("use_signature", "tamp_horizon")},
            },
        ),
        # a TAMP method keeps its horizon, no-signature only its name and arm planner
        (
            "pulling",
            {"name": "tamp50", **_SIGNATURE_V3, "use_signature": False, "tamp_horizon": 50},
            {"name": "tamp50", "whole_body": True, "horizon": 50},
        ),
        (
            "untangle",
            {"name": "no-signature", **_SIGNATURE_V3, "use_signature": False},
            {"name": "no-signature", "whole_body": True},
        ),
        # a plug-in's settings are its own
        (
            "untangle",
            {"name": "mine", "tamp_horizon": 3, "spec": "m:C"},
            {"name": "mine", "tamp_horizon": 3, "spec": "m:C"},
        ),
        # Alg. 2: told apart by the planner
        (
            "threading",
            {"name": "signature", **_THREADING_V3, "goal_lookahead": 6},
            {"name": "signature", "whole_body": True, "tip_slack": 0.0, "final_handover": False, "goal_lookahead": 6},
        ),
        (
            "threading",
            {
                "name": "tamp5",
                **_THREADING_V3,
                "planner": "tamp",
                "tamp_horizon": 5,
                "lookahead_noise": math.radians(1.0),
            },
            {"name": "tamp5", "whole_body": True, "horizon": 5, "lookahead_noise": math.radians(1.0)},
        ),
        ("threading", {"name": "wang", **_THREADING_V3, "planner": "wang"}, {"name": "wang", "whole_body": True}),
        (
            "threading",
            {"name": "mine", **_THREADING_V3, "spec": "f.py:C"},
            {"name": "mine", "whole_body": True, "spec": "f.py:C"},
        ),
        # settings a registered method adds stay
        (
            "threading",
            {"name": "signature-topo", **_THREADING_V3, "topology_keep": 3.0},
            {
                "name": "signature-topo",
                "whole_body": True,
                "tip_slack": 0.0,
                "final_handover": False,
                "goal_lookahead": 0,
                "topology_keep": 3.0,
            },
        ),
    ],
)
def test_a_layout_3_method_configuration_keeps_what_its_method_decides(task, made, now):
    record = _v3(task, made)
    kept = copy.deepcopy(record)
    migrated = migrate(record)
    assert migrated["schema_version"] == SCHEMA_VERSION == 6
    assert migrated["config"]["method"] == now
    assert record == kept  # a copy: the record read stays as it was


def test_a_layout_4_threading_protocol_hands_its_methods_settings_to_them():
    def v4(method: dict) -> dict:
        loop = {"back_off": 0.05, "disc_cooldown": 2, "wang_tool_distance": 0.1}
        protocol = {"task": "threading", "loop": loop}
        return {
            "task": "threading",
            "method": method["name"],
            "schema_version": 4,
            "config": {"protocol": protocol, "method": method},
        }

    signature = migrate(v4({"name": "signature", "whole_body": True, "tip_slack": 0.0}))
    wang = migrate(v4({"name": "wang", "whole_body": True}))
    tamp = migrate(v4({"name": "tamp5", "whole_body": True, "horizon": 5}))
    for record in (signature, wang, tamp):  # the protocol keeps what every method shares
        assert record["config"]["protocol"]["loop"] == {"back_off": 0.05}
    assert signature["config"]["method"]["disc_cooldown"] == 2
    assert wang["config"]["method"] == {"name": "wang", "whole_body": True, "tool_distance": 0.1}
    assert tamp["config"]["method"] == {"name": "tamp5", "whole_body": True, "horizon": 5}


def test_a_layout_5_candidates_infinite_cost_becomes_null():
    inf = float("inf")
    skipped = {"status": "not simulated", "cost": inf, "terms": {"not_simulated": inf}}
    ok = {"status": "ok", "cost": 0.5, "terms": {"geodesic": 0.5}}
    record = {
        "task": "untangle",
        "schema_version": 5,
        "regrasps": [{"iteration": 4, "results": [skipped, ok]}, {"iteration": 9}],
        "config": {},
    }
    migrated = migrate(record)
    assert migrated["schema_version"] == 6
    first, second = migrated["regrasps"][0]["results"]
    assert first == {"status": "not simulated", "cost": None, "terms": {"not_simulated": None}}
    assert second == ok
    assert migrated["regrasps"][1] == {"iteration": 9}
    assert record["regrasps"][0]["results"][0]["cost"] == inf  # a copy: the record read stays as it was


def test_a_record_of_this_layout_or_of_one_no_migration_reaches_is_returned_as_it_is():
    record = {"task": "untangle", "schema_version": SCHEMA_VERSION, "config": {"method": {"name": "x"}}}
    assert migrate(record) is record
    first = {"task": "untangle", "config": {"point_reaching": {}}}  # layout 1: before protocols
    assert migrate(first) is first
