"""Speed against accuracy: the work-precision diagram of every method and stabilisation.

    python -m benchmarks.work_precision --out DIR [--budget 300] [--t-end 100]
                                        [--tols 1e-3,1e-5,...] [--dts 0.4,0.2,...]
    python -m benchmarks.work_precision --calibrate [--write]    (benchmarks.calibrate: auto's constants)
    python -m benchmarks.work_precision --scenes [--out docs]     (benchmarks.pareto: per-scene fronts, auto)

First a reference: DOP853 at tol 1e-13 with projection, and a cross-check that the
augmented (approach 2) and inertial formulations agree with it at tight tolerance
(the largest |dX|, |dw_mid|, |droll|, |dpitch| are printed).  Then every method x
stabilisation (and, for DOP853, every formulation) runs the paper scene for
``--t-end`` s over a tolerance sweep (adaptive methods) or a step sweep (rk4,
midpoint).  Combinations the simulator refuses at load (projection inside BDF's
or LSODA's history, nullspace with a stabilisation, ...) are skipped and listed.

Per run: error = max over the samples (every 0.1 s) of max(|dX|, |dw_mid|)
against the reference, m; relative energy drift max|E - E0|/E0; largest
constraint residual, m; RHS evaluations, steps, projections; CPU seconds of the
run (process time, output included, single-threaded BLAS) and the same as a
ratio to the reference run's CPU in this process (the machines are shared, so
ratios travel better than seconds).

The budget: the sweeps are run level by level (every curve's cheapest point
first, then every curve's next point, ...), and a point whose estimated cost no
longer fits in the budget is skipped and listed; each run also has a wall-time
cap.  So a small budget still draws every curve, only shorter.

Writes DIR/work_precision.csv (one row per run, ``curve`` names the curve) and
DIR/work_precision.png (x = error, y = CPU, log-log, one curve per
method/stabilisation/formulation; beside it energy drift and residual against
CPU), and prints the table and the cheapest run that reaches 1e-6 m and 1e-9 m.
"""
from __future__ import annotations

import os

from benchmarks.common import BLAS_THREAD_VARS

for _var in BLAS_THREAD_VARS:          # single-threaded BLAS, before numpy loads
    os.environ[_var] = "1"

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402


from benchmarks.common import (Budget, channel_error, energy_drift, markdown_table, max_residual,  # noqa: E402
                               write_rows)
from tricontact.sim import InputError, build_model, load_scene, run  # noqa: E402

#: Tolerance of the reference run (DOP853, projection, eliminated formulation).
REFERENCE_TOL = 1e-13
#: Wall-clock cap of the reference and cross-check runs, s.
REFERENCE_WALL_CAP = 600.0
#: Tolerance of the formulation cross-check runs.
CROSSCHECK_TOL = 1e-12
#: Channels the error is taken over (m).
ERROR_CHANNELS = ("X", "w_mid")
#: Channels printed in the formulation cross-check.
CROSSCHECK_CHANNELS = ("X", "w_mid", "roll", "pitch")
#: Output interval, s.  Fixed-step runs with a longer step are sampled at their
#: steps (every dt, a multiple of DT_OUT), so that the chart judges the method,
#: not the Hermite interpolant between steps longer than the output interval.
DT_OUT = 0.1
#: Adaptive methods and their tolerance sweep (loosest first).
ADAPTIVE = ("dop853", "rk45", "radau", "bdf", "lsoda", "nullspace")
DEFAULT_TOLS = "1e-3,1e-5,1e-7,1e-9,1e-11"
#: Fixed-step methods and their step sweep, s (largest first).  The top mode of
#: the paper scene's four is Omega_22 = 1.91 rad/s: RK4's limit is ~1.5 s.
FIXED = ("rk4", "midpoint")
DEFAULT_DTS = "0.4,0.2,0.1,0.05,0.025,0.0125"   # multiples or divisors of DT_OUT
STABILIZATIONS = ("none", "projection", "baumgarte", "energy")
#: Formulations swept (approach 1 for every method; the others with these methods only).
FORMULATIONS = ("eliminated", "augmented", "inertial")
OTHER_FORMULATION_METHODS = ("dop853",)
#: Wall-clock budget of the whole sweep, s.
DEFAULT_BUDGET = 300.0
#: Wall-clock cap of one run, s.
DEFAULT_RUN_CAP = 60.0
#: Cost growth assumed from one sweep point to the next before two are measured.
DEFAULT_GROWTH = 2.0
#: Errors at which the cheapest method is reported, m.
TARGETS = (1e-6, 1e-9)


