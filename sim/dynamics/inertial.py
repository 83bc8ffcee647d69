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
from ..core.rotations import euler123_angles, skew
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


# --------------------------------------------------------------------------- rotations
# --------------------------------------------------------------------------- kinematics
@dataclass(frozen=True)
class Contacts:
    """Cart feet and plate surface at the contact points; arrays per k = A, B, C.

    R : (3, 3) b2 -> b1
    feet : (3, 3) foot positions x + R s_k in b1, m
    S : (3, 3) plate points S_k in b1, m
    U, Ux, Uy, Uxx, Uxy, Uyy : (3, 3, NM) modes and derivatives at A1, B1, C1
    tx, ty : (3, 3) deformed tangents
    G : (9, 6 + NM + n_xi) velocity Jacobian on ``w = [v, omega, eta_dot, xi_dot]``
    """

    R: np.ndarray
    feet: np.ndarray
    S: np.ndarray
    U: np.ndarray
    Ux: np.ndarray
    Uy: np.ndarray
    Uxx: np.ndarray
    Uxy: np.ndarray
    Uyy: np.ndarray
    tx: np.ndarray
    ty: np.ndarray
    G: np.ndarray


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
    """Material (x, y) of A1, B1, C1, (3, 2) m, from ``xi`` (4,) or, planar, (6,)."""
    if xi.size == 6:
        return np.array(xi, dtype=float).reshape(3, 2)
    yr = model.rail1_y
    return np.array([[xi[0], yr], [xi[1], yr], [xi[2], xi[3]]])


def contacts(model: Model, x, quat, eta, xi) -> Contacts:
    """Position-level quantities of the nine constraints (Eq. 15-17 for a free cart)."""
    nm = model.n_modes
    s = feet_b2(model, eta)
    R = quat_matrix(quat)
    feet = x + s @ R.T
    r = contact_material(model, xi)
    smp = model.basis.evaluate(r[:, 0], r[:, 1])
    S = np.zeros((3, 3))
    S[:, :2] = r
    S += smp.u @ eta
    tx = smp.ux @ eta
    tx[:, 0] += 1.0
    ty = smp.uy @ eta
    ty[:, 1] += 1.0
    G = np.zeros((3, 3, 6 + nm + xi.size))
    G[:, :, 0:3] = np.eye(3)
    for k in range(3):
        G[k, :, 3:6] = -R @ skew(s[k])
    G[:, :, 6:6 + nm] = -smp.u
    if model.foot_modes is not None:   # a flexible cart in its mean axes: its modes move the feet by R Psi_k
        G[:, :, 6:6 + nm] += np.einsum("ij,kjn->kin", R, model.foot_modes)
    o = 6 + nm
    if xi.size == 6:                   # planar: x, y of every foot
        for k in range(3):
            G[k, :, o + 2 * k] = -tx[k]
            G[k, :, o + 2 * k + 1] = -ty[k]
    else:
        G[0, :, o + 0] = -tx[0]
        G[1, :, o + 1] = -tx[1]
        G[2, :, o + 2] = -tx[2]
        G[2, :, o + 3] = -ty[2]
    return Contacts(R, feet, S, smp.u, smp.ux, smp.uy, smp.uxx, smp.uxy, smp.uyy, tx, ty, G.reshape(9, -1))


def residual(c: Contacts) -> np.ndarray:
    """Nine position constraints (9,) m."""
    return (c.feet - c.S).reshape(9)


