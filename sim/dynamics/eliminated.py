"""Equations of motion with multipliers (paper Eq. 14, 25) and their solution.

    M(nu) nu_ddot = Q(nu, nu_dot) + J5^T lambda5,   J5 nu_ddot = -L gamma

M and Q come from the rigid cart's Newton-Euler equations projected on the
generalised speeds plus the plate's modal equations (Eq. 28, mass-normalised
modes: unit modal mass, stiffness Omega^2).  The saddle-point system is solved by
the null-space method (paper Refs. 14-15): a complete QR factorisation of the
row-scaled J5^T gives both a range basis Y and a null-space basis Z, and a rank
check on R that raises :class:`~tricontact.sim.core.errors.SingularConstraints` when the
constraints no longer fix the cart.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..bodies.base_motion import base_forces
from ..contact.constraints import Surface, eliminate, gamma, jacobians, plate_surface, residual
from ..bodies.drive import (ConstantSpeed, PrescribedDrive, applied_loads, prescribed_drive, prescribed_force,
                            prescribed_row)
from ..core.errors import SingularConstraints
from ..contact.kinematics import CartKinematics, cart_kinematics, cart_points_exact, cart_velocity
from .fused import contact_positions, evaluate_fused
from ..model import Model
from ..core.rotations import cross
from ..core.tolerances import RANK_TOL
from ..core.state import MODAL, RIGID



class Evaluation:
    """Everything the right-hand side computes at one state.

    derivative : (2n + n_xi,) time derivative of the flat state (n_xi = 4, planar 6)
    nu_ddot : (n,) generalised accelerations
    xi_dot : (n_xi,) contact-point rates along the plate, m/s
    forces : (3, 3) force of the plate on the cart at A, B, C in b1, N
    kin : CartKinematics
    surf : Surface
    loads : :class:`~tricontact.sim.bodies.drive.Loads` or None
        The drive and modal damping at this state (staged path, scenes with them only).

    The fast path (:mod:`tricontact.sim.dynamics.fused`) never forms ``kin`` and ``surf``; they are
    computed from the state on first access.
    """

    __slots__ = ("derivative", "nu_ddot", "xi_dot", "forces", "_kin", "_surf", "_model", "_flat", "loads")

    def __init__(self, derivative, nu_ddot, xi_dot, forces, kin=None, surf=None, model=None, flat=None,
                 loads=None):
        self.derivative, self.nu_ddot, self.xi_dot, self.forces = derivative, nu_ddot, xi_dot, forces
        self.loads = loads
        self._kin, self._surf, self._model, self._flat = kin, surf, model, flat

    @property
    def kin(self) -> CartKinematics:
        if self._kin is None:
            lay = self._model.layout
            self._kin = cart_kinematics(self._model, self._flat[lay.q], self._flat[lay.v])
        return self._kin

    @property
    def surf(self) -> Surface:
        if self._surf is None:
            lay = self._model.layout
            self._surf = plate_surface(self._model, self._flat[lay.xi], self._flat[lay.q][6:])
        return self._surf


def mass_and_forces(model: Model, kin: CartKinematics, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mass matrix M (n, n) and generalised forces Q (n,) of Eq. 14 (G moved to Q).

    Cart: ``M = m Jc^T Jc + Jw^T I Jw``, ``Q = -m Jc^T b_c - Jw^T (I alpha_b + w x I w)``
    with the spatial inertia ``I = R I_b R^T`` (exact) or ``I_b`` (small-angle,
    where the consistent linearised kinetic energy has no gyroscopic term).
    A flexible cart (:mod:`tricontact.sim.bodies.flexible_cart`): the rigid deck (mass and inertia ``I0``
    about its centre, point 4) plus every lumped leg mass k,
    ``M = sum_k m_k J_k^T J_k + Jw^T I0 Jw``, ``Q = -sum_k m_k J_k^T b_k - Jw^T (...)``:
    the complete kinetic energy of the lumped model, cart modes included.
    Plate: unit modal mass, modal stiffness ``Omega^2``; the cart's modal stiffness
    ``Omega_c^2`` likewise (its modal mass comes from the point sums).
    """
    if model.cart is None:
        m, J, b, inertia = model.mass, kin.J[3], kin.bias[3], model.inertia
    else:
        m, J, b, inertia = model.point_masses[4:], kin.J[4:], kin.bias[4:], model.cart.deck_inertia
    if model.small_angle:
        I_s = inertia
        gyro = np.zeros(3)
    else:
        I_s = kin.R @ inertia @ kin.R.T
        gyro = cross(kin.omega, I_s @ kin.omega)
    if model.cart is None:
        M = m * (J.T @ J)
        Q = -m * (J.T @ b)
    else:
        mJ = m[:, None, None] * J
        M = np.einsum("kin,kim->nm", mJ, J)
        Q = -np.einsum("kin,ki->n", mJ, b)
    M += kin.Jw.T @ I_s @ kin.Jw
    Q -= kin.Jw.T @ (I_s @ kin.alpha_bias + gyro)
    idx = np.arange(6, 6 + model.n_plate_modes)
    M[idx, idx] += 1.0
    Q[6:] -= model.omega2 * eta
    return M, Q


