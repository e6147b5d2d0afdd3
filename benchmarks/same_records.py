"""Does the code as it stands make the same trials as a result directory's records? (For refactors: every field but
the timings must be equal.)

    python benchmarks/same_records.py docs/results --task untangle --method signature --seeds 3 4 8
    python benchmarks/same_records.py benchmarks/results/same_records --all

``--all`` checks every record under the directory (``<task>/<method>/seed_<N>.json``); ``--keep DIR`` writes the
new records there too (their timings are the speed of the code as it stands). ``--against DIR`` runs nothing: it
compares with the records of the same trials under DIR, made by other code (another revision's benchmark):

    python benchmarks/same_records.py docs/results --against docs/results-ablations/topology --task untangle \
        --method signature --seeds 0 1 2
``benchmarks/results/same_records/`` holds short trials (50 iterations; Pulling ``tamp50`` 3) of every Alg. 1
method on Pulling and Untangle, seeds 0-2, made at commit f4e1c69 (README there), for refactors to be checked
against.

Each seed's trial runs again in a fresh process (``python -m ropeplan.bench.worker``, as a benchmark runs it), with
the scene settings, robot and iteration limit its record was made with, and the new record is compared with the
stored one field by field, leaving out the wall-clock fields (:data:`TIMINGS`). Prints one line per seed and the
fields that differ; exit status 0 when every record is reproduced.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from ropeplan.bench.resume import config_differences
from ropeplan.bench.store import read_record
from ropeplan.tasks.record import TrialEnd

TIMINGS = ("wall_time_s", "cpu_time_s", "planning_times_s", "mpc_times_s", "phase_times_s")
"""The fields that measure the machine, not the trial."""


ADDED = ("trajectory",)
"""Fields a record of the code as it stands may have beyond an older record's: compared only when the old one has
them."""


def _as_old(old: object, new: object) -> object:
    """``new`` cut to what ``old`` holds: the entries of a list of dicts (a grasp change's record) keep only the
    keys of the old entries (newer code records more of each, e.g. every candidate of a PlanGrasp call)."""
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        return [_as_old(a, b) for a, b in zip(old, new, strict=True)]
    if isinstance(old, dict) and isinstance(new, dict):
        return {k: _as_old(old[k], new[k]) if k in old else new[k] for k in new if k in old}
    return new


def _config_differences(a: dict, b: dict) -> list[str]:
    """The config keys (one level into dicts) in which two records differ, the version and provenance left out."""
    out = []
    for k in sorted(set(a) | set(b)):
        if k in ("version", "provenance"):
            continue
        if isinstance(a.get(k), dict) and isinstance(b.get(k), dict):
            out += [f"config.{k}.{name}" for name in config_differences(a[k], b[k])]
        elif a.get(k) != b.get(k):
            out.append(f"config.{k}")
    return out


def differences(old: dict, new: dict) -> list[str]:
    """The top-level fields (and config keys) in which two records differ, timings and provenance (the revision and
    machine that made them) left out, and fields newer code adds (:data:`ADDED`; within a grasp change's record, the
    keys the old one lacks) compared only as far as the old record has them; a record made before the ``end`` field
    existed has the end its reason names (:meth:`ropeplan.tasks.record.TrialEnd.of`)."""
    out = []
    for key in sorted(set(old) | set(new)):
        if key in TIMINGS or (key in ADDED and old.get(key) is None):
            continue
        if key == "regrasps":
            if old.get(key) != _as_old(old.get(key), new.get(key)):
                out.append(key)
            continue
        if key == "config":
            out += _config_differences(old.get("config") or {}, new.get("config") or {})
        elif key == "end":  # a record made before ``end`` existed has the end its reason names
            if TrialEnd.of(old) != TrialEnd.of(new):
                out.append(key)
        elif old.get(key) != new.get(key):
            out.append(key)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results")
    parser.add_argument("--task")
    parser.add_argument("--method")
    parser.add_argument("--seeds", type=int, nargs="+")
    parser.add_argument("--all", action="store_true", help="every record under RESULTS")
    parser.add_argument(
        "--keep", metavar="DIR", help="write the new records to DIR/<task>/<method>/seed_<N>.json (for their timings)"
    )
    parser.add_argument(
        "--against", metavar="DIR", help="compare with DIR/<task>/<method>/seed_<N>.json instead of running the trials"
    )
    args = parser.parse_args()
    root = Path(args.results)
    keep = Path(args.keep) if args.keep else None
    if keep is not None and keep.resolve() == root.resolve():
        parser.error("--keep: must not be the directory of the records compared with")
    if keep is not None and args.against:
        parser.error("--keep: nothing runs with --against")
    if args.against and not Path(args.against).is_dir():
        parser.error(f"--against: no directory {args.against}")
    if keep is not None:
        keep.mkdir(parents=True, exist_ok=True)  # before hours of trials, not after
    if args.all:
        paths = sorted(root.glob("*/*/seed_*.json"), key=lambda p: (p.parts[-3], p.parts[-2], int(p.stem[5:])))
        if not paths:
            parser.error(f"no records <task>/<method>/seed_<N>.json under {root}")
    elif args.task and args.method and args.seeds:
        paths = [root / args.task / args.method / f"seed_{seed}.json" for seed in args.seeds]
    else:
        parser.error("give --task, --method and --seeds, or --all")
    failed = 0
    for path in paths:
        task, method, seed = path.parts[-3], path.parts[-2], int(path.stem[5:])
        old = read_record(path)
        config = old.get("config") or {}
        # schema 2 keeps the loop in the protocol; schema 1 under the algorithm's name
        loop = (
            (config.get("protocol") or {}).get("loop") or config.get("threading") or config.get("point_reaching") or {}
        )
        spec = {
            "task": task,
            "method": method,
            "seed": seed,
            "scene_settings": config.get("scene_settings") or {},
            "iterations": loop.get("max_iterations"),
            "robot": config.get("robot", "val"),
        }
        if args.against:
            other = Path(args.against) / task / method / path.name
            if not other.is_file():
                print(f"{task} {method} seed {seed}: no record in {args.against}", flush=True)
                failed += 1
                continue
            new = read_record(other)
        else:
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(tmp) / "trial.json"
                subprocess.run([sys.executable, "-m", "ropeplan.bench.worker", json.dumps(spec), str(out)], check=True)
                new = json.loads(out.read_text())
        if keep is not None:
            target = keep / task / method / path.name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(json.dumps(new, indent=2))
            print(f"  wall {old['wall_time_s']:.0f} s -> {new['wall_time_s']:.0f} s; new record in {target}")
        diff = differences(old, new)
        failed += bool(diff)
        state = "same" if not diff else f"DIFFERENT in {', '.join(diff)}"
        print(f"{task} {method} seed {seed}: {state} ({old['reason']}, {old['iterations']} iterations)", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
