"""Text and chart data the UI shows, computed from snapshots (pure functions, no viser).

Units at this edge: time s, lengths m, forces N, angles in degrees (radians inside).
"""
from __future__ import annotations

import math

import numpy as np

from sim import Scene

from .sim_thread import REFERENCE_STABILIZATION, Snapshot, energy_drift

#: Charts of the paper's Fig. 4: key -> (history channel, title, unit, factor from SI/rad to the unit).
CHARTS = {
    "X": ("X", "X of the cart mass centre", "m", 1.0),
    "roll": ("roll", "roll", "deg", 180.0 / math.pi),
    "pitch": ("pitch", "pitch", "deg", 180.0 / math.pi),
    "w_mid": ("w_mid", "w_mid (plate midpoint deflection)", "m", 1.0),
}


def _fmt(x: float, spec: str = ".3g") -> str:
    return "n/a" if x is None or not math.isfinite(x) else format(x, spec)


def method_text(scene: Scene) -> str:
    """The integration method of a scene: method, tolerance or step, stabilisation, formulation."""
    s = scene.solver
    step = f"dt {s.dt:g} s" if getattr(s, "dt", 0.0) > 0 else f"tol {s.tol:g}"
    stab = getattr(s, "stabilization", "projection")
    stab = "no stabilisation" if stab == "none" else f"{stab} stabilisation"
    return f"{s.method} {step}, {stab}, {getattr(s, 'formulation', 'eliminated')} formulation"


def parameters_text(scene: Scene, method: str = "") -> str:
    """One line of the parameters a run uses; ``method``: the simulation's own account of its method."""
    p, c = scene.plate, scene.cart
    etas = ", ".join(f"eta{k} = {v:g}" for k, v in sorted(scene.initial.eta.items()) if v)
    if method and "stabilization=none" in method:
        method += " (no stabilisation)"
    return (f"cart mass {c.mass:g} kg · E {p.youngs_modulus:.3g} Pa · {p.modes} modes · "
            f"{etas or 'all eta = 0'} · {method or method_text(scene)}"
            + (" · small-angle" if scene.solver.small_angle else ""))


def status_markdown(snap: Snapshot) -> str:
    """The status panel: ``t = <s> s``, real-time factor, drift, residual, forces, parameters, messages."""
    lines = []
    scale = f"{snap.time_scale:.3g}x"
    if snap.model is None:
        lines.append("no run yet")
    else:
        pace = "playing" if snap.playing else "paused"
        rtf = f"real-time factor {_fmt(snap.rtf)}x (requested {scale}, {pace})" if snap.rtf is not None \
            else f"real-time factor — (requested {scale}, {pace})"
        lines.append(f"**t = {snap.t:.3f} s** · {rtf}")
        if snap.lagging:
            lines.append(f"**cannot keep up:** the simulation runs slower than the requested {scale}")
        r = snap.readout
        lines.append(f"energy drift {_fmt(energy_drift(snap), '.2e')} · constraint residual "
                     f"{_fmt(r.get('residual', math.nan), '.2e')} m · w_mid {_fmt(r.get('w_mid', math.nan), '.3f')} m")
        if snap.reference is not None:
            ref = snap.reference
            lines.append(f"stabilised reference run (same scene and method, {REFERENCE_STABILIZATION} "
                         f"stabilisation): energy drift {_fmt(ref['drift'], '.2e')}"
                         f" · residual {_fmt(ref['residual'], '.2e')} m")
        if "fA_z" in r:
            forces = " · ".join(f"{p} ({r[f'f{p}_x']:.2f}, {r[f'f{p}_y']:.2f}, {r[f'f{p}_z']:.2f})" for p in "ABC")
            lines.append(f"contact forces on the cart, N: {forces}")
        if snap.spec is not None:
            lines.append(f"{snap.spec.label}: {parameters_text(snap.model.scene, snap.method)}")
        if snap.notice:
            lines.append(f"note: {snap.notice}")
        if snap.stopped:
            lines.append(f"**run stopped:** {snap.stopped} — press Reset")
    if snap.error:
        lines.append(f"**error:** {snap.error}")
    return "  \n".join(lines)


def chart_data(history: dict[str, np.ndarray], key: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` of chart ``key`` of :data:`CHARTS` from a history, in display units."""
    channel, _, _, factor = CHARTS[key]
    return history["t"].copy(), history[channel] * factor


def eta1_equivalent_text(eta1: float, mid_per_eta1: float) -> str:
    """eta1 shown as the initial midpoint deflection it gives alone, m."""
    return f"eta1 = {eta1:g} sqrt(kg) m alone deflects the plate midpoint by **{eta1 * mid_per_eta1:.3f} m** at t = 0"


__all__ = ["CHARTS", "chart_data", "eta1_equivalent_text", "parameters_text", "status_markdown"]
