"""The three-DOF extension (end of the paper's Sec. VI): the cart free in x, y and yaw.

``rails.mode = "planar"`` relaxes the rail: the contact points A1 and B1 get a y
coordinate each, like C1 already has, so six contact coordinates

    xi = [x_A1, y_A1, x_B1, y_B1, x_C1, y_C1]   (m, material coordinates on the plate)

describe the contact (``Layout.n_xi = 6``).  As the paper says, they are not
independent of the hinge coordinates: the six in-plane rows of the nine
constraints Eq. 15-17 eliminate them (:data:`tricontact.sim.contact.constraints.PLANAR_ELIMINATING_ROWS`),
and the three normal rows are kept, so the six hinge DOFs less three constraints
leave x, y and yaw of the cart (plus the plate modes).  The contact forces,
``L^T lambda3``, have no component along either surface tangent at any foot: the
feet slide frictionlessly over the plate in every direction.

Where the code lives: the branches on the number of contact coordinates are in
:mod:`tricontact.sim.contact.constraints` (material points, ``Phi_xi``, elimination, gamma with the
y-rates at A and B), :mod:`tricontact.sim.dynamics.assembly` (initial state: A1 = (a1_x, rail1_y) and
B1's y = rail1_y held; launch velocities from :func:`launch_rows`) and
:mod:`tricontact.sim.observables.channels` (columns xi1..xi6).  Planar mode takes the staged path of
:mod:`tricontact.sim.dynamics.eliminated` (``Model.fused_path`` is False) in the eliminated formulation, or the
inertial formulation (:mod:`tricontact.sim.dynamics.inertial`: six xi, three surface rows) and with it the
trigonometric methods (:mod:`tricontact.sim.integrators.trig_core`); the scene loader refuses the augmented
formulation and the null-space method with it.

This module adds the launch conditions; :func:`tricontact.sim.dynamics.planar_on_rails.rhs_on_rails` is the
planar model with the rails imposed again as two extra constraints (the check that the
extension reduces to the paper's one-DOF model).
"""
from __future__ import annotations

import numpy as np

from .kinematics import CartKinematics
from ..model import Model

#: Indices, within the six planar contact coordinates, of the y of A1 and of B1: the rails hold them.
RAIL_Y = np.array([1, 3])


def launch_rows(model: Model, kin: CartKinematics, initial) -> tuple[np.ndarray, np.ndarray, str]:
    """The launch conditions of planar mode as rows on nu_dot: ``rows @ nu_dot = rates``.

    Rows (3, n): the x and y components in b1 of the mass-centre velocity and the z
    component in b1 of the cart's angular velocity; rates (3,): ``initial.cart_vx``,
    ``cart_vy`` (m/s) and ``yaw_rate`` (rad/s).  With the three kept velocity
    constraints they fix the six hinge rates.  Also returns the key named when the
    system is singular.
    """
    rows = np.vstack([kin.J[3][:2], kin.Jw[2:3]])
    rates = np.array([initial.cart_vx, initial.cart_vy, initial.yaw_rate])
    return rows, rates, "initial.cart_vx"


def planar_state_from_rails(model_rails: Model, model_planar: Model, flat: np.ndarray) -> np.ndarray:
    """The planar state (n_xi = 6) of a rails state (n_xi = 4) of the same plate and cart."""
    xi = flat[model_rails.layout.xi]
    y_r = model_rails.rail1_y
    lay = model_planar.layout
    return lay.pack(flat[model_rails.layout.q], flat[model_rails.layout.v],
                    np.array([xi[0], y_r, xi[1], y_r, xi[2], xi[3]]))


def rails_state_from_planar(model_planar: Model, model_rails: Model, flat: np.ndarray) -> np.ndarray:
    """The rails state (n_xi = 4) of a planar state whose A1 and B1 lie on rail 1."""
    xi = flat[model_planar.layout.xi]
    return model_rails.layout.pack(flat[model_planar.layout.q], flat[model_planar.layout.v],
                                   xi[[0, 2, 4, 5]])
