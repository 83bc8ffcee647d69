"""The Modes panel: each mode's amplitude and energy at the instant shown, and a mode shape animated alone.

The table lists the flexible body's modes (the plate's, or the truss's: named by the body's registry
entry, :func:`tricontact.sim.body_of`) at the readout's instant (``Snapshot.readout_state``, as the
Energy panel): the :data:`MODE_ROWS` most energetic, largest first, each with its natural frequency
Omega_i (rad/s), its amplitude eta_i (sqrt(kg) m) and its energy
``E_i = 1/2 eta_dot_i^2 + 1/2 Omega_i^2 eta_i^2`` (J; the modes are mass-normalised: unit modal mass,
:func:`tricontact.sim.mode_energies`), and its share of the body's energy.  A flexible cart's own
(leg) modes are not listed: their modal mass is not one (their strain is in the Energy panel).

"Animate this mode shape" pauses the run and draws the body oscillating in the chosen mode alone,
``eta = a sin(2 pi t / MODE_PERIOD) e_i`` on the wall clock, one cycle every :data:`MODE_PERIOD` s
whatever the mode's own frequency (which the panel states), with the amplitude ``a`` that draws the
mode's largest displacement :data:`MODE_DRAWN_PEAK` of the body's size at the view's exaggeration.
Each frame is a :class:`tricontact.app.painter.Frame` of that modal state drawn by the one painter, so the
body, its colours, the rails and the grid lines move together; the cart stands on the drawn
surface (its legs fitted onto the surface points under its feet), the force arrows and the trace are
hidden.  "Back to the run" shows the run again and plays it on if it was playing; pressing Play, a
new run (a reset, a changed slider) or a new preset also ends the animation.

:class:`ModeView` only records the requests (GUI callbacks); the render loop
(:mod:`tricontact.app.scene_writer`) asks it each frame what to draw.
"""
from __future__ import annotations

import functools
import math
import threading
import time
from dataclasses import dataclass

import numpy as np
import viser

from tricontact.sim import MODAL, Model, Scene, body_of, material_points, mode_energies

from .cart_view import cart_shape
from .painter import Frame
from .plate_view import rigid_fit
from .sim_thread import SimThread, Snapshot
from .units import si

#: Rows of the mode table: the most energetic modes, largest first (the rest are summed in one line).
MODE_ROWS = 12
#: Wall-clock seconds per cycle of an animated mode shape (a class can follow it; the mode's own period
#: is stated beside it).
MODE_PERIOD = 3.0
#: An animated mode's largest drawn displacement, as a fraction of the body's larger side (25 m plate:
#: 1.5 m), whatever the exaggeration (the amplitude is divided by it).
MODE_DRAWN_PEAK = 0.06
#: Labels the tests use.
MODE_SHAPE_LABEL = "Mode shape"
ANIMATE_LABEL = "Animate this mode shape"
BACK_LABEL = "Back to the run"
#: Label of the Modes folder.
MODES_FOLDER = "Modes"
#: The panel's words before the first readout.
WAITING = "modes: waiting for the first readout"


@dataclass
class ModePanelHandles:
    """The Modes folder: the table, the mode dropdown, the two buttons and the animation's note."""

    table: viser.GuiMarkdownHandle
    mode: viser.GuiDropdownHandle
    animate: viser.GuiButtonHandle
    back: viser.GuiButtonHandle
    note: viser.GuiMarkdownHandle


def build_mode_panel(gui, scene: Scene) -> ModePanelHandles:
    """Make the Modes folder in ``gui`` (viser's GUI API) for a run of ``scene``."""
    with gui.add_folder(MODES_FOLDER, expand_by_default=False):
        table = gui.add_markdown(WAITING)
        mode = gui.add_dropdown(MODE_SHAPE_LABEL, mode_names(scene, scene.plate.modes),
                                hint="the mode whose shape 'Animate' draws")
        animate = gui.add_button(ANIMATE_LABEL, icon=viser.Icon.WAVE_SINE,
                                 hint="pause the run and draw the body oscillating in this mode alone")
        back = gui.add_button(BACK_LABEL, icon=viser.Icon.PLAYER_PLAY, hint="leave the mode shape for the run")
        note = gui.add_markdown("")
    return ModePanelHandles(table, mode, animate, back, note)


def mode_names(scene: Scene, n_modes: int) -> tuple[str, ...]:
    """Names of the body's ``n_modes`` lowest modes: ``eta<k> (i,k)`` of the analytic plate, ``eta<k> (z2)``
    of the truss, plain ``eta<k>`` of an FE or imported plate (its modes have no (i,k) in general)."""
    labels = body_of(scene).mode_labels(scene, n_modes)   # the analytic plate's may warn of a split pair (stderr)
    return tuple(f"eta{k + 1} {label if label.startswith('(') else f'({label})'}" if label else f"eta{k + 1}"
                 for k, label in enumerate(labels))


