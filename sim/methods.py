"""Names of the integrators, stabilisation schemes and formulations, and which go together.

Kept apart from :mod:`sim.stepper` so that scenes can be checked when they are loaded
(``sim.scene`` imports this module; this module imports nothing of the model).
"""
from __future__ import annotations

import math

from .errors import InputError

#: Integrators (see :mod:`sim.stepper`).
METHODS = ("dop853", "rk45", "radau", "bdf", "lsoda", "rk4", "midpoint", "nullspace")
#: Fixed-step methods: they need ``solver.dt``.
FIXED_STEP = ("rk4", "midpoint")
#: Multistep methods: a state corrected between steps would contradict their history.
MULTISTEP = ("bdf", "lsoda")
#: Constraint stabilisation schemes (see :mod:`sim.stepper`).
STABILIZATIONS = ("none", "baumgarte", "projection", "energy")
#: Formulations (see :mod:`sim.formulation`).
FORMULATIONS = ("eliminated", "augmented", "inertial")
#: Formulations with a Baumgarte right-hand side.
BAUMGARTE_FORMULATIONS = ("eliminated",)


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
    if stabilization == "baumgarte" and formulation not in BAUMGARTE_FORMULATIONS:
        raise InputError("solver.stabilization", stabilization,
                         f"Baumgarte stabilisation is implemented for the eliminated formulation, not {formulation}")
    if method in FIXED_STEP and not (dt is not None and math.isfinite(dt) and dt > 0):
        raise InputError("solver.dt", dt, f"{method} is a fixed-step method: give a step dt > 0 in s")
