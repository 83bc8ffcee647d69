"""Names of the integrators, stabilisation schemes and formulations, and which go together.

Kept apart from :mod:`tricontact.sim.integrators.stepper` so that scenes can be checked when they are loaded
(``tricontact.sim.scenes.scene`` imports this module; this module imports nothing of the model).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..core.errors import InputError

#: Integrators (see :mod:`tricontact.sim.integrators.stepper`); ``auto`` picks one per scene (:func:`resolve_auto`).
METHODS = ("auto", "dop853", "rk45", "radau", "bdf", "lsoda", "rk4", "midpoint", "nullspace", "trig", "trig4",
           "trig6")
#: Top natural frequency (rad/s) above which ``auto`` treats a scene as stiff: an explicit
#: method's step is then bound by the top mode rather than by accuracy (100 modes reach
#: 34.6 rad/s on the paper plate; 256 modes about 90 rad/s).
AUTO_STIFF_OMEGA = 60.0
#: The step ``auto``'s advice gives trig: h Omega_max at most this fraction of pi (beyond pi some mode
#: can lie near a numerical resonance h Omega_k = k pi: docs/speed.md).
TRIG_SAFE_FRACTION = 0.9
#: Fixed-step methods: they need ``solver.dt``.
FIXED_STEP = ("rk4", "midpoint", "trig", "trig4", "trig6")
#: The constrained trigonometric methods (:mod:`tricontact.sim.integrators.trig`): they move the inertial formulation's state.
TRIG_METHODS = ("trig", "trig4", "trig6")
#: Values of ``solver.kernel`` (:mod:`tricontact.sim.kernel`, the trigonometric methods' step):
#: ``numba`` compiled, waiting for a cold compile; ``auto`` the same (the web UI's steps run its plain source until
#: the compiled one is loaded).  NUMBA_DISABLE_JIT=1 runs the step uncompiled, for debugging.
KERNELS = ("auto", "numba")
#: How the contacts of ``trig``/``trig4`` see the plate's modes (:func:`tricontact.sim.integrators.trig.mode_filter`):
#: ``none`` as they are; ``average`` the modes of h Omega >= pi by their mean over a step.
TRIG_FILTERS = ("none", "average")
#: Multistep methods: a state corrected between steps would contradict their history.
MULTISTEP = ("bdf", "lsoda")
#: Constraint stabilisation schemes (see :mod:`tricontact.sim.integrators.stepper`).
STABILIZATIONS = ("none", "baumgarte", "projection", "energy")
#: Formulations (see :mod:`tricontact.sim.integrators.formulations`).
FORMULATIONS = ("eliminated", "augmented", "inertial")
#: Formulations with a Baumgarte right-hand side.
BAUMGARTE_FORMULATIONS = ("eliminated",)


#: Bases whose modes are transverse (``u = psi e3``), which the trigonometric methods integrate.
TRANSVERSE_BASES = ("analytic", "fe", "file")
#: Bases the trigonometric methods integrate: the transverse ones, and the truss, whose modes move its
#: face in its plane too (the feet's material points solved for, :func:`tricontact.sim.kernel.points._material`).
TRIG_BASES = TRANSVERSE_BASES + ("truss",)
#: The error constants of the trigonometric methods per scene (``e = C h^p T^q``), measured by
#: ``python -m benchmarks.work_precision --calibrate``.
CALIBRATION_FILE = Path(__file__).with_name("calibration") / "trig.toml"
#: Orders p of the trigonometric methods in the error model.
TRIG_ORDERS = {"trig6": 6, "trig4": 4, "trig": 2}
#: The CPU of a step relative to trig's, the cost ``auto`` compares them by: trig4's three substeps, trig6's
#: nine at ~1.3x the Newton iterations (its tighter stop): 137 us a trig6 step against 37 us a trig4 step on
#: the paper scene, compiled (100 s at dt 0.25 s and 1/30 s: 0.055 s and 0.110 s of CPU).
TRIG_STEP_COST = {"trig6": 11.0, "trig4": 3.0, "trig": 1.0}
#: DOP853's error per unit tol ([dop853] in :data:`CALIBRATION_FILE`, per case) is divided into the
#: target with this margin (the constant is measured at one tol and one horizon per case).
SCIPY_SAFETY = 3.0
#: The tolerance range ``auto`` chooses DOP853's tol in (the table's; beyond 1e-4 it is untested).
AUTO_TOL_RANGE = (1e-13, 1e-4)
#: The shortest trig step ``auto`` plans, s: below it DOP853 is cheaper (10k steps per simulated second).
MIN_TRIG_STEP = 1e-4
#: Below this step the trig methods' Newton residuals (stopped at 1e-10 m/s a step) add up in the
#: cart's free rail coordinate: trig4 on the paper scene over 100 s, X drifted by 2.5e-9 m at dt
#: 0.01 s and 4.1e-9 m at 0.00909 s, while at 0.0125 s its error was 4e-12 m (benchmarks.calibrate's
#: runs stop at 0.025 s).  ``auto`` adds :data:`NEWTON_DRIFT` to the prediction of a shorter step.
CLEAN_TRIG_STEP = 0.0125
#: That drift over 100 s, m, scaled as T^1.5 (a random walk of the rail velocity, integrated).
NEWTON_DRIFT = 5e-9
#: Horizon ``auto`` plans an open-ended run (the web UI) for, s: the chart history's window.
OPEN_HORIZON = 100.0
#: The accuracy target of a headless run that names neither ``--accuracy`` nor ``--tol`` (the paper
#: scene's default run stays within it of a tol 1e-13 run), and the one a trigonometric method given
#: without a step (``solver.dt = 0``) plans its step for, m; ``solver.accuracy`` overrides both.
HEADLESS_ACCURACY = 1e-9


def has_load(scene) -> bool:
    """Whether the scene's ``[load]`` applies anything (a force on the cart or gravity; the paper's: no)."""
    return any(scene.load.force) or any(scene.load.gravity)


def trig_blocker(scene) -> tuple[str, object, str] | None:
    """What keeps the trigonometric methods from this scene, as ``(key, value, why)``, or None: they model
    a basis of :data:`TRIG_BASES` under the rigid cart or the flexible cart in its mean axes, on the rails or in planar contact, with the PD or a
    prescribed drive, modal damping, the ``[load]`` and a moving base (what
    :mod:`tricontact.sim.integrators.trig_core` models; what a moving base excludes besides,
    :mod:`tricontact.sim.scenes.validate` checks)."""
    p = scene.plate
    checks = (("plate.basis", p.basis, p.basis in TRIG_BASES, f"not one of {', '.join(TRIG_BASES)}"),
              ("cart.modes", scene.cart.modes, scene.cart.modes == 0 or scene.cart.frame == "mean",
               "a flexible cart in the deck's frame (cart.frame = \"mean\" is modelled)"),
              ("plate.frozen", p.frozen, not p.frozen, "a frozen plate (the inertial formulation has none)"),
              ("solver.small_angle", scene.solver.small_angle, not scene.solver.small_angle,
               "the small-angle kinematics (the inertial formulation is exact only)"))
    for key, value, ok, why in checks:
        if not ok:
            return key, value, why
    return None


def general_formulation(scene) -> str:
    """The formulation of a scene's general path (DOP853, projected): the paper's approach 1, ``"eliminated"``,
    or ``"inertial"`` where the scene's model has only that one (a flexible cart in its mean axes)."""
    return "inertial" if scene.cart.modes and scene.cart.frame == "mean" else "eliminated"


