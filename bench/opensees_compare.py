#!/usr/bin/env python3
"""Side-by-side comparison of our follicle solver with OpenSees (OpenSeesPy) and a batched NumPy solver.

The model is the Luo et al. (2021) whisker-follicle model of models/luo2021.ron (paper Fig 2B,
Eqs. 1-7): 4 whisker beams W1..W5, 3 stiff follicle-wall beams F1..F4, 6 transverse springs
k1..k6, u(G5) = u(G6) = 0 and the whisker rotation at the entrance theta8 = -10 deg.

Conventions (same in all three solvers):
  * units SI: m, rad, N/m, Pa;
  * x along the whisker from the follicle base (HB, x = 0) towards the entrance; Uy is the
    transverse translation (positive +y), Rz the rotation, counter-clockwise positive, so that
    Rz = dUy/dx (the sign convention of the paper's Eq. 2);
  * DOF order is the paper's Eq. 1: W1 Uy, W1 Rz, ..., W5 Rz, F1 Uy, ..., F4 Rz, G5 Uy, G6 Uy.

Modes:
  --check [--points N]  agreement test (default N = 20): our CLI (`follicle solve --bc elimination
                        --json`) vs OpenSees (and the NumPy solver) on N random parameter sets;
                        exit 1 if any DOF differs by more than 1e-6 relative to the largest |value|
                        of its kind (translations, rotations) at that point.
  --time [--points N]   timing (default N = 1000) of the same N-point sweep in OpenSees, NumPy and
                        ours (`follicle study`, only if the binary has that subcommand).
"""

import argparse
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import json

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODEL_FILE = os.path.join(REPO, "models", "luo2021.ron")
# The release binary where `cargo build --release -p follicle-model` puts it.
DEFAULT_BINARY = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(REPO, "target")), "release", "follicle")

# ---------------------------------------------------------------------------------------------
# Model constants: must match models/luo2021.ron (baseline values; SI units).
# ---------------------------------------------------------------------------------------------
E = 3.5e9                       # Pa, Young's modulus of the whisker
RADIUS = 75e-6                  # m, whisker base radius
I_WHISKER = math.pi * RADIUS**4 / 4.0   # m^4
RIGID_FACTOR = 1e4              # wall EI = RIGID_FACTOR * whisker EI
X_WHISKER = [0.0, 0.2e-3, 0.6e-3, 1.0e-3, 1.5e-3]   # m, W1..W5
X_WALL = [0.0, 0.2e-3, 0.6e-3, 1.0e-3]              # m, F1..F4
THETA8 = -10.0 * math.pi / 180.0                    # rad, prescribed rotation of W4
PENALTY = 1e7 * E               # beta of Eqs. 5-6 (NumPy penalty variant only)

# Varied parameters: (name, low, high), sampled log-uniformly. SI (N/m) except the ratio.
PARAM_RANGES = [
    ("k1", 1e2, 1e7), ("k2", 1e2, 1e7), ("k3", 1e2, 1e7), ("k4", 1e2, 1e7),
    ("k_ext", 1e3, 1e6), ("k6_over_k5", 1.0 / 20.0, 20.0),
]
PARAM_NAMES = [p[0] for p in PARAM_RANGES]
SEED = 20210601                 # fixed, so that every run (and CI) checks the same points

# Eq. 1 DOF order as (node, dof) and the 0-based global index of every nodal DOF.
DOF_ORDER = ([(f"W{i}", d) for i in range(1, 6) for d in ("Uy", "Rz")]
             + [(f"F{i}", d) for i in range(1, 5) for d in ("Uy", "Rz")]
             + [("G5", "Uy"), ("G6", "Uy")])
IDX = {nd: i for i, nd in enumerate(DOF_ORDER)}
TRANSLATIONS = np.array([d == "Uy" for _, d in DOF_ORDER])
ROTATIONS = ~TRANSLATIONS
I_THETA8, I_G5, I_G6 = IDX[("W4", "Rz")], IDX[("G5", "Uy")], IDX[("G6", "Uy")]

