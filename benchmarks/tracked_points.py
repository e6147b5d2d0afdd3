"""How robust is the G_L-signature to what a rope tracker gives? 1 cm noise and a contiguous 20 % gap, on trial states.

    PYTHONPATH=src python benchmarks/skeleton_validation.py --states-dir benchmarks/results/skeleton_states ...
    PYTHONPATH=src python benchmarks/tracked_points.py benchmarks/results/skeleton_states \
        [--states 1000] [--noise 0.01] [--gap 0.2] [--smoothing 0.0 0.05] [--fill curve chord] [--repeats 10] \
        [--json benchmarks/results/tracked_points.json]

The states are those ``skeleton_validation.py`` stored from trials of Untangle and Threading (the start state, every
state after an MPPI iteration up to the first PlanGrasp call, and the end states of that call's candidates; Pulling
has no skeleton, so every signature there is trivially the same and its states are left out). ``--states`` picks that
many, evenly over the stored ones, in a fixed order.

For each state the rope (its points, evenly spaced in material coordinate) is turned into what a tracker would give:
Gaussian noise of ``--noise`` m on every coordinate, and a contiguous stretch of ``--gap`` of the points, starting at
a random point, marked occluded (NaN). :func:`ropeplan.topology.rope_from_tracked` rebuilds the rope from those
points alone (``--fill curve``: the gap by a cubic along the tangents at its ends, as long as the missing rope, the
rope's length estimated from the visible points; ``--fill chord``: by its chord, as before; with ``--smoothing`` a
Gaussian kernel of that width in loc), and the signature under the scene's hand-made skeleton is compared with the
clean one, grasp loop by grasp loop (a loop of the clean signature agrees when the tracked signature has the same
loop, by its vertices, with the same h-signature). Each condition is drawn ``--repeats`` times (seeds ``--seed``,
``--seed`` + 1, ...) and the agreement is pooled over the draws (the range over draws is printed too). It prints the
agreement rate per fill and smoothing width (and, to tell the two apart, with the noise alone and the gap alone),
overall and by the clean grasp loops' clearance to the skeleton (:func:`ropeplan.topology.clearance`), which is
where it breaks. Two more rows: the first fill with ``known`` points (each grasped loc at its gripper's tool, the
end of its arm path, which the robot knows; the attached loc at its fixture, the attach point of the trial's start
state), and, for the plain curve fill, the flag a caller can raise: a loop is *certain* when
:func:`ropeplan.topology.hidden_clearance` of the occluded stretch (within the grasp loops' locs) is positive.
Seeded: the same states give the same numbers.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ropeplan.topology import (
    GLSignature,
    Skeleton,
    clearance,
    grasp_loop_signature,
    hidden_clearance,
    rope_from_tracked,
    rope_point,
)

BINS = (0.0, 0.01, 0.02, 0.05, np.inf)  # m: clearance bins for "where it breaks"


def load_states(directory: Path) -> list[dict[str, Any]]:
    """The stored states of the Untangle and Threading trials, with their hand-made skeletons."""
    out = []
    for path in sorted(directory.glob("*.npz")):
        if path.name.startswith("pulling"):
            continue
        data = np.load(path)
        skeleton = Skeleton.from_json(str(data["hand_skeleton"]))
        grippers = [str(g) for g in data["grippers"]]
        # the fixtures: the attached locs' points in the trial's start state (they do not move)
        fixtures = {float(a): rope_point(data["rope"][0], float(a)) for a in data["attachments"][0] if np.isfinite(a)}
        for k in range(len(data["kind"])):
            grasps = {g: float(data[f"grasp_{g}"][k]) for g in grippers if np.isfinite(data[f"grasp_{g}"][k])}
            out.append(
                {
                    "trial": path.stem,
                    "kind": int(data["kind"][k]),
                    "fixtures": fixtures,
                    "inputs": {
                        "rope": data["rope"][k],
                        "grasps": grasps,
                        "arm_paths": {g: data[f"arm_{g}"][k] for g in grippers},
                        "base": data["base"][k],
                        "attachments": [a for a in data["attachments"][k] if np.isfinite(a)],
                        "skeletons": skeleton,
                    },
                }
            )
    return out


def tracked(rope: np.ndarray, *, noise: float, gap: float, rng: np.random.Generator) -> np.ndarray:
    """The rope as a tracker would see it: noisy, with a contiguous occluded stretch (rows of NaN)."""
    points = rope + rng.normal(0.0, noise, rope.shape)
    width = round(gap * len(rope))
    if width:
        start = int(rng.integers(0, len(rope) - width + 1))
        points[start : start + width] = np.nan
    return points


def per_loop(clean: GLSignature, other: GLSignature) -> list[bool]:
    """For each grasp loop of ``clean``: does ``other`` have the same loop with the same h-signature?"""
    theirs = dict(zip(other.cycles, other.loop_h, strict=True))
    return [theirs.get(c) == h for c, h in zip(clean.cycles, clean.loop_h, strict=True)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("states_dir", type=Path)
    parser.add_argument("--states", type=int, default=1000)
    parser.add_argument("--noise", type=float, default=0.01, help="m, per coordinate (default 0.01)")
    parser.add_argument("--gap", type=float, default=0.2, help="the occluded fraction of the points (default 0.2)")
    parser.add_argument("--smoothing", type=float, nargs="+", default=[0.0, 0.05])
    parser.add_argument("--fill", nargs="+", choices=["curve", "chord"], default=["curve", "chord"])
    parser.add_argument("--repeats", type=int, default=10, help="draws of the noise and gap per state (default 10)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    states = load_states(args.states_dir)
    if not states:
        print(f"no states in {args.states_dir}", file=sys.stderr)
        return 2
    pick = np.unique(np.linspace(0, len(states) - 1, min(args.states, len(states))).round().astype(int))
    chosen = [states[i] for i in pick]
    trials = sorted({s["trial"] for s in chosen})
    kinds = {name: sum(s["kind"] == k for s in chosen) for k, name in enumerate(("start", "mppi", "candidate"))}
    print(f"{len(chosen)} states from {len(trials)} trials ({kinds}); noise {args.noise} m, gap {args.gap:.0%}")
    clean = [grasp_loop_signature(**s["inputs"]) for s in chosen]
    margins = [clearance(sig.loops, s["inputs"]["skeletons"]) for sig, s in zip(clean, chosen, strict=True)]
    results: dict[str, Any] = {
        "states": len(chosen),
        "trials": trials,
        "kinds": kinds,
        "noise_m": args.noise,
        "gap": args.gap,
        "runs": [],
    }
    fills = list(dict.fromkeys(args.fill))
    conditions = [(args.noise, args.gap, w, f, False) for f in fills for w in args.smoothing]
    conditions += [(args.noise, 0.0, 0.0, fills[0], False), (0.0, args.gap, 0.0, fills[0], False)]
    conditions += [(args.noise, args.gap, 0.0, fills[0], True)]
    for noise, gap, width, fill, use_known in conditions:
        flag = fill == "curve" and gap > 0.0 and width == 0.0 and not use_known
        loops_ok: list[bool] = []
        loop_margin: list[float] = []
        loop_certain: list[bool] = []
        per_seed: list[float] = []
        states_ok = 0
        for seed in range(args.seed, args.seed + args.repeats):
            rng = np.random.default_rng(seed)
            first = len(loops_ok)
            for s, sig, margin in zip(chosen, clean, margins, strict=True):
                inputs = s["inputs"]
                seen = tracked(inputs["rope"], noise=noise, gap=gap, rng=rng)
                known = None
                if use_known:
                    known = {
                        **s["fixtures"],
                        **{loc: inputs["arm_paths"][g][-1] for g, loc in inputs["grasps"].items()},
                    }
                rope = rope_from_tracked(seen, smoothing=width, fill=fill, known=known)
                try:
                    got = grasp_loop_signature(**{**inputs, "rope": rope})
                    ok = per_loop(sig, got)
                    states_ok += got == sig
                except ValueError:  # a tracked loop touching an obstacle loop: no signature, counted as wrong
                    ok = [False] * len(sig)
                loops_ok.extend(ok)
                loop_margin.extend([margin] * len(ok))
                if flag:
                    vertex_locs = [*inputs["grasps"].values(), *inputs["attachments"]]
                    within = (min(vertex_locs), max(vertex_locs)) if vertex_locs else (0.0, 1.0)
                    hidden = hidden_clearance(seen, inputs["skeletons"], within=within)
                    loop_certain.extend([hidden > 0.0] * len(ok))
            per_seed.append(float(np.mean(loops_ok[first:])))
        ok_arr, m_arr = np.array(loops_ok), np.array(loop_margin)
        by_bin = []
        for lo, hi in itertools.pairwise(BINS):
            inside = (m_arr >= lo) & (m_arr < hi)
            by_bin.append(
                {
                    "clearance_m": [lo, None if np.isinf(hi) else hi],
                    "loops": int(inside.sum()),
                    "agree": float(ok_arr[inside].mean()) if inside.any() else None,
                }
            )
        run: dict[str, Any] = {
            "noise_m": noise,
            "gap": gap,
            "smoothing": width,
            "fill": fill,
            "known": "grippers and fixtures" if use_known else None,
            "repeats": args.repeats,
            "loops": len(ok_arr),
            "loop_agreement": float(ok_arr.mean()),
            "loop_agreement_per_seed": per_seed,
            "state_agreement": states_ok / (len(chosen) * args.repeats),
            "by_clearance": by_bin,
        }
        label = f"fill {fill}{' + known' if use_known else ''}, noise {noise * 100:.0f} cm, gap {gap:.0%}"
        label += f", smoothing {width:.3f}"
        print(
            f"{label}: {ok_arr.mean():.2%} of {len(ok_arr)} grasp loops agree ({len(chosen)} states x {args.repeats} "
            f"draws; per draw {min(per_seed):.2%} to {max(per_seed):.2%})"
        )
        for b in by_bin:
            hi = "inf" if b["clearance_m"][1] is None else f"{b['clearance_m'][1] * 100:.0f} cm"
            rate = "-" if b["agree"] is None else f"{b['agree']:.2%}"
            print(f"  clearance {b['clearance_m'][0] * 100:.0f} cm to {hi}: {b['loops']:5d} loops, {rate} agree")
        if flag:
            certain = np.array(loop_certain)
            run["certain"] = {
                "loops": int(certain.sum()),
                "agree": float(ok_arr[certain].mean()) if certain.any() else None,
                "uncertain_loops": int((~certain).sum()),
                "uncertain_agree": float(ok_arr[~certain].mean()) if (~certain).any() else None,
            }
            c = run["certain"]
            print(
                f"  flagged certain (hidden_clearance > 0): {c['loops']} loops, "
                f"{'-' if c['agree'] is None else format(c['agree'], '.2%')} agree; uncertain: {c['uncertain_loops']} "
                f"loops, {'-' if c['uncertain_agree'] is None else format(c['uncertain_agree'], '.2%')} agree"
            )
        results["runs"].append(run)
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
