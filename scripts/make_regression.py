"""Regenerate the stored regression trajectories ``tests/regression/data/<scene>.csv``.

    python scripts/make_regression.py                  # every shipped scene
    python scripts/make_regression.py paper mt-truss   # only these
    python scripts/make_regression.py --data-dir /tmp/again   # elsewhere, e.g. to measure a re-run

Runs each shipped scene (``tricontact.sim.available_scenes()``) over the short window of
:data:`WINDOWS` on the scene's own solver settings (the paper scene at tol 1e-13, the window of
its file since the first regression test), samples it every :data:`DT_OUT` s (or the window's
own interval) and writes the CSV with a provenance header: the command, the package, python,
numpy, scipy and numba versions, then the run's own header (options, method, mode order, the
whole scene as TOML).
``tests/regression/test_regression.py`` repeats the run its file's header names and compares
it channel by channel.  A scene missing from :data:`WINDOWS` gets :data:`DEFAULT_WINDOW`.
"""
from __future__ import annotations

import argparse
import platform
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy

from tricontact.sim import __version__, available_scenes, build_model, load_scene, run
from tricontact.sim.io.trajectory import write_csv

#: Where the stored trajectories live, one ``<scene>.csv`` per shipped scene.
DATA_DIR = Path(__file__).resolve().parent.parent / "tests" / "regression" / "data"
#: Sample interval of a stored trajectory, s, unless its window says otherwise (coarser than the
#: scenes' 0.1 s, to keep the files small: about 700 bytes a sample).
DT_OUT = 0.5


@dataclass(frozen=True)
class Window:
    """What one scene's stored trajectory covers: ``t_end`` and ``dt_out`` (s), and a ``tol`` override
    (None: the scene's own)."""

    t_end: float
    tol: float | None = None
    dt_out: float = DT_OUT
    #: Why this window (printed by ``--list``).
    why: str = ""


#: The window of each shipped scene: short enough that the whole regression test file stays at a
#: few seconds of CPU on the 2-core development machine (the shipped scenes run 7-100x faster than
#: real time), long enough to cover what the scene is for.
WINDOWS = {
    "paper": Window(20.0, tol=1e-13, why="the file stored since the first regression test (global error "
                    "below 1e-13 m at this tol, README accuracy table); 0.6 s CPU"),
    "paper-unstabilised": Window(300.0, dt_out=5.0, why="its whole shipped run, the residual and energy drift "
                                 "it shows; RK45 at tol 1e-2 is cheap (0.6 s CPU)"),
    "paper-planar": Window(20.0, why="as the paper scene, on the scene's own tol"),
    "paper-rotating-base": Window(20.0, why="the base's rotation and its work by quadrature; ~25x real time"),
    "paper-flexible-cart": Window(10.0, why="the flexible legs' modes (13 coordinates); ~9x real time"),
    "paper-fast": Window(250.0, dt_out=5.0, why="2500 trig4 steps: at least AUTO_NUMBA_SUBSTEPS, so the compiled "
                         "kernel (the scene's real path) runs; 0.5 s CPU with numba's cache warm, 20-30 s cold"),
    "moving-load": Window(1.0, dt_out=0.25, why="the static start (a 100-mode Newton) and the first 2 m of "
                          "the prescribed travel with the load; the staged path at 100 modes is ~1 ms a "
                          "right-hand side (3.8 ms with threaded BLAS on 2 shared cores)"),
    "paper-fe-mesh": Window(20.0, why="its whole run on the CalculiX modes it ships: auto's trig step (calibrated "
                            "on file-4-modes) on the compiled kernel; 0.6 s CPU once the file's resampled table is cached"),
    "mt-truss": Window(20.0, why="at rest to 5 s, the drive's acceleration to top speed (5-15 s), the start "
                       "of the cruise; ~7x real time"),
}
#: Window of a scene not (yet) in :data:`WINDOWS`: it still gets a stored file.
DEFAULT_WINDOW = Window(5.0, why="default: the scene is not in WINDOWS")


def provenance(scene: str) -> str:
    """The header's provenance line: the command that remakes the file and the versions that made it."""
    try:
        import numba
        numba_version = numba.__version__
    except ImportError:
        numba_version = "not installed"
    return (f"python scripts/make_regression.py {scene} (tricontact {__version__}, python "
            f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, numba {numba_version})")


def make(scene: str, data_dir: Path) -> bool:
    """Run ``scene`` over its window and write ``data_dir/<scene>.csv``; True if the run finished."""
    win = WINDOWS.get(scene, DEFAULT_WINDOW)
    traj = run(build_model(load_scene(scene)), t_end=win.t_end, dt_out=win.dt_out, tol=win.tol)
    traj.header = {"provenance": provenance(scene), **traj.header}
    out = data_dir / f"{scene}.csv"
    write_csv(out, traj)
    print(f"wrote {out} ({len(traj.t)} samples, {out.stat().st_size} bytes; {traj.status})")
    return traj.finished


def main(argv: list[str] | None = None) -> int:
    """Regenerate the stored trajectories of the scenes named (default: every shipped scene)."""
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenes", nargs="*", metavar="SCENE",
                        help=f"shipped scenes to regenerate (default: all of {', '.join(available_scenes())})")
    parser.add_argument("--data-dir", type=Path, default=DATA_DIR,
                        help=f"folder to write <scene>.csv into (default: {DATA_DIR})")
    parser.add_argument("--list", action="store_true", help="print each scene's window and why, and exit")
    args = parser.parse_args(argv)
    shipped = available_scenes()
    unknown = [s for s in args.scenes if s not in shipped]
    if unknown:
        parser.error(f"not a shipped scene: {', '.join(unknown)} (shipped: {', '.join(shipped)})")
    scenes = args.scenes or shipped
    if args.list:
        for s in scenes:
            w = WINDOWS.get(s, DEFAULT_WINDOW)
            print(f"{s}: t_end {w.t_end:g} s, dt_out {w.dt_out:g} s, tol {w.tol or 'scene'}: {w.why}")
        return 0
    args.data_dir.mkdir(parents=True, exist_ok=True)
    ok = [make(s, args.data_dir) for s in scenes]
    return 0 if all(ok) else 1


if __name__ == "__main__":
    sys.exit(main())
