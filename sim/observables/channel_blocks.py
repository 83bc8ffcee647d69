"""Output channels of K states of the inertial formulation at once: one evaluation for every body, load and base.

:func:`channel_rows` turns K states of the inertial formulation (:mod:`tricontact.sim.dynamics.inertial`: the
trigonometric methods' runs and the general path's on that formulation) into K rows of
:func:`tricontact.sim.observables.channels.channel_names`, each array operation done once for the block;
:func:`channel_outputs` is one state (K = 1) as an ``outputs`` dict.  It is the formulation's own evaluation
(``contact_block``, ``gamma``, ``solve_partitioned``, whose K = 1 is its right-hand side), with every applied load of
the scene in ``Q1`` on ``[x, rotation (b2), eta]``:

* gyroscopic ``-w x I_b w``, modal stiffness ``-Omega^2 eta`` and damping ``-c eta_dot`` (``c = 2 zeta Omega``,
  ``model.damping``);
* the MT's PD drive (:class:`tricontact.sim.bodies.drive.Controller`): its force F of ``s = xi1``, ``s_dot =
  xi1_dot`` along the deformed rail's unit tangent ``t_hat = t_x(A1) / |t_x(A1)|``, on the cart at A2 and, reacting,
  on the body at A1 (``-U(A1)^T F t_hat``): the hinge chain's ``Phi_A^T (F t_hat)``;
* the ``[load]`` (:mod:`tricontact.sim.bodies.load`): the cart's ``F + m g`` at its mass centre, the plate's
  self-weight on the modes;
* a moving base (:mod:`tricontact.sim.bodies.base_motion`): its fictitious forces (:func:`_base_forces`), and the
  channels of :mod:`tricontact.sim.observables.base_energy` in these coordinates (:func:`_base_columns`);
* a prescribed drive (``drive.mode = "prescribed"``): foot A's frictionless equation ``-t_x . f_A = 0`` gives way
  to the rheonomic ``xi1_ddot = a_ref(t)``; its multiplier ``lam = f_A . t_x`` gives ``F = lam / |t_x|``, and
  ``f_A - F t_hat`` is the contact's own force, as the hinge chain reports them
  (:func:`tricontact.sim.bodies.drive.prescribed_force`).

The contact forces are the multipliers of the (9 + n_xi)-square saddle-point system of the inertial formulation
(its module docstring; planar contact: six contact coordinates, every foot's tangents), the constraint forces
alone: a drive's own ``F t_hat`` at A is reported in the drive columns.  The body enters through one point
evaluation per kind (:func:`tricontact.sim.bodies.surface_points.body_points`, or the ``points`` a caller gives:
a trig run's, the compiled step's own, :meth:`tricontact.sim.integrators.trig.TrigInertial.points`).  The drive
columns are :data:`tricontact.sim.observables.channels.DRIVE_COLUMNS`; the works (``base_work``,
``external_work``) are nan (the runner fills them).

All arrays in b1, SI units; a block of K states is ``Y`` (K, 13 + 2 NM + 2 n_xi).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..bodies.base_motion import axial
from ..bodies.drive import has_loads, prescribed_drive
from ..core.rotations import cross, euler123_angles, quat_matrices, skew
from ..dynamics.inertial import contact_block, energy_inertial, gamma, intrinsic_forces, layout_of, solve_partitioned
from .channels import channel_names

#: Elements of the (K, 3, 3, NM) work arrays per block (six of them): blocks are split to stay near 8 MB each.
BLOCK_ELEMENTS = 1 << 20


def channel_rows(model, times: np.ndarray, Y: np.ndarray, points=None) -> np.ndarray:
    """Rows (K, C) of :func:`tricontact.sim.observables.channels.channel_names` for the states ``Y`` (K, n) at
    ``times`` (K,) s (a drive's reference and a base's motion depend on them), of the
    :class:`~tricontact.sim.model.Model` ``model``, the body's modes at the contacts from ``points``
    (:func:`tricontact.sim.dynamics.inertial.contact_block`'s); in blocks of about :data:`BLOCK_ELEMENTS` work
    elements, so 1024-mode runs stay in cache-sized arrays."""
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    times = np.atleast_1d(np.asarray(times, dtype=float))
    if len(Y) == 0:
        return np.empty((0, len(channel_names(model))))
    per = max(1, BLOCK_ELEMENTS // (9 * model.n_modes))
    if len(Y) <= per:
        return _rows(model, times, Y, points)
    return np.concatenate([_rows(model, times[a:a + per], Y[a:a + per], points) for a in range(0, len(Y), per)])


def _rows(model, times: np.ndarray, Y: np.ndarray, points=None) -> np.ndarray:
    """:func:`channel_rows` of one block (module docstring)."""
    st = layout_of(model).unpack(Y)
    x, eta, v, om, eta_d, xi, xi_d = st.x, st.eta, st.v, st.omega, st.eta_dot, st.xi, st.xi_dot
    K, nm = len(Y), model.n_modes
    R = quat_matrices(st.quat)
    c = contact_block(model, x, R, eta, xi, points)
    g = gamma(model, c, om, eta, eta_d, xi_d)
    prescribed = prescribed_drive(model)
    Q1, drive = _applied_forces(model, times, st, c.tx, prescribed is not None)
    if drive is not None:                                       # the PD drive's force at A: G1_A^T (F t_hat)
        Q1[:, 0:3] += drive.at_a
        Q1[:, 3:6] += np.einsum("kri,kr->ki", c.J[:, :3], drive.at_a)
        Q1[:, 6:] += np.einsum("krn,kr->kn", c.Gm[:, :3], drive.at_a)
    moving = model.base is not None
    if moving:                                                  # the base's fictitious forces join the applied ones
        bstate = [model.base.motion.at(0.0 if np.isnan(t) else float(t)) for t in times]
        w_s = np.einsum("kij,kj->ki", R, om)                   # the angular velocity in b1
        Qb = _base_forces(model, bstate, x, R, v, w_s, eta, eta_d)
        Q1[:, 0:3] += Qb[:, :3]
        Q1[:, 3:6] += np.einsum("kji,kj->ki", R, Qb[:, 3:6])
        Q1[:, 6:] += Qb[:, 6:]
    ref = None if prescribed is None else np.array([prescribed.profile.at(float(t)) for t in times]).reshape(K, 3)
    z1, _, multipliers = solve_partitioned(model, c, g, Q1, float(times[0]), None if ref is None else ref[:, 2])
    forces = multipliers.reshape(K, 3, 3).copy()
    tx = c.tx
    if prescribed is not None:                                 # the drive's part of f_A, along the rail
        norm = np.sqrt((tx[:, 0] * tx[:, 0]).sum(axis=1))
        lam = (forces[:, 0] * tx[:, 0]).sum(axis=1)
        drive = _Drive(None, ref[:, 0], lam / norm, norm)
        forces[:, 0] -= (lam / norm ** 2)[:, None] * tx[:, 0]
    n = cross(tx, c.ty)                                        # unit normals at xi, toward the cart
    n /= np.sqrt((n * n).sum(axis=2))[..., None]
    cols = [times, x, euler123_angles(R), eta @ model.mid_row, xi, eta, energy_inertial(model, Y),
            np.abs(c.residual()).max(axis=1), forces.reshape(K, 9), (forces * n).sum(axis=2)]
    if model.controller is not None:                           # (prescribed: force * norm is its multiplier)
        damping = np.zeros(nm) if model.damping is None else model.damping
        cols += [drive.s_ref, xi[:, 0], xi_d[:, 0], xi[:, 0] - drive.s_ref, drive.force,
                 drive.force * drive.norm * xi_d[:, 0], (eta_d * eta_d) @ damping]
    if moving:                 # energy_inertial, base_power; base_work nan (the runner fills it)
        on_cart = multipliers.reshape(K, 3, 3).copy()          # every force of the body on the cart: the drive's too
        if drive is not None and drive.at_a is not None:
            on_cart[:, 0] += drive.at_a
        r = c.feet - x[:, None, :]
        fc = np.concatenate([on_cart.sum(axis=1), cross(r, on_cart).sum(axis=1)], axis=1)
        cols += list(_base_columns(model, bstate, x, R, v, w_s, eta, eta_d, z1[:, 6:], fc))
        cols.append(np.full(K, np.nan))
    if has_loads(model.scene):
        cols.append(np.full(K, np.nan))
    return np.column_stack(cols)


class _Drive(NamedTuple):
    """The drive of a block's states: its force on the cart at A ``F t_hat`` (K, 3) N (None for a prescribed
    drive, whose force is in the multiplier f_A), reference ``s_ref`` (K,) m, force ``F`` (K,) N along the
    rail's unit tangent and ``|t_x(A1)|`` (K,)."""
    at_a: np.ndarray | None
    s_ref: np.ndarray
    force: np.ndarray
    norm: np.ndarray


