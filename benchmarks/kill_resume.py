"""Kill a benchmark at random moments and resume it, again and again: nothing may be lost or left behind.

Runs ``ropeplan bench pulling --seeds 0-N --iterations K`` (Pulling plans a grasp at iteration 0, so every trial
starts its candidate-simulation workers at once), kills it ``--kills`` times at a moment drawn uniformly from
``--window`` seconds after each start (SIGKILL, SIGTERM and SIGINT in turn), resumes it each time with the same
command, and lets the last run finish. Then it checks and prints:

- every seed has exactly one record, valid, and no other file is in the result directory (no ``.tmp``, no
  ``.corrupt``);
- no process of any of the runs is left (a process whose environment names one of the runs' pids as its
  benchmark, ``ROPEPLAN_PARENT_PID``, or whose command line names the result directory);
- no temporary directory of any run is left (``ropeplan-trial-<pid>-*``).

    python benchmarks/kill_resume.py --kills 10 --seeds 0-19

Exit status 0 when all three hold and every kill landed (a run that finishes before its kill ends the test early:
give more seeds). The draw of the kill moments comes from ``--seed``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ropeplan.bench.store import TRIAL_DIR_PREFIX, read_record
from ropeplan.process import PARENT_ENV

SIGNALS = (signal.SIGKILL, signal.SIGTERM, signal.SIGINT)


def processes_of(pids: set[int], out: Path) -> list[int]:
    """Live (non-zombie) processes started by the runs ``pids`` or naming ``out`` on their command line."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            if "\nState:\tZ" in (proc / "status").read_text():
                continue
            env = (proc / "environ").read_bytes().split(b"\0")
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue
        parents = {int(e.split(b"=", 1)[1]) for e in env if e.startswith(PARENT_ENV.encode() + b"=")}
        if parents & pids or str(out) in cmdline:
            found.append(int(proc.name))
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=10)
    parser.add_argument("--seeds", default="0-19")
    parser.add_argument("--iterations", type=int, default=2)
    parser.add_argument("--window", type=float, nargs=2, default=(3.0, 25.0), metavar=("FROM", "TO"))
    parser.add_argument("--seed", type=int, default=0, help="seed of the kill moments")
    parser.add_argument("--out", default=None, help="result directory (default: a new temporary one)")
    args = parser.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="ropeplan-kill-resume-"))
    lo, _, hi = args.seeds.partition("-")
    seeds = list(range(int(lo), int(hi or lo) + 1))
    cmd = [sys.executable, "-m", "ropeplan", "bench", "pulling", "--seeds", args.seeds]
    cmd += ["--iterations", str(args.iterations), "--out", str(out)]
    rng = random.Random(args.seed)
    runs: set[int] = set()
    t0 = time.perf_counter()
    codes = []
    landed = 0
    while True:
        bench = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        runs.add(bench.pid)
        if landed == args.kills:
            _, err = bench.communicate()
            codes.append(bench.returncode)
            print(f"run {len(runs)}: to the end, exit {bench.returncode}", flush=True)
            break
        wait = rng.uniform(*args.window)
        sig = SIGNALS[landed % len(SIGNALS)]
        try:
            bench.wait(timeout=wait)
            codes.append(bench.returncode)
            print(f"run {len(runs)}: every trial finished before the kill at {wait:.1f} s (use more seeds)", flush=True)
            break
        except subprocess.TimeoutExpired:
            bench.send_signal(sig)
            _, err = bench.communicate()
            landed += 1
            tail = err.strip().splitlines()[-1:] if err else []
            print(f"run {len(runs)}: {sig.name} after {wait:.1f} s -> exit {bench.returncode} {tail}", flush=True)
        codes.append(bench.returncode)
        done = len(list((out / "pulling" / "signature").glob("seed_*.json")))
        print(f"    records so far: {done}/{len(seeds)}", flush=True)
    elapsed = time.perf_counter() - t0
    time.sleep(1.0)  # processes killed by their parent's death are reaped by now

    method_dir = out / "pulling" / "signature"
    files = sorted(p.name for p in method_dir.iterdir()) if method_dir.is_dir() else []
    expected = sorted(f"seed_{s}.json" for s in seeds)
    records = [read_record(method_dir / name) for name in files if name in expected]
    others = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and p.name not in expected)
    stray = processes_of(runs, out)
    temp = sorted(str(d) for pid in runs for d in Path(tempfile.gettempdir()).glob(f"{TRIAL_DIR_PREFIX}{pid}-*"))
    ok = files == expected and len(records) == len(seeds) and not others and not stray and not temp
    ok = ok and landed == args.kills
    summary = {
        "kills": landed,
        "seeds": len(seeds),
        "records": len(records),
        "successes": sum(r["success"] for r in records),
        "other_files": others,
        "stray_processes": stray,
        "temporary_directories": temp,
        "exit_codes": codes,
        "wall_time_s": round(elapsed, 1),
        "out": str(out),
        "ok": ok,
    }
    print(json.dumps(summary, indent=2))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
