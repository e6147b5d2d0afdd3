"""Clean process lifetimes: a trial's whole process group ends with it, its temporary files go, and SIGINT or SIGTERM
stops a benchmark with what finished recorded and no traceback.

The trials here are stand-ins (a short Python script in place of ``python -m ropeplan run``) that start a worker
process of their own, as a real trial's candidate pool does: what is tested is the runner's handling of processes,
which does not depend on what the trial computes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import pytest

from ropeplan.bench import TrialSpec
from ropeplan.bench import runner as runner_module
from ropeplan.bench.runner import TrialProcesses, run_trial
from ropeplan.bench.store import TRIAL_DIR_PREFIX
from ropeplan.process import PARENT_ENV

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process groups and /proc: Linux")

# argv: out_file, seed, directory for pid files. Seed 0 finishes at once with a record; other seeds start a worker
# (in their process group) and hang, as a trial blocked in planning would.
FAKE_TRIAL = textwrap.dedent(
    """
    import json, os, subprocess, sys, time
    out, seed, pids = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    with open(os.path.join(pids, f"tmpdir_{seed}"), "w") as f:
        f.write(os.environ.get("TMPDIR", ""))
    if seed == 0:
        record = {"task": "untangle", "method": "signature", "seed": 0, "success": True, "iterations": 1,
                  "sim_time_s": 1.0, "wall_time_s": 1.0, "grasps": [], "config": {"scene_settings": {}}}
        with open(out, "w") as f:
            json.dump(record, f)
        sys.exit(0)
    worker = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    with open(os.path.join(pids, f"trial_{seed}"), "w") as f:
        f.write(f"{os.getpid()} {worker.pid}")
    time.sleep(120)
    """
)


def _dead(pid: int) -> bool:
    """Whether ``pid`` is gone (or a zombie: a container's init may not reap re-parented processes)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return True
    return "\nState:\tZ" in status


def _wait_for(condition, timeout: float = 20.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


@pytest.fixture
def fake_trials(monkeypatch, tmp_path):
    pids = tmp_path / "pids"
    pids.mkdir()

    def command(spec, out_file, iterations=None, trajectory=None):
        return [sys.executable, "-c", FAKE_TRIAL, str(out_file), str(spec.seed), str(pids)]

    monkeypatch.setattr(runner_module, "trial_command", command)
    return pids


def _trial_pids(pids: Path, seed: int) -> list[int]:
    return [int(p) for p in (pids / f"trial_{seed}").read_text().split()]


def test_a_time_out_ends_the_trials_whole_process_group_and_its_files(fake_trials):
    record = run_trial(TrialSpec("untangle", "signature", 1), timeout=3.0)
    assert record is not None and record["reason"] == "timed out after 3 s" and record["success"] is False
    trial, worker = _trial_pids(fake_trials, 1)
    assert _wait_for(lambda: _dead(trial) and _dead(worker), 5.0)
    tmpdir = (fake_trials / "tmpdir_1").read_text()
    assert Path(tmpdir).name == "tmp" and Path(tmpdir).parent.name.startswith(f"{TRIAL_DIR_PREFIX}{os.getpid()}-")
    assert not Path(tmpdir).parent.exists()  # the trial's directory, TMPDIR of its workers included, is gone


def test_a_stopped_trial_has_no_record(fake_trials):
    processes = TrialProcesses()
    result: list = []
    import threading

    t = threading.Thread(
        target=lambda: result.append(run_trial(TrialSpec("untangle", "signature", 2), processes=processes))
    )
    t.start()
    assert _wait_for(lambda: (fake_trials / "trial_2").exists())
    processes.stop()
    t.join(10)
    assert result == [None]
    assert all(_wait_for(lambda p=p: _dead(p), 5.0) for p in _trial_pids(fake_trials, 2))
    assert run_trial(TrialSpec("untangle", "signature", 3), processes=processes) is None  # none starts after a stop


def test_a_child_dies_with_its_parent_when_the_parent_is_killed(tmp_path):
    pid_file = tmp_path / "child"
    parent_script = textwrap.dedent(
        f"""
        import os, subprocess, sys, time
        child = subprocess.Popen([sys.executable, "-c",
            "import os, time; from ropeplan.process import die_with_parent; "
            "assert die_with_parent(int(os.environ['{PARENT_ENV}'])); time.sleep(120)"],
            env={{**os.environ, "{PARENT_ENV}": str(os.getpid())}})
        open({str(pid_file)!r}, "w").write(str(child.pid))
        time.sleep(120)
        """
    )
    parent = subprocess.Popen([sys.executable, "-c", parent_script])
    try:
        assert _wait_for(lambda: pid_file.exists() and pid_file.read_text() != "")
        child = int(pid_file.read_text())
        time.sleep(1.0)  # the child has made its request
        assert not _dead(child)
        parent.kill()
        parent.wait()
        assert _wait_for(lambda: _dead(child), 5.0)
    finally:
        parent.kill()


BENCH = textwrap.dedent(
    """
    import sys
    from ropeplan.bench import runner
    from ropeplan.cli import main
    fake, pids = sys.argv[1], sys.argv[2]
    runner.trial_command = lambda spec, out_file, iterations=None, trajectory=None: [
        sys.executable, "-c", fake, str(out_file), str(spec.seed), pids]
    sys.exit(main(["bench", "untangle", "--seeds", "0-2", "--out", sys.argv[3]]))
    """
)


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_benchmark_recording_what_finished(tmp_path, signum, code):
    pytest.importorskip("mujoco")  # the CLI checks the method names against the tasks
    pids = tmp_path / "pids"
    pids.mkdir()
    out = tmp_path / "results"
    bench = subprocess.Popen(
        [sys.executable, "-c", BENCH, FAKE_TRIAL, str(pids), str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert _wait_for(lambda: (pids / "trial_1").exists(), 60.0), bench.communicate(timeout=5)
        bench.send_signal(signum)
        _, stderr = bench.communicate(timeout=20)
    finally:
        bench.kill()
    assert bench.returncode == code, stderr
    assert "Traceback" not in stderr
    assert f"error: stopped by {signal.Signals(signum).name}: 1 trial(s) recorded by this run" in stderr
    method_dir = out / "untangle" / "signature"
    assert sorted(p.name for p in method_dir.iterdir()) == ["seed_0.json"]  # seed 1 was running, seed 2 never ran
    assert json.loads((method_dir / "seed_0.json").read_text())["success"] is True
    assert not (pids / "tmpdir_2").exists()
    assert all(_wait_for(lambda p=p: _dead(p), 5.0) for p in _trial_pids(pids, 1))
    leftovers = list(Path(tempfile.gettempdir()).glob(f"{TRIAL_DIR_PREFIX}{bench.pid}-*"))
    assert leftovers == []


def test_cpu_seconds_count_this_process_and_the_children_it_waited_for():
    """A trial's ``cpu_time_s`` is the difference of :func:`~ropeplan.provenance.cpu_seconds` around it: its own
    CPU time and its candidate workers', once they are closed. A child that spins for 0.3 s of CPU adds at least
    that much (CPU time, so however loaded the machine is)."""
    from ropeplan.provenance import cpu_seconds

    spin = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.3:\n    pass\n"
    before = cpu_seconds()
    subprocess.run([sys.executable, "-c", spin], check=True, timeout=120)
    assert cpu_seconds() - before >= 0.3
