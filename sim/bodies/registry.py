"""The registry of flexible bodies: everything outside a body's own module needs to know of it.

A scene names its flexible body with ``plate.basis``; :data:`BODIES` maps each name to a
:class:`FlexibleBody`, and :func:`body_of` looks a scene's up.  The model builds the modal basis
through it (:func:`tricontact.sim.model.build_model`); the web UI takes the body's name, its
stiffness keys, its mode labels and how much to exaggerate its deflection from it.  A new
flexible body is its own module (its modes: shapes, slopes, frequencies), its scene section,
and one entry here; nothing else branches on ``plate.basis``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..core.errors import InputError, SceneError
from .basis import ModalBasis, SimplySupportedPlate, select_plate_modes, split_pair_notice
from .fe_plate import CANONICAL_RTOL as FE_RTOL, FEPlate, NodalPlateModes, canonical_modes, load_modes_npz
from .mesh_modes import CANONICAL_RTOL as MESH_RTOL, load_mesh_modes
from .truss import modal_damping, truss_from_scene


@dataclass(frozen=True)
class FlexibleBody:
    """One kind of flexible body (one value of ``plate.basis``).

    name : str -- the ``plate.basis`` value.
    noun : str -- what the body is called in words ("plate", "truss").
    build : ``build(scene) -> ModalBasis`` -- its ``plate.modes`` lowest modes.
    stiffness_keys : the dotted scene keys one stiffness factor scales (E, or EI and GJ).
    mode_labels : ``mode_labels(scene, n) -> list[str]`` -- a label per mode of the n lowest
        ("(1,1)", "z1"; "" where the modes have no natural name).
    damping : ``damping(scene, basis) -> (NM,)`` modal damping ratios, or None (undamped).
    split_pairs : whether dropping one of two equal-frequency modes is to be noted
        (:func:`tricontact.sim.bodies.basis.split_pair_notice`; the plates' modes come in pairs).
    stiffness_text : ``stiffness_text(scene) -> str`` -- the body's stiffness and modes in words.
    stiffness_reference : ``stiffness_reference(scene) -> dict`` -- the dotted keys that hold what the
        body's modes were computed at (a mode file's E), which a stiffness factor must leave as they are;
        None where the modes are rebuilt from the stiffness keys.
    exaggeration : (default, (lowest, highest)) -- the view-only factor a picture of this body
        needs for its deflection to show (a plate deflects by tenths of a metre, the truss by
        micrometres), for the web UI's slider.
    middle : str -- what the point of the ``w_mid`` channel is called ("midpoint" of a plate,
        "mid-length" of the truss), for labels.
    """

    name: str
    noun: str
    build: Callable[..., ModalBasis]
    stiffness_keys: tuple[str, ...]
    mode_labels: Callable[..., list[str]]
    stiffness_text: Callable[..., str]
    damping: Callable[..., np.ndarray] | None = None
    stiffness_reference: Callable[..., dict] | None = None
    split_pairs: bool = True
    exaggeration: tuple[float, tuple[float, float]] = (10.0, (1.0, 50.0))
    middle: str = "midpoint"

    def stiffness_overrides(self, base, factor: float) -> dict:
        """The dotted keys (SI values) of ``base`` made ``factor`` times as stiff: each stiffness key times
        ``factor``, and the modes' reference (``stiffness_reference``) pinned at ``base``'s."""
        out = {}
        for key in self.stiffness_keys:
            section, name = key.split(".")
            out[key] = getattr(getattr(base, section), name) * factor
        if self.stiffness_reference is not None:
            out.update(self.stiffness_reference(base))
        return out

    def notices(self, scene) -> tuple[str, ...]:
        """Warnings the body's mode selection gives (a split equal-frequency pair), else ()."""
        p = scene.plate
        note = split_pair_notice(p.modes, p.length_x, p.length_y) if self.split_pairs else None
        return (note,) if note else ()


def _analytic(scene) -> SimplySupportedPlate:
    p = scene.plate
    return SimplySupportedPlate(p.length_x, p.length_y, p.thickness, p.density, p.youngs_modulus,
                                p.poisson_ratio, select_plate_modes(p.modes, p.length_x, p.length_y))


def _fe(scene) -> FEPlate:
    p = scene.plate
    return FEPlate(p.length_x, p.length_y, p.thickness, p.density, p.youngs_modulus, p.poisson_ratio, p.modes,
                   elements=(p.fe_elements, p.fe_elements), boundary=p.edges,
                   margin=min(p.length_x, p.length_y) / p.fe_elements)


