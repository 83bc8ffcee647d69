"""Text and chart data the UI shows, computed from snapshots (pure functions, no viser).

Units at this edge: time s, lengths and forces in SI with a prefix chosen from the value
(:mod:`tricontact.app.units`: "4.12 mN", a chart of w_mid in µm on the truss), angles in
degrees (radians inside).  The flexible body is named with its registry noun ("plate",
"truss": :func:`tricontact.sim.body_of`).
"""
from __future__ import annotations

import math

import numpy as np

from tricontact.sim import FIXED_STEP, Scene, body_of

from .sim_thread import Snapshot, energy_balance, energy_drift, work_sources
from .units import PREFIXES, factor_text, prefix_for, si, si_vector

#: Charts of the paper's Fig. 4: key -> (history channel, title, SI unit ("m" or "rad")).
CHARTS = {
    "X": ("X", "X of the cart mass centre", "m"),
    "roll": ("roll", "roll of the cart", "rad"),
    "pitch": ("pitch", "pitch of the cart", "rad"),
    "w_mid": ("w_mid", "w_mid", "m"),
}
#: An angle chart is drawn in degrees when its largest value reaches this many degrees, else in
#: mrad or µrad (a truss's cart tilts by micro-radians).
DEGREES_FROM = 0.1
#: Degrees and powers of a thousand of them (unit -> factor on degrees): a plate's angle charts read in degrees
#: from run to run, a tiny angle (the moving load's cart rolls by 0.003 deg) in 10⁻³ deg, so that its ticks
#: resolve it (uPlot prints at most three decimals).
DEGREE_UNITS = {"deg": 1.0, "10⁻³ deg": 1e3, "10⁻⁶ deg": 1e6, "10⁻⁹ deg": 1e9}
#: Largest default view exaggeration of a body whose angle charts read in degrees (a plate's is 10; the
#: truss's, which deflects by micrometres, far more): :func:`angle_unit`.
DEGREES_UP_TO = 100.0
#: Half width of the bar marking the instant shown on a chart, as a fraction of the samples drawn
#: (0.3 %: about two pixels of a 300-pixel chart).
CURSOR_HALF_WIDTH = 0.003
#: A chart keeps its unit while its largest value reads between these in it (then it picks anew; below
#: 1000, so that no tick needs a thousands separator).
UNIT_KEEP = (0.01, 1000.0)
#: The X chart (a position along the rail, far from 0), when its curve varies by less than this fraction of its
#: level, is drawn less a round offset
#: (:func:`axis_offset`: X = 12.0023 .. 12.0061 m as "X − 12 m" in mm), so that its ticks resolve the variation
#: (uPlot prints at most three decimals: 12.0025 and 12.003 would both read "12.003").
OFFSET_BELOW = 0.1
#: Colour of the chart lines and of the marker of the instant shown.
CHART_COLOUR = "#1f77b4"
CURSOR_COLOUR = "#d62728"
CURSOR_FILL = "rgba(214, 39, 40, 0.85)"
#: Symbol and SI unit of the scene keys a stiffness factor scales (the registry's stiffness_keys).
STIFFNESS_SYMBOLS = {"youngs_modulus": ("E", "Pa"), "bending_stiffness_z": ("EI_z", "N m²"),
                     "bending_stiffness_y": ("EI_y", "N m²"), "torsional_stiffness": ("GJ", "N m²")}


def _fmt(x: float, spec: str = ".3g") -> str:
    return "n/a" if x is None or not math.isfinite(x) else format(x, spec)


def w_mid_title(scene: Scene) -> str:
    """The w_mid chart's words: "plate midpoint deflection", "truss mid-length deflection"."""
    body = body_of(scene)
    return f"{body.noun} {body.middle} deflection"


def method_text(scene: Scene, method: str = "", keeps_constraints: bool = False, solver_scene: Scene | None = None) -> str:
    """The integration of a scene in words: method (``method``: what ``auto`` resolved to), its step
    (a fixed-step method) or tolerance, how the constraints are kept, the formulation; ``solver_scene``:
    the scene as run (``auto``'s plan applied: the step, stabilisation and formulation it picked)."""
    s = (solver_scene or scene).solver
    name = scene.solver.method if not method or method == scene.solver.method else f"{method} (auto)"
    step = f"dt {s.dt:g} s" if s.method in FIXED_STEP or method in FIXED_STEP else f"tol {s.tol:g}"
    if s.stabilization != "none":
        stab = f"{s.stabilization} stabilisation"
    elif keeps_constraints:
        stab = "no stabilisation needed (the method solves the constraints itself)"
    else:
        stab = "no stabilisation"
    return f"{name}, {step}, {stab}, {s.formulation} formulation"


