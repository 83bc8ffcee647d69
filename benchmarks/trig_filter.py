"""Position filters against trig's numerical resonances: the candidates, and the one built.

``python -m benchmarks.trig_filter [--modes 1024] [--dt 0.05] [--t-end 100]`` runs ``trig`` on the
paper scene with the contact constraints seen through filtered mode shapes, ``psi_k -> phi(h Omega_k)
psi_k`` (the mollified impulse method's idea, B. Garcia-Archilla, J. M. Sanz-Serna and R. D. Skeel,
SIAM J. Sci. Comput. 20, 930-963, 1999: the feet see the averaged plate), for ``phi = 1`` (trig as
built), ``sinc(xi/2)`` (zero at every h Omega = 2 pi k), ``sinc(xi)``, and ``average`` (1 below
h Omega = pi, sinc(xi/2) from there: :func:`tricontact.sim.integrators.trig.mode_filter`, ``solver.trig_filter =
"average"``, the modes that cannot resonate left exact), and prints the energy error
and the errors in X and w_mid against the same run at a step with h Omega_max < pi (no resonance:
``python -m benchmarks.trig_resonance``).  The filtered constraint is a different (conservative)
model: its feet sit on the filtered plate, an O((h Omega)^2) change for the low modes.  Figures only.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from benchmarks.speed import build
from tricontact.sim.integrators.trig import mode_filter

FILTERS = {"none": lambda xi: np.ones_like(xi), "sinc(xi/2)": lambda xi: np.sinc(xi / (2 * np.pi)),
           "sinc(xi)": lambda xi: np.sinc(xi / np.pi),
           # built: solver.trig_filter = "average" (sinc(xi/2) from pi on; the resolved modes exact)
           "average": lambda xi: mode_filter("average", xi)}


def filtered_run(model, dt: float, t_end: float, phi) -> tuple[np.ndarray, str, float]:
    """(rows every 1 s, status, CPU s) of trig with the solver's mode shapes at the feet scaled by phi(dt Omega)."""
    from tricontact.sim.runner import Simulation, sample_times
    sim = Simulation(model, t_end, method="trig", dt=dt, formulation="inertial", stabilization="none")
    core = sim.stepper._solver.core
    core.amp = core.amp * phi(dt * core.Omega)          # read by the kernel's constants at the first batch; the
    #                                                     output channels keep the plate's own shapes
    t0 = time.process_time()
    rows = [sim.output_rows(tb, y) for tb, y in sim.sample_blocks(sample_times(t_end, 1.0))]
    return np.concatenate(rows), sim.stepper.status, time.process_time() - t0


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.trig_filter", description=__doc__.split("\n")[0])
    ap.add_argument("--modes", type=int, default=1024)
    ap.add_argument("--dt", type=float, default=0.05)
    ap.add_argument("--t-end", type=float, default=100.0)
    args = ap.parse_args(argv)
    from tricontact.sim import run
    from tricontact.sim.observables.channels import channel_names
    model = build(args.modes)
    names = channel_names(model)
    col = {k: names.index(k) for k in ("X", "w_mid", "energy", "residual")}
    top = float(model.basis.frequencies.max())
    safe = math.pi / top / 1.05
    ref = run(model, args.t_end, dt_out=1.0, method="trig", dt=1.0 / math.ceil(1.0 / safe),
              formulation="inertial", stabilization="none")
    print(f"trig, {args.modes} modes, dt {args.dt:g} s (h Omega_max = {args.dt * top / math.pi:.2f} pi), "
          f"{args.t_end:g} s; reference: trig at dt 1/{math.ceil(1.0 / safe)} s (h Omega_max < pi)")
    print(f"{'filter':>11} {'status':>9} {'max |E/E0-1|':>13} {'X err (m)':>10} {'w_mid err':>10} "
          f"{'residual':>9} {'CPU s':>6}")
    for name, phi in FILTERS.items():
        rows, status, cpu = filtered_run(model, args.dt, args.t_end, phi)
        n = len(rows)
        e = rows[:, col["energy"]]
        ex = np.abs(rows[:, col["X"]] - ref["X"][:n]).max()
        ew = np.abs(rows[:, col["w_mid"]] - ref["w_mid"][:n]).max()
        print(f"{name:>11} {status:>9} {np.abs(e / e[0] - 1).max():13.2e} {ex:10.2e} {ew:10.2e} "
              f"{rows[:, col['residual']].max():9.1e} {cpu:6.1f}  (to t = {rows[-1, 0]:g} s)", flush=True)


if __name__ == "__main__":
    main()
