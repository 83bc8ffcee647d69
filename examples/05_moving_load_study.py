"""A moving-load study: how much a load crossing the plate deflects it, against its speed, light and heavy.

The shipped ``moving-load`` scene drives a cart carrying 10 N across the paper's plate at a prescribed speed
from a static start. For each speed the script runs the whole crossing and takes the dynamic amplification:
the largest midpoint deflection over the largest static one along the travel (static starts, ``initial.static``,
at stations around the centre, each a run of zero length). A light cart is a moving force, whose closed form the
docs' moving-load page derives; a heavy one (100 kg) is a moving mass, which the closed form does not cover.
``solver.accuracy`` lets ``auto`` pick the fast trigonometric step for the error asked.

    python examples/05_moving_load_study.py [--quick]
"""
from __future__ import annotations

import argparse

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tricontact.sim import build_model, load_scene, run

#: Travel of contact A1, m (from the scene's start at x = 0.5 m to x = 20.5 m).
TRAVEL = 20.0
#: Speeds of the full and of the quick study, m/s.
SPEEDS = np.linspace(0.5, 5.0, 10)
SPEEDS_QUICK = (1.0, 4.0)
#: Plate modes of the quick study (the scene keeps 100; 15 closes a pair of equal frequencies).
MODES_QUICK = 15
#: Global error asked of each run, m (the deflections are millimetres).
ACCURACY = 1e-6
#: Stations of A1 of the static starts, m: the load's static peak lies where the feet straddle the centre.
STATIONS = np.linspace(8.0, 14.0, 13)
#: Cart masses compared, kg: the scene's light cart and a heavy one.
MASSES = (0.01, 100.0)


def largest_w_mid(overrides: dict) -> float:
    """max |w_mid| (m) of one run of the moving-load scene with ``overrides``."""
    traj = run(build_model(load_scene("moving-load", {"solver.accuracy": ACCURACY, **overrides})))
    return float(np.max(np.abs(traj["w_mid"])))


def static_peak(modes: dict) -> float:
    """The largest static midpoint deflection (m) under the load along the travel."""
    return max(largest_w_mid({"initial.a1_x": x, "output.t_end": 0.0, **modes}) for x in STATIONS)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"two speeds on {MODES_QUICK} modes")
    parser.add_argument("--out", default="05_moving_load_study.png", help="the chart (default: %(default)s)")
    args = parser.parse_args(argv)

    speeds = SPEEDS_QUICK if args.quick else SPEEDS
    modes = {"plate.modes": MODES_QUICK} if args.quick else {}
    peak = static_peak(modes)
    print(f"static peak of |w_mid|: {peak * 1e3:.3f} mm")
    fig = Figure(figsize=(7, 4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for mass in MASSES:
        amp = [largest_w_mid({"drive.speed": v, "output.t_end": TRAVEL / v, "cart.mass": mass,
                              "cart.inertia": [mass] * 3, **modes}) / peak for v in speeds]
        for v, a in zip(speeds, amp):
            print(f"cart {mass:g} kg at {v:.2f} m/s: amplification {a:.3f}")
        ax.plot(speeds, amp, "o-", label=f"cart {mass:g} kg")
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("max |w_mid| / static peak")
    ax.set_title("A 10 N load crossing the paper's plate: dynamic amplification", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