def body_text(scene: Scene) -> str:
    """The flexible body's stiffness and modes (its registry entry: the plate's E, the truss's EI and GJ)."""
    body = body_of(scene).stiffness_text(scene)
    return body + (f" + {scene.cart.modes} cart modes" if scene.cart.modes else "")


def stiffness_text(base: Scene, factor: float) -> str:
    """The stiffness slider's readout: the factor on the preset's stiffness and what it gives, in SI
    ("**x2 E0**: E = 138 GPa")."""
    parts = []
    for key in body_of(base).stiffness_keys:
        section, name = key.split(".")
        symbol, unit = STIFFNESS_SYMBOLS.get(name, (name, ""))
        parts.append(f"{symbol} = {si(getattr(getattr(base, section), name) * factor, unit)}")
    e0 = " E0" if len(parts) == 1 else " the preset's"
    return f"**{factor_text(factor)}{e0}**: " + ", ".join(parts)


def parameters_text(scene: Scene, method: str = "", keeps_constraints: bool = False,
                    solver_scene: Scene | None = None) -> str:
    """One line of the parameters a run uses (``method``: the integrator the run resolved; ``solver_scene``
    the scene as run, :func:`method_text`)."""
    c = scene.cart
    etas = ", ".join(f"eta{k} = {v:g}" for k, v in sorted(scene.initial.eta.items()) if v)
    extra = ""
    if scene.base.motion != "none":
        extra += f" · base {scene.base.motion}"
    if scene.drive.enabled:
        extra += f" · {drive_words(scene)}"
    return (f"cart mass {c.mass:g} kg · {body_text(scene)} · "
            f"{etas or 'all eta = 0'}{extra} · {method_text(scene, method, keeps_constraints, solver_scene)}"
            + (" · small-angle" if scene.solver.small_angle else ""))


def drive_words(scene: Scene) -> str:
    """What a scene's drive does, in the words of its mode: a PD's target, speed and gains; a prescribed
    move's target and speed; a prescribed crossing's speed and stretch of rail ('' without a drive)."""
    d = scene.drive
    if not d.enabled:
        return ""
    if d.mode != "prescribed":
        return f"PD drive to {d.target:g} m at {d.top_speed:g} m/s, kp {d.kp:g} N/m, kd {d.kd:g} N s/m"
    if d.profile == "constant":
        from tricontact.sim import arrival_time

        a, t = scene.initial.a1_x, arrival_time(scene)
        if d.end_station and math.isfinite(t):
            return f"prescribed crossing at {d.speed:g} m/s (A from x = {a:g} m to {d.end_station:g} m in {t:.3g} s)"
        return f"prescribed crossing at {d.speed:g} m/s (A from x = {a:g} m)"
    return f"prescribed move to {d.target:g} m at {d.top_speed:g} m/s"


def energy_text(snap: Snapshot) -> str:
    """The energy readout: the relative drift of a conservative run; for a run with work sources
    (a moving base, a drive, damping) the balance ``E - E0 - W`` in J, which is what is conserved."""
    r = snap.readout
    if "work" not in r:
        return f"energy drift {_fmt(energy_drift(snap), '.2e')} (relative: (E - E0)/|E0|)"
    sources = work_sources(snap.model)
    who = " and ".join({"base": "the moving base", "drive": "the drive and damping"}[k] for k in sources)
    kind = "inertial energy" if "base" in sources else "energy"
    return (f"energy balance E - E0 - W {_fmt(energy_balance(snap), '.2e')} J (E the {kind}, "
            f"W = {si(r['work'], 'J')} done by {who})")


def drive_text(snap: Snapshot) -> str:
    """The MT's move (scenes with a drive): s, its reference, the tracking error, the drive force; else ''."""
    r = snap.readout
    if "s_target" not in r:
        return ""
    d = snap.model.scene.drive
    goal = (f"prescribed, {d.speed:g} m/s" if d.mode == "prescribed" and d.profile == "constant"
            else f"goal {d.target:g} m")
    return (f"drive: s = {r['s']:.5f} m · s_target = {r['s_target']:.5f} m ({goal})"
            f" · tracking error {si(r['tracking_error'], 'm')} · drive force {si(r['drive_force'], 'N')}")


