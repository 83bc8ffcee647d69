"""The model: everything fixed for a run, built once from a scene (never edited).

Changing a parameter means building a new model (``build_model(scene.replace(...))``).
Holds the modal basis (with its values at the material-fixed node p precomputed),
the rigid cart's inertia and points, and the state layout.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bodies.base_motion import MovingBase, build_moving_base
from .bodies.basis import ModalBasis, SimplySupportedPlate, select_plate_modes, split_pair_notice
from .bodies.flexible_cart import FlexibleCart, WithCartModes, build_flexible_cart
from .bodies.drive import Controller, controller_from_scene, has_loads
from .core.errors import InputError, SceneError
from .bodies.fe_plate import FEPlate, NodalPlateModes, canonical_modes, load_modes_npz
from .core.rotations import ROTATION_MAPS
from .scenes.scene import Scene
from .core.state import Layout
from .bodies.truss import modal_damping, truss_from_scene

#: Order of the cart points in ``Model.cart_points``: the three feet, then the mass centre.
POINT_NAMES = ("A", "B", "C", "cm")


@dataclass(frozen=True, eq=False)
class Model:
    """Constant data of one run.

    Attributes
    ----------
    scene : Scene
    basis : ModalBasis
        Plate modes: :class:`~tricontact.sim.bodies.basis.SimplySupportedPlate` (``plate.basis = "analytic"``)
        or :class:`~tricontact.sim.bodies.fe_plate.FEPlate` (``"fe"``, simply supported, ``plate.fe_elements``
        per side; its canonical signs make ``initial.eta1`` mean the same deflection).
        With a flexible cart, :class:`~tricontact.sim.bodies.flexible_cart.WithCartModes`: the plate's modes then
        the cart's, whose columns do not move the plate (NM below counts both).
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
    d_points : (P, 3) array
        Cart points relative to q in b2, undeformed: A2, B2, C2 and the mass centre (r - r_q,
        Eq. 7), m; P = 4 for the rigid cart.  A flexible cart adds the deck centre and its
        lumped leg masses (P = 5 + K); their elastic offsets are ``cart_phi @ eta``.
    rail1_y : float
        Material y of rail 1 (carries A1 and B1), m.
    p_rotation : type
        Rotation map of the p frame (:class:`~tricontact.sim.core.rotations.Euler123` or ``ExpMap``).
    small_angle : bool
        Use the paper's small-angle kinematics (Sec. V) instead of exact rotations.
    mid_row : (NM,) array
        Transverse mode values at the plate centre (w_mid = mid_row @ eta).

    Precomputed constant pieces of the fast right-hand side (:mod:`tricontact.sim.dynamics.fused`):

    W_p : (6, NM) array
        ``[U_p; B_p]``: one product with ``[eta, eta_dot]`` gives u_p, beta and their rates.
    inertia_inv : (3, 3) array
        Inverse of ``inertia``, 1/(kg m^2).
    inertia_inv_sqrt : (3, 3) array
        Its symmetric square root, 1/sqrt(kg m^2) (whitens the cart's rotation rates).
    d_lever : (3, 3) array
        Feet A2, B2, C2 relative to the mass centre in b2, m.
    transverse : bool
        The fast path applies: the basis is the analytic plate with transverse modes only
        (``u = psi e3``), the contacts are the paper's rails (not ``rails.mode =
        "planar"``), no drive or modal damping loads it (:func:`tricontact.sim.bodies.drive.has_loads`) and
        the plate's base is fixed (``base.motion = "none"``);
        otherwise the staged path of :mod:`tricontact.sim.dynamics.eliminated` is used.
    rail_trig : (2, NM) array
        ``[sin(k pi y_r / b), cos(k pi y_r / b)]`` at rail 1 (fixed y of A1 and B1).
    contact_weights : (2, 4, NM, 4) array
        Per-mode weights turning the trig products at the contact points into the
        surface values (see :func:`tricontact.sim.dynamics.fused.plate_at_contacts`): index 0 multiplies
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
    #: The flexible cart (``cart.modes > 0``, :mod:`tricontact.sim.bodies.flexible_cart`), or None for the rigid cart.
    cart: FlexibleCart | None = None
    #: Flexible cart only: mode displacements (P, 3, NM) at the points of ``d_points`` (zero in
    #: the plate's columns, at the mass centre and the deck centre), m per sqrt(kg) m, b2.
    cart_phi: np.ndarray | None = None
    #: Flexible cart only: mass (P,) at each point of ``d_points``, kg (the feet's own mass
    #: sits in the lumped-mass rows, so rows 0-3 are 0; row 4 is the deck).
    point_masses: np.ndarray | None = None
    #: The MT's translation controller (``drive.enabled``, :mod:`tricontact.sim.bodies.drive`), or None.
    controller: Controller | None = None
    #: Modal damping coefficients 2 zeta Omega (NM,), 1/s (:func:`tricontact.sim.bodies.truss.modal_damping`;
    #: zero for the plate's modes and a flexible cart's).
    damping: np.ndarray | None = None
    #: The prescribed motion of the plate's base and the plate's modal invariants
    #: (``base.motion``, :mod:`tricontact.sim.bodies.base_motion`), or None for the paper's fixed plate.
    base: MovingBase | None = None

    @property
    def n_modes(self) -> int:
        return self.layout.n_modes

    @property
    def n_coords(self) -> int:
        return self.layout.n_coords

    @property
    def n_plate_modes(self) -> int:
        """Modes of the plate (the first ones); the rest, if any, are the flexible cart's."""
        return self.n_modes - (0 if self.cart is None else self.cart.n_modes)

    @property
    def planar(self) -> bool:
        """Planar mode (``rails.mode = "planar"``): six contact coordinates, x, y and yaw free."""
        return self.layout.n_xi == 6