@dataclass
class Curve:
    method: str
    stabilization: str
    formulation: str
    params: list[float]                       # tols or dts, cheapest first
    rows: list[dict] = field(default_factory=list)

    @property
    def name(self) -> str:
        f = "" if self.formulation == "eliminated" else f"/{self.formulation}"
        return f"{self.method}/{self.stabilization}{f}"

    @property
    def fixed(self) -> bool:
        return self.method in FIXED

    def estimate(self) -> float:
        """Wall s expected for the next point, from the measured ones."""
        done = [r["wall_seconds"] for r in self.rows if r["wall_seconds"] > 0]
        if not done:
            return 0.0
        growth = done[-1] / done[-2] if len(done) >= 2 and done[-2] > 0 else DEFAULT_GROWTH
        return done[-1] * max(growth, 1.0)


def scene_for(base, method, stab, form, param, cap):
    keys = {"solver.method": method, "solver.stabilization": stab, "solver.formulation": form,
            "solver.max_wall_time": cap}
    keys["solver.dt" if method in FIXED else "solver.tol"] = param
    return base.replace(**keys)


def measure(traj, ref) -> dict:
    st = traj.stepper
    return dict(cpu_seconds=traj.cpu_seconds, error=channel_error(traj, ref, ERROR_CHANNELS),
                energy_drift=energy_drift(traj), max_residual=max_residual(traj), nfev=st.nfev,
                nsteps=st.nsteps, nprojections=st.nprojections, finished=traj.finished,
                t_reached=float(traj.t[-1]) if len(traj.t) else 0.0,
                status="finished" if traj.finished else traj.status)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--calibrate" in argv:        # the error constants auto plans the trig methods with (benchmarks.calibrate)
        from benchmarks.calibrate import main as calibrate

        return calibrate([a for a in argv if a != "--calibrate"])
    if "--scenes" in argv:           # per scene: Pareto fronts, the general path, auto (benchmarks.pareto)
        from benchmarks.pareto import main as pareto

        return pareto([a for a in argv if a != "--scenes"])
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="directory for work_precision.csv and work_precision.png")
    p.add_argument("--budget", type=float, default=DEFAULT_BUDGET,
                   help=f"wall-clock budget of the sweep, s (default {DEFAULT_BUDGET:g}); the reference and "
                        "cross-check runs come on top; points that would not fit are skipped and listed")
    p.add_argument("--t-end", type=float, default=100.0, help="simulated seconds per run (default 100)")
    p.add_argument("--tols", default=DEFAULT_TOLS, help=f"tolerances of adaptive methods (default {DEFAULT_TOLS})")
    p.add_argument("--dts", default=DEFAULT_DTS, help=f"steps of fixed-step methods, s (default {DEFAULT_DTS})")
    p.add_argument("--methods", default=",".join(ADAPTIVE + FIXED), help="comma-separated methods to sweep")
    p.add_argument("--stabilizations", default=",".join(STABILIZATIONS), help="comma-separated stabilisations")
    p.add_argument("--formulations", default=",".join(FORMULATIONS),
                   help="comma-separated formulations (non-eliminated ones only with "
                        f"{', '.join(OTHER_FORMULATION_METHODS)})")
    p.add_argument("--max-run-seconds", type=float, default=DEFAULT_RUN_CAP,
                   help=f"wall-clock cap of one run, s (default {DEFAULT_RUN_CAP:g})")
    p.add_argument("--scene", default="paper", help="scene name or TOML path (default paper)")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    base = load_scene(args.scene)
    tols = sorted((float(t) for t in args.tols.split(",")), reverse=True)
    dts = sorted((float(t) for t in args.dts.split(",")), reverse=True)

    # -- reference and formulation cross-check ---------------------------------------------------
    ref_scene = scene_for(base, "dop853", "projection", "eliminated", REFERENCE_TOL, REFERENCE_WALL_CAP)
    ref = run(build_model(ref_scene), t_end=args.t_end, dt_out=DT_OUT)
    if not ref.finished:
        raise SystemExit(f"reference run failed: {ref.status}")
    print(f"reference: dop853, projection, eliminated, tol {REFERENCE_TOL:g}, t_end {args.t_end:g} s: "
          f"cpu {ref.cpu_seconds:.2f} s, {ref.stepper.nsteps} steps, energy drift {energy_drift(ref):.2g}, "
          f"residual {max_residual(ref):.2g} m")
    for form in FORMULATIONS[1:]:
        try:
            tr = run(build_model(scene_for(base, "dop853", "projection", form, CROSSCHECK_TOL, REFERENCE_WALL_CAP)),
                     t_end=args.t_end, dt_out=DT_OUT)
        except InputError as exc:
            print(f"cross-check {form}: refused ({exc})")
            continue
        diffs = ", ".join(f"{c} {channel_error(tr, ref, (c,)):.2g}" for c in CROSSCHECK_CHANNELS)
        print(f"cross-check {form:10s} (dop853, projection, tol {CROSSCHECK_TOL:g}) - reference: max |d| "
              f"{diffs} (m, rad); cpu {tr.cpu_seconds / ref.cpu_seconds:.2f} x reference"
              + ("" if tr.finished else f"; {tr.status}"))

    # -- the sweep --------------------------------------------------------------------------------
    methods = args.methods.split(",")
    stabs = args.stabilizations.split(",")
    forms = args.formulations.split(",")
    curves, refused = [], []
    for form in forms:
        for method in methods:
            if form != "eliminated" and method not in OTHER_FORMULATION_METHODS:
                continue
            for stab in stabs:
                params = dts if method in FIXED else tols
                try:                                   # the simulator's own combination check
                    scene_for(base, method, stab, form, params[0], 1.0)
                except InputError as exc:
                    refused.append(f"{method}/{stab}/{form}: {exc}")
                    continue
                curves.append(Curve(method, stab, form, params))
    print(f"\n{len(curves)} curves; refused at load: {len(refused)}")
    for r in refused:
        print(f"  refused {r}")

    budget = Budget(args.budget)
    skipped = []
    levels = max(len(c.params) for c in curves) if curves else 0
    for level in range(levels):
        for c in curves:
            if level >= len(c.params):
                continue
            param = c.params[level]
            label = f"{c.name} {'dt' if c.fixed else 'tol'} {param:g}"
            if c.rows and not c.rows[-1]["finished"] and c.rows[-1]["status"].find("wall") >= 0:
                skipped.append(f"{label}: the previous point hit the wall-time cap")
                continue
            est = c.estimate()
            if not budget.allows(est):
                skipped.append(f"{label}: estimated {est:.1f} s, {max(budget.left, 0):.1f} s of budget left")
                continue
            cap = budget.run_cap(args.max_run_seconds)
            try:
                scene = scene_for(base, c.method, c.stabilization, c.formulation, param, cap)
                wall0 = time.perf_counter()
                tr = run(build_model(scene), t_end=args.t_end, dt_out=max(DT_OUT, param) if c.fixed else DT_OUT)
            except InputError as exc:
                skipped.append(f"{label}: refused ({exc})")
                continue
            row = dict(curve=c.name, method=c.method, stabilization=c.stabilization, formulation=c.formulation,
                       tol=math.nan if c.fixed else param, dt=param if c.fixed else math.nan, **measure(tr, ref),
                       wall_seconds=time.perf_counter() - wall0)
            if not tr.finished and "max_wall_time" in tr.status and cap < args.max_run_seconds:
                row["status"] = f"cut by the budget (cap {cap:.1f} s): {row['status']}"
                skipped.append(f"{label}: cut by the budget after {row['t_reached']:g} s simulated")
            row["cpu_vs_ref"] = row["cpu_seconds"] / ref.cpu_seconds
            c.rows.append(row)
            print(f"  {label:42s} err {row['error']:9.2e} m  drift {row['energy_drift']:9.2e}  "
                  f"res {row['max_residual']:9.2e} m  cpu {row['cpu_vs_ref']:6.2f} x ref  {row['status'][:60]}",
                  flush=True)

    rows = [r for c in curves for r in c.rows]
    head = ["curve", "method", "stabilization", "formulation", "tol", "dt", "cpu_seconds", "cpu_vs_ref", "error",
            "energy_drift", "max_residual", "nfev", "nsteps", "nprojections", "finished", "t_reached", "wall_seconds",
            "status"]
    write_rows(out / "work_precision.csv", head, [[r[h] for h in head] for r in rows])

    print(f"\nAll runs (paper scene, {args.t_end:g} s; error = max |dX|, |dw_mid| against the reference; "
          f"CPU relative to the reference run, {ref.cpu_seconds:.2f} s here):\n")
    print(markdown_table(["curve", "tol / dt", "error (m)", "energy drift", "residual (m)", "nfev", "CPU vs ref",
                          "status"],
                         [[r["curve"], r["dt"] if math.isnan(r["tol"]) else r["tol"], r["error"], r["energy_drift"],
                           r["max_residual"], r["nfev"], r["cpu_vs_ref"], r["status"][:40]] for r in rows]))
    print()
    for target in TARGETS:
        ok = [r for r in rows if r["finished"] and r["error"] <= target]
        if not ok:
            print(f"- error <= {target:g} m: no run reached it")
            continue
        ok.sort(key=lambda r: r["cpu_seconds"])
        best = ", ".join(f"{r['curve']} at {'dt' if math.isnan(r['tol']) else 'tol'} "
                         f"{r['dt'] if math.isnan(r['tol']) else r['tol']:g} ({r['cpu_vs_ref']:.2f} x ref, "
                         f"error {r['error']:.1e} m)" for r in ok[:3])
        print(f"- cheapest runs with error <= {target:g} m: {best}")
    if skipped:
        print(f"\nskipped ({len(skipped)}):")
        for s in skipped:
            print(f"  {s}")
    plot(curves, out / "work_precision.png", args.t_end, ref.cpu_seconds)
    print(f"\nwrote {out / 'work_precision.csv'} and {out / 'work_precision.png'}")
    return 0


