"""Which integrator, stabilisation and formulation go together, asked of the model itself.

The scene's validation (:meth:`tricontact.sim.Scene.replace`) is the one judge of a combination:
it raises :class:`~tricontact.sim.SceneError` naming the key it refuses and why.  This module only
asks it: whether a set is accepted (:func:`refusal`), the nearest accepted set for a newly picked
method (:func:`compatible_set`: picking ``trig`` brings ``inertial`` and ``none`` with it), and
whether an unstabilised run can have a stabilised reference beside it
(:func:`reference_stabilization`; ``trig`` and ``nullspace`` keep the constraints themselves and
accept no stabilisation, so they get none and no note asking for one).  No list of methods is
kept here, so a new method's rules reach the UI through its validation alone.
"""
from __future__ import annotations

from dataclasses import dataclass

from tricontact.sim import FIXED_STEP, FORMULATIONS, STABILIZATIONS, Scene, SceneError

#: Step a fixed-step method gets when the scene gives none, s (the paper scene's modes at
#: 4 to 64 modes are resolved by rk4 at this step; trig's own scenes give theirs).
DEFAULT_FIXED_DT = 0.01
#: Stabilisations tried for the stabilised reference of an unstabilised run, in order of
#: preference: geometric plus energy constraint control (Yoon et al., the paper's Ref. 17) first.
REFERENCE_ORDER = ("energy", "projection", "baumgarte")
#: Order in which stabilisations and formulations are tried for a newly picked method after the
#: user's own choice: the stabilised and the paper's approach 1 first.
STABILIZATION_ORDER = ("projection", "energy", "baumgarte", "none")
FORMULATION_ORDER = ("eliminated", "augmented", "inertial")


@dataclass(frozen=True)
class MethodSet:
    """One choice of the Method folder: method, stabilisation, formulation and step dt (s, 0: none)."""

    method: str
    stabilization: str
    formulation: str
    dt: float = 0.0

    def overrides(self) -> dict[str, object]:
        """The dotted solver keys of this set (``solver.dt`` only for a fixed-step method)."""
        out: dict[str, object] = {"solver.method": self.method, "solver.stabilization": self.stabilization,
                                  "solver.formulation": self.formulation}
        if self.method in FIXED_STEP:
            out["solver.dt"] = self.dt if self.dt > 0 else DEFAULT_FIXED_DT
        return out


def refusal(scene: Scene, choice: MethodSet) -> SceneError | None:
    """The model's refusal of ``choice`` on ``scene`` (its message names the key), or None if accepted."""
    try:
        scene.replace(**choice.overrides())
    except SceneError as exc:
        return exc
    return None


def compatible_set(scene: Scene, method: str, preferred: MethodSet) -> tuple[MethodSet | None, SceneError | None]:
    """The accepted set for a newly picked ``method``: the user's own stabilisation and formulation
    (``preferred``) if the model accepts them with it, else the first accepted of
    :data:`STABILIZATION_ORDER` x :data:`FORMULATION_ORDER`.

    Returns ``(set, None)``, or ``(None, why)`` when the model accepts the method with no
    stabilisation and formulation at all (e.g. trig on the truss): ``why`` is the refusal that
    names something other than the stabilisation or the formulation when there is one.
    """
    tried = [(preferred.stabilization, preferred.formulation)]
    tried += [(s, f) for s in STABILIZATION_ORDER for f in FORMULATION_ORDER if (s, f) not in tried]
    tried = [(s, f) for s, f in tried if s in STABILIZATIONS and f in FORMULATIONS]
    refusals = []
    for stab, form in tried:
        choice = MethodSet(method, stab, form, preferred.dt)
        why = refusal(scene, choice)
        if why is None:
            return choice, None
        refusals.append(why)
    other = [w for w in refusals if w.parameter not in ("solver.stabilization", "solver.formulation")]
    return None, (other or refusals)[0]


def reference_stabilization(scene: Scene) -> str | None:
    """The stabilisation of the reference run beside an unstabilised ``scene`` (same method and
    formulation), or None: the scene is stabilised, or its method accepts no stabilisation (it keeps
    the constraints itself, as trig and nullspace do)."""
    s = scene.solver
    if s.stabilization != "none":
        return None
    for stab in REFERENCE_ORDER:
        try:
            scene.replace(**{"solver.stabilization": stab})
        except SceneError:
            continue
        return stab
    return None


def keeps_constraints_itself(scene: Scene) -> bool:
    """Whether ``scene``'s method, run without stabilisation, accepts no stabilisation at all (with
    any formulation): it solves the constraints itself (trig's step-end projection, nullspace's
    independent coordinates)."""
    s = scene.solver
    if s.stabilization != "none":
        return False
    base = MethodSet(s.method, "none", s.formulation, s.dt)
    for stab in STABILIZATIONS:
        if stab == "none":
            continue
        for form in FORMULATIONS:
            if refusal(scene, MethodSet(s.method, stab, form, base.dt)) is None:
                return False
    return True


__all__ = ["DEFAULT_FIXED_DT", "MethodSet", "compatible_set", "keeps_constraints_itself", "reference_stabilization",
           "refusal"]
