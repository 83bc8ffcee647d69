"""What one run of the app is made of: a scene plus the app's choices, and the presets.

A :class:`RunSpec` is a value: the base scene (from the command line or a preset),
the dotted-key overrides the GUI has set (``cart.mass``, ``plate.youngs_modulus``,
``plate.modes``, ``initial.etaN``), and whether the stepper projects onto the
constraints.  The simulation thread turns a spec into a model; the GUI only ever
builds specs.  Building the scene validates it and raises
:class:`~sim.errors.SceneError` with the model's message.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import Any

from sim import InputError, Scene, load_scene
from sim.scene import available_scenes

#: Overrides every app run gets: an interactive run is open-ended, so the scene's
#: wall-clock and step limits (meant for batch runs) are lifted.
APP_OVERRIDES: dict[str, Any] = {"solver.max_wall_time": 1e12, "solver.max_steps": 10**15}

#: Label of the preset that shows a method failing (see :func:`presets`).
UNSTABILISED_PRESET = "paper: no stabilisation, rk45 at tol 1e-2"
#: Its solver overrides: the loosest tolerance the scene accepts and the lower-order method.
UNSTABILISED_OVERRIDES: dict[str, Any] = {"solver.method": "rk45", "solver.tol": 1e-2}


@dataclass(frozen=True)
class RunSpec:
    """One run's definition.

    base : Scene
        The scene the overrides apply to.
    overrides : tuple of (dotted key, value)
        GUI and preset changes, applied in order.
    projection : bool
        Geometric constraint control after every step (the stabilised method).
    reference : bool
        Also run the same scene with projection on, for side-by-side numbers.
    label : str
        Preset name shown in the UI.
    """

    base: Scene
    overrides: tuple[tuple[str, Any], ...] = ()
    projection: bool = True
    reference: bool = False
    label: str = ""

    def scene(self) -> Scene:
        """The validated scene of this run (raises ``SceneError`` naming the bad key)."""
        return self.base.replace(**dict(self.overrides), **APP_OVERRIDES)

    def with_overrides(self, overrides: dict[str, Any]) -> "RunSpec":
        """The same preset with a new set of GUI overrides (replacing the GUI's previous ones)."""
        return RunSpec(self.base, tuple(overrides.items()), self.projection, self.reference, self.label)


@dataclass(frozen=True)
class Preset:
    """A named starting point: a base scene, solver overrides, projection on or off."""

    label: str
    base: Scene
    solver_overrides: dict[str, Any] = field(default_factory=dict)
    projection: bool = True
    reference: bool = False

    def spec(self, gui_overrides: dict[str, Any]) -> RunSpec:
        """The run of this preset with the GUI's overrides on top."""
        merged = {**self.solver_overrides, **gui_overrides}
        return RunSpec(self.base, tuple(merged.items()), self.projection, self.reference, self.label)


def stabilised(scene: Scene) -> bool:
    """Whether a scene asks for constraint stabilisation (``solver.stabilization``, when the scene has it)."""
    return getattr(scene.solver, "stabilization", "projection") != "none"


def presets(start: Scene, start_label: str = "") -> dict[str, Preset]:
    """Presets by label: the start scene, every shipped scene, and a method failing.

    ``start`` is the scene the command line built (it may carry ``--set`` changes);
    it is listed first under ``start_label`` (default: its name).  A scene without
    stabilisation (``solver.stabilization = "none"``) runs beside a stabilised
    reference run of the same scene, so its constraint residual and energy can be
    seen drifting away from the stabilised run's.  When no shipped scene is
    unstabilised, the app adds its own: the paper scene by rk45 at tol 1e-2 without
    projection.  A shipped scene that does not load is left out (with a message
    on stderr).
    """
    label = start_label or start.name
    out = {label: Preset(label, start, projection=stabilised(start), reference=not stabilised(start))}
    for name in available_scenes():
        if name in out:
            continue
        try:
            scene = load_scene(name)
        except InputError as exc:
            print(f"tricontact: warning: scene {name!r} left out of the presets: {exc}", file=sys.stderr)
            continue
        out[name] = Preset(name, scene, projection=stabilised(scene), reference=not stabilised(scene))
    if all(p.projection for p in out.values()):
        out[UNSTABILISED_PRESET] = Preset(UNSTABILISED_PRESET, load_scene("paper"), dict(UNSTABILISED_OVERRIDES),
                                          projection=False, reference=True)
    return out
