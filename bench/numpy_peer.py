"""One-core batched NumPy solve of the fine Fig 6 grid: the peer of `cargo bench --bench scale`.

The same points as models/studies/fig6-fine.ron, (k2, k3) on an n x n log grid over
[1e3, 1e6]^2 N/m, solved by opensees_compare.py's batched elimination solver (K assembled as an
(N, 20, 20) array, one batched np.linalg.solve), in batches of 1e5 points so that memory stays
at ~0.5 GB. Only the solve: no r(x), no shape class, no rules, no file. BLAS is held to one
thread. Prints one JSON line: {"points": N, "seconds": best wall time, "repeat": R}.

    python3 bench/numpy_peer.py [--side 1000] [--repeat 3]
"""

import argparse
import json
import os
import sys
import time

for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np  # noqa: E402

from opensees_compare import PARAM_NAMES, numpy_solve  # noqa: E402

BATCH = 100_000


def points(side):
    """(side^2, 6) parameters in PARAM_NAMES order, k2 slowest (the study's order)."""
    g = np.logspace(3.0, 6.0, side)
    k2, k3 = np.meshgrid(g, g, indexing="ij")
    base = {"k1": 1e3, "k4": 1e4, "k_ext": 1e4, "k6_over_k5": 1.0}  # the solve cost does not depend on them
    cols = [k2.ravel() if n == "k2" else k3.ravel() if n == "k3" else np.full(side * side, base[n]) for n in PARAM_NAMES]
    return np.column_stack(cols)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side", type=int, default=1000, help="grid side (points = side^2)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    p = points(args.side)
    best = float("inf")
    for _ in range(args.repeat):
        t = time.perf_counter()
        checksum = 0.0
        for s in range(0, len(p), BATCH):
            checksum += float(numpy_solve(p[s:s + BATCH])[:, 4].sum())
        best = min(best, time.perf_counter() - t)
    if not np.isfinite(checksum):
        sys.exit("numpy_peer: non-finite solution")
    print(json.dumps({"points": len(p), "seconds": best, "repeat": args.repeat}))


if __name__ == "__main__":
    main()
