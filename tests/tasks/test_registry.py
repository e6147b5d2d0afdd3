"""The registry and the names the command line takes its choices from agree."""

from __future__ import annotations

import pytest

from ropeplan.tasks import names
from ropeplan.tasks.point_reaching import METHODS
from ropeplan.tasks.registry import methods_for
from ropeplan.tasks.threading import THREADING_METHODS


def test_the_names_are_those_of_the_registered_methods():
    assert set(names.POINT_REACHING_METHODS) == set(METHODS)
    assert set(names.THREADING_METHODS) == set(THREADING_METHODS)
    for task in names.TASKS:
        assert tuple(methods_for(task)) == names.method_names(task)
        assert all(m.name == name for name, m in methods_for(task).items())
    with pytest.raises(ValueError, match="task: unknown task 'juggling'; known tasks are"):
        names.method_names("juggling")


def test_the_command_line_offers_the_registered_tasks_and_robots(capsys):
    from ropeplan.cli import main

    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    usage = capsys.readouterr().out
    assert "{" + ",".join(names.TASKS) + "}" in usage and "{" + ",".join(names.ROBOTS) + "}" in usage
