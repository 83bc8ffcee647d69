"""Three independent formulations of the same model agree to rounding.

The paper's approach 1 (``eliminated``: the contact coordinates eliminated, five constraints kept), approach 2
(``augmented``: xi as massless coordinates, nine constraints) and the ``inertial`` formulation (the cart a free
rigid body with a quaternion, sharing nothing with the hinge chain but the modal basis) run the paper scene at a
tight tolerance; the script prints and draws their largest differences so far in X and w_mid. This is how the project
tests itself: a formulation against another, not against a stored number.

    python examples/02_formulations_agree.py [--quick]
"""
from __future__ import annotations

import argparse

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tricontact.sim import build_model, load_scene, run

#: The integrator's tolerance: tight, so that what is left is the formulations' difference.
TOL = 1e-11
#: Simulated time of the full and of the quick run, s.
T_END, T_QUICK = 20.0, 2.0
FORMULATIONS = ("eliminated", "augmented", "inertial")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"run {T_QUICK:g} s instead of {T_END:g} s")
    parser.add_argument("--out", default="02_formulations_agree.png", help="the figure (default: %(default)s)")
    args = parser.parse_args(argv)

    t_end = T_QUICK if args.quick else T_END
    runs = {}
    for formulation in FORMULATIONS:
        scene = load_scene("paper", {"solver.method": "dop853", "solver.formulation": formulation,
                                     "solver.stabilization": "none", "solver.tol": TOL})
        runs[formulation] = run(build_model(scene), t_end=t_end)
        print(f"{formulation:10s} {runs[formulation].status}")

    ref = runs["eliminated"]
    fig = Figure(figsize=(8, 4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for formulation in FORMULATIONS[1:]:
        for channel, style in (("X", "-"), ("w_mid", "--")):
            diff = np.maximum.accumulate(np.abs(runs[formulation][channel] - ref[channel]))   # largest so far
            print(f"max |{channel}({formulation}) - {channel}(eliminated)| = {diff[-1]:.1e} m")
            ax.semilogy(ref.t, np.maximum(diff, 1e-17), style, label=f"{channel}: {formulation} - eliminated")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("largest difference so far (m)")
    ax.set_title(f"Three formulations of the paper scene, DOP853 at tol {TOL:g}", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
