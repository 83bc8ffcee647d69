"""Approach 2 of the paper's Sec. IV (Hwang and Haug, paper Ref. 6): xi as extra coordinates.

The hinge coordinates ``nu = [y (3), theta (3), eta (NM)]`` of :mod:`tricontact.sim.core.state` are
augmented by the four contact coordinates ``xi`` (m), which carry no mass, and all
nine constraints of Eq. 15-17 are kept.  Unlike approach 1 (:mod:`tricontact.sim.dynamics.eliminated`),
``xi_dot`` is not eliminated with four constraint rows: it is a state variable,
integrated from ``xi_ddot`` (the paper's "increasing the first-order equations by 8").

Equations (Eq. 25 with the nine-row Jacobian ``[Phi_q, Phi_xi]``; the multipliers
``lambda`` (9,) are the forces of the plate on the cart at A, B, C in b1, N)::

    M(nu) nu_ddot           = Q(nu, nu_dot) + Phi_q^T lambda
    0 * xi_ddot             = Phi_xi^T lambda              (massless xi: frictionless)
    Phi_q nu_ddot + Phi_xi xi_ddot = -gamma                (Eq. 18-24 differentiated)

The augmented mass matrix ``blockdiag(M, 0_4)`` is singular, so it is never inverted
as a whole.  Partitioned solve: ``M`` (n x n, positive definite) is factorised by
Cholesky, ``nu_ddot = M^-1 (Q + Phi_q^T lambda)`` substituted, and the 13 x 13 system

    [[Phi_q M^-1 Phi_q^T, Phi_xi], [Phi_xi^T, 0]] [lambda; xi_ddot] = [-gamma - Phi_q M^-1 Q; 0]

solved for the multipliers and xi_ddot.  Kinematics, surface, Jacobians, gamma and
``M, Q`` are those of :mod:`tricontact.sim.contact.kinematics`, :mod:`tricontact.sim.contact.constraints` and
:func:`tricontact.sim.dynamics.eliminated.mass_and_forces`; only the constraint treatment differs.

Flat state layout (only :class:`AugmentedLayout` knows it)::

    y = [ q = nu (n) | xi (4) | v = nu_dot (n) | xi_dot (4) ],   n = 6 + NM
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from ..contact.constraints import gamma, jacobians, plate_surface, residual
from .eliminated import energy, mass_and_forces
from ..core.errors import SingularConstraints
from ..contact.kinematics import cart_kinematics, cart_points_exact, cart_rotation, mass_centre
from ..model import Model
from ..core.rotations import euler123_angles
from ..core.saddle_point import solve_massless
from ..core.state import AugmentedLayout, MODAL, RIGID
from ..core.tolerances import PROJECTION_MAX_ITER, PROJECTION_TOL, VELOCITY_TOL



def layout_of(model: Model) -> AugmentedLayout:
    return AugmentedLayout(model.n_modes)


@dataclass(frozen=True)
class AugmentedEvaluation:
    """derivative (2n + 8,), nu_ddot (n,), xi_ddot (4,), forces (3, 3) N of the plate on the cart in b1."""

    derivative: np.ndarray
    nu_ddot: np.ndarray
    xi_ddot: np.ndarray
    forces: np.ndarray


def solve_partitioned(M, Q, Phi_q, Phi_xi, g, t: float = np.nan):
    """Solve the singular-mass saddle-point system of the module docstring.

    M (n, n), Q (n,), Phi_q (9, n), Phi_xi (9, 4), g (9,).  Returns nu_ddot (n,),
    xi_ddot (4,), lambda (9,).
    """
    try:
        cf = cho_factor(M)
    except np.linalg.LinAlgError:
        raise SingularConstraints(t, "mass matrix M(nu) is not positive definite") from None
    X = cho_solve(cf, np.column_stack([Q, Phi_q.T]))      # M^-1 [Q, Phi_q^T]
    MiQ, MiJT = X[:, 0], X[:, 1:]
    lam, xi_ddot = solve_massless(Phi_q @ MiJT, Phi_xi, -g - Phi_q @ MiQ, t, "augmented saddle-point")
    return MiQ + MiJT @ lam, xi_ddot, lam


def evaluate_augmented(model: Model, y: np.ndarray, t: float = np.nan) -> AugmentedEvaluation:
    """Kinematics -> surface -> Jacobians, gamma -> M, Q -> partitioned solve."""
    lay = layout_of(model)
    q, xi, v, xi_dot = y[lay.q], y[lay.xi], y[lay.v], y[lay.xi_dot]
    eta, eta_dot = q[MODAL], v[MODAL]
    kin = cart_kinematics(model, q, v)
    surf = plate_surface(model, xi, eta)
    Phi_q, Phi_xi = jacobians(model, kin, surf)
    g = gamma(kin, surf, xi_dot, eta, eta_dot)
    M, Q = mass_and_forces(model, kin, eta)
    a, xi_ddot, lam = solve_partitioned(M, Q, Phi_q, Phi_xi, g, t)
    der = np.concatenate([v, xi_dot, a, xi_ddot])
    return AugmentedEvaluation(der, a, xi_ddot, lam.reshape(3, 3))


def rhs_augmented(model: Model, t: float, y: np.ndarray) -> np.ndarray:
    """Time derivative of the augmented flat state (index-1 form, nine constraints)."""
    return evaluate_augmented(model, y, t).derivative


def from_hinge_state(model: Model, flat: np.ndarray) -> np.ndarray:
    """Augmented state from an approach-1 flat state: same q, v, xi; xi_dot from the nine
    velocity constraints ``Phi_q v + Phi_xi xi_dot = 0`` (least squares, exact on a consistent state)."""
    lay1 = model.layout
    q, v, xi = flat[lay1.q], flat[lay1.v], flat[lay1.xi]
    kin = cart_kinematics(model, q, v)
    Phi_q, Phi_xi = jacobians(model, kin, plate_surface(model, xi, q[MODAL]))
    xi_dot = np.linalg.lstsq(Phi_xi, -Phi_q @ v, rcond=None)[0]
    return layout_of(model).pack(q, xi, v, xi_dot)


def assemble_augmented(model: Model, hinge: np.ndarray | None = None) -> np.ndarray:
    """The scene's initial state (approach 1's assembly, :func:`tricontact.sim.dynamics.assembly.assemble`, or
    ``hinge``, its result) in this layout."""
    from .assembly import assemble

    return from_hinge_state(model, assemble(model)[0] if hinge is None else hinge)


def _constraint_system(model: Model, q, xi):
    kin = cart_kinematics(model, q, np.zeros_like(q))
    surf = plate_surface(model, xi, q[MODAL])
    Phi_q, Phi_xi = jacobians(model, kin, surf)
    return residual(cart_points_exact(model, q), surf), Phi_q, Phi_xi


def project_augmented(model: Model, y: np.ndarray, t: float = np.nan) -> np.ndarray:
    """Geometric constraint control (Yoon et al., paper Ref. 17) on all nine constraints.

    Minimum-norm Gauss-Newton steps in (y, theta, xi) onto Phi = 0, then a minimum-norm
    correction of (y_dot, theta_dot, xi_dot) onto ``Phi_q v + Phi_xi xi_dot = 0``.  eta
    and eta_dot are never changed.  Returns ``y`` itself when nothing needed correcting.
    """
    lay = layout_of(model)
    q, xi, v, xi_dot = (y[s].copy() for s in (lay.q, lay.xi, lay.v, lay.xi_dot))
    changed = False
    for _ in range(PROJECTION_MAX_ITER):
        Phi, Phi_q, Phi_xi = _constraint_system(model, q, xi)
        if np.max(np.abs(Phi)) <= PROJECTION_TOL:
            break
        step = np.linalg.lstsq(np.hstack([Phi_q[:, :6], Phi_xi]), -Phi, rcond=None)[0]
        q[RIGID] += step[:6]
        xi += step[6:]
        changed = True
    else:
        raise SingularConstraints(t, f"augmented position projection did not converge "
                                     f"(residual {np.max(np.abs(Phi)):.3g} m)")
    err = Phi_q @ v + Phi_xi @ xi_dot
    if np.max(np.abs(err)) > VELOCITY_TOL:
        corr = np.linalg.lstsq(np.hstack([Phi_q[:, :6], Phi_xi]), err, rcond=None)[0]
        v[RIGID] -= corr[:6]
        xi_dot -= corr[6:]
        changed = True
    if not changed:
        return y
    return lay.pack(q, xi, v, xi_dot)


def velocity_residual(model: Model, y: np.ndarray) -> np.ndarray:
    """Nine velocity constraints ``Phi_q v + Phi_xi xi_dot`` (9,) m/s."""
    lay = layout_of(model)
    q, xi, v, xi_dot = y[lay.q], y[lay.xi], y[lay.v], y[lay.xi_dot]
    _, Phi_q, Phi_xi = _constraint_system(model, q, xi)
    return Phi_q @ v + Phi_xi @ xi_dot


def outputs_augmented(model: Model, y: np.ndarray) -> dict:
    """Output channels of one state; same keys and units as :func:`tricontact.sim.observables.channels.outputs`."""
    lay = layout_of(model)
    q, xi = y[lay.q], y[lay.xi]
    cm = mass_centre(model, q)
    roll, pitch, yaw = euler123_angles(cart_rotation(model, q))
    res = _constraint_system(model, q, xi)[0]
    return dict(X=cm[0], Y=cm[1], Z=cm[2], roll=roll, pitch=pitch, yaw=yaw,
                w_mid=float(model.mid_row @ q[MODAL]), xi=xi.copy(), eta=q[MODAL].copy(),
                energy=energy(model, lay.to_eliminated(model, y)), residual=float(np.max(np.abs(res))),
                forces=evaluate_augmented(model, y).forces)
