"""A parameter sweep on a Dask cluster: one run per grid point, the rows back as they finish.

``tricontact.sim.sweep.sweep`` maps a grid of scene values over any executor with ``submit``; a Dask client's
``get_executor(pure=False)`` is one, so the same sweep runs on a laptop's processes or on a cluster (pass
``--scheduler tcp://host:8786`` to use an existing one; without it a LocalCluster is started here). Each row
holds the point's parameters, its status and the metrics asked (``REDUCER:CHANNEL``). The command line does the
same with resuming and a progress bar: ``tricontact sweep --grid cart.mass=25:400:8 --scheduler ...``.

    python examples/06_dask_sweep.py [--quick] [--scheduler tcp://host:8786]
"""
from __future__ import annotations

import argparse

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from tricontact.sim.sweep import sweep

#: Cart masses of the full and of the quick sweep, kg.
MASSES = tuple(np.geomspace(25.0, 400.0, 8).round(1))
MASSES_QUICK = (50.0, 200.0)
#: Simulated time of each point, s.
T_END, T_QUICK = 20.0, 2.0
METRICS = ("max:fC_n", "min:fC_n", "maxabs:w_mid")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two points, short runs, an in-process cluster")
    parser.add_argument("--scheduler", help="address of an existing Dask scheduler (default: a LocalCluster)")
    parser.add_argument("--workers", type=int, default=2, help="workers of the LocalCluster (default: 2)")
    parser.add_argument("--out", default="06_dask_sweep.png", help="the chart (default: %(default)s)")
    args = parser.parse_args(argv)

    from dask.distributed import Client, LocalCluster

    cluster = None
    if args.scheduler is None:       # processes for a real sweep; threads start faster for the quick one
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=not args.quick,
                               dashboard_address=None)
    masses = MASSES_QUICK if args.quick else MASSES
    with Client(args.scheduler or cluster) as client:
        print(f"cluster: {client}")
        rows = sweep({"cart.mass": list(masses)}, client.get_executor(pure=False), scene="paper",
                     t_end=T_QUICK if args.quick else T_END, metrics=METRICS)
    if cluster is not None:
        cluster.close()

    for row in rows:
        print(f"cart.mass {row['cart.mass']:7.1f} kg: " + ", ".join(f"{m} {row[m]:.4g}" for m in METRICS)
              + f"  ({row['status'].split(' (')[0]})")
    fig = Figure(figsize=(7, 4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    mass = [row["cart.mass"] for row in rows]
    ax.semilogx(mass, [row["max:fC_n"] for row in rows], "o-", label="largest (compression)")
    ax.semilogx(mass, [row["min:fC_n"] for row in rows], "s--", label="smallest (< 0: tension)")
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("cart mass (kg)")
    ax.set_ylabel("normal force at foot C (N)")
    ax.set_title("Paper scene: the contact force at C against the cart's mass (one run per point)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.subplots_adjust(bottom=0.13)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
