"""Recursive kinematics of the cart through the hinge at node p (paper Eq. 1-10).

Chain: plate node p (material point r_p, elastic displacement u_p = U_p eta and
elastic rotation beta = B_p eta) -> p frame ``C_p = Rot(beta)`` -> hinge translation
y (in the p frame, Eq. 10) and Euler 1-2-3 angles theta (Eq. 6) -> cart frame
``C = C_p R123(theta)``.  A cart point with offset d from q (in b2, Eq. 7) sits at

    P = r_p + U_p eta + C_p y + C d                                  (Eq. 1-3, 7)

For each cart point the module returns the position, the velocity Jacobian
``J`` (3, n) with ``P_dot = J nu_dot`` and the velocity-quadratic acceleration
``b`` (3,) with ``P_ddot = J nu_ddot + b``; likewise for the cart's angular
velocity (Eq. 5, 8).  All vectors in b1 (the inertial frame).

Two kinematic fidelities:

* exact (default): proper rotations throughout, exact Coriolis and centripetal terms;
* small-angle (the paper's Sec. V assumption): the position map linearised in the
  rotations, ``C_p ~ I + skew(beta)`` acting on y and ``C ~ I + skew(beta + theta)``
  acting on d, differentiated consistently; omega = beta_dot + theta_dot.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..core.rotations import Euler123, accel_matrix, cross, cross3, skew, skew3
from ..core.state import MODAL, ROTATION, TRANSLATION


_ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class CartKinematics:
    """Cart kinematics at one state. ``n`` = 6 + NM; vectors in b1.

    points : (P, 3) positions of A2, B2, C2 and the (undeformed) mass centre, m; a flexible
        cart's deck centre and lumped leg masses follow (P = len(model.d_points))
    J : (P, 3, n) their velocity Jacobians
    bias : (P, 3) their velocity-quadratic accelerations, m/s^2
    R : (3, 3) rotation of b2 in b1 as the model uses it (not orthogonal in small-angle mode)
    omega : (3,) angular velocity of b2, rad/s
    Jw : (3, n) angular-velocity Jacobian
    alpha_bias : (3,) velocity-quadratic angular acceleration, rad/s^2
    """

    points: np.ndarray
    J: np.ndarray
    bias: np.ndarray
    R: np.ndarray
    omega: np.ndarray
    Jw: np.ndarray
    alpha_bias: np.ndarray


def cart_kinematics(model: Model, q: np.ndarray, v: np.ndarray) -> CartKinematics:
    """Positions, Jacobians and bias accelerations of the cart points."""
    if model.small_angle:
        return _small_angle(model, q, v)
    return _exact(model, q, v)


def cart_rotation(model: Model, q: np.ndarray) -> np.ndarray:
    """Exact rotation of b2 in b1, (3, 3), whatever the model's fidelity.

    Accepts a complex ``q`` (complex-step derivatives, :func:`tricontact.sim.dynamics.inertial.from_hinge_state`).
    """
    beta = model.B_p @ q[MODAL]
    return model.p_rotation.matrix(beta) @ Euler123.matrix(q[ROTATION])


def cart_points_exact(model: Model, q: np.ndarray) -> np.ndarray:
    """Exact positions of A2, B2, C2 and the mass centre, (4, 3) m (``q`` may be complex)."""
    eta = q[MODAL]
    Cp = model.p_rotation.matrix(model.B_p @ eta)
    R = Cp @ Euler123.matrix(q[ROTATION])
    origin = model.r_p + model.U_p @ eta + Cp @ q[TRANSLATION]
    return origin + cart_offsets(model, eta) @ R.T


def mass_centre(model: Model, q: np.ndarray) -> np.ndarray:
    """The cart's current mass centre in b1, (3,) m: the b2 origin for the rigid cart, the
    mass-weighted mean of the deck and the deformed legs for a flexible one."""
    points = cart_points_exact(model, q)
    if model.cart is None:
        return points[3]
    return model.point_masses @ points / model.mass


def cart_offsets(model: Model, eta: np.ndarray) -> np.ndarray:
    """Cart points relative to q in b2 at the modal state ``eta``, (P, 3) m (Eq. 7, 11 for body j).

    The rigid cart's ``d_points``; a flexible cart's add their elastic displacement
    ``cart_phi @ eta`` (the cart's modes vanish at q: :mod:`tricontact.sim.bodies.flexible_cart`).
    """
    if model.cart_phi is None:
        return model.d_points
    return model.d_points + model.cart_phi @ eta


def cart_velocity(model: Model, q: np.ndarray, v: np.ndarray):
    """Mass-centre velocity (3,) m/s and angular velocity (3,) rad/s of the cart in b1, and R (3, 3).

    The same values as ``kin.J[3] @ v``, ``kin.omega`` and ``kin.R`` of
    :func:`cart_kinematics`, without the Jacobians (for the energy).
    """
    if model.small_angle:
        kin = _small_angle(model, q, v)
        return kin.J[3] @ v, kin.omega, kin.R
    P6 = model.W_p @ np.array([q[MODAL], v[MODAL]]).T
    Cp, Hb, _ = model.p_rotation.frame(P6[3:, 0].tolist(), _ZERO3)
    Rh, Ht, _ = Euler123.frame(q[ROTATION].tolist(), _ZERO3)
    R = Cp @ Rh
    omega_p = Hb @ P6[3:, 1]
    omega = omega_p + Cp @ (Ht @ v[ROTATION])
    rr = Cp @ np.array([q[TRANSLATION], v[TRANSLATION]]).T
    v_cm = (P6[:3, 1] + rr[:, 1] + cross3(omega_p.tolist(), rr[:, 0].tolist())
            + cross3(omega.tolist(), (R @ model.d_points[3]).tolist()))
    return v_cm, omega, R


def _exact(model: Model, q, v) -> CartKinematics:
    n = model.n_coords
    P6 = model.W_p @ np.array([q[MODAL], v[MODAL]]).T     # (6, 2): [u_p; beta] of eta and of eta_dot
    beta, beta_d = P6[3:, 0], P6[3:, 1]
    Cp, Hb, alpha_p_bias = model.p_rotation.frame(beta.tolist(), beta_d.tolist())
    Rh, Ht, Htd = Euler123.frame(q[ROTATION].tolist(), v[ROTATION].tolist())
    R = Cp @ Rh
    HbB = Hb @ model.B_p            # (3, NM): omega_p = HbB eta_dot
    G = Cp @ Ht                     # (3, 3): hinge part of omega
    omega_p = Hb @ beta_d
    w_rel = G @ v[ROTATION]
    omega = omega_p + w_rel
    rr = Cp @ np.array([q[TRANSLATION], v[TRANSLATION], Htd]).T     # rho (p -> q in b1), its relative rate, Cp Htd
    rho, rho_d_rel = rr[:, 0], rr[:, 1]
    wp = omega_p.tolist()
    alpha_bias = alpha_p_bias + rr[:, 2] + cross3(wp, w_rel.tolist())
    D = cart_offsets(model, q[MODAL]) @ R.T        # (P, 3): q -> point in b1
    points = (model.r_p + P6[:3, 0] + rho) + D
    Jw = np.zeros((3, n))
    Jw[:, 3:6] = G
    Jw[:, 6:] = HbB
    J = np.empty((len(D), 3, n))
    J[:, :, 0:3] = Cp
    J[:, :, 3:6] = -_skew_stack(D) @ G
    J[:, :, 6:] = model.U_p - _skew_stack(rho + D) @ HbB
    common = accel_matrix(alpha_p_bias.tolist(), wp) @ rho + 2.0 * (skew3(wp) @ rho_d_rel)
    bias = common + D @ accel_matrix(alpha_bias.tolist(), omega.tolist()).T
    if model.cart_phi is not None:      # a flexible cart: d/dt of R Phi zeta (Eq. 9, 22)
        RPhi = np.einsum("ij,pjk->pik", R, model.cart_phi)         # (P, 3, NM)
        J[:, :, 6:] += RPhi
        bias += 2.0 * cross(omega, RPhi @ v[MODAL])
    return CartKinematics(points, J, bias, R, omega, Jw, alpha_bias)


def _small_angle(model: Model, q, v) -> CartKinematics:
    n = model.n_coords
    y, theta, eta = q[TRANSLATION], q[ROTATION], q[MODAL]
    yd, thd, etad = v[TRANSLATION], v[ROTATION], v[MODAL]
    beta = model.B_p @ eta
    beta_d = model.B_p @ etad
    phi = beta + theta
    R = np.eye(3) + skew(phi)
    d = model.d_points
    points = model.r_p + model.U_p @ eta + y + cross(beta, y) + d + cross(phi, d)
    Jw = np.zeros((3, n))
    Jw[:, 3:6] = np.eye(3)
    Jw[:, 6:] = model.B_p
    J = np.zeros((4, 3, n))
    J[:, :, 0:3] = np.eye(3) + skew(beta)
    J[:, :, 3:6] = -_skew_stack(d)
    J[:, :, 6:] = model.U_p - (skew(y) + _skew_stack(d)) @ model.B_p
    bias = np.broadcast_to(2.0 * cross(beta_d, yd), (4, 3)).copy()
    return CartKinematics(points, J, bias, R, beta_d + thd, Jw, np.zeros(3))


def _skew_stack(V: np.ndarray) -> np.ndarray:
    """Cross-product matrices of stacked vectors, (P, 3) -> (P, 3, 3)."""
    S = np.zeros(V.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -V[..., 2], V[..., 1]
    S[..., 1, 0], S[..., 1, 2] = V[..., 2], -V[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -V[..., 1], V[..., 0]
    return S