def material_rates(xi_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Material x- and y-rates (3,) of A1, B1, C1 from xi_dot (4,) or, planar, (6,), m/s."""
    if xi_dot.size == 6:
        return xi_dot[0::2].copy(), xi_dot[1::2].copy()
    return (np.array([xi_dot[0], xi_dot[1], xi_dot[2]]), np.array([0.0, 0.0, xi_dot[3]]))


def gamma(model: Model, c: Contacts, omega, eta, eta_dot, xi_dot) -> np.ndarray:
    """Quadratic-velocity part of the nine acceleration constraints, (9,) m/s^2.

    ``d2 Phi/dt2 = G z + gamma`` with ``z = [a, omega_dot, eta_ddot, xi_ddot]``.
    Cart: ``R (w x (w x s_k))``; a flexible cart in its mean axes, with ``s_k + Psi_k eta``, adds the Coriolis
    term ``2 R (w x Psi_k eta_dot)``.  Plate (a point sliding over a moving surface):
    ``(sx^2 U_xx + 2 sx sy U_xy + sy^2 U_yy) eta + 2 (sx U_x + sy U_y) eta_dot``.
    """
    s = feet_b2(model, eta)
    cart = np.cross(omega, np.cross(omega, s))
    if model.foot_modes is not None:   # the feet's velocity in b2 from the cart's modes: Coriolis 2 w x Psi eta_dot
        cart += 2.0 * np.cross(omega, model.foot_modes @ eta_dot)
    cart = cart @ c.R.T
    sx, sy = material_rates(xi_dot)
    curv = (sx[:, None, None] ** 2 * c.Uxx + 2.0 * (sx * sy)[:, None, None] * c.Uxy
            + sy[:, None, None] ** 2 * c.Uyy) @ eta
    conv = 2.0 * (sx[:, None, None] * c.Ux + sy[:, None, None] * c.Uy) @ eta_dot
    return (cart - curv - conv).reshape(9)


# --------------------------------------------------------------------------- dynamics
@dataclass(frozen=True)
class InertialEvaluation:
    """Right-hand side at one state.

    derivative : (size,) time derivative of the flat state
    forces : (3, 3) force of the plate on the cart at A, B, C in b1, N
    xi_ddot : (n_xi,) m/s^2
    contacts : Contacts
    """

    derivative: np.ndarray
    forces: np.ndarray
    xi_ddot: np.ndarray
    contacts: Contacts


def m1_solve(model: Model, B: np.ndarray) -> np.ndarray:
    """``M1^-1 B`` block by block, for B (..., 6 + NM, N) on ``[v, omega, eta_dot]`` (a stack of K states' in
    front, or none): ``M1 = blockdiag(m I, I_b, I_NM)`` (module docstring).  ``B = G1^T`` gives the constraint
    rows' ``M1^-1 G1^T``, ``B = Q1[..., None]`` the applied forces' accelerations."""
    out = np.empty(B.shape)
    out[..., 0:3, :] = B[..., 0:3, :] / model.mass
    out[..., 3:6, :] = np.linalg.solve(model.inertia, B[..., 3:6, :])
    out[..., 6:, :] = B[..., 6:, :]
    return out


def solve_partitioned(model: Model, c: Contacts, omega, eta, g, t: float = np.nan):
    """Partitioned solve of the singular-mass saddle-point system (module docstring).

    Returns ``z1 = [a (3), omega_dot (3), eta_ddot (NM)]``, ``xi_ddot`` (n_xi,) and the
    multipliers ``f`` (9,) = forces of the plate on the cart, N.
    """
    nm = model.n_modes
    Ib = model.inertia
    G1, G2 = c.G[:, :6 + nm], c.G[:, 6 + nm:]
    Q1 = np.concatenate([np.zeros(3), -np.cross(omega, Ib @ omega), -model.omega2 * eta])
    Minv_G1T = m1_solve(model, G1.T)
    Minv_Q1 = m1_solve(model, Q1[:, None])[:, 0]
    f, xi_ddot = solve_massless(G1 @ Minv_G1T, G2, -g - G1 @ Minv_Q1, t, "inertial saddle-point")
    z1 = Minv_Q1 + Minv_G1T @ f
    return z1, xi_ddot, f


def evaluate_inertial(model: Model, y: np.ndarray, t: float = np.nan) -> InertialEvaluation:
    """Contacts -> gamma -> partitioned saddle-point solve -> state derivative."""
    st = layout_of(model).unpack(y)
    c = contacts(model, st.x, st.quat, st.eta, st.xi)
    g = gamma(model, c, st.omega, st.eta, st.eta_dot, st.xi_dot)
    z1, xi_ddot, f = solve_partitioned(model, c, st.omega, st.eta, g, t)
    nm = model.n_modes
    der = np.concatenate([st.v, quat_rate(st.quat, st.omega), st.eta_dot,
                          z1[0:3], z1[3:6], z1[6:6 + nm], st.xi_dot, xi_ddot])
    return InertialEvaluation(der, f.reshape(3, 3), xi_ddot, c)


def rhs_inertial(model: Model, t: float, y: np.ndarray) -> np.ndarray:
    """Time derivative of the inertial flat state (index-1 form, nine constraints)."""
    return evaluate_inertial(model, y, t).derivative


def energy_inertial(model: Model, y: np.ndarray) -> float:
    """Total energy, J: cart translation + rotation + plate kinetic + strain."""
    st = layout_of(model).unpack(y)
    return float(0.5 * model.mass * st.v @ st.v + 0.5 * st.omega @ model.inertia @ st.omega
                 + 0.5 * st.eta_dot @ st.eta_dot + 0.5 * (model.omega2 * st.eta) @ st.eta)


def velocity_residual(model: Model, y: np.ndarray) -> np.ndarray:
    """Nine velocity constraints ``G w`` (9,) m/s."""
    st = layout_of(model).unpack(y)
    c = contacts(model, st.x, st.quat, st.eta, st.xi)
    return c.G @ np.concatenate([st.v, st.omega, st.eta_dot, st.xi_dot])


def outputs_inertial(model: Model, y: np.ndarray) -> dict:
    """Output channels of one state (b1 components, SI; angles Euler 1-2-3 of b2 in b1).

    Keys: ``X, Y, Z`` m; ``roll, pitch, yaw`` rad; ``w_mid`` m; ``xi`` (4,) m;
    ``eta`` (NM,) sqrt(kg) m; ``energy`` J; ``residual`` max |Phi| m;
    ``forces`` (3, 3) N (plate on cart at A, B, C).
    """
    ev = evaluate_inertial(model, y)
    st = layout_of(model).unpack(y)
    roll, pitch, yaw = euler123_angles(ev.contacts.R)
    return dict(X=st.x[0], Y=st.x[1], Z=st.x[2], roll=roll, pitch=pitch, yaw=yaw,
                w_mid=float(model.mid_row @ st.eta), xi=st.xi.copy(), eta=st.eta.copy(),
                energy=energy_inertial(model, y), residual=float(np.max(np.abs(residual(ev.contacts)))),
                forces=ev.forces)


# --------------------------------------------------------------------------- assembly / projection


def _scene_modal(model: Model):
    eta = np.zeros(model.n_modes)
    for k, val in model.scene.initial.eta.items():
        eta[k - 1] = val
    eta_dot = np.zeros(model.n_modes)
    for k, val in model.scene.initial.eta_dot.items():
        eta_dot[k - 1] = val
    return eta, eta_dot


def _position_jacobian(model: Model, c: Contacts) -> np.ndarray:
    """d Phi / d [x (3), body rotation increment (3), xi (4)], (9, 10)."""
    nm = model.n_modes
    return np.hstack([c.G[:, :6], c.G[:, 6 + nm:]])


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
    nm = model.n_modes
    if lay.n_xi == 6:                               # v_x, v_y and the yaw rate about b1's z
        launch = np.zeros((3, 12))
        launch[0, 0], launch[1, 1], launch[2, 3:6] = 1.0, 1.0, c.R[2]
        rates = [sc.initial.cart_vx, sc.initial.cart_vy, sc.initial.yaw_rate]
    else:                                           # the speed along the rail
        launch, rates = np.eye(10)[6:7], [sc.initial.cart_speed]
    A = np.vstack([np.hstack([c.G[:, :6], c.G[:, 6 + nm:]]), launch])
    b = np.concatenate([-c.G[:, 6:6 + nm] @ eta_dot, rates])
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
    nm = model.n_modes
    wc = np.concatenate([st.v, st.omega, st.xi_dot])
    err = c.G[:, :6] @ wc[:6] + c.G[:, 6 + nm:] @ wc[6:] + c.G[:, 6:6 + nm] @ st.eta_dot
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
    nm = model.n_modes
    G1, G2 = c.G[:, :6 + nm], c.G[:, 6 + nm:]
    Minv_G1T = m1_solve(model, G1.T)
    nu = np.concatenate([st.v, st.omega, st.eta_dot])
    A = np.zeros((13, 13))
    A[:9, :9] = G1 @ Minv_G1T
    A[:9, 9:] = G2
    A[9:, :9] = G2.T
    b = np.concatenate([-(G1 @ nu), np.zeros(4)])
    A[9] = 0.0                                         # xi1_dot+ = s_dot instead of -t_x(A) . p_A = 0
    A[9, 9] = 1.0
    b[9] = s_dot
    sol = np.linalg.solve(A, b)
    nu = nu + Minv_G1T @ sol[:9]
    return lay.pack(st.x, st.quat, st.eta, nu[0:3], nu[3:6], nu[6:], st.xi, sol[9:])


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
    nm = model.n_modes
    rhs = -(c.G[:, :6] @ np.concatenate([xdot, omega]) + c.G[:, 6:6 + nm] @ eta_dot)
    xi_dot = np.linalg.lstsq(c.G[:, 6 + nm:], rhs, rcond=None)[0]
    return layout_of(model).pack(x, quat, eta, xdot, omega, eta_dot, xi, xi_dot)