# Beams as (node i, node j, x_i, x_j, EI); springs as (node i, node j, parameter name).
BEAMS = ([(f"W{i}", f"W{i+1}", X_WHISKER[i - 1], X_WHISKER[i], E * I_WHISKER) for i in range(1, 5)]
         + [(f"F{i}", f"F{i+1}", X_WALL[i - 1], X_WALL[i], RIGID_FACTOR * E * I_WHISKER)
            for i in range(1, 4)])
SPRINGS = [("W1", "F1", "k1"), ("W2", "F2", "k2"), ("W3", "F3", "k3"), ("W4", "F4", "k4"),
           ("F1", "G5", "k5"), ("F4", "G6", "k6")]


class CompareError(RuntimeError):
    """A failure with a message meant for the user (printed without a traceback)."""


def full_params(p):
    """Adds the derived k5, k6 (N/m) to a dict of the six varied parameters, as the RON file does."""
    q = dict(p)
    q["k5"] = p["k_ext"] / (1.0 + p["k6_over_k5"])
    q["k6"] = p["k_ext"] - q["k5"]
    return q


def random_points(n, seed=SEED):
    """n parameter sets, each log-uniform in its range (fixed seed: reproducible)."""
    rng = np.random.default_rng(seed)
    lo = np.log10([r[1] for r in PARAM_RANGES])
    hi = np.log10([r[2] for r in PARAM_RANGES])
    vals = 10.0 ** rng.uniform(lo, hi, size=(n, len(PARAM_RANGES)))
    return [dict(zip(PARAM_NAMES, row)) for row in vals]


# ---------------------------------------------------------------------------------------------
# OpenSees
# ---------------------------------------------------------------------------------------------
def import_opensees():
    try:
        import openseespy.opensees as ops
    except Exception as e:  # ImportError, or OSError when libblas3/liblapack3 are missing
        raise CompareError(f"cannot import openseespy ({e}); run bench/setup.sh first") from e
    return ops


OPS_NODES = {name: tag for tag, name in enumerate(
    ["W1", "W2", "W3", "W4", "W5", "F1", "F2", "F3", "F4", "G5", "G6"], start=1)}
OPS_X = dict(zip(["W1", "W2", "W3", "W4", "W5"], X_WHISKER))
OPS_X.update(zip(["F1", "F2", "F3", "F4"], X_WALL))
OPS_X.update({"G5": X_WALL[0], "G6": X_WALL[3]})


# Linear solver. BandGeneral (LAPACK banded LU, partial pivoting) is the brief's choice; at extreme
# parameter corners K is ill-conditioned (cond ~ 5e13: m and rad mixed, wall 1e4 x stiffer than the
# whisker, springs from 1e2 to 1e7 N/m) and its round-off reaches ~1e-7 relative, see bench/README.md.
# --ops-system UmfPack (or BandSPD) is ~1e-10 from the exact solution.
OPS_SYSTEM = "BandGeneral"