def state_words(snap: Snapshot) -> str:
    """The status line's first words: **playing**, **paused** (with the instant of the history shown)
    or **stopped (why)**."""
    if snap.model is None:
        return f"**stopped ({snap.error})**" if snap.error else "**starting**"
    if snap.stopped:
        why = snap.stopped[len("stopped "):] if snap.stopped.startswith("stopped ") else snap.stopped
        return f"**stopped ({why})**"
    if snap.halted:
        return f"**stopped ({snap.error or 'an error'})**"
    if snap.finished and not snap.viewing:
        return f"**{snap.finished}**"
    if snap.viewing:
        return f"**paused** (showing the history; the live run waits at t = {snap.live_t:.3f} s)"
    return "**playing**" if snap.playing else "**paused**"


def forces_text(readout: dict[str, float]) -> str:
    """Contact forces on the cart, each foot's (x, y, z) in b1 with one SI prefix, 3 significant digits."""
    return " · ".join(f"{p} {si_vector([readout[f'f{p}_{c}'] for c in 'xyz'], 'N')}" for p in "ABC")


def status_markdown(snap: Snapshot) -> str:
    """The status panel: state, ``t = <s> s``, real-time factor, drift, residual, forces, parameters, messages."""
    lines = []
    scale = factor_text(snap.time_scale)
    if snap.model is None:
        lines.append(state_words(snap))
    else:
        words = state_words(snap)
        if snap.viewing or snap.stopped or snap.halted or snap.finished:
            lines.append(f"{words} · **t = {snap.t:.3f} s**")
        else:
            rtf = f"real-time factor {_fmt(snap.rtf)}x (requested {scale})" if snap.rtf is not None \
                else f"real-time factor — (requested {scale})"
            lines.append(f"{words} · **t = {snap.t:.3f} s** · {rtf}")
        if snap.lagging:
            lines.append(f"**cannot keep up:** the simulation runs slower than the requested {scale}")
        r = snap.readout
        body = body_of(snap.model.scene)
        lines.append(f"{energy_text(snap)} · constraint residual {si(r.get('residual', math.nan), 'm')} · "
                     f"w_mid ({body.noun} {body.middle}) {si(r.get('w_mid', math.nan), 'm')}")
        if drive_text(snap):
            lines.append(drive_text(snap))
        if snap.reference is not None:
            ref = snap.reference
            lines.append(f"stabilised reference run (the translucent cart; same scene and method, "
                         f"{ref.get('stabilization', '')} "
                         f"stabilisation): energy drift {_fmt(ref['drift'], '.2e')} (relative)"
                         f" · residual {si(ref['residual'], 'm')}")
        if "fA_z" in r:
            lines.append(f"contact forces on the cart: {forces_text(r)}")
        if snap.spec is not None:
            lines.append(f"{snap.spec.label}: {parameters_text(snap.model.scene, snap.method, snap.keeps_constraints, snap.solver_scene)}")
        if snap.spec is not None and snap.spec.note:
            lines.append(f"note: {snap.spec.note}")
        if snap.notice:
            lines.append(f"note: {snap.notice}")
        if snap.stopped:
            lines.append("the run stopped: press Reset")
        elif snap.finished and not snap.viewing:
            lines.append(f"{snap.finished}: Play or Reset runs it again (Drive: *At the end* chooses pause or loop)")
    if snap.error and not (snap.model is None or snap.halted):
        lines.append(f"**error:** {snap.error}")
    return "  \n".join(lines)


def si_scale(values: np.ndarray, unit: str, keep: str | None = None) -> tuple[str, float]:
    """A chart's unit for ``values`` (SI, in ``unit``) and the factor into it: ``unit`` with the SI prefix
    of their largest magnitude ("mJ", 1e3), or ``keep`` (the chart's unit now, e.g. "µJ") while the
    values still read well in it (:data:`UNIT_KEEP`)."""
    big = float(np.max(np.abs(values))) if len(values) and np.all(np.isfinite(values)) else 0.0
    factors = {f"{p}{unit}": 10.0 ** -e for e, p in PREFIXES.items()}
    if keep is not None and _keeps(big, factors.get(keep)):
        return keep, factors[keep]
    prefix, factor = prefix_for(big)
    return f"{prefix}{unit}", factor


