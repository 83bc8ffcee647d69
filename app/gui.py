"""The control panel: handles gathered in one dataclass, and the callbacks that post intents.

:func:`build_gui` makes every element once (server-wide, so all browsers share
them); :class:`Controls` attaches the callbacks.  A callback never touches the
simulation: it reads the handle values, builds a :class:`~tricontact.app.run_request.RunRequest`
and posts it to the :class:`~tricontact.app.sim_thread.SimThread` (which coalesces rapid
changes), or posts a view, camera or export request.  Readouts (status, charts, the eta1
equivalent, the stiffness, the method note, the timeline line) are written by the render
loop alone, from texts the controls keep.

Units: eta in sqrt(kg) m, mass kg (the slider spans the preset's cart mass / 10 to x 10: :func:`mass_range`), stiffness as log10 of the factor on the preset's
Young's modulus (for the truss: on its bending and torsional stiffnesses; its readout
gives the factor and the stiffnesses in SI), time scale as a factor ("5x": simulated s per
wall s), the drive's target in m, top speed m/s, gains N/m and N s/m, the step dt in s.

Sliders per scene: every slider means the same for every preset where it applies.
eta1 is mode 1's initial amplitude whatever the basis (the plate's (1,1), the truss's
first bending mode z1); its readout gives the midpoint deflection with the running
model's mode.  The "Other mode" entries name the analytic plate's (i,k) or the
truss's modes (z1, y1, t1 ...).  The Drive folder is shown only for a scene with a
drive (``drive.enabled``), with the controls that act on it (:func:`drive_kind`): a PD drive's
target, top speed and gains; a prescribed crossing's speed and what its end does (pause or loop);
its values are ignored otherwise.  The jargon (eta in sqrt(kg) m, the log10 stiffness, the mode
count, the Method folder) sits behind the closed :data:`ADVANCED_FOLDER` fold.

The Method folder's dropdowns are checked as a set by the model's own validation
(:mod:`tricontact.app.method_choice`): picking a method brings the nearest accepted
stabilisation and formulation with it (trig: inertial, none); a stabilisation or formulation
the model refuses with the method is put back to the running value, the reason shown under the
dropdowns.  A fixed-step method shows its step dt, the others their tolerance.

Classroom (``presenter`` mode): only presenters change the run.  A viewer's change is put back
and answered with a message; the view buttons (camera) and the exports stay open to everyone.

Size: one module (~1160 lines; :func:`build_gui` ~110 lines) because the handles and the callbacks
that read them are one contract: :func:`build_gui` makes every element in the order the panel shows
them, and :class:`Controls` is the only code that reads them; splitting the panel's folders into
modules would spread that one dataclass's writers over several files.  The Energy and Modes panels,
which hold no run parameter, are built by their own modules (:mod:`tricontact.app.energy_panel`,
:mod:`tricontact.app.mode_panel`).
"""
from __future__ import annotations

import dataclasses
import json
import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import viser

from tricontact.sim import FIXED_STEP, FORMULATIONS, METHODS, STABILIZATIONS, Scene, body_of

from .method_choice import DEFAULT_FIXED_DT, MethodSet, compatible_set, refusal
from .readouts import CHARTS, chart_series, eta1_equivalent_text, stiffness_text
from .run_request import Preset, RunRequest
from .sim_thread import DEFAULT_TIME_SCALE, SimThread, Snapshot
from .teaching import TEACHING_MARKDOWN
from .timeline import SAMPLE_DT
from .energy_panel import EnergyPanelHandles, build_energy_panel
from .mode_panel import ModePanelHandles, build_mode_panel, mode_names
from .units import factor_text, nice_125

#: Modal amplitude slider range, sqrt(kg) m (eta1 = -20 in the paper deflects the midpoint by 0.30 m).
ETA_RANGE = (-60.0, 60.0)
#: Modal amplitude slider step, sqrt(kg) m.
ETA_STEP = 0.5
#: Cart mass slider: from the preset's cart mass divided by this factor to multiplied by it (the paper's
#: 100 kg: 10 to 1000 kg; the moving-load's 10 g: 1 to 100 g; the MT's 900 kg: 90 to 9000 kg) ...
MASS_FACTOR = 10.0
#: ... in steps of the 1-2-5 number at or below the preset's mass over this (100 kg: 1 kg; 10 g: 0.1 g).
MASS_STEPS = 100.0
#: Stiffness slider: log10 of the factor on Young's modulus, range and step.
STIFFNESS_LOG_RANGE = (-2.0, 2.0)
STIFFNESS_LOG_STEP = 0.05
#: Time scales offered, simulated s per wall s (a 1-2-5 series within the thread's range); a
#: --time-scale off the series is added to them.
TIME_SCALES = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)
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
#: Speed slider of a prescribed constant-speed crossing (drive.mode = "prescribed", profile = "constant"):
#: range and step, m/s (the moving load's 2 m/s sits in the lower part).
SPEED_RANGE = (0.1, 10.0)
SPEED_STEP = 0.1
#: What a run whose prescribed travel ends does at its end (the teacher's choice).
END_ACTIONS = ("pause", "loop")
#: Step input of fixed-step methods: range and increment, s.
DT_RANGE = (1e-4, 1.0)
DT_STEP = 1e-4
#: Tolerances offered to the adaptive methods (a scene's own is added to them).
TOLERANCES = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
#: Camera views (buttons; each browser moves its own camera).
CAMERA_VIEWS = ("Overview", "Cart close-up", "Along the rail", "Follow the cart")
#: The charts' axes: x, then y wide enough for a signed value of four digits and a decimal point (px), with
#: ticks at least ``space`` px apart (uPlot's default 30 px leaves a chart this short one tick, "0").
CHART_AXES = ({}, {"size": 64, "space": 16})
#: The charts' width over height.
CHART_ASPECT = 2.0
#: Export buttons' kinds.
EXPORT_HTML, EXPORT_CSV, EXPORT_PNG = "html", "csv", "png"

#: The play button's label while the run plays (a press pauses it) and while it is paused.
PAUSE_TEXT, PLAY_TEXT = "Pause", "Play"

#: Steps through the history (a button group, and the keys "," and "."): one sample, SAMPLE_DT s, back or on.
HISTORY_LABEL = "Step through history"
HISTORY_BACK, HISTORY_ON = f"◀ {SAMPLE_DT:g} s", f"{SAMPLE_DT:g} s ▶"
#: Slow-motion presets (a button group): time scales, s per s, that set the time-scale dropdown.
SLOW_MOTION_LABEL = "Slow motion"
SLOW_MOTION = (0.1, 0.2, 0.5, 1.0)
#: The keyboard's shortcuts, as the panel lists them: key (``KeyboardEvent.key``) -> the button it presses.  The
#: arrow keys are taken from viser's camera (which keeps W, A, S, D, Q, E and the mouse); "," and "." as in video
#: players.
KEYS = {" ": (PLAY_TEXT, PAUSE_TEXT), "ArrowLeft": (HISTORY_BACK,), "ArrowRight": (HISTORY_ON,),
        ",": (HISTORY_BACK,), ".": (HISTORY_ON,)}


