"""Bounded inputs and errors, not tracebacks: every count a flag or file asks for has a limit the refusal names,
nothing is accepted silently, a scene file reads only beside itself, and Ctrl-C and a closed pipe end quietly."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from ropeplan.bench.report import table
from ropeplan.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "scenes" / "hose_gate.toml"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["bench", "pulling", "--seeds", "3-"], "--seeds: expected N or N-M, got '3-'"),
        (["bench", "pulling", "--seeds", "0-100000000"], "100000001 seeds, more than the limit of 10000"),
        (["bench", "pulling", "--iterations", str(10**30)], "--iterations: expected a non-negative integer, got 31"),
        (["bench", "pulling", "--iterations", "100001"], "--iterations: expected an integer in [1, 100000]"),
        (["bench", "pulling", "--workers", "1000"], "--workers: expected an integer in [1, 64], got 1000"),
        (["bench", "pulling", "--trials", "20000"], "--trials: expected an integer in [1, 10000]"),
        (["show", "pulling", "--width", "0"], "--width: expected an integer in [16, 4096], got 0"),
        (["reach", "pulling", "--samples", "10000000"], "--samples: expected an integer in [1, 100000]"),
    ],
)
def test_a_count_beyond_its_limit_is_refused_naming_the_flag_and_the_limit(capsys, tmp_path, argv, message):
    try:
        code = main([*argv, "--out", str(tmp_path / "out")])
    except SystemExit as exc:  # refused by the argument parser
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err, err


def test_a_seed_range_beyond_the_limit_is_refused_before_anything_is_made(capsys, tmp_path):
    t0 = time.perf_counter()
    assert main(["bench", "pulling", "--seeds", "0-100000000", "--out", str(tmp_path / "R")]) == 2
    assert time.perf_counter() - t0 < 5 and not (tmp_path / "R").exists()
    assert "--seeds 0-100000000: 100000001 seeds" in capsys.readouterr().err


def test_a_mesh_grid_too_fine_is_an_error_naming_the_flag(tmp_path, capsys):
    pytest.importorskip("mujoco")
    import numpy as np

    from tests.sim.test_mesh_boxes import _circle, _tube

    verts, faces = _tube(_circle(0.08, 0.0, 2.0 * np.pi, 24, endpoint=False), 0.02, 10, closed=True)
    ring = (
        f'<asset><mesh name="ring" vertex="{" ".join(map(str, verts.ravel().round(6)))}" '
        f'face="{" ".join(map(str, faces.ravel()))}"/></asset>\n  <worldbody>\n'
        '    <body name="ring" pos="0.7 1.0 0.3"><geom type="mesh" mesh="ring"/></body>'
    )
    (tmp_path / "hose_gate.xml").write_text(EXAMPLE.with_suffix(".xml").read_text().replace("<worldbody>", ring, 1))
    (tmp_path / "scene.toml").write_text(EXAMPLE.read_text())
    args = ["skeleton", "--scene-file", str(tmp_path / "scene.toml"), "--meshes", "solid", "--mesh-pitch", "0.0005"]
    assert main(args) == 2
    assert "error: --mesh-pitch: pitch: 0.0005 m gives a grid of" in capsys.readouterr().err


def _state(tmp_path, **extra):
    state = {"rope": [[0, 0, 0], [1, 0, 0], [2, 0, 0]], "grasps": {}, "arm_paths": {}, "skeletons": {}, **extra}
    path = tmp_path / "state.json"
    path.write_text(json.dumps(state))
    return str(path)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ({"tracked": {"n": 100_000_000}}, "rope (tracked): n: expected an integer in [2, 100000], got 100000000"),
        ({"tracked": {"smoothing": 1e300}}, "smoothing: expected a number in [0, 0.25]"),
        ({"attachments": [0, 0]}, "attachments[1]: loc 0.0 is already attachments[0]"),
    ],
)
def test_a_state_that_asks_too_much_or_repeats_itself_is_refused(tmp_path, capsys, extra, message):
    assert main(["signature", "--input", _state(tmp_path, **extra)]) == 2
    assert message in capsys.readouterr().err


def test_an_endless_input_is_read_to_its_limit_only(capsys):
    assert main(["signature", "--input", "/dev/zero"]) == 2
    assert "--input: /dev/zero holds more than the limit of 64 MiB" in capsys.readouterr().err


def _scene(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


SCENE = """
    obstacles = "{obstacles}"
    {extra}
    [attach]
    point = [-0.75, 0.8, 0.1]
    [goal]
    point = [0.25, 0.4, 0.0]
    [start]
    tool = [0.15, 0.35, 0.1]
    route = [[-0.3, 0.75, 0.0], [-0.3, 0.45, 0.0]]
    {rope}
