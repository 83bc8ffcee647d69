"""The control panel: handles gathered in one dataclass, and the callbacks that post intents.

:func:`build_gui` makes every element once (server-wide, so all browsers share
them); :class:`Controls` attaches the callbacks.  A callback never touches the
simulation: it reads the handle values, builds a :class:`~tricontact.app.run_request.RunRequest`
and posts it to the :class:`~tricontact.app.sim_thread.SimThread` (which coalesces rapid
changes).  Readouts (status, charts, the eta1 equivalent) are written by the
render loop alone.

Slider units: eta in sqrt(kg) m, mass kg, stiffness as log10 of the factor on the
preset's Young's modulus (for the truss: on its bending and torsional stiffnesses),
time scale as log10 of simulated s per wall s; the drive's target in m, top speed
m/s, gains N/m and N s/m.

Sliders per scene: every slider means the same for every preset where it applies.
eta1 is mode 1's initial amplitude whatever the basis (the plate's (1,1), the truss's
first bending mode z1); its readout gives the midpoint deflection with the running
model's mode.  The "Other mode" entries name the analytic plate's (i,k) or the
truss's modes (z1, y1, t1 ...).  The Drive folder is shown only for a scene with a
drive (``drive.enabled``, the Mobile Transporter); its values are ignored otherwise.
"""
from __future__ import annotations

import dataclasses
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from tricontact.sim import FIXED_STEP, FORMULATIONS, METHODS, STABILIZATIONS, Scene, body_of

from .readouts import CHARTS
from .run_request import Preset, RunRequest
from .sim_thread import DEFAULT_TIME_SCALE, TIME_SCALE_RANGE, SimThread
from .teaching import TEACHING_MARKDOWN

#: Modal amplitude slider range, sqrt(kg) m (eta1 = -20 in the paper deflects the midpoint by 0.30 m).
ETA_RANGE = (-60.0, 60.0)
#: Modal amplitude slider step, sqrt(kg) m.
ETA_STEP = 0.5
#: Cart mass slider range and step, kg.
MASS_RANGE = (10.0, 1000.0)
MASS_STEP = 1.0
#: Stiffness slider: log10 of the factor on Young's modulus, range and step.
STIFFNESS_LOG_RANGE = (-2.0, 2.0)
STIFFNESS_LOG_STEP = 0.05
#: Time-scale slider step, in log10 units.
TIME_SCALE_LOG_STEP = 0.05
#: Largest mode count the slider offers (the command line may ask for more).
MAX_MODES_SLIDER = 64
#: Deflection exaggeration slider step (view only); its range and default are the body's
#: (:attr:`tricontact.sim.FlexibleBody.exaggeration`: 10 in 1..50 for a plate).
EXAGGERATION_STEP = 1.0
DEFAULT_EXAGGERATION, EXAGGERATION_RANGE = body_of(Scene()).exaggeration
#: Dropdown entry when there is no other mode to set.
NO_OTHER_MODE = "(only one mode)"
#: Drive sliders (scenes with drive.enabled): target step (m; the range is the body's length),
#: top speed range and step (m/s; the MT's is 0.025), gain ranges and steps (N/m, N s/m; the
#: MT's kp = 144 and kd = 648 sit in the lower part).
TARGET_STEP = 0.1
TOP_SPEED_RANGE = (0.001, 0.1)
TOP_SPEED_STEP = 0.001
KP_RANGE = (0.0, 1500.0)
KP_STEP = 1.0
KD_RANGE = (0.0, 5000.0)
KD_STEP = 1.0

#: Step of fixed-step methods when the scene gives none, s.
DEFAULT_FIXED_DT = 0.01

