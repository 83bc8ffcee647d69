"""Model no more than a scene needs: modal truncation and small-angle kinematics, error against cost.

    python -m benchmarks.truncation --out DIR [--t-end 20] [--modes 1,4,9,16,25,64,256]
                                    [--budget 900] [--max-run-seconds 400]

Runs the paper scene with N = 1, 4, 9, 16, 25, 64 and 256 plate modes, each with
the exact and with the small-angle (paper Eq. 31-34) kinematics, and measures each
output channel (X, roll, pitch, w_mid in m or rad, the nine contact forces in N)
against the most converged model: exact kinematics at the largest N, improved by
Richardson extrapolation in N.  Modal series under moving point loads converge
algebraically, e(N) ~ C N^-p, so from the three largest exact runs N1 < N2 < N3
the script solves

    |y_N1 - y_N2| / |y_N2 - y_N3| = (N1^-p - N2^-p) / (N2^-p - N3^-p)

for p per channel (sup norms over time) and takes y_inf = y_N3 + (y_N3 - y_N2)
N3^-p / (N2^-p - N3^-p), sample by sample.  Where the differences do not shrink
(no p in range), or shrink so slowly (p < 0.5) that the correction would exceed
the last difference, it keeps y_N3 and says so, printing |y_N2 - y_N3| instead;
the printed "estimated truncation error" is |y_inf - y_N3| for the largest run.
Over 100 s the sup-norm differences are dominated by slowly accumulating phase
(each added mode shifts the coupled low frequencies slightly), so the fitted
orders are lower than the static modal-series rates.

The initial condition (eta1 = -20 alone) excites the high modes only through the
cart's coupling; the top of 256 modes is 83 rad/s, so DOP853 needs short steps and
the 256-mode runs dominate the cost (with the O(N) right-hand side, tricontact.sim.dynamics.fused,
about 15 s each for 100 s).  The default is the paper's 100 s; ``--t-end 20``
gives a quicker study.  Every run has a wall-time cap, and the whole study a
budget: runs whose estimated cost does not fit are skipped and listed.

N = 9, 16 and 256 each keep one mode of an equal-frequency pair and drop the
other (the model warns; the warnings are silenced here): that is why the error
does not fall monotonically from 9 to 16.

Writes DIR/truncation.csv (one row per run) and DIR/truncation.png (error against
CPU per channel, and error against N), and prints the markdown table the README
quotes, with the mode count and kinematics that 1e-6 m and 1e-4 m need.
"""
from __future__ import annotations

import os

from benchmarks.common import BLAS_THREAD_VARS

for _var in BLAS_THREAD_VARS:          # single-threaded BLAS, before numpy loads
    os.environ[_var] = "1"

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

from benchmarks.common import FORCE_COLUMNS, Budget, markdown_table, write_rows  # noqa: E402
from tricontact.sim import build_model, load_scene, run  # noqa: E402

#: Mode counts compared (the issue's list).
DEFAULT_MODES = "1,4,9,16,25,64,256"
#: Simulated seconds per run (the paper's interval).
DEFAULT_T_END = 100.0
#: Output interval, s.
DT_OUT = 0.1
#: Relative tolerance of every run: its integration error (~1e-10 m in X, 1e-9 m
#: in w_mid over 100 s at 1e-7, README accuracy table) sits far below the
#: truncation errors measured here, and 256 modes cost half of what tol 1e-9 costs.
RUN_TOL = 1e-7
#: Wall-clock budget of the whole study, s.
DEFAULT_BUDGET = 900.0
#: Wall-clock cap of a single run, s.
DEFAULT_RUN_CAP = 400.0
#: Bounds of the fitted convergence order p in e(N) ~ N^-p.
ORDER_RANGE = (0.05, 8.0)
#: Smallest order trusted for extrapolation: below it the Richardson correction
#: exceeds the last difference |y_N2 - y_N3| (for N2, N3 = 64, 256 it equals it
#: at p = 0.5), i.e. the estimate would rest on extrapolating an unclear trend.
ORDER_TRUSTED = 0.5
#: Bounds of the exponent k in the cost model cpu(N) ~ N^k used to skip runs.
COST_EXPONENT_RANGE = (1.0, 2.5)
#: Accuracy targets of the README table, m (on X and w_mid).
TARGETS = (1e-6, 1e-4)
#: Channels measured: name -> (trajectory columns, unit).
CHANNELS = {
    "X": (("X",), "m"),
    "roll": (("roll",), "rad"),
    "pitch": (("pitch",), "rad"),
    "w_mid": (("w_mid",), "m"),
    "force": (FORCE_COLUMNS, "N"),
}
#: The paper scene's own model (the default of the shipped scene), the cost unit.
PAPER_MODES = 4


