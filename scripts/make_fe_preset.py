"""Remake the mode file of the shipped scene ``paper-fe-mesh``: ``sim/scenes/paper-fe-mesh.frd``.

    python scripts/make_fe_preset.py              # needs CalculiX's ccx on PATH (apt-get install calculix-ccx)

The paper's plate (``sim/scenes/paper.toml``: 25 m x 25 m x 0.01 m aluminium, simply supported) as
:data:`ELEMENTS` S8R shells, its :data:`MODES` lowest modes: the deck that
:func:`tricontact.sim.bodies.mesh_files.write_plate_deck` writes (the one of ``examples/fe_plate_calculix/``,
with fewer modes), solved by one ``ccx`` run in a temporary folder, whose ``.frd`` result is copied beside
the scene.  The file is CalculiX's own output (read by the project's own reader, so the preset needs no
optional package); only its date and time lines change from one remake to the next.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

from tricontact.sim import load_scene
from tricontact.sim.bodies.mesh_files import run_calculix, write_plate_deck

#: Where the shipped scenes live (the package's sim/scenes).
SCENES = Path(__file__).resolve().parent.parent / "sim" / "scenes"
#: The scene whose file this makes, and the file's name beside it.
SCENE, FILE = "paper-fe-mesh", "paper-fe-mesh.frd"
#: S8R shells per side: the example's 16 x 16, whose four lowest modes are within 0.4 % of the analytic
#: plate's (a coarser mesh of S8R locks on this thin plate: 8 x 8 puts the (2,2) mode 38 % high).
ELEMENTS = (16, 16)
#: Modes in the file: the (1,1), the (2,1)/(1,2) pair, the (2,2) and the (3,1)/(1,3) pair, whole pairs for
#: every count the web UI offers up to it.
MODES = 6


def main(argv: list[str] | None = None) -> int:
    """Write the deck, run ccx on it and copy its .frd to sim/scenes (or ``--out``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=SCENES / FILE, help=f"the .frd written (default: {SCENES / FILE})")
    args = parser.parse_args(argv)
    p = load_scene("paper").plate
    with tempfile.TemporaryDirectory() as tmp:
        deck = Path(tmp) / "plate.inp"
        write_plate_deck(deck, (p.length_x, p.length_y, p.thickness, p.density, p.youngs_modulus, p.poisson_ratio),
                         ELEMENTS, MODES, kind="S8R")
        shutil.copy(run_calculix(deck), args.out)
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes): {ELEMENTS[0]} x {ELEMENTS[1]} S8R, {MODES} modes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