def solve_saddle(M: np.ndarray, Q: np.ndarray, J: np.ndarray, c: np.ndarray, t: float = np.nan):
    """Solve ``M a = Q + J^T lam``, ``J a = c`` by the null-space method.

    Parameters
    ----------
    M : (n, n) symmetric, positive definite on the null space of J
    Q : (n,)
    J : (m, n) constraint Jacobian, full row rank
    c : (m,)
    t : float
        Simulated time, only for the error message.

    Returns ``a`` (n,) and ``lam`` (m,).
    """
    m = J.shape[0]
    w = 1.0 / np.linalg.norm(J, axis=1)
    Qfull, R = np.linalg.qr((J * w[:, None]).T, mode="complete")
    diag = np.abs(np.diag(R))
    if not diag.min() > RANK_TOL:
        raise SingularConstraints(t, f"constraint Jacobian is singular (|R_ii| min {diag.min():.3g} "
                                     f"< {RANK_TOL:g} after row scaling)")
    Y, Z, Rm = Qfull[:, :m], Qfull[:, m:], R[:m]
    a = Y @ np.linalg.solve(Rm.T, w * c)
    if Z.shape[1]:
        rhs = Z.T @ (Q - M @ a)
        a = a + Z @ np.linalg.solve(Z.T @ M @ Z, rhs)
    lam = w * np.linalg.solve(Rm, Y.T @ (M @ a - Q))
    return a, lam


def evaluate(model: Model, flat: np.ndarray, t: float = np.nan,
             baumgarte: tuple[float, float] | None = None) -> Evaluation:
    """The right-hand side of approach 1 with all its intermediate results.

    ``baumgarte = (alpha, beta)`` (1/s) adds Baumgarte's stabilisation (J. Baumgarte,
    *Comput. Methods Appl. Mech. Eng.* 1, 1972): the kept constraints obey
    ``d2/dt2 (L Phi) + 2 alpha d/dt (L Phi) + beta^2 L Phi = 0`` and the contact
    coordinates ``d/dt (S Phi) + beta S Phi = 0`` instead of the undamped forms.

    For the analytic transverse-mode plate this is the O(NM) fast path
    (:func:`tricontact.sim.dynamics.fused.evaluate_fused`, structured saddle-point solve); otherwise, and
    in :func:`evaluate_staged`, the stage functions with the dense solve.
    """
    if model.fused_path:
        derivative, a, xi_dot, forces = evaluate_fused(model, flat, t, baumgarte)
        return Evaluation(derivative, a, xi_dot, forces, model=model, flat=flat)
    return evaluate_staged(model, flat, t, baumgarte)