@dataclass
class Result:
    modes: int
    kinematics: str          # "exact" | "small-angle"
    traj: object | None      # Trajectory, or None when skipped
    note: str = ""


def run_one(base, modes: int, small: bool, t_end: float, cap: float):
    scene = base.replace(**{"plate.modes": modes, "solver.small_angle": small,
                            "solver.tol": RUN_TOL, "solver.max_wall_time": cap})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # equal-frequency pairs split: stated in the report
        model = build_model(scene)
    return run(model, t_end=t_end, dt_out=DT_OUT)


def estimate_cost(done: list[Result], modes: int) -> float:
    """CPU s expected for ``modes``, from the two largest finished runs of the same kind."""
    pts = sorted((r.modes, r.traj.cpu_seconds) for r in done if r.traj is not None and r.traj.finished)
    if not pts:
        return 0.0
    if len(pts) == 1:
        n, c = pts[0]
        return c * (modes / n) ** COST_EXPONENT_RANGE[1]
    (n1, c1), (n2, c2) = pts[-2], pts[-1]
    k = math.log(c2 / c1) / math.log(n2 / n1) if n2 > n1 and c1 > 0 else COST_EXPONENT_RANGE[1]
    k = min(max(k, COST_EXPONENT_RANGE[0]), COST_EXPONENT_RANGE[1])
    return c2 * (modes / n2) ** k


def columns(traj, names) -> np.ndarray:
    return np.column_stack([traj[c] for c in names])


def fit_order(n1, n2, n3, d12, d23) -> float | None:
    """p with (n1^-p - n2^-p)/(n2^-p - n3^-p) = d12/d23, or None if none in ORDER_RANGE."""
    if not (d12 > 0 and d23 > 0):
        return None

    def f(p):
        return math.log((n1 ** -p - n2 ** -p) / (n2 ** -p - n3 ** -p)) - math.log(d12 / d23)

    lo, hi = ORDER_RANGE
    if f(lo) * f(hi) > 0:
        return None
    return brentq(f, lo, hi)


