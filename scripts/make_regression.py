"""Regenerate the stored regression trajectory ``tests/regression/data/paper_20s.csv``.

    python scripts/make_regression.py

Runs the paper scene for 20 s at tol 1e-13 (its global error is below 1e-13 m,
README accuracy table) and writes the CSV with a provenance header: the command,
the package version, numpy/scipy versions and the scene.
"""
from __future__ import annotations

import platform
import sys
from pathlib import Path

import numpy as np
import scipy

from tricontact.sim import __version__, build_model, load_scene, run
from tricontact.sim.io.trajectory import write_csv

#: Duration of the stored trajectory, s.
T_END = 20.0
#: Sample interval, s (coarser than the default to keep the file small).
DT_OUT = 0.5
#: Tolerance of the reference run.
TOL = 1e-13
OUT = Path(__file__).resolve().parent.parent / "tests" / "regression" / "data" / "paper_20s.csv"


def main() -> int:
    traj = run(build_model(load_scene("paper")), t_end=T_END, dt_out=DT_OUT, tol=TOL)
    traj.header = {
        "provenance": f"python scripts/make_regression.py (tricontact {__version__}, python "
                      f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__})",
        **traj.header,
    }
    write_csv(OUT, traj)
    print(f"wrote {OUT} ({len(traj.t)} samples; {traj.status})")
    return 0 if traj.finished else 1


if __name__ == "__main__":
    sys.exit(main())
