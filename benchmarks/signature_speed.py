"""Speed and exactness of ropeplan's h-signature against the authors' package, measured side by side.

    pip install ".[test,bench]"        # the peer, h-signature 0.0.5, is only needed here
    python benchmarks/signature_speed.py [--quick] [--json benchmarks/results/signature_speed.json]

What it measures, on the Untangle example states (8 rack obstacle loops of 4 segments each):

1. one h-signature of a realistic grasp loop (13 arm points, 25 rope points, the fixed path back to the base):
   the peer ``h_signature.h_signature_np.get_h_signature`` against ``ropeplan.topology.h_signature`` with each
   linking kernel (numpy always; numba with the ``fast`` extra), the skeleton given as a prebuilt ``Skeleton`` and
   as a plain dict of arrays (validated once per distinct content, then cached);
2. a case where the peer rounds wrongly: a loop through a frame twice, 0.2 mm under its edge;
3. the batched form, ``h_signatures`` of 1,000 loops at once (signatures per second);
4. the full ``grasp_loop_signature`` per state (graph, cycles, loops, signatures).

Times are medians over repeated runs (``timeit``), on whatever machine runs this;
docs/performance.md lists the last figures.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import timeit
from pathlib import Path

import numpy as np

from ropeplan import __version__
from ropeplan.topology import h_signature, h_signatures, linking_number
from ropeplan.topology.examples import example_states
from ropeplan.topology.linking import KERNELS, _numba_kernel, use_kernel


def median_time(fn, *, number: int, repeat: int) -> float:
    """Median seconds per call of ``fn`` over ``repeat`` runs of ``number`` calls."""
    fn()  # warm up (and compile, for numba)
    runs = timeit.repeat(fn, number=number, repeat=repeat)
    return statistics.median(runs) / number


def peer():
    try:
        from h_signature.h_signature_np import get_h_signature
    except ImportError:
        sys.exit("the peer is missing: pip install 'ropeplan[bench]' (h-signature==0.0.5)")
    return get_h_signature


def closed(loop: np.ndarray) -> np.ndarray:
    return np.vstack([loop, loop[:1]])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    repeat = 3 if args.quick else 7
    get_h_signature = peer()
    kernels = [k for k in KERNELS if k != "numba" or _numba_kernel() is not None]

    states = example_states()
    skeleton = states["tangled"].skeletons
    skeleton_closed = {name: closed(loop) for name, loop in skeleton.items()}
    loop = states["tangled"].signature().loops[0]
    results: dict[str, object] = {
        "version": __version__,
        "python": platform.python_version(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cpus",
        "loop_points": len(loop),
        "skeleton_segments": sum(len(v) for v in skeleton.values()),
    }
    print(f"ropeplan {__version__}, Python {platform.python_version()}, {results['machine']}")
    print(f"grasp loop: {len(loop)} points; skeleton: {len(skeleton)} loops, {results['skeleton_segments']} segments\n")

    # 1. one loop, side by side
    peer_value = get_h_signature(closed(loop), skeleton_closed)
    t_peer = median_time(lambda: get_h_signature(closed(loop), skeleton_closed), number=20, repeat=repeat)
    print(f"{'h-signature of one loop':<34}{'time':>12}{'vs peer':>10}   value")
    print(f"{'peer h-signature 0.0.5 (numpy)':<34}{t_peer * 1e6:>10.0f}us{1:>9.0f}x   {peer_value}")
    one = {"peer_us": t_peer * 1e6}
    # the skeleton as a prebuilt Skeleton, and as the plain dict of arrays the peer is called with
    as_dict = {name: np.array(points) for name, points in skeleton.items()}
    for kernel in kernels:
        for form, sk in (("", skeleton), ("dict_", as_dict)):
            with use_kernel(kernel):
                value = h_signature(loop, sk)
                t = median_time(lambda sk=sk: h_signature(loop, sk), number=500, repeat=repeat)
            assert value == peer_value, (value, peer_value)
            one[f"{form}{kernel}_us"] = t * 1e6
            one[f"{form}{kernel}_speedup"] = t_peer / t
            label = f"ropeplan, {kernel} kernel" + (", dict" if form else "")
            print(f"{label:<34}{t * 1e6:>10.1f}us{t_peer / t:>9.0f}x   {value}")
    results["one_loop"] = one

    # 2. exactness where the peer rounds wrongly
    square = np.array([[0, -0.5, -0.5], [0, 0.5, -0.5], [0, 0.5, 0.5], [0, -0.5, 0.5]], float)
    z = 0.5 - 2e-4
    twice = np.array(
        [[-1, 0, z], [1, 0, z], [1, 0, 3], [-1, 0.02, 3], [-1, 0.02, z], [1, 0.02, z], [1, 0.02, 3.2], [-1, 0, 3.2]]
    )
    lk = linking_number(twice, square)
    peer_twice = get_h_signature(closed(twice), {"frame": closed(square)})
    ours_twice = h_signature(twice, {"frame": square})
    print("\nloop through a frame twice, 0.2 mm under its edge (true linking number 2):")
    print(f"  peer {peer_twice}, ropeplan {ours_twice} (raw linking number {lk:.12f})")
    results["near_miss"] = {"peer": list(peer_twice), "ropeplan": list(ours_twice), "linking_number": lk}

    # 3. batched: 1,000 jittered copies of realistic loops (some linked, some not)
    rng = np.random.default_rng(0)
    bases = [s.signature().loops for s in states.values()]
    pool = [lp for loops in bases for lp in loops]
    batch = [pool[i % len(pool)] + rng.normal(scale=0.02, size=pool[i % len(pool)].shape) for i in range(1000)]
    t_peer_one = median_time(
        lambda: [get_h_signature(closed(lp), skeleton_closed) for lp in batch[:10]], number=1, repeat=repeat
    )
    peer_rate = 10 / t_peer_one
    print(f"\nbatched, {len(batch)} loops:")
    print(f"  peer (one call per loop)      {peer_rate:>10,.0f} signatures/s")
    batched = {"peer_per_s": peer_rate}
    reference = None
    for kernel in kernels:
        with use_kernel(kernel):
            values = h_signatures(batch, skeleton)
            t = median_time(lambda: h_signatures(batch, skeleton), number=1, repeat=repeat)
        reference = values if reference is None else reference
        assert np.array_equal(values, reference)
        batched[f"{kernel}_per_s"] = len(batch) / t
        print(f"  ropeplan h_signatures, {kernel:<6} {len(batch) / t:>10,.0f} signatures/s ({t * 1e3:.1f} ms)")
    results["batched_1000"] = batched

    # 4. the full G_L-signature of a state
    print("\ngrasp_loop_signature per state (8 obstacle loops):")
    full = {}
    for name in ("tangled", "two-grippers", "collapse"):
        state = states[name]
        row = {}
        for kernel in kernels:
            with use_kernel(kernel):
                t = median_time(state.signature, number=200, repeat=repeat)
            row[f"{kernel}_us"] = t * 1e6
        full[name] = row
        times = ", ".join(f"{k} {v:.0f} us" for k, v in row.items())
        print(f"  {name:<13} {len(state.grasps)} gripper(s) + 1 attach point: {times}")
    results["grasp_loop_signature"] = full

    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
        print(f"\nwrote {args.json}")


if __name__ == "__main__":
    main()
