"""Independent check formulation: the cart in inertial coordinates.

Shares nothing with the hinge chain of :mod:`tricontact.sim.contact.kinematics` / :mod:`tricontact.sim.contact.constraints` /
:mod:`tricontact.sim.dynamics.eliminated`: only the modal basis (``model.basis``) and the constants of the
:class:`~tricontact.sim.model.Model` are used.  The cart is a free rigid body described by

* ``x`` (3,) m: its mass centre in the plate frame b1 (= inertial frame);
* ``quat`` (4,): a unit quaternion ``[w, x, y, z]`` (scalar first) with
  ``R(quat)`` (3, 3) rotating b2 components into b1 (``r_b1 = R r_b2``);
* ``v`` (3,) m/s: the mass-centre velocity in b1;
* ``omega`` (3,) rad/s: the angular velocity of b2 in **body** (b2) components.

The plate is the modal model of paper Eq. 11, 26-28 (mass-normalised modes: unit
modal mass, stiffness Omega^2), amplitudes ``eta`` (NM,) in sqrt(kg) m.  The contact
coordinates ``xi`` (4,) m are massless extra coordinates (the Hwang-Haug treatment
of paper Sec. IV): A1 = (xi1, y_r), B1 = (xi2, y_r), C1 = (xi3, xi4) are material
points of the plate, and ``xi_dot`` is a state variable integrated from ``xi_ddot``.  In planar mode
(``rails.mode = "planar"``, :mod:`tricontact.sim.contact.planar`) ``xi`` (6,) are the x, y of A1, B1, C1: no rail
holds A1 and B1, and every foot's tangents ``t_x``, ``t_y`` carry a contact coordinate.

Constraints: the nine position equations of paper Eq. 15-17 written for a free body,

    Phi_k = x + R s_k - S_k(xi, eta) = 0,   k = A, B, C,
    S_k = (X_k, Y_k, 0) + U(X_k, Y_k) eta            (Eq. 11)

with ``s_k`` the foot in b2 (a flexible cart in its mean axes, ``cart.frame = "mean"``: ``s_k + Psi_k zeta``, its
free-free modes ``zeta`` after the plate's in ``eta``, their columns of ``G`` ``R Psi_k``, and the mass matrix the
rigid cart's with their unit modal mass, :func:`tricontact.sim.bodies.flexible_cart.mean_axes`).  Velocity level
(Eq. 18-24):
``v - R skew(s_k) omega - U_k eta_dot - t_x,k xi_dot_x,k - t_y,k xi_dot_y,k = 0`` with
the deformed tangents ``t_x = e1 + U_x eta``, ``t_y = e2 + U_y eta``.  Acceleration
level: ``G z + gamma = 0`` with the complete quadratic-velocity term

    gamma_k = R (omega x (omega x s_k))
              - (sx^2 U_xx + 2 sx sy U_xy + sy^2 U_yy) eta - 2 (sx U_x + sy U_y) eta_dot

(``sx, sy`` the material rates of the contact point: ``(xi1_dot, 0)`` for A,
``(xi2_dot, 0)`` for B, ``(xi3_dot, xi4_dot)`` for C; planar, ``(xi_dot[2k], xi_dot[2k + 1])`` for foot k).

Equations of motion (paper Eq. 25 for this choice of coordinates), with ``f_k``
(3,) N the force of the plate on the cart at k in b1 (the multipliers):

    m a                      = sum_k f_k                         (Newton)
    I omega_dot + w x I w    = sum_k s_k x (R^T f_k)             (Euler, in b2)
    eta_ddot + Omega^2 eta   = - sum_k U_k^T f_k                 (Eq. 28 loaded)
    0                        = - t_x,k . f_k, - t_y,C . f_C     (massless xi: frictionless;
                                                                   planar: - t_y,k . f_k at every k)

so the tangential components of each contact force vanish: ``Phi_xi^T f = 0``.

Saddle-point solve: the mass matrix ``blockdiag(m I, I_b, I_NM, 0_4)`` is singular
in xi, so it is never inverted or Schur-complemented as a whole.  Partitioned
solve: the invertible block ``M1 = blockdiag(m I, I_b, I_NM)`` is eliminated
(diagonal apart from the 3x3 inertia: O(NM) work), leaving the (9 + n_xi)-square system
``[[G1 M1^-1 G1^T, G2], [G2^T, 0]] [f; xi_ddot] = [-gamma - G1 M1^-1 Q1; 0]``.

Flat state layout (only :class:`InertialLayout` knows it)::

    y = [ x (3) | quat (4) | eta (NM) | v (3) | omega (3) | eta_dot (NM) | xi (4) | xi_dot (4) ]

(xi and xi_dot (6,) each in planar mode).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..bodies.drive import prescribed_drive
from ..core.errors import AssemblyError, InputError, SingularConstraints
from ..model import Model
from ..bodies.surface_points import body_points
from ..core.rotations import cross, quat_matrices, skew
from ..core.saddle_point import solve_massless
from ..core.rotations import quat_from_matrix, quat_from_rotvec, quat_matrix, quat_multiply, quat_rate  # noqa: F401 (inertial's API)
from ..core.state import InertialLayout
from ..core.tolerances import ASSEMBLY_MAX_ITER, ASSEMBLY_TOL, PROJECTION_MAX_ITER, PROJECTION_TOL, VELOCITY_TOL

#: Deviation of |quat| from 1 above which :func:`project_inertial` renormalises.
QUAT_NORM_TOL = 1e-14
#: Imaginary step of the complex-step derivative in :func:`from_hinge_state` (exact to rounding).
COMPLEX_STEP = 1e-30


def layout_of(model: Model) -> InertialLayout:
    return InertialLayout(model.n_modes, model.layout.n_xi)


# --------------------------------------------------------------------------- kinematics
#: The foot whose tangent each contact coordinate of the rails carries: xi1 A's t_x, xi2 B's, xi3 C's t_x, xi4
#: C's t_y (planar: xi[2k] foot k's t_x, xi[2k + 1] its t_y).
_XI_FOOT = (0, 1, 2, 2)
#: The nine rows' translation columns ``[I; I; I]`` (9, 3), and their part of ``G1 M1^-1 G1^T`` times m (9, 9).
_ROWS_ON_X = np.tile(np.eye(3), (3, 1))
_XX = _ROWS_ON_X @ _ROWS_ON_X.T


@dataclass(frozen=True)
class ContactBlock:
    """The nine constraints' position-level quantities (Eq. 15-17 for a free cart) at K states, per foot k = A, B, C.

    R : (K, 3, 3) b2 -> b1
    s : (K, 3, 3) feet in b2 from the mass centre, m (a flexible cart's moved by its modes, :func:`feet_b2`)
    feet : (K, 3, 3) foot positions ``x + R s_k`` in b1, m
    P : (K, 3, 2) material points A1, B1, C1, m
    S : (K, 3, 3) the body's points ``S_k`` in b1, m
    tx, ty : (K, 3, 3) deformed tangents
    body : the modes at P (:func:`tricontact.sim.bodies.surface_points.body_points`: ``U`` (K, 3, 3, NM), ``at``)
    J : (K, 9, 3) the rows on omega (b2), ``-R skew(s_k)``
    Gm : (K, 9, NM) the rows on eta_dot, ``-U_k`` (a flexible cart: ``+ R Psi_k``)
    G2 : (K, 9, n_xi) the rows on xi_dot, ``-t_x,k``, ``-t_y,C`` (planar: ``-t_x,k``, ``-t_y,k``)
    """

    R: np.ndarray
    s: np.ndarray
    feet: np.ndarray
    P: np.ndarray
    S: np.ndarray
    tx: np.ndarray
    ty: np.ndarray
    body: object
    J: np.ndarray
    Gm: np.ndarray
    G2: np.ndarray

    @property
    def G(self) -> np.ndarray:
        """The velocity Jacobian (K, 9, 6 + NM + n_xi) on ``w = [v, omega, eta_dot, xi_dot]``."""
        K = self.J.shape[0]
        return np.concatenate([np.broadcast_to(_ROWS_ON_X, (K, 9, 3)), self.J, self.Gm, self.G2], axis=2)

    def residual(self) -> np.ndarray:
        """The nine position constraints ``Phi_k = x + R s_k - S_k`` (K, 9) m."""
        return (self.feet - self.S).reshape(len(self.R), 9)


def feet_b2(model: Model, eta: np.ndarray | None = None) -> np.ndarray:
    """Feet A2, B2, C2 in b2 relative to the mass centre, (3, 3) m: the scene's legs; with a flexible cart in its
    mean axes (``model.foot_modes``) and the modal state ``eta`` (NM,) or K of them (K, NM), moved by its modes,
    ``s_k + Psi_k eta`` ((3, 3) or (K, 3, 3))."""
    c = model.scene.cart
    s = np.array([c.leg_a, c.leg_b, c.leg_c], dtype=float)
    if eta is not None and model.foot_modes is not None:
        s = s + np.einsum("pcn,...n->...pc", model.foot_modes, eta)
    return s


def contact_material(model: Model, xi: np.ndarray) -> np.ndarray:
    """Material (x, y) of A1, B1, C1, (K, 3, 2) m, from the contact coordinates ``xi`` (K, 4) or, planar, (K, 6)."""
    xi = np.asarray(xi, dtype=float)
    if xi.shape[-1] == 6:
        return xi.reshape(len(xi), 3, 2).copy()
    P = np.empty((len(xi), 3, 2))
    P[:, :2, 1] = model.rail1_y
    P[:, :, 0], P[:, 2, 1] = xi[:, :3], xi[:, 3]
    return P


def contact_block(model: Model, x: np.ndarray, R: np.ndarray, eta: np.ndarray, xi: np.ndarray,
                  points=None) -> ContactBlock:
    """:class:`ContactBlock` of K configurations: ``x`` (K, 3) m, ``R`` (K, 3, 3), ``eta`` (K, NM), ``xi`` (K, n_xi) m;
    the body's modes at the material points from ``points(P)`` (the trig runs': the compiled step's own evaluation,
    :meth:`tricontact.sim.integrators.trig.TrigInertial.points`), by default its kind's numpy evaluation
    (:func:`tricontact.sim.bodies.surface_points.body_points`)."""
    K, nm, n_xi = len(x), model.n_modes, xi.shape[1]
    s = np.broadcast_to(feet_b2(model, eta), (K, 3, 3))
    feet = x[:, None, :] + np.einsum("kij,kpj->kpi", R, s)
    P = contact_material(model, xi)
    body = body_points(model.basis, P) if points is None else points(P)
    S = body.at("u", eta)                                      # Eq. 11
    S[..., :2] += P
    tx, ty = body.at("x", eta), body.at("y", eta)
    tx[..., 0] += 1.0
    ty[..., 1] += 1.0
    J = -(R[:, None] @ skew(s)).reshape(K, 9, 3)
    Gm = -body.U
    if model.foot_modes is not None:   # a flexible cart in its mean axes: its modes move the feet by R Psi_k
        Gm = Gm + np.einsum("kij,pjn->kpin", R, model.foot_modes)
    G2 = np.zeros((K, 3, 3, n_xi))
    for j in range(n_xi):
        foot, along_y = _xi_tangent(j, n_xi)
        G2[:, foot, :, j] = -(ty if along_y else tx)[:, foot]
    return ContactBlock(R, s, feet, P, S, tx, ty, body, J, Gm.reshape(K, 9, nm), G2.reshape(K, 9, n_xi))


def _xi_tangent(j: int, n_xi: int) -> tuple[int, bool]:
    """The foot of contact coordinate j and whether it moves along y (:data:`_XI_FOOT`)."""
    return (j // 2, j % 2 == 1) if n_xi == 6 else (_XI_FOOT[j], j == 3)


def material_rates(xi_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Material x- and y-rates (K, 3) of A1, B1, C1 from ``xi_dot`` (K, 4) or, planar, (K, 6), m/s."""
    n_xi = xi_dot.shape[1]
    sx, sy = np.zeros((len(xi_dot), 3)), np.zeros((len(xi_dot), 3))
    for j in range(n_xi):
        foot, along_y = _xi_tangent(j, n_xi)
        (sy if along_y else sx)[:, foot] = xi_dot[:, j]
    return sx, sy


