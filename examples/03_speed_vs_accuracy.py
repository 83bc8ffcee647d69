"""What accuracy costs: error against CPU time for an adaptive method and a trigonometric step.

DOP853 (adaptive, its step bound by the top plate mode) over a range of tolerances, and ``trig4`` (order 4, the
plate's modes advanced exactly) over a range of steps (compiled), each against a tol 1e-13 reference; the error is the
largest of |dX| and |dw_mid| over the run. The chart is a small work-precision diagram: the lower left is best.
``auto`` with ``solver.accuracy`` makes this choice from a stored calibration (docs: Methods and accuracy).

    python examples/03_speed_vs_accuracy.py [--quick]
"""
from __future__ import annotations

import argparse

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from tricontact.sim import build_model, implied_settings, load_scene, run

#: Simulated time of the full and of the quick comparison, s.
T_END, T_QUICK = 20.0, 4.0
#: Tolerances of DOP853 and steps (s) of trig4 tried.
TOLS = (1e-5, 1e-7, 1e-9, 1e-11)
STEPS = (0.1, 0.05, 0.025, 0.0125)
#: Tolerance of the reference run.
REF_TOL = 1e-13


def error_and_cpu(overrides: dict, ref, t_end: float) -> tuple[float, float]:
    traj = run(build_model(load_scene("paper", overrides)), t_end=t_end)
    err = max(np.max(np.abs(traj[c] - ref[c])) for c in ("X", "w_mid"))
    return float(err), float(traj.cpu_seconds)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"{T_QUICK:g} s and two settings per method")
    parser.add_argument("--out", default="03_speed_vs_accuracy.png", help="the chart (default: %(default)s)")
    args = parser.parse_args(argv)

    t_end = T_QUICK if args.quick else T_END
    tols, steps = (TOLS[::2], STEPS[::2]) if args.quick else (TOLS, STEPS)
    ref = run(build_model(load_scene("paper", {"solver.method": "dop853", "solver.tol": REF_TOL})), t_end=t_end)
    curves = {"dop853 (tol)": [], "trig4 (dt)": []}
    for tol in tols:
        curves["dop853 (tol)"].append((tol, *error_and_cpu({"solver.method": "dop853", "solver.tol": tol}, ref, t_end)))
    for dt in (steps[0], *steps):    # the first run loads the compiled kernel: not timed
        settings = {"solver.method": "trig4", "solver.dt": dt, "solver.kernel": "numba", **implied_settings("trig4")}
        curves["trig4 (dt)"].append((dt, *error_and_cpu(settings, ref, t_end)))
    del curves["trig4 (dt)"][0]

    fig = Figure(figsize=(7, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for label, points in curves.items():
        setting, err, cpu = np.array(points).T
        ax.loglog(cpu, np.maximum(err, 1e-16), "o-", label=label)
        for s, e, c in points:
            ax.annotate(f"{s:g}", (c, max(e, 1e-16)), fontsize=7, xytext=(3, 3), textcoords="offset points")
            print(f"{label:13s} {s:8g}: error {e:.1e} m, cpu {c:.3f} s")
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("CPU (s)")
    ax.set_ylabel("max |dX|, |dw_mid| (m)")
    ax.set_title(f"Paper scene, {t_end:g} s: error against CPU", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