@functools.lru_cache(maxsize=8)
def model_mode_names(model: Model) -> tuple[str, ...]:
    """:func:`mode_names` of a model's flexible-body modes (cached per model: the truss's labels build a truss)."""
    return mode_names(model.scene, model.n_plate_modes)


def mode_table(model: Model, state: np.ndarray, rows: int = MODE_ROWS) -> list[tuple[int, float, float, float]]:
    """The ``rows`` most energetic flexible-body modes of an approach-1 state, largest first (ties in mode
    order): ``(index, Omega (rad/s), eta (sqrt(kg) m), E (J))``, index 0-based."""
    n = model.n_plate_modes
    energies = mode_energies(model, state)
    order = np.lexsort((np.arange(n), -energies))[:rows]
    eta = state[model.layout.q][MODAL][:n]
    return [(int(k), math.sqrt(model.omega2[k]), float(eta[k]), float(energies[k])) for k in order]


def mode_markdown(snap: Snapshot, rows: int = MODE_ROWS) -> str:
    """The Modes table of a snapshot's readout instant (markdown)."""
    model, state = snap.model, snap.readout_state
    if model is None or state is None:
        return WAITING
    t = snap.readout_t
    n = model.n_plate_modes
    total = float(mode_energies(model, state).sum())
    table = mode_table(model, state, rows)
    names = model_mode_names(model)
    shown = sum(e for *_, e in table)
    noun = body_of(model.scene).noun
    head = (f"**{noun.capitalize()} modes at t = {t:.3f} s**: the {len(table)} most energetic of {n}, largest first"
            if len(table) < n else f"**{noun.capitalize()} modes at t = {t:.3f} s**, largest energy first")
    lines = [head, "",
             f"E_i = ½ η̇ᵢ² + ½ Ωᵢ² ηᵢ² (mass-normalised modes); the {noun}'s modes hold {si(total, 'J')}", "",
             "| mode | Ω (rad/s) | η (√kg m) | E | share |", "|---|---|---|---|---|"]
    for k, omega, eta, e in table:
        share = f"{100 * e / total:.1f} %" if total > 0 else "—"
        lines.append(f"| {names[k]} | {omega:.4g} | {eta:+.3g} | {si(e, 'J')} | {share} |")
    if len(table) < n:
        rest = max(total - shown, 0.0)
        share = f"{100 * rest / total:.1f} %" if total > 0 else "—"
        lines.append(f"| the other {n - len(table)} | | | {si(rest, 'J')} | {share} |")
    if model.cart is not None:
        lines += ["", f"(plus the cart's {model.cart.n_modes} leg modes: their strain is in the Energy panel)"]
    return "\n".join(lines)


def mode_peak(grid, n_modes: int, mode: int) -> tuple[float, float]:
    """Largest displacement of ``mode`` (0-based) at unit amplitude on a drawn grid
    (:class:`tricontact.app.plate_view.PlateGrid` or ``ModalGrid``), m per sqrt(kg) m: of any kind, and normal
    to the body (z, what the colours show)."""
    e = np.zeros(n_modes)
    e[mode] = 1.0
    u = grid.vertices(e, 1.0) - grid.vertices(np.zeros(n_modes), 1.0)
    return float(np.max(np.linalg.norm(u, axis=1))), float(np.max(np.abs(u[:, 2])))


def mode_amplitude(peak: float, size: float, exaggeration: float) -> float:
    """The amplitude of an animated mode, sqrt(kg) m: its largest displacement ``peak`` (m per sqrt(kg) m)
    drawn :data:`MODE_DRAWN_PEAK` of the body's size ``size`` (m) at ``exaggeration``."""
    if not (peak > 0 and exaggeration > 0):
        return 0.0
    return MODE_DRAWN_PEAK * size / (exaggeration * peak)


def mode_frame(model: Model, q: np.ndarray, xi: np.ndarray, mode: int, amplitude: float) -> Frame:
    """The :class:`~tricontact.app.painter.Frame` of the body in ``mode`` (0-based) alone at ``amplitude``
    (sqrt(kg) m): modal coordinates ``amplitude e_mode`` (a flexible cart's legs undeformed), the contact
    points at the material points ``xi`` (n_xi,) of the instant, each on the deformed surface, and the
    cart's rigid pose fitted onto them (:func:`tricontact.app.plate_view.rigid_fit`).  ``q`` (6 + NM,): the
    instant's coordinates (their hinge part is kept); no forces, no trace."""
    eta = np.zeros(model.n_modes)
    eta[mode] = amplitude
    q_mode = np.array(q, dtype=float)
    q_mode[6:] = eta
    r = material_points(model, xi)                                     # (3, 2) m
    surface = np.zeros((3, 3))
    surface[:, :2] = r
    surface += model.basis.evaluate(r[:, 0], r[:, 1]).u @ eta          # (3, 3, NM) @ (NM,)
    rotation, centre = rigid_fit(cart_shape(model, np.zeros(model.n_modes))[:3], surface)
    return Frame(model, q_mode, np.asarray(xi, dtype=float), np.vstack([surface, centre]), rotation)