def extrapolated_reference(exact: list[Result]):
    """Per channel: (reference array, order p or None, |y_inf - y_N3|, text)."""
    fin = sorted((r for r in exact if r.traj is not None and r.traj.finished), key=lambda r: r.modes)
    if len(fin) < 2:
        raise SystemExit("need at least two finished exact runs for a reference")
    out = {}
    top = fin[-1]
    for ch, (names, _) in CHANNELS.items():
        y3 = columns(top.traj, names)
        if len(fin) >= 3:
            r1, r2 = fin[-3], fin[-2]
            y1, y2 = columns(r1.traj, names), columns(r2.traj, names)
            d12, d23 = np.max(np.abs(y1 - y2)), np.max(np.abs(y2 - y3))
            p = fit_order(r1.modes, r2.modes, top.modes, d12, d23)
        else:
            r2, p = fin[-2], None
            y2 = columns(r2.traj, names)
        if p is None or p < ORDER_TRUSTED:
            why = ("differences do not shrink algebraically" if p is None else
                   f"fitted p = {p:.2f} < {ORDER_TRUSTED:g}, too slow to extrapolate")
            last = float(np.max(np.abs(y3 - y2)))
            out[ch] = (y3, None, math.nan, f"N = {top.modes} as is ({why}; |y_{r2.modes} - y_{top.modes}| = "
                                           f"{last:.3g}, a lower bound of the error of N = {r2.modes})")
        else:
            n2, n3 = r2.modes, top.modes
            corr = (y3 - y2) * n3 ** -p / (n2 ** -p - n3 ** -p)
            out[ch] = (y3 + corr, p, float(np.max(np.abs(corr))),
                       f"Richardson from N = {fin[-3].modes}, {n2}, {n3}: p = {p:.2f}")
    return out, top


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="directory for truncation.csv and truncation.png")
    p.add_argument("--t-end", type=float, default=DEFAULT_T_END,
                   help=f"simulated seconds per run (default {DEFAULT_T_END:g}; 100 is the README's interval)")
    p.add_argument("--modes", default=DEFAULT_MODES, help=f"comma-separated mode counts (default {DEFAULT_MODES})")
    p.add_argument("--budget", type=float, default=DEFAULT_BUDGET,
                   help=f"wall-clock budget of the whole study, s (default {DEFAULT_BUDGET:g}); "
                        "runs whose estimated cost does not fit are skipped and listed")
    p.add_argument("--max-run-seconds", type=float, default=DEFAULT_RUN_CAP,
                   help=f"wall-clock cap of any single run, s (default {DEFAULT_RUN_CAP:g})")
    p.add_argument("--scene", default="paper", help="scene name or TOML path (default paper)")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    mode_list = sorted({int(m) for m in args.modes.split(",")})
    base = load_scene(args.scene)
    budget = Budget(args.budget)

    results: list[Result] = []
    skipped: list[str] = []
    for small in (False, True):
        kin = "small-angle" if small else "exact"
        kind: list[Result] = []
        for n in mode_list:
            est = estimate_cost(kind, n)
            if not budget.allows(est):
                note = f"skipped: estimated {est:.0f} s, {budget.left:.0f} s of budget left"
                skipped.append(f"N = {n} {kin}: {note}")
                kind.append(Result(n, kin, None, note))
                continue
            tr = run_one(base, n, small, args.t_end, budget.run_cap(args.max_run_seconds))
            print(f"N = {n:4d} {kin:12s} cpu {tr.cpu_seconds:8.2f} s  steps {tr.stepper.nsteps:6d}  "
                  f"{'finished' if tr.finished else tr.status}", flush=True)
            if not tr.finished:
                skipped.append(f"N = {n} {kin}: {tr.status}")
            kind.append(Result(n, kin, tr, "" if tr.finished else tr.status))
        results += kind

    exact = [r for r in results if r.kinematics == "exact"]
    ref, top = extrapolated_reference(exact)
    cost_unit = next((r.traj.cpu_seconds for r in exact if r.modes == PAPER_MODES and r.traj is not None), math.nan)
    print(f"\nreference: exact kinematics, N = {top.modes}, t_end = {args.t_end:g} s, tol {RUN_TOL:g}")
    for ch, (arr, p_, err, text) in ref.items():
        print(f"  {ch:6s} {text}; estimated truncation error of N = {top.modes}: {err:.3g} "
              f"(largest |value| {np.max(np.abs(arr)):.3g} {CHANNELS[ch][1]})")
    sa0 = [r for r in results if r.kinematics == "small-angle" and r.modes == top.modes and r.traj is not None]
    if sa0:
        print(f"  small-angle - exact at t = 0 (assembly), N = {top.modes}: X "
              f"{abs(sa0[0].traj['X'][0] - top.traj['X'][0]):.3g} m, w_mid "
              f"{abs(sa0[0].traj['w_mid'][0] - top.traj['w_mid'][0]):.3g} m")

    exact_by_n = {r.modes: r for r in exact if r.traj is not None and r.traj.finished}
    head = ["modes", "kinematics", *(f"err_{c} ({u})" for c, (_, u) in CHANNELS.items()),
            "err_small_vs_exact_same_N (m, X|w_mid)", "cpu_s", f"cpu_vs_N{PAPER_MODES}_exact", "nsteps",
            "nfev", "status"]
    rows, table = [], []
    for r in results:
        if r.traj is None or not r.traj.finished:
            rows.append([r.modes, r.kinematics, *([math.nan] * (len(CHANNELS) + 4)), 0, 0, r.note])
            continue
        errs = [float(np.max(np.abs(columns(r.traj, names) - ref[ch][0]))) for ch, (names, _) in CHANNELS.items()]
        same = exact_by_n.get(r.modes)
        kin_err = math.nan
        if r.kinematics == "small-angle" and same is not None:
            kin_err = float(max(np.max(np.abs(r.traj[c] - same.traj[c])) for c in ("X", "w_mid")))
        cpu = r.traj.cpu_seconds
        row = [r.modes, r.kinematics, *errs, kin_err, cpu, cpu / cost_unit, r.traj.stepper.nsteps,
               r.traj.stepper.nfev, "finished"]
        rows.append(row)
        table.append(row[:2] + errs + [kin_err, cpu / cost_unit])
    write_rows(out / "truncation.csv", head, rows)

    print(f"\nError against the converged model over 0..{args.t_end:g} s (paper scene; CPU relative to "
          f"N = {PAPER_MODES} exact, {cost_unit:.2f} s here):\n")
    print(markdown_table(["N", "kinematics", *(f"{c} ({u})" for c, (_, u) in CHANNELS.items()),
                          "small-angle - exact, same N (m)", "CPU vs N=4"], table))

    print()
    for target in TARGETS:
        for kin in ("exact", "small-angle"):
            kind = sorted((row for row in table if row[1] == kin), key=lambda row: row[0])
            # the smallest N from which on every larger N meets the target too
            ok = [i for i in range(len(kind)) if all(max(r[2], r[5]) <= target for r in kind[i:])]
            if ok:
                best = kind[ok[0]]
                print(f"- {target:g} m on X and w_mid: {kin} kinematics needs N >= {best[0]} "
                      f"(error {max(best[2], best[5]):.2g} m, CPU {best[-1]:.2g} x the N = 4 run)")
            else:
                print(f"- {target:g} m on X and w_mid: no {kin} run reaches it")
    if skipped:
        print("\nskipped or stopped:\n" + "\n".join(f"  {s}" for s in skipped))
    plot(results, ref, top, out / "truncation.png", args.t_end)
    print(f"\nwrote {out / 'truncation.csv'} and {out / 'truncation.png'}")
    return 0


