"""What one run of the app is made of: a scene plus the GUI's changes, and the presets.

A :class:`RunRequest` is a value: the base scene (from the command line or a preset)
and the dotted-key overrides the GUI has set (``cart.mass``,
``plate.youngs_modulus``, ``plate.modes``, ``initial.etaN``, ``solver.method`` ...).
The simulation thread turns a spec into a model; the GUI only ever builds specs.
Building the scene validates it and raises :class:`~tricontact.sim.core.errors.SceneError` (an
``InputError``) with the model's message.
"""
from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field
from typing import Any

from tricontact.sim import InputError, Scene, available_scenes, load_scene, planned_end, unsplit_mode_count

#: Overrides every app run gets: an interactive run is open-ended, so the scene's
#: wall-clock and step limits (meant for batch runs) are lifted.
APP_OVERRIDES: dict[str, Any] = {"solver.max_wall_time": 1e12, "solver.max_steps": 10**15}

#: Most modes a preset runs with in the UI (a scene with more, e.g. the moving load's 100, is run with
#: fewer: :func:`ui_modes`; its cost per simulated second grows with the square of the count).
MAX_UI_MODES = 36
#: Time scale a prescribed crossing plays at when its preset is chosen (simulated s per wall s): real
#: speed, the moving load's 20 m in 10 s.
CROSSING_TIME_SCALE = 1.0

#: Label of the app's own method-failing preset (added only when no shipped scene is unstabilised).
UNSTABILISED_PRESET = "paper: no stabilisation, rk45 at tol 1e-2"
#: Its solver overrides: the lower-order method at the loosest tolerance the scene accepts, no stabilisation.
UNSTABILISED_OVERRIDES: dict[str, Any] = {"solver.method": "rk45", "solver.tol": 1e-2,
                                          "solver.stabilization": "none"}


@dataclass(frozen=True)
class RunRequest:
    """One run's definition.

    base : Scene
        The scene the overrides apply to.
    overrides : tuple of (dotted key, value)
        Preset and GUI changes, applied in order.
    label : str
        Preset name shown in the UI.
    clock_start : float
        Display time at the run's t = 0, s: 0 for a run from the scene's initial conditions; a
        run resumed from an instant of the history (its state as the initial conditions) continues
        that instant's clock, and the history before it is kept.
    note : str
        What the preset changed from its scene and why (e.g. fewer modes), shown in the status.
    """

    base: Scene
    overrides: tuple[tuple[str, Any], ...] = ()
    label: str = ""
    clock_start: float = 0.0
    note: str = ""

    def scene(self) -> Scene:
        """The validated scene of this run (raises ``SceneError`` naming the bad key)."""
        return self.base.replace(**dict(self.overrides), **APP_OVERRIDES)

    def with_overrides(self, overrides: dict[str, Any]) -> "RunRequest":
        """The same base and label with ``overrides`` added (later keys win)."""
        return RunRequest(self.base, tuple({**dict(self.overrides), **overrides}.items()), self.label,
                          self.clock_start, self.note)


@dataclass(frozen=True)
class Preset:
    """A named starting point: a base scene and solver overrides on it."""

    label: str
    base: Scene
    solver_overrides: dict[str, Any] = field(default_factory=dict)
    note: str = ""
    time_scale: float | None = None      # the time scale it plays at when chosen (None: the one set)

    def scene(self) -> Scene:
        """The preset's own scene (its solver overrides applied)."""
        return self.base.replace(**self.solver_overrides) if self.solver_overrides else self.base

    def spec(self, gui_overrides: dict[str, Any]) -> RunRequest:
        """The run of this preset with the GUI's overrides on top."""
        merged = {**self.solver_overrides, **gui_overrides}
        return RunRequest(self.base, tuple(merged.items()), self.label, note=self.note)


#: Integrator tolerance of the web UI when --tol is not given: a viewer needs far less than
#: the scene's 1e-9 (at 1e-6 the paper scene's error is 1e-8 m, README accuracy table), and at
#: 256 modes it costs a third of the CPU.
VIEW_TOL = 1e-6
#: The web UI's accuracy target (m) when neither --accuracy nor --tol is given: ``auto`` then runs the
#: fast core where it applies (the paper scene: trig4 at dt 0.1 s, predicted 5.5e-8 m over the 100 s the
#: charts hold); a viewer needs no more, and at 256 modes it costs ~30 % of a core against DOP853's 48 %
#: (``python -m benchmarks.app_frames --modes 256``, ``--trig 0.01``).
VIEW_ACCURACY = 1e-6