def _length_scale(values: np.ndarray, keep: str | None = None) -> tuple[str, float]:
    return si_scale(values, "m", keep)


def angle_unit(scene: Scene) -> str:
    """The unit a scene's angle charts are drawn in, whatever the run: degrees for a body drawn at an
    exaggeration up to :data:`DEGREES_UP_TO` (a plate tilts the cart by degrees), µrad for a stiffer one
    (a truss tilts it by micro-radians)."""
    return "deg" if body_of(scene).exaggeration[0] <= DEGREES_UP_TO else "µrad"


def _angle_scale(values: np.ndarray, keep: str | None = None, preferred: str | None = None) -> tuple[str, float]:
    big = float(np.max(np.abs(values))) if len(values) and np.all(np.isfinite(values)) else 0.0
    deg = 180.0 / math.pi
    degrees = {unit: deg * k for unit, k in DEGREE_UNITS.items()}
    factors = {**degrees, **{f"{p}rad": 10.0 ** -e for e, p in PREFIXES.items() if e <= 0}}
    if preferred == "deg":                # degrees whatever the run; a power of a thousand of them when tiny
        if keep in degrees and _keeps(big, degrees[keep]):
            return keep, degrees[keep]
        return next(((u, f) for u, f in degrees.items() if big == 0.0 or big * f >= UNIT_KEEP[0]),
                    list(degrees.items())[-1])
    if preferred in factors and big * factors[preferred] < UNIT_KEEP[1]:
        return preferred, factors[preferred]
    if keep is not None and keep in factors and _keeps(big, factors[keep]):
        return keep, factors[keep]
    if math.degrees(big) >= DEGREES_FROM or big == 0.0:
        return "deg", deg
    prefix, factor = prefix_for(big)
    return f"{prefix}rad", factor


def _keeps(big: float, factor: float | None) -> bool:
    """Whether values of size ``big`` (SI) still read well in a unit of ``factor``: between
    :data:`UNIT_KEEP` below 1 and above 1000 of it (a chart keeps its unit until then)."""
    return factor is not None and (big == 0.0 or UNIT_KEEP[0] <= big * factor < UNIT_KEEP[1])


def axis_offset(values: np.ndarray) -> float:
    """A round number (SI) to draw a curve less (0 for none): where its variation is below :data:`OFFSET_BELOW`
    of its level, its middle rounded to a decade above the variation (12.0023 .. 12.0061 m -> 12 m), so that
    the offset holds while the curve moves within that decade."""
    finite = values[np.isfinite(values)]
    if not len(finite):
        return 0.0
    lo, hi = float(finite.min()), float(finite.max())
    level, span = max(abs(lo), abs(hi)), hi - lo
    if level == 0.0 or span >= OFFSET_BELOW * level:
        return 0.0
    step = 10.0 ** math.ceil(math.log10(10.0 * max(span, 1e-12 * level)))
    return float(np.round(round(0.5 * (lo + hi) / step) * step, 12))


def chart_series(history: dict[str, np.ndarray], key: str, noun_or_scene="plate", cursor: int | None = None,
                 keep: str | None = None):
    """One chart of :data:`CHARTS` from a history: ``(data, series, title, bands)`` for viser's uPlot.

    The values are scaled to a unit chosen from their magnitude (m, mm, µm ...; deg, or mrad, µrad
    for tiny angles), named in the series label and the title; ``keep``: the unit the chart has
    now, kept while the values read well in it (a label change re-draws the chart in the browser).
    ``cursor``: index of the sample shown (the instant being viewed, or the latest), marked by a
    vertical bar: two more series equal to the curve but, within :data:`CURSOR_HALF_WIDTH` of the
    chart's width around the cursor, at the curve's maximum and minimum, and a band filled between
    each and the curve.  The chart's ranges stay uPlot's own (the bar stays within the curve's
    extremes), and no value is nan (a nan, uPlot's gap, breaks viser's chart updates; so does a
    y range set from here).  ``noun_or_scene``: the scene (its body names the w_mid chart) or a noun.
    """
    channel, title, unit = CHARTS[key]
    t = np.asarray(history["t"], dtype=float).copy()
    y = np.asarray(history[channel], dtype=float)
    preferred = angle_unit(noun_or_scene) if isinstance(noun_or_scene, Scene) else None
    offset = axis_offset(y) if key == "X" else 0.0
    y = y - offset
    label, factor = _length_scale(y, keep) if unit == "m" else _angle_scale(y, keep, preferred)
    if key == "w_mid":
        title = f"w_mid: {w_mid_title(noun_or_scene)}" if isinstance(noun_or_scene, Scene) \
            else f"w_mid: {noun_or_scene} midpoint deflection"
    ys = y * factor
    top, bottom = cursor_bar(ys, ys, cursor)
    less = f" − {offset:g} m" if offset else ""
    series = ({"label": "t (s)"}, {"label": f"{key}{less} ({label})", "stroke": CHART_COLOUR, "width": 1.5},
              *CURSOR_SERIES)
    return (t, ys, top, bottom), series, f"{title}{less} ({label})", cursor_bands(1, 2)


