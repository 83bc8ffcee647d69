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
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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
    env = dict(os.environ, **{v: "1" for v in BLAS_THREAD_VARS})
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    whole = time.perf_counter() - t0
    m = SUMMARY.search(r.stdout)
    if r.returncode != 0 or m is None:
        raise SystemExit(f"tricontact sweep failed (exit {r.returncode}):\n{r.stdout}{r.stderr}")
    return whole, float(m.group(2)), float(m.group(3))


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
    args = ap.parse_args(argv)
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
