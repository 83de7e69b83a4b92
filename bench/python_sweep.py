"""Sweep speed from Python against the CLI on the same study (issue #12: at least 80 %).

    python bench/python_sweep.py [--side 1000] [--repeats 3] [--binary target/release/follicle]

The study is the fine Fig 6 map, models/studies/fig6-fine.ron: a (k2, k3) grid of 1000 × 1000
log-spaced points recording r(RS) and the shape. The CLI's time is the wall time of
`follicle study FILE --out DIR` (process start, grid, solves, results.csv); Python's is
`Model.sweep(k2=..., k3=..., grid=True)` returning NumPy arrays, the same points, with the same
threads (all cores). Prints points/s of each and the ratio (best of the repeats).
"""

import argparse
import os
import pathlib
import subprocess
import tempfile
import time

import numpy as np

import follicle_fem as ff

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--side", type=int, default=1000, help="grid points per axis (default 1000: 1e6 points)")
    p.add_argument("--repeats", type=int, default=3)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    p.add_argument("--binary", default=str(target / "release" / "follicle"))
    args = p.parse_args()
    n = args.side
    with tempfile.TemporaryDirectory() as tmp:
        study = pathlib.Path(tmp) / "bench.ron"
        study.write_text(
            f"""Study(schema_version: 1, name: "bench", model: "{ROOT / 'models' / 'luo2021.ron'}",
            vary: [Param(name: "k2", values: Log(from: 1e3, to: 1e6, points: {n})),
                   Param(name: "k3", values: Log(from: 1e4, to: 1e7, points: {n}))],
            outputs: [R(name: "r_rs", at: Param("x_rs")), Shape])"""
        )
        cli_times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            subprocess.run([args.binary, "study", str(study), "--out", str(pathlib.Path(tmp) / "out")], check=True,
                           capture_output=True)
            cli_times.append(time.perf_counter() - t0)
        table = ff.study(study, as_frame=False)
    model = ff.load(ROOT / "models" / "luo2021.ron")
    k2 = np.unique(table["k2_N_per_m"])
    k3 = np.unique(table["k3_N_per_m"])
    py_times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        r = model.sweep(k2=k2, k3=k3, grid=True, as_frame=False)
        py_times.append(time.perf_counter() - t0)
    assert np.array_equal(r["r_rs"], table["r_rs_m"]), "the sweep must equal the CLI's study"
    points = n * n
    cli_rate, py_rate = points / min(cli_times), points / min(py_times)
    print(f"points: {points}, threads: {os.cpu_count()} cores")
    print(f"follicle study : {min(cli_times):.3f} s  {cli_rate:.3e} points/s (best of {args.repeats})")
    print(f"Model.sweep    : {min(py_times):.3f} s  {py_rate:.3e} points/s (best of {args.repeats})")
    print(f"ratio Python / CLI: {py_rate / cli_rate:.2f} (target >= 0.80)")


if __name__ == "__main__":
    main()
