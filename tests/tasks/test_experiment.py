"""A trial as a library call: the spec is checked at the boundary, and the record carries its provenance."""

from __future__ import annotations

import pytest

from ropeplan import __version__
from ropeplan.provenance import software_versions
from ropeplan.tasks.experiment import ExperimentSpec, run_experiment

pytest.importorskip("mujoco")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"task": "knotting"}, "task: expected one of"),
        ({"method": "wang"}, "method: 'wang' is not a method of untangle"),
        ({"seed": -1}, r"seed: expected an integer seed in \[0, "),
        ({"iterations": 0}, "iterations: expected a positive integer or None, got 0"),
        ({"scene_settings": [("route_levels", [1])]}, "scene_settings: expected a mapping"),
    ],
)
def test_a_bad_spec_is_refused_naming_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ExperimentSpec(**{"task": "untangle", "method": "signature", "seed": 0, **kwargs})


def test_a_library_caller_gets_the_record_with_its_provenance():
    spec = ExperimentSpec("untangle", "signature", 0, scene_settings={"goal_radius": 0.05}, iterations=2)
    record = run_experiment(spec)
    assert (record.task, record.method, record.seed, record.iterations) == ("untangle", "signature", 0, 2)
    config = record.config
    assert list(config)[:4] == ["version", "software", "scene", "scene_settings"]
    assert config["version"] == __version__ and config["software"] == software_versions()
    assert config["scene_settings"] == {"goal_radius": 0.05} and config["scene"]["goal_radius"] == 0.05
    assert config["point_reaching"]["max_iterations"] == 2 and config["method"]["name"] == "signature"
