"""Memory of the pure-numpy linking kernel on long loops, and its answer against the numba kernel.

    pip install ".[fast]"
    python benchmarks/kernel_memory.py [--points 100000]

Two linked circles of ``--points`` points each (10^10 segment pairs at the default): the numpy kernel runs in a
child process with ``ROPEPLAN_KERNEL=numpy``, which reports its traced peak (tracemalloc) and its maximum resident
memory (``getrusage``); then the numba kernel computes the same linking number here. Before 2026-12-16 the numpy
kernel allocated all pairs at once (a 74 GiB request at 100,000 points); it now works in blocks of 32,768 pairs.
At 100,000 points the numpy run takes about 15 minutes on one core of this project's VM.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np

from ropeplan.topology.linking import linking_number, use_kernel

_CHILD = """
import resource, sys, tracemalloc
import numpy as np
from ropeplan.topology.linking import current_kernel, linking_number
n = int(sys.argv[1])
assert current_kernel() == "numpy"
t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
a = np.stack([np.cos(t), np.sin(t), np.zeros(n)], axis=1)
b = np.stack([1 + np.cos(t), np.zeros(n), np.sin(t)], axis=1)
tracemalloc.start()
lk = linking_number(a, b)
print(lk, tracemalloc.get_traced_memory()[1], resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=100_000)
    args = parser.parse_args()
    t0 = time.perf_counter()
    env = {**os.environ, "ROPEPLAN_KERNEL": "numpy", "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(args.points)], capture_output=True, text=True, check=True, env=env
    ).stdout.split()
    lk, traced, rss = float(out[0]), float(out[1]), float(out[2])
    elapsed = time.perf_counter() - t0
    n = args.points
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    a = np.stack([np.cos(t), np.sin(t), np.zeros(n)], axis=1)
    b = np.stack([1 + np.cos(t), np.zeros(n), np.sin(t)], axis=1)
    with use_kernel("numba"):
        reference = linking_number(a, b)
    print(f"two {n:,}-point loops, numpy kernel: linking number {lk:.9f} in {elapsed:.0f} s")
    print(f"  traced peak {traced / 2**20:.1f} MiB, maximum resident {rss / 2**20:.1f} MiB (the whole child process)")
    print(f"  numba kernel: {reference:.9f} (difference {abs(lk - reference):.1e})")


if __name__ == "__main__":
    main()
