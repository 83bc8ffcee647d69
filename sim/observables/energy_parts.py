"""The energy of a state split into its parts: the plate's kinetic and strain energy, the cart's.

The ``energy`` channel (:func:`tricontact.sim.dynamics.eliminated.energy`) is the sum

    E = T_plate + V_plate + T_cart + V_cart                                                  (1)

of the terms below, each formed as that function forms it (J), so that the parts sum to it to
rounding (their sum is regrouped, not recomputed):

* ``T_plate = 1/2 eta_dot^T eta_dot`` -- the plate's modes are mass-normalised (unit modal
  mass, paper Eq. 28), so its modal mass matrix is the identity (the plate's modes only: a
  flexible cart's modes follow them in ``eta``);
* ``V_plate = 1/2 eta^T Omega^2 eta`` -- its modal stiffness ``Omega^2`` (``Model.omega2``);
* ``T_cart = T_translation + T_rotation`` -- the rigid cart: ``1/2 m v_c . v_c`` of its mass
  centre's velocity in b1 and ``1/2 omega . I omega`` of its angular velocity with the spatial
  inertia ``I = R I_b R^T`` (``I_b`` in the small-angle model); a flexible cart
  (:mod:`tricontact.sim.bodies.flexible_cart`): ``1/2 sum_k m_k |J_k nu_dot|^2`` of its lumped
  points (the deck centre and the leg masses; the legs' elastic motion included) and
  ``1/2 omega . I_0 omega`` of its deck; in its mean axes (``cart.frame = "mean"``,
  :func:`tricontact.sim.bodies.flexible_cart.mean_axes`) the rigid cart's two terms with the undeformed inertia,
  the translation's including ``1/2 zeta_dot . zeta_dot`` of its masses' motion relative to the axes (the
  inertial formulation's energy, :func:`tricontact.sim.dynamics.inertial.energy_inertial`);
* ``V_cart = 1/2 zeta^T Omega_c^2 zeta`` -- a flexible cart's leg modes (0 for the rigid cart).

With a moving base (:mod:`tricontact.sim.observables.base_energy`) these are relative to the base
frame b1, as ``energy`` is.  Each plate mode's own energy (:func:`mode_energies`),
``1/2 eta_dot_i^2 + 1/2 Omega_i^2 eta_i^2``, sums to ``T_plate + V_plate``.
"""
from __future__ import annotations

import numpy as np

from ..contact.kinematics import cart_kinematics, cart_velocity
from ..core.state import MODAL
from ..model import Model

#: Keys of :func:`energy_parts`, J: the four terms of Eq. (1) of the module docstring, then the
#: cart's kinetic energy split into translation and rotation (``cart_kinetic`` is their sum).
ENERGY_PARTS = ("plate_kinetic", "plate_strain", "cart_kinetic", "cart_strain", "cart_translational",
                "cart_rotational")


def energy_parts(model: Model, flat: np.ndarray) -> dict[str, float]:
    """The parts of the energy of an approach-1 state, Eq. (1) of the module docstring.

    Parameters
    ----------
    model : Model
    flat : ndarray, (2 n_coords + n_xi,)
        The state in the eliminated formulation's layout (:mod:`tricontact.sim.core.state`); another
        formulation's state converts first with ``formulation.to_eliminated``.

    Returns
    -------
    dict of str to float
        The keys of :data:`ENERGY_PARTS`, J; ``plate_kinetic + plate_strain + cart_kinetic + cart_strain`` is
        :func:`tricontact.sim.dynamics.eliminated.energy` of the state to rounding.
    """
    lay = model.layout
    q, v = flat[lay.q], flat[lay.v]
    n = model.n_plate_modes
    eta, eta_dot = q[MODAL], v[MODAL]
    plate_kinetic = 0.5 * eta_dot[:n] @ eta_dot[:n]
    plate_strain = 0.5 * (model.omega2[:n] * eta[:n]) @ eta[:n]
    cart_strain = 0.5 * (model.omega2[n:] * eta[n:]) @ eta[n:]
    if model.cart is None or model.foot_modes is not None:
        vc, omega, R = cart_velocity(model, q, v)
        inertia = model.inertia
        translational = 0.5 * model.mass * vc @ vc
        if model.foot_modes is not None:     # the mean axes' cart: its masses' motion relative to them
            translational += 0.5 * eta_dot[n:] @ eta_dot[n:]
    else:
        kin = cart_kinematics(model, q, v)
        velocities = np.einsum("kin,n->ki", kin.J[4:], v)       # (K, 3) lumped points' velocities, m/s
        omega, R, inertia = kin.Jw @ v, kin.R, model.cart.deck_inertia
        translational = 0.5 * np.einsum("k,ki,ki->", model.point_masses[4:], velocities, velocities)
    I_s = inertia if model.small_angle else R @ inertia @ R.T
    rotational = 0.5 * omega @ I_s @ omega
    return {"plate_kinetic": float(plate_kinetic), "plate_strain": float(plate_strain),
            "cart_kinetic": float(translational + rotational), "cart_strain": float(cart_strain),
            "cart_translational": float(translational), "cart_rotational": float(rotational)}


def mode_energies(model: Model, flat: np.ndarray) -> np.ndarray:
    """Energy of each plate mode of an approach-1 state: ``1/2 eta_dot_i^2 + 1/2 Omega_i^2 eta_i^2``.

    The modes are mass-normalised (paper Eq. 28); they exchange energy through the cart only, so a light cart
    leaves each one a free oscillator of constant energy.

    Parameters
    ----------
    model : Model
    flat : ndarray, (2 n_coords + n_xi,)
        The state in the eliminated formulation's layout.

    Returns
    -------
    ndarray, (n_plate_modes,)
        J, in the basis' mode order; the sum is ``plate_kinetic + plate_strain`` of :func:`energy_parts`.
    """
    lay = model.layout
    n = model.n_plate_modes
    eta, eta_dot = flat[lay.q][MODAL][:n], flat[lay.v][MODAL][:n]
    return 0.5 * eta_dot * eta_dot + 0.5 * model.omega2[:n] * eta * eta