def _applied_forces(model, times, st, tx, prescribed: bool):
    """The applied forces ``Q1`` (K, 6 + NM) on ``[x, rotation (b2), eta]`` of a block's states ``st``
    (:class:`tricontact.sim.core.state.InertialState` of K) but the base's and the PD drive's, and the PD drive
    (:class:`_Drive`), or None (none, or a ``prescribed`` one)."""
    Q1 = intrinsic_forces(model, st.omega, st.eta)
    if model.damping is not None:
        Q1[:, 6:] -= model.damping * st.eta_dot
    ld = model.load
    if ld is not None:                                         # the [load]: constant in b1
        Q1[:, 0:3] += ld.force + model.mass * ld.gravity
        Q1[:, 6:] += ld.modal
    ctrl = model.controller
    if ctrl is None or prescribed:
        return Q1, None
    law = np.array([ctrl.force(float(t), float(a), float(b)) for t, a, b in zip(times, st.xi[:, 0], st.xi_dot[:, 0])])
    norm = np.sqrt((tx[:, 0] * tx[:, 0]).sum(axis=1))
    return Q1, _Drive((law[:, 0] / norm)[:, None] * tx[:, 0], law[:, 1], law[:, 0], norm)


def _base_arrays(bstate):
    """a0, v0, omega, alpha (K, 3) each and skew(omega), B = skew(alpha) + skew(omega)^2 (K, 3, 3) of the
    :class:`tricontact.sim.bodies.base_motion.BaseState` s of a block."""
    a0, v0, om, al = (np.array([getattr(b, k) for b in bstate]) for k in ("a0", "v0", "omega", "alpha"))
    Wx, Al = skew(om), skew(al)
    return a0, v0, om, al, Wx, Al + Wx @ Wx