"""


def test_scene_file_errors_name_the_file_and_the_field(tmp_path):
    pytest.importorskip("mujoco")
    from ropeplan.sim.scene_file import load_scene_file

    (tmp_path / "obs.xml").write_text((EXAMPLE.parent / "hose_gate.xml").read_text())
    cases = {
        "rope.length: expected a positive number in [0, 100] m, got 1e+300": {"rope": "[rope]\nlength = 1e300"},
        "obstacles: /dev/zero is outside the scene's folder": {"obstacles": "/dev/zero"},
        "obstacles: ../elsewhere.xml": {"obstacles": "../elsewhere.xml"},
    }
    for message, fields in cases.items():
        path = _scene(tmp_path, SCENE.format(**{"obstacles": "obs.xml", "extra": "", "rope": "", **fields}))
        with pytest.raises(ValueError) as exc:
            load_scene_file(path)
        assert str(exc.value).startswith("scene.toml: ") and message.split(": ", 1)[0] in str(exc.value), exc.value
    deep = _scene(tmp_path, "a = " + "[" * 100_000 + "]" * 100_000 + "\n", "deep.toml")
    with pytest.raises(ValueError, match=r"deep\.toml: not valid TOML"):
        load_scene_file(deep)


def test_a_scene_file_reads_its_includes_beside_itself_from_any_working_directory(tmp_path, monkeypatch):
    pytest.importorskip("mujoco")
    from ropeplan.sim.scene_file import load_scene_file

    folder = tmp_path / "scene"
    folder.mkdir()
    xml = (EXAMPLE.parent / "hose_gate.xml").read_text()
    start = xml.index('<body name="beam"')
    end = xml.index("</body>", start) + len("</body>")
    (folder / "beam.xml").write_text(f"<mujoco>{xml[start:end]}</mujoco>")
    (folder / "obs.xml").write_text(xml[:start] + '<include file="beam.xml"/>' + xml[end:])
    (folder / "scene.toml").write_text(EXAMPLE.read_text().replace('"hose_gate.xml"', '"obs.xml"'))
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    # a same-named file in the working directory must not be the one read
    (elsewhere / "beam.xml").write_text('<mujoco><body name="decoy"><geom size="0.1"/></body></mujoco>')
    monkeypatch.chdir(elsewhere)
    scene = load_scene_file(folder / "scene.toml")
    assert "decoy" not in scene.obstacles_xml and 'name="beam"' in scene.obstacles_xml
    assert list(scene.skeleton()) == list(load_scene_file(EXAMPLE).skeleton())
    (folder / "obs.xml").write_text(xml[:start] + '<include file="../cwd/beam.xml"/>' + xml[end:])
    with pytest.raises(ValueError, match=r"<include file='\.\./cwd/beam\.xml'>: .* is outside the scene's folder"):
        load_scene_file(folder / "scene.toml")
    toml = (folder / "scene.toml").read_text()
    (elsewhere / "beam.xml").write_text((folder / "beam.xml").read_text())
    (folder / "scene.toml").write_text('search_path = ["../cwd"]\n' + toml)  # a folder the scene file allows
    assert 'name="beam"' in load_scene_file(folder / "scene.toml").obstacles_xml


PLUGINS = {
    "a syntax error": ("def broken(:\n", "SyntaxError at"),
    "an import error": ("import no_such_module_anywhere\n", "ModuleNotFoundError"),
    "a 300-character name": (
        "from ropeplan.tasks.policies import RegraspPolicy\n"
        "class P(RegraspPolicy):\n    name = 'a' * 300\n    def choose(self, *a):\n        return None\n",
        "(at most 64 characters",
    ),
    "a constructor with arguments": (
        "from ropeplan.tasks.policies import RegraspPolicy\n"
        "class P(RegraspPolicy):\n    name = 'needs-args'\n    def __init__(self, k):\n        self.k = k\n",
        "P() failed (TypeError",
    ),
}


@pytest.mark.parametrize("kind", sorted(PLUGINS))
def test_a_broken_plugin_is_an_error_before_any_trial(tmp_path, capsys, kind):
    pytest.importorskip("mujoco")
    source, message = PLUGINS[kind]
    plugin = tmp_path / f"plugin_{kind.replace(' ', '_').replace(',', '')}.py"
    plugin.write_text(source)
    out = tmp_path / "R"
    assert main(["bench", "untangle", "--methods", f"{plugin}:P", "--seeds", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: method: ") and message in err and "Traceback" not in err, err
    assert not out.exists()


def test_method_names_from_records_cannot_break_a_markdown_table():
    row = {
        "task": "untangle",
        "method": "a|b<!-- /ropeplan report -->`x`\nrow",
        "success": 1,
        "trials": 2,
        "rate_low": 0.1,
        "rate_high": 0.9,
        "wall_mean": 1.0,
        "wall_std": 0.0,
        "wall_median": 1.0,
        "cpu_mean": float("nan"),
        "cpu_std": 0.0,
        "sim_mean": 1.0,
        "sim_std": 0.0,
        "grasps_mean": 0.0,
        "grasps_std": 0.0,
    }
    line = table([row]).splitlines()[2]
    assert line.startswith(r"| untangle | a\|b\<!-- /ropeplan report --\>\`x\` row | 1/2 |")
    assert line.count(" | ") == table([{**row, "method": "m"}]).splitlines()[2].count(" | ")  # no cell added


def _command(*args, env=None, **kwargs):
    return subprocess.Popen(
        [sys.executable, "-m", "ropeplan", *args],
        env={**os.environ, "PYTHONPATH": str(ROOT / "src"), **(env or {})},
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def test_a_bad_mujoco_gl_is_an_error_naming_it():
    pytest.importorskip("mujoco")
    proc = _command("show", "pulling", env={"MUJOCO_GL": "bogus"}, stdout=subprocess.DEVNULL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and err.startswith("error: invalid value for environment variable MUJOCO_GL: bogus")
    assert "Traceback" not in err


def test_a_closed_pipe_ends_quietly():
    proc = _command("signature", "--demo", stdout=subprocess.PIPE)
    assert proc.stdout is not None
    proc.stdout.readline()
    proc.stdout.close()  # as `| head -1` does
    _, err = proc.communicate(timeout=120)
    assert proc.returncode in (0, 128 + signal.SIGPIPE) and err == "", err


@pytest.mark.parametrize("delay", [0.6, 1.2])
def test_ctrl_c_in_the_first_second_ends_quietly(tmp_path, delay):
    # earlier than the interpreter's own start-up, before any of ropeplan runs, Python itself reports the signal;
    # and a signal that lands inside numba's compiler callbacks is reported by the interpreter as "ignored" (the
    # command still ends), so the command here is one that compiles nothing in its first second
    proc = _command("show", "pulling", "--out", str(tmp_path / "x.png"), stdout=subprocess.DEVNULL)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode in (0, 130, -signal.SIGINT) and "Traceback" not in err, err
