"""The registry and the names the command line takes its choices from agree."""

from __future__ import annotations

import pytest

from ropeplan.tasks import methods, names
from ropeplan.tasks.methods import Algorithm, MethodEntry, builtin_names, method_names
from ropeplan.tasks.point_reaching import METHODS, builtin_policy
from ropeplan.tasks.policies import SignaturePolicy
from ropeplan.tasks.registry import method_config, methods_for
from ropeplan.tasks.robots import robot_names
from ropeplan.tasks.threading import THREADING_METHODS, THREADING_NOISE


def test_the_names_are_those_of_the_registered_methods():
    # the paper's table order, ours first
    assert (
        builtin_names(Algorithm.POINT_REACHING)
        == tuple(METHODS)
        == (
            "signature",
            "signature-paper",
            "always-blocklist",
            "no-signature",
            "tamp5",
            "tamp50",
        )
    )
    assert builtin_names(Algorithm.THREADING) == tuple(THREADING_METHODS)
    assert tuple(THREADING_METHODS) == ("signature", "signature-paper", "wang", "tamp5", "tamp50")
    for task in names.TASKS:
        assert tuple(methods_for(task)) == method_names(task)
        assert all(m.name == name for name, m in methods_for(task).items())
    assert method_names("point_reaching") == method_names("untangle")
    with pytest.raises(ValueError, match="task: unknown task 'juggling'; known tasks are"):
        method_names("juggling")
    # the TAMP look-ahead's noise is the loop's own MPPI noise for threading
    assert THREADING_METHODS["tamp5"].lookahead_noise == THREADING_NOISE


def test_a_registered_method_runs_by_name_like_a_built_in_one(monkeypatch):
    monkeypatch.setattr(methods, "_REGISTRY", dict(methods._REGISTRY))
    entry = MethodEntry(
        "signature-no-relink",
        Algorithm.POINT_REACHING,
        "ropeplan.tasks.policies.signature:SignaturePolicy",
        {**methods.entry("untangle", "signature").settings, "relink_cost": 0.0},
        "ropeplan's signature method without the relink term",
    )
    methods.register(entry)
    assert method_names("pulling")[-1] == "signature-no-relink"
    config = methods_for("untangle")["signature-no-relink"]
    assert config.relink_cost == 0.0 and config.reach_cost == 30.0
    assert isinstance(builtin_policy(config), SignaturePolicy)
    assert method_config("untangle", "signature-no-relink")["name"] == "signature-no-relink"
    assert "signature-no-relink" not in methods_for("threading")
    with pytest.raises(ValueError, match="'signature-no-relink' is a registered point_reaching method already"):
        methods.register(entry)
    with pytest.raises(ValueError, match="'signature' is a registered point_reaching method already"):
        methods.register(MethodEntry("signature", Algorithm.POINT_REACHING, "x:Y"), replace=True)


def test_a_method_entry_checks_its_name_and_policy():
    with pytest.raises(ValueError, match="name: expected letters, digits"):
        MethodEntry("my method", Algorithm.THREADING, "m:C")
    with pytest.raises(ValueError, match="policy: expected 'module:Class'"):
        MethodEntry("mine", Algorithm.THREADING, "SignatureThreading")
    with pytest.raises(ValueError, match=r"cannot import its policy 'ropeplan\.nowhere:Policy'"):
        methods.policy_class(MethodEntry("mine", Algorithm.THREADING, "ropeplan.nowhere:Policy"))
    with pytest.raises(ValueError, match="method: 'mine' is not a method of threading; available:"):
        methods.entry("threading", "mine")


def test_the_command_line_offers_the_registered_tasks_and_robots(capsys):
    from ropeplan.cli import main

    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    usage = " ".join(capsys.readouterr().out.split())  # argparse wraps the help text
    assert "{" + ",".join(names.TASKS) + "}" in usage
    # --robot takes a registered robot or a spec of one's own, so its help lists the registered ones
    assert "--robot ROBOT" in usage and f"one of {', '.join(robot_names())} (default val" in usage