def trig_applies(scene) -> bool:
    """Whether the trigonometric methods integrate this scene (:func:`trig_blocker` finds nothing)."""
    return trig_blocker(scene) is None


def trig_compiled(scene) -> bool:
    """Whether the compiled kernel (:mod:`tricontact.sim.kernel`) runs this scene's trig
    steps: every scene trig applies to (the PD drive, a prescribed drive and the load on every basis), so
    ``auto`` weighs trig wherever trig models the scene."""
    return trig_applies(scene)


@functools.lru_cache(maxsize=1)
def calibration() -> dict:
    """:data:`CALIBRATION_FILE` as a dict: per method, case -> C; ``safety``."""
    return tomllib.loads(CALIBRATION_FILE.read_text())


def calibration_key(scene) -> str:
    """The case of :data:`CALIBRATION_FILE` that describes ``scene``: its basis and mode count, and what
    changes its dynamics (planar contact, a flexible cart, a moving base, a drive or load);
    ``analytic-4-modes`` is the paper's plate.  An unmeasured case takes the largest constant times the
    file's ``safety``."""
    key = f"{scene.plate.basis}-{scene.plate.modes}-modes"
    if scene.rails.mode == "planar":
        key += "-planar"
    if scene.cart.modes:
        key += f"-cart-{scene.cart.modes}" + ("-mean" if scene.cart.frame == "mean" else "")
    if scene.base.motion != "none":
        key += "-base"
    if scene.drive.enabled or has_load(scene):
        key += "-driven"
    return key