def opensees_solve(ops, p):
    """Builds and solves the model in OpenSees for one parameter set; returns the 20 DOFs (Eq. 1)."""
    q = full_params(p)
    ops.wipe()
    # 2D frame model: DOFs per node Ux, Uy, Rz. Our model has no axial DOF, so Ux is fixed everywhere.
    ops.model("basic", "-ndm", 2, "-ndf", 3)
    for name, tag in OPS_NODES.items():
        ops.node(tag, OPS_X[name], 0.0)
        if name.startswith("G"):
            ops.fix(tag, 1, 1, 1)          # ground: u(G5) = u(G6) = 0 (its rotation does not exist)
        else:
            ops.fix(tag, 1, 0, 0)          # no axial DOF in our model
    ops.geomTransf("Linear", 1)
    # Beams (Eq. 2): the axial area is irrelevant since Ux is fixed; any positive A will do.
    area = 1.0
    for tag, (ni, nj, _xi, _xj, ei) in enumerate(BEAMS, start=1):
        ops.element("elasticBeamColumn", tag, OPS_NODES[ni], OPS_NODES[nj], area, E, ei / E, 1)
    # Springs (Eq. 3): zeroLength between coincident nodes, Elastic material in direction 2 (Uy).
    for k, (ni, nj, name) in enumerate(SPRINGS, start=1):
        ops.uniaxialMaterial("Elastic", k, q[name])
        ops.element("zeroLength", 100 + k, OPS_NODES[ni], OPS_NODES[nj], "-mat", k, "-dir", 2)
    # Prescribed rotation theta8 of W4 as a single-point constraint in a plain pattern.
    ops.timeSeries("Constant", 1)
    ops.pattern("Plain", 1, 1)
    ops.sp(OPS_NODES["W4"], 3, THETA8)
    ops.constraints("Transformation")
    ops.numberer("Plain")
    ops.system(OPS_SYSTEM)
    ops.algorithm("Linear")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    if ops.analyze(1) != 0:
        raise CompareError(f"OpenSees analyze failed for parameters {p}")
    ops_dof = {"Uy": 2, "Rz": 3}
    return np.array([ops.nodeDisp(OPS_NODES[n], ops_dof[d]) for n, d in DOF_ORDER])


def opensees_sweep_update(ops, points):
    """Solves many parameter sets on ONE OpenSees model: the spring stiffnesses are OpenSees
    parameters (`parameter ... element <tag> E` reaches the Elastic material of each zeroLength),
    changed with `updateParameter`; `reset()` returns the domain to its initial (zero) state so
    every point is a fresh linear solve rather than an increment from the previous one.
    Returns (N, 20) DOFs in Eq. 1 order."""
    opensees_solve(ops, points[0])                      # builds the model (and solves point 0)
    for k in range(1, len(SPRINGS) + 1):
        ops.parameter(k, "element", 100 + k, "E")
    ops_dof = {"Uy": 2, "Rz": 3}
    out = np.empty((len(points), 20))
    for i, p in enumerate(points):
        q = full_params(p)
        for k, (_, _, name) in enumerate(SPRINGS, start=1):
            ops.updateParameter(k, q[name])
        ops.reset()
        if ops.analyze(1) != 0:
            raise CompareError(f"OpenSees analyze failed for parameters {p}")
        out[i] = [ops.nodeDisp(OPS_NODES[n], ops_dof[d]) for n, d in DOF_ORDER]
    return out


# ---------------------------------------------------------------------------------------------
# Batched NumPy solver (Eqs. 2-6)
# ---------------------------------------------------------------------------------------------
def beam_matrix(ei, length):
    """Eq. 2: Euler-Bernoulli beam stiffness in (u_i, theta_i, u_j, theta_j)."""
    L = length
    return ei / L**3 * np.array([[12, 6 * L, -12, 6 * L],
                                 [6 * L, 4 * L**2, -6 * L, 2 * L**2],
                                 [-12, -6 * L, 12, -6 * L],
                                 [6 * L, 2 * L**2, -6 * L, 4 * L**2]])


# The beams do not depend on the varied parameters: assemble their part of K once (Eq. 4).
K_BEAMS = np.zeros((20, 20))
for _ni, _nj, _xi, _xj, _ei in BEAMS:
    _dofs = [IDX[(_ni, "Uy")], IDX[(_ni, "Rz")], IDX[(_nj, "Uy")], IDX[(_nj, "Rz")]]
    K_BEAMS[np.ix_(_dofs, _dofs)] += beam_matrix(_ei, _xj - _xi)
FREE = np.array([i for i in range(20) if i not in (I_THETA8, I_G5, I_G6)])   # unconstrained DOFs
SPRING_DOFS = [(IDX[(ni, "Uy")], IDX[(nj, "Uy")]) for ni, nj, _ in SPRINGS]