def keys_html() -> str:
    """The panel's key list, with the script that presses a button for a key (:data:`KEYS`).

    viser 1.1.1 has no keyboard hook for the app, and its HTML element sets ``innerHTML``, where a
    ``<script>`` does not run but an image's ``onerror`` does: a data URL that is no image runs the handler
    once per page, which installs one ``keydown`` listener on the window, in the capture phase, so that a key it
    takes reaches no other listener (viser's camera listens on the document).  A key typed into a text field,
    with a modifier, or on a focused button (which presses it itself) is left alone."""
    table = json.dumps(KEYS, ensure_ascii=False).replace('"', "&quot;")
    script = ("if(!window.tricontactKeys){window.tricontactKeys=1;var K=" + table + ";"
              "window.addEventListener('keydown',function(e){var t=e.target,w=K[e.key];"
              "if(!w||e.ctrlKey||e.metaKey||e.altKey||e.repeat)return;"
              "if(t&&(t.isContentEditable||/^(INPUT|TEXTAREA|SELECT|BUTTON)$/.test(t.tagName)))return;"
              "var b=[].slice.call(document.querySelectorAll('button')).find(function(x){"
              "return w.indexOf(x.textContent.trim())>=0});if(b){e.preventDefault();e.stopPropagation();b.click();}"
              "},true);}")
    return ('<div style="font-size:0.8em;opacity:0.75">Keys: Space play / pause · ← → (or , .) step back / on '
            f'through the history<img alt="" src="data:," style="display:none" onerror="{script}"></div>')


#: The fold that holds the jargon (modal amplitudes in sqrt(kg) m, log10 stiffness, mode counts, the
#: integrator and its formulation), closed at start.
ADVANCED_FOLDER = "Advanced"

#: Labels the tests use.
MASS_LABEL = "Cart mass (kg)"
ETA1_LABEL = "eta1 (sqrt(kg) m)"
STIFFNESS_LABEL = "Stiffness log10(E/E0)"
TIME_SCALE_LABEL = "Time scale"
MODES_LABEL = "Plate modes"
EXAGGERATION_LABEL = "Exaggeration (view)"
OTHER_MODE_LABEL = "Other mode"
OTHER_AMPLITUDE_LABEL = "Its amplitude (sqrt(kg) m)"
METHOD_LABEL = "Integrator"
STABILIZATION_LABEL = "Stabilisation"
FORMULATION_LABEL = "Formulation"
DT_LABEL = "Step dt (s)"
TOL_LABEL = "Tolerance"
TARGET_LABEL = "Target station (m)"
TOP_SPEED_LABEL = "Top speed (m/s)"
KP_LABEL = "kp (N/m)"
KD_LABEL = "kd (N s/m)"
SPEED_LABEL = "Speed (m/s)"
END_LABEL = "At the end"
VIEW_T_LABEL = "View t (s)"
CAMERA_LABEL = "Camera"


@dataclass
class GuiHandles:
    """Every GUI element of the app (server-wide)."""

    play: viser.GuiButtonHandle
    step: viser.GuiButtonHandle
    reset: viser.GuiButtonHandle
    preset: viser.GuiDropdownHandle
    time_scale: viser.GuiDropdownHandle
    eta1: viser.GuiSliderHandle
    eta1_equivalent: viser.GuiMarkdownHandle
    other_mode: viser.GuiDropdownHandle
    other_amplitude: viser.GuiSliderHandle
    mass: viser.GuiSliderHandle
    stiffness: viser.GuiSliderHandle
    stiffness_readout: viser.GuiMarkdownHandle
    modes: viser.GuiSliderHandle
    method: viser.GuiDropdownHandle
    stabilization: viser.GuiDropdownHandle
    formulation: viser.GuiDropdownHandle
    dt: viser.GuiNumberHandle
    tol: viser.GuiDropdownHandle
    method_note: viser.GuiMarkdownHandle
    exaggeration: viser.GuiSliderHandle
    show_forces: viser.GuiCheckboxHandle
    show_trace: viser.GuiCheckboxHandle
    show_colours: viser.GuiCheckboxHandle
    camera: viser.GuiButtonGroupHandle
    legend: viser.GuiMarkdownHandle
    colour_bar: viser.GuiHtmlHandle
    status: viser.GuiMarkdownHandle
    charts: dict[str, viser.GuiUplotHandle]
    teaching: viser.GuiMarkdownHandle
    drive_folder: viser.GuiFolderHandle
    target: viser.GuiSliderHandle
    top_speed: viser.GuiSliderHandle
    kp: viser.GuiSliderHandle
    kd: viser.GuiSliderHandle
    speed: viser.GuiSliderHandle
    end_action: viser.GuiDropdownHandle
    view_t: viser.GuiSliderHandle
    live: viser.GuiButtonHandle
    resume: viser.GuiButtonHandle
    timeline_info: viser.GuiMarkdownHandle
    export_html: viser.GuiButtonHandle
    export_csv: viser.GuiButtonHandle
    export_png: viser.GuiButtonHandle
    export_info: viser.GuiMarkdownHandle
    classroom: viser.GuiMarkdownHandle
    energy: EnergyPanelHandles
    mode_panel: ModePanelHandles
    advanced: viser.GuiFolderHandle
    slow_motion: viser.GuiButtonGroupHandle
    keys: viser.GuiHtmlHandle
    history_step: viser.GuiButtonGroupHandle


def time_scale_text(x: float) -> str:
    """A time-scale dropdown entry: 5.0 -> "5x"."""
    return factor_text(x)


def time_scale_options(start: float) -> tuple[str, ...]:
    """The time-scale entries: :data:`TIME_SCALES`, plus ``start`` (s per s) when it is off the series."""
    values = sorted(set(TIME_SCALES) | {float(start)})
    return tuple(time_scale_text(v) for v in values)


def tol_text(tol: float) -> str:
    return f"{tol:.0e}".replace("e-0", "e-")


def tol_options(tol: float) -> tuple[str, ...]:
    """The tolerance entries: :data:`TOLERANCES` and ``tol`` (the running scene's), loosest first."""
    values = sorted(set(TOLERANCES) | {float(tol)}, reverse=True)
    return tuple(tol_text(v) for v in values)


