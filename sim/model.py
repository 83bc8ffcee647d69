"""The model: everything fixed for a run, built once from a scene (never edited).

Changing a parameter means building a new model (``build_model(scene.replace(...))``).
Holds the modal basis (with its values at the material-fixed node p precomputed),
the rigid cart's inertia and points, and the state layout.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .basis import ModalBasis, SimplySupportedPlate, select_plate_modes, split_pair_notice
from .fe_plate import FEPlate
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
    basis : ModalBasis
        Plate modes: :class:`~sim.basis.SimplySupportedPlate` (``plate.basis = "analytic"``)
        or :class:`~sim.fe_plate.FEPlate` (``"fe"``, simply supported, ``plate.fe_elements``
        per side; its canonical signs make ``initial.eta1`` mean the same deflection).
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

    Precomputed constant pieces of the fast right-hand side (:mod:`sim.lean`):

    W_p : (6, NM) array
        ``[U_p; B_p]``: one product with ``[eta, eta_dot]`` gives u_p, beta and their rates.
    inertia_inv : (3, 3) array
        Inverse of ``inertia``, 1/(kg m^2).
    inertia_inv_sqrt : (3, 3) array
        Its symmetric square root, 1/sqrt(kg m^2) (whitens the cart's rotation rates).
    d_lever : (3, 3) array
        Feet A2, B2, C2 relative to the mass centre in b2, m.
    transverse : bool
        The basis is the analytic plate with transverse modes only (``u = psi e3``):
        the fast path applies; otherwise the staged path of :mod:`sim.dynamics` is used.
    rail_trig : (2, NM) array
        ``[sin(k pi y_r / b), cos(k pi y_r / b)]`` at rail 1 (fixed y of A1 and B1).
    contact_weights : (2, 4, NM, 4) array
        Per-mode weights turning the trig products at the contact points into the
        surface values (see :func:`sim.lean.plate_at_contacts`): index 0 multiplies
        eta, index 1 eta_dot.
    """

    scene: Scene
    basis: ModalBasis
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
    W_p: np.ndarray
    inertia_inv: np.ndarray
    inertia_inv_sqrt: np.ndarray
    d_lever: np.ndarray
    transverse: bool
    rail_trig: np.ndarray
    contact_weights: np.ndarray
    #: Warnings issued while building (e.g. a split equal-frequency pair), kept as values.
    notices: tuple[str, ...] = ()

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
    if p.basis == "fe":
        basis = FEPlate(p.length_x, p.length_y, p.thickness, p.density, p.youngs_modulus,
                        p.poisson_ratio, p.modes, elements=(p.fe_elements, p.fe_elements),
                        margin=min(p.length_x, p.length_y) / p.fe_elements)
    else:
        basis = SimplySupportedPlate(p.length_x, p.length_y, p.thickness, p.density,
                                     p.youngs_modulus, p.poisson_ratio, modes)
    transverse = isinstance(basis, SimplySupportedPlate)   # the fast path of sim.lean
    r_p = np.array(scene.hinge.p_node, dtype=float)
    at_p = basis.evaluate(r_p[0], r_p[1])
    r_q = np.array(scene.hinge.q_node, dtype=float)
    legs = np.array([scene.cart.leg_a, scene.cart.leg_b, scene.cart.leg_c, (0.0, 0.0, 0.0)])
    mid = basis.evaluate(p.length_x / 2, p.length_y / 2).u[0, 2]
    U_p, B_p = at_p.u[0], basis.rotation(at_p)[0]
    inertia = np.diag(np.array(scene.cart.inertia, dtype=float))
    rail1_y = float(scene.rails.rail1_y)
    arrays = dict(
        omega2=basis.frequencies**2,
        inertia=inertia,
        r_p=r_p,
        U_p=U_p,
        B_p=B_p,
        r_q=r_q,
        d_points=legs - r_q,
        mid_row=mid,
        W_p=np.vstack([U_p, B_p]),
        inertia_inv=np.linalg.inv(inertia),
        inertia_inv_sqrt=_inv_sqrt(inertia),
        d_lever=legs[:3] - legs[3],
        # fast-path tables: only for the analytic basis (zeros, unused, otherwise)
        rail_trig=(np.array([np.sin(basis.ky * rail1_y), np.cos(basis.ky * rail1_y)]) if transverse
                   else np.zeros((2, len(modes)))),
        contact_weights=_contact_weights(basis) if transverse else np.zeros((2, 4, len(modes), 4)),
    )
    for a in arrays.values():
        a.setflags(write=False)
    return Model(
        scene=scene,
        basis=basis,
        layout=Layout(len(modes)),
        mass=float(scene.cart.mass),
        rail1_y=rail1_y,
        transverse=transverse,
        p_rotation=ROTATION_MAPS[scene.hinge.p_frame],
        small_angle=scene.solver.small_angle if small_angle is None else small_angle,
        notices=tuple(n for n in (split_pair_notice(p.modes, p.length_x, p.length_y),) if n),
        **arrays,
    )


def _contact_weights(basis: SimplySupportedPlate) -> np.ndarray:
    """Weights (2, 4, NM, 4) of the trig products at the contact points (see :class:`Model`).

    Products, in order: sx sy, sx cy, cx sy, cx cy (s = sin, c = cos of k x, k y).
    Columns of the result, per product (zero where unused):

    * sx sy: c eta -> w; -c kx^2 eta -> w_xx; -c ky^2 eta -> w_yy; c eta_dot -> w_dot;
    * sx cy: c ky eta -> w_y; c ky eta_dot -> w_y_dot;
    * cx sy: c kx eta -> w_x; c kx eta_dot -> w_x_dot;
    * cx cy: c kx ky eta -> w_xy.
    """
    c, kx, ky = basis.amplitude, basis.kx, basis.ky
    nm = len(kx)
    w = np.zeros((2, 4, nm, 4))
    w[0, 0, :, 0], w[0, 0, :, 1], w[0, 0, :, 2], w[1, 0, :, 3] = c, -c * kx**2, -c * ky**2, c
    w[0, 1, :, 0], w[1, 1, :, 1] = c * ky, c * ky
    w[0, 2, :, 0], w[1, 2, :, 1] = c * kx, c * kx
    w[0, 3, :, 0] = c * kx * ky
    return w


def _inv_sqrt(A: np.ndarray) -> np.ndarray:
    """Symmetric inverse square root of a symmetric positive definite matrix."""
    w, V = np.linalg.eigh(A)
    return (V / np.sqrt(w)) @ V.T
