"""A flexible cart: the paper's cart on three flexible legs, against the rigid cart it becomes when stiff.

The shipped ``paper-flexible-cart`` scene keeps the paper's plate and cart but gives the cart three cantilever
legs (Euler-Bernoulli, lumped masses), nine leg modes ``zeta1..zeta9`` in the cart's mean axes. The script runs it
beside the rigid ``paper`` scene and draws how far the flexible cart's mass centre and the contact force at C move
from the rigid one's, and the leg modes' amplitudes. ``--stiffen K`` multiplies the legs' stiffnesses by K: the
difference falls as 1/K, as a quasi-static deflection should.

    python examples/07_flexible_cart.py [--quick] [--stiffen 100]
"""
from __future__ import annotations

import argparse

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tricontact.sim import build_model, load_scene, run

#: Simulated time of the full and of the quick run, s.
T_END, T_QUICK = 40.0, 4.0
#: Global error asked of both runs, m (auto then runs the fast trigonometric steps).
ACCURACY = 1e-8


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"run {T_QUICK:g} s instead of {T_END:g} s")
    parser.add_argument("--stiffen", type=float, default=1.0, help="factor on the legs' EI and EA (default: 1)")
    parser.add_argument("--out", default="07_flexible_cart.png", help="the figure (default: %(default)s)")
    args = parser.parse_args(argv)

    flexible = load_scene("paper-flexible-cart")
    flexible = flexible.replace(**{"solver.accuracy": ACCURACY,
                                   "cart.leg_bending_stiffness": flexible.cart.leg_bending_stiffness * args.stiffen,
                                   "cart.leg_axial_stiffness": flexible.cart.leg_axial_stiffness * args.stiffen})
    rigid = load_scene("paper", {"solver.accuracy": ACCURACY})
    t_end = T_QUICK if args.quick else T_END
    flex, rig = (run(build_model(s), t_end=t_end) for s in (flexible, rigid))
    print(f"flexible: {flex.status}\nrigid:    {rig.status}")
    dx = flex["X"] - rig["X"]
    dfc = flex["fC_n"] - rig["fC_n"]
    zeta = np.column_stack([flex[f"zeta{k}"] for k in range(1, flexible.cart.modes + 1)])
    print(f"max |X_flexible - X_rigid| = {np.abs(dx).max():.2e} m, max |dfC_n| = {np.abs(dfc).max():.3f} N")
    print(f"largest leg-mode amplitude {np.abs(zeta).max():.3g} sqrt(kg) m (zeta{np.abs(zeta).max(0).argmax() + 1})")

    fig = Figure(figsize=(10, 3.5))
    FigureCanvasAgg(fig)
    ax_x, ax_f, ax_z = fig.subplots(1, 3)
    ax_x.plot(flex.t, dx * 1e3)
    ax_x.set_title("a) X: flexible - rigid (mm)", loc="left", fontsize=10)
    ax_f.plot(flex.t, dfc)
    ax_f.set_title("b) normal force at C: flexible - rigid (N)", loc="left", fontsize=10)
    for k in range(zeta.shape[1]):
        ax_z.plot(flex.t, zeta[:, k], lw=0.8)
    ax_z.set_title("c) leg modes zeta1..9 (sqrt(kg) m)", loc="left", fontsize=10)
    for ax in (ax_x, ax_f, ax_z):
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.15, wspace=0.3)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