def build_gui(server: viser.ViserServer, presets: dict[str, Preset], start: str, time_scale: float,
              exaggeration: float = DEFAULT_EXAGGERATION) -> GuiHandles:
    """Create the control panel for the preset ``start``; returns its handles."""
    scene = presets[start].base
    gui = server.gui
    classroom = gui.add_markdown("", visible=False)
    with gui.add_folder("Simulation"):
        play = gui.add_button(PAUSE_TEXT, icon=viser.Icon.PLAYER_PAUSE, hint="play or pause the run (its label "
                              "says what a press does)")
        step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT,
                              hint="pause and advance by one output interval (output.dt_out)")
        reset = gui.add_button("Reset", icon=viser.Icon.REFRESH, hint="restart from t = 0 with the values below")
        preset = gui.add_dropdown("Preset", tuple(presets), initial_value=start)
        ts = gui.add_dropdown(TIME_SCALE_LABEL, time_scale_options(time_scale),
                              initial_value=time_scale_text(time_scale),
                              hint="simulated seconds per wall-clock second")
        slow = gui.add_button_group(SLOW_MOTION_LABEL, tuple(time_scale_text(x) for x in SLOW_MOTION),
                                    hint="set the time scale to a slow motion (or back to real time)")
        keys = gui.add_html(keys_html())
    with gui.add_folder("Timeline"):
        view_t = gui.add_slider(VIEW_T_LABEL, 0.0, 1.0, SAMPLE_DT, 0.0,
                                hint="drag to pause and show an earlier instant of the history")
        history_step = gui.add_button_group(HISTORY_LABEL, (HISTORY_BACK, HISTORY_ON),
                                            hint="pause and show the history one sample earlier or later")
        with gui.add_folder("", expand_by_default=True):
            live = gui.add_button("Back to live", icon=viser.Icon.PLAYER_PLAY,
                                  hint="leave the history and play the live run on")
            resume = gui.add_button("Resume from here", icon=viser.Icon.ARROW_FORK,
                                    hint="restart from the instant shown, with the sliders' values (a what-if)")
        timeline_info = gui.add_markdown("")
        export_html = gui.add_button("Export replay (HTML)", icon=viser.Icon.DOWNLOAD,
                                     hint="the history as one HTML file that plays offline, with the "
                                          "parameters and the Fig. 4 plot")
        export_csv = gui.add_button("Export history (CSV)", icon=viser.Icon.TABLE,
                                    hint="every channel of the history, one row per sample")
        export_png = gui.add_button("Export plot (PNG)", icon=viser.Icon.PHOTO,
                                    hint="the paper's Fig. 4 panels of the history (X, roll, pitch, w_mid)")
        export_info = gui.add_markdown("")
    with gui.add_folder("Model (changes restart the run)"):
        lo, hi, mass_step = mass_range(scene)
        mass = gui.add_slider(MASS_LABEL, lo, hi, mass_step, _clip(scene.cart.mass, (lo, hi)),
                              hint=f"the preset's cart mass / {MASS_FACTOR:g} to x {MASS_FACTOR:g}")
    advanced = gui.add_folder(ADVANCED_FOLDER, expand_by_default=False)
    with advanced, gui.add_folder("Initial modes and stiffness (changes restart the run)"):
        eta0 = scene.initial.eta.get(1, 0.0)
        eta1 = gui.add_slider(ETA1_LABEL, *ETA_RANGE, ETA_STEP, _clip(eta0, ETA_RANGE),
                              hint="initial amplitude of mode 1: the plate's (1,1), the truss's z1")
        eta1_eq = gui.add_markdown("")
        modes_now = scene.plate.modes
        other = gui.add_dropdown(OTHER_MODE_LABEL, _other_mode_options(scene, modes_now))
        other_amp = gui.add_slider(OTHER_AMPLITUDE_LABEL, *ETA_RANGE, ETA_STEP, 0.0,
                                   hint="initial amplitude of the mode chosen above")
        lo, hi = STIFFNESS_LOG_RANGE
        stiff = gui.add_slider(STIFFNESS_LABEL, lo, hi, STIFFNESS_LOG_STEP, 0.0,
                               marks=_log_marks(lo, hi, lambda x: f"x{x:g}"),
                               hint="log10 of the factor on the preset's Young's modulus E0 "
                                    "(the truss: on its EI and GJ)")
        stiff_readout = gui.add_markdown("")
        modes = gui.add_slider(modes_label(scene), 1, max(MAX_MODES_SLIDER, modes_now), 1, modes_now)
    with gui.add_folder("Drive (changes restart the run)") as drive_folder:
        d, length = scene.drive, scene.plate.length_x
        target = gui.add_slider(TARGET_LABEL, 0.0, length, TARGET_STEP, _clip(d.target, (0.0, length)),
                                hint="station s the drive moves the cart to: material x of contact A on rail 1")
        top_speed = gui.add_slider(TOP_SPEED_LABEL, *TOP_SPEED_RANGE, TOP_SPEED_STEP,
                                   _clip(d.top_speed, TOP_SPEED_RANGE), hint="cruise speed of the reference")
        kp = gui.add_slider(KP_LABEL, *KP_RANGE, KP_STEP, _clip(d.kp, KP_RANGE), hint="position gain")
        kd = gui.add_slider(KD_LABEL, *KD_RANGE, KD_STEP, _clip(d.kd, KD_RANGE), hint="velocity gain")
        speed = gui.add_slider(SPEED_LABEL, *SPEED_RANGE, SPEED_STEP, _clip(abs(d.speed), SPEED_RANGE),
                               hint="the prescribed speed of the crossing (to the same end station at any speed)")
        end_action = gui.add_dropdown(END_LABEL, END_ACTIONS, initial_value=END_ACTIONS[0],
                                      hint="what the run does when the crossing is done: pause, or start again")
    drive_folder.visible = bool(scene.drive.enabled)
    _drive_visibility(scene, target, top_speed, kp, kd, speed, end_action)
    solver = presets[start].scene().solver
    with advanced, gui.add_folder("Method (changes restart the run)"):
        method = gui.add_dropdown(METHOD_LABEL, METHODS, initial_value=solver.method,
                                  hint="time integrator; rk4, midpoint, trig, trig4 and trig6 are fixed-step (dt)")
        stab = gui.add_dropdown(STABILIZATION_LABEL, STABILIZATIONS, initial_value=solver.stabilization,
                                hint="constraint stabilisation; 'none' runs a stabilised reference beside it "
                                     "when the method takes one")
        form = gui.add_dropdown(FORMULATION_LABEL, FORMULATIONS, initial_value=solver.formulation,
                                hint="eliminated: the paper's approach 1; augmented: approach 2; inertial: "
                                     "the cart in inertial coordinates")
        dt0 = solver.dt if solver.dt > 0 else DEFAULT_FIXED_DT
        dt = gui.add_number(DT_LABEL, _clip(dt0, DT_RANGE), min=DT_RANGE[0], max=DT_RANGE[1], step=DT_STEP,
                            hint="step of the fixed-step method, s", visible=solver.method in FIXED_STEP)
        tol = gui.add_dropdown(TOL_LABEL, tol_options(solver.tol), initial_value=tol_text(solver.tol),
                               hint="local relative error tolerance of the adaptive method",
                               visible=solver.method not in FIXED_STEP)
        method_note = gui.add_markdown("")
    with gui.add_folder("View"):
        camera = gui.add_button_group(CAMERA_LABEL, CAMERA_VIEWS)
        lohi, preset_value = exaggeration_for(scene)
        exag = gui.add_slider(EXAGGERATION_LABEL, *lohi, EXAGGERATION_STEP,
                              _clip(exaggeration if lohi == EXAGGERATION_RANGE else preset_value, lohi),
                              hint="drawn deflection = factor x simulated deflection; the cart follows")
        colours = gui.add_checkbox("Colour by deflection", True,
                                   hint="the body's surface coloured by its normal deflection (scale below)")
        colour_bar = gui.add_html("")
        forces = gui.add_checkbox("Contact-force arrows", True)
        legend = gui.add_markdown("")
        trace = gui.add_checkbox("Trace of the cart", True,
                                 hint="the path of the cart's mass centre, drawn on the surface")
    with gui.add_folder("Readouts"):
        status = gui.add_markdown("starting the simulation ...")
        charts = {}
        for key in CHARTS:
            data, series, title, bands = chart_series({"t": np.zeros(1), CHARTS[key][0]: np.zeros(1)}, key, scene)
            charts[key] = gui.add_uplot(data=data, series=series, bands=bands, scales={"x": {"time": False}},
                                        title=title, aspect=CHART_ASPECT, legend={"show": False},   # the title names it
                                        axes=CHART_AXES)
    energy = build_energy_panel(gui, scene)
    mode_panel = build_mode_panel(gui, scene)
    with gui.add_folder("About this model", expand_by_default=False):
        teaching = gui.add_markdown(TEACHING_MARKDOWN)
    return GuiHandles(play, step, reset, preset, ts, eta1, eta1_eq, other, other_amp, mass, stiff, stiff_readout,
                      modes, method, stab, form, dt, tol, method_note, exag, forces, trace, colours, camera, legend,
                      colour_bar, status, charts, teaching, drive_folder, target, top_speed, kp, kd, speed, end_action,
                      view_t, live,
                      resume, timeline_info, export_html, export_csv, export_png, export_info, classroom, energy, mode_panel,
                      advanced, slow, keys, history_step)


