"""Energy of a run on a moving base: the inertial energy and the work the base supplies.

With a prescribed base motion (:mod:`tricontact.sim.bodies.base_motion`) the energy is not conserved: the
base's reactions on the plate do work.  The balance is

    E(t) - E(0) = W_base(t),   W_base = int_0^t P dt,   P = v0 . F + omega . G        (1)

* ``E`` -- the energy in the inertial frame N: the plate's kinetic energy with its rigid
  transport (``1/2 int |v0 + omega x r + Phi eta_dot|^2 dm``), its strain energy, and the
  cart's kinetic energy with its absolute velocity and angular velocity ``omega + w_rel``;
* ``P`` -- the power of the base's reactions, from Kane's equations with the base's six
  velocities ``(v0, omega)`` (b1 components) as prescribed speeds: their partial
  velocities are ``e_i`` and ``e_i x r``, so the reactions' generalised forces are the
  rates of the total momentum ``F = int a dm`` and of its moment about b1's origin
  ``G = int r x a dm`` (plate and cart, ``a`` the inertial acceleration).  The contact
  forces are frictionless and act between coincident points: they do no work in N
  either, so (1) holds exactly for the true motion; an error in the equations of motion
  (a missing Coriolis term, a wrong Euler equation) breaks it.

``W_base`` has no closed form for the general law; :class:`tricontact.sim.observables.energy_balance.WorkSampler` integrates
``P`` by Gauss-Legendre quadrature (:data:`tricontact.sim.observables.energy_balance.WORK_NODES` nodes per output interval, cut
finer only where the modes turn by more than :data:`tricontact.sim.observables.energy_balance.PIECE_PHASE` within one) over the
steps' dense output, with the other sources' work (:func:`tricontact.sim.observables.energy_balance.external_power`).
``P`` is smooth on the scale of an output interval (the plate's periods are seconds, dt_out a
tenth of one), so the rule's error ``~ h^(2n+1) P^(2n)`` is far below the integrator's; a
test doubles the nodes and sees no change beyond the integration tolerance.

The output channels stay in b1 (the base frame): ``energy`` there is the energy
relative to b1 (kinetic energy of the relative motion plus strain energy).
"""
from __future__ import annotations

import numpy as np

from ..bodies.base_motion import axial
from ..dynamics.eliminated import evaluate_staged
from ..contact.kinematics import cart_kinematics, cart_points_exact, cart_velocity
from ..core.rotations import cross, skew

#: Output channels of a scene with a moving base: inertial energy (J), base power (W), base work (J).
BASE_COLUMNS = ("energy_inertial", "base_power", "base_work")


def inertial_energy(model, flat: np.ndarray, t: float) -> float:
    """Total energy in the inertial frame N at time t (s), J (see the module docstring)."""
    lay = model.layout
    q, v = flat[lay.q], flat[lay.v]
    plate = slice(6, 6 + model.n_modes)
    eta, eta_dot = q[plate], v[plate]
    bs = model.base.motion.at(t)
    pl = model.base.plate
    w, v0 = bs.omega, bs.v0
    # plate: rigid transport, its cross terms with the elastic rates, the elastic kinetic and strain energy
    M2 = pl.second_moment(eta)
    J = np.trace(M2) * np.eye(3) - M2
    t_plate = (0.5 * pl.mass * v0 @ v0 + v0 @ cross(w, pl.first + pl.A @ eta) + v0 @ (pl.A @ eta_dot)
               + 0.5 * w @ J @ w + w @ axial(pl.moment_of(eta, eta_dot)) + 0.5 * eta_dot @ eta_dot)
    strain = 0.5 * (model.omega2 * eta) @ eta
    # cart: absolute mass-centre velocity and angular velocity
    vc, w_rel, R = cart_velocity(model, q, v)
    r_cm = cart_points_exact(model, q)[3]
    V = bs.velocity_of(r_cm) + vc
    W = w + w_rel
    t_cart = 0.5 * model.mass * V @ V + 0.5 * W @ (R @ model.inertia @ R.T) @ W
    return float(t_plate + strain + t_cart)