class ModeView:
    """The mode-shape animation's requests (GUI callbacks) and state (read by the render loop).

    Parameters
    ----------
    handles : ModePanelHandles
    runner : SimThread -- paused while a mode shows, played on after it if it was playing.
    refused : ``refused(event, why) -> bool`` -- True (the browser told ``why``) when the event's browser
        may not pause the run (classroom mode: :meth:`tricontact.app.gui.Controls.refused`).
    """

    def __init__(self, handles: ModePanelHandles, runner: SimThread, refused=lambda event, why: False):
        self.h = handles
        self.runner = runner
        self._refuse = refused
        self._lock = threading.Lock()
        self._mode: int | None = None            # 0-based mode animated, or None
        self._model: Model | None = None         # the model it was started on
        self._started = 0.0                      # time.perf_counter() at the start, s
        self._play_after = False                 # the run was playing when it started
        self._paused_seen = False                # a paused snapshot came since (a later playing one: Play pressed)
        self._note_text = ""
        handles.animate.on_click(self._on_animate)
        handles.back.on_click(self._on_back)

    def _refused(self, event) -> bool:
        return self._refuse(event, "A mode shape pauses it for everyone.")

    def _on_animate(self, event) -> None:
        if self._refused(event):
            return
        names = tuple(self.h.mode.options)
        value = self.h.mode.value
        snap = self.runner.latest()
        if value not in names or snap.model is None or names.index(value) >= snap.model.n_plate_modes:
            with self._lock:
                self._note_text = f"**{value!r} is not a mode of the running model:** pick one from the list"
            return
        with self._lock:
            if self._mode is None:
                self._play_after = bool(snap.playing)
            self._mode, self._model = names.index(value), snap.model
            self._started = time.perf_counter()
            self._paused_seen = False
            self._note_text = ""
        self.runner.post_playing(False)

    def _on_back(self, event) -> None:
        if self._refused(event):
            return
        self.stop()

    def stop(self, play_on: bool = True) -> None:
        """End the animation; play the run on if it was playing when it started (and ``play_on``)."""
        with self._lock:
            was, self._mode = self._mode, None
            play = was is not None and self._play_after and play_on
        if play:
            self.runner.post_playing(True)

    def showing(self, snap: Snapshot, now: float | None = None) -> tuple[int, float] | None:
        """``(mode, phase)`` to draw instead of ``snap`` (0-based mode, phase in rad), or None: the run.

        The animation ends by itself when ``snap`` is of another model (a new run) or plays again
        after it was paused (Play pressed).
        """
        with self._lock:
            if self._mode is None:
                return None
            if snap.model is not self._model:
                self._mode = None
                return None
            if not snap.playing:
                self._paused_seen = True
            elif self._paused_seen:
                self._mode = None
                return None
            elapsed = (time.perf_counter() if now is None else now) - self._started
            return self._mode, 2.0 * math.pi * elapsed / MODE_PERIOD

    def note_text(self, model: Model | None, amplitude: float | None = None) -> str:
        """The panel's line about the animation (what shows, at what rate, the mode's own period)."""
        with self._lock:
            mode, text = self._mode, self._note_text
        if mode is None or model is None:
            return text
        omega = math.sqrt(model.omega2[mode])
        period = f"{2 * math.pi / omega:.3g} s" if omega > 0 else "none (a rigid-body mode)"
        amp = f", amplitude η = {amplitude:.3g} √kg m" if amplitude is not None else ""
        return (f"**showing {model_mode_names(model)[mode]} alone** (the run is paused): one cycle every "
                f"{MODE_PERIOD:g} s; its own Ω = {omega:.4g} rad/s, period {period}{amp}. "
                f"*{BACK_LABEL}* returns to the run.")

    def sync_options(self, model: Model | None) -> None:
        """The dropdown lists the running model's modes (called by the render loop when the model changes)."""
        if model is None:
            return
        names = model_mode_names(model)
        if tuple(self.h.mode.options) != names:
            keep = self.h.mode.value if self.h.mode.value in names else names[0]
            self.h.mode.options = names
            if self.h.mode.value != keep:
                self.h.mode.value = keep


__all__ = ["ANIMATE_LABEL", "BACK_LABEL", "MODE_DRAWN_PEAK", "MODE_PERIOD", "MODE_ROWS", "MODE_SHAPE_LABEL",
           "ModePanelHandles", "ModeView", "build_mode_panel", "mode_amplitude", "mode_frame", "mode_markdown",
           "mode_names", "mode_peak", "mode_table"]