#: Joins a dropdown entry's asked value and what ran when they differ ("auto → trig4, dt 0.1 s").
RAN_ARROW = " → "


def canonical(value):
    """A dropdown value without the "what ran" it may show (:data:`RAN_ARROW`): "auto → trig4" -> "auto"."""
    return value.split(RAN_ARROW)[0] if isinstance(value, str) else value


def run_scene(snap: Snapshot) -> Scene | None:
    """The scene as run of a snapshot: ``auto``'s plan applied and its pick named (``solver.method`` the
    method that ran, with its step or tolerance), so that a headless run of it repeats the run; None
    before the first run."""
    scene = snap.solver_scene
    if scene is None:
        return None
    if scene.solver.method == "auto" and snap.method and snap.method != "auto":
        scene = scene.replace(**{"solver.method": snap.method})
    return scene


def ran_labels(snap: Snapshot) -> dict[str, str]:
    """What the Method dropdowns show of a run where it differs from what was asked: ``{"method":
    "auto → trig4, dt 0.1 s", "stabilization": "projection → none", ...}`` (empty when nothing differs)."""
    ran = run_scene(snap)
    if ran is None or snap.spec is None:
        return {}
    asked = {**{f"solver.{k}": getattr(snap.spec.base.solver, k) for k in ("method", "stabilization", "formulation")},
             **dict(snap.spec.overrides)}
    out = {}
    rs = ran.solver
    if asked["solver.method"] == "auto":
        step = f"dt {rs.dt:g} s" if rs.method in FIXED_STEP else f"tol {rs.tol:g}"
        out["method"] = f"auto{RAN_ARROW}{rs.method}, {step}"
    for key in ("stabilization", "formulation"):
        if getattr(rs, key) != asked[f"solver.{key}"]:
            out[key] = f"{asked[f'solver.{key}']}{RAN_ARROW}{getattr(rs, key)}"
    return out


def drive_kind(scene: Scene) -> str:
    """How a scene's drive runs: "" (none), "controlled" (the PD law), "prescribed-constant" (a crossing at a
    prescribed constant speed) or "prescribed-trapezoid" (a prescribed move to the target)."""
    d = scene.drive
    if not d.enabled:
        return ""
    return "controlled" if d.mode != "prescribed" else f"prescribed-{d.profile}"


def _drive_visibility(scene: Scene, target, top_speed, kp, kd, speed, end_action) -> None:
    """Show only the drive controls that act on the run: a PD's target, speed and gains; a prescribed
    move's target and speed (no gains); a prescribed crossing's speed and what its end does."""
    kind = drive_kind(scene)
    shown = {"controlled": (target, top_speed, kp, kd), "prescribed-trapezoid": (target, top_speed, end_action),
             "prescribed-constant": (speed, end_action)}.get(kind, ())
    for h in (target, top_speed, kp, kd, speed, end_action):
        want = any(h is x for x in shown)
        if h.visible != want:
            h.visible = want


def _log_marks(lo: float, hi: float, fmt) -> tuple[tuple[float, str], ...]:
    return tuple((float(e), fmt(10.0**e)) for e in range(int(math.ceil(lo)), int(math.floor(hi)) + 1))


def modes_label(scene: Scene) -> str:
    """The mode-count slider's label, with the body's noun ("Plate modes", "Truss modes")."""
    return f"{body_of(scene).noun.capitalize()} modes"


def exaggeration_for(scene: Scene) -> tuple[tuple[float, float], float]:
    """The exaggeration slider's range and default for a scene's body (its registry entry: the truss
    deflects by micrometres, a plate by tenths of a metre)."""
    default, lohi = body_of(scene).exaggeration
    return lohi, default


def mass_range(scene: Scene) -> tuple[float, float, float]:
    """The cart mass slider's ``(min, max, step)`` for a preset, kg: its cart mass over and times
    :data:`MASS_FACTOR`, in steps of a 1-2-5 number (:data:`MASS_STEPS` of them or a few more per mass)."""
    m = float(scene.cart.mass)
    return (float(f"{m / MASS_FACTOR:.12g}"), float(f"{m * MASS_FACTOR:.12g}"), nice_125(m / MASS_STEPS, up=False))


def display_digits(*values: float) -> int:
    """Decimals a slider shows and takes so that every one of ``values`` (its min, max, step, value) reads
    exactly (as viser sets them when it makes a slider; at most 7): 100 -> 0, 0.0001 -> 4."""
    digits = 0
    for x in values:
        while x != round(x, digits) and digits < 7:
            digits += 1
    return digits


def _clip(x: float, lohi: tuple[float, float]) -> float:
    return float(min(max(x, lohi[0]), lohi[1]))


def _other_mode_options(scene: Scene, n_modes: int) -> tuple[str, ...]:
    """Dropdown entries for modes 2..n: ``eta<k> (i,k)`` of the analytic plate, ``eta<k> (z2)`` of
    the truss, plain ``eta<k>`` of an FE or imported plate (its modes have no (i,k) in general)."""
    return mode_names(scene, n_modes)[1:] or (NO_OTHER_MODE,)


def _same_shapes(a, b) -> bool:
    """Whether two [plate] sections give the same mode shapes (the GUI changes only E and the count)."""
    return dataclasses.replace(a, youngs_modulus=b.youngs_modulus, modes=b.modes,
                               mode_file_youngs_modulus=b.mode_file_youngs_modulus) == b


def midpoint_per_eta1(scene: Scene) -> float:
    """Midpoint deflection (normal to the body) per unit eta1, m per sqrt(kg) m: the analytic
    plate's (1,1) mode (an FE plate's mode 1 is close to it), or the truss's mode 1."""
    p = scene.plate
    plate = body_of(scene).noun == "plate"       # an imported plate's mode file goes with its basis
    one = scene.replace(**{"plate.modes": 1, "plate.basis": "analytic" if plate else p.basis,
                           "plate.mode_file": "" if plate else p.mode_file})
    basis = body_of(one).build(one)
    return float(basis.evaluate(p.length_x / 2, p.length_y / 2).u[0, 2, 0])


#: Step of the central difference that gives A's speed along rail 1 from a state (q, v): the cart's
#: points moved by +-this many seconds of their velocity (truncation ~1e-8 of their curvature,
#: rounding ~1e-11 m/s for positions ~ 10 m).
RAIL_SPEED_STEP = 1e-4
#: A's material x (xi1) and its b1 x may differ by this much for A's speed along the rail to be the
#: rate of xi1 (a body whose modes do not move its surface along x; rounding and the constraint
#: residual only), m.
IN_PLANE_TOL = 1e-7


def rail_speed(sample) -> float:
    """A's speed along rail 1 at a history sample, m/s: the rate of xi1, from the state alone.

    A2 on the cart is the plate point at material (xi1, rail 1) moved normal to the plate (a
    transverse body, checked by :func:`resume_refusal`), so its b1 x is xi1 and ``xi1_dot`` is the
    derivative of A2's x along the generalised velocity: ``dA2/dq . v`` by a central difference.
    """
    from tricontact.sim import cart_points_exact

    q, v, h = sample.q, sample.v, RAIL_SPEED_STEP
    return float((cart_points_exact(sample.model, q + h * v)[0, 0] - cart_points_exact(sample.model, q - h * v)[0, 0])
                 / (2 * h))


