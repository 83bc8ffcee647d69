"""Work against precision per scene: each method's Pareto front, the plain DOP853 path, and where ``auto`` lands.

    python -m benchmarks.pareto [--out docs] [--t-end 50] [--cases paper,paper-100,paper-fe,paper-planar,mt-truss,...]
    python -m benchmarks.work_precision --scenes [...]           (the same)

Per case: a reference (DOP853 at tol 1e-13, eliminated formulation, projected; the flexible cart's in its mean
axes, inertial, :func:`tricontact.sim.scenes.methods.general_formulation`), then DOP853 over a
tolerance sweep (the general path), ``trig6``, ``trig4`` and ``trig`` over a step sweep (the steps clear of
the numerical resonances, h Omega_max < 0.9 pi, and dividing the 0.1 s output step; compiled kernel, loaded
before the first timed run), and
``auto`` at the accuracy targets 1e-6 and 1e-9 m.  Error: the largest deviation of X, Y, Z and w_mid
from the reference, m; cost: CPU seconds of the run (process time, output channels included).  The
chart has one panel per case: each method's Pareto front (its non-dominated runs) as a line, ``auto``'s
runs as stars; the table lists every run.
"""
from __future__ import annotations

import os

from benchmarks.common import BLAS_THREAD_VARS

for _var in BLAS_THREAD_VARS:          # single-threaded BLAS, before numpy loads
    os.environ[_var] = "1"

import argparse  # noqa: E402
import math  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from tricontact.sim import build_model, load_scene, run  # noqa: E402
from tricontact.sim.scenes.methods import TRIG_SAFE_FRACTION, general_formulation  # noqa: E402

#: case -> (scene, overrides).
CASES = {"paper": ("paper", {}), "paper-100": ("paper", {"plate.modes": 100}),
         "paper-fe": ("paper", {"plate.basis": "fe"}), "paper-planar": ("paper-planar", {}),
         "mt-truss": ("mt-truss", {}), "paper-flexible-cart": ("paper-flexible-cart", {})}
#: The trigonometric methods swept, and their colours.
TRIG_CURVES = {"trig6": "tab:green", "trig4": "tab:blue", "trig": "tab:orange"}
TOLS = (1e-5, 1e-7, 1e-9, 1e-11)
#: Panels per row of the chart.
PANELS_PER_ROW = 3
STEPS = (0.1, 0.05, 0.1 / 3, 0.025, 0.1 / 6, 0.0125, 0.1 / 12)
TARGETS = (1e-6, 1e-9)
REFERENCE_TOL = 1e-13
#: The general path's settings (the formulation: tricontact.sim.scenes.methods.general_formulation of the scene).
CANONICAL = {"solver.stabilization": "projection", "solver.method": "auto"}


def _error(traj, ref) -> float:
    n = min(len(traj.t), len(ref.t))
    return max(float(np.abs(traj[c][:n] - ref[c][:n]).max()) for c in ("X", "Y", "Z", "w_mid"))


def measure(case: str, t_end: float) -> list[dict]:
    scene_name, overrides = CASES[case]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        scene = load_scene(scene_name, overrides)
        scene = scene.replace(**CANONICAL, **{"solver.formulation": general_formulation(scene)})
        model = build_model(scene)
    ref = run(model, t_end=t_end, tol=REFERENCE_TOL)
    top = float(model.basis.frequencies.max())
    rows = []

    def add(curve, label, traj):
        rows.append(dict(case=case, curve=curve, setting=label, error=_error(traj, ref), cpu=traj.cpu_seconds,
                         finished=traj.finished))
        r = rows[-1]
        print(f"| {case} | {curve} | {label} | {r['error']:.2g} | {r['cpu']:.3g} |", flush=True)

    for tol in TOLS:
        add("DOP853 (general path)", f"tol {tol:g}", run(model, t_end=t_end, tol=tol))
    from tricontact.sim.scenes.methods import trig_applies
    if trig_applies(scene):
        run(model, t_end=1.0, method="trig", dt=0.1, formulation="inertial", stabilization="none", kernel="numba")
        for method in TRIG_CURVES:
            for h in STEPS:
                if h * top < TRIG_SAFE_FRACTION * math.pi:
                    add(method, f"dt {h:.4g}", run(model, t_end=t_end, method=method, dt=h, formulation="inertial",
                                                   stabilization="none"))
    for target in TARGETS:
        auto = build_model(scene.replace(**{"solver.accuracy": target}))
        traj = run(auto, t_end=t_end)
        add("auto", f"--accuracy {target:g} ({traj.method})", traj)
    return rows


def front(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The non-dominated (error, cpu) points, by increasing cpu."""
    out, best = [], math.inf
    for e, c in sorted(points, key=lambda p: (p[1], p[0])):
        if e < best:
            out.append((e, c))
            best = e
    return out


def plot(rows: list[dict], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(r["case"] for r in rows))
    ncols = min(PANELS_PER_ROW, len(cases))
    nrows = -(-len(cases) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.8 * nrows), squeeze=False)
    for ax in axes.flat[len(cases):]:
        ax.set_visible(False)
    colours = {"DOP853 (general path)": "tab:gray", **TRIG_CURVES}
    for ax, case in zip(axes.flat, cases):
        sel = [r for r in rows if r["case"] == case and r["finished"] and r["error"] > 0]
        for curve, colour in colours.items():
            pts = front([(r["error"], r["cpu"]) for r in sel if r["curve"] == curve])
            if pts:
                ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", color=colour, label=curve, ms=4)
        for r in (r for r in sel if r["curve"] == "auto"):
            ax.loglog([r["error"]], [r["cpu"]], "*", color="tab:red", ms=13)
            ax.annotate(r["setting"].replace("--accuracy ", "auto "), (r["error"], r["cpu"]), fontsize=7,
                        xytext=(4, 4), textcoords="offset points")
        ax.set_title(case, fontsize=10)
        ax.set_xlabel("error of X, Y, Z, w_mid (m)")
        ax.grid(alpha=0.3, which="both")
    for row in axes:
        row[0].set_ylabel("CPU (s)")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "pareto.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("."), help="directory of pareto.png (default: .)")
    ap.add_argument("--t-end", type=float, default=50.0, help="simulated seconds per run (default 50)")
    ap.add_argument("--cases", default=",".join(CASES), help=f"comma-separated of {', '.join(CASES)}")
    args = ap.parse_args(argv)
    print(f"{args.t_end:g} s per run\n| case | curve | setting | error (m) | CPU (s) |\n|---|---|---|---|---|")
    rows = []
    for case in args.cases.split(","):
        rows += measure(case, args.t_end)
    print(f"chart: {plot(rows, args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