#: A case's name (:func:`calibration_key`): the basis, the mode count, what changes the dynamics.
CASE_NAME = re.compile(r"^(?P<basis>[a-z]+)-(?P<modes>[0-9]+)-modes(?P<rest>.*)$")


def calibrated_cases(table: dict, scene) -> tuple[str, ...]:
    """The cases of ``table`` (one method's constants, case -> C) that ``scene`` is planned by.

    Its own case (:func:`calibration_key`) where measured.  Else, among the cases that differ from it in
    the mode count alone, the nearest calibrated count below it and the nearest above: the trigonometric
    methods' error grows with the modes kept (the top frequency, h Omega_max, rises with them), so a count
    between two measured ones is planned by the larger of their models (:func:`error_constant`,
    :func:`trig_error_model`).  () where it has no measured count on both sides (the file's ``safety``
    fallback: below the smallest count, or above the largest).
    """
    key = calibration_key(scene)
    if key in table:
        return (key,)
    own = CASE_NAME.match(key)
    if own is None:
        return ()
    n = int(own["modes"])
    counts = sorted(int(m["modes"]) for m in map(CASE_NAME.match, table)
                    if m is not None and (m["basis"], m["rest"]) == (own["basis"], own["rest"]))
    above, below = [c for c in counts if c > n], [c for c in counts if c < n]
    if not (above and below):
        return ()
    return tuple(f"{own['basis']}-{c}-modes{own['rest']}" for c in (below[-1], above[0]))


def _source(cases: tuple[str, ...], scene) -> str:
    if len(cases) == 1 and cases[0] == calibration_key(scene):
        return f"calibrated on {cases[0]}"
    return (f"{scene.plate.modes} modes planned by {cases[0]} and {cases[1]}, the nearest calibrated counts "
            "(the larger of their models)")


#: The growth exponent q of a case the calibration file gives none for (a phase error's drift: T^2).
DEFAULT_GROWTH = 2.0
#: The shortest horizon the error model is used at, s: the calibration's shortest (benchmarks.calibrate's
#: 25 s); a shorter run is planned as that long, since its error may peak early (mt-truss's during the
#: drive's first acceleration) rather than grow as T^q from zero.
MODEL_MIN_HORIZON = 25.0


def model_min_horizon(scene) -> float:
    """The shortest horizon (s) the error model is used at for ``scene``: its case's shortest calibrated
    horizon where the case was measured on a scene that ends sooner (``[horizon]`` of the calibration file:
    moving-load, 2.5 s), else :data:`MODEL_MIN_HORIZON`; the longer of two neighbours' (:func:`calibrated_cases`)."""
    horizons = calibration().get("horizon", {})
    cases = calibrated_cases(calibration()["trig"], scene) or (calibration_key(scene),)
    return max(float(horizons.get(c, MODEL_MIN_HORIZON)) for c in cases)


