"""Output channels of many inertial states at once with the MT's drive and the modal damping, on any body.

:func:`driven_rows` turns K states of the inertial formulation (:mod:`tricontact.sim.dynamics.inertial`) into K rows
of :func:`tricontact.sim.observables.channels.channel_names`, each array operation done once for the block: the
channels of a trigonometric run (:mod:`tricontact.sim.integrators.trig`) on a body whose modes move its face in
its plane (the truss), or with the PD drive (:class:`tricontact.sim.bodies.drive.Controller`) and the modal
damping, without the hinge chain.  It is :func:`tricontact.sim.dynamics.inertial.evaluate_inertial` (``contacts``,
``gamma``, ``solve_partitioned``) for a block, with the applied loads of
:func:`tricontact.sim.bodies.drive.applied_loads` in these coordinates added to the applied forces Q1:

* the drive: the controller's force F of ``s = xi1`` and ``s_dot = xi1_dot`` along the deformed rail's unit
  tangent ``t_hat = t_x(A1) / |t_x(A1)|`` at the stored material point A1, on the cart at A2 (force ``F t_hat``,
  body-frame moment ``s_A x R^T F t_hat``) and, reacting, on the body at A1 (``-U(A1)^T F t_hat``): the
  hinge chain's ``Phi_A^T (F t_hat)``;
* the modal damping ``-c eta_dot`` (``c = 2 zeta Omega``, ``model.damping``);
* the ``[load]`` (:mod:`tricontact.sim.bodies.load`): the cart's ``F + m g`` at its mass centre, the plate's
  self-weight on the modes;
* a prescribed drive (``drive.mode = "prescribed"``): the contact coordinate's equation of foot A, ``-t_x . f_A =
  0`` (no tangential force), gives way to the rheonomic ``xi1_ddot = a_ref(t)``, so that ``f_A`` carries the
  drive's tangential force: its multiplier ``lam = f_A . t_x`` (conjugate to s), ``F = lam / |t_x|``, and
  ``f_A - F t_hat`` the contact's own (frictionless) force, as the hinge chain reports them
  (:func:`tricontact.sim.bodies.drive.prescribed_force`); ``P_drive = lam s_dot``.

The contact forces are the multipliers of the 13 x 13 saddle-point system of the inertial formulation (its
module docstring), the constraint forces alone (frictionless: normal to the tangents): the drive's own
``F t_hat`` at A is reported in the drive columns, as the hinge chain reports it.  The drive columns are
:data:`tricontact.sim.observables.channels.DRIVE_COLUMNS`: ``s_ref``, ``s``, ``s_dot``, ``s - s_ref``, ``F``,
``P_drive = F |t_x(A1)| s_dot`` and ``P_damping = sum c eta_dot^2``; the work column is nan (the runner fills it).
The scenes it applies to (:func:`applies`): no moving base, no planar contact.

All arrays in b1, SI units; a block of K states is ``Y`` (K, 2 NM + 24).
"""
from __future__ import annotations

import numpy as np

from ..bodies.drive import has_loads, prescribed_drive
from ..core.errors import SingularConstraints
from ..core.rotations import cross, euler123_angles, quat_matrices
from ..dynamics.inertial import feet_b2, layout_of, m1_solve
from .channel_blocks import in_blocks

#: Points of the (K, 3, 3, NM) modal work arrays per block (six of them, from ``basis.evaluate``): blocks are
#: split to stay near 16 MB each.
BLOCK_ELEMENTS = 1 << 20
#: Constraint components (rows of the nine) whose xi_dot columns are nonzero, per contact coordinate:
#: xi1 on A's three, xi2 on B's, xi3 and xi4 on C's (``G2`` of :func:`tricontact.sim.dynamics.inertial.contacts`).
_XI_FOOT = (0, 1, 2, 2)


def applies(model) -> bool:
    """Whether :func:`driven_rows` gives a model's channels: the inertial formulation on the rails with the PD
    or a prescribed drive, the modal damping and the ``[load]`` (no moving base; no planar contact, whose six
    contact coordinates these rows do not read)."""
    return model.base is None and not model.planar


