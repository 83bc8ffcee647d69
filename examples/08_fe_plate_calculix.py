"""Your own FE model: the paper's scene on a CalculiX plate's modes, against the analytic plate.

``examples/fe_plate_calculix/`` holds the paper's plate as a CalculiX deck (``plate.inp``: 16 x 16 S8R shells,
simply supported, a ``*FREQUENCY`` step) and a scene that reads its result (``plate.basis = "file"``). The script
runs ``ccx plate`` where ``plate.frd`` is missing, then the paper's Section V scene on the file's modes and on the
analytic plate with E scaled to the file's Omega_11; it prints both frequencies and draws X and w_mid on both.

    python examples/08_fe_plate_calculix.py [--quick] [--work DIR]
"""
from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.bodies.mesh_files import run_calculix

DECK = Path(__file__).resolve().parent / "fe_plate_calculix"
#: What the script needs beyond the Python packages (Debian: apt-get install calculix-ccx).
REQUIRES = ("ccx",)
#: Simulated time of the full and of the quick run, s.
T_END, T_QUICK = 20.0, 2.0


def make_modes(work: Path) -> Path:
    """``plate.frd`` in ``work``, from ``ccx plate`` on the example's deck where it is not there yet."""
    frd = work / "plate.frd"
    if not frd.exists():
        work.mkdir(parents=True, exist_ok=True)
        if work.resolve() != DECK:
            shutil.copy(DECK / "plate.inp", work / "plate.inp")
        run_calculix(work / "plate.inp")
    return frd


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"run {T_QUICK:g} s instead of {T_END:g} s")
    parser.add_argument("--work", type=Path, default=DECK, help="where ccx runs (default: the deck's folder)")
    parser.add_argument("--out", default="08_fe_plate_calculix.png", help="the figure (default: %(default)s)")
    args = parser.parse_args(argv)
    t_end = T_QUICK if args.quick else T_END
    fe = build_model(load_scene(DECK / "scene.toml", {"plate.mode_file": str(make_modes(args.work)),
                                                      "output.t_end": t_end}))
    analytic = build_model(fe.scene.replace(**{"plate.basis": "analytic", "plate.mode_file": ""}))
    scale = (fe.basis.frequencies[0] / analytic.basis.frequencies[0]) ** 2       # Omega ~ sqrt(E)
    analytic = build_model(analytic.scene.replace(**{"plate.youngs_modulus": fe.scene.plate.youngs_modulus * scale}))
    print("mode  Omega CalculiX (rad/s)  Omega analytic, E scaled (rad/s)")
    for i, (a, b) in enumerate(zip(fe.basis.frequencies, analytic.basis.frequencies)):
        print(f"{i + 1:4d}  {a:22.7f}  {b:22.7f}")

    a, b = run(fe), run(analytic)
    print(f"CalculiX: {a.status}\nanalytic: {b.status}")
    fig = Figure(figsize=(10, 3.5))
    axes = FigureCanvasAgg(fig).figure.subplots(1, 3)
    for ax, name in zip(axes[:2], ("X", "w_mid")):
        ax.plot(a.t, a[name], label="CalculiX S8R")
        ax.plot(b.t, b[name], "--", label="analytic, E scaled")
        ax.set_title(f"{name} (m)", loc="left", fontsize=10)
        axes[2].plot(a.t, (a[name] - b[name]) * 1e3, label=name)
        print(f"max |{name}(CalculiX) - {name}(analytic)| = {np.abs(a[name] - b[name]).max():.3g} m")
    axes[2].set_title("CalculiX - analytic (mm)", loc="left", fontsize=10)
    for ax in axes:
        ax.legend(fontsize=8)
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.15, wspace=0.3)
    fig.savefig(args.out, dpi=100)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
