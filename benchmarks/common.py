"""Shared pieces of the benchmark scripts: error measures, budgets, tables and CSV.

Nothing here runs on import.  The scripts set single-threaded BLAS themselves,
at their very top, before anything imports numpy (see :data:`BLAS_THREAD_VARS`).
"""
from __future__ import annotations

import csv
import math
import time
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

#: Environment variables that pin BLAS/OpenMP pools to one thread (CPU times
#: are then those of one core, and two runs on the two cores do not compete).
BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
#: Contact-force columns of a trajectory (N).
FORCE_COLUMNS = tuple(f"f{p}_{c}" for p in "ABC" for c in "xyz")


def energy_drift(traj) -> float:
    """Largest |E(t) - E(0)| / E(0) over the samples of a trajectory (relative)."""
    e = traj["energy"]
    if len(e) == 0:
        return math.nan
    return float(np.max(np.abs(e - e[0])) / abs(e[0]))


def max_residual(traj) -> float:
    """Largest constraint residual over the samples, m (exact kinematics)."""
    r = traj["residual"]
    return float(np.max(r)) if len(r) else math.nan


def channel_error(traj, ref, names: Sequence[str]) -> float:
    """Largest |traj[c] - ref[c]| over the channels ``names`` at the samples both have.

    ``traj`` may be sampled on a coarser grid than ``ref`` (every k-th of its
    times, e.g. a fixed-step run sampled at its own steps); a run that stopped
    early is compared over the samples it reached.  Callers mark such runs by
    their status, and the charts leave them out.
    """
    idx = matching_samples(traj.t, ref.t)
    if len(idx) == 0:
        return math.nan
    n = len(idx)
    return float(max(np.max(np.abs(traj[c][:n] - ref[c][idx])) for c in names))


#: Two sample times closer than this are the same sample, s.
TIME_MATCH = 1e-9


def matching_samples(t: np.ndarray, t_ref: np.ndarray) -> np.ndarray:
    """Indices into ``t_ref`` of the times ``t`` (each must be one of them)."""
    idx = np.clip(np.searchsorted(t_ref, t - TIME_MATCH), 0, max(len(t_ref) - 1, 0))
    if len(t_ref) == 0 or np.any(np.abs(t_ref[idx] - t) > TIME_MATCH):
        raise ValueError("the run's sample times are not among the reference's")
    return idx


class Budget:
    """Wall-clock budget of a whole benchmark, s (``inf``: no limit).

    ``allows(estimate)`` says whether a run expected to take ``estimate`` s still
    fits; ``run_cap(cap)`` is the wall-time limit to give the next run, so that
    one run can never overshoot the budget by more than its own cap.
    """

    def __init__(self, seconds: float):
        self.seconds = float(seconds)
        self.start = time.perf_counter()

    @property
    def used(self) -> float:
        return time.perf_counter() - self.start

    @property
    def left(self) -> float:
        return self.seconds - self.used

    def allows(self, estimate: float) -> bool:
        return self.used + estimate <= self.seconds

    def run_cap(self, cap: float) -> float:
        return max(1.0, min(cap, self.left)) if math.isfinite(self.seconds) else cap


def fmt(v) -> str:
    """A table cell: floats in 3 significant digits, the rest as text."""
    if isinstance(v, (float, np.floating)):
        if math.isnan(v):
            return "-"
        return f"{v:.3g}" if v != 0 else "0"
    return str(v)


def markdown_table(head: Sequence[str], rows: Iterable[Sequence]) -> str:
    """A GitHub markdown table of ``rows`` under ``head``."""
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def write_rows(path: str | Path, head: Sequence[str], rows: Iterable[Sequence]) -> None:
    """CSV with one header line; floats written in full precision."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        for row in rows:
            w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in row])