def driven_rows(model, times: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Rows (K, C) of :func:`tricontact.sim.observables.channels.channel_names` for the inertial states ``Y``
    (K, n) at ``times`` (K,) s (the drive's reference depends on them), in blocks of about
    :data:`BLOCK_ELEMENTS` work elements."""
    return in_blocks(lambda tb, Yb: _rows(model, tb, Yb), times, Y, 9 * model.n_modes, BLOCK_ELEMENTS)


def driven_outputs(model, y: np.ndarray, t: float = np.nan) -> dict:
    """:func:`driven_rows` of one state ``y`` at time t (s) as an ``outputs`` dict (the keys of
    :func:`tricontact.sim.observables.channels.outputs`)."""
    r = _rows(model, np.array([t], dtype=float), np.asarray(y, dtype=float)[None, :])[0]
    nm = model.n_modes
    out = dict(X=r[1], Y=r[2], Z=r[3], roll=r[4], pitch=r[5], yaw=r[6], w_mid=r[7], xi=r[8:12],
               eta=r[12:12 + nm], energy=r[12 + nm], residual=r[13 + nm], forces=r[14 + nm:23 + nm].reshape(3, 3))
    if model.controller is not None:
        out["drive"] = tuple(r[26 + nm:33 + nm])
    if has_loads(model.scene):
        out["work"] = (np.nan,)
    return out


def _rows(model, times: np.ndarray, Y: np.ndarray) -> np.ndarray:
    sl = layout_of(model).slices()
    x, eta, v, om, eta_d, xi, xi_d = (Y[:, sl[k]] for k in ("x", "eta", "v", "omega", "eta_dot", "xi", "xi_dot"))
    K, nm = len(Y), model.n_modes
    m, Ib = model.mass, model.inertia
    Psi = model.foot_modes                                     # a flexible cart in its mean axes, or None
    s = np.broadcast_to(feet_b2(model, eta), (K, 3, 3))        # (K, 3, 3) feet in b2
    R = quat_matrices(Y[:, sl["quat"]])
    # Contacts (inertial.contacts): the body at the stored material points A1, B1, C1.
    P = np.empty((K, 3, 2))
    P[:, :2, 1] = model.rail1_y
    P[:, :, 0], P[:, 2, 1] = xi[:, :3], xi[:, 3]
    smp = model.basis.evaluate(P[..., 0].ravel(), P[..., 1].ravel())
    U, Ux, Uy, Uxx, Uxy, Uyy = (a.reshape(K, 3, 3, nm) for a in (smp.u, smp.ux, smp.uy, smp.uxx, smp.uxy, smp.uyy))

    def at(A, e):                                              # (K, 3, 3, NM) . (K, NM) -> (K, 3, 3)
        return np.einsum("kpcn,kn->kpc", A, e)

    S = at(U, eta)
    S[..., :2] += P
    tx, ty = at(Ux, eta), at(Uy, eta)
    tx[..., 0] += 1.0
    ty[..., 1] += 1.0
    feet = x[:, None, :] + np.einsum("kij,kpj->kpi", R, s)
    # The velocity Jacobian G = [G1 | G2] on [v, omega (b2), eta_dot | xi_dot], (K, 9, 6 + NM) and (K, 9, 4).
    G1 = np.zeros((K, 3, 3, 6 + nm))
    G1[:, :, :, 0:3] = np.eye(3)
    G1[:, :, :, 3:6] = -np.einsum("kij,kpjl->kpil", R, _skews(s))   # -R skew(s_k)
    G1[:, :, :, 6:] = -U
    if Psi is not None:                                        # the cart's modes move the feet by R Psi_k
        G1[:, :, :, 6:] += np.einsum("kij,pjn->kpin", R, Psi)
    G1 = G1.reshape(K, 9, 6 + nm)
    G2 = np.zeros((K, 3, 3, 4))
    for j, foot in enumerate(_XI_FOOT):
        G2[:, foot, :, j] = -(ty[:, 2] if j == 3 else tx[:, foot])
    G2 = G2.reshape(K, 9, 4)
    # gamma (inertial.gamma): the cart's R (w x (w x s_k)) (+ 2 R (w x Psi_k eta_dot)) less the point sliding over
    # the moving body.
    rel = cross(om[:, None, :], s)
    if Psi is not None:
        rel = rel + 2.0 * np.einsum("pcn,kn->kpc", Psi, eta_d)
    cart = np.einsum("kij,kpj->kpi", R, cross(om[:, None, :], rel))
    sx = xi_d[:, :3]
    sy = np.zeros((K, 3))
    sy[:, 2] = xi_d[:, 3]
    ex, ey = sx[..., None], sy[..., None]
    curv = ex * ex * at(Uxx, eta) + 2.0 * ex * ey * at(Uxy, eta) + ey * ey * at(Uyy, eta)
    conv = 2.0 * (ex * at(Ux, eta_d) + ey * at(Uy, eta_d))
    g = (cart - curv - conv).reshape(K, 9)
    # Applied forces Q1 on [x, rotation (b2), eta]: gyroscopic, modal stiffness, damping, the drive.
    c = np.zeros(nm) if model.damping is None else model.damping
    Q1 = np.zeros((K, 6 + nm))
    Q1[:, 3:6] = -cross(om, om @ Ib.T)
    Q1[:, 6:] = -model.omega2 * eta - c * eta_d
    ld = model.load
    if ld is not None:                                         # the [load]: constant in b1
        Q1[:, 0:3] += ld.force + m * ld.gravity
        Q1[:, 6:] += ld.modal
    ctrl = model.controller
    prescribed = prescribed_drive(model)
    if ctrl is not None and prescribed is None:
        law = np.array([ctrl.force(float(t), float(a), float(b)) for t, a, b in zip(times, xi[:, 0], xi_d[:, 0])])
        force, s_ref = law[:, 0], law[:, 1]
        norm = np.sqrt((tx[:, 0] * tx[:, 0]).sum(axis=1))
        f_drive = (force / norm)[:, None] * tx[:, 0]          # F t_hat (K, 3) at A
        Q1[:, 0:3] += f_drive
        Q1[:, 3:6] += cross(s[:, 0], np.einsum("kji,kj->ki", R, f_drive))
        Q1[:, 6:] -= np.einsum("kcn,kc->kn", U[:, 0], f_drive)
    forces, ref = _solve_partitioned(model, times, G1, G2, g, Q1, prescribed)
    if prescribed is not None:                                 # the drive's part of f_A, along the rail
        s_ref = ref[:, 0]
        norm = np.sqrt((tx[:, 0] * tx[:, 0]).sum(axis=1))
        lam = (forces[:, 0] * tx[:, 0]).sum(axis=1)
        force = lam / norm
        forces[:, 0] -= (force / norm)[:, None] * tx[:, 0]
    n = cross(tx, ty)                                          # unit normals at xi, toward the cart
    n /= np.sqrt((n * n).sum(axis=2))[..., None]
    energy = 0.5 * (m * (v * v).sum(1) + ((om @ Ib) * om).sum(1) + (eta_d * eta_d).sum(1)
                    + (model.omega2 * eta * eta).sum(1))
    cols = [times, x, euler123_angles(R), eta @ model.mid_row, xi, eta, energy,
            np.abs(feet - S).max(axis=(1, 2)), forces.reshape(K, 9), (forces * n).sum(axis=2)]
    if ctrl is not None:                                       # (prescribed: force * norm is its multiplier)
        sd = xi_d[:, 0]
        cols += [s_ref, xi[:, 0], sd, xi[:, 0] - s_ref, force, force * norm * sd, (eta_d * eta_d) @ c]
    if has_loads(model.scene):
        cols.append(np.full(K, np.nan))
    return np.column_stack(cols)


def _solve_partitioned(model, times: np.ndarray, G1: np.ndarray, G2: np.ndarray, g: np.ndarray, Q1: np.ndarray,
                       prescribed):
    """The partitioned saddle-point solve (inertial.solve_partitioned) at K states: the contact forces (K, 3, 3) N
    of the rows ``G1`` (K, 9, 6 + NM), ``G2`` (K, 9, 4), their bias ``g`` (K, 9) and the applied forces ``Q1``
    (K, 6 + NM); with a prescribed drive ``xi1_ddot = a_ref(t)`` replaces ``-t_x . f_A = 0`` and its reference
    (K, 3) (s m, v m/s, a m/s^2 at ``times``) is returned too (else None)."""
    K = len(times)
    Minv_G1T = m1_solve(model, G1.transpose(0, 2, 1))
    Minv_Q1 = m1_solve(model, Q1[..., None])[..., 0]
    A = np.zeros((K, 13, 13))
    A[:, :9, :9] = G1 @ Minv_G1T
    A[:, :9, 9:] = G2
    A[:, 9:, :9] = G2.transpose(0, 2, 1)
    b = np.zeros((K, 13))
    b[:, :9] = -g - np.einsum("krn,kn->kr", G1, Minv_Q1)
    ref = None
    if prescribed is not None:                                 # xi1_ddot = a_ref(t) instead of -t_x . f_A = 0
        ref = np.array([prescribed.profile.at(float(t)) for t in times]).reshape(K, 3)
        A[:, 9, :] = 0.0
        A[:, 9, 9] = 1.0
        b[:, 9] = ref[:, 2]
    try:
        f = np.linalg.solve(A, b[..., None])[:, :9, 0]
    except np.linalg.LinAlgError:
        raise SingularConstraints(float(times[0]), "inertial saddle-point matrix is singular") from None
    return f.reshape(K, 3, 3), ref


def _skews(s: np.ndarray) -> np.ndarray:
    """``skew(s_k)`` (..., 3, 3, 3) of the three feet s (..., 3, 3)."""
    out = np.zeros(s.shape + (3,))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -s[..., 2], s[..., 1], -s[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = s[..., 2], -s[..., 1], s[..., 0]
    return out
