"""The error constants ``auto`` plans the trigonometric methods with, measured per scene.

    python -m benchmarks.calibrate [--write] [--t-end 100]
    python -m benchmarks.work_precision --calibrate [--write]      (the same)

For each case (a shipped scene, with overrides for the FE plate and 100 modes; the paper scene on modes
from CalculiX, :data:`FILE_CASES`, its models in ``--work``), a reference run
(DOP853 at tol 1e-13, eliminated formulation), then ``trig4`` and ``trig`` at steps h of 0.2, 0.1,
0.05, 0.025 s, ``trig6`` at 0.2 and 0.1 s (its error at 0.05 s is near the rounding floor; all
steps those with h Omega_max below the resonance-free bound
:data:`tricontact.sim.scenes.methods.TRIG_SAFE_FRACTION` pi, as ``auto`` uses them), all sampled
every 0.2 s.  Per run and horizon T (25, 50, 100 s) the error e is the largest deviation of X, Y, Z
and w_mid up to T; the model is ``e = C h^p T^q`` (p = 6, 4, 2; q the error's growth over the horizons,
:func:`growth`): the table prints ``e / (h^p T^q)`` and each case's constant is the largest (of the errors above :data:`ERROR_FLOOR`).  Then DOP853's error per unit tol for every shipped scene
(its case :func:`tricontact.sim.scenes.methods.calibration_key`): one run at tol :data:`SCIPY_TOL`
against the tol 1e-13 reference over the scene's horizon (:data:`SCIPY_T`).  ``--write`` stores the
constants in ``sim/scenes/calibration/trig.toml`` (read by :func:`tricontact.sim.scenes.methods.plan_auto`).
"""
from __future__ import annotations

import argparse
import math
import time
import warnings
from pathlib import Path

import numpy as np

from tricontact.sim import available_scenes, build_model, load_scene, run
from tricontact.sim.scenes.methods import (CALIBRATION_FILE, TRIG_ORDERS, TRIG_SAFE_FRACTION, calibration_key,
                                           general_formulation)

#: (case in the calibration file: basis-N-modes, tricontact.sim.scenes.methods.calibration_key; scene, overrides).
CASES = (("analytic-4-modes", "paper", {}), ("fe-4-modes", "paper", {"plate.basis": "fe"}),
         ("analytic-100-modes", "paper", {"plate.modes": 100}), ("analytic-1024-modes", "paper", {"plate.modes": 1024}),
         ("analytic-4-modes-planar", "paper-planar", {}),    # A, B, C free over the plate (x, y, yaw)
         ("analytic-4-modes-base", "paper-rotating-base", {}),   # the plate's base spinning at 0.01 rad/s
         ("analytic-4-modes-cart-9-mean", "paper-flexible-cart", {}),   # nine free-free leg modes, 9.9-39 rad/s
         ("truss-6-modes-driven", "mt-truss", {}),
         # Fryba's moving load: 100 modes, the static start, the prescribed travel (its whole 10 s: HORIZONS_SHORT)
         ("analytic-100-modes-driven", "moving-load", {}),
         # the truss without its drive: the MT coasting at 2 cm/s, z1, y1 and t1 ringing (tests/physics/test_fast_core.py)
         ("truss-6-modes", "mt-truss", {"drive.enabled": False, "initial.eta1": 0.05, "initial.eta_dot2": 0.02,
                                        "initial.eta3": 0.01, "initial.cart_speed": 0.02}))
