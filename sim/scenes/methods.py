"""Names of the integrators, stabilisation schemes and formulations, and which go together.

Kept apart from :mod:`tricontact.sim.integrators.stepper` so that scenes can be checked when they are loaded
(``tricontact.sim.scenes.scene`` imports this module; this module imports nothing of the model).
"""
from __future__ import annotations

import math

from ..core.errors import InputError

#: Integrators (see :mod:`tricontact.sim.integrators.stepper`); ``auto`` picks one per scene (:func:`resolve_auto`).
METHODS = ("auto", "dop853", "rk45", "radau", "bdf", "lsoda", "rk4", "midpoint", "nullspace", "trig", "trig4")
#: Top natural frequency (rad/s) above which ``auto`` treats a scene as stiff: an explicit
#: method's step is then bound by the top mode rather than by accuracy (100 modes reach
#: 34.6 rad/s on the paper plate; 256 modes about 90 rad/s).
AUTO_STIFF_OMEGA = 60.0
#: The step ``auto``'s advice gives trig: h Omega_max at most this fraction of pi (beyond pi some mode
#: can lie near a numerical resonance h Omega_k = k pi: docs/speed.md).
TRIG_SAFE_FRACTION = 0.9
#: Fixed-step methods: they need ``solver.dt``.
FIXED_STEP = ("rk4", "midpoint", "trig", "trig4")
#: The constrained trigonometric methods (:mod:`tricontact.sim.integrators.trig`): they move the inertial formulation's state.
TRIG_METHODS = ("trig", "trig4")
#: Inner loops of the trigonometric methods (:mod:`tricontact.sim.integrators.trig_kernel`): ``numba`` compiled (the
#: optional extra ``fast``), ``numpy`` the reference path; ``auto`` = numba when it is installed
#: and the run has at least :data:`tricontact.sim.integrators.trig.AUTO_NUMBA_STEPS` steps (its start-up repaid).
KERNELS = ("auto", "numba", "numpy")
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
    if method in FIXED_STEP and not (dt is not None and math.isfinite(dt) and dt > 0):
        raise InputError("solver.dt", dt, f"{method} is a fixed-step method: give a step dt > 0 in s")
