"""The planar model (:mod:`tricontact.sim.contact.planar`) with the rails imposed again: a check formulation.

Two extra constraints hold A1 and B1 on their rail's y, so the three-DOF extension must reproduce
the paper's one-DOF model (a test holds it to it), while exercising the planar Jacobians,
elimination and gamma, which the rails model never uses.
"""
from __future__ import annotations

import numpy as np

from ..contact.constraints import eliminate, gamma, jacobians, plate_surface
from ..contact.kinematics import cart_kinematics
from ..contact.planar import RAIL_Y
from ..model import Model
from .eliminated import mass_and_forces, solve_saddle
from ..core.state import MODAL


def rhs_on_rails(model: Model, t: float, flat: np.ndarray) -> np.ndarray:
    """Time derivative of a planar state with A1 and B1 held on their y again, (size,).

    The planar model's three normal constraints plus two more, ``y_A1_ddot = 0`` and
    ``y_B1_ddot = 0``: from ``Phi_q a + Phi_xi xi_ddot + gamma = 0`` on the six
    eliminating rows, ``xi_ddot = xi_of_v a - S^-1 gamma_E``, so the rail rows are
    ``xi_of_v[RAIL_Y] a = S^-1[RAIL_Y] gamma_E``.  Mechanically this is the paper's
    one-DOF model (rail 1 takes the lateral forces at A and B) written in the planar
    coordinates, so it must reproduce the rails model (a test); it exercises the
    planar Jacobians, elimination and gamma, none of which the rails model uses.
    Staged, dense solve (:func:`tricontact.sim.dynamics.eliminated.solve_saddle`); not for the frozen plate.
    """
    lay = model.layout
    q, v, xi = flat[lay.q], flat[lay.v], flat[lay.xi]
    eta, eta_dot = q[MODAL], v[MODAL]
    kin = cart_kinematics(model, q, v)
    surf = plate_surface(model, xi, eta)
    elim = eliminate(*jacobians(model, kin, surf))
    xi_dot = elim.xi_of_v @ v
    g = gamma(kin, surf, xi_dot, eta, eta_dot)
    J = np.vstack([elim.J5, elim.xi_of_v[RAIL_Y]])
    c = np.concatenate([-elim.L @ g, elim.S_inv[RAIL_Y] @ g[elim.rows]])
    M, Q = mass_and_forces(model, kin, eta)
    a, _ = solve_saddle(M, Q, J, c, t)
    return np.concatenate([v, a, xi_dot])
