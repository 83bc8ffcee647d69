"""Text and chart data the UI shows, computed from snapshots (pure functions, no viser).

Units at this edge: time s, lengths m, forces N, angles in degrees (radians inside).
"""
from __future__ import annotations

import math

import numpy as np

from tricontact.sim import Scene, body_of

from .sim_thread import REFERENCE_STABILIZATION, Snapshot, energy_balance, energy_drift, work_sources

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


def body_text(scene: Scene) -> str:
    """The flexible body's stiffness and modes (its registry entry: the plate's E, the truss's EI and GJ)."""
    body = body_of(scene).stiffness_text(scene)
    return body + (f" + {scene.cart.modes} cart modes" if scene.cart.modes else "")


def parameters_text(scene: Scene, method: str = "") -> str:
    """One line of the parameters a run uses; ``method``: the simulation's own account of its method."""
    c = scene.cart
    etas = ", ".join(f"eta{k} = {v:g}" for k, v in sorted(scene.initial.eta.items()) if v)
    if method and "stabilization=none" in method:
        method += " (no stabilisation)"
    extra = ""
    if scene.base.motion != "none":
        extra += f" · base {scene.base.motion}"
    if scene.drive.enabled:
        d = scene.drive
        extra += (f" · drive to {d.target:g} m at {d.top_speed:g} m/s, kp {d.kp:g} N/m, kd {d.kd:g} N s/m")
    return (f"cart mass {c.mass:g} kg · {body_text(scene)} · "
            f"{etas or 'all eta = 0'}{extra} · {method or method_text(scene)}"
            + (" · small-angle" if scene.solver.small_angle else ""))


def energy_text(snap: Snapshot) -> str:
    """The energy readout: the relative drift of a conservative run; for a run with work sources
    (a moving base, a drive, damping) the balance ``E - E0 - W`` in J, which is what is conserved."""
    r = snap.readout
    if "work" not in r:
        return f"energy drift {_fmt(energy_drift(snap), '.2e')}"
    sources = work_sources(snap.model)
    who = " and ".join({"base": "the moving base", "drive": "the drive and damping"}[k] for k in sources)
    kind = "inertial energy" if "base" in sources else "energy"
    return (f"energy balance E - E0 - W {_fmt(energy_balance(snap), '.2e')} J (E the {kind}, "
            f"W = {_fmt(r['work'], '.4g')} J done by {who})")


def drive_text(snap: Snapshot) -> str:
    """The MT's move (scenes with a drive): s, its reference, the tracking error, the drive force; else ''."""
    r = snap.readout
    if "s_target" not in r:
        return ""
    return (f"drive: s = {r['s']:.5f} m · s_target = {r['s_target']:.5f} m (goal {snap.model.scene.drive.target:g} m)"
            f" · tracking error {r['tracking_error']:.2e} m · drive force {r['drive_force']:.3g} N")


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
        lines.append(f"{energy_text(snap)} · constraint residual "
                     f"{_fmt(r.get('residual', math.nan), '.2e')} m · w_mid {_fmt(r.get('w_mid', math.nan), '.3g')} m")
        if drive_text(snap):
            lines.append(drive_text(snap))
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


def eta1_equivalent_text(eta1: float, mid_per_eta1: float, body: str = "plate") -> str:
    """eta1 shown as the initial midpoint deflection it gives alone, m (``body``: whose midpoint)."""
    return f"eta1 = {eta1:g} sqrt(kg) m alone deflects the {body} midpoint by **{eta1 * mid_per_eta1:.3f} m** at t = 0"


__all__ = ["CHARTS", "body_text", "chart_data", "drive_text", "energy_text", "eta1_equivalent_text",
           "parameters_text", "status_markdown"]
