"""Modal models from CalculiX on the nodal grid: agreement, resampling error and cost against mesh size.

    python -m benchmarks.fe_import [--work DIR] [--sizes 18,32,56] [--t-end 20] [--tables 1,2,3,4]

Makes the paper's plate as CalculiX models (:func:`tricontact.sim.bodies.mesh_files.write_plate_deck`, then
``ccx``; kept in ``--work`` and reused), imports them through ``plate.basis = "file"`` and prints three tables:

1. agreement: the paper scene over ``--t-end`` s on each model against the analytic plate whose E is scaled
   so that its Omega_11 is the file's (max |dX|, |dw_mid|, m); the neutral format (.vtu) against the .frd
   it was written from;
2. resampling: the resampled modes against the element interpolation (L2 value error of a normalised mode,
   relative L2 slope error) and against the analytic shapes (the L2 norm of each mode's part outside the
   analytic eigenspace of its index: a pair counts as a pair), on grids coarser and finer than the default;
3. cost: S8R meshes of ``--sizes`` elements per side (18, 32, 56: about 1k, 3k and 10k nodes) with 100
   modes: ccx's time, the first import (read, checks, resampling), the cached import, and the paper scene
   on all 100 modes at ``--accuracy 1e-6`` over 20 s (``auto`` plans it; CPU seconds of the run with the
   compiled kernel loaded, the fastest of :data:`COST_REPEATS`, and the real-time factor) and its error
   (the largest deviation of X, Y, Z and w_mid from trig6 at :data:`REFERENCE_DT`, m; ``--no-check``
   leaves it out);
4. counts not calibrated: the paper scene over :data:`COST_T_END` s at ``--accuracy`` :data:`COST_ACCURACY` on
   :data:`COUNT_MODES` of the 16 x 16 S8R model's 8 modes (``auto``'s calibration has 4 and 100): the plan,
   its predicted error, the run's CPU (the fastest of :data:`COST_REPEATS`) and its error against DOP853 at
   tol 1e-13 on the same model.
"""
from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import shutil  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

#: The paper's plate: a, b, h, mu, E, nu (sim/scenes/paper.toml).
PAPER = (25.0, 25.0, 0.01, 2770.0, 6.9e10, 0.3)
#: Modes in the cost study's models.
COST_MODES = 100
#: Simulated time of the cost study's runs, s, and their accuracy target, m.
COST_T_END, COST_ACCURACY = 20.0, 1e-6
#: Timed runs per model in the cost study (the fastest is printed: the machine is shared).
COST_REPEATS = 3
#: The reference the cost study's runs are checked against: trig6 at this step, s (on the 32 x 32 model it
#: agrees with DOP853 at tol 1e-13 to 1e-13 m over 25 s, and with trig4 at the same step to 6e-10 m over
#: 100 s; DOP853 itself takes ~10 ms an evaluation on 100 nodal modes, half an hour of CPU for 100 s).
REFERENCE_DT = 0.00625
#: The mode counts of table 4 (the calibration's file cases have 4 and 100).
COUNT_MODES = (6, 8)


def make(work: Path, name: str, elements, n_modes, kind="S8R", jitter=0.0) -> tuple[Path, float]:
    """The model's .frd in ``work`` (made by ccx unless there) and ccx's wall time (0 when reused)."""
    from tricontact.sim.bodies.mesh_files import run_calculix, write_plate_deck

    frd = work / f"{name}.frd"
    if frd.exists():
        return frd, 0.0
    write_plate_deck(work / f"{name}.inp", PAPER, elements, n_modes, kind=kind, jitter=jitter)
    t = time.perf_counter()
    run_calculix(work / f"{name}.inp")
    return frd, time.perf_counter() - t


def scene(path, **extra):
    from tricontact.sim import load_scene

    return load_scene("paper", {"plate.basis": "file", "plate.mode_file": str(path), **extra})


