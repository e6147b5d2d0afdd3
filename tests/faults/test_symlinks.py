"""Nothing is written where the user did not name: a symbolic link planted in a results folder, in the place of any
file a command writes there, is replaced by the file; the file it points to, outside, stays as it was."""

from __future__ import annotations

import json
import os

import pytest

from ropeplan.bench.resume import protocol_config
from ropeplan.cli import main
from ropeplan.files import atomic_path, write_atomic

from .records import fake_trials, record, store

pytest.importorskip("matplotlib")

WRITTEN_BY_REPORT = ("report.md", "report.csv", "untangle_success.png", "untangle_wall_time.png", "untangle_paired.png")


def _victims(tmp_path):
    """Files outside the results folder, with their contents, and a name that must not come to exist."""
    outside = tmp_path / "outside"
    outside.mkdir()
    files = {name: outside / f"victim-{name}" for name in (*WRITTEN_BY_REPORT, "seed_1.json", "tamp5-seed_0.json")}
    for path in files.values():
        path.write_text(f"precious {path.name}\n")
    return outside, files


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_links_planted_for_every_file_bench_and_report_write_change_nothing_outside(tmp_path, monkeypatch, capsys):
    pytest.importorskip("mujoco")
    results = tmp_path / "R"
    store(results, record(seed=0, protocol=protocol_config("untangle", None)))
    outside, victims = _victims(tmp_path)
    before = _snapshot(outside)
    signature_dir = results / "untangle" / "signature"
    (signature_dir / "seed_1.json").symlink_to(victims["seed_1.json"])
    tamp_dir = results / "untangle" / "tamp5"
    tamp_dir.mkdir(parents=True)
    (tamp_dir / "seed_0.json").symlink_to(victims["tamp5-seed_0.json"])
    (tamp_dir / "seed_1.json").symlink_to(outside / "not-there.json")  # a dangling link: nothing may appear there
    for name in WRITTEN_BY_REPORT:
        (results / name).symlink_to(victims[name])
    ran: list[int] = []
    fake_trials(monkeypatch, ran)
    assert main(["bench", "untangle", "--methods", "signature,tamp5", "--seeds", "0-1", "--out", str(results)]) == 0
    assert sorted(ran) == [0, 1, 1]  # the two linked records were not records: moved aside and run
    assert main(["report", str(results)]) == 0
    capsys.readouterr()
    assert _snapshot(outside) == before  # nothing outside changed, nothing new there
    for path in [*(results / n for n in WRITTEN_BY_REPORT), signature_dir / "seed_1.json", tamp_dir / "seed_1.json"]:
        assert path.is_file() and not path.is_symlink(), path
    assert json.loads((tamp_dir / "seed_0.json").read_text())["method"] == "tamp5"
    report_md = (results / "report.md").read_text()
    assert "| untangle | signature | 2/2 |" in report_md and "| untangle | tamp5 | 2/2 |" in report_md


def test_a_linked_method_folder_that_leads_outside_is_refused(tmp_path, monkeypatch, capsys):
    pytest.importorskip("mujoco")
    results, elsewhere = tmp_path / "R", tmp_path / "elsewhere"
    elsewhere.mkdir()
    (results / "untangle").mkdir(parents=True)
    (results / "untangle" / "signature").symlink_to(elsewhere, target_is_directory=True)
    ran: list[int] = []
    fake_trials(monkeypatch, ran)
    assert main(["bench", "untangle", "--seeds", "0", "--out", str(results)]) == 2
    err = capsys.readouterr().err
    assert "a symbolic link leads out of the result directory" in err and "signature" in err
    assert ran == [] and list(elsewhere.iterdir()) == []


def test_a_link_the_user_names_is_followed_and_its_target_replaced_whole(tmp_path):
    target = tmp_path / "docs" / "README.md"
    target.parent.mkdir()
    target.write_text("old\n")
    os.chmod(target, 0o640)
    named = tmp_path / "README.md"
    named.symlink_to(target)
    assert write_atomic(named, "new\n", follow=True) == target.resolve()
    assert named.is_symlink() and target.read_text() == "new\n"
    assert oct(target.stat().st_mode & 0o777) == oct(0o640)  # the document keeps its permissions
    write_atomic(named, "replaced\n")  # not the user's name: the link itself is replaced
    assert not named.is_symlink() and named.read_text() == "replaced\n" and target.read_text() == "new\n"
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["README.md", "README.md", "docs"]  # no temporary left


def test_a_writer_that_fails_leaves_neither_a_part_nor_a_temporary(tmp_path):
    video = tmp_path / "v.mp4"
    video.write_bytes(b"an older video")
    with pytest.raises(RuntimeError), atomic_path(video) as tmp:
        tmp.write_bytes(b"half a vid")
        raise RuntimeError("FFmpeg died")
    with pytest.raises(OSError, match="nothing was written"), atomic_path(video):
        pass  # a writer that wrote nothing: no empty file in the video's place
    assert video.read_bytes() == b"an older video" and [p.name for p in tmp_path.iterdir()] == ["v.mp4"]