def resume_overrides(sample, modes: int | None = None) -> dict[str, Any]:
    """Initial conditions that start a run at a history sample's state (:class:`tricontact.app.timeline.Sample`):
    each plate mode's eta and eta_dot (the first ``modes`` of them: a run with fewer modes drops the
    rest, one with more starts them at rest; the assembly puts the cart back on the plate), A's
    station ``initial.a1_x`` (xi1, m) and its speed along rail 1 ``initial.cart_speed``
    (:func:`rail_speed`, m/s)."""
    n = min(sample.model.scene.plate.modes, sample.model.n_modes if modes is None else int(modes))
    eta, eta_dot = sample.q[6:6 + n], sample.v[6:6 + n]
    out: dict[str, Any] = {"initial.a1_x": float(sample.xi[0]), "initial.cart_speed": rail_speed(sample),
                           "initial.static": False}
    for k in range(n):
        out[f"initial.eta{k + 1}"] = float(eta[k])
        out[f"initial.eta_dot{k + 1}"] = float(eta_dot[k])
    return out


def resume_refusal(snap) -> str | None:
    """Why the instant shown cannot be resumed from, or None: a run resumed from an instant starts
    at a new t = 0 from initial conditions that hold A's station and speed on rail 1, so the cart
    must be on the rails and nothing may run on the clock (a drive, a moving base, a load)."""
    from tricontact.sim import work_sources

    if snap.model is None or not snap.viewing:
        return "drag the timeline to the instant to resume from first"
    if snap.model.layout.n_xi != 4:
        return ("the scene's initial conditions hold the cart's station on the rails only: a planar cart's "
                "position and yaw cannot be resumed; Reset restarts it from t = 0")
    if snap.model.scene.cart.modes > 0:
        return ("a flexible cart's legs: their elastic state is not among the scene's initial conditions, so "
                "the instant cannot be resumed; Reset restarts it from t = 0")
    from tricontact.sim import cart_points_exact, material_points

    if abs(cart_points_exact(snap.model, snap.q)[0, 0] - material_points(snap.model, snap.xi)[0, 0]) > IN_PLANE_TOL:
        return ("the body's modes move its surface along the rail, so A's speed is not the rate of its station; "
                "Reset restarts it from t = 0")
    sources = work_sources(snap.model)
    if sources:
        who = " and ".join({"base": "the moving base", "drive": "the drive, damping or loads"}[k] for k in sources)
        return (f"{who} run on the run's clock, which a resumed run would start again at t = 0; "
                "Reset restarts the scene from t = 0")
    return None