#: Labels the tests use.
MASS_LABEL = "Cart mass (kg)"
ETA1_LABEL = "eta1 (sqrt(kg) m)"
STIFFNESS_LABEL = "Stiffness log10(E/E0)"
TIME_SCALE_LABEL = "Time scale log10"
MODES_LABEL = "Plate modes"
EXAGGERATION_LABEL = "Exaggeration (view)"
OTHER_MODE_LABEL = "Other mode"
OTHER_AMPLITUDE_LABEL = "Its amplitude (sqrt(kg) m)"
METHOD_LABEL = "Integrator"
STABILIZATION_LABEL = "Stabilisation"
FORMULATION_LABEL = "Formulation"
TARGET_LABEL = "Target station (m)"
TOP_SPEED_LABEL = "Top speed (m/s)"
KP_LABEL = "kp (N/m)"
KD_LABEL = "kd (N s/m)"


@dataclass
class GuiHandles:
    """Every GUI element of the app (server-wide)."""

    play: viser.GuiButtonHandle
    step: viser.GuiButtonHandle
    reset: viser.GuiButtonHandle
    preset: viser.GuiDropdownHandle
    time_scale: viser.GuiSliderHandle
    eta1: viser.GuiSliderHandle
    eta1_equivalent: viser.GuiMarkdownHandle
    other_mode: viser.GuiDropdownHandle
    other_amplitude: viser.GuiSliderHandle
    mass: viser.GuiSliderHandle
    stiffness: viser.GuiSliderHandle
    modes: viser.GuiSliderHandle
    method: viser.GuiDropdownHandle
    stabilization: viser.GuiDropdownHandle
    formulation: viser.GuiDropdownHandle
    exaggeration: viser.GuiSliderHandle
    show_forces: viser.GuiCheckboxHandle
    show_trace: viser.GuiCheckboxHandle
    status: viser.GuiMarkdownHandle
    charts: dict[str, viser.GuiUplotHandle]
    teaching: viser.GuiMarkdownHandle
    drive_folder: viser.GuiFolderHandle
    target: viser.GuiSliderHandle
    top_speed: viser.GuiSliderHandle
    kp: viser.GuiSliderHandle
    kd: viser.GuiSliderHandle


def _log_marks(lo: float, hi: float, fmt) -> tuple[tuple[float, str], ...]:
    return tuple((float(e), fmt(10.0**e)) for e in range(int(math.ceil(lo)), int(math.floor(hi)) + 1))