#: Line style of each stabilisation and colour of each method in the chart.
STYLE_OF_STAB = {"none": ":", "projection": "-", "baumgarte": "-.", "energy": "--"}
MARKER_OF_FORM = {"eliminated": "o", "augmented": "^", "inertial": "s"}
#: Values plotted at least this large (log axes; exact zeros drawn at the floor).
PLOT_FLOOR = 1e-16


def plot(curves: list[Curve], path: Path, t_end: float, ref_cpu: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = sorted({c.method for c in curves})
    colour = {m: f"C{i % 10}" for i, m in enumerate(methods)}
    fig = plt.figure(figsize=(15, 13))
    grid = fig.add_gridspec(2, 2, height_ratios=(1.3, 1))
    axes = [fig.add_subplot(grid[0, :])]
    axes += [fig.add_subplot(grid[1, 0], sharey=axes[0]), fig.add_subplot(grid[1, 1], sharey=axes[0])]
    panels = (("error", f"max |dX|, |dw_mid| over 0..{t_end:g} s (m)"),
              ("energy_drift", "energy drift max|E - E0|/E0"), ("max_residual", "largest constraint residual (m)"))
    for ax, (key, label) in zip(axes, panels):
        for c in curves:
            pts = [(max(r[key], PLOT_FLOOR), r["cpu_seconds"]) for r in c.rows if r["finished"]]
            if not pts:
                continue
            x, y = zip(*pts)
            ax.loglog(x, y, color=colour[c.method], ls=STYLE_OF_STAB[c.stabilization],
                      marker=MARKER_OF_FORM[c.formulation], ms=4, lw=1.2, label=c.name)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel(f"CPU s (reference run: {ref_cpu:.2f} s)")
    axes[0].set_title("work-precision (finished runs)", fontsize=10, loc="left")
    axes[1].set_title("energy drift against CPU", fontsize=10, loc="left")
    axes[2].set_title("constraint residual against CPU", fontsize=10, loc="left")
    handles, labels = axes[0].get_legend_handles_labels()
    axes[0].legend(handles, labels, loc="center left", bbox_to_anchor=(1.01, 0.5), ncol=1, fontsize=7,
                   frameon=False)
    fig.suptitle("tricontact, paper scene: method x stabilisation (colour: method; line: stabilisation; "
                 "marker: formulation)", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