def web_ui_scene(scene, tol_given: bool = False, accuracy_given: bool = False):
    """The scene as the web UI serves it: without a --tol, the integrator's tol at least :data:`VIEW_TOL` and,
    without an --accuracy either (nor one in the scene), ``auto`` at :data:`VIEW_ACCURACY`."""
    if tol_given:
        return scene
    scene = scene.replace(**{"solver.tol": max(scene.solver.tol, VIEW_TOL)})
    if not accuracy_given and not scene.solver.accuracy > 0:
        scene = scene.replace(**{"solver.accuracy": VIEW_ACCURACY})
    return scene


def travel_end(scene: Scene) -> float:
    """Run time at which a scene's run ends cleanly, s: a run that ends with its travel (``output.end =
    "arrival"``: :func:`tricontact.sim.planned_end`, the arrival plus ``output.after_arrival``); every
    other run is open-ended in the UI (inf)."""
    end = planned_end(scene)
    return float(end.t) if end.kind == "arrival" and math.isfinite(end.t) else math.inf


def ui_modes(scene: Scene) -> int:
    """The mode count the UI runs a scene with: its own, or at most :data:`MAX_UI_MODES` (the largest
    count up to it that splits no equal-frequency pair of the analytic plate)."""
    n = scene.plate.modes
    if n <= MAX_UI_MODES:
        return n
    if scene.plate.basis != "analytic":
        return MAX_UI_MODES
    return unsplit_mode_count(MAX_UI_MODES, scene.plate.length_x, scene.plate.length_y)


def capped(preset: Preset) -> Preset:
    """``preset`` served lighter when its scene has more than :data:`MAX_UI_MODES` modes: :func:`ui_modes`
    of them, run as the command line serves a scene (:func:`tricontact.app.run_request.web_ui_scene`: ``auto`` at
    the UI's accuracy), with a note saying so; else ``preset`` as it is."""
    n, m = preset.base.plate.modes, ui_modes(preset.base)
    if m == n:
        return preset
    note = (f"the UI runs {m} of the scene's {n} modes, auto at the UI's accuracy, so that it plays in real "
            f"time on a laptop; python -m tricontact --headless --scene {preset.base.name} runs all {n}")
    base = web_ui_scene(preset.base.replace(**{"plate.modes": m}))
    return Preset(preset.label, base, preset.solver_overrides, note)


def stabilised(scene: Scene) -> bool:
    """Whether a scene asks for some constraint stabilisation (``solver.stabilization != "none"``)."""
    return getattr(scene.solver, "stabilization", "projection") != "none"


def presets(start: Scene, start_label: str = "") -> dict[str, Preset]:
    """Presets by label: the start scene, every shipped scene, and a method failing.

    ``start`` is the scene the command line built (it may carry ``--set`` changes);
    it is listed first under ``start_label`` (default: its name).  A scene with more than
    :data:`MAX_UI_MODES` modes is served lighter (:func:`capped`); a prescribed crossing plays at
    :data:`CROSSING_TIME_SCALE`.  A shipped scene
    without stabilisation (the paper's failing method) is one of them; when there is
    none, the app adds its own, the paper scene by rk45 at tol 1e-2 without
    stabilisation.  A shipped scene that does not load is left out, with a message
    on stderr.
    """
    label = start_label or start.name
    out = {label: Preset(label, start)}
    for name in available_scenes():
        if name in out:
            continue
        try:
            out[name] = Preset(name, load_scene(name))
        except InputError as exc:
            print(f"tricontact: warning: scene {name!r} left out of the presets: {exc}", file=sys.stderr)
    if all(stabilised(p.base) for p in out.values()):
        out[UNSTABILISED_PRESET] = Preset(UNSTABILISED_PRESET, load_scene("paper"), dict(UNSTABILISED_OVERRIDES))
    out = {k: capped(p) for k, p in out.items()}
    return {k: dataclasses.replace(p, time_scale=CROSSING_TIME_SCALE) if _crossing(p.base) else p
            for k, p in out.items()}


def _crossing(scene: Scene) -> bool:
    """Whether a scene's run ends with its prescribed travel (:func:`travel_end`)."""

    return math.isfinite(travel_end(scene))