def build_model(scene: Scene, small_angle: bool | None = None) -> Model:
    """Build the constant model of a (validated) scene."""
    p = scene.plate
    truss = p.basis == "truss"              # the Mobile Transporter's truss (tricontact.sim.bodies.truss)
    modes = list(range(p.modes)) if truss else select_plate_modes(p.modes, p.length_x, p.length_y)
    if truss:
        basis = truss_from_scene(scene)
    elif p.basis == "fe":
        basis = FEPlate(p.length_x, p.length_y, p.thickness, p.density, p.youngs_modulus,
                        p.poisson_ratio, p.modes, elements=(p.fe_elements, p.fe_elements),
                        boundary=p.edges, margin=min(p.length_x, p.length_y) / p.fe_elements)
    elif p.basis == "file":
        basis = plate_from_file(p)
    else:
        basis = SimplySupportedPlate(p.length_x, p.length_y, p.thickness, p.density,
                                     p.youngs_modulus, p.poisson_ratio, modes)
    planar = scene.rails.mode == "planar"                  # six contact coordinates (tricontact.sim.contact.planar)
    if planar and small_angle:
        raise SceneError("solver.small_angle", True, "planar mode uses the exact kinematics only "
                         "(its yaw is a finite rotation)")
    cart = build_flexible_cart(scene.cart) if scene.cart.modes else None
    if cart is not None and small_angle:
        raise SceneError("solver.small_angle", True, "the flexible cart (cart.modes > 0) uses the exact "
                         "kinematics only")
    transverse = (isinstance(basis, SimplySupportedPlate) and not planar   # the fast path of tricontact.sim.dynamics.fused
                  and cart is None and not has_loads(scene)        # drive, damping: tricontact.sim.bodies.drive
                  and scene.base.motion == "none")                 # a moving base: tricontact.sim.bodies.base_motion
    damping = np.zeros(p.modes) if not truss else modal_damping(scene, basis.frequencies)
    if cart is not None:      # the cart's modes after the plate's (tricontact.sim.bodies.flexible_cart)
        basis = WithCartModes(basis, cart)
    r_p = np.array(scene.hinge.p_node, dtype=float)
    at_p = basis.evaluate(r_p[0], r_p[1])
    r_q = np.array(scene.hinge.q_node, dtype=float)
    legs = np.array([scene.cart.leg_a, scene.cart.leg_b, scene.cart.leg_c, (0.0, 0.0, 0.0)])
    points = legs if cart is None else np.vstack([legs, cart.deck_centre, cart.points])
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
        d_points=points - r_q,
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
    if cart is not None:
        arrays.update(_flexible_cart_arrays(cart, len(basis.frequencies)))
    for a in arrays.values():
        a.setflags(write=False)
    return Model(
        scene=scene,
        basis=basis,
        layout=Layout(len(basis.frequencies), n_xi=6 if planar else 4),
        cart=cart,
        mass=float(scene.cart.mass),
        rail1_y=rail1_y,
        transverse=transverse,
        p_rotation=ROTATION_MAPS[scene.hinge.p_frame],
        small_angle=scene.solver.small_angle if small_angle is None else small_angle,
        notices=tuple(n for n in (None if truss else split_pair_notice(p.modes, p.length_x, p.length_y),) if n),
        controller=controller_from_scene(scene),
        base=build_moving_base(scene, basis),
        damping=np.concatenate([damping, np.zeros(len(basis.frequencies) - p.modes)]),
        **arrays,
    )


def plate_from_file(p) -> NodalPlateModes:
    """The first ``plate.modes`` modes of ``plate.mode_file``, canonical (:func:`tricontact.sim.bodies.fe_plate.canonical_modes`).

    The file's mesh must span the scene's plate (``plate.length_x`` x ``plate.length_y``);
    the feet may stray one element width off it before the run stops (as for ``"fe"``).
    """
    try:
        raw = load_modes_npz(p.mode_file)
    except InputError as exc:
        raise SceneError("plate.mode_file", p.mode_file, f"{exc.parameter}: {exc.reason}") from None
    if not (np.isclose(raw.length_x, p.length_x) and np.isclose(raw.length_y, p.length_y)):
        raise SceneError("plate.mode_file", p.mode_file, f"its mesh spans {raw.length_x:g} x {raw.length_y:g} m, "
                         f"not the scene's plate {p.length_x:g} x {p.length_y:g} m")
    hx, hy = raw.element_sizes()
    return canonical_modes(raw, p.modes, margin=float(max(hx.max(), hy.max())))


def _flexible_cart_arrays(cart: FlexibleCart, n_modes: int) -> dict:
    """``cart_phi`` (P, 3, n_modes) and ``point_masses`` (P,) of a flexible cart (see :class:`Model`)."""
    nc = cart.n_modes
    phi = np.zeros((5 + len(cart.masses), 3, n_modes))
    phi[:3, :, n_modes - nc:] = cart.phi[cart.foot_rows]           # the feet A2, B2, C2
    phi[5:, :, n_modes - nc:] = cart.phi
    masses = np.concatenate([np.zeros(4), [cart.deck_mass], cart.masses])
    return dict(cart_phi=phi, point_masses=masses)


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
