"""Speed-up of ``tricontact sweep`` on local processes over the same sweep run serially.

``python -m benchmarks.sweep [--grid KEY=START:STOP:N]... [--metric REDUCER:CHANNEL]... [--t-end S]
[--workers N] [--repeat R] [--scene NAME] [--set KEY=VALUE]...``

Runs the command (:mod:`tricontact.app.sweep_command`) as a user would, in a fresh interpreter each
time, into a new directory: ``--workers 1`` (serial, in the command's own process) and ``--workers N``
(N local processes), alternating, ``--repeat`` times each, and prints the wall time of every run (the
whole command, interpreter start and imports included) and of the sweep as the command reports it
(from its start to the last row), then the ratio of the best serial to the best parallel time and the
machine's load average before and after (on a shared machine the ratio means little above a load of 1).
Default: :data:`DEFAULT_GRID` (40 cart masses) of :data:`DEFAULT_T_END` s of the paper scene on
:data:`DEFAULT_WORKERS` processes.  No chart (``--no-plot``), so that both sides time the same work.

``--study``: the moving-load study (docs/moving-load.md): :data:`STUDY_SPEEDS`, each point its whole
crossing plus :data:`STUDY_AFTER` s on the default method (the fast core), on ``--workers`` processes and
serially; the point at :data:`STUDY_HEADLESS_SPEED` against ``tricontact --headless`` (CPU); the speed x
mass grid :data:`STUDY_GRID`; charts docs/moving-load-amplification.png (the closed form over the light
cart's curve), docs/moving-load-heatmap.png, docs/moving-load-envelope.png.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from benchmarks.common import BLAS_THREAD_VARS

#: The default grid: 40 cart masses from 50 to 200 kg.
DEFAULT_GRID = ("cart.mass=50:200:40",)
#: The default metrics (the peak deflection of the plate's midpoint, m; the peak normal force at C, N).
DEFAULT_METRICS = ("max:w_mid", "maxabs:fC_n")
#: Simulated seconds per point by default.
DEFAULT_T_END = 5.0
#: Local processes of the parallel side by default (the machine's two cores).
DEFAULT_WORKERS = 2
#: Runs of each side by default; the best of each is compared (other load only ever slows a run).
DEFAULT_REPEAT = 3
#: The command's summary line, from which its own wall time of the sweep is read.
SUMMARY = re.compile(r"(\d+) points of .* wall ([0-9.]+) s, CPU of the runs ([0-9.]+) s")


def run_command(args: argparse.Namespace, workers: int, out: Path) -> tuple[float, float, float]:
    """One ``tricontact sweep`` run in a fresh interpreter: (whole wall s, the sweep's wall s, CPU s of the runs)."""
    cmd = [sys.executable, "-m", "tricontact", "sweep", "--scene", args.scene, "--t-end", str(args.t_end),
           "--workers", str(workers), "--out", str(out), "--no-plot", "--quiet"]
    for g in args.grid or DEFAULT_GRID:
        cmd += ["--grid", g]
    for m in args.metric or DEFAULT_METRICS:
        cmd += ["--metric", m]
    for item in args.set or ():
        cmd += ["--set", item]
    return timed_sweep(cmd)[:3]


def timed_sweep(cmd: list[str]) -> tuple[float, float, float, str]:
    """Run the sweep command ``cmd`` with one BLAS thread per process: (whole wall s, the sweep's own wall s,
    CPU s of the runs, its stdout); a failed sweep stops the benchmark with its output."""
    env = dict(os.environ, **{v: "1" for v in BLAS_THREAD_VARS})
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    whole = time.perf_counter() - t0
    m = SUMMARY.search(r.stdout)
    if r.returncode != 0 or m is None:
        raise SystemExit(f"tricontact sweep failed (exit {r.returncode}):\n{r.stdout}{r.stderr}")
    return whole, float(m.group(2)), float(m.group(3)), r.stdout


#: The moving-load study (``--study``): 200 speeds over every crossing plus STUDY_AFTER s of free vibration.
STUDY_SPEEDS = "drive.speed=0.5:10:200"
#: Free vibration after each crossing in the study, s.
STUDY_AFTER = 2.0
#: The study's 2-D grid: speeds x cart masses from 10 g to 1000 kg (log-spaced), the heat map's axes; each
#: point its whole crossing plus STUDY_AFTER s (the buffer stop a plastic impact, docs/moving-load.md).
STUDY_GRID = ("cart.mass=0.01,0.1,1,10,100,1000", "drive.speed=0.5:10:12")
#: The speed of the study's point timed against the same run of ``tricontact --headless``, m/s.
STUDY_HEADLESS_SPEED = 2.0
#: Runs of the headless command timed for that comparison (the least CPU is kept).
STUDY_HEADLESS_REPEAT = 3
#: Speeds of the closed form's amplification curve in the study's chart, m/s (cheap: no simulation).
CURVE_SPEEDS = np.linspace(0.5, 10.0, 400)


def study_command(out: Path, workers: int, grid: Sequence[str],
                  extra: Sequence[str] = ()) -> tuple[float, float, float, str]:
    """One ``tricontact sweep`` of moving-load (every crossing plus :data:`STUDY_AFTER` s): (whole wall s,
    the sweep's wall s, CPU s of the runs, stdout)."""
    cmd = [sys.executable, "-m", "tricontact", "sweep", "--scene", "moving-load", "--set",
           f"output.after_arrival={STUDY_AFTER:g}", "--metric", "amplification:w_mid", "--metric", "maxabs:w_mid",
           "--workers", str(workers), "--out", str(out), "--quiet", *extra]
    for g in grid:
        cmd += ["--grid", g]
    return timed_sweep(cmd)


def headless_cpu(speed: float, tmp: Path) -> float:
    """The least CPU (s) of :data:`STUDY_HEADLESS_REPEAT` runs of ``tricontact --headless`` of moving-load at
    ``speed`` (its whole crossing plus :data:`STUDY_AFTER` s), as the command prints it."""
    best = float("inf")
    env = dict(os.environ, **{v: "1" for v in BLAS_THREAD_VARS})
    for _ in range(STUDY_HEADLESS_REPEAT):
        r = subprocess.run([sys.executable, "-m", "tricontact", "--headless", "--scene", "moving-load", "--set",
                            f"drive.speed={speed:g}", "--set", f"output.after_arrival={STUDY_AFTER:g}", "--out",
                            str(tmp / "headless.csv"), "--no-plot", "--quiet"], capture_output=True, text=True, env=env)
        m = re.search(r"cpu ([0-9.]+) s$", r.stdout.strip().splitlines()[-1] if r.stdout.strip() else "")
        m = m or re.search(r"largest residual .* cpu ([0-9.]+) s", r.stdout)
        if r.returncode != 0 or m is None:
            raise SystemExit(f"tricontact --headless failed (exit {r.returncode}):\n{r.stdout}{r.stderr}")
        best = min(best, float(m.group(1)))
    return best


def closed_form_curve(speeds: np.ndarray) -> np.ndarray:
    """The closed form's amplification (:mod:`tricontact.sim.observables.moving_force`, Eq. 2 and 3) at the plate's
    midpoint over each whole crossing plus :data:`STUDY_AFTER` s, sampled as the scene samples it."""
    from tricontact.sim import build_model, load_scene, planned_end, sample_times
    from tricontact.sim.observables import amplification as am
    from tricontact.sim.observables import moving_force as mf
    base = load_scene("moving-load", {"output.after_arrival": STUDY_AFTER})
    model = build_model(base)
    out = []
    for v in speeds:
        sc = base.replace(**{"drive.speed": float(v)})
        end = planned_end(sc)
        t = sample_times(end.t, sc.output.dt_out)
        dx, y, forces = am.foot_plan(sc)
        x0 = sc.initial.a1_x + dx
        w = mf.crossing_response(model.basis, x0, y, forces, float(v), end.arrival, t) @ model.mid_row
        quasi = mf.quasi_static_response(model.basis, x0, y, forces, float(v), np.minimum(t, end.arrival))
        out.append(am.amplification(w, quasi @ model.mid_row))
    return np.array(out)


def plot_study(rows: list[dict], grid_rows: list[dict] | None, path: Path, heat_path: Path) -> None:
    """The light cart's amplification against speed with the closed form's curve over it (``path``), and the
    heat map of amplification over speed x cart mass (``heat_path``); matplotlib Figures, no pyplot."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm  # noqa: F401  (a log axis of masses, not of values)
    from matplotlib.figure import Figure
    fig = Figure(figsize=(8.0, 4.4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    rows = sorted(rows, key=lambda r: r["drive.speed"])
    v = np.array([r["drive.speed"] for r in rows])
    a = np.array([r["amplification:w_mid"] for r in rows])
    ax.plot(CURVE_SPEEDS, closed_form_curve(CURVE_SPEEDS), "k-", lw=1.0, label="closed form (moving forces, Eq. 2-3)")
    ax.plot(v, a, "o", ms=2.5, color="tab:orange", label=f"simulated, 10 g cart ({len(v)} speeds)")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("max |w_mid| / max |w_static,mid|")
    ax.set_title(f"moving-load: dynamic amplification over each whole crossing plus {STUDY_AFTER:g} s", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    if not grid_rows:
        return
    masses = sorted({r["cart.mass"] for r in grid_rows})
    speeds = sorted({r["drive.speed"] for r in grid_rows})
    table = np.full((len(masses), len(speeds)), np.nan)
    for r in grid_rows:
        if r["finished"]:
            table[masses.index(r["cart.mass"]), speeds.index(r["drive.speed"])] = r["amplification:w_mid"]
    fig = Figure(figsize=(8.0, 4.0))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    dv = (speeds[1] - speeds[0]) / 2 if len(speeds) > 1 else 0.5
    im = ax.imshow(table, origin="lower", aspect="auto", cmap="magma",
                   extent=(speeds[0] - dv, speeds[-1] + dv, -0.5, len(masses) - 0.5))
    ax.set_yticks(range(len(masses)), [f"{m:g}" for m in masses])
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("cart mass (kg)")
    ax.set_title("moving-load: dynamic amplification at the midpoint, speed x cart mass", fontsize=10)
    fig.colorbar(im, ax=ax, label="max |w_mid| / max |w_static,mid|")
    fig.tight_layout()
    fig.savefig(heat_path, dpi=110)


def study(args: argparse.Namespace) -> None:
    """The moving-load study: 200 speeds on ``--workers`` processes and serially, a point against the headless
    run, the speed x mass grid; prints the figures and writes the charts into ``--docs``."""
    from tricontact.sim.sweep import read_csv
    docs = Path(args.docs)
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        par = study_command(tmp / "par", args.workers, (STUDY_SPEEDS,), ("--envelope", "w_mid"))
        print(f"200 speeds, {args.workers} processes: command {par[0]:.2f} s, sweep wall {par[1]:.2f} s, "
              f"CPU of the runs {par[2]:.2f} s", flush=True)
        rows = read_csv(tmp / "par" / "sweep.csv")
        speeds = np.array([r["drive.speed"] for r in rows])
        gap = np.abs(np.array([r["amplification:w_mid"] for r in rows]) / closed_form_curve(speeds) - 1.0)
        print(f"amplification against the closed form over the {len(rows)} crossings: largest relative gap "
              f"{gap.max():.2g} (at {speeds[np.argmax(gap)]:.3g} m/s)", flush=True)
        ser = None
        if not args.no_serial:
            ser = study_command(tmp / "ser", 1, (STUDY_SPEEDS,))
            print(f"200 speeds, serial: command {ser[0]:.2f} s, sweep wall {ser[1]:.2f} s, CPU of the runs "
                  f"{ser[2]:.2f} s; ratio {ser[1] / par[1]:.2f}x (sweep wall), {ser[0] / par[0]:.2f}x (command)",
                  flush=True)
        point = next(r for r in rows if abs(r["drive.speed"] - STUDY_HEADLESS_SPEED) < 0.03)
        cpu_cli = headless_cpu(point["drive.speed"], tmp)
        print(f"the point at {point['drive.speed']:.4g} m/s: {point['cpu_seconds']:.3f} s CPU in the sweep, "
              f"{cpu_cli:.3f} s from tricontact --headless (least of {STUDY_HEADLESS_REPEAT}): "
              f"ratio {point['cpu_seconds'] / cpu_cli:.2f}", flush=True)
        grid_rows = None
        if not args.no_grid:
            g = study_command(tmp / "grid", args.workers, STUDY_GRID)
            grid_rows = read_csv(tmp / "grid" / "sweep.csv")
            print(f"{len(grid_rows)} points of speed x mass, {args.workers} processes: sweep wall {g[1]:.2f} s, "
                  f"CPU of the runs {g[2]:.2f} s, {sum(not r['finished'] for r in grid_rows)} did not finish",
                  flush=True)
        docs.mkdir(parents=True, exist_ok=True)
        plot_study(rows, grid_rows, docs / "moving-load-amplification.png", docs / "moving-load-heatmap.png")
        shutil.copy(tmp / "par" / "envelope.png", docs / "moving-load-envelope.png")
    print(f"wrote {docs / 'moving-load-amplification.png'}, {docs / 'moving-load-heatmap.png'}, "
          f"{docs / 'moving-load-envelope.png'}; 1-minute load average {load0:.2f} before, "
          f"{os.getloadavg()[0]:.2f} after")


def main(argv=None) -> None:
    """Time the sweep serially and on ``--workers`` processes; print each run and the ratio."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.sweep", description=__doc__.split("\n")[0])
    ap.add_argument("--grid", action="append", metavar="KEY=START:STOP:N",
                    help=f"a grid axis as tricontact sweep takes it (repeatable; default: {DEFAULT_GRID[0]})")
    ap.add_argument("--metric", action="append", metavar="REDUCER:CHANNEL",
                    help=f"a metric (repeatable; default: {', '.join(DEFAULT_METRICS)})")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE", help="a scene override of every point (repeatable)")
    ap.add_argument("--scene", default="paper", help="scene name or TOML path (default: %(default)s)")
    ap.add_argument("--t-end", type=float, default=DEFAULT_T_END, metavar="S",
                    help="simulated s per point (default: %(default)s)")
    ap.add_argument("--workers", type=int, default=DEFAULT_WORKERS, metavar="N",
                    help="local processes of the parallel side (default: %(default)s)")
    ap.add_argument("--repeat", type=int, default=DEFAULT_REPEAT, metavar="R",
                    help="runs of each side, alternating; the best of each is compared (default: %(default)s)")
    ap.add_argument("--study", action="store_true",
                    help="the moving-load study instead: 200 speeds (each whole crossing plus 2 s) on --workers "
                         "processes and serially, a point against tricontact --headless, the speed x mass heat map; "
                         "charts into --docs")
    ap.add_argument("--docs", default="docs", help="directory of the study's charts (default: %(default)s)")
    ap.add_argument("--no-serial", action="store_true", help="--study: skip the serial sweep")
    ap.add_argument("--no-grid", action="store_true", help="--study: skip the speed x mass grid")
    args = ap.parse_args(argv)
    if args.study:
        study(args)
        return
    best: dict[int, tuple[float, float]] = {}
    load0 = os.getloadavg()[0]
    print(f"{'workers':>7} {'run':>3} {'command s':>9} {'sweep s':>8} {'CPU of runs s':>13}")
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            for workers in (1, args.workers):
                whole, wall, cpu = run_command(args, workers, Path(tmp) / f"w{workers}-{k}")
                print(f"{workers:>7} {k + 1:>3} {whole:9.2f} {wall:8.2f} {cpu:13.2f}", flush=True)
                old = best.get(workers, (float("inf"), float("inf")))
                best[workers] = (min(old[0], whole), min(old[1], wall))
    grid = " ".join(f"--grid {g}" for g in args.grid or DEFAULT_GRID)
    s, p = best[1], best[args.workers]
    print(f"tricontact sweep --scene {args.scene} {grid} --t-end {args.t_end:g}: best of {args.repeat}, serial "
          f"(--workers 1) {s[0]:.2f} s, {args.workers} processes {p[0]:.2f} s: ratio {s[0] / p[0]:.2f}x "
          f"for the whole command, {s[1] / p[1]:.2f}x for the sweep ({s[1]:.2f} s / {p[1]:.2f} s); "
          f"1-minute load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after (other work on the cores "
          f"takes from the parallel side first)")


if __name__ == "__main__":
    main()