#: The two series of the bar marking the instant shown (:func:`cursor_bar`), drawn as bands only.
CURSOR_SERIES = ({"label": "instant shown", "stroke": CURSOR_COLOUR, "width": 0, "points": {"show": False}},
                 {"label": "", "stroke": CURSOR_COLOUR, "width": 0, "points": {"show": False}})


def cursor_bar(curve: np.ndarray, curves: np.ndarray, cursor: int | None) -> tuple[np.ndarray, np.ndarray]:
    """The bar marking sample ``cursor`` on a chart: two series ``(top, bottom)`` (K,) equal to ``curve``
    (K,) but, within :data:`CURSOR_HALF_WIDTH` of the chart's width around the cursor, at the largest and
    smallest finite value of ``curves`` (any shape: every curve the chart draws), so the bar spans the
    chart and its ranges stay uPlot's own; no value is nan (see :func:`chart_series`)."""
    top, bottom = curve.copy(), curve.copy()
    if cursor is not None and len(curve):
        k = int(np.clip(cursor, 0, len(curve) - 1))
        w = max(1, int(round(CURSOR_HALF_WIDTH * len(curve))))
        finite = curves[np.isfinite(curves)]
        if len(finite):
            top[max(0, k - w):k + w + 1] = finite.max()
            bottom[max(0, k - w):k + w + 1] = finite.min()
    return top, bottom


def cursor_bands(curve: int, first: int) -> tuple[dict, dict]:
    """uPlot bands filling the bar of :func:`cursor_bar`: from series ``first`` (top) to ``curve`` and from
    ``curve`` to ``first + 1`` (bottom) (series indices, 0 the x series)."""
    return ({"series": (first, curve), "fill": CURSOR_FILL}, {"series": (curve, first + 1), "fill": CURSOR_FILL})


def chart_unit(handle) -> str:
    """The unit a uPlot chart of this module's making shows now, from its first curve's label
    ("w_mid (mm)" -> "mm"): the ``keep`` of its next update."""
    return handle.series[1]["label"].rsplit("(", 1)[-1].rstrip(")")


def chart_data(history: dict[str, np.ndarray], key: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` of chart ``key`` from a history, in the unit :func:`chart_series` picks."""
    data = chart_series(history, key)[0]
    return data[0], data[1]


def eta1_equivalent_text(eta1: float, mid_per_eta1: float, scene_or_noun="plate") -> str:
    """eta1 shown as the initial midpoint deflection it gives alone (``scene_or_noun``: whose midpoint)."""
    if isinstance(scene_or_noun, Scene):
        body = body_of(scene_or_noun)
        where = f"{body.noun} {body.middle}"
    else:
        where = f"{scene_or_noun} midpoint"
    return f"eta1 = {eta1:g} sqrt(kg) m alone deflects the {where} by **{si(eta1 * mid_per_eta1, 'm')}** at t = 0"


__all__ = ["CHARTS", "CURSOR_SERIES", "body_text", "chart_data", "chart_series", "chart_unit", "cursor_bands", "cursor_bar", "drive_text", "energy_text", "eta1_equivalent_text",
           "forces_text", "method_text", "parameters_text", "state_words", "status_markdown", "stiffness_text",
           "si_scale", "w_mid_title"]
