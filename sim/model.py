"""The model: everything fixed for a run, built once from a scene (never edited).

Changing a parameter means building a new model (``build_model(scene.replace(...))``).
Holds the modal basis (with its values at the material-fixed node p precomputed),
the rigid cart's inertia and points, and the state layout.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .basis import SimplySupportedPlate, select_plate_modes
from .rotations import ROTATION_MAPS
from .scene import Scene
from .state import Layout

#: Order of the cart points in ``Model.cart_points``: the three feet, then the mass centre.
POINT_NAMES = ("A", "B", "C", "cm")


@dataclass(frozen=True, eq=False)
class Model:
    """Constant data of one run.

    Attributes
    ----------
    scene : Scene
    basis : SimplySupportedPlate
        Plate modes (any :class:`~sim.basis.ModalBasis`).
    layout : Layout
    omega2 : (NM,) array
        Squared natural frequencies, rad^2/s^2 (modal stiffness of mass-normalised modes).
    mass : float
        Cart mass, kg.
    inertia : (3, 3) array
        Cart inertia tensor about its mass centre in b2, kg m^2.
    r_p : (3,) array
        Material position of node p in b1, m.
    U_p : (3, NM) array
        Mode displacements at p (Eq. 3: u_p = U_p eta).
    B_p : (3, NM) array
        Mode rotations at p (the elastic turn of the p frame, Eq. 5, 8).
    r_q : (3,) array
        Node q in b2, m.
    d_points : (4, 3) array
        Cart points relative to q in b2: A2, B2, C2 and the mass centre (r - r_q, Eq. 7), m.
    rail1_y : float
        Material y of rail 1 (carries A1 and B1), m.
    p_rotation : type
        Rotation map of the p frame (:class:`~sim.rotations.Euler123` or ``ExpMap``).
    small_angle : bool
        Use the paper's small-angle kinematics (Sec. V) instead of exact rotations.
    mid_row : (NM,) array
        Transverse mode values at the plate centre (w_mid = mid_row @ eta).
    """

    scene: Scene
    basis: SimplySupportedPlate
    layout: Layout
    omega2: np.ndarray
    mass: float
    inertia: np.ndarray
    r_p: np.ndarray
    U_p: np.ndarray
    B_p: np.ndarray
    r_q: np.ndarray
    d_points: np.ndarray
    rail1_y: float
    p_rotation: type
    small_angle: bool
    mid_row: np.ndarray

    @property
    def n_modes(self) -> int:
        return self.layout.n_modes

    @property
    def n_coords(self) -> int:
        return self.layout.n_coords


def build_model(scene: Scene, small_angle: bool | None = None) -> Model:
    """Build the constant model of a (validated) scene."""
    p = scene.plate
    modes = select_plate_modes(p.modes, p.length_x, p.length_y)
    basis = SimplySupportedPlate(p.length_x, p.length_y, p.thickness, p.density,
                                 p.youngs_modulus, p.poisson_ratio, modes)
    r_p = np.array(scene.hinge.p_node, dtype=float)
    at_p = basis.evaluate(r_p[0], r_p[1])
    r_q = np.array(scene.hinge.q_node, dtype=float)
    legs = np.array([scene.cart.leg_a, scene.cart.leg_b, scene.cart.leg_c, (0.0, 0.0, 0.0)])
    mid = basis.evaluate(p.length_x / 2, p.length_y / 2).u[0, 2]
    arrays = dict(
        omega2=basis.frequencies**2,
        inertia=np.diag(np.array(scene.cart.inertia, dtype=float)),
        r_p=r_p,
        U_p=at_p.u[0],
        B_p=basis.rotation(at_p)[0],
        r_q=r_q,
        d_points=legs - r_q,
        mid_row=mid,
    )
    for a in arrays.values():
        a.setflags(write=False)
    return Model(
        scene=scene,
        basis=basis,
        layout=Layout(len(modes)),
        mass=float(scene.cart.mass),
        rail1_y=float(scene.rails.rail1_y),
        p_rotation=ROTATION_MAPS[scene.hinge.p_frame],
        small_angle=scene.solver.small_angle if small_angle is None else small_angle,
        **arrays,
    )