def numpy_assemble(params):
    """K for all points as an (N, 20, 20) array (Eqs. 2-4). params: (N, 6) in PARAM_NAMES order."""
    k = {name: params[:, j] for j, name in enumerate(PARAM_NAMES)}
    k["k5"] = k["k_ext"] / (1.0 + k["k6_over_k5"])
    k["k6"] = k["k_ext"] - k["k5"]
    K = np.broadcast_to(K_BEAMS, (params.shape[0], 20, 20)).copy()
    for (a, b), (_, _, name) in zip(SPRING_DOFS, SPRINGS):   # Eq. 3, scattered at [a, b]
        K[:, a, a] += k[name]
        K[:, b, b] += k[name]
        K[:, a, b] -= k[name]
        K[:, b, a] -= k[name]
    return K


def numpy_solve(params, method="elimination"):
    """Solves all points at once; returns (N, 20) DOFs in Eq. 1 order.

    elimination: drop the constrained DOFs (theta8, u19, u20) and solve K_ff d_f = -K_fc d_c exactly;
    penalty:     the paper's Eqs. 5-6 with beta = 1e7 E, as written (no scaling).
    """
    K = numpy_assemble(params)
    n = params.shape[0]
    if method == "penalty":
        f = np.zeros((n, 20))
        for i in (I_THETA8, I_G5, I_G6):
            K[:, i, i] += PENALTY
        f[:, I_THETA8] = PENALTY * THETA8      # u19 = u20 = 0 add nothing to f
        return np.linalg.solve(K, f[:, :, None])[:, :, 0]
    free = FREE
    d = np.zeros((n, 20))
    d[:, I_THETA8] = THETA8
    K_ff = K[:, free[:, None], free[None, :]]
    rhs = -K[:, free, I_THETA8] * THETA8          # u19 = u20 = 0 contribute nothing
    # Symmetric diagonal (Jacobi) scaling s K_ff s before the LU: K mixes m and rad and spans
    # ~14 orders of magnitude at the parameter corners (cond ~ 5e13); unscaled LU loses up to
    # ~7e-7 relative there, scaled LU stays ~1e-9 from the exact (rational) solution.
    s = 1.0 / np.sqrt(np.einsum("nii->ni", K_ff))
    K_ff *= s[:, :, None]
    K_ff *= s[:, None, :]
    y = np.linalg.solve(K_ff, (s * rhs)[:, :, None])
    d[:, free] = s * y[:, :, 0]
    return d


# ---------------------------------------------------------------------------------------------
# Ours (the follicle CLI)
# ---------------------------------------------------------------------------------------------
def check_binary(binary):
    if not (os.path.isfile(binary) and os.access(binary, os.X_OK)):
        raise CompareError(f"our binary {binary} is missing or not executable; build it with "
                           "`cargo build --release -p follicle-model` or pass --binary")


def fmt(v):
    return repr(float(v))    # full precision, so ours gets exactly the same parameters