def plate_from_file(scene) -> NodalPlateModes:
    """The first ``plate.modes`` modes of ``plate.mode_file``, canonical (:func:`tricontact.sim.bodies.fe_plate.canonical_modes`).

    By suffix: ``.npz`` nodal modes (:func:`tricontact.sim.bodies.fe_plate.load_modes_npz`), or a tool's
    shell mesh, ``.frd``, ``.vtu``, ``.xdmf``, resampled onto the nodal grid
    (:func:`tricontact.sim.bodies.mesh_modes.load_mesh_modes`).  The file's mesh must span the scene's
    plate (``plate.length_x`` x ``plate.length_y``); the feet may stray one element width off it before
    the run stops (as for ``"fe"``).
    """
    p = scene.plate
    mesh = not p.mode_file.endswith(".npz")
    reference = mode_file_youngs_modulus(scene)
    try:
        raw = load_mesh_modes(p.mode_file, p.length_x, p.length_y, p.thickness, p.density, reference,
                              p.poisson_ratio, n_modes=p.modes) if mesh else load_modes_npz(p.mode_file)
    except InputError as exc:
        if exc.parameter == "plate.mode_file":
            raise SceneError(exc.parameter, exc.value, exc.reason) from None
        raise SceneError("plate.mode_file", p.mode_file, f"{exc.parameter}: {exc.reason}") from None
    if not (np.isclose(raw.length_x, p.length_x) and np.isclose(raw.length_y, p.length_y)):
        raise SceneError("plate.mode_file", p.mode_file, f"its mesh spans {raw.length_x:g} x {raw.length_y:g} m, "
                         f"not the scene's plate {p.length_x:g} x {p.length_y:g} m")
    hx, hy = raw.element_sizes()
    out = canonical_modes(raw, p.modes, margin=float(max(hx.max(), hy.max())), rtol=MESH_RTOL if mesh else FE_RTOL)
    if out.in_plane and scene.cart.modes > 0 and scene.cart.frame == "mean":
        raise SceneError("plate.mode_file", p.mode_file, "its modes move the face in its plane, which the flexible "
                         "cart in its mean axes (cart.frame = \"mean\") does not model: use cart.frame = \"deck\"")
    if p.youngs_modulus != reference:
        out = out.stiffened(p.youngs_modulus / reference)
    out.surface_mesh = getattr(raw, "surface_mesh", None)      # a tool's own mesh, for the viewer
    return out


def mode_file_youngs_modulus(scene) -> float:
    """The Young's modulus (Pa) the modes of ``plate.mode_file`` belong to: ``plate.mode_file_youngs_modulus``,
    or ``plate.youngs_modulus`` where that is 0.

    The file is checked against a plate of this E (its frequencies' unit, Weyl's law), and its frequencies
    are scaled by ``sqrt(plate.youngs_modulus / E_file)`` (:meth:`NodalPlateModes.stiffened`).
    """
    p = scene.plate
    return float(p.mode_file_youngs_modulus or p.youngs_modulus)


def _file_reference(scene) -> dict:
    return {"plate.mode_file_youngs_modulus": mode_file_youngs_modulus(scene)}


def _plate_labels(scene, n: int) -> list[str]:
    p = scene.plate
    return [f"({i},{k})" for i, k in select_plate_modes(n, p.length_x, p.length_y)]


def _no_labels(scene, n: int) -> list[str]:
    return [""] * n


def _plate_text(scene) -> str:
    p = scene.plate
    return f"E {p.youngs_modulus:.3g} Pa · {p.modes} {'FE ' if p.basis != 'analytic' else ''}plate modes"


def _truss_text(scene) -> str:
    t = scene.truss
    return (f"truss EI {t.bending_stiffness_z:.3g} / {t.bending_stiffness_y:.3g} N m^2, "
            f"GJ {t.torsional_stiffness:.3g} N m^2 · {scene.plate.modes} truss modes")


def _truss_labels(scene, n: int) -> list[str]:
    return list(truss_from_scene(scene.replace(**{"plate.modes": n})).labels)


#: The plate's stiffness key: the analytic and the FE plate are rebuilt at the new E; a mode file's
#: frequencies are scaled from the E its modes belong to (:func:`mode_file_youngs_modulus`).
PLATE_STIFFNESS = ("plate.youngs_modulus",)

#: The flexible bodies a scene can name (``plate.basis``), in the order the documentation lists them.
BODIES: dict[str, FlexibleBody] = {
    "analytic": FlexibleBody("analytic", "plate", _analytic, PLATE_STIFFNESS, _plate_labels, _plate_text),
    "fe": FlexibleBody("fe", "plate", _fe, PLATE_STIFFNESS, _no_labels, _plate_text),
    "file": FlexibleBody("file", "plate", plate_from_file, PLATE_STIFFNESS, _no_labels, _plate_text,
                         stiffness_reference=_file_reference),
    # The Mobile Transporter's drive bends the 50 m truss by micrometres (w_mid ~1e-6 m), so only
    # ~1e5 shows it (~0.1 m at mid-length).
    "truss": FlexibleBody("truss", "truss", truss_from_scene,
                          ("truss.bending_stiffness_z", "truss.bending_stiffness_y", "truss.torsional_stiffness"),
                          _truss_labels, _truss_text, damping=modal_damping, split_pairs=False, exaggeration=(1e5, (1.0, 1e6)),
                          middle="mid-length"),
}


def body_of(scene) -> FlexibleBody:
    """The registry entry of ``scene.plate.basis`` (validated when the scene was loaded)."""
    return BODIES[scene.plate.basis]