def build_gui(server: viser.ViserServer, presets: dict[str, Preset], start: str, time_scale: float,
              exaggeration: float = DEFAULT_EXAGGERATION) -> GuiHandles:
    """Create the control panel for the preset ``start``; returns its handles."""
    scene = presets[start].base
    gui = server.gui
    with gui.add_folder("Simulation"):
        play = gui.add_button("Play / pause", icon=viser.Icon.PLAYER_PLAY)
        step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT,
                              hint="pause and advance by one output interval (output.dt_out)")
        reset = gui.add_button("Reset", icon=viser.Icon.REFRESH, hint="restart from t = 0 with the values below")
        preset = gui.add_dropdown("Preset", tuple(presets), initial_value=start)
        lo, hi = (math.log10(x) for x in TIME_SCALE_RANGE)
        ts = gui.add_slider(TIME_SCALE_LABEL, lo, hi, TIME_SCALE_LOG_STEP, round(math.log10(time_scale), 2),
                            marks=_log_marks(lo, hi, lambda x: f"{x:g}x"),
                            hint="simulated seconds per wall-clock second, log10")
    with gui.add_folder("Model (changes restart the run)"):
        eta0 = scene.initial.eta.get(1, 0.0)
        eta1 = gui.add_slider(ETA1_LABEL, *ETA_RANGE, ETA_STEP, _clip(eta0, ETA_RANGE),
                              hint="initial amplitude of mode 1: the plate's (1,1), the truss's z1")
        eta1_eq = gui.add_markdown("")
        modes_now = scene.plate.modes
        other = gui.add_dropdown(OTHER_MODE_LABEL, _other_mode_options(scene, modes_now))
        other_amp = gui.add_slider(OTHER_AMPLITUDE_LABEL, *ETA_RANGE, ETA_STEP, 0.0,
                                   hint="initial amplitude of the mode chosen above")
        mass = gui.add_slider(MASS_LABEL, *MASS_RANGE, MASS_STEP, _clip(scene.cart.mass, MASS_RANGE))
        lo, hi = STIFFNESS_LOG_RANGE
        stiff = gui.add_slider(STIFFNESS_LABEL, lo, hi, STIFFNESS_LOG_STEP, 0.0,
                               marks=_log_marks(lo, hi, lambda x: f"x{x:g}"),
                               hint="log10 of the factor on the preset's Young's modulus E0 "
                                    "(the truss: on its EI and GJ)")
        modes = gui.add_slider(MODES_LABEL, 1, max(MAX_MODES_SLIDER, modes_now), 1, modes_now)
    with gui.add_folder("Drive (changes restart the run)") as drive_folder:
        d, length = scene.drive, scene.plate.length_x
        target = gui.add_slider(TARGET_LABEL, 0.0, length, TARGET_STEP, _clip(d.target, (0.0, length)),
                                hint="station s the drive moves the cart to: material x of contact A on rail 1")
        top_speed = gui.add_slider(TOP_SPEED_LABEL, *TOP_SPEED_RANGE, TOP_SPEED_STEP,
                                   _clip(d.top_speed, TOP_SPEED_RANGE), hint="cruise speed of the reference")
        kp = gui.add_slider(KP_LABEL, *KP_RANGE, KP_STEP, _clip(d.kp, KP_RANGE), hint="position gain")
        kd = gui.add_slider(KD_LABEL, *KD_RANGE, KD_STEP, _clip(d.kd, KD_RANGE), hint="velocity gain")
    drive_folder.visible = bool(scene.drive.enabled)
    solver = presets[start].scene().solver
    with gui.add_folder("Method (changes restart the run)"):
        method = gui.add_dropdown(METHOD_LABEL, METHODS, initial_value=solver.method,
                                  hint="time integrator (rk4 and midpoint are fixed-step)")
        stab = gui.add_dropdown(STABILIZATION_LABEL, STABILIZATIONS, initial_value=solver.stabilization,
                                hint="constraint stabilisation; 'none' runs a stabilised reference beside it")
        form = gui.add_dropdown(FORMULATION_LABEL, FORMULATIONS, initial_value=solver.formulation,
                                hint="eliminated: the paper's approach 1; augmented: approach 2")
    with gui.add_folder("View"):
        lohi, preset_value = exaggeration_for(scene)
        exag = gui.add_slider(EXAGGERATION_LABEL, *lohi, EXAGGERATION_STEP,
                              _clip(exaggeration if lohi == EXAGGERATION_RANGE else preset_value, lohi),
                              hint="drawn deflection = factor x simulated deflection; the cart follows")
        forces = gui.add_checkbox("Contact-force arrows", True)
        trace = gui.add_checkbox("Trace of the cart", True)
    with gui.add_folder("Readouts"):
        status = gui.add_markdown("starting the simulation ...")
        charts = {}
        for key, (_, title, unit, _) in CHARTS.items():
            charts[key] = gui.add_uplot(
                data=(np.zeros(1), np.zeros(1)),
                series=({"label": "t (s)"}, {"label": f"{key} ({unit})", "stroke": "#1f77b4", "width": 1.5}),
                scales={"x": {"time": False}}, title=f"{title} ({unit})", aspect=2.5)
    with gui.add_folder("About this model", expand_by_default=False):
        teaching = gui.add_markdown(TEACHING_MARKDOWN)
    return GuiHandles(play, step, reset, preset, ts, eta1, eta1_eq, other, other_amp, mass, stiff, modes,
                      method, stab, form, exag,
                      forces, trace, status, charts, teaching, drive_folder, target, top_speed, kp, kd)


def exaggeration_for(scene: Scene) -> tuple[tuple[float, float], float]:
    """The exaggeration slider's range and default for a scene's body (its registry entry: the truss
    deflects by micrometres, a plate by tenths of a metre)."""
    default, lohi = body_of(scene).exaggeration
    return lohi, default


