"""Every output path is checked before any work (exit 2 naming the path and the reason), and a record that cannot be
written at the end goes to a fallback file that is named, never nowhere."""

from __future__ import annotations

import json

import pytest

from ropeplan import cli
from ropeplan.cli import main
from ropeplan.validation import writable_dir, writable_file


@pytest.fixture
def nothing_runs(monkeypatch):
    """Generating a trial or running a benchmark is an error: the output check must come first."""
    pytest.importorskip("mujoco")
    import ropeplan.bench
    import ropeplan.sim

    def forbidden(*args, **kwargs):
        raise AssertionError("a trial was generated or run before its output path was checked")

    monkeypatch.setattr(ropeplan.sim, "make_trial", forbidden)
    monkeypatch.setattr(ropeplan.bench, "run_trials", forbidden)


def _bad_paths(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    return {
        "missing directory": (tmp_path / "missing" / "out.x", "the directory", "does not exist"),
        "directory under a file": (a_file / "out.x", "the directory", "is a file"),
        "a directory": (tmp_path, "is a directory", "expected a file name"),
    }


@pytest.mark.parametrize("case", ["missing directory", "directory under a file", "a directory"])
@pytest.mark.parametrize(
    ("command", "option", "suffix"),
    [
        (["run", "untangle"], "--out", ".json"),
        (["run", "threading"], "--video", ".mp4"),
        (["show", "pulling"], "--out", ".png"),
        (["reach", "pulling"], "--video", ".mp4"),
    ],
)
def test_output_files_are_checked_before_any_work(tmp_path, capsys, nothing_runs, case, command, option, suffix):
    path, *reasons = _bad_paths(tmp_path)[case]
    path = path.with_suffix(suffix) if case != "a directory" else path
    assert main([*command, option, str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {option}: ") and str(path) in err
    assert all(r in err for r in reasons), err


def test_result_directories_are_checked_before_any_work(tmp_path, capsys, nothing_runs):
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    assert main(["bench", "untangle", "--seeds", "0", "--out", str(a_file)]) == 2
    assert f"error: --out: {a_file} is a file, expected a directory" in capsys.readouterr().err
    assert main(["bench", "untangle", "--seeds", "0", "--out", str(a_file / "results")]) == 2
    assert f"error: --out: cannot write in {a_file / 'results'}" in capsys.readouterr().err
    results = tmp_path / "results"
    (results / "untangle" / "signature").mkdir(parents=True)
    assert main(["report", str(results), "--out", str(a_file)]) == 2
    assert f"{a_file} is a file, expected a directory" in capsys.readouterr().err
    assert main(["report", str(results), "--into", str(tmp_path / "missing" / "README.md")]) == 2
    assert "--into: cannot write" in capsys.readouterr().err


def test_a_missing_result_directory_is_made(tmp_path):
    made = writable_dir(tmp_path / "new" / "results", "--out")
    assert made.is_dir() and list(made.iterdir()) == []  # the write probe leaves nothing behind
    assert writable_file(tmp_path / "trial.json", "--out") == tmp_path / "trial.json"
    assert not (tmp_path / "trial.json").exists()  # a check creates nothing


def test_a_record_that_cannot_be_written_goes_to_a_named_fallback_file(tmp_path):
    from ropeplan.tasks.record import RecordNotWritten, save_record

    gone = tmp_path / "removed during the trial" / "trial.json"
    record = {"task": "untangle", "seed": 3}
    with pytest.raises(RecordNotWritten) as exc:
        save_record(record, gone, "untangle-signature")
    message = str(exc.value)
    assert message.startswith(f"could not write {gone} (No such file or directory); the record is in ")
    fallback = exc.value.fallback
    try:
        assert str(fallback) == message.rsplit("the record is in ", 1)[1]
        assert json.loads(fallback.read_text()) == record
        assert "ropeplan-unsaved-untangle-signature-" in fallback.name
    finally:
        fallback.unlink()
    assert cli.RECORD_NOT_WRITTEN_EXIT == 4  # what `ropeplan run` exits with then, the message on stderr
    assert save_record(record, tmp_path / "t.json") == tmp_path / "t.json"
    assert json.loads((tmp_path / "t.json").read_text()) == record