def trig_error_model(method: str, scene, fundamental: float | None = None) -> tuple[float, float, str]:
    """``(C, q, source)`` of the error model ``e = C h^p T^q`` of trig or trig4 on ``scene``: C as
    :func:`error_constant`, q the growth in T measured on the same case (``[METHOD-growth]`` of the
    calibration file, the larger of two neighbours' (:func:`calibrated_cases`); :data:`DEFAULT_GROWTH` where
    none was measured, or for an uncalibrated case).  With C and q each the larger, the model is at least
    either neighbour's at every horizon of 1 s or more.  C times :func:`stiffness_factor` for a body whose
    lowest mode is ``fundamental`` rad/s (None: the case's own)."""
    C, source = error_constant(method, scene)
    growth = calibration().get(f"{method}-growth", {})
    cases = calibrated_cases(calibration()[method], scene)
    q = max(float(growth[c]) for c in cases) if cases and all(c in growth for c in cases) else DEFAULT_GROWTH
    factor, why = stiffness_factor(cases, fundamental, TRIG_ORDERS[method] + q)
    return C * factor, q, source + why


def stiffness_factor(cases: tuple[str, ...], fundamental: float | None, exponent: float) -> tuple[float, str]:
    """The factor on a trigonometric method's error constant C for a body whose lowest mode is ``fundamental``
    rad/s, planned by ``cases`` (() for the uncalibrated fallback: every case of the file), and the words
    saying so: ``s^exponent`` (``exponent = p + q``) with ``s = Omega_1 / Omega_case`` where s > 1,
    ``Omega_case`` the lowest ``[fundamental]`` of the cases; 1 and "" otherwise.

    A body s times faster in every mode runs, in its own time, the case it is planned by: its run of T s at the
    step h is the case's of s T at s h, whose error is ``C (s h)^p (s T)^q``.  The cart's own time scales (its
    inertia, its drive) do not follow the body's, so for a stiffer body this bounds the error from above; a
    softer one (s < 1) keeps the case's C, which its slower motion makes the larger.
    """
    table = calibration().get("fundamental", {})
    known = [float(table[c]) for c in (cases or tuple(table)) if c in table]
    if fundamental is None or not known or not fundamental > min(known):
        return 1.0, ""
    s = fundamental / min(known)
    if s < 1.0 + STIFFNESS_NOTE:
        return s ** exponent, ""
    return s ** exponent, (f"; times {s:.3g}^{exponent:.3g}: the body's lowest mode {fundamental:.3g} rad/s against "
                           f"the calibrated {min(known):.3g}")


#: A body's fundamental within this fraction above its case's is the case's own (the file stores 4 digits,
#: rounded down): its factor on C (at most 1.001^8) is applied but not named in the plan's words.
STIFFNESS_NOTE = 1e-3


def error_constant(method: str, scene) -> tuple[float, str]:
    """C of ``method`` for ``scene`` (trig, trig4, trig6: m per s^(p+2); dop853: m per unit tol) and where it
    comes from: the scene's own case, else the larger of its neighbours' in mode count (:func:`calibrated_cases`),
    else the largest measured times the file's safety factor."""
    table, safety = calibration()[method], float(calibration()["safety"])
    cases = calibrated_cases(table, scene)
    if cases:
        return max(float(table[c]) for c in cases), _source(cases, scene)
    return safety * max(float(v) for v in table.values()), f"not calibrated: {safety:g} x the largest measured"


@dataclass(frozen=True)
class AutoPlan:
    """What ``auto`` picked for a run: ``method``, the solver ``overrides`` it implies (dotted scene
    keys), the ``predicted`` global error (m; nan when no target was given) and the ``reason``."""

    method: str
    reason: str
    predicted: float = math.nan
    overrides: dict = field(default_factory=dict)


