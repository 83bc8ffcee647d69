"""Parameter sweeps: a grid of scene values mapped over any ``concurrent.futures``-style executor.

A grid is a dict of dotted scene keys (as ``--set`` takes them) to lists of values,
e.g. ``{"cart.mass": [50, 100], "plate.youngs_modulus": [6.9e10, 1e11],
"initial.eta1": [-10, -20]}``; its points are the Cartesian product, in the order
the keys are given (the last key varies fastest).  Each point is one headless run
(:func:`run_point`, a module-level function so that it pickles to other processes
or to Dask workers) that returns a summary row, never raises: a point whose scene
is refused or whose run had to stop says so in ``finished`` and ``status``.

The executor is anything with ``submit(fn, *args) -> future`` and ``future.result()``:
``concurrent.futures.ProcessPoolExecutor`` (the default, :data:`DEFAULT_WORKERS`
processes), ``ThreadPoolExecutor``, or a Dask ``Client.get_executor()``.
"""
from __future__ import annotations

import csv
import functools
import itertools
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

#: Worker processes of the default executor.
DEFAULT_WORKERS = 2
#: Simulated time of each point when the caller gives none, s.
DEFAULT_T_END = 10.0

#: Summary columns of a row after the parameters, in order (units in :func:`run_point`).
SUMMARY_COLUMNS = ("finished", "status", "t_reached", "energy_drift", "max_residual", "peak_fA", "peak_fB",
                   "peak_fC", "X_min", "X_max", "steps", "cpu_seconds")


def grid_points(grid: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """The Cartesian product of a grid as a list of ``{key: value}`` dicts (last key fastest)."""
    keys = list(grid)
    for k in keys:
        if isinstance(grid[k], (str, bytes)) or not len(grid[k]):
            raise ValueError(f"sweep grid {k!r} = {grid[k]!r}: must be a non-empty list of values")
    return [dict(zip(keys, combo)) for combo in itertools.product(*(list(grid[k]) for k in keys))]


def run_point(params: Mapping[str, Any], scene: str = "paper", t_end: float = DEFAULT_T_END,
              dt_out: float | None = None, tol: float | None = None) -> dict[str, Any]:
    """One headless run of ``scene`` with ``params`` set; its summary row.

    Row: the parameters, then ``finished`` (bool), ``status`` (str), ``t_reached`` (s),
    ``energy_drift`` (largest |E - E0| / E0 over the samples), ``max_residual`` (m,
    largest constraint residual over the samples), ``peak_fA/B/C`` (N, largest
    magnitude of each contact force), ``X_min``, ``X_max`` (m, range of the cart's
    mass-centre x), ``steps`` and ``cpu_seconds`` (the run's CPU, s).
    """
    from .model import build_model
    from .runner import run
    from .scenes.scene import load_scene
    from .core.errors import TricontactError
    row: dict[str, Any] = dict(params)
    cpu0 = time.process_time()
    try:
        sc = load_scene(scene).replace(**dict(params))
        traj = run(build_model(sc), t_end, dt_out=dt_out, tol=tol)
    except TricontactError as exc:
        row.update({c: math.nan for c in SUMMARY_COLUMNS})
        row.update(finished=False, status=f"refused: {exc}", steps=0,
                   cpu_seconds=time.process_time() - cpu0)
        return row
    e = traj["energy"]
    forces = {p: np.linalg.norm(np.column_stack([traj[f"f{p}_{c}"] for c in "xyz"]), axis=1) for p in "ABC"}
    empty = len(e) == 0
    row.update(
        finished=bool(traj.finished),
        status=traj.status,
        t_reached=float(traj.t[-1]) if not empty else 0.0,
        energy_drift=math.nan if empty else float(np.max(np.abs(e - e[0])) / abs(e[0])),
        max_residual=math.nan if empty else float(np.max(traj["residual"])),
        **{f"peak_f{p}": (math.nan if empty else float(forces[p].max())) for p in "ABC"},
        X_min=math.nan if empty else float(traj["X"].min()),
        X_max=math.nan if empty else float(traj["X"].max()),
        steps=int(traj.stepper.nsteps),
        cpu_seconds=float(traj.cpu_seconds),
    )
    return row


def sweep(grid: Mapping[str, Sequence[Any]], executor=None, scene: str = "paper",
          t_end: float = DEFAULT_T_END, dt_out: float | None = None, tol: float | None = None,
          max_workers: int = DEFAULT_WORKERS) -> list[dict[str, Any]]:
    """Run every point of ``grid`` on ``executor``; the rows in grid order.

    ``executor`` None makes (and shuts down) a ``ProcessPoolExecutor(max_workers)``.
    The scene's values are checked by each point (a refused point is a row saying why).
    """
    points = grid_points(grid)
    fn = functools.partial(run_point, scene=scene, t_end=t_end, dt_out=dt_out, tol=tol)
    own = executor is None
    if own:
        executor = ProcessPoolExecutor(max_workers=max_workers)
    try:
        futures = [executor.submit(fn, p) for p in points]
        return [f.result() for f in futures]
    finally:
        if own:
            executor.shutdown()


def columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """Column names of a table: every parameter key in first-seen order, then :data:`SUMMARY_COLUMNS`."""
    names: list[str] = []
    for r in rows:
        for k in r:
            if k not in names and k not in SUMMARY_COLUMNS:
                names.append(k)
    return names + list(SUMMARY_COLUMNS)


def write_csv(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Write a sweep table as CSV (one header line, one line per point); returns the path."""
    path = Path(path)
    names = columns(rows)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=names)
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return path


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read a table written by :func:`write_csv` (numbers back as float/int, ``finished`` as bool)."""
    out = []
    with Path(path).open(newline="") as fh:
        for r in csv.DictReader(fh):
            row: dict[str, Any] = {}
            for k, v in r.items():
                if k == "finished":
                    row[k] = v == "True"
                elif k == "status":
                    row[k] = v
                else:
                    try:
                        row[k] = int(v)
                    except ValueError:
                        try:
                            row[k] = float(v)
                        except ValueError:
                            row[k] = v
            out.append(row)
    return out