#: Cases on a finite-element tool's mesh (``plate.basis = "file"``): the paper scene on the paper's plate as
#: CalculiX S8R shells, simply supported -- (case, elements per side, modes in the file, plate.modes); the
#: models made by ``ccx`` into ``--work`` unless there (benchmarks.fe_import.make, its names: reused).
FILE_CASES = (("file-4-modes", (16, 16), 8, 4), ("file-100-modes", (32, 32), 100, 100))
#: Wall-clock limit of a file case's runs, s: DOP853 at tol 1e-13 on 100 nodal modes takes ~10 ms an
#: evaluation on the general path, about 30 min of CPU for 100 s (the paper scene's own limit is 1 h of wall).
FILE_WALL_TIME = 6 * 3600.0
STEPS = (0.2, 0.1, 0.05, 0.025)
#: trig6's steps: they divide DT_OUT (samples on step ends, as auto plans; a longer step's samples come from
#: the dense output, cubic in the cart); at half of 0.1 s its error on the paper scene is near the floor
#: of rounding and Newton residuals (5e-13 m over 100 s), where e / h^6 no longer holds.
STEPS_6 = (0.2, 0.1)
#: Halvings of the largest resonance-free step measured where STEPS has fewer than two (:func:`clear_steps`).
STIFF_HALVINGS = 2
HORIZONS = (25.0, 50.0, 100.0)
#: The horizons of a case whose scene ends before the shortest of HORIZONS (moving-load: the cart reaches
#: the plate's far side at 10 s), as fractions of its t_end; the shortest is stored (``[horizon]``), and the
#: planner takes a shorter run as that long (tricontact.sim.scenes.methods.model_min_horizon).
HORIZONS_SHORT = (0.25, 0.5, 1.0)
ORDERS = TRIG_ORDERS
DT_OUT = 0.2
REFERENCE_TOL = 1e-13
SAFETY = 3.0
#: Errors below this (m) are not fitted: over 25-100 s they are the floor of rounding and of the Newton
#: residuals (trig6 on the paper scene: 5e-13 m at h 0.1 s, where e / h^6 is 15x its value at 0.2 s), not
#: the truncation error the model describes; a method whose every error lies below it is fitted on all.
ERROR_FLOOR = 1e-11
#: The slowest growth of the error in T the model takes, whatever the measured horizons show: a phase
#: error grows at least linearly, and a run longer than the calibration's may leave a bounded regime.
MIN_GROWTH = 1.0
#: DOP853's calibration: the tol of the measured run, and the horizon per scene, s (default 100 s;
#: shorter where the reference at tol 1e-13 is slow, or the scene's own t_end where it ends sooner).
SCIPY_TOL = 1e-7
SCIPY_T = {"mt-truss": 60.0, "paper-flexible-cart": 40.0, "paper-rotating-base": 60.0}


def measure_dop853() -> dict[str, float]:
    """DOP853's error (X, Y, Z, w_mid) per unit tol per case, from every shipped scene (projected; eliminated, or
    the inertial formulation where the scene's model has only that one, :func:`general_formulation`)."""
    out = {}
    for name in available_scenes():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            base = load_scene(name)
            scene = base.replace(**{"solver.method": "dop853", "solver.formulation": general_formulation(base),
                                    "solver.stabilization": "projection"})
            model = build_model(scene)
        T = min(SCIPY_T.get(name, max(HORIZONS)), scene.output.t_end) if scene.output.t_end > 0 else max(HORIZONS)
        ref = run(model, t_end=T, tol=REFERENCE_TOL)
        tr = run(model, t_end=T, tol=SCIPY_TOL)
        n = min(len(ref.t), len(tr.t))
        e = max(float(np.abs(tr[c][:n] - ref[c][:n]).max()) for c in ("X", "Y", "Z", "w_mid"))
        key = calibration_key(scene)
        out[key] = max(out.get(key, 0.0), e / SCIPY_TOL)
        print(f"  dop853 {name} ({key}), {T:g} s: error {e:.3e} m at tol {SCIPY_TOL:g}: {e / SCIPY_TOL:.3g} m per unit tol")
    return out


