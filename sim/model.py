"""The model: everything fixed for a run, built once from a scene (never edited).

Changing a parameter means building a new model (``build_model(scene.replace(...))``).
Holds the modal basis (with its values at the material-fixed node p precomputed),
the rigid cart's inertia and points, and the state layout.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bodies.base_motion import MovingBase, build_moving_base
from .bodies.basis import ModalBasis, SimplySupportedPlate
from .bodies.flexible_cart import FlexibleCart, WithCartModes, build_flexible_cart
from .bodies.drive import Controller, PrescribedDrive, controller_from_scene, has_loads
from .bodies.load import AppliedLoad, build_load
from .bodies.registry import body_of
from .core.rotations import ROTATION_MAPS
from .scenes.scene import Scene
from .core.state import Layout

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
    fused_path : bool
        The fast path applies: the basis is the analytic plate with transverse modes only
        (``u = psi e3``), the contacts are the paper's rails (not ``rails.mode =
        "planar"``), no drive, modal damping or ``[load]`` loads it (:func:`tricontact.sim.bodies.drive.has_loads`) and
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
    fused_path: bool
    rail_trig: np.ndarray
    contact_weights: np.ndarray
    #: Warnings issued while building (e.g. a split equal-frequency pair), kept as values.
    notices: tuple[str, ...] = ()
    #: The flexible cart (``cart.modes > 0``, :mod:`tricontact.sim.bodies.flexible_cart`), or None for the rigid cart.
    cart: FlexibleCart | None = None
    #: Flexible cart only: mode displacements (P, 3, NM) at the points of ``d_points`` (zero in
    #: the plate's columns and at the mass centre; at the deck centre zero in the deck's frame, its rigid
    #: motion in the mean axes), m per sqrt(kg) m, b2.
    cart_phi: np.ndarray | None = None
    #: Flexible cart only: mass (P,) at each point of ``d_points``, kg (the feet's own mass
    #: sits in the lumped-mass rows, so rows 0-3 are 0; row 4 is the deck).
    point_masses: np.ndarray | None = None
    #: The MT's translation controller (``drive.enabled``, :mod:`tricontact.sim.bodies.drive`), or None;
    #: a :class:`~tricontact.sim.bodies.drive.PrescribedDrive` for ``drive.mode = "prescribed"``.
    controller: Controller | PrescribedDrive | None = None
    #: The ``[load]``: force on the cart, gravity on cart and plate (:mod:`tricontact.sim.bodies.load`), or None.
    load: AppliedLoad | None = None
    #: Modal damping coefficients 2 zeta Omega (NM,), 1/s (:func:`tricontact.sim.bodies.truss.modal_damping`;
    #: zero for the plate's modes and a flexible cart's).
    damping: np.ndarray | None = None
    #: The prescribed motion of the plate's base and the plate's modal invariants
    #: (``base.motion``, :mod:`tricontact.sim.bodies.base_motion`), or None for the paper's fixed plate.
    base: MovingBase | None = None

    @property
    def n_modes(self) -> int:
        """Modal coordinates NM: the plate's, then a flexible cart's."""
        return self.layout.n_modes

    @property
    def n_coords(self) -> int:
        """Generalised coordinates of approach 1: 6 + NM (y, theta, eta)."""
        return self.layout.n_coords

    @property
    def n_plate_modes(self) -> int:
        """Modes of the plate (the first ones); the rest, if any, are the flexible cart's."""
        return self.n_modes - (0 if self.cart is None else self.cart.n_modes)

    @property
    def fundamental(self) -> float:
        """The flexible body's lowest nonzero natural frequency, rad/s (the cart's modes left out); 0 without one."""
        f = np.asarray(self.basis.frequencies)[:self.n_plate_modes]
        return float(f[f > 0].min()) if np.any(f > 0) else 0.0

    @property
    def foot_modes(self) -> np.ndarray | None:
        """A flexible cart in its mean axes (``cart.frame = "mean"``): its modes' displacements at the feet A2, B2,
        C2 (3, 3, NM), m per sqrt(kg) m, b2, zero in the plate's columns; None otherwise (the rigid cart, and the
        deck frame's cart, whose feet the hinge chain moves)."""
        if self.cart is None or self.cart.frame != "mean":
            return None
        return self.cart_phi[:3]

    @property
    def planar(self) -> bool:
        """Planar mode (``rails.mode = "planar"``): six contact coordinates, x, y and yaw free."""
        return self.layout.n_xi == 6


def build_model(scene: Scene, small_angle: bool | None = None) -> Model:
    """Build the constant model of a (validated) scene: its modal basis at node p, the cart, the tables.

    Parameters
    ----------
    scene : Scene
        From :func:`~tricontact.sim.scenes.scene.load_scene`.
    small_angle : bool, optional
        Overrides ``solver.small_angle`` through the scene (validated there), so that the model's scene is
        always the run's whole configuration.

    Returns
    -------
    Model
        Frozen; a changed parameter means a new scene and a new model.
    """
    if small_angle is not None and small_angle != scene.solver.small_angle:
        scene = scene.replace(**{"solver.small_angle": bool(small_angle)})
    p = scene.plate
    body = body_of(scene)                   # the flexible body's registry entry (tricontact.sim.bodies.registry)
    basis = body.build(scene)
    planar = scene.rails.mode == "planar"                  # six contact coordinates (tricontact.sim.contact.planar)
    cart = build_flexible_cart(scene.cart) if scene.cart.modes else None
    fused_path = (isinstance(basis, SimplySupportedPlate) and not planar   # the fast path of tricontact.sim.dynamics.fused
                  and cart is None and not has_loads(scene)        # drive, damping: tricontact.sim.bodies.drive
                  and scene.base.motion == "none")                 # a moving base: tricontact.sim.bodies.base_motion
    damping = np.zeros(p.modes) if body.damping is None else body.damping(scene, basis.frequencies)
    load = build_load(scene, basis, len(basis.frequencies) + (cart.n_modes if cart is not None else 0))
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
        rail_trig=(np.array([np.sin(basis.ky * rail1_y), np.cos(basis.ky * rail1_y)]) if fused_path
                   else np.zeros((2, p.modes))),
        contact_weights=_contact_weights(basis) if fused_path else np.zeros((2, 4, p.modes, 4)),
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
        fused_path=fused_path,
        p_rotation=ROTATION_MAPS[scene.hinge.p_frame],
        small_angle=scene.solver.small_angle,
        notices=body.notices(scene),
        controller=controller_from_scene(scene),
        load=load,
        base=build_moving_base(scene, basis),
        damping=np.concatenate([damping, np.zeros(len(basis.frequencies) - p.modes)]),
        **arrays,
    )


def _flexible_cart_arrays(cart: FlexibleCart, n_modes: int) -> dict:
    """``cart_phi`` (P, 3, n_modes) and ``point_masses`` (P,) of a flexible cart (see :class:`Model`)."""
    nc = cart.n_modes
    phi = np.zeros((5 + len(cart.masses), 3, n_modes))
    phi[:3, :, n_modes - nc:] = cart.phi[cart.foot_rows]           # the feet A2, B2, C2
    if cart.deck_modes is not None:                                  # mean axes: the deck moves rigidly
        a, alpha = cart.deck_modes
        phi[4, :, n_modes - nc:] = a + np.cross(alpha.T, cart.deck_centre).T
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