def _clip(x: float, lohi: tuple[float, float]) -> float:
    return float(min(max(x, lohi[0]), lohi[1]))


def _other_mode_options(scene: Scene, n_modes: int) -> tuple[str, ...]:
    """Dropdown entries for modes 2..n: ``eta<k> (i,k)`` of the analytic plate, ``eta<k> (z2)`` of
    the truss, plain ``eta<k>`` of an FE or imported plate (its modes have no (i,k) in general)."""
    labels = body_of(scene).mode_labels(scene, n_modes)   # the analytic plate's may warn of a split pair (stderr)
    opts = tuple(f"eta{k + 1} ({label})" if label else f"eta{k + 1}" for k, label in enumerate(labels) if k >= 1)
    return opts or (NO_OTHER_MODE,)


def _same_shapes(a, b) -> bool:
    """Whether two [plate] sections give the same mode shapes (the GUI changes only E and the count)."""
    return dataclasses.replace(a, youngs_modulus=b.youngs_modulus, modes=b.modes) == b


def midpoint_per_eta1(scene: Scene) -> float:
    """Midpoint deflection (normal to the body) per unit eta1, m per sqrt(kg) m: the analytic
    plate's (1,1) mode (an FE plate's mode 1 is close to it), or the truss's mode 1."""
    p = scene.plate
    one = scene.replace(**{"plate.modes": 1, "plate.basis": "analytic" if body_of(scene).noun == "plate" else p.basis})
    basis = body_of(one).build(one)
    return float(basis.evaluate(p.length_x / 2, p.length_y / 2).u[0, 2, 0])


