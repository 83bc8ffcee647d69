"""Where methods fail: maps of sound runs over step size, cart mass, cart inertia and plate stiffness.

    python -m benchmarks.stability_map --out DIR [--grid 5] [--t-end 50] [--jobs 2] [--budget 900]

The paper: "The success appeared to depend on system properties such as the cart
mass and inertia, plate stiffness".  Per method x stabilisation (rk4, midpoint,
dop853, each with none, projection and energy; nullspace as the constraint-exact
reference), three maps of short runs of the paper scene:

* step x stiffness: the step dt (rk4, midpoint) or tolerance (dop853,
  nullspace) against the plate stiffness factor s (Young's modulus s x 6.9e10 Pa,
  so every plate frequency scales with sqrt(s));
* cart mass x stiffness and cart inertia (all three principal values) x
  stiffness, at the method's nominal step or tolerance (:data:`NOMINAL`).

A point is *sound* when the run finishes ``--t-end`` s with relative energy drift
<= :data:`ENERGY_BOUND` and constraint residual <= :data:`RESIDUAL_BOUND` m at
every sample; otherwise it is classed by the first bound it breaks: "stopped"
(blow-up, a foot off the plate, a singular Jacobian, a wall-time cap), "energy"
or "residual".  Each run is bounded by :data:`RUN_WALL_CAP` s of wall clock and
the whole map by ``--budget`` (points not started in time are marked skipped).

Writes DIR/stability_map.csv (one row per run) and DIR/stability_map_step.png,
_mass.png, _inertia.png (rows: methods, columns: stabilisations), and prints
per method and map the share of sound points and where soundness is lost.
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
import warnings  # noqa: E402
from concurrent.futures import ProcessPoolExecutor, as_completed  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.common import energy_drift, markdown_table, max_residual, write_rows  # noqa: E402
from tricontact.sim import InputError, build_model, load_scene, run  # noqa: E402

#: Simulated seconds per run.
DEFAULT_T_END = 50.0
#: Output interval, s.  Fixed-step runs are sampled at their own steps (every k-th
#: step, k dt >= DT_OUT): between steps with h Omega ~ 1 their cubic Hermite
#: interpolant misrepresents the state (midpoint/projection, s = 100, dt = 0.2 s:
#: residual 4e-5 m and energy drift 1e-2 at interpolated samples, 7e-15 m and
#: 6e-6 at the steps), and the maps are to judge the integrator.
DT_OUT = 0.1
#: Bounds of a sound run: relative energy drift, and constraint residual in m.
ENERGY_BOUND = 1e-4
RESIDUAL_BOUND = 1e-6
#: Wall-clock cap of one run, s.
RUN_WALL_CAP = 20.0
#: Wall-clock budget of the whole map, s.
DEFAULT_BUDGET = 900.0
#: Points per axis.
DEFAULT_GRID = 4
#: Axis ranges (log-spaced, inclusive): plate stiffness factor on E, cart mass in kg,
#: cart principal inertia in kg m^2 (paper: 1, 100 kg, 100 kg m^2).
STIFFNESS_RANGE = (0.1, 100.0)
MASS_RANGE = (5.0, 2000.0)
INERTIA_RANGE = (2.0, 5000.0)
#: Step range of fixed-step methods, s (the paper scene's RK4 limit is ~1.5 s) and
#: tolerance range of adaptive ones.
DT_RANGE = (0.02, 1.6)
TOL_RANGE = (1e-8, 1e-2)
#: Method x stabilisations mapped.
PANELS = {"rk4": ("none", "projection", "energy"), "midpoint": ("none", "projection", "energy"),
          "dop853": ("none", "projection", "energy"), "nullspace": ("none",)}
FIXED = ("rk4", "midpoint")
#: Step (fixed-step) or tolerance (adaptive) of the mass and inertia maps.
NOMINAL = {"rk4": 0.2, "midpoint": 0.2, "dop853": 1e-4, "nullspace": 1e-4}
#: The paper scene's values (marked on the maps).
PAPER = {"stiffness": 1.0, "mass": 100.0, "inertia": 100.0}
PAPER_E = 6.9e10
#: Map outcome classes and their colours ("too slow": the run reached its wall-time cap).
CLASSES = ("sound", "residual", "energy", "stopped", "too slow", "skipped")
COLOURS = ("#4caf50", "#ffc107", "#ff7043", "#b71c1c", "#7e57c2", "#bdbdbd")


def axis(lo: float, hi: float, n: int) -> np.ndarray:
    return np.geomspace(lo, hi, n)


def specs(grid: int) -> list[dict]:
    """Every run of the study, as plain dicts (picklable for the worker processes)."""
    stiff = axis(*STIFFNESS_RANGE, grid)
    out = []
    for method, stabs in PANELS.items():
        steps = axis(*(DT_RANGE if method in FIXED else TOL_RANGE), grid)
        for stab in stabs:
            for s in stiff:
                for v in steps:
                    out.append(dict(map="step", method=method, stab=stab, stiffness=s, y=v,
                                    param=v, mass=PAPER["mass"], inertia=PAPER["inertia"]))
                for v in axis(*MASS_RANGE, grid):
                    out.append(dict(map="mass", method=method, stab=stab, stiffness=s, y=v,
                                    param=NOMINAL[method], mass=v, inertia=PAPER["inertia"]))
                for v in axis(*INERTIA_RANGE, grid):
                    out.append(dict(map="inertia", method=method, stab=stab, stiffness=s, y=v,
                                    param=NOMINAL[method], mass=PAPER["mass"], inertia=v))
    return out


def classify(finished: bool, drift: float, res: float, status: str = "") -> str:
    if not finished:
        return "too slow" if "max_wall_time" in status else "stopped"
    if not drift <= ENERGY_BOUND:
        return "energy"
    if not res <= RESIDUAL_BOUND:
        return "residual"
    return "sound"


def run_point(spec: dict, t_end: float) -> dict:
    """One run; returns the spec with its outcome."""
    keys = {"solver.method": spec["method"], "solver.stabilization": spec["stab"],
            "solver.max_wall_time": RUN_WALL_CAP, "plate.youngs_modulus": PAPER_E * spec["stiffness"],
            "cart.mass": spec["mass"], "cart.inertia": [spec["inertia"]] * 3}
    keys["solver.dt" if spec["method"] in FIXED else "solver.tol"] = spec["param"]
    row = dict(spec)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            dt_out = spec["param"] * math.ceil(DT_OUT / spec["param"] - 1e-9) if spec["method"] in FIXED else DT_OUT
            tr = run(build_model(load_scene("paper").replace(**keys)), t_end=t_end, dt_out=dt_out)
    except InputError as exc:                       # refused, or the assembly failed
        row.update(outcome="stopped", finished=False, energy_drift=math.nan, max_residual=math.nan,
                   cpu_seconds=0.0, t_reached=0.0, status=f"refused: {exc}")
        return row
    drift, res = energy_drift(tr), max_residual(tr)
    row.update(outcome=classify(tr.finished, drift, res, tr.status), finished=tr.finished, energy_drift=drift,
               max_residual=res, cpu_seconds=tr.cpu_seconds, t_reached=float(tr.t[-1]) if len(tr.t) else 0.0,
               status="finished" if tr.finished else tr.status)
    return row


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="directory for stability_map.csv and the PNG maps")
    p.add_argument("--grid", type=int, default=DEFAULT_GRID, help=f"points per axis (default {DEFAULT_GRID})")
    p.add_argument("--t-end", type=float, default=DEFAULT_T_END,
                   help=f"simulated seconds per run (default {DEFAULT_T_END:g})")
    p.add_argument("--jobs", type=int, default=2, help="worker processes (default 2, one per core)")
    p.add_argument("--budget", type=float, default=DEFAULT_BUDGET,
                   help=f"wall-clock budget of the whole map, s (default {DEFAULT_BUDGET:g}); points not started "
                        "in time are marked skipped")
    p.add_argument("--methods", default=",".join(PANELS), help=f"comma-separated subset of {', '.join(PANELS)}")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    todo = [s for s in specs(args.grid) if s["method"] in args.methods.split(",")]
    print(f"{len(todo)} runs of {args.t_end:g} s, {args.jobs} processes, budget {args.budget:g} s; sound: finished, "
          f"energy drift <= {ENERGY_BOUND:g}, residual <= {RESIDUAL_BOUND:g} m", flush=True)
    start = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(run_point, s, args.t_end): s for s in todo}
        for k, fut in enumerate(as_completed(futures)):
            if fut.cancelled():
                continue
            rows.append(fut.result())
            if k % 50 == 0:
                print(f"  {k + 1} / {len(todo)} done, {time.perf_counter() - start:.0f} s", flush=True)
            if time.perf_counter() - start > args.budget:
                for f in futures:
                    f.cancel()
    done_ids = {id(futures[f]) for f in futures if f.done() and not f.cancelled()}
    for s in todo:
        if id(s) not in done_ids:
            rows.append(dict(s, outcome="skipped", finished=False, energy_drift=math.nan, max_residual=math.nan,
                             cpu_seconds=0.0, t_reached=0.0, status="skipped: over the budget"))
    print(f"finished in {time.perf_counter() - start:.0f} s wall")

    head = ["map", "method", "stab", "stiffness", "y", "param", "mass", "inertia", "outcome", "finished",
            "energy_drift", "max_residual", "cpu_seconds", "t_reached", "status"]
    write_rows(out / "stability_map.csv", head, [[r[h] for h in head] for r in rows])
    summarise(rows)
    for m in ("step", "mass", "inertia"):
        plot(rows, m, out / f"stability_map_{m}.png", args.t_end)
    print(f"\nwrote {out / 'stability_map.csv'} and stability_map_{{step,mass,inertia}}.png")
    return 0


def y_label(map_name: str, method: str) -> str:
    if map_name == "step":
        return "dt (s)" if method in FIXED else "tol"
    return {"mass": "cart mass (kg)", "inertia": "cart inertia (kg m^2)"}[map_name]


#: Short names of the map axes in the summary.
SHORT = {"mass": "m", "inertia": "I"}


def summarise(rows: list[dict]) -> None:
    """Per panel and map: sound share, and the smallest failing value along y for each stiffness."""
    table = []
    for method, stabs in PANELS.items():
        for stab in stabs:
            for m in ("step", "mass", "inertia"):
                sel = [r for r in rows if r["method"] == method and r["stab"] == stab and r["map"] == m]
                if not sel:
                    continue
                n_ok = sum(r["outcome"] == "sound" for r in sel)
                causes = sorted({r["outcome"] for r in sel} - {"sound"})
                edges = []
                for s in sorted({r["stiffness"] for r in sel}):
                    col = sorted((r for r in sel if r["stiffness"] == s), key=lambda r: r["y"])
                    bad = [r["y"] for r in col if r["outcome"] not in ("sound", "skipped")]
                    edges.append(f"s={s:.3g}: " + ("all sound" if not bad else
                                                   f"fails at {SHORT[m] if m != 'step' else y_label(m, method).split(' ')[0]} "
                                                   + ",".join(f"{b:.3g}" for b in bad)))
                table.append([f"{method}/{stab}", m, f"{n_ok}/{len(sel)}", ", ".join(causes) or "-",
                              "; ".join(edges)])
    print("\n" + markdown_table(["method", "map", "sound", "failures", "failing points per stiffness factor s"],
                                table))


def plot(rows: list[dict], map_name: str, path: Path, t_end: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    methods = [m for m in PANELS if any(r["method"] == m for r in rows)]
    ncol = max(len(PANELS[m]) for m in methods)
    fig, axes = plt.subplots(len(methods), ncol, figsize=(4.2 * ncol, 3.4 * len(methods)), squeeze=False)
    cmap = ListedColormap(COLOURS)
    for i, method in enumerate(methods):
        for j in range(ncol):
            ax = axes[i][j]
            if j >= len(PANELS[method]):
                ax.axis("off")
                continue
            stab = PANELS[method][j]
            sel = [r for r in rows if r["method"] == method and r["stab"] == stab and r["map"] == map_name]
            xs = sorted({r["stiffness"] for r in sel})
            ys = sorted({r["y"] for r in sel})
            grid = np.full((len(ys), len(xs)), CLASSES.index("skipped"))
            for r in sel:
                grid[ys.index(r["y"]), xs.index(r["stiffness"])] = CLASSES.index(r["outcome"])
            lx, ly = np.log10(xs), np.log10(ys)
            ext = [lx[0] - half(lx), lx[-1] + half(lx), ly[0] - half(ly), ly[-1] + half(ly)]
            ax.imshow(grid, origin="lower", cmap=cmap, vmin=0, vmax=len(CLASSES) - 1, extent=ext, aspect="auto")
            ax.set_xticks(lx, [f"{x:.2g}" for x in xs], fontsize=7)
            ax.set_yticks(ly, [f"{y:.2g}" for y in ys], fontsize=7)
            paper_y = {"mass": PAPER["mass"], "inertia": PAPER["inertia"]}.get(map_name)
            if paper_y is not None:
                ax.plot([0.0], [math.log10(paper_y)], "k*", ms=9)
            else:
                ax.axvline(0.0, color="k", lw=0.8, ls=":")
            ax.set_title(f"{method} / {stab}", fontsize=9, loc="left")
            ax.set_xlabel("plate stiffness factor s (E = s x 6.9e10 Pa)", fontsize=8)
            ax.set_ylabel(y_label(map_name, method), fontsize=8)
    fig.legend([Patch(color=c) for c in COLOURS], CLASSES, loc="lower center", ncol=len(CLASSES), fontsize=8,
               frameon=False)
    what = {"step": "step or tolerance", "mass": "cart mass", "inertia": "cart inertia"}[map_name]
    nominal = "" if map_name == "step" else (" at the nominal step/tol: " + ", ".join(
        f"{m} {NOMINAL[m]:g}" for m in methods) + "; * = paper scene")
    fig.suptitle(f"Sound runs ({t_end:g} s, energy drift <= {ENERGY_BOUND:g}, residual <= {RESIDUAL_BOUND:g} m): "
                 f"{what} x plate stiffness{nominal}", fontsize=10)
    fig.tight_layout(rect=(0, 0.04, 1, 0.96))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def half(v: np.ndarray) -> float:
    """Half a cell width on a log axis (0.5 for a single cell)."""
    return (v[-1] - v[0]) / (len(v) - 1) / 2 if len(v) > 1 else 0.5


if __name__ == "__main__":
    sys.exit(main())