def agreement(work: Path, t_end: float) -> None:
    from tricontact.sim import build_model, load_scene, run
    from tricontact.sim.bodies.basis import SimplySupportedPlate
    from tricontact.sim.bodies.mesh_files import read_frd, write_neutral

    omega11 = SimplySupportedPlate(*PAPER, [(1, 1)]).frequencies[0]
    cases = [("16x16 S8R", make(work, "s8r16", (16, 16), 8)[0]),
             ("32x32 S8R", make(work, "s8r32", (32, 32), COST_MODES)[0]),
             ("16x16 S6, inner nodes moved 0.15 h", make(work, "s6m16", (16, 16), 8, "S6", 0.15)[0]),
             ("24x24 S6, inner nodes moved 0.3 h", make(work, "s6m24", (24, 24), 8, "S6", 0.3)[0])]
    vtu = work / "s8r16.vtu"
    write_neutral(vtu, read_frd(cases[0][1]))
    print(f"\n1. The paper scene ({t_end:g} s, 4 modes) against the analytic plate with E scaled to the file's Omega_11")
    print(f"{'model':38s} {'Omega_11 file':>14s} {'analytic':>10s} {'max |dX| m':>11s} {'max |dw_mid| m':>15s}")
    runs = {}
    for label, path in cases:
        m = build_model(scene(path))
        E = PAPER[4] * (m.basis.frequencies[0] / omega11) ** 2
        ref = run(build_model(load_scene("paper", {"plate.youngs_modulus": E})), t_end=t_end, dt_out=0.5)
        got = runs[label] = run(m, t_end=t_end, dt_out=0.5)
        print(f"{label:38s} {m.basis.frequencies[0]:14.7f} {omega11:10.7f} "
              f"{np.abs(got['X'] - ref['X']).max():11.3g} {np.abs(got['w_mid'] - ref['w_mid']).max():15.3g}")
    same = run(build_model(scene(vtu)), t_end=t_end, dt_out=0.5)
    print(f"16x16 S8R from .vtu against from .frd: max |d| over every channel {np.abs(same.data - runs['16x16 S8R'].data).max():.3g}")


def resampling(work: Path) -> None:
    from tricontact.sim.bodies.basis import SimplySupportedPlate, select_plate_modes
    from tricontact.sim.bodies.fe_plate import canonical_modes
    from tricontact.sim.bodies.mesh_modes import CANONICAL_RTOL, load_mesh_modes

    print("\n2. Resampling onto the Hermite grid: L2 errors of the modes (a normalised mode has 1)")
    print(f"{'model':12s} {'grid':>7s} {'modes':>6s} {'vs elements: value':>19s} {'slope (rel.)':>13s} "
          f"{'outside analytic':>20s} {'file mass error':>16s}")
    g = np.linspace(0.0, 25.0, 61)
    x, y = (v.ravel() for v in np.meshgrid(g, g))
    for name, label, grids in (("s8r16", "16x16 S8R", (16, None, 48)), ("s8r32", "32x32 S8R", (None,)),
                               ("s6m24", "24x24 S6 m", (None,))):
        for grid in grids:
            b = load_mesh_modes(work / f"{name}.frd", *PAPER, grid=None if grid is None else (grid, grid), cache=False)
            r = b.import_report
            for n in (4, min(b.n_modes, 16)):
                canon = canonical_modes(b, b.n_modes, rtol=CANONICAL_RTOL)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    ref = SimplySupportedPlate(*PAPER, select_plate_modes(b.n_modes, 25.0, 25.0))
                # the part of each mode outside the analytic eigenspace of its reference (a pair for (2,1),
                # (1,2)): basis-free, so a pair that the mesh splits and rotates counts only its shape error
                w_fe, w_an = canon.evaluate(x, y).u[:, 2, :n], ref.evaluate(x, y).u[:, 2]
                overlap = w_an.T @ w_fe * (PAPER[2] * PAPER[3] * (25.0 / (g.size - 1)) ** 2)   # (NM, n), trapezoid
                same = np.isclose(ref.frequencies[:, None], ref.frequencies[None, :n], rtol=1e-9)
                shape = np.sqrt(np.clip(1.0 - (overlap**2 * same).sum(axis=0), 0.0, None))
                print(f"{label:12s} {r['grid'][0]:>3d}x{r['grid'][1]:<3d} {n:6d} {r['value_error'][:n].max():19.3g} "
                      f"{r['slope_error'][:n].max():13.3g} {shape.max():20.3g} {r['gram_error']:16.3g}")


