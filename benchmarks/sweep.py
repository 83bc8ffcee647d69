"""A parameter sweep of the paper scene on local processes or a Dask cluster, as a CSV and a summary plot.

``python -m benchmarks.sweep [--set KEY=V1,V2,...]... [--t-end S] [--workers N] [--dask tcp://host:port] [--out DIR]``

Without ``--set`` the grid is :data:`DEFAULT_GRID` (cart mass x plate stiffness x
initial amplitude).  The points run through :func:`tricontact.sim.sweep.sweep` on a
``ProcessPoolExecutor`` (``--workers``), or, with ``--dask``, on the Dask scheduler at
that address (``dask.distributed`` is imported only then: an optional extra).
Writes ``DIR/sweep.csv`` and ``DIR/sweep.png`` (peak contact force at C and the range of
X against the first key, one line per combination of the others) and prints the table.
"""
from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

#: The default grid: cart mass (kg) x Young's modulus (Pa) x initial amplitude of mode 1 (sqrt(kg) m).
DEFAULT_GRID = {
    "cart.mass": [50.0, 100.0, 200.0],
    "plate.youngs_modulus": [3.45e10, 6.9e10, 1.38e11],
    "initial.eta1": [-10.0, -20.0],
}
#: Simulated seconds per point by default.
DEFAULT_T_END = 20.0


def parse_set(items) -> dict:
    """``KEY=V1,V2,...`` strings to a grid dict (values as float where they parse)."""
    grid = {}
    for item in items:
        key, _, values = item.partition("=")
        if not key or not values:
            raise SystemExit(f"--set {item!r}: expected KEY=V1,V2,...")
        vals = []
        for v in values.split(","):
            try:
                vals.append(float(v))
            except ValueError:
                vals.append(v)
        grid[key.strip()] = vals
    return grid


def plot(rows, grid: dict, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    keys = list(grid)
    first, rest = keys[0], keys[1:]
    groups: dict = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in rest), []).append(r)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for label, rs in groups.items():
        rs = [r for r in rs if r["finished"]]
        if not rs:
            continue
        x = [r[first] for r in rs]
        name = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in zip(rest, label))
        a1.plot(x, [r["peak_fC"] for r in rs], "o-", label=name or None)
        a2.plot(x, [r["X_max"] - r["X_min"] for r in rs], "o-", label=name or None)
    a1.set_xlabel(first)
    a1.set_ylabel("peak |f_C| (N)")
    a2.set_xlabel(first)
    a2.set_ylabel("range of X (m)")
    if rest:
        a1.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> None:
    """Run the sweep, write the CSV and the plot, print the table."""
    from tricontact.sim.sweep import sweep, write_csv
    ap = argparse.ArgumentParser(prog="python -m benchmarks.sweep", description=__doc__.split("\n")[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2,...",
                    help="one grid axis (repeatable); default: cart.mass x plate.youngs_modulus x initial.eta1")
    ap.add_argument("--scene", default="paper", help="scene name or TOML path (default: %(default)s)")
    ap.add_argument("--t-end", type=float, default=DEFAULT_T_END, help="simulated s per point (default: %(default)s)")
    ap.add_argument("--tol", type=float, default=None, help="solver tol (default: the scene's)")
    ap.add_argument("--workers", type=int, default=2, help="local worker processes (default: %(default)s)")
    ap.add_argument("--dask", metavar="tcp://HOST:PORT", default=None,
                    help="run on the Dask scheduler at this address (needs dask.distributed)")
    ap.add_argument("--out", type=Path, default=Path("."), help="directory of sweep.csv and sweep.png")
    args = ap.parse_args(argv)
    grid = parse_set(args.set) if args.set else DEFAULT_GRID
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if args.dask:
        try:
            from distributed import Client
        except ImportError:
            raise SystemExit("--dask needs dask.distributed: pip install 'dask[distributed]'") from None
        with Client(args.dask) as client:
            where = f"Dask at {args.dask}"
            rows = sweep(grid, executor=client.get_executor(), scene=args.scene, t_end=args.t_end, tol=args.tol)
    else:
        where = f"{args.workers} local processes"
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            rows = sweep(grid, executor=ex, scene=args.scene, t_end=args.t_end, tol=args.tol)
    wall = time.perf_counter() - t0
    csv_path = write_csv(rows, args.out / "sweep.csv")
    png = plot(rows, grid, args.out / "sweep.png")
    keys = list(grid)
    print(" ".join(f"{k:>20}" for k in keys) + f" {'ok':>3} {'drift':>9} {'residual':>9} {'peak fC N':>10} "
          f"{'X range m':>10} {'cpu s':>7}")
    for r in rows:
        print(" ".join(f"{r[k]:>20g}" if isinstance(r[k], float) else f"{r[k]:>20}" for k in keys)
              + f" {'yes' if r['finished'] else 'NO':>3} {r['energy_drift']:9.2e} {r['max_residual']:9.2e} "
              f"{r['peak_fC']:10.4g} {r['X_max'] - r['X_min']:10.4g} {r['cpu_seconds']:7.2f}")
    cpu = sum(r["cpu_seconds"] for r in rows)
    print(f"{len(rows)} points of {args.t_end:g} s on {where}: wall {wall:.1f} s, CPU of the runs {cpu:.1f} s "
          f"(speed-up {cpu / wall:.2f}x); {csv_path}, {png}")


if __name__ == "__main__":
    main()
