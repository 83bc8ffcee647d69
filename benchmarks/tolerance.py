"""Global error of the default method against its tolerance, on the paper scene.

    python -m benchmarks.tolerance [--t-end 100] [--tols 1e-4,1e-6,...] [--out DIR]

For each ``--tol`` it runs the paper scene and prints the largest difference over
the run from a reference at tol 1e-13 (X, w_mid in m; roll, pitch in rad), the
relative energy drift, the largest constraint residual, accepted steps, RHS
evaluations and CPU seconds *relative to the reference run in the same process*
(machines here are shared; absolute seconds are printed only for orientation).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from tricontact.sim import build_model, load_scene, run

#: Tolerance of the reference run.
REFERENCE_TOL = 1e-13
DEFAULT_TOLS = "1e-4,1e-5,1e-6,1e-7,1e-8,1e-9,1e-10,1e-11,1e-12"
CHANNELS = ("X", "w_mid", "roll", "pitch")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--t-end", type=float, default=100.0, help="simulated seconds per run (default 100)")
    p.add_argument("--tols", default=DEFAULT_TOLS, help="comma-separated tolerances")
    p.add_argument("--scene", default="paper", help="scene name or TOML path")
    p.add_argument("--out", help="directory for tolerance.csv (optional)")
    args = p.parse_args(argv)
    model = build_model(load_scene(args.scene))
    ref = run(model, t_end=args.t_end, tol=REFERENCE_TOL)
    print(f"reference: tol {REFERENCE_TOL:g}, {ref.status}")
    head = ["tol", *(f"err_{c}" for c in CHANNELS), "energy_drift", "max_residual", "steps", "nfev",
            "cpu_s", "cpu_vs_ref"]
    rows = []
    print(" ".join(f"{h:>12}" for h in head))
    for tol in (float(t) for t in args.tols.split(",")):
        tr = run(model, t_end=args.t_end, tol=tol)
        e = tr["energy"]
        errs = [np.max(np.abs(tr[c] - ref[c])) for c in CHANNELS]
        row = [tol, *errs, np.max(np.abs(e - e[0])) / e[0], np.max(tr["residual"]), tr.stepper.nsteps,
               tr.stepper.nfev, tr.cpu_seconds, tr.cpu_seconds / ref.cpu_seconds]
        rows.append(row)
        print(" ".join(f"{v:12.3g}" for v in row) + ("" if tr.finished else f"  ({tr.status})"))
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        np.savetxt(out / "tolerance.csv", np.array(rows), delimiter=",", header=",".join(head), comments="")
        print(f"wrote {out / 'tolerance.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