def _base_forces(model, bstate, x, R, v, w_s, eta, eta_d) -> np.ndarray:
    """The moving base's fictitious generalised forces (K, 6 + NM) of a block of states
    (:func:`tricontact.sim.kernel.forces._base_force`, one state at a time there): the cart's
    ``-m (a0 + alpha x x + omega x (omega x x) + 2 omega x v)``, the torque ``-(I (alpha + omega x w) + W x I W
    - w x I w)`` (``w = w_s`` the relative angular velocity, I = R I_b R^T, W = omega + w), the modes' ``-f``
    of :meth:`tricontact.sim.bodies.base_motion.PlateInertia.modal_inertial_force`."""
    a0, _, om, al, Wx, B = _base_arrays(bstate)
    pl = model.base.plate
    Is = R @ model.inertia @ R.transpose(0, 2, 1)
    W = om + w_s
    iw = lambda u: np.einsum("kij,kj->ki", Is, u)        # noqa: E731
    Q = np.empty((len(x), 6 + model.n_modes))
    Q[:, :3] = -model.mass * (a0 + cross(al, x) + cross(om, cross(om, x)) + 2.0 * cross(om, v))
    Q[:, 3:6] = -(iw(al + cross(om, w_s)) + cross(W, iw(W)) - cross(w_s, iw(w_s)))
    Q[:, 6:] = -(a0 @ pl.A + np.einsum("kij,ijn->kn", B, pl.E) + np.einsum("kij,ijnl,kl->kn", B, pl.K, eta)
                 + 2.0 * np.einsum("kij,ijnl,kl->kn", Wx, pl.K, eta_d))
    return Q


