"""A full disk loses no finished record and cuts no document: ``bench`` and ``run`` keep a record they cannot write in
a fallback file they name, and ``report --into`` leaves the document as it was or writes it whole.

The full disk is a small tmpfs, mounted by the test (root only; skipped otherwise), filled to its last block."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import tempfile
from pathlib import Path

import pytest

from ropeplan.bench.resume import protocol_config
from ropeplan.cli import main
from ropeplan.tasks.record import RecordNotWritten, save_record

from .records import fake_trials, record, store


def _fill(folder: Path) -> None:
    """Write to ``folder`` until its file system has no block left."""
    fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    try:
        while True:
            os.write(fd, b"\0" * 512)
    except OSError as exc:
        assert exc.errno == errno.ENOSPC
    finally:
        os.close(fd)


@pytest.fixture
def small_disk(tmp_path):
    """A 256 KiB tmpfs at ``tmp_path / "disk"``, unmounted afterwards."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    disk = tmp_path / "disk"
    disk.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(disk)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", str(disk)], check=True)


def _fallbacks(text: str) -> list[Path]:
    return [Path(w.rstrip(".;,)")) for w in text.split() if "ropeplan-unsaved-" in w]


def test_bench_on_a_disk_that_fills_keeps_every_finished_record(small_disk, monkeypatch, capsys):
    pytest.importorskip("mujoco")
    results = small_disk / "R"
    protocol = protocol_config("untangle", None)
    store(results, record(seed=0, protocol=protocol))
    ran: list[int] = []

    def fills_the_disk(spec, iterations):
        _fill(small_disk)  # the disk fills while the trial runs
        return record(spec.task, spec.label, spec.seed, success=False, protocol=protocol)

    fake_trials(monkeypatch, ran, make=fills_the_disk)
    assert main(["bench", "untangle", "--seeds", "0-3", "--out", str(results)]) == 4
    err = capsys.readouterr().err
    assert ran == [1]  # after the first record that could not be written, no new trial starts
    [fallback] = set(_fallbacks(err))
    try:
        assert "could not write" in err and "seed_1.json" in err and "No space left on device" in err
        assert fallback.parent == Path(tempfile.gettempdir()) and "untangle-signature-seed_1" in fallback.name
        kept = json.loads(fallback.read_text())
        assert (kept["seed"], kept["success"]) == (1, False)
    finally:
        fallback.unlink()
    assert [p.name for p in (results / "untangle" / "signature").iterdir()] == ["seed_0.json"]  # no part, no temp


def test_run_on_a_full_disk_keeps_the_old_file_and_the_record_in_a_named_file_safe_fallback(small_disk):
    out = small_disk / "trial.json"
    out.write_text('{"old": true}')
    _fill(small_disk)
    spec = "examples/random_regrasp.py:RandomRegrasp"  # a plug-in spec: '/' and ':' are no part of a file name
    rec = record(method="random-regrasp", seed=3)
    with pytest.raises(RecordNotWritten) as exc:
        save_record(rec, out, f"untangle-{spec}")
    fallback = exc.value.fallback
    try:
        assert fallback is not None and fallback.name.startswith("ropeplan-unsaved-untangle-examples_random_regrasp")
        assert json.loads(fallback.read_text()) == rec and str(fallback) in str(exc.value)
    finally:
        fallback.unlink()
    assert out.read_text() == '{"old": true}'  # not a 0-byte file in place of the old one
    assert sorted(p.name for p in small_disk.iterdir()) == ["filler", "trial.json"]


def test_report_into_a_document_on_a_full_disk_leaves_it_unchanged_or_complete(small_disk, tmp_path, capsys):
    results = tmp_path / "R"
    store(results, record(seed=0), record(seed=1, success=False))
    doc = small_disk / "README.md"
    body = "# Results\n\n" + "A line of prose that the table must not cut.\n" * 200
    original = body + "<!-- ropeplan report -->\nold table\n<!-- /ropeplan report -->\n" + "Closing words.\n"
    doc.write_text(original)
    _fill(small_disk)
    assert main(["report", str(results), "--no-plots", "--into", str(doc)]) == 1
    err = capsys.readouterr().err
    assert f"--into: could not write {doc}" in err and "it is unchanged" in err
    assert doc.read_text() == original
    (small_disk / "filler").unlink()  # room again: the document is written whole
    assert main(["report", str(results), "--no-plots", "--into", str(doc)]) == 0
    text = doc.read_text()
    assert text.startswith(body) and text.endswith("<!-- /ropeplan report -->\nClosing words.\n")
    assert "| untangle | signature | 1/2 |" in text
    assert sorted(p.name for p in small_disk.iterdir()) == ["README.md"]


def test_a_video_that_fails_mid_trial_costs_neither_the_trial_nor_the_record(monkeypatch, capsys):
    pytest.importorskip("mujoco")
    from ropeplan.commands.common import Video
    from ropeplan.sim import render

    closed = []

    class FailingVideo:
        def __init__(self, world, path, *, fps):
            self.frames = 0

        def frame(self, world, caption):
            self.frames += 1
            if self.frames == 3:
                raise OSError(errno.ENOSPC, "No space left on device")

        def close(self):
            closed.append(True)

    monkeypatch.setattr(render, "EpisodeVideo", FailingVideo)
    video = Video(None, "v.mp4")
    for k in range(10):  # the episode loop goes on whatever the video does
        video.recorder.frame(None, f"step {k}")
    video.close()
    captured = capsys.readouterr()
    assert "warning: --video: could not write v.mp4 ([Errno 28] No space left on device)" in captured.err
    assert "wrote v.mp4" not in captured.out and closed == [True] and video.failed
