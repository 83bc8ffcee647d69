"""The paper's scene on modes from CalculiX, against the analytic plate (docs/fe-import.md).

Runs ``ccx plate`` when ``plate.frd`` is missing, reads the modes through ``plate.basis = "file"``
(scene.toml), and runs the paper's Section V scene on them and on the analytic plate whose E is
scaled so that its Omega_11 is the file's.  Prints the frequencies and the largest differences of
the cart's X and the plate's midpoint deflection w_mid.

    cd examples/fe_plate_calculix && python run.py [--t-end 20]
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path

import numpy as np

from tricontact.sim import build_model, load_scene, run

HERE = Path(__file__).resolve().parent


def make_modes(folder: Path) -> Path:
    """``plate.frd`` beside the deck, from CalculiX when it is not there yet."""
    frd = folder / "plate.frd"
    if not frd.exists():
        ccx = shutil.which("ccx")
        if ccx is None:
            raise SystemExit("ccx (CalculiX) is not on PATH: apt-get install calculix-ccx")
        subprocess.run([ccx, "plate"], cwd=folder, check=True, capture_output=True)
    return frd


def main() -> None:
    """Run the scene on the CalculiX modes and on the analytic plate; print how far they differ."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=20.0, help="simulated time, s (default 20)")
    args = parser.parse_args()
    frd = make_modes(HERE)
    scene = load_scene(HERE / "scene.toml", {"plate.mode_file": str(frd), "output.t_end": args.t_end})
    fe = build_model(scene)

    # The analytic plate with its E scaled so that Omega_11 equals the file's.
    analytic = build_model(load_scene(HERE / "scene.toml", {"plate.basis": "analytic", "plate.mode_file": "",
                                                            "output.t_end": args.t_end}))
    scale = (fe.basis.frequencies[0] / analytic.basis.frequencies[0]) ** 2
    analytic = build_model(analytic.scene.replace(**{"plate.youngs_modulus": scene.plate.youngs_modulus * scale}))

    print("mode  Omega file (rad/s)  Omega analytic, E scaled (rad/s)")
    for i, (a, b) in enumerate(zip(fe.basis.frequencies, analytic.basis.frequencies)):
        print(f"{i + 1:4d}  {a:18.7f}  {b:18.7f}")
    a, b = run(fe), run(analytic)
    print(f"\n{a.status}")
    for name in ("X", "w_mid"):
        print(f"max |{name}(CalculiX) - {name}(analytic)| over {args.t_end:g} s: {np.abs(a[name] - b[name]).max():.3g} m")


if __name__ == "__main__":
    main()