def base_power(model, flat: np.ndarray, t: float, nu_ddot: np.ndarray | None = None, kin=None) -> float:
    """Power P (W) of the base's reactions at time t (s), Eq. (1) of the module docstring.

    ``nu_ddot`` (n,) and ``kin`` (the cart kinematics) are those of the state's evaluation;
    computed here when not given.
    """
    lay = model.layout
    q, v = flat[lay.q], flat[lay.v]
    if nu_ddot is None:
        ev = evaluate_staged(model, flat, t)
        nu_ddot, kin = ev.nu_ddot, ev.kin
    if kin is None:
        kin = cart_kinematics(model, q, v)
    plate = slice(6, 6 + model.n_modes)
    eta, eta_dot, eta_ddot = q[plate], v[plate], nu_ddot[plate]
    bs = model.base.motion.at(t)
    pl = model.base.plate
    w = bs.omega
    Wx = skew(w)
    B = skew(bs.alpha) + Wx @ Wx
    # plate: int a dm and int r x a dm with a = a0 + B r + 2 omega x Phi eta_dot + Phi eta_ddot
    centre = pl.first + pl.A @ eta
    F = pl.mass * bs.a0 + B @ centre + 2.0 * cross(w, pl.A @ eta_dot) + pl.A @ eta_ddot
    G = (cross(centre, bs.a0) + axial(pl.second_moment(eta) @ B.T)
         + 2.0 * axial(pl.moment_of(eta, eta_dot) @ Wx.T) + axial(pl.moment_of(eta, eta_ddot)))
    # cart: m a_cm and r_cm x m a_cm + d/dt (I W) (inertial rate)
    Jc, r_cm = kin.J[3], kin.points[3]
    a_cm = bs.acceleration_of(r_cm, Jc @ v, Jc @ nu_ddot + kin.bias[3])
    w_rel = kin.omega
    W = w + w_rel
    W_dot = bs.alpha + kin.Jw @ nu_ddot + kin.alpha_bias + cross(w, w_rel)
    I_s = kin.R @ model.inertia @ kin.R.T
    f_cart = model.mass * a_cm
    F = F + f_cart
    G = G + cross(r_cm, f_cart) + I_s @ W_dot + cross(W, I_s @ W)
    return float(bs.v0 @ F + w @ G)


def base_outputs(model, flat: np.ndarray, t: float, ev) -> tuple[float, float, float]:
    """``(energy_inertial, base_power, nan)``: the :data:`BASE_COLUMNS` one state gives.

    ``ev`` is the state's :class:`~tricontact.sim.dynamics.eliminated.Evaluation`.  The work needs the run's
    history: :class:`tricontact.sim.observables.energy_balance.WorkSampler` fills it in (the runner does).
    """
    return (inertial_energy(model, flat, t), base_power(model, flat, t, ev.nu_ddot, ev.kin), np.nan)


def summary_lines(traj) -> list[str]:
    """The headless summary of a run on a moving base: the balance Eq. (1) and the base's work
    (with a drive or damping too, the balance of all the work, :mod:`tricontact.sim.observables.energy_balance`).

    (The ``energy drift`` line of the summary is that of the ``energy`` column, relative to the
    base frame b1, which the base's motion changes.)
    """
    E, W_base = traj["energy_inertial"], traj["base_work"]
    total = "external_work" in traj.names          # a drive or damping works too (tricontact.sim.observables.energy_balance)
    W, what = (traj["external_work"], "W (base, drive, damping)") if total else (W_base, "W_base")
    gap = float(np.max(np.abs(E - E[0] - W)))
    scale = float(np.max(np.abs(E)))
    return [f"moving base: inertial energy {E[0]:.6g} J -> {E[-1]:.6g} J, base work {W_base[-1]:.6g} J, "
            f"balance |E - E0 - {what}| <= {gap:.2e} J ({gap / scale if scale else float('nan'):.2e} of max |E|)"]