def gamma(model: Model, c: ContactBlock, omega, eta, eta_dot, xi_dot) -> np.ndarray:
    """Quadratic-velocity part of the nine acceleration constraints of K states, (K, 9) m/s^2.

    ``d2 Phi/dt2 = G z + gamma`` with ``z = [a, omega_dot, eta_ddot, xi_ddot]``; ``omega`` (K, 3) b2, ``eta``,
    ``eta_dot`` (K, NM), ``xi_dot`` (K, n_xi).  Cart: ``R (w x (w x s_k))``; a flexible cart in its mean axes adds
    the Coriolis term ``2 R (w x Psi_k eta_dot)``.  Body (a point sliding over a moving surface):
    ``(sx^2 U_xx + 2 sx sy U_xy + sy^2 U_yy) eta + 2 (sx U_x + sy U_y) eta_dot``.
    """
    rel = cross(omega[:, None, :], c.s)
    if model.foot_modes is not None:   # the feet's velocity in b2 from the cart's modes: Coriolis 2 w x Psi eta_dot
        rel = rel + 2.0 * np.einsum("pcn,kn->kpc", model.foot_modes, eta_dot)
    sx, sy = material_rates(xi_dot)
    ex, ey, b = sx[..., None], sy[..., None], c.body
    return (np.einsum("kij,kpj->kpi", c.R, cross(omega[:, None, :], rel))
            - ex * ex * b.at("xx", eta) - 2.0 * ex * ey * b.at("xy", eta) - ey * ey * b.at("yy", eta)
            - 2.0 * (ex * b.at("x", eta_dot) + ey * b.at("y", eta_dot))).reshape(len(omega), 9)