def plan_auto(scene, top_frequency: float, horizon: float, fundamental: float | None = None) -> AutoPlan:
    """``auto`` for ``scene`` (its ``solver.accuracy`` target, m; 0: none) over ``horizon`` s, with the top
    mode at ``top_frequency`` rad/s and the body's lowest nonzero one at ``fundamental`` rad/s (None: the
    calibrated case's; :func:`stiffness_factor`).

    With a target and a scene the compiled trig kernel runs (:func:`trig_compiled`): for trig6, trig4
    and trig, the longest step that meets the target by the calibrated model ``e = C h^p T^q``, stays
    clear of the numerical resonances (h Omega_max < :data:`TRIG_SAFE_FRACTION` pi) and divides the
    output step (batched runs); the cheapest (:data:`TRIG_STEP_COST` per simulated second).  Otherwise
    DOP853, at the tol the target needs (its calibrated error per unit tol), or at the scene's tol without a
    target (:func:`resolve_auto`).
    """
    target = scene.solver.accuracy
    if not target > 0:
        method, reason = resolve_auto(top_frequency)
        return AutoPlan(method, reason)
    T = horizon if math.isfinite(horizon) and horizon > 0 else OPEN_HORIZON
    if trig_compiled(scene):
        plans = [plan_trig(scene, method, top_frequency, T, target, fundamental) for method in TRIG_ORDERS]
        plans = [p for p in plans if p.overrides["solver.dt"] >= MIN_TRIG_STEP and p.predicted <= target]
        if plans:
            best = min(plans, key=lambda p: TRIG_STEP_COST[p.method] / p.overrides["solver.dt"])
            return dataclasses.replace(best, reason=best.reason + ", the cheapest method that meets it")
    lo, hi = AUTO_TOL_RANGE
    per_tol, source = error_constant("dop853", scene)
    tol = min(max(target / (per_tol * SCIPY_SAFETY), lo), hi)
    why = ("the trigonometric methods do not model this scene" if not trig_applies(scene) else
           "the trigonometric methods run this scene on their numpy step only, slower than DOP853"
           if not trig_compiled(scene) else
           "no trig step meets the target (the Newton drift below CLEAN_TRIG_STEP, or MIN_TRIG_STEP)")
    predicted = per_tol * SCIPY_SAFETY * tol
    return AutoPlan("dop853", f"dop853 tol {tol:.2g}: predicted error {predicted:.2g} m <= accuracy {target:g} m "
                    f"({SCIPY_SAFETY:g} x {per_tol:.2g} m per unit tol, {source}); {why}",
                    predicted, {"solver.tol": tol})


def plan_trig(scene, method: str, top_frequency: float, horizon: float, target: float,
              fundamental: float | None = None) -> AutoPlan:
    """The step of ``method`` (trig or trig4) for ``scene`` that meets ``target`` (m) over ``horizon`` s by
    the calibrated model ``e = C h^p T^q`` (:func:`trig_error_model`, scaled to the body's ``fundamental``
    rad/s), clear of the numerical resonances (h Omega_max < :data:`TRIG_SAFE_FRACTION` pi, ``top_frequency``
    in rad/s) and dividing the output step; with the settings the method implies (:func:`implied_settings`)."""
    p, dt_out = TRIG_ORDERS[method], scene.output.dt_out
    C, q, source = trig_error_model(method, scene, fundamental)
    grown = max(horizon, model_min_horizon(scene)) ** q
    clear = TRIG_SAFE_FRACTION * math.pi / top_frequency if top_frequency > 0 else math.inf   # no mode to resonate
    h = min((target / (C * grown)) ** (1.0 / p), clear, dt_out)
    h = dt_out / math.ceil(dt_out / h * (1.0 - 1e-12))
    predicted = C * h ** p * grown
    if h < CLEAN_TRIG_STEP:              # the Newton residuals' drift (CLEAN_TRIG_STEP)
        predicted += NEWTON_DRIFT * (horizon / 100.0) ** 1.5
    reason = (f"{method} dt {h:.4g} s: predicted error {predicted:.2g} m over {horizon:g} s <= accuracy "
              f"{target:g} m (e = C h^{p} T^{q:g}, {source}; h Omega_max = {h * top_frequency:.2f} < "
              f"{TRIG_SAFE_FRACTION:g} pi; divides dt_out {dt_out:g} s)")
    return AutoPlan(method, reason, predicted, {"solver.method": method, "solver.dt": h, **implied_settings(method)})