def measure(scene: str, overrides: dict, t_end: float, methods=tuple(ORDERS)) -> dict[str, float]:
    """The constant C of each of ``methods`` for one case, with the table of its runs printed."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        model = build_model(load_scene(scene, {**overrides, "output.dt_out": DT_OUT}))
    if model.scene.output.t_end < min(HORIZONS):     # a scene that ends sooner (moving-load)
        t_end = model.scene.output.t_end
        horizons = tuple(f * t_end for f in HORIZONS_SHORT)
    else:
        horizons = tuple(x for x in HORIZONS if x <= t_end)
    top = float(model.basis.frequencies.max())
    cpu = time.process_time()
    ref = run(model, t_end=t_end, tol=REFERENCE_TOL)
    if not ref.finished:             # a reference cut short (the scene's max_wall_time) would fit e to its end only
        raise SystemExit(f"{scene} {overrides}: the reference stopped early ({ref.status}); raise solver.max_wall_time")
    print(f"  reference: DOP853 tol {REFERENCE_TOL:g}, {time.process_time() - cpu:.1f} s CPU; top mode {top:.3g} rad/s")
    out = {}
    for method in methods:
        p = ORDERS[method]
        errors = {}                                     # (h, T) -> e
        for h in clear_steps(top, STEPS_6 if p == 6 else STEPS):
            if h * top >= TRIG_SAFE_FRACTION * math.pi:
                print(f"  {method:5s} h {h:5.3f}: skipped (h Omega_max = {h * top:.2f} >= {TRIG_SAFE_FRACTION:g} pi)")
                continue
            tr = run(model, t_end=t_end, method=method, dt=h, formulation="inertial", stabilization="none")
            for T in horizons:
                k = int(np.searchsorted(ref.t, T + 1e-9))
                errors[h, T] = max(float(np.abs(tr[c][:k] - ref[c][:k]).max()) for c in ("X", "Y", "Z", "w_mid"))
        fitted = {k: e for k, e in errors.items() if e >= ERROR_FLOOR} or errors
        q = math.ceil(growth(fitted) * 100.0) / 100.0        # stored to two decimals, rounded up (T >= 1 s)
        for (h, T), e in errors.items():
            print(f"  {method:5s} h {h:5.3f} T {T:5.0f}: error {e:.3e} m, e/(h^{p} T^{q:.2f}) {e / (h ** p * T ** q):.3e}"
                  + ("" if (h, T) in fitted else " (below the floor: not fitted)"))
        out[method] = max(e / (h ** p * T ** q) for (h, T), e in fitted.items())
        out[f"{method}-growth"] = q
    if min(horizons) < min(HORIZONS):
        out["horizon"] = min(horizons)
    out["fundamental"] = model.fundamental
    return out


def file_model(work: Path | None, elements, n_modes) -> Path:
    """The ``.frd`` of a file case (:data:`FILE_CASES`): the paper's plate as S8R shells, made by ``ccx`` in
    ``work`` unless there (benchmarks.fe_import.make)."""
    import tempfile

    from benchmarks.fe_import import make

    work = Path(work) if work is not None else Path(tempfile.mkdtemp(prefix="calibrate-fe-"))
    work.mkdir(parents=True, exist_ok=True)
    return make(work, f"s8r{elements[0]}", elements, n_modes)[0]


def clear_steps(top: float, steps: tuple[float, ...] = STEPS) -> tuple[float, ...]:
    """``steps``, or, where fewer than two of them are clear of the resonances (h Omega_max below
    :data:`TRIG_SAFE_FRACTION` pi; 1024 modes: 322 rad/s), the largest ``steps[0] / 2^k`` that is and its
    next :data:`STIFF_HALVINGS` halvings."""
    bound = TRIG_SAFE_FRACTION * math.pi
    if sum(h * top < bound for h in steps) >= 2:
        return steps
    h = steps[0]
    while h * top >= bound:
        h /= 2.0
    return tuple(h / 2.0 ** k for k in range(STIFF_HALVINGS + 1))


def growth(errors: dict) -> float:
    """The exponent q of the error's growth in T, ``e ~ T^q``: per step the slope of log e over the
    horizons measured (first to last), the largest, within [MIN_GROWTH, 2] (2 without two horizons)."""
    slopes = []
    for h in {h for h, _ in errors}:
        Ts = sorted(T for hh, T in errors if hh == h)
        if len(Ts) >= 2 and errors[h, Ts[0]] > 0:
            slopes.append(math.log(errors[h, Ts[-1]] / errors[h, Ts[0]]) / math.log(Ts[-1] / Ts[0]))
    return min(max(max(slopes, default=2.0), MIN_GROWTH), 2.0)


def _up(x: float) -> str:
    """x to three significant digits, rounded up: the stored model never predicts below the measured one."""
    if x <= 0:
        return f"{x:.3g}"
    scale = 10.0 ** (math.floor(math.log10(x)) - 2)
    return f"{math.ceil(x / scale - 1e-9) * scale:.3g}"


def _down(x: float) -> str:
    """x > 0 to four significant digits, rounded down: a body at the case's own fundamental is not above it."""
    scale = 10.0 ** (math.floor(math.log10(x)) - 3)
    return f"{math.floor(x / scale + 1e-9) * scale:.4g}"


