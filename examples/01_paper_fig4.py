"""The paper's Fig. 4 in a few lines: load the shipped scene, build its model, run it, draw the panels.

Shows the three steps of every run -- a scene (frozen data), a model built once from it, and a run that samples
the output channels into a Trajectory -- and what a trajectory holds: its channels by name, its status and the
provenance header that a CSV keeps.

    python examples/01_paper_fig4.py                 # 100 s, as in the paper
    python examples/01_paper_fig4.py --quick         # 10 s
"""
from __future__ import annotations

import argparse

import numpy as np

from tricontact.sim import build_model, load_scene, plot_fig4, run, write_csv

#: Simulated time of the full and of the quick run, s.
T_END, T_QUICK = 100.0, 10.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"run {T_QUICK:g} s instead of {T_END:g} s")
    parser.add_argument("--out", default="01_paper_fig4.png", help="the Fig. 4 PNG (default: %(default)s)")
    parser.add_argument("--csv", help="also write the trajectory as CSV here")
    args = parser.parse_args(argv)

    scene = load_scene("paper")                     # the paper's numbers, exactly (sim/scenes/paper.toml)
    model = build_model(scene)                      # modal basis and tables, built once
    traj = run(model, t_end=T_QUICK if args.quick else T_END)

    energy = traj["energy"]
    print(traj.status)
    print(f"channels: {', '.join(traj.names[:12])}, ...")
    print(f"X: {traj['X'][0]:.4f} -> {traj['X'][-1]:.4f} m; w_mid(0) = {traj['w_mid'][0]:.7f} m")
    print(f"roll(0) = {np.degrees(traj['roll'][0]):+.2f} deg, pitch(0) = {np.degrees(traj['pitch'][0]):+.2f} deg")
    print(f"energy {energy[0]:.4f} J, drift {np.max(np.abs(energy - energy[0])) / energy[0]:.1e} (relative)")
    print(f"largest constraint residual {traj['residual'].max():.1e} m")
    print(f"method: {traj.header['method']}")
    if args.csv:
        write_csv(args.csv, traj)
    plot_fig4(traj, args.out, title=scene.description)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