def implied_settings(method: str) -> dict:
    """The solver settings a method implies, as dotted scene keys: the trigonometric methods move
    the inertial formulation's state and are their own projection."""
    return {"solver.formulation": "inertial", "solver.stabilization": "none"} if method in TRIG_METHODS else {}


def resolve_auto(top_frequency: float) -> tuple[str, str]:
    """The method ``auto`` picks for a scene whose top mode is ``top_frequency`` rad/s, and why.

    dop853 in both cases for now: the stiff-capable methods here (radau, bdf,
    midpoint) build finite-difference Jacobians whose cost grows as NM^2 per
    refresh, and at 300 modes radau took 500x the CPU of dop853 for the same run.
    """
    if top_frequency <= AUTO_STIFF_OMEGA:
        return "dop853", (f"dop853: top mode {top_frequency:.3g} rad/s <= {AUTO_STIFF_OMEGA:g} rad/s, not stiff; "
                          "an explicit 8th-order method is cheapest at the default tolerance")
    # trig's step: h Omega_max below pi (no numerical resonance, docs/speed.md) and a divisor of the
    # default 0.1 s output interval (samples on step ends: batched runs).
    trig_dt = 0.1 / math.ceil(0.1 * top_frequency / (TRIG_SAFE_FRACTION * math.pi))
    return "dop853", (f"dop853: top mode {top_frequency:.3g} rad/s > {AUTO_STIFF_OMEGA:g} rad/s, so its step is "
                      f"bound near 3/{top_frequency:.3g} s; for speed use --method trig --dt {trig_dt:.3g} "
                      f"--formulation inertial --stabilization none (the plate's modes exact, analytic plate; "
                      f"h Omega_max < pi, docs/speed.md), or at lower accuracy --method midpoint "
                      f"--dt {10 / top_frequency:.2g} (A-stable)")


def check_combination(method: str, stabilization: str, formulation: str, dt: float | None) -> None:
    """Refuse method, stabilisation and formulation choices that make no sense together."""
    if method not in METHODS:
        raise InputError("solver.method", method, f"must be one of {', '.join(METHODS)}")
    if stabilization not in STABILIZATIONS:
        raise InputError("solver.stabilization", stabilization, f"must be one of {', '.join(STABILIZATIONS)}")
    if formulation not in FORMULATIONS:
        raise InputError("solver.formulation", formulation, f"must be one of {', '.join(FORMULATIONS)}")
    if method in MULTISTEP and stabilization in ("projection", "energy"):
        raise InputError("solver.stabilization", stabilization,
                         f"{method} is a multistep method: correcting its state between steps would "
                         "contradict its history; use baumgarte or none, or a one-step method")
    if method == "nullspace" and (stabilization != "none" or formulation != "eliminated"):
        raise InputError("solver.method", method, "nullspace is exact on the constraints by construction: "
                         "use it with stabilization = none and formulation = eliminated")
    if method in TRIG_METHODS and formulation != "inertial":
        raise InputError("solver.formulation", formulation, f"{method} integrates the cart in inertial "
                         "coordinates (a constant mass matrix): use formulation = inertial")
    if method in TRIG_METHODS and stabilization != "none":
        raise InputError("solver.stabilization", stabilization, f"{method} solves the position and velocity "
                         "constraints at every step end (its own projection): use stabilization = none")
    if stabilization == "baumgarte" and formulation not in BAUMGARTE_FORMULATIONS:
        raise InputError("solver.stabilization", stabilization,
                         f"Baumgarte stabilisation is implemented for the eliminated formulation, not {formulation}")
    if method in FIXED_STEP and method not in TRIG_METHODS and not (dt is not None and math.isfinite(dt) and dt > 0):
        raise InputError("solver.dt", dt, f"{method} is a fixed-step method: give a step dt > 0 in s")
