"""The Energy panel: where the energy is at the instant shown, and a chart of its parts over the history.

The table splits the total energy E (the ``energy`` channel) into the plate's kinetic and strain
energy and the cart's kinetic energy (translation and rotation; a flexible cart's leg strain too),
:func:`tricontact.sim.energy_parts`, which sum to E.  Beside it: E0, and the drift E - E0 of a
conservative run, or for a run with work sources (a moving base, the drive, modal damping, a load:
:func:`tricontact.sim.work_sources`) each source's work since t = 0 and the balance E - E0 - W, which
is what such a run conserves.  Every value is of one instant, the readout's (``Snapshot.readout_state``,
``Snapshot.readout``: the live run's latest readout, or the instant of the history shown).

The chart draws the parts over the history window (:class:`tricontact.app.timeline.Timeline`), with E and
the reference E0 + W (E0 for a conservative run), in one unit (J with an SI prefix) and the bar of the
instant shown (:func:`tricontact.app.readouts.cursor_bar`); no nan reaches it and its y range is uPlot's
own (either stalls viser's charts).

Pure functions and one builder; the render loop (:mod:`tricontact.app.scene_writer`) writes the handles.
Units: J (SI prefixes from :mod:`tricontact.app.units`), s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser

from tricontact.sim import Scene, body_of, energy_parts, work_sources

from .readouts import CURSOR_SERIES, cursor_bands, cursor_bar, si_scale
from .sim_thread import Snapshot, energy_balance, energy_drift
from .units import si

#: Chart series (history channel or formula, label, colour): the parts, then E and its reference.
ENERGY_SERIES = (("plate_kinetic", "plate kinetic", "#1f77b4"),
                 ("plate_strain", "plate strain", "#2ca02c"),
                 ("cart", "cart", "#ff7f0e"),
                 ("energy", "total E", "#222222"),
                 ("reference", "E0 + W", "#9467bd"))
#: Index of the total E among the chart's series (1-based: series 0 is t), the curve the bar of the instant sits on.
TOTAL_SERIES = 4
ENERGY_CHART_TITLE = "Energy"
#: Label of the Energy folder.
ENERGY_FOLDER = "Energy"


@dataclass
class EnergyPanelHandles:
    """The Energy folder's readouts: the table (markdown) and the chart (uPlot)."""

    table: viser.GuiMarkdownHandle
    chart: viser.GuiUplotHandle


def build_energy_panel(gui, scene: Scene) -> EnergyPanelHandles:
    """Make the Energy folder in ``gui`` (viser's GUI API) for a run of ``scene``."""
    with gui.add_folder(ENERGY_FOLDER, expand_by_default=False):
        table = gui.add_markdown("energy: waiting for the first readout")
        empty = {k: np.zeros(1) for k in ("t", "plate_kinetic", "plate_strain", "cart_kinetic", "cart_strain",
                                          "energy0")}
        empty["work"] = np.full(1, math.nan)
        data, series, title, bands = energy_chart(empty, scene)
        chart = gui.add_uplot(data=data, series=series, bands=bands, scales={"x": {"time": False}}, title=title,
                              aspect=2.0, legend={"live": False}, axes=({}, {"size": 64}))   # names, no "--" values
    return EnergyPanelHandles(table, chart)


def _cart_words(scene: Scene) -> str:
    return "cart (kinetic + leg strain)" if scene.cart.modes else "cart kinetic"