def _base_columns(model, bstate, x, R, v, w_s, eta, eta_d, eta_dd, fc):
    """``energy_inertial`` (K,) J and ``base_power`` (K,) W of a block (:mod:`tricontact.sim.observables.base_energy`
    in these coordinates): the plate's kinetic energy with its transport, its strain energy and the cart's with
    its absolute velocity ``v0 + omega x x + v`` and angular velocity ``omega + w``; the power ``v0 . F + omega . G``
    of the base's reactions with the plate's ``int a dm``, ``int r x a dm`` from ``eta_dd`` (K, NM) and the cart's
    from the contact forces on it ``fc`` (K, 6) (force, moment about its mass centre: ``m a`` and ``d/dt_N (I W)``)."""
    a0, v0, om, _, Wx, B = _base_arrays(bstate)
    pl = model.base.plate
    Ee = np.einsum("ijn,kn->kij", pl.E, eta)

    def moment(e):                                      # int r (Phi e)^T dm (K, 3, 3): PlateInertia.moment_of
        return np.einsum("ijn,kn->kji", pl.E, e) + np.einsum("ijnl,kn,kl->kij", pl.K, eta, e)

    M2 = pl.second + Ee + Ee.transpose(0, 2, 1) + np.einsum("ijnl,kn,kl->kij", pl.K, eta, eta)
    Jp = np.trace(M2, axis1=1, axis2=2)[:, None, None] * np.eye(3) - M2
    dot = lambda a, b: (a * b).sum(axis=1)              # noqa: E731
    Ae, Aed, Aedd = eta @ pl.A.T, eta_d @ pl.A.T, eta_dd @ pl.A.T
    N_d = moment(eta_d)
    t_plate = (0.5 * pl.mass * dot(v0, v0) + dot(v0, cross(om, pl.first + Ae)) + dot(v0, Aed)
               + 0.5 * dot(om, np.einsum("kij,kj->ki", Jp, om)) + dot(om, axial(N_d)) + 0.5 * dot(eta_d, eta_d))
    strain = 0.5 * (model.omega2 * eta * eta).sum(axis=1)
    Is = R @ model.inertia @ R.transpose(0, 2, 1)
    V = v0 + cross(om, x) + v
    W = om + w_s
    t_cart = 0.5 * model.mass * dot(V, V) + 0.5 * dot(W, np.einsum("kij,kj->ki", Is, W))
    centre = pl.first + Ae
    F = pl.mass * a0 + np.einsum("kij,kj->ki", B, centre) + 2.0 * cross(om, Aed) + Aedd + fc[:, :3]
    G = (cross(centre, a0) + axial(M2 @ B.transpose(0, 2, 1)) + 2.0 * axial(N_d @ Wx.transpose(0, 2, 1))
         + axial(moment(eta_dd)) + cross(x, fc[:, :3]) + fc[:, 3:6])
    return t_plate + strain + t_cart, dot(v0, F) + dot(om, G)


def channel_outputs(model, y: np.ndarray, t: float = np.nan, points=None) -> dict:
    """:func:`channel_rows` of one state ``y`` at time t (s: a drive's reference, a moving base's law) as an
    ``outputs`` dict (the keys of :func:`tricontact.sim.observables.channels.outputs`)."""
    r = _rows(model, np.array([t], dtype=float), np.asarray(y, dtype=float)[None, :], points)[0]
    nm, o = model.n_modes, 8 + model.layout.n_xi               # o: the first modal column, after xi
    out = dict(X=r[1], Y=r[2], Z=r[3], roll=r[4], pitch=r[5], yaw=r[6], w_mid=r[7], xi=r[8:o],
               eta=r[o:o + nm], energy=r[o + nm], residual=r[o + 1 + nm],
               forces=r[o + 2 + nm:o + 11 + nm].reshape(3, 3))
    i = o + 14 + nm
    if model.controller is not None:
        out["drive"], i = tuple(r[i:i + 7]), i + 7
    if model.base is not None:            # energy_inertial, base_power, base_work (nan)
        out["base"], i = tuple(r[i:i + 3]), i + 3
    if has_loads(model.scene):
        out["work"] = (np.nan,)
    return out
