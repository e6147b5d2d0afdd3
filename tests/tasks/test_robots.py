"""The robot registry: robots by name or spec, the default robot unnamed in records, and a robot from its MJCF file
that is the same model as the built-in one it describes."""

from __future__ import annotations

import dataclasses
import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ropeplan.sim import make_world
from ropeplan.sim.robot import robot_key
from ropeplan.tasks import robots
from ropeplan.tasks.robots import DEFAULT_ROBOT, RobotEntry, robot_model, robot_names

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "robots" / "openarm_mjcf.py"


def _model_digest(world) -> str:
    """A digest of every numeric array of the compiled model (names left out: they name the robot)."""
    h = hashlib.sha256()
    for name in sorted(dir(world.model)):
        value = getattr(world.model, name)
        if not name.startswith(("_", "name")) and isinstance(value, np.ndarray):
            h.update(name.encode() + np.ascontiguousarray(value).tobytes())
    return h.hexdigest()


def test_the_built_in_robots_are_registered_and_the_default_is_the_worlds():
    assert robot_names()[:2] == ("val", "openarm") and DEFAULT_ROBOT == "val"
    assert robot_model("val") is None  # the worlds' default, which records do not name
    with pytest.raises(ValueError, match=r"robot: expected one of \['val', 'openarm'\] or a 'module:name' spec"):
        robot_model("ur5")
    with pytest.raises(
        ValueError, match=r"robot: 'ropeplan\.sim\.robot:Nothing': 'ropeplan\.sim\.robot' has no 'Nothing'"
    ):
        robot_model("ropeplan.sim.robot:Nothing")
    with pytest.raises(ValueError, match=r"robot: 'ropeplan\.sim\.robot:CONTACT': CONTACT is not a robot model"):
        robot_model("ropeplan.sim.robot:CONTACT")
    with pytest.raises(ValueError, match=r"robot: 'nowhere\.py:robot': no file 'nowhere\.py'"):
        robot_model("nowhere.py:robot")
    # a spec that names a robot class is made without arguments
    assert type(robot_model("ropeplan.sim.robot:ValRobot")).__name__ == "ValRobot"


def test_a_registered_robot_is_known_by_name(monkeypatch):
    monkeypatch.setattr(robots, "_REGISTRY", dict(robots._REGISTRY))
    robots.register(RobotEntry("val-again", "ropeplan.sim.robot:ValRobot", "Val under another name"))
    assert "val-again" in robot_names() and type(robot_model("val-again")).__name__ == "ValRobot"
    with pytest.raises(ValueError, match="robot: 'val-again' is a registered robot already"):
        robots.register(RobotEntry("val-again", "ropeplan.sim.robot:ValRobot"))
    with pytest.raises(ValueError, match="model: expected 'module:name'"):
        RobotEntry("mine", "ValRobot")


def test_robots_of_one_class_with_other_settings_have_other_keys():
    """The trial bank and the trap test's cache tell robots apart by this key; Val's stays "val" (the packaged bank
    is keyed by it)."""
    pytest.importorskip("openarm_mujoco")
    from ropeplan.sim.openarm import OpenArmRobot

    assert robot_key(None) == "val"
    assert robot_key(OpenArmRobot()) == robot_key(OpenArmRobot()) != robot_key(OpenArmRobot(mount=(0, 0, 0.5)))


def test_openarm_is_a_robot_from_its_mjcf_file_and_the_example_is_the_same_model():
    """OpenArm comes in as an MjcfRobot of its package's file; the example in examples/robots names the same parts
    by hand, so its model (every array MuJoCo compiles) and its description are OpenArm's."""
    pytest.importorskip("openarm_mujoco")
    from ropeplan.sim.openarm import OpenArmRobot

    example = robot_model(f"{EXAMPLE}:robot")
    assert example.name == "openarm-mjcf"
    builtin = make_world("untangle", robot=OpenArmRobot())
    mine = make_world("untangle", robot=example)
    assert _model_digest(mine) != _model_digest(make_world("untangle"))  # not Val
    assert _model_digest(mine) == _model_digest(builtin)
    assert mine.robot.home == builtin.robot.home
    for a, b in zip(mine.robot.grippers, builtin.robot.grippers, strict=True):  # but for the mount's name
        assert a.skeleton_bodies[1:] == b.skeleton_bodies[1:] and dataclasses.replace(a, skeleton_bodies=()) == (
            dataclasses.replace(b, skeleton_bodies=())
        )
    assert mine.robot.base_body == "openarm-mjcf_mount" and builtin.robot.base_body == "openarm_mount"


def test_an_mjcf_robot_names_what_its_file_lacks():
    pytest.importorskip("openarm_mujoco")
    from ropeplan.sim.mjcf_robot import MjcfGripper, MjcfRobot

    example = robot_model(f"{EXAMPLE}:robot")
    wrong = dataclasses.replace(example.grippers[0], finger_joint="no_such_joint")
    with pytest.raises(ValueError, match="has no joint named 'no_such_joint'"):
        make_world("untangle", robot=dataclasses.replace(example, grippers=(wrong, example.grippers[1])))
    with pytest.raises(ValueError, match=r"cannot read its MJCF file /nowhere\.xml"):
        make_world("untangle", robot=MjcfRobot(file="/nowhere.xml", grippers=()))
    with pytest.raises(ValueError, match="expected one actuator per arm joint, got 2 joints and 1 actuators"):
        MjcfGripper("left", ("a", "b"), ("a",), "f", "fj", "hand", (0, 0, 0), ("hand",))


@pytest.mark.slow
def test_the_example_robot_runs_an_untangle_trial_end_to_end(tmp_path):
    pytest.importorskip("openarm_mujoco")
    out = tmp_path / "trial.json"
    done = subprocess.run(
        [sys.executable, "-m", "ropeplan", "run", "untangle", "--robot", f"{EXAMPLE}:robot", "--seed", "0",
         "--iterations", "3", "--scene", "acceptance=any", "--out", str(out)],
        capture_output=True, text=True, cwd=ROOT, check=False,
    )  # fmt: skip
    assert done.returncode in (0, 1), done.stderr  # success or task failure, nothing else
    import json

    record = json.loads(out.read_text())
    assert record["config"]["robot"] == f"{EXAMPLE}:robot" and record["iterations"] == 3