def energy_chart(history: dict[str, np.ndarray], scene: Scene | None, cursor: int | None = None,
                 keep: str | None = None):
    """The energy chart of a history (:meth:`tricontact.app.timeline.Timeline.chart_arrays`): ``(data, series,
    title, bands)`` for viser's uPlot.

    Series: the body's (plate's, truss's) kinetic and strain energy, the cart (kinetic, plus a flexible cart's leg strain), the
    total E and its reference E0 + W (E0 where no source does work: a flat line that shows the drift),
    all in one unit chosen from their magnitude (``keep``: the chart's unit now, kept while it reads
    well); then the two series of the bar at sample ``cursor``.  A sample without energies (nan) is
    drawn as 0: a nan stalls viser's charts.
    """
    t = np.asarray(history["t"], dtype=float).copy()
    arrays = {k: np.nan_to_num(np.asarray(history[k], dtype=float)) for k in
              ("plate_kinetic", "plate_strain", "cart_kinetic", "cart_strain", "energy0")}
    work = np.asarray(history["work"], dtype=float)
    has_work = bool(len(work)) and bool(np.isfinite(work).any())
    curves = {"plate_kinetic": arrays["plate_kinetic"], "plate_strain": arrays["plate_strain"],
              "cart": arrays["cart_kinetic"] + arrays["cart_strain"]}
    curves["energy"] = curves["plate_kinetic"] + curves["plate_strain"] + curves["cart"]
    curves["reference"] = arrays["energy0"] + (np.nan_to_num(work) if has_work else 0.0)
    stacked = np.array([curves[key] for key, _, _ in ENERGY_SERIES])
    unit, factor = si_scale(stacked.ravel(), "J", keep)
    ys = [curves[key] * factor for key, _, _ in ENERGY_SERIES]
    top, bottom = cursor_bar(ys[TOTAL_SERIES - 1], stacked * factor, cursor)
    noun = body_of(scene).noun if scene is not None else "plate"
    names = {"plate_kinetic": f"{noun} kinetic", "plate_strain": f"{noun} strain",
             "cart": _cart_words(scene) if scene is not None else "cart", "reference": "E0 + W" if has_work else "E0"}
    series = ({"label": "t (s)"},
              *({"label": f"{names.get(key, label)} ({unit})", "stroke": colour, "width": 1.5}
                for key, label, colour in ENERGY_SERIES),
              *CURSOR_SERIES)
    bands = cursor_bands(TOTAL_SERIES, len(ENERGY_SERIES) + 1)
    return (t, *ys, top, bottom), series, f"{ENERGY_CHART_TITLE} ({unit})", bands


#: Rows of the work table: (readout key, words, the model has it), in the order of WORK_TERMS.
_WORK_ROWS = (("work_base", "work of the moving base", lambda m: m.base is not None),
              ("work_drive", "work of the drive", lambda m: m.controller is not None),
              ("damping_loss", "lost to modal damping", lambda m: m.damping is not None and bool(np.any(m.damping))),
              ("work_load", "work of the load", lambda m: m.load is not None))


def energy_markdown(snap: Snapshot) -> str:
    """The Energy table of a snapshot's readout instant (markdown), or a line saying why there is none."""
    model, state, r = snap.model, snap.readout_state, snap.readout
    if model is None or state is None or "energy" not in r:
        return "energy: waiting for the first readout"
    t = snap.readout_t
    parts = energy_parts(model, state)
    body = body_of(model.scene)
    rows = [(f"{body.noun} kinetic ½ η̇ᵀη̇", si(parts["plate_kinetic"], "J")),
            (f"{body.noun} strain ½ ηᵀΩ²η", si(parts["plate_strain"], "J")),
            ("cart kinetic", f"{si(parts['cart_kinetic'], 'J')} (translation {si(parts['cart_translational'], 'J')}, "
                             f"rotation {si(parts['cart_rotational'], 'J')})")]
    if model.cart is not None:
        rows.append(("cart leg strain ½ ζᵀΩ_c²ζ", si(parts["cart_strain"], "J")))
    rows.append(("**total E**", f"**{si(r['energy'], 'J')}**"))
    sources = work_sources(model)
    if "base" in sources:
        rows.append(("inertial energy (E above is in the moving base frame)", si(r.get("energy_inertial", math.nan), "J")))
    rows.append(("E0 at t = 0", si(snap.energy0, "J")))
    if "work" in r:
        rows += [(words, si(r.get(key, math.nan), "J")) for key, words, present in _WORK_ROWS if present(model)]
        rows.append(("W, the sources' work since t = 0", si(r["work"], "J")))
        rows.append(("**balance E − E0 − W**", f"**{si(energy_balance(snap), 'J')}**"))
    else:
        drift = energy_drift(snap)
        rows.append(("**drift E − E0**", f"**{si(r['energy'] - snap.energy0, 'J')}** "
                                         f"({'n/a' if not math.isfinite(drift) else f'{drift:.2e}'} of E0)"))
    table = "\n".join(f"| {a} | {b} |" for a, b in rows)
    return f"**Energy at t = {t:.3f} s** (the instant shown)\n\n| part | value |\n|---|---|\n{table}"


__all__ = ["ENERGY_SERIES", "EnergyPanelHandles", "build_energy_panel", "energy_chart",
           "energy_markdown"]