def plot(results: list[Result], ref, top, path: Path, t_end: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(14, 8))
    styles = {"exact": dict(marker="o", color="C0"), "small-angle": dict(marker="s", color="C3", ls="--")}
    conv = {}
    for ax, (ch, (names, unit)) in zip(axes.flat, CHANNELS.items()):
        for kin, st in styles.items():
            pts = [(r.traj.cpu_seconds, float(np.max(np.abs(columns(r.traj, names) - ref[ch][0]))), r.modes)
                   for r in results if r.kinematics == kin and r.traj is not None and r.traj.finished]
            if not pts:
                continue
            pts = [pt for pt in pts if pt[1] > 0]       # the reference run itself, where not extrapolated
            if not pts:
                continue
            cpu, err, ns = zip(*pts)
            ax.loglog(cpu, err, label=kin, **st)
            for c, e, n in zip(cpu, err, ns):
                ax.annotate(str(n), (c, e), textcoords="offset points", xytext=(4, 3), fontsize=7)
            if kin == "exact":
                conv[ch] = (ns, err, unit)
        ax.set_title(f"{ch} ({unit}): max error over 0..{t_end:g} s", fontsize=9, loc="left")
        ax.set_xlabel("CPU s")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    ax = axes.flat[5]
    for ch, (ns, err, unit) in conv.items():
        ax.loglog(ns, err, marker="o", label=f"{ch} ({unit})")
    ax.set_xlabel("plate modes N")
    ax.set_title(f"exact: error against N (ref: N = {top.modes}, extrapolated where p >= {ORDER_TRUSTED:g})",
                 fontsize=9, loc="left")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.suptitle("Modal truncation and small-angle kinematics, paper scene (labels: N)", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