def cost(work: Path, sizes, check: bool = True) -> None:
    from tricontact.sim import build_model, run
    from tricontact.sim.bodies.mesh_modes import load_mesh_modes
    from tricontact.sim.scenes.methods import plan_auto

    print(f"\n3. Cost against mesh size (S8R, {COST_MODES} modes; paper scene on all of them, --accuracy "
          f"{COST_ACCURACY:g}, {COST_T_END:g} s)")
    print(f"{'mesh':8s} {'nodes':>6s} {'ccx s':>7s} {'grid':>7s} {'import s':>9s} {'cached s':>9s} "
          f"{'run cpu s':>10s} {'x real time':>12s} {'error m':>9s}  plan")
    warm = True
    for n in sizes:
        frd, t_ccx = make(work, f"s8r{n}", (n, n), COST_MODES)
        t = time.perf_counter()
        b = load_mesh_modes(frd, *PAPER, cache=True)
        t_first = time.perf_counter() - t
        if b.import_report["cached"]:                    # a cache from an earlier run of this script
            os.environ["TRICONTACT_CACHE_DIR"] = str(work / f"cache-{time.time_ns()}")
            t = time.perf_counter()
            b = load_mesh_modes(frd, *PAPER, cache=True)
            t_first = time.perf_counter() - t
        t = time.perf_counter()
        load_mesh_modes(frd, *PAPER, cache=True)
        t_cached = time.perf_counter() - t
        m = build_model(scene(frd, **{"plate.modes": COST_MODES, "solver.accuracy": COST_ACCURACY}))
        if warm:                     # the compiled kernel loaded (or compiled) once, by a run long enough to take it
            run(m, t_end=COST_T_END)
            warm = False
        traj = min((run(m, t_end=COST_T_END) for _ in range(COST_REPEATS)), key=lambda tr: tr.cpu_seconds)
        plan = plan_auto(m.scene.replace(**{"output.t_end": COST_T_END}), float(m.basis.frequencies.max()), COST_T_END)
        error = math.nan
        if check:                    # against a tight reference on the same model
            ref = run(m, t_end=COST_T_END, method="trig6", dt=REFERENCE_DT, formulation="inertial",
                      stabilization="none")
            error = max(float(np.abs(traj[c] - ref[c]).max()) for c in ("X", "Y", "Z", "w_mid"))
        r = b.import_report
        made = f"{t_ccx:7.1f}" if t_ccx else "reused"
        print(f"{n}x{n:<5d} {r['nodes']:6d} {made:>7s} {r['grid'][0]:>3d}x{r['grid'][1]:<3d} {t_first:9.2f} "
              f"{t_cached:9.2f} {traj.cpu_seconds:10.3f} {COST_T_END / traj.cpu_seconds:12.0f} {error:9.2g}  "
              f"{plan.reason.split(':')[0]}", flush=True)


def counts(work: Path) -> None:
    from tricontact.sim import build_model, run

    print(f"\n4. Mode counts not calibrated (16 x 16 S8R, paper scene, --accuracy {COST_ACCURACY:g}, {COST_T_END:g} s)")
    print(f"{'modes':>5s} {'run cpu s':>10s} {'error m':>9s} {'predicted m':>12s}  plan")
    frd, _ = make(work, "s8r16", (16, 16), 8)
    for n in COUNT_MODES:
        m = build_model(scene(frd, **{"plate.modes": n, "solver.accuracy": COST_ACCURACY}))
        run(m, t_end=COST_T_END)                     # the compiled kernel loaded
        traj = min((run(m, t_end=COST_T_END) for _ in range(COST_REPEATS)), key=lambda tr: tr.cpu_seconds)
        ref = run(build_model(scene(frd, **{"plate.modes": n})), t_end=COST_T_END, tol=1e-13)
        error = max(float(np.abs(traj[c] - ref[c]).max()) for c in ("X", "Y", "Z", "w_mid"))
        why = traj.header["method"]
        print(f"{n:5d} {traj.cpu_seconds:10.3f} {error:9.2g} {traj.predicted_error:12.2g}  {why.split(':')[0]}; "
              f"{why[why.index('(') + 1:why.index(';')]}", flush=True)


def main() -> None:
    """Print the four tables of the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", type=Path, default=None, help="folder for the CalculiX models (kept, reused); "
                        "default: a new temporary folder")
    parser.add_argument("--sizes", default="18,32,56", help="elements per side of the cost study's S8R meshes")
    parser.add_argument("--t-end", type=float, default=20.0, help="simulated time of the agreement runs, s")
    parser.add_argument("--no-check", action="store_true", help="table 3 without the runs' errors (no reference runs)")
    parser.add_argument("--tables", default="1,2,3,4", help="which of the four tables to print (default 1,2,3,4)")
    args = parser.parse_args()
    if shutil.which("ccx") is None:
        raise SystemExit("ccx (CalculiX) is not on PATH: apt-get install calculix-ccx")
    work = args.work or Path(tempfile.mkdtemp(prefix="fe-import-"))
    work.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("TRICONTACT_CACHE_DIR", str(work / "cache"))
    print(f"models in {work}")
    tables = {int(v) for v in args.tables.split(",")}
    if 1 in tables:
        agreement(work, args.t_end)
    if 2 in tables:
        resampling(work)
    if 3 in tables:
        cost(work, [int(v) for v in args.sizes.split(",")], check=not args.no_check)
    if 4 in tables:
        counts(work)


if __name__ == "__main__":
    main()