def write(constants: dict[str, dict[str, float]], dop853: dict[str, float], path: Path = CALIBRATION_FILE) -> None:
    """Store the constants: the cases measured now, beside those of the file not measured now (kept as
    they are, with their growth where the file has one)."""
    import tomllib

    old = tomllib.loads(path.read_text()) if path.exists() else {}
    lines = [line for line in path.read_text().splitlines() if line.startswith("#")]
    lines.append(f"safety = {SAFETY:g}")
    for method in ORDERS:
        for section in (method, f"{method}-growth"):
            table = {k: float(v) for k, v in old.get(section, {}).items()}
            table.update({name: c[section] for name, c in constants.items() if section in c})
            note = "   # q of e = C h^p T^q" if section.endswith("growth") else ""
            lines += ["", f"[{section}]{note}"] + [f"{name} = {_up(v)}" for name, v in table.items()]
    for section, note, text in (("horizon", "s: a case's shortest horizon, where below 25 s (a scene that ends sooner)",
                                 "{:g}".format),
                                ("fundamental", "rad/s, 4 digits rounded down: the lowest nonzero mode of the case's "
                                 "flexible body", _down)):
        table = {k: float(v) for k, v in old.get(section, {}).items()}
        table.update({name: c[section] for name, c in constants.items() if section in c})
        if table:
            lines += ["", f"[{section}]   # {note}"] + [f"{name} = {text(v)}" for name, v in table.items()]
    lines += ["", "[dop853]   # m of error per unit tol"] + [f"{k} = {c:.3g}" for k, c in dop853.items()]
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=max(HORIZONS), help="longest horizon, s (default 100)")
    ap.add_argument("--write", action="store_true", help="store the constants in sim/scenes/calibration/trig.toml")
    ap.add_argument("--case", action="append",
                    help="measure only this trig case (repeatable; --write then keeps the file's other values)")
    ap.add_argument("--work", type=Path, default=None,
                    help="folder of the CalculiX models of the file cases (made by ccx unless there; default: a "
                         "temporary folder)")
    ap.add_argument("--methods", default=",".join(ORDERS),
                    help="the trig methods to measure, comma-separated (default: %(default)s; --write keeps the others)")
    args = ap.parse_args(argv)
    methods = tuple(m for m in args.methods.split(",") if m)
    for m in methods:
        if m not in ORDERS:
            ap.error(f"--methods: {m!r} is not one of {', '.join(ORDERS)}")
    constants = {}
    for name, scene, overrides in CASES:
        if args.case and name not in args.case:
            continue
        print(f"{name}: scene {scene} {overrides or ''}")
        constants[name] = measure(scene, overrides, args.t_end, methods)
    for name, elements, in_file, kept in FILE_CASES:
        if args.case and name not in args.case:
            continue
        frd = file_model(args.work, elements, in_file)
        print(f"{name}: scene paper on {frd}")
        constants[name] = measure("paper", {"plate.basis": "file", "plate.mode_file": str(frd), "plate.modes": kept,
                                            "solver.max_wall_time": FILE_WALL_TIME}, args.t_end, methods)
    print("\n| case | " + " | ".join(f"C {m} | q {m}" for m in methods) + " |\n|---|" + "---|---|" * len(methods))
    for name, c in constants.items():
        print(f"| {name} | " + " | ".join(f"{c[m]:.3g} | {c[m + '-growth']:.3g}" for m in methods) + " |")
    if args.case or len(methods) < len(ORDERS):  # some trig cases or methods; DOP853's constants kept as the file has them
        if args.write:
            import tomllib

            write(constants, {k: float(v) for k, v in tomllib.loads(CALIBRATION_FILE.read_text())["dop853"].items()})
        return 0
    print("DOP853:")
    dop853 = measure_dop853()
    if args.write:
        write(constants, dop853)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