class Controls:
    """Wires the GUI to the simulation thread: callbacks only build specs and post them.

    Callbacks run on viser's pool threads, or synchronously in the caller when a
    handle's value is set from Python; the re-entrant lock guards the few values
    kept here (the preset, the other modes' amplitudes) and the suspension flag
    used while a preset rewrites the sliders.

    A client can send any value for any control: viser checks it neither against
    a slider's range nor against a dropdown's options.  Every value is read
    through :meth:`accepted`, which rejects such a value (the last valid one
    stands), and a guard callback writes the accepted value back to all clients.
    """

    def __init__(self, handles: GuiHandles, runner: SimThread, presets: dict[str, Preset], start: str):
        self.h = handles
        self.runner = runner
        self.presets = presets
        self._lock = threading.RLock()
        self._preset = presets[start]
        self._other_etas: dict[int, float] = {k: v for k, v in self._preset.base.initial.eta.items() if k >= 2}
        self._mid_per_eta1 = midpoint_per_eta1(self._preset.base)
        self._suspended = False
        self._playing = runner.latest().playing
        h = handles
        self._preset_label = start
        self._guarded = (h.time_scale, h.eta1, h.other_amplitude, h.mass, h.stiffness, h.modes, h.exaggeration,
                         h.preset, h.other_mode, h.method, h.stabilization, h.formulation,
                         h.target, h.top_speed, h.kp, h.kd)
        self._accepted: dict[int, Any] = {id(g): g.value for g in self._guarded}
        for g in self._guarded:
            g.on_update(lambda event: self._guard(event.target))
        for handle in (h.eta1, h.mass, h.stiffness, h.method, h.stabilization, h.formulation,
                       h.target, h.top_speed, h.kp, h.kd):
            handle.on_update(self._on_model_change)
        h.modes.on_update(self._on_modes)
        h.other_mode.on_update(self._on_other_mode)
        h.other_amplitude.on_update(self._on_other_amplitude)
        h.preset.on_update(self._on_preset)
        h.time_scale.on_update(lambda _: self.runner.post_time_scale(self.time_scale()))
        h.play.on_click(self._on_play)
        h.step.on_click(self._on_step)
        h.reset.on_click(lambda _: self.runner.post_restart(self.current_spec(), time.perf_counter()))
        self._posted = self.current_spec()        # what create_app starts with

    # ---- what the handles ask for ----------------------------------------------------------------------
    def accepted(self, handle) -> Any:
        """``handle``'s value if it is in the slider's range (finite) or among the dropdown's
        options, else the last value that was (a value from a client is not checked by viser)."""
        v = handle.value
        if isinstance(handle, viser.GuiDropdownHandle):
            ok = v in handle.options
        else:
            ok = isinstance(v, (int, float)) and math.isfinite(v) and handle.min <= v <= handle.max
        with self._lock:
            if ok:
                self._accepted[id(handle)] = v
                return v
            last = self._accepted[id(handle)]
            if isinstance(handle, viser.GuiDropdownHandle) and last not in handle.options:
                last = handle.options[0]
            return last

    def _guard(self, handle) -> None:
        """Put a rejected value back to the accepted one, on the server and every client."""
        good = self.accepted(handle)
        if handle.value != good:
            handle.value = good

    def time_scale(self) -> float:
        """Requested time scale, simulated s per wall s."""
        return 10.0 ** float(self.accepted(self.h.time_scale))

    def gui_overrides(self) -> dict[str, Any]:
        """Dotted-key overrides the handles stand for (on the preset's scene)."""
        with self._lock:
            base = self._preset.base
            n = int(self.accepted(self.h.modes))
            factor = 10.0 ** float(self.accepted(self.h.stiffness))
            out: dict[str, Any] = {"cart.mass": float(self.accepted(self.h.mass))}
            for key in body_of(base).stiffness_keys:     # E of a plate, EI and GJ of the truss
                section, name = key.split(".")
                out[key] = getattr(getattr(base, section), name) * factor
            out.update({"plate.modes": n, "initial.eta1": float(self.accepted(self.h.eta1))})
            if base.drive.enabled:
                out.update({"drive.target": float(self.accepted(self.h.target)),
                            "drive.top_speed": float(self.accepted(self.h.top_speed)),
                            "drive.kp": float(self.accepted(self.h.kp)),
                            "drive.kd": float(self.accepted(self.h.kd))})
            for k in base.initial.eta:            # modes beyond n are dropped, the rest set below
                if k >= 2:
                    out[f"initial.eta{k}"] = 0.0
            for k, v in self._other_etas.items():
                out[f"initial.eta{k}"] = v
            method = str(self.accepted(self.h.method))
            out["solver.method"] = method
            out["solver.stabilization"] = str(self.accepted(self.h.stabilization))
            out["solver.formulation"] = str(self.accepted(self.h.formulation))
            if method in FIXED_STEP and not self._preset.scene().solver.dt > 0:
                out["solver.dt"] = DEFAULT_FIXED_DT
            return {key: v for key, v in out.items() if not (key.startswith("initial.eta") and
                                                            int(key[len("initial.eta"):]) > n)}

    def current_spec(self) -> RunRequest:
        """The run the handles describe now."""
        with self._lock:
            return self._preset.spec(self.gui_overrides())

    def eta1_equivalent(self) -> str:
        """Readout text: the requested eta1 as a midpoint deflection (written by the render loop)."""
        from .readouts import eta1_equivalent_text

        with self._lock:
            base = self._preset.base
            mid = self._mid_per_eta1
        model = self.runner.latest().model        # the running model's mode 1, when it is this preset's body
        if model is not None and _same_shapes(model.scene.plate, base.plate):
            mid = float(model.mid_row[0])
        body = body_of(base).noun
        return eta1_equivalent_text(float(self.accepted(self.h.eta1)), mid, body)

    # ---- callbacks -------------------------------------------------------------------------------------
    def _post(self) -> None:
        received = time.perf_counter()
        with self._lock:
            if self._suspended:
                return
            spec = self.current_spec()
            if spec == self._posted:              # e.g. a rejected value put back: no restart
                return
            self._posted = spec
        self.runner.post_restart(spec, received)

    def _on_model_change(self, _event) -> None:
        self._post()

    def _on_modes(self, _event) -> None:
        with self._lock:
            outer, self._suspended = self._suspended, True
            try:
                opts = _other_mode_options(self._preset.base, int(self.accepted(self.h.modes)))
                if tuple(self.h.other_mode.options) != opts:
                    keep = self.h.other_mode.value if self.h.other_mode.value in opts else opts[0]
                    self.h.other_mode.options = opts
                    self.h.other_mode.value = keep
                    self._show_other_amplitude()
            finally:
                self._suspended = outer
        self._post()

    def _selected_other(self) -> int | None:
        v = self.accepted(self.h.other_mode)
        return int(v.split(" ")[0][3:]) if v.startswith("eta") else None

    def _show_other_amplitude(self) -> None:
        k = self._selected_other()
        self.h.other_amplitude.value = _clip(self._other_etas.get(k, 0.0), ETA_RANGE) if k else 0.0

    def _on_other_mode(self, _event) -> None:
        with self._lock:
            outer, self._suspended = self._suspended, True
            try:
                self._show_other_amplitude()
            finally:
                self._suspended = outer

    def _on_other_amplitude(self, _event) -> None:
        with self._lock:
            if self._suspended:
                return
            k = self._selected_other()
            if k is None:
                return
            self._other_etas[k] = float(self.accepted(self.h.other_amplitude))
        self._post()

    def _on_preset(self, _event) -> None:
        with self._lock:
            label = self.accepted(self.h.preset)
            if label == self._preset_label:      # a rejected value put back: nothing changed
                return
            self._preset_label = label
            preset = self.presets[label]
            self._preset = preset
            base = preset.base
            self._other_etas = {k: v for k, v in base.initial.eta.items() if k >= 2}
            self._mid_per_eta1 = midpoint_per_eta1(base)
            outer, self._suspended = self._suspended, True
            try:
                self.h.eta1.value = _clip(base.initial.eta.get(1, 0.0), ETA_RANGE)
                self.h.mass.value = _clip(base.cart.mass, MASS_RANGE)
                self.h.stiffness.value = 0.0
                self.h.modes.value = base.plate.modes
                solver = preset.scene().solver
                self.h.method.value = solver.method
                self.h.stabilization.value = solver.stabilization
                self.h.formulation.value = solver.formulation
                self._show_drive(base)
                lohi, value = exaggeration_for(base)
                if (self.h.exaggeration.min, self.h.exaggeration.max) != lohi:   # another kind of body
                    self.h.exaggeration.min, self.h.exaggeration.max = lohi
                    self.h.exaggeration.value = value
                opts = _other_mode_options(base, base.plate.modes)
                self.h.other_mode.options = opts
                self.h.other_mode.value = opts[0]
                self._show_other_amplitude()
            finally:
                self._suspended = outer
        self._post()

    def _show_drive(self, base: Scene) -> None:
        """Show the Drive folder for a scene with a drive, with its values (the target's range: the body's length)."""
        h, d = self.h, base.drive
        h.drive_folder.visible = bool(d.enabled)
        if not d.enabled:
            return
        length = base.plate.length_x
        if h.target.max != length:
            h.target.max = length
        h.target.value = _clip(d.target, (0.0, length))
        h.top_speed.value = _clip(d.top_speed, TOP_SPEED_RANGE)
        h.kp.value = _clip(d.kp, KP_RANGE)
        h.kd.value = _clip(d.kd, KD_RANGE)

    def _on_play(self, _event) -> None:
        with self._lock:
            self._playing = not self._playing
            playing = self._playing
        self.runner.post_playing(playing)

    def _on_step(self, _event) -> None:
        with self._lock:
            self._playing = False
        self.runner.post_playing(False)
        self.runner.post_step()


__all__ = ["Controls", "GuiHandles", "build_gui", "midpoint_per_eta1", "DEFAULT_TIME_SCALE"]