def evaluate_staged(model: Model, flat: np.ndarray, t: float = np.nan,
                    baumgarte: tuple[float, float] | None = None, hold: bool = False) -> Evaluation:
    """:func:`evaluate` by the paper's stages, with the dense null-space solve (the reference).

    Each stage is its own function (kinematics, contact surface, Jacobians,
    elimination, gamma, mass matrix, applied loads, :func:`solve_saddle`): O(NM^3) in the solve.
    A prescribed drive (:class:`~tricontact.sim.bodies.drive.PrescribedDrive`) adds its row
    :func:`~tricontact.sim.bodies.drive.prescribed_row` to the five kept constraints; its multiplier
    gives ``loads.force`` and ``loads.drive_power``, and ``forces`` stays the contacts' own
    (frictionless) force: the drive's ``F t_hat`` at A is reported in ``loads``, not in ``forces``,
    as for the controlled drive.  ``hold = True`` holds A1 at its station instead
    (``xi1_ddot = 0``, the same row with a zero reference): the static start's equilibrium
    (:func:`tricontact.sim.dynamics.assembly.settle_static`).
    """
    lay = model.layout
    q, v, xi = flat[lay.q], flat[lay.v], flat[lay.xi]
    eta, eta_dot = q[MODAL], v[MODAL]
    kin = cart_kinematics(model, q, v)
    surf = plate_surface(model, xi, eta)
    Phi_q, Phi_xi = jacobians(model, kin, surf)
    elim = eliminate(Phi_q, Phi_xi)
    xi_dot = elim.xi_of_v @ v
    g = gamma(kin, surf, xi_dot, eta, eta_dot)
    c = -elim.L @ g
    if baumgarte is not None:
        alpha, beta = baumgarte
        Phi = residual(kin.points, surf)
        xi_dot = xi_dot - beta * (elim.S_inv @ Phi[elim.rows])
        c = c - 2.0 * alpha * (elim.J5 @ v) - beta**2 * (elim.L @ Phi)
    M, Q = mass_and_forces(model, kin, eta)
    loads = None
    s_dot = float(elim.xi_of_v[0] @ v)
    if (model.controller is not None or model.load is not None
            or (model.damping is not None and model.damping.any())):   # tricontact.sim.bodies.drive, .load
        loads = applied_loads(model, t, Phi_q, surf.tx[0], xi[0], s_dot, eta_dot, kin=kin, v=v)
        Q = Q + loads.Q
    if model.base is not None:         # the moving base frame's inertial terms (tricontact.sim.bodies.base_motion)
        Q = Q + base_forces(model, kin, q, v, t)
    J, k = elim.J5, elim.J5.shape[0]
    drive = PrescribedDrive(ConstantSpeed(float(xi[0]), 0.0)) if hold else prescribed_drive(model)
    if drive is not None:              # the rheonomic row xi1 = s_ref(t) (tricontact.sim.bodies.drive)
        row, rhs = prescribed_row(drive, t, elim, g, v, baumgarte, float(xi[0]))
        J, c = np.vstack([J, row]), np.append(c, rhs)
    if model.scene.plate.frozen:       # eta_ddot = 0: solve for the cart coordinates only
        a = np.zeros(model.n_coords)
        a[RIGID], lam = solve_saddle(M[:6, :6], Q[:6], J[:, :6], c, t)
    else:
        a, lam = solve_saddle(M, Q, J, c, t)
    forces = elim.L.T @ lam[:k]
    if drive is not None:              # the drive's multiplier: its force along the rail at A
        f9, force = prescribed_force(elim, surf.tx[0], float(lam[k]))
        forces = forces + f9
        forces[0:3] -= force * surf.tx[0] / np.linalg.norm(surf.tx[0])
        if loads is not None:
            loads = dataclasses.replace(loads, force=force, drive_power=float(lam[k]) * s_dot)
    derivative = np.concatenate([v, a, xi_dot])
    return Evaluation(derivative, a, xi_dot, forces.reshape(3, 3), kin, surf, loads=loads)


def rhs(model: Model, t: float, flat: np.ndarray) -> np.ndarray:
    """Time derivative of the flat state (approach 1, index-1 form)."""
    if model.fused_path:
        return evaluate_fused(model, flat, t)[0]
    return evaluate_staged(model, flat, t).derivative


def energy(model: Model, flat: np.ndarray) -> float:
    """Total energy in J: plate kinetic + strain energy + cart kinetic energy.

    A flexible cart: ``1/2 nu_dot^T M nu_dot`` (:func:`mass_and_forces`, the lumped model's
    whole kinetic energy) plus the strain energy of plate and cart modes.
    """
    lay = model.layout
    q, v = flat[lay.q], flat[lay.v]
    if model.cart is not None:
        M = mass_and_forces(model, cart_kinematics(model, q, v), q[MODAL])[0]
        return float(0.5 * v @ M @ v + 0.5 * (model.omega2 * q[MODAL]) @ q[MODAL])
    vc, omega, R = cart_velocity(model, q, v)
    eta, eta_dot = q[MODAL], v[MODAL]
    if model.small_angle:
        I_s = model.inertia
    else:
        I_s = R @ model.inertia @ R.T
    return float(0.5 * eta_dot @ eta_dot + 0.5 * (model.omega2 * eta) @ eta
                 + 0.5 * model.mass * vc @ vc + 0.5 * omega @ I_s @ omega)


def constraint_residual(model: Model, flat: np.ndarray) -> np.ndarray:
    """The nine position constraints Eq. 15-17 at the state, with the stored xi, (9,) m.

    Always evaluated with the exact kinematics, whatever the model's fidelity.
    """
    lay = model.layout
    q, xi = flat[lay.q], flat[lay.xi]
    if model.fused_path:
        return (cart_points_exact(model, q)[:3] - contact_positions(model, xi, q[MODAL])).reshape(9)
    return residual(cart_points_exact(model, q), plate_surface(model, xi, q[MODAL]))
