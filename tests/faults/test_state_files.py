"""``ropeplan signature --input``: a state file is read strictly, and every fault ends in one line and exit 2."""

from __future__ import annotations

import json

import pytest

from ropeplan.cli import main
from ropeplan.topology.examples import example_states


@pytest.fixture
def state() -> dict:
    s = example_states()["tangled"]
    return {
        "rope": s.rope.tolist(),
        "grasps": dict(s.grasps),
        "arm_paths": {k: v.tolist() for k, v in s.arm_paths.items()},
        "skeletons": {k: v.tolist() for k, v in s.skeletons.items()},
        "attachments": list(s.attachments),
        "base": s.base.tolist(),
    }


def rejected(tmp_path, capsys, content: str | bytes) -> str:
    """Run the command on a file with ``content``; check exit 2 with one line on stderr, and return that line."""
    path = tmp_path / "state.json"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    assert main(["signature", "--input", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(path) in lines[0], captured.err
    return lines[0]


@pytest.mark.parametrize("content", ["[]", "null", "3", '"rope"', "[1, 2, 3]"])
def test_valid_json_of_the_wrong_shape_is_rejected(tmp_path, capsys, content):
    line = rejected(tmp_path, capsys, content)
    assert (
        "expected a JSON object with keys rope, grasps, arm_paths, skeletons, attachments, base and tracked, got"
        in line
    )


def test_unknown_and_missing_keys_are_rejected_by_name(tmp_path, capsys, state):
    misspelt = {**{k: v for k, v in state.items() if k != "skeletons"}, "skeleton": state["skeletons"]}
    assert "unknown key 'skeleton'; a state has the keys" in rejected(tmp_path, capsys, json.dumps(misspelt))
    assert "unknown key 'attach_depth'" in rejected(tmp_path, capsys, json.dumps({**state, "attach_depth": 2.0}))
    for key in ("skeletons", "grasps", "arm_paths", "rope"):
        line = rejected(tmp_path, capsys, json.dumps({k: v for k, v in state.items() if k != key}))
        assert f"has no key {key!r} (a state needs rope, grasps, arm_paths and skeletons)" in line
    # the optional keys may be left out, and base may be null
    for optional in ({k: v for k, v in state.items() if k not in ("attachments", "base")}, {**state, "base": None}):
        (tmp_path / "ok.json").write_text(json.dumps(optional))
        assert main(["signature", "--input", str(tmp_path / "ok.json"), "--json"]) == 0
        assert capsys.readouterr().err == ""


def test_values_of_the_wrong_type_are_rejected_naming_the_key(tmp_path, capsys, state):
    rope = state["rope"]
    cases = {
        "rope[0][0]: expected a number, got a string ('1')": {"rope": [["1", 0, 0], *rope[1:]]},
        "rope[2][1]: expected a number, got a boolean": {"rope": [*rope[:2], [0, True, 0], *rope[3:]]},
        "rope: expected a list, got an object": {"rope": {"x": 1}},
        "grasps['right']: expected a number, got a string ('0.9')": {"grasps": {"right": "0.9"}},
        "grasps['right']: expected a number, got a boolean": {"grasps": {"right": True}},
        "grasps: expected an object gripper name -> loc, got a list": {"grasps": [0.9]},
        "arm_paths['right'][0]: expected a list, got a number (0)": {"arm_paths": {"right": [0, 0, 0]}},
        "skeletons: expected an object loop name -> [[x, y, z], ...], got a list": {"skeletons": []},
        "attachments: expected a list, got a number (0.0)": {"attachments": 0.0},
        "attachments: expected a list, got a string ('0')": {"attachments": "0"},
        "base: expected a list, got a string ('origin')": {"base": "origin"},
        "grasps['right']: expected a number, got an integer too large for a float": {"grasps": {"right": 10**400}},
    }
    for message, change in cases.items():
        assert message in rejected(tmp_path, capsys, json.dumps({**state, **change}))


def test_repeated_keys_and_unreadable_files_are_rejected(tmp_path, capsys, state):
    text = json.dumps(state)
    assert "key 'skeletons' appears twice in one object" in rejected(tmp_path, capsys, text[:-1] + ', "skeletons": {}}')
    twice = json.dumps({**state, "grasps": {}})[:-1].replace('"grasps": {}', '"grasps": {"right": 0.5, "right": 0.9}')
    assert "key 'right' appears twice" in rejected(tmp_path, capsys, twice + "}")
    assert "cannot read" in rejected(tmp_path, capsys, b"\xff\xfe{}")  # not UTF-8
    assert "JSON nested too deeply" in rejected(tmp_path, capsys, "[" * 100_000 + "]" * 100_000)
    assert "not valid JSON" in rejected(tmp_path, capsys, text[:100])