# --------------------------------------------------------------------------- dynamics
@dataclass(frozen=True)
class InertialEvaluation:
    """The right-hand side at K states (of one state, :func:`evaluate_inertial`: no leading axis).

    derivative : (K, size) time derivative of the flat states
    forces : (K, 3, 3) force of the plate on the cart at A, B, C in b1, N (the multipliers)
    z1 : (K, 6 + NM) ``[a (b1), omega_dot (b2), eta_ddot]``
    xi_ddot : (K, n_xi) m/s^2
    contacts : ContactBlock (K states, or K = 1)
    """

    derivative: np.ndarray
    forces: np.ndarray
    z1: np.ndarray
    xi_ddot: np.ndarray
    contacts: ContactBlock


def intrinsic_forces(model: Model, omega: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """The applied forces ``Q1`` (K, 6 + NM) on ``[x, rotation (b2), eta]`` of the free system: gyroscopic
    ``-w x I_b w`` and the modes' stiffness ``-Omega^2 eta`` (paper Eq. 28)."""
    Q1 = np.zeros((len(omega), 6 + model.n_modes))
    Q1[:, 3:6] = -cross(omega, omega @ model.inertia.T)
    Q1[:, 6:] = -model.omega2 * eta
    return Q1


def solve_partitioned(model: Model, c: ContactBlock, g: np.ndarray, Q1: np.ndarray, t: float = np.nan,
                      xi1_ddot: np.ndarray | None = None):
    """Partitioned solve of the singular-mass saddle-point system (module docstring) at K states, with the
    applied forces ``Q1`` (K, 6 + NM) and the bias ``g`` (K, 9).

    Returns ``z1`` (K, 6 + NM) ``[a, omega_dot, eta_ddot]``, ``xi_ddot`` (K, n_xi) and the multipliers ``f`` (K, 9)
    = forces of the plate on the cart, N.  ``xi1_ddot`` (K,) m/s^2 replaces foot A's frictionless equation
    ``-t_x . f_A = 0`` by the rheonomic ``xi1_ddot = a_ref(t)`` (a prescribed drive).
    """
    JI = c.J @ model.inertia_inv
    A = _XX / model.mass + JI @ c.J.transpose(0, 2, 1) + c.Gm @ c.Gm.transpose(0, 2, 1)   # G1 M1^-1 G1^T
    Minv_Q1 = np.concatenate([Q1[:, 0:3] / model.mass, Q1[:, 3:6] @ model.inertia_inv.T, Q1[:, 6:]], axis=1)
    r = -g - (Minv_Q1[:, 0:3] @ _ROWS_ON_X.T + (c.J @ Minv_Q1[:, 3:6, None])[..., 0]
              + (c.Gm @ Minv_Q1[:, 6:, None])[..., 0])
    f, xi_ddot = solve_massless(A, c.G2, r, t, "inertial saddle-point", None if xi1_ddot is None else (0, xi1_ddot))
    z1 = Minv_Q1 + np.concatenate([f.reshape(-1, 3, 3).sum(axis=1) / model.mass, np.einsum("kri,kr->ki", JI, f),
                                   np.einsum("krn,kr->kn", c.Gm, f)], axis=1)
    return z1, xi_ddot, f


def evaluate_block(model: Model, Y: np.ndarray, t: float = np.nan) -> InertialEvaluation:
    """Contacts -> gamma -> partitioned saddle-point solve -> state derivatives, of K flat states ``Y`` (K, size)."""
    st = layout_of(model).unpack(Y)
    c = contact_block(model, st.x, quat_matrices(st.quat), st.eta, st.xi)
    g = gamma(model, c, st.omega, st.eta, st.eta_dot, st.xi_dot)
    z1, xi_ddot, f = solve_partitioned(model, c, g, intrinsic_forces(model, st.omega, st.eta), t)
    der = np.concatenate([st.v, quat_rate(st.quat, st.omega), st.eta_dot, z1, st.xi_dot, xi_ddot], axis=1)
    return InertialEvaluation(der, f.reshape(-1, 3, 3), z1, xi_ddot, c)


def evaluate_inertial(model: Model, y: np.ndarray, t: float = np.nan) -> InertialEvaluation:
    """:func:`evaluate_block` of one flat state ``y`` (size,): its arrays without the leading axis, but
    ``contacts`` (K = 1)."""
    ev = evaluate_block(model, np.asarray(y, dtype=float)[None], t)
    return InertialEvaluation(ev.derivative[0], ev.forces[0], ev.z1[0], ev.xi_ddot[0], ev.contacts)


def contacts(model: Model, x, quat, eta, xi) -> ContactBlock:
    """:func:`contact_block` of one configuration (x (3,), quat (4,), eta (NM,), xi (n_xi,)): K = 1."""
    return contact_block(model, np.asarray(x, dtype=float)[None], quat_matrix(quat)[None],
                         np.asarray(eta, dtype=float)[None], np.asarray(xi, dtype=float)[None])


def residual(c: ContactBlock) -> np.ndarray:
    """Nine position constraints (9,) m of one configuration's :func:`contacts`."""
    return c.residual()[0]


def rhs_inertial(model: Model, t: float, y: np.ndarray) -> np.ndarray:
    """Time derivative of the inertial flat state (index-1 form, nine constraints)."""
    return evaluate_inertial(model, y, t).derivative


def energy_inertial(model: Model, y: np.ndarray):
    """Total energy, J: cart translation + rotation + plate kinetic + strain, of one state ``y`` (size,) (a float)
    or of K states (K, size) ((K,))."""
    st = layout_of(model).unpack(y)
    e = 0.5 * (model.mass * (st.v * st.v).sum(-1) + ((st.omega @ model.inertia) * st.omega).sum(-1)
               + (st.eta_dot * st.eta_dot).sum(-1) + (model.omega2 * st.eta * st.eta).sum(-1))
    return float(e) if np.ndim(e) == 0 else e


def velocity_residual(model: Model, y: np.ndarray) -> np.ndarray:
    """Nine velocity constraints ``G w`` (9,) m/s."""
    st = layout_of(model).unpack(y)
    c = contacts(model, st.x, st.quat, st.eta, st.xi)
    return c.G[0] @ np.concatenate([st.v, st.omega, st.eta_dot, st.xi_dot])


# --------------------------------------------------------------------------- assembly / projection


def _scene_modal(model: Model):
    eta = np.zeros(model.n_modes)
    for k, val in model.scene.initial.eta.items():
        eta[k - 1] = val
    eta_dot = np.zeros(model.n_modes)
    for k, val in model.scene.initial.eta_dot.items():
        eta_dot[k - 1] = val
    return eta, eta_dot


def _position_jacobian(model: Model, c: ContactBlock) -> np.ndarray:
    """d Phi / d [x (3), body rotation increment (3), xi (n_xi)], (9, 6 + n_xi), of one configuration."""
    G = c.G[0]
    return np.hstack([G[:, :6], G[:, 6 + model.n_modes:]])


def _rotate(quat: np.ndarray, dphi: np.ndarray) -> np.ndarray:
    q = quat_multiply(quat, quat_from_rotvec(dphi))
    return q / np.linalg.norm(q)


def assemble_inertial(model: Model, hinge: np.ndarray | None = None) -> np.ndarray:
    """Initial inertial state on the nine constraints, from the scene.

    eta from ``scene.initial.eta`` (1-based), xi1 = ``initial.a1_x`` held; Newton in
    x, attitude and xi2..xi4.  Velocities: eta_dot from ``initial.eta_dot``, the nine
    velocity constraints plus ``xi1_dot = initial.cart_speed`` for v, omega, xi_dot.
    Planar mode: A1 = (a1_x, rail1_y) and B1's y held (the hinge chain's assembly,
    :func:`tricontact.sim.dynamics.assembly.assemble`), and the launch rows of
    :func:`tricontact.sim.contact.planar.launch_rows` in these coordinates: ``v_x = initial.cart_vx``,
    ``v_y = cart_vy`` and the space-frame yaw rate ``(R omega)_z = yaw_rate``.

    The static start (``initial.static``, :func:`tricontact.sim.dynamics.assembly.settle_static`) and a
    prescribed travel (launched at its reference speed) are the hinge chain's assembly, converted
    (:func:`from_hinge_state`): the state the eliminated formulation starts from, in these coordinates
    (``hinge``: that assembly's state, when the caller has it).
    """
    sc = model.scene
    if sc.initial.static or prescribed_drive(model) is not None:
        from .assembly import assemble          # the static settle is written once, in the hinge chain
        return from_hinge_state(model, assemble(model)[0] if hinge is None else hinge)
    y = _assemble_free(model)
    if model.foot_modes is not None and sc.cart.start_deflected:   # the legs at rest in their deflection
        from .assembly import settle_legs
        npl, eta_dot = model.n_plate_modes, layout_of(model).slices()["eta_dot"]
        y = settle_legs(model, y, lambda zeta: (_assemble_free(model, zeta), 0),
                        lambda st: evaluate_inertial(model, st).derivative[eta_dot][npl:])[0]
    return y


def _assemble_free(model: Model, cart_zeta: np.ndarray | None = None) -> np.ndarray:
    """:func:`assemble_inertial`'s state from the scene's modal state, a flexible cart's modes at ``cart_zeta``
    (NMc,; default 0)."""
    sc = model.scene
    lay = layout_of(model)
    eta, eta_dot = _scene_modal(model)
    if cart_zeta is not None:
        eta[model.n_plate_modes:] = cart_zeta
    s = feet_b2(model)
    a1 = sc.initial.a1_x
    yr = model.rail1_y
    xi = np.array([a1, a1 + s[1, 0] - s[0, 0], a1 + s[2, 0] - s[0, 0], yr + s[2, 1] - s[0, 1]])
    held = [0]                                      # xi1 (planar: and A1's, B1's y)
    if lay.n_xi == 6:
        xi = np.array([a1, yr, xi[1], yr, xi[2], xi[3]])
        held = [0, 1, 3]
    free = np.setdiff1d(np.arange(lay.n_xi), held)
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    w_a = float(model.basis.evaluate(a1, yr).u[0, 2] @ eta)
    x = np.array([a1, yr, w_a]) - s[0]
    for _ in range(ASSEMBLY_MAX_ITER):
        c = contacts(model, x, quat, eta, xi)
        phi = residual(c)
        if np.max(np.abs(phi)) <= ASSEMBLY_TOL:
            break
        A = _position_jacobian(model, c)
        step = np.linalg.solve(np.delete(A, 6 + np.array(held), axis=1), -phi)
        x = x + step[0:3]
        quat = _rotate(quat, step[3:6])
        xi[free] += step[6:]
    c = contacts(model, x, quat, eta, xi)
    res = np.max(np.abs(residual(c)))
    if not res <= ASSEMBLY_TOL:
        raise AssemblyError("initial.eta", dict(sc.initial.eta),
                            f"inertial assembly did not converge (residual {res:.3g} m)")
    if lay.n_xi == 6:                               # v_x, v_y and the yaw rate about b1's z
        launch = np.zeros((3, 12))
        launch[0, 0], launch[1, 1], launch[2, 3:6] = 1.0, 1.0, c.R[0, 2]
        rates = [sc.initial.cart_vx, sc.initial.cart_vy, sc.initial.yaw_rate]
    else:                                           # the speed along the rail
        launch, rates = np.eye(10)[6:7], [sc.initial.cart_speed]
    A = np.vstack([_position_jacobian(model, c), launch])
    b = np.concatenate([-c.Gm[0] @ eta_dot, rates])
    w = np.linalg.solve(A, b)
    return lay.pack(x, quat, eta, w[0:3], w[3:6], eta_dot, xi, w[6:])


def project_inertial(model: Model, y: np.ndarray, t: float = np.nan) -> np.ndarray:
    """Geometric constraint control (Yoon et al., paper Ref. 17) in inertial coordinates.

    Quaternion normalised; then minimum-norm Gauss-Newton steps in x, attitude and xi
    onto Phi = 0; then a minimum-norm correction of v, omega, xi_dot onto G w = 0.
    The plate's modal state (eta, eta_dot) is never changed.  Returns a new state,
    or ``y`` itself when nothing needed correcting.
    """
    lay = layout_of(model)
    st = lay.unpack(np.array(y, dtype=float))
    norm = np.linalg.norm(st.quat)
    changed = abs(norm - 1.0) > QUAT_NORM_TOL
    x, quat, xi = st.x.copy(), st.quat / norm, st.xi.copy()
    for _ in range(PROJECTION_MAX_ITER):
        c = contacts(model, x, quat, st.eta, xi)
        phi = residual(c)
        if np.max(np.abs(phi)) <= PROJECTION_TOL:
            break
        step = np.linalg.lstsq(_position_jacobian(model, c), -phi, rcond=None)[0]
        x = x + step[0:3]
        quat = _rotate(quat, step[3:6])
        xi = xi + step[6:]
        changed = True
    else:
        raise SingularConstraints(t, f"inertial position projection did not converge "
                                     f"(residual {np.max(np.abs(phi)):.3g} m)")
    wc = np.concatenate([st.v, st.omega, st.xi_dot])
    err = _position_jacobian(model, c) @ wc + c.Gm[0] @ st.eta_dot
    if np.max(np.abs(err)) > VELOCITY_TOL:
        wc = wc - np.linalg.lstsq(_position_jacobian(model, c), err, rcond=None)[0]
        changed = True
    if not changed:
        return y
    return lay.pack(x, quat, st.eta, wc[0:3], wc[3:6], st.eta_dot, xi, wc[6:])


def stop_impulse(model: Model, y: np.ndarray, s_dot: float) -> np.ndarray:
    """The state right after a prescribed travel's velocity jumps to ``s_dot`` (m/s; a buffer stop): the
    perfectly plastic impact that sets A1's rate ``xi1_dot`` to it and keeps the feet on the surface.

    The impulses ``p`` (9,) N s of the plate on the cart at A, B, C solve the saddle-point system of the
    accelerations (module docstring) at velocity level,

        [[G1 M1^-1 G1^T, G2], [G2^T, 0]] [p; xi_dot+] = [-G1 nu-; 0],   nu+ = nu- + M1^-1 G1^T p,

    the frictionless row of A's rail coordinate replaced by the drive's ``xi1_dot+ = s_dot`` (its impulse
    along the rail is the drive's).  So ``nu+`` is the M1-orthogonal projection of ``nu- = [v, omega, eta_dot]``
    onto the velocity constraints, and the energy lost is the kinetic energy of the velocity change,
    ``(1/2) dnu^T M1 dnu`` (Carnot's theorem).  Positions are unchanged.  Rails only (no planar contact).
    """
    lay = layout_of(model)
    st = lay.unpack(np.array(y, dtype=float))
    if st.xi.size != 4:
        raise InputError("rails.mode", "planar", "a buffer stop needs the rails (A1 and B1 on rail 1)")
    c = contacts(model, st.x, st.quat, st.eta, st.xi)
    nu = np.concatenate([st.v, st.omega, st.eta_dot])
    g = c.G[0, :, :nu.size] @ nu                        # G1 nu-: the velocity rows' bias, no applied force
    dnu, xi_dot, _ = solve_partitioned(model, c, g[None], np.zeros((1, nu.size)), xi1_ddot=np.array([s_dot]))
    nu = nu + dnu[0]
    return lay.pack(st.x, st.quat, st.eta, nu[0:3], nu[3:6], nu[6:], st.xi, xi_dot[0])


def from_hinge_state(model: Model, flat: np.ndarray) -> np.ndarray:
    """Convert an approach-1 flat state (:mod:`tricontact.sim.core.state` layout) to the inertial state.

    Positions from :func:`tricontact.sim.contact.kinematics.cart_points_exact` and ``cart_rotation``;
    the mass-centre velocity and angular velocity by a complex-step derivative of
    those maps along nu_dot (exact to rounding; needs a p-frame map that accepts
    complex arguments, as ``euler123`` does); xi_dot from this module's own nine
    velocity constraints (least squares, exact on a consistent state).  The tests' bridge between the
    formulations, and :func:`assemble_inertial`'s for the starts the hinge chain's assembly makes (the only
    places this module touches the hinge chain).
    """
    from ..contact.kinematics import cart_points_exact, cart_rotation   # conversion only

    lay1 = model.layout
    q, v, xi = flat[lay1.q], flat[lay1.v], flat[lay1.xi]
    h = COMPLEX_STEP
    qc = q + 1j * h * v
    try:
        pts = cart_points_exact(model, qc)
        Rc = cart_rotation(model, qc)
    except TypeError:
        raise InputError("hinge.p_frame", model.scene.hinge.p_frame,
                         "from_hinge_state needs a p-frame map that accepts complex arguments "
                         "(euler123); start from assemble_inertial instead") from None
    x, xdot = pts[3].real, pts[3].imag / h
    R, Rdot = Rc.real, Rc.imag / h
    W = R.T @ Rdot
    omega = np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2.0
    quat = quat_from_matrix(R)
    eta, eta_dot = q[6:], v[6:]
    c = contacts(model, x, quat, eta, xi)
    G = c.G[0]
    rhs = -(G[:, :6] @ np.concatenate([xdot, omega]) + c.Gm[0] @ eta_dot)
    xi_dot = np.linalg.lstsq(c.G2[0], rhs, rcond=None)[0]
    return layout_of(model).pack(x, quat, eta, xdot, omega, eta_dot, xi, xi_dot)
