"""A method of one's own: plug-in specs are loaded and checked, and one runs in the benchmark beside ours."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ropeplan.tasks.policies import RegraspPolicy, load_policy
from ropeplan.tasks.registry import check_method, method_config, method_label

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = "examples/random_regrasp.py:RandomRegrasp"

PLUGINS = textwrap.dedent(
    """
    from ropeplan.tasks.policies import RegraspPolicy

    class Named(RegraspPolicy):
        name = "mine"
        def at_trap(self, context):
            return context.plan(candidates=[])

    class Nameless(RegraspPolicy):
        def at_trap(self, context):
            return context.plan()

    class Signature(Named):
        name = "signature"

    class NeedsArgs(Named):
        def __init__(self, k):
            self.k = k

    class NotAPolicy:
        name = "x"
    """
)


@pytest.fixture
def plugin_file(tmp_path: Path) -> Path:
    path = tmp_path / "my_methods.py"
    path.write_text(PLUGINS)
    return path


def test_a_spec_names_a_policy_class_in_a_file_or_a_module(plugin_file, monkeypatch):
    cls = load_policy(f"{plugin_file}:Named")
    assert issubclass(cls, RegraspPolicy) and cls.name == "mine"
    assert load_policy(f"{plugin_file}:Named") is cls  # loaded once
    monkeypatch.syspath_prepend(str(plugin_file.parent))
    assert load_policy("my_methods:Named").name == "mine"
    assert method_label(f"{plugin_file}:Named") == "mine" and method_label("signature") == "signature"
    check_method("untangle", f"{plugin_file}:Named")
    assert method_config("untangle", f"{plugin_file}:Named") == {"name": "mine", "spec": f"{plugin_file}:Named"}


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("{file}", "expected 'module:Class' or 'path/to/file.py:Class'"),
        ("{file}:", "expected 'module:Class'"),
        ("{dir}/nothing.py:Named", "no file"),
        ("no_such_module_here:Named", "cannot import 'no_such_module_here'"),
        ("{file}:Missing", "has no 'Missing'"),
        ("{file}:NotAPolicy", "NotAPolicy is not a ropeplan.tasks.policies.RegraspPolicy subclass"),
        ("{file}:Nameless", "Nameless.name must be a name of letters, digits, '-' and '_', got ''"),
    ],
)
def test_a_bad_spec_is_refused_naming_it(plugin_file, spec, message):
    spec = spec.format(file=plugin_file, dir=plugin_file.parent)
    with pytest.raises(ValueError, match="method: ") as exc:
        load_policy(spec)
    assert message in str(exc.value)


def test_a_plugin_may_not_take_a_built_in_name_nor_run_where_methods_are_not_policies(plugin_file):
    with pytest.raises(ValueError, match="is named 'signature', the name of a built-in method"):
        check_method("untangle", f"{plugin_file}:Signature")
    with pytest.raises(ValueError, match="plug-in methods run on \\['pulling', 'untangle'\\]"):
        check_method("threading", f"{plugin_file}:Named")
    with pytest.raises(ValueError, match=r"NeedsArgs\(\) failed .* a plug-in is made without arguments"):
        method_config("pulling", f"{plugin_file}:NeedsArgs")


def test_the_example_plugin_runs_in_the_benchmark_and_the_report(tmp_path):
    # Pulling trial 0 starts with nothing grasped, so the policy is asked at the first iteration: one random grasp
    # change (one candidate), executed if feasible; two iterations keep the test short
    out = tmp_path / "results"
    cmd = [sys.executable, "-m", "ropeplan", "bench", "pulling", "--methods", EXAMPLE, "--seeds", "0", "--iterations"]
    proc = subprocess.run([*cmd, "2", "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    record = json.loads((out / "pulling" / "random-regrasp" / "seed_0.json").read_text())
    assert record["method"] == "random-regrasp" and record["iterations"] == 2
    assert record["config"]["method"] == {"name": "random-regrasp", "spec": EXAMPLE}
    assert record["regrasps"][0]["iteration"] == 0 and record["regrasps"][0]["candidates"] == 1
    assert len(record["grasps"]) == 1 + (record["regrasps"][0]["best_cost"] is not None)
    again = subprocess.run([*cmd, "2", "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and "kept pulling random-regrasp seed 0" in again.stdout + again.stderr
    report = subprocess.run(
        [sys.executable, "-m", "ropeplan", "report", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert report.returncode == 0, report.stderr
    assert "| pulling | random-regrasp | 0/1 |" in report.stdout
