"""Where ``trig`` meets its numerical resonances: long runs at many modes against the step.

``python -m benchmarks.trig_resonance [--modes 100,256,1024] [--steps-per-second 160,110,80,64,56,40,20,10,5]
[--t-end 300] [--filter none|average]`` runs the paper scene (high modes unexcited) with ``trig`` at dt = 1/k s for each k and
prints, per mode count and step, h Omega_max / pi, how the run ended and the largest relative energy
error.  Trigonometric methods can gain energy where h Omega_k of some mode lies near a multiple of pi
(Hairer, Lubich and Wanner, *Geometric Numerical Integration*, Sec. XIII.4); with h Omega_max < pi no
mode can.  Samples every second (a step end for these dt), the numba kernel where installed.
Figures only; ``tests/physics/test_trig.py`` asserts one failing and one safe setting.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from benchmarks.speed import build


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.trig_resonance", description=__doc__.split("\n")[0])
    ap.add_argument("--modes", default="100,256,1024", help="mode counts (default: %(default)s)")
    ap.add_argument("--steps-per-second", default="160,110,80,64,56,40,20,10,5",
                    help="steps per simulated second k, dt = 1/k s (default: %(default)s)")
    ap.add_argument("--t-end", type=float, default=300.0, help="simulated time per run, s (default: %(default)s)")
    ap.add_argument("--filter", default="none", help="solver.trig_filter: none or average (default: %(default)s)")
    args = ap.parse_args(argv)
    from tricontact.sim import run
    kernel = "numba"
    print(f"trig, paper scene, {args.t_end:g} s per run, {kernel} kernel, filter {args.filter}: "
          "relative energy error against the step")
    print(f"{'NM':>5} {'dt (s)':>9} {'h Om_max/pi':>12} {'max |E/E0 - 1|':>15} {'CPU s':>7}  status")
    for nm in (int(m) for m in args.modes.split(",")):
        model = build(nm, **{"solver.trig_filter": args.filter})
        top = float(model.basis.frequencies.max())
        for k in (int(s) for s in args.steps_per_second.split(",")):
            dt = 1.0 / k
            t0 = time.process_time()
            tr = run(model, args.t_end, dt_out=1.0, method="trig", dt=dt, formulation="inertial",
                     stabilization="none", kernel=kernel)
            e = tr["energy"]
            print(f"{nm:5d} {dt:9.5f} {dt * top / math.pi:12.2f} {np.abs(e / e[0] - 1).max():15.2e} "
                  f"{time.process_time() - t0:7.2f}  {tr.status.split(' (')[0]}", flush=True)


if __name__ == "__main__":
    main()
