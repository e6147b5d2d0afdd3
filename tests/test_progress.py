"""Progress bars show on a terminal only: logs and CI get the lines the phases print anyway, and nothing else."""

from __future__ import annotations

import io

from ropeplan.bench.runner import Progress
from ropeplan.bench.spec import TrialSpec
from ropeplan.progress import PROGRESS_ENV, bar, shown
from ropeplan.tasks.progress import TrialPrinter


class Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def test_a_bar_is_drawn_on_a_terminal_only_and_can_be_turned_off(monkeypatch):
    monkeypatch.delenv(PROGRESS_ENV, raising=False)
    assert shown(Terminal()) and not shown(io.StringIO())
    assert bar(3, desc="x", unit="it", stream=io.StringIO()) is None
    b = bar(3, desc="draws", unit="draw", stream=(term := Terminal()))
    assert b is not None
    b.update(2)
    assert b.n == 2 and b.total == 3
    b.close()
    assert "draws:" in term.getvalue() and "0/3" in term.getvalue()
    monkeypatch.setenv(PROGRESS_ENV, "0")
    assert not shown(Terminal()) and bar(3, desc="x", unit="it", stream=Terminal()) is None


def test_a_benchmark_prints_one_line_per_trial_in_a_log_and_a_bar_on_a_terminal(monkeypatch):
    monkeypatch.delenv(PROGRESS_ENV, raising=False)
    specs = [TrialSpec("pulling", "signature", s) for s in (0, 1)]
    outcomes = [{"success": True, "wall_time_s": 5.0}, {"success": False, "reason": "budget spent"}]
    log = io.StringIO()
    p = Progress(2, width=4, stream=log)
    for spec, rec in zip(specs, outcomes, strict=True):
        p.update(spec, rec, False)
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("[##..] 1/2 trials, 1 successes, ETA ") and lines[0].endswith("success, 5 s")
    assert lines[1].startswith("[####] 2/2 trials") and "seed 1: failure (budget spent)" in lines[1]
    assert "\r" not in log.getvalue()  # no bar redraws in a log
    term = Terminal()
    p = Progress(2, stream=term)
    for spec, rec in zip(specs, outcomes, strict=True):
        p.update(spec, rec, False)
    text = term.getvalue()
    # the outcome lines are written above the bar, which tqdm redraws with a carriage return
    assert "ran  pulling signature seed 1: failure (budget spent), 0 s" in text and "\r" in text
    assert "trials" in text and "1 successes" in text


class _Record:
    def __init__(self, iterations: int) -> None:
        self.iterations = iterations
        self.grasps = [{"left": None, "right": 1.0}]
        self.signatures = ["{(0, 0)}"]
        self.distances = [0.5 - 0.01 * iterations]
        self.blocklist: list = []
        self.milestones: list = []
        self.events = [{"iteration": 3, "what": "trap"}] if iterations >= 3 else []


def test_a_running_trial_shows_its_iterations_on_a_bar_and_its_events_as_lines(monkeypatch):
    monkeypatch.delenv(PROGRESS_ENV, raising=False)
    log = io.StringIO()
    printer = TrialPrinter(log, every=2, limit=300)
    for k in range(1, 5):
        printer(_Record(k))
    printer.close()
    assert log.getvalue().splitlines() == [
        "  iteration    2: keypoint 0.480 m, signature {(0, 0)}, grasps 0",
        "  iteration    3: trap",
        "  iteration    4: keypoint 0.460 m, signature {(0, 0)}, grasps 0",
    ]
    term = Terminal()
    printer = TrialPrinter(term, every=2, limit=300)
    for k in range(1, 5):
        printer(_Record(k))
    assert printer._bar.n == 4 and printer._bar.total == 300
    printer.close()
    text = term.getvalue()
    assert "  iteration    3: trap\n" in text and "keypoint 0.460 m, grasps 0" in text
    assert "iteration    2: keypoint" not in text  # the bar shows the distance instead of the periodic lines