def ours_solve(binary, p):
    """Runs `follicle solve --bc elimination --json --set ...` once; returns the 20 DOFs (Eq. 1)."""
    cmd = [binary, "solve", MODEL_FILE, "--bc", "elimination", "--json"]
    for name in PARAM_NAMES:
        cmd += ["--set", f"{name}={fmt(p[name])}"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise CompareError(f"our solver failed (exit {r.returncode}): {' '.join(cmd)}\n{r.stderr.strip()}")
    try:
        out = json.loads(r.stdout)
        dofs = np.array(out["dofs"], dtype=float)
        table = out.get("dof_table")
    except (ValueError, KeyError, TypeError) as e:
        raise CompareError(f"cannot read our JSON output ({e}):\n{r.stdout[:500]}") from e
    if dofs.shape != (20,):
        raise CompareError(f"our solver returned {dofs.shape} DOFs, expected 20")
    if table is not None:
        check_dof_table(table)
    return dofs


def check_dof_table(table):
    """Checks that our DOF labels are in Eq. 1 order (the comparison is index by index).
    Our JSON labels each row as {"label": "u1", "dof": "W1 Uy", ...}."""
    for i, ((node, dof), row) in enumerate(zip(DOF_ORDER, table)):
        label = row.get("dof") if isinstance(row, dict) else row
        if label != f"{node} {dof}":
            raise CompareError(f"our DOF {i + 1} is labelled {label!r}, expected '{node} {dof}'; "
                               "the DOF order differs from Eq. 1")


def has_study(binary):
    r = subprocess.run([binary, "--help"], capture_output=True, text=True)
    return r.returncode == 0 and any(line.split()[:1] == ["study"] for line in r.stdout.splitlines())


# ---------------------------------------------------------------------------------------------
# Agreement test
# ---------------------------------------------------------------------------------------------
TOLERANCE = 1e-6


def rel_diff(a, ref):
    """Worst |a - ref| per kind, relative to the largest |ref| of that kind: (translations, rotations)."""
    out = []
    for mask in (TRANSLATIONS, ROTATIONS):
        scale = np.max(np.abs(ref[mask]))
        if not scale > 0:
            raise CompareError("reference solution is zero for a whole DOF kind; cannot compare")
        out.append(np.max(np.abs(a[mask] - ref[mask])) / scale)
    return out


def run_check(binary, n):
    check_binary(binary)
    ops = import_opensees()
    points = random_points(n)
    npy = numpy_solve(np.array([[p[k] for k in PARAM_NAMES] for p in points]))
    worst = {"ours": [0.0, 0.0, None], "numpy": [0.0, 0.0, None]}
    failures = []
    for i, p in enumerate(points):
        ref = opensees_solve(ops, p)
        for tool, sol in (("ours", ours_solve(binary, p)), ("numpy", npy[i])):
            t, r = rel_diff(sol, ref)
            if max(t, r) > max(worst[tool][:2]):
                worst[tool][2] = i
            worst[tool][0] = max(worst[tool][0], t)
            worst[tool][1] = max(worst[tool][1], r)
            if max(t, r) > TOLERANCE:
                j = int(np.argmax(np.abs(sol - ref)))
                failures.append(f"point {i} ({', '.join(f'{k}={p[k]:.4g}' for k in PARAM_NAMES)}): "
                                f"{tool} vs OpenSees relative difference translations {t:.3e}, "
                                f"rotations {r:.3e}; largest at DOF {j + 1} {' '.join(DOF_ORDER[j])}: "
                                f"{tool} {sol[j]:.9e}, OpenSees {ref[j]:.9e}")
    ops.wipe()
    print(f"agreement check: {n} random points (seed {SEED}), tolerance {TOLERANCE:g} relative to the "
          "largest |value| of each kind")
    for tool in ("ours", "numpy"):
        t, r, i = worst[tool]
        print(f"  {tool:6s} vs OpenSees: worst relative difference translations {t:.3e}, "
              f"rotations {r:.3e} (point {i})")
    if failures:
        print(f"FAIL: {len(failures)} comparison(s) exceed {TOLERANCE:g}:", file=sys.stderr)
        for f in failures:
            print("  " + f, file=sys.stderr)
        return 1
    print("OK: all DOFs agree")
    return 0


# ---------------------------------------------------------------------------------------------
# Timing
# ---------------------------------------------------------------------------------------------
def grid_axes(n):
    """Splits n into up to 6 axis sizes (product = n), so the sweep can be written as a study grid."""
    sizes = [1] * len(PARAM_RANGES)
    m, f, primes = n, 2, []
    while f * f <= m:
        while m % f == 0:
            primes.append(f)
            m //= f
        f += 1
    if m > 1:
        primes.append(m)
    for q in sorted(primes, reverse=True):      # largest factor to the currently smallest axis
        j = int(np.argmin(sizes))
        sizes[j] *= q
    return sizes


def grid_values(lo, hi, k):
    """Log-spaced values like the study's Log(from, to, points); one point gives the geometric mean."""
    if k == 1:
        return np.array([math.sqrt(lo * hi)])
    return 10.0 ** np.linspace(math.log10(lo), math.log10(hi), k)


def grid_points(n):
    """The timing sweep: a log-spaced Cartesian grid of n points (first axis slowest), as an (n, 6) array."""
    sizes = grid_axes(n)
    axes = [grid_values(lo, hi, k) for (_, lo, hi), k in zip(PARAM_RANGES, sizes)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return sizes, axes, np.stack([m.ravel() for m in mesh], axis=1)


def write_study(path, axes):
    """Writes the grid as a RON study file (format of models/studies/*.ron), with one output."""
    lines = ["Study(", "    schema_version: 1,", '    name: "bench_sweep",',
             '    description: "bench/opensees_compare.py timing sweep",',
             f"    model: {json.dumps(MODEL_FILE)},", "    vary: ["]
    for (name, _, _), vals in zip(PARAM_RANGES, axes):
        lines.append(f'        Param(name: "{name}", values: List([{", ".join(fmt(v) for v in vals)}])),')
    lines += ["    ],", "    outputs: [", '        R(name: "r_rs", at: Param("x_rs")),', "    ],", ")", ""]
    with open(path, "w") as fh:
        fh.write("\n".join(lines))


def best_of(repeat, fn):
    """Runs fn() `repeat` times; returns (smallest wall time in s, result of the last run).
    The minimum is the least disturbed by other load on the machine."""
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def run_time(binary, n, threads, repeat):
    ops = import_opensees()
    sizes, axes, params = grid_points(n)
    points = [dict(zip(PARAM_NAMES, row)) for row in params]
    print(f"timing sweep: {n} points, log-spaced grid {' x '.join(map(str, sizes))} over "
          f"{', '.join(PARAM_NAMES)} (same points for every tool)")
    rows = []

    # OpenSees: full rebuild per point (wipe, model, analyze), the documented way to change a model.
    sec, ops_sol = best_of(repeat, lambda: np.array([opensees_solve(ops, p) for p in points]))
    rows.append(("OpenSees (rebuild per point)", sec))

    # OpenSees: one model, spring stiffnesses changed through updateParameter (see the function);
    # accepted only if it reproduces the rebuilt results.
    sec, upd_sol = best_of(repeat, lambda: opensees_sweep_update(ops, points))
    rows.append(("OpenSees (updateParameter)", sec))
    ops.wipe()
    worst = max(max(rel_diff(upd_sol[i], ops_sol[i])) for i in range(n))
    print(f"  OpenSees updateParameter vs rebuild: worst relative difference {worst:.3e}")
    if worst > 1e-12:
        raise CompareError(f"OpenSees updateParameter path differs from the rebuild ({worst:.3e})")

    # NumPy, batched: assemble (N, 20, 20), then one batched np.linalg.solve.
    for method in ("elimination", "penalty"):
        sec, sol = best_of(repeat, lambda: numpy_solve(params, method))
        rows.append((f"NumPy batched ({method})", sec))
        worst = max(max(rel_diff(sol[i], ops_sol[i])) for i in range(n))
        print(f"  NumPy {method} vs OpenSees: worst relative difference {worst:.3e} "
              "(mostly OpenSees BandGeneral round-off at the grid corners, see README)")

    # Ours: only through `follicle study` (one process for the whole sweep).
    ours, why = None, "follicle study not available"
    if not (os.path.isfile(binary) and os.access(binary, os.X_OK)):
        why = f"binary {binary} not found"
    elif has_study(binary):
        tmp = tempfile.mkdtemp(prefix="bench_sweep_")
        try:
            study = os.path.join(tmp, "sweep.ron")
            write_study(study, axes)
            cmd = [binary, "study", study, "--out", os.path.join(tmp, "out")]
            if threads:
                cmd += ["--threads", str(threads)]
            # Whole process: start-up, parse, solve, write results.csv (what a user waits for).
            ours, r = best_of(repeat, lambda: subprocess.run(cmd, capture_output=True, text=True))
            if r.returncode != 0:
                raise CompareError(f"`{' '.join(cmd)}` failed (exit {r.returncode}):\n{r.stderr.strip()}")
            check_study_results(os.path.join(tmp, "out", "results.csv"), ops_sol)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        label = "ours (follicle study, one process" + (f", {threads} thread(s))" if threads else ", all cores)")
        rows.append((label, ours))

    print()
    print(f"best of {repeat} run(s); ratio to ours = seconds / ours' seconds (> 1: slower than ours)")
    print(f"{'tool':48s} {'points':>8s} {'seconds':>10s} {'points/s':>12s} {'ratio to ours':>14s}")
    for tool, sec in rows:
        ratio = f"{sec / ours:.2f}" if ours else "n/a"
        print(f"{tool:48s} {n:8d} {sec:10.4f} {n / sec:12.1f} {ratio:>14s}")
    if ours is None:
        print(f"ours: n/a ({why})")
    return 0


def check_study_results(path, ops_sol):
    """Sanity check that the study solved the same points: its r_rs must match OpenSees'
    r(RS) = u(W3) - u(F3) (m), point by point, in grid order."""
    import csv
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    if len(rows) != len(ops_sol):
        raise CompareError(f"follicle study wrote {len(rows)} points, expected {len(ops_sol)}")
    col = next((c for c in rows[0] if c.startswith("r_rs")), None)
    if col is None:
        raise CompareError(f"no r_rs column in {path}: {list(rows[0])}")
    ours = np.array([float(r[col]) for r in rows])
    ref = ops_sol[:, IDX[("W3", "Uy")]] - ops_sol[:, IDX[("F3", "Uy")]]
    scale = np.max(np.abs(ops_sol[:, TRANSLATIONS]), axis=1)
    # (follicle study solves with the penalty method, beta = 1e7 E, not elimination.)
    worst = np.max(np.abs(ours - ref) / scale)
    print(f"  ours (study) r_rs vs OpenSees: worst relative difference {worst:.3e}")
    if worst > TOLERANCE:
        raise CompareError(f"follicle study r_rs disagrees with OpenSees ({worst:.3e} > {TOLERANCE:g})")


def main():
    global OPS_SYSTEM
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="agreement test (ours vs OpenSees)")
    mode.add_argument("--time", action="store_true", help="timing comparison")
    ap.add_argument("--points", type=int, help="number of parameter sets (default 20 for --check, 1000 for --time)")
    ap.add_argument("--binary", default=os.environ.get("FOLLICLE_BIN", DEFAULT_BINARY),
                    help=f"our CLI (default $FOLLICLE_BIN or {DEFAULT_BINARY})")
    ap.add_argument("--threads", type=int, help="--threads for `follicle study` (default: all cores)")
    ap.add_argument("--repeat", type=int, default=3, help="--time: runs per tool, the fastest is reported (default 3)")
    ap.add_argument("--ops-system", default=OPS_SYSTEM,
                    choices=["BandGeneral", "FullGeneral", "UmfPack", "BandSPD", "ProfileSPD"],
                    help=f"OpenSees linear system (default {OPS_SYSTEM})")
    args = ap.parse_args()
    OPS_SYSTEM = args.ops_system
    n = args.points if args.points is not None else (20 if args.check else 1000)
    if n < 1:
        ap.error("--points must be at least 1")
    try:
        return run_check(args.binary, n) if args.check else run_time(args.binary, n, args.threads, max(1, args.repeat))
    except CompareError as e:
        print(f"FAIL: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