class Controls:
    """Wires the GUI to the simulation thread: callbacks only build specs and post them.

    Callbacks run on viser's pool threads, or synchronously in the caller when a
    handle's value is set from Python; the re-entrant lock guards the few values
    kept here (the preset, the other modes' amplitudes, the method set, the notes)
    and the suspension flag used while a preset rewrites the sliders.

    A client can send any value for any control: viser checks it neither against
    a slider's range nor against a dropdown's options.  Every value is read
    through :meth:`accepted`, which rejects such a value (the last valid one
    stands), and a guard callback writes the accepted value back to all clients.

    Parameters
    ----------
    handles, runner, presets, start : the panel, the simulation thread, the presets, the first preset.
    camera_sink : ``camera_sink(client, view)`` -- a camera view asked for by a client (None: from Python).
    export_sink : ``export_sink(client, kind)`` -- an export (:data:`EXPORT_HTML`, :data:`EXPORT_CSV`).
    presenter : bool -- classroom mode: only presenters (:meth:`admit`) change the run.
    """

    def __init__(self, handles: GuiHandles, runner: SimThread, presets: dict[str, Preset], start: str,
                 camera_sink: Callable[[Any, str], None] | None = None,
                 export_sink: Callable[[Any, str], None] | None = None, presenter: bool = False):
        self.h = handles
        self.runner = runner
        self.presets = presets
        self.camera_sink = camera_sink
        self.export_sink = export_sink
        self.presenter_mode = bool(presenter)
        self._presenters: set[int] = set()
        self._lock = threading.RLock()
        self._local = threading.local()           # .programmatic: a readout write, not a user's move
        self._preset = presets[start]
        self._other_etas: dict[int, float] = {k: v for k, v in self._preset.base.initial.eta.items() if k >= 2}
        self._mid_per_eta1 = midpoint_per_eta1(self._preset.base)
        self._suspended = False
        self._playing = runner.latest().playing
        self._method_note = ""
        self._timeline_note = ""
        self._export_note = ""
        self._view_asked_at = -math.inf           # perf_counter() stamp of the last view a user asked for
        #: The timeline slider's ``update_timestamp`` (viser's, of its last value change) that the controls
        #: have taken: of the program's own last write, or of the user's move whose callback has run.
        self._view_stamp = handles.view_t.update_timestamp
        self._viewing = False                      # the timeline shows an instant of the history
        self._pending = False                      # values changed meanwhile, not yet posted
        self._notes: deque[tuple[Any, str]] = deque(maxlen=64)    # (client, text) for the render loop to deliver
        h = handles
        self._preset_label = start
        self._scale_before: float | None = None   # the time scale set before a preset with its own (s per s)
        self._method_handles = (h.method, h.stabilization, h.formulation)
        self._guarded = (h.time_scale, h.eta1, h.other_amplitude, h.mass, h.stiffness, h.modes, h.exaggeration,
                         h.preset, h.other_mode, h.method, h.stabilization, h.formulation, h.dt, h.tol,
                         h.target, h.top_speed, h.kp, h.kd, h.speed, h.end_action, h.view_t)
        self._accepted: dict[int, Any] = {id(g): g.value for g in self._guarded}
        self._running_set = self.method_set()     # the accepted method set the last post carried
        self._chosen = self._running_set          # the stabilisation and formulation the user chose last
        #: Controls that change the run (refused to viewers in classroom mode).
        self._run_controls = {id(x) for x in (h.time_scale, h.eta1, h.other_amplitude, h.mass, h.stiffness, h.modes,
                                             h.preset, h.other_mode, h.method, h.stabilization, h.formulation, h.dt,
                                             h.tol, h.target, h.top_speed, h.kp, h.kd, h.speed, h.end_action,
                                             h.view_t, h.play, h.step, h.slow_motion, h.history_step,
                                             h.reset, h.live, h.resume)}
        for g in self._guarded:
            g.on_update(lambda event: self._guard(event))
        for handle in (h.eta1, h.mass, h.stiffness, h.dt, h.tol, h.target, h.top_speed, h.kp, h.kd, h.speed):
            handle.on_update(self._admitted(self._on_model_change))
        h.method.on_update(self._admitted(self._on_method))
        h.stabilization.on_update(self._admitted(self._on_stab_or_form))
        h.formulation.on_update(self._admitted(self._on_stab_or_form))
        h.modes.on_update(self._admitted(self._on_modes))
        h.other_mode.on_update(self._admitted(self._on_other_mode))
        h.other_amplitude.on_update(self._admitted(self._on_other_amplitude))
        h.preset.on_update(self._admitted(self._on_preset))
        h.time_scale.on_update(self._admitted(lambda _: self.runner.post_time_scale(self.time_scale())))
        h.end_action.on_update(self._admitted(lambda _: self.runner.post_end_action(self.end_action())))
        h.view_t.on_update(self._admitted(self._on_view))
        h.play.on_click(self._admitted(self._on_play))
        h.step.on_click(self._admitted(self._on_step))
        h.reset.on_click(self._admitted(self._on_reset))
        h.live.on_click(self._admitted(self._on_live))
        h.resume.on_click(self._admitted(self._on_resume))
        h.camera.on_click(self._on_camera)
        h.slow_motion.on_click(self._admitted(self._on_slow_motion))
        h.history_step.on_click(self._admitted(self._on_history_step))
        h.export_html.on_click(lambda event: self._on_export(event, EXPORT_HTML))
        h.export_csv.on_click(lambda event: self._on_export(event, EXPORT_CSV))
        h.export_png.on_click(lambda event: self._on_export(event, EXPORT_PNG))
        self._posted = self.current_spec()        # what create_app starts with

    # ---- classroom ---------------------------------------------------------------------------------------
    def admit(self, client_id: int) -> None:
        """Make a client a presenter (classroom mode: its changes are taken)."""
        with self._lock:
            self._presenters.add(int(client_id))

    def forget(self, client_id: int) -> None:
        """A client left: it is no longer a presenter."""
        with self._lock:
            self._presenters.discard(int(client_id))

    def may_change(self, client_id: int | None) -> bool:
        """Whether a change from ``client_id`` is taken (None: from Python, always)."""
        if not self.presenter_mode or client_id is None:
            return True
        with self._lock:
            return int(client_id) in self._presenters

    def refused(self, event, what: str = "You can move your camera and export the history; the change was "
                                         "put back.") -> bool:
        """True (and the viewer told why, ``what`` after the first sentence) when ``event`` comes from a
        viewer in classroom mode."""
        if self.may_change(getattr(event, "client_id", None)):
            return False
        self.note(event.client, f"This browser is a viewer: the presenter runs the simulation. {what}")
        return True

    def _admitted(self, callback):
        """``callback`` run only for an event this client may cause (the guard puts a viewer's value back)."""
        def run(event):
            if self.refused(event) or getattr(self._local, "programmatic", False):
                return
            callback(event)
        return run

    def note(self, client, text: str) -> None:
        """Queue a message for one client (None: nobody to tell); the render loop delivers it."""
        if client is not None:
            self._notes.append((client, text))

    def take_notes(self) -> list[tuple[Any, str]]:
        """The queued (client, text) messages (called by the render loop)."""
        out = []
        while self._notes:
            out.append(self._notes.popleft())
        return out

    # ---- what the handles ask for ----------------------------------------------------------------------
    def accepted(self, handle) -> Any:
        """``handle``'s value if it is in the slider's range (finite) or among the dropdown's
        options, else the last value that was (a value from a client is not checked by viser)."""
        v = handle.value
        if isinstance(handle, viser.GuiDropdownHandle):
            v = canonical(v)
            ok = v in [canonical(o) for o in handle.options]
        elif handle is self.h.view_t:          # any finite time: the history's nearest instant is shown (the
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)   # range lags it)
        else:
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and \
                (handle.min is None or handle.min <= v) and (handle.max is None or v <= handle.max)
        with self._lock:
            if ok:
                self._accepted[id(handle)] = v
                return v
            last = self._accepted[id(handle)]
            if isinstance(handle, viser.GuiDropdownHandle) and last not in [canonical(o) for o in handle.options]:
                last = canonical(handle.options[0])
            return last

    def _guard(self, event) -> None:
        """Put a rejected value back to the accepted one, on the server and every client (also a
        viewer's change in classroom mode, which is not accepted at all)."""
        handle = event.target
        if getattr(self._local, "programmatic", False):
            self.accepted(handle)
            return
        if not self.may_change(getattr(event, "client_id", None)):
            with self._lock:
                good = self._accepted[id(handle)]
        else:
            good = self.accepted(handle)
        if canonical(handle.value) != good:
            self._set(handle, good)

    def _set(self, handle, value) -> None:
        """Write a handle's value as the program (its callbacks ignore it)."""
        outer = getattr(self._local, "programmatic", False)
        self._local.programmatic = True
        try:
            if isinstance(handle, viser.GuiDropdownHandle) and value not in handle.options:
                value = next((o for o in handle.options if canonical(o) == value), value)   # its "what ran" entry
            handle.value = value
        finally:
            self._local.programmatic = outer
        with self._lock:
            self._accepted[id(handle)] = canonical(value)
            if handle is self.h.view_t:          # the program's value (a rejected one put back)
                self._view_stamp = handle.update_timestamp

    def show(self, handle, **props) -> None:
        """Write a readout control's properties (value, min, max ...) from the render loop, without
        the write counting as a user's move."""
        outer = getattr(self._local, "programmatic", False)
        self._local.programmatic = True
        try:
            for key, value in props.items():
                if getattr(handle, key) != value:
                    setattr(handle, key, value)
        finally:
            self._local.programmatic = outer
        if "value" in props:
            with self._lock:
                self._accepted[id(handle)] = handle.value

    def programmatic(self) -> bool:
        """Whether the calling thread is writing a control as the program (its callbacks ignore it)."""
        return bool(getattr(self._local, "programmatic", False))

    def time_scale(self) -> float:
        """Requested time scale, simulated s per wall s."""
        text = str(self.accepted(self.h.time_scale))
        return float(text.rstrip("x"))

    def end_action(self) -> str:
        """What a run whose prescribed travel ends does then: "pause" or "loop" (:data:`END_ACTIONS`)."""
        return str(self.accepted(self.h.end_action))

    def method_set(self) -> MethodSet:
        """The method, stabilisation, formulation and step the dropdowns show now."""
        h = self.h
        return MethodSet(str(self.accepted(h.method)), str(self.accepted(h.stabilization)),
                         str(self.accepted(h.formulation)), float(self.accepted(h.dt)))

    def gui_overrides(self) -> dict[str, Any]:
        """Dotted-key overrides the handles stand for (on the preset's scene)."""
        with self._lock:
            base = self._preset.base
            n = int(self.accepted(self.h.modes))
            factor = 10.0 ** float(self.accepted(self.h.stiffness))
            out: dict[str, Any] = {"cart.mass": float(self.accepted(self.h.mass))}
            out.update(body_of(base).stiffness_overrides(base, factor))     # E of a plate, EI and GJ of the truss
            out.update({"plate.modes": n, "initial.eta1": float(self.accepted(self.h.eta1))})
            kind = drive_kind(base)
            if kind in ("controlled", "prescribed-trapezoid"):
                out.update({"drive.target": float(self.accepted(self.h.target)),
                            "drive.top_speed": float(self.accepted(self.h.top_speed))})
            if kind == "controlled":
                out.update({"drive.kp": float(self.accepted(self.h.kp)),
                            "drive.kd": float(self.accepted(self.h.kd))})
            if kind == "prescribed-constant":      # to the same end station at the speed asked
                speed = float(self.accepted(self.h.speed)) * (1.0 if base.drive.speed >= 0 else -1.0)
                if speed != base.drive.speed:
                    out["drive.speed"] = speed
            for k in base.initial.eta:            # modes beyond n are dropped, the rest set below
                if k >= 2:
                    out[f"initial.eta{k}"] = 0.0
            for k, v in self._other_etas.items():
                out[f"initial.eta{k}"] = v
            out.update(dataclasses.replace(self._running_set, dt=float(self.accepted(self.h.dt))).overrides())
            if self._running_set.method not in FIXED_STEP:
                out["solver.tol"] = float(self.accepted(self.h.tol))
            return {key: v for key, v in out.items() if not (key.startswith("initial.eta") and
                                                            int(key[len("initial.eta"):]) > n)}

    def current_spec(self) -> RunRequest:
        """The run the handles describe now."""
        with self._lock:
            return self._preset.spec(self.gui_overrides())

    # ---- readout texts (the render loop writes them) ------------------------------------------------------
    def eta1_equivalent(self) -> str:
        """Readout text: the requested eta1 as a midpoint deflection."""
        with self._lock:
            base = self._preset.base
            mid = self._mid_per_eta1
        model = self.runner.latest().model        # the running model's mode 1, when it is this preset's body
        if model is not None and _same_shapes(model.scene.plate, base.plate):
            mid = float(model.mid_row[0])
        return eta1_equivalent_text(float(self.accepted(self.h.eta1)), mid, base)

    def stiffness_readout(self) -> str:
        """Readout text: the requested stiffness factor and the stiffnesses it gives, in SI."""
        with self._lock:
            base = self._preset.base
        return stiffness_text(base, 10.0 ** float(self.accepted(self.h.stiffness)))

    def show_what_ran(self, snap: Snapshot) -> None:
        """Label the Method dropdowns' entries with what ran where it differs from what was asked
        (:func:`ran_labels`: "auto → trig4, dt 0.1 s"); called by the render loop.  Only the entry shown
        is relabelled, and only while the dropdowns show the running run's values."""
        labels = ran_labels(snap) if not snap.viewing else {}
        h = self.h
        with self._lock:
            outer = getattr(self._local, "programmatic", False)
            self._local.programmatic = True
            try:
                for key, handle, plain in (("method", h.method, METHODS), ("stabilization", h.stabilization,
                                           STABILIZATIONS), ("formulation", h.formulation, FORMULATIONS)):
                    shown = canonical(handle.value)
                    label = labels.get(key)
                    if label is not None and canonical(label) != shown:
                        label = None
                    want = tuple(label if (label is not None and o == shown) else o for o in plain)
                    if tuple(handle.options) != want:
                        handle.options = want
                    value = label if label is not None else shown
                    if handle.value != value:
                        handle.value = value
            finally:
                self._local.programmatic = outer

    def method_note(self) -> str:
        """Readout text under the Method dropdowns: the last refusal or adjustment, and the step or
        tolerance in use."""
        with self._lock:
            return self._method_note

    def show_timeline(self, lo: float, hi: float, live: float, snap: Snapshot) -> None:
        """Write the timeline slider's span ``lo``..``hi`` and, while the live run plays on, its thumb at
        ``live`` (display times, s; the render loop calls it with the snapshot ``snap`` it read).

        A user's move wins over the live readout.  The thumb is left where a user put it while
        ``snap`` shows the history, while the simulation thread has not taken the user's last view
        (``snap.view_taken_at`` is older than it: ``snap`` is of the live run before the move, and
        writing its time would snap the thumb back), and while a value is set whose callbacks have
        not run yet (the slider's ``update_timestamp`` is not the one the controls took: viser sets
        a browser's value before it calls the callbacks in its thread pool, a write from Python before
        it calls them in the writer's thread).  The decision and the write are made under the lock
        :meth:`_on_view` takes the user's value under, so neither comes between the other's steps.
        (viser sets a value under no lock of ours: one set between the check and this write, a few
        bytecodes of this thread, is still overwritten; its callback then takes the value written, so
        the thumb and the instant shown agree.)
        """
        h = self.h.view_t
        with self._lock:
            taken = snap.view_taken_at if snap.view_taken_at is not None else -math.inf
            props: dict[str, Any] = {"min": lo, "max": hi}
            if not snap.viewing and taken >= self._view_asked_at and h.update_timestamp == self._view_stamp:
                props["value"] = live
            self.show(h, **props)
            if "value" in props:
                self._view_stamp = h.update_timestamp

    def timeline_note(self) -> str:
        """Readout text of the Timeline folder when there is something to say ('' otherwise)."""
        with self._lock:
            return self._timeline_note

    def export_note(self) -> str:
        """Readout text under the export buttons (the exporter's progress or result)."""
        with self._lock:
            return self._export_note

    def set_export_note(self, text: str) -> None:
        """The exporter's progress or result, shown under the export buttons by the render loop."""
        with self._lock:
            self._export_note = text

    def classroom_text(self) -> str:
        """Readout text of classroom mode: who may change the run."""
        with self._lock:
            n = len(self._presenters)
        who = f"{n} presenter{'s' if n != 1 else ''} connected" if n else "no presenter connected yet"
        return (f"**Classroom mode** ({who}): the presenter runs the simulation; viewers watch, move their "
                "camera and export. Enter the presenter key under Classroom to present.")

    # ---- callbacks -------------------------------------------------------------------------------------
    def _post(self) -> None:
        received = time.perf_counter()
        with self._lock:
            if self._suspended:
                return
            spec = self.current_spec()
            if spec == self._posted:              # e.g. a rejected value put back: no restart
                self._pending = False
                return
            if self._viewing:                     # a what-if in the making: Resume from here applies it
                self._pending = True
                self._timeline_note = ("**changed values wait** while the history is shown: *Resume from here* "
                                       "starts from the instant shown with them; *Back to live*, Play or Reset "
                                       "restart from t = 0 with them")
                return
            self._posted = spec
        self.runner.post_restart(spec, received)

    def _leave_view(self) -> None:
        """The history is left for the live run: changed values held meanwhile restart it now."""
        with self._lock:
            self._viewing = False
            pending, self._pending = self._pending, False
            if self._timeline_note.startswith("**changed values wait**"):
                self._timeline_note = ""
        if pending:
            self._post()

    def _on_model_change(self, _event) -> None:
        self._post()

    def _show_method_set(self, choice: MethodSet) -> None:
        """Put the dropdowns (and the dt / tolerance visibility) to ``choice`` without a post."""
        h = self.h
        outer, self._suspended = self._suspended, True
        try:
            for handle, value in ((h.method, choice.method), (h.stabilization, choice.stabilization),
                                  (h.formulation, choice.formulation)):
                if handle.value != value:
                    self._set(handle, value)
            fixed = choice.method in FIXED_STEP
            if h.dt.visible != fixed:
                h.dt.visible = fixed
            if h.tol.visible == fixed:
                h.tol.visible = not fixed
        finally:
            self._suspended = outer

    def _on_method(self, _event) -> None:
        with self._lock:
            if self._suspended:
                return
            method = str(self.accepted(self.h.method))
            preferred = dataclasses.replace(self._chosen, dt=float(self.accepted(self.h.dt)))
            choice, why = compatible_set(self._preset.base, method, preferred)
            if choice is None:                       # the model takes this method with nothing here
                self._show_method_set(self._running_set)
                self._method_note = f"**{method} refused:** {why}"
                return
            moved = [f"{name} {getattr(choice, attr)}" for name, attr in
                     (("stabilisation", "stabilization"), ("formulation", "formulation"))
                     if getattr(choice, attr) != getattr(self.method_set(), attr)]
            self._show_method_set(choice)
            self._running_set = choice
            self._method_note = (f"{method} runs with {' and '.join(moved)} (set for it)" if moved else "")
        self._post()

    def _on_stab_or_form(self, event) -> None:
        with self._lock:
            if self._suspended:
                return
            asked = self.method_set()
            why = refusal(self._preset.base, asked)
            if why is not None:                      # back to the running value, with the reason
                label, value = event.target.label, event.target.value
                self._show_method_set(self._running_set)
                self._method_note = f"**{label} {value} refused** with {asked.method}: {why.reason}"
                return
            self._running_set = self._chosen = asked
            self._method_note = ""
        self._post()

    def _on_modes(self, _event) -> None:
        with self._lock:
            outer, self._suspended = self._suspended, True
            try:
                opts = _other_mode_options(self._preset.base, int(self.accepted(self.h.modes)))
                if tuple(self.h.other_mode.options) != opts:
                    keep = self.h.other_mode.value if self.h.other_mode.value in opts else opts[0]
                    self.h.other_mode.options = opts
                    self._set(self.h.other_mode, keep)
                    self._show_other_amplitude()
            finally:
                self._suspended = outer
        self._post()

    def _selected_other(self) -> int | None:
        v = self.accepted(self.h.other_mode)
        return int(v.split(" ")[0][3:]) if v.startswith("eta") else None

    def _show_other_amplitude(self) -> None:
        k = self._selected_other()
        self._set(self.h.other_amplitude, _clip(self._other_etas.get(k, 0.0), ETA_RANGE) if k else 0.0)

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
            self._viewing = self._pending = False     # another scene: no what-if of the instant shown
            preset = self.presets[label]
            self._preset = preset
            base = preset.base
            self._other_etas = {k: v for k, v in base.initial.eta.items() if k >= 2}
            self._mid_per_eta1 = midpoint_per_eta1(base)
            outer, self._suspended = self._suspended, True
            try:
                h = self.h
                self._set(h.eta1, _clip(base.initial.eta.get(1, 0.0), ETA_RANGE))
                lo, hi, mass_step = mass_range(base)
                mass = _clip(base.cart.mass, (lo, hi))
                h.mass.min, h.mass.max, h.mass.step = lo, hi, mass_step     # before the value: it is checked on them
                h.mass.precision = display_digits(lo, hi, mass_step, mass)
                self._set(h.mass, mass)
                self._set(h.stiffness, 0.0)
                h.modes.label = modes_label(base)
                if base.plate.modes > h.modes.max:
                    h.modes.max = base.plate.modes
                self._set(h.modes, base.plate.modes)
                solver = preset.scene().solver
                if tol_text(solver.tol) not in h.tol.options:
                    h.tol.options = tol_options(solver.tol)
                self._set(h.tol, tol_text(solver.tol))
                if solver.dt > 0:
                    self._set(h.dt, _clip(solver.dt, DT_RANGE))
                choice = MethodSet(solver.method, solver.stabilization, solver.formulation,
                                   float(self.accepted(h.dt)))
                self._show_method_set(choice)
                self._running_set = self._chosen = choice
                self._method_note = ""
                self._show_drive(base)
                lohi, value = exaggeration_for(base)
                if (h.exaggeration.min, h.exaggeration.max) != lohi:   # another kind of body
                    h.exaggeration.min, h.exaggeration.max = lohi
                    self._set(h.exaggeration, value)
                opts = _other_mode_options(base, base.plate.modes)
                h.other_mode.options = opts
                self._set(h.other_mode, opts[0])
                self._show_other_amplitude()
                scale = preset.time_scale
                if scale is not None and self._scale_before is None:
                    self._scale_before = self.time_scale()      # given back when a preset without one is chosen
                elif scale is None and self._scale_before is not None:
                    scale, self._scale_before = self._scale_before, None
                if scale is not None:
                    text = time_scale_text(scale)
                    if text not in h.time_scale.options:
                        h.time_scale.options = time_scale_options(scale)
                    self._set(h.time_scale, text)
            finally:
                self._suspended = outer
        if scale is not None:
            self.runner.post_time_scale(self.time_scale())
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
        self._set(h.target, _clip(d.target, (0.0, length)))
        self._set(h.top_speed, _clip(d.top_speed, TOP_SPEED_RANGE))
        self._set(h.kp, _clip(d.kp, KP_RANGE))
        self._set(h.kd, _clip(d.kd, KD_RANGE))
        self._set(h.speed, _clip(abs(d.speed), SPEED_RANGE))
        _drive_visibility(base, h.target, h.top_speed, h.kp, h.kd, h.speed, h.end_action)

    def _on_play(self, _event) -> None:
        snap = self.runner.latest()
        if snap.finished and not (self._viewing or snap.viewing):     # done: Play runs it again
            self._on_reset(_event)
            with self._lock:
                self._playing = True
            self.runner.post_playing(True)
            return
        with self._lock:
            viewing = self._viewing or snap.viewing
            self._playing = not (snap.playing and not viewing)   # Play leaves the history for the live run
            playing = self._playing
        self._leave_view()
        self.runner.post_playing(playing)

    def _on_step(self, _event) -> None:
        with self._lock:
            self._playing = False
        self._leave_view()
        self.runner.post_playing(False)
        self.runner.post_step()

    def _on_reset(self, _event) -> None:
        with self._lock:
            self._viewing = self._pending = False
            spec = self._posted = self.current_spec()
        self.runner.post_restart(spec, time.perf_counter())

    def _on_view(self, _event) -> None:
        """The timeline slider moved by a user: pause and show that instant (the value taken and the
        view posted under the lock :meth:`show_timeline` writes the live readout under)."""
        with self._lock:
            self._playing = False
            self._viewing = True
            if not self._pending:
                self._timeline_note = ""
            self._view_stamp = self.h.view_t.update_timestamp
            self._view_asked_at = asked = time.perf_counter()
            self.runner.post_view(float(self.accepted(self.h.view_t)), asked)

    def _on_slow_motion(self, event) -> None:
        """A slow-motion preset: the time-scale dropdown set to it (its own callback posts the scale)."""
        text = str(event.target.value)
        if text in self.h.time_scale.options:
            self.h.time_scale.value = text

    def _on_history_step(self, event) -> None:
        """Pause and show the history one sample (:data:`SAMPLE_DT`) before or after the instant shown, within
        the history's span."""
        span = self.runner.timeline.span()
        if span is None:
            return
        step = -SAMPLE_DT if str(event.target.value) == HISTORY_BACK else SAMPLE_DT
        with self._lock:                   # from the instant last asked for (its snapshot may lag), else the live one
            shown = float(self.accepted(self.h.view_t)) if self._viewing else self.runner.latest().t
        t = min(max(shown + step, span[0]), span[1])
        self._set(self.h.view_t, t)
        self._on_view(event)

    def _on_live(self, _event) -> None:
        with self._lock:
            self._playing = True
        self._leave_view()
        self.runner.post_playing(True)

    def _on_resume(self, event) -> None:
        """Restart from the instant shown with the sliders' values (a what-if), keeping the history before it."""
        snap = self.runner.latest()
        why = resume_refusal(snap)
        sample = self.runner.timeline.nearest(snap.t) if why is None else None
        if sample is None:
            text = f"Resume from here: {why or 'no history yet'}"
            self.note(event.client, text)
            with self._lock:
                self._timeline_note = text
            return
        with self._lock:
            self._timeline_note = ""
            self._viewing = self._pending = False
            self._posted = self.current_spec()     # the sliders' run: a later change restarts from t = 0
            modes = int(self.accepted(self.h.modes))
            spec = dataclasses.replace(self._posted.with_overrides(resume_overrides(sample, modes)),
                                       clock_start=sample.t)
            self._playing = True
        self.runner.post_restart(spec, time.perf_counter())
        self.runner.post_playing(True)

    def _on_camera(self, event) -> None:
        view = str(event.target.value)
        if self.camera_sink is not None and view in CAMERA_VIEWS:
            self.camera_sink(event.client, view)

    def _on_export(self, event, kind: str) -> None:
        if self.export_sink is not None:
            self.export_sink(event.client, kind)


__all__ = ["CAMERA_VIEWS", "Controls", "GuiHandles", "build_gui", "midpoint_per_eta1", "resume_overrides",
           "resume_refusal", "DEFAULT_TIME_SCALE"]
