"""Luo et al. (2021) from Python: load the model, sweep k3 with NumPy, reproduce Fig 8B with
matplotlib and animate r(x, t) from a transient run.

    python examples/python/luo2021.py --out out/python-example

Writes fig8b.png (r(RS) and the RS force k3·r(RS) against k3) and r_xt.gif (r(x, t) during the
ramp-and-hold of models/luo2021-dynamic.ron). Runs in CI (python/ci.sh) with MPLBACKEND=Agg.
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")  # files only: no window, also on a machine without a display
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter

import follicle_fem as ff

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/python-example"))
    parser.add_argument("--frames", type=int, default=40, help="frames of the r(x, t) animation")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    # 1. The baseline: one solve, SI units.
    model = ff.load(ROOT / "models" / "luo2021.ron")
    base = model.solve()
    print(f"baseline: r(RS) = {base.r_rs * 1e6:+.3f} µm, shape {base.shape}")

    # 2. Sweep k3 (the RS stiffness, blood pressure) over a decade, as NumPy arrays.
    k3 = np.logspace(5, 6, 41)  # N/m
    r = model.sweep(k3=k3, outputs=["force k3"], as_frame=False)
    r_rs, force = r["r_rs"], r["force k3"]  # m, N (tension positive)
    print(f"k3 {k3[0]:.0e} -> {k3[-1]:.0e} N/m: r(RS) {r_rs[0] * 1e6:.2f} -> {r_rs[-1] * 1e6:.2f} µm "
          f"({100 * r_rs[-1] / r_rs[0]:.2f} %; paper: 2.86 -> 0.32 µm, 11.17 %)")

    # 3. Fig 8B: a stiffer RS lowers r(RS) but raises the force on it.
    fig, ax = plt.subplots(figsize=(6.4, 4.0), layout="constrained")
    ax.semilogx(k3, r_rs * 1e6, color="tab:blue", lw=2)
    ax.set_xlabel("RS stiffness k3 (N/m)")
    ax.set_ylabel("r(RS) (µm)", color="tab:blue")
    twin = ax.twinx()
    twin.semilogx(k3, np.abs(force) * 1e3, color="tab:red", lw=2)
    twin.set_ylabel("|force in k3| = k3·|r(RS)| (mN)", color="tab:red")
    ax.set_title("Fig 8B: RS stiffness (blood pressure)")
    ax.grid(True, which="major", alpha=0.3)
    fig.savefig(args.out / "fig8b.png", dpi=150)
    plt.close(fig)

    # 4. r(x, t) during the ramp-and-hold deflection of the dynamic variant.
    dynamic = ff.load(ROOT / "models" / "luo2021-dynamic.ron")
    run = dynamic.transient(t_end=0.01, dt=5e-5)
    x = run.depths  # m from the follicle base
    rxt = run.r()  # (times, depths), m
    frames = np.linspace(0, len(run.t) - 1, args.frames).astype(int)
    fig, ax = plt.subplots(figsize=(6.4, 4.0), layout="constrained")
    (line,) = ax.plot(x * 1e3, rxt[0] * 1e6, lw=2)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.axvline(run.x_rs * 1e3, color="0.5", ls="--", lw=0.8)
    ax.set_xlim(x[0] * 1e3, x[-1] * 1e3)
    span = np.abs(rxt).max() * 1e6
    ax.set_ylim(-1.1 * span, 1.1 * span)
    ax.set_xlabel("depth from follicle base x (mm)")
    ax.set_ylabel("r(x, t) (µm)")
    title = ax.set_title("")

    def draw(k):
        line.set_ydata(rxt[k] * 1e6)
        title.set_text(f"r(x, t) at t = {run.t[k] * 1e3:.2f} ms")
        return line, title

    FuncAnimation(fig, draw, frames=frames, blit=False).save(args.out / "r_xt.gif", writer=PillowWriter(fps=10))
    plt.close(fig)
    print(f"wrote {args.out / 'fig8b.png'} and {args.out / 'r_xt.gif'}")


if __name__ == "__main__":
    main()
