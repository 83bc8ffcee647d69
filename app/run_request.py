"""What one run of the app is made of: a scene plus the GUI's changes, and the presets.

A :class:`RunRequest` is a value: the base scene (from the command line or a preset)
and the dotted-key overrides the GUI has set (``cart.mass``,
``plate.youngs_modulus``, ``plate.modes``, ``initial.etaN``, ``solver.method`` ...).
The simulation thread turns a spec into a model; the GUI only ever builds specs.
Building the scene validates it and raises :class:`~tricontact.sim.core.errors.SceneError` (an
``InputError``) with the model's message.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import Any

from tricontact.sim import InputError, Scene, load_scene, available_scenes

#: Overrides every app run gets: an interactive run is open-ended, so the scene's
#: wall-clock and step limits (meant for batch runs) are lifted.
APP_OVERRIDES: dict[str, Any] = {"solver.max_wall_time": 1e12, "solver.max_steps": 10**15}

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
    """

    base: Scene
    overrides: tuple[tuple[str, Any], ...] = ()
    label: str = ""
    clock_start: float = 0.0

    def scene(self) -> Scene:
        """The validated scene of this run (raises ``SceneError`` naming the bad key)."""
        return self.base.replace(**dict(self.overrides), **APP_OVERRIDES)

    def with_overrides(self, overrides: dict[str, Any]) -> "RunRequest":
        """The same base and label with ``overrides`` added (later keys win)."""
        return RunRequest(self.base, tuple({**dict(self.overrides), **overrides}.items()), self.label,
                          self.clock_start)


@dataclass(frozen=True)
class Preset:
    """A named starting point: a base scene and solver overrides on it."""

    label: str
    base: Scene
    solver_overrides: dict[str, Any] = field(default_factory=dict)

    def scene(self) -> Scene:
        """The preset's own scene (its solver overrides applied)."""
        return self.base.replace(**self.solver_overrides) if self.solver_overrides else self.base

    def spec(self, gui_overrides: dict[str, Any]) -> RunRequest:
        """The run of this preset with the GUI's overrides on top."""
        merged = {**self.solver_overrides, **gui_overrides}
        return RunRequest(self.base, tuple(merged.items()), self.label)


def stabilised(scene: Scene) -> bool:
    """Whether a scene asks for some constraint stabilisation (``solver.stabilization != "none"``)."""
    return getattr(scene.solver, "stabilization", "projection") != "none"


def presets(start: Scene, start_label: str = "") -> dict[str, Preset]:
    """Presets by label: the start scene, every shipped scene, and a method failing.

    ``start`` is the scene the command line built (it may carry ``--set`` changes);
    it is listed first under ``start_label`` (default: its name).  A shipped scene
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
    return out
