"""Output channels of many inertial states at once, for the trigonometric methods.

:func:`channel_rows` turns K states of the inertial formulation (:mod:`tricontact.sim.dynamics.inertial`) on the
analytic plate with transverse modes (the scenes :mod:`tricontact.sim.integrators.trig` integrates) into K rows of
:func:`tricontact.sim.observables.channels.channel_names`, each array operation done once for the whole block rather
than once per sample (a sample's channels cost ~0.3 ms one at a time, ~10 us in a block of a
thousand); :func:`outputs_trig` is the same at K = 1, as a dict.  The equations:

* the contact forces from the five constraint rows' acceleration equations
  ``G [a, alpha, eta''] + c = 0`` with Newton, Euler in the space frame and the loaded modes:
  ``(G M^-1 G^T) lambda = -c + G [0, Is^-1 (omega x L), Omega^2 eta]``,
  ``M^-1 = diag(1/m, Is^-1, I)``, where for a surface row ``c = n . (omega x (omega x r))
  - (w_xx Fx'^2 + 2 w_xy Fx' Fy' + w_yy Fy'^2) - 2 (psi_x . eta') Fx' - 2 (psi_y . eta') Fy'``
  (``F'`` the foot's velocity) and for a rail row ``c = e_y . (omega x (omega x r))`` (planar contact:
  the three surface rows only, :mod:`tricontact.sim.contact.planar`);
* the residual: the nine position constraints of paper Eq. 15-17 for the free cart, the feet
  against the plate's points at the stored contact coordinates xi;
* the normal components along the deformed plate's unit normal at xi (toward the cart);
* on a moving base (:mod:`tricontact.sim.bodies.base_motion`), the base's fictitious forces among the applied
  ones of the multipliers' solve (:func:`_base_forces`), and the channels of
  :mod:`tricontact.sim.observables.base_energy` in these coordinates (:func:`_base_columns`): ``energy_inertial``
  and ``base_power`` (the plate's momentum rates from its modal accelerations, the cart's from the contact
  forces on it), ``base_work`` nan (the runner fills it: the steps' own work).

All arrays are in b1, SI units; a block of K states is ``Y`` (K, 2 NM + 24).
"""
from __future__ import annotations

import numpy as np

from ..core.rotations import quat_matrices, cross, euler123_angles

#: Foot (0 = A, 1 = B, 2 = C) of each of the five constraint rows (A.y, B.y, A.z, B.z, C.z) of
#: :mod:`tricontact.sim.integrators.trig_core`: two rail-y rows, then the three rows on the plate's surface.
ROW_FOOT = np.array([0, 1, 0, 1, 2])
#: Elements of the (K, 3, NM) work arrays per block: blocks are split to stay near 16 MB each.
BLOCK_ELEMENTS = 1 << 21


class _SineSurface:
    """The analytic plate at three points per state, ``P`` (K, 3, >= 2) m, from the products of the
    sines and cosines (K, 3, NM) of ``kx x`` and ``ky y`` (:func:`_sine_tables`;
    ``core``: a :class:`tricontact.sim.integrators.trig_core.TrigCore`).  Each method contracts a derivative
    of the mode shapes the contacts see (``core.amp`` times the unit sines) with modal amplitudes ``e`` (K, NM):
    ``value`` w, ``dx``, ``dy`` its slopes, ``dxx``, ``dxy``, ``dyy`` its curvatures, (K, 3) each."""

    def __init__(self, core, P: np.ndarray):
        (sx, cx), (sy, cy) = _sine_tables(core, P)
        self.ss, self.cs, self.sc = sx * sy, cx * sy, sx * cy
        self._cx, self._cy = cx, cy
        self.core = core

    def shapes(self) -> np.ndarray:
        """psi (K, 3, NM) at the points."""
        return self.core.amp * self.ss

    def value(self, e):
        return _dot(self.ss, self.core.amp * e)

    def dx(self, e):
        return _dot(self.cs, self.core.kx * (self.core.amp * e))

    def dy(self, e):
        return _dot(self.sc, self.core.ky * (self.core.amp * e))

    def dxx(self, e):
        return _dot(self.ss, -self.core.kx * self.core.kx * (self.core.amp * e))

    def dyy(self, e):
        return _dot(self.ss, -self.core.ky * self.core.ky * (self.core.amp * e))

    def dxy(self, e):
        return _dot(self._cx * self._cy, self.core.kx * self.core.ky * (self.core.amp * e))


def _sine_tables(core, P: np.ndarray):
    """``sin, cos`` of ``kx x`` and of ``ky y`` per mode at points ``P`` (..., >= 2) m (K states' three points):
    two (2, ..., NM) arrays, from tables of the I + K harmonics (``core.hx``, ``core.hy`` 1/m) gathered per mode
    (``core.ii``, ``core.kk``)."""
    lead = P.shape[:-1]
    tx = np.empty((2, *lead, core.hx.size))
    ax = np.multiply.outer(P[..., 0], core.hx)
    np.sin(ax, out=tx[0])
    np.cos(ax, out=tx[1])
    ty = np.empty((2, *lead, core.hy.size))
    ay = np.multiply.outer(P[..., 1], core.hy)
    np.sin(ay, out=ty[0])
    np.cos(ay, out=ty[1])
    return tx.take(core.ii, axis=-1), ty.take(core.kk, axis=-1)


class _ModalSurface(_SineSurface):
    """Any transverse basis (``u = psi e3``: an FE plate, a mode file) at the points ``P`` (K, 3, >= 2) m,
    through its own point evaluation (``basis.evaluate``): the same methods as :class:`_SineSurface`."""

    def __init__(self, core, P: np.ndarray):
        K = P.shape[0]
        smp = core.basis.evaluate(P[..., 0].ravel(), P[..., 1].ravel())
        self._d = [core.amp * a[:, 2, :].reshape(K, 3, -1)            # psi, _x, _y, _xx, _xy, _yy
                   for a in (smp.u, smp.ux, smp.uy, smp.uxx, smp.uxy, smp.uyy)]

    def shapes(self):
        return self._d[0]

    def value(self, e):
        return _dot(self._d[0], e)

    def dx(self, e):
        return _dot(self._d[1], e)

    def dy(self, e):
        return _dot(self._d[2], e)

    def dxx(self, e):
        return _dot(self._d[3], e)

    def dxy(self, e):
        return _dot(self._d[4], e)

    def dyy(self, e):
        return _dot(self._d[5], e)


def _surface(core, P: np.ndarray):
    """The plate at points ``P`` (K, 3, >= 2) m of a block: from sine tables for the analytic plate."""
    return _SineSurface(core, P) if core.sine_tables else _ModalSurface(core, P)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``sum_m a[k, p, m] b[k, m]``: (K, 3, NM) against (K, NM) -> (K, 3)."""
    return np.einsum("kpm,km->kp", a, b)


def channel_rows(core, times: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Rows (K, C) of :func:`tricontact.sim.observables.channels.channel_names` for the states ``Y`` (K, n) at ``times`` (K,) s.

    ``core`` is the run's :class:`tricontact.sim.integrators.trig_core.TrigCore` (the model's constants).  Split into
    blocks of about :data:`BLOCK_ELEMENTS` work elements so 1024-mode runs stay in cache-sized arrays.
    """
    return in_blocks(lambda tb, Yb: _rows(core, tb, Yb), times, Y, 3 * core.nm)


def in_blocks(rows, times: np.ndarray, Y: np.ndarray, per_state: int, elements: int = BLOCK_ELEMENTS) -> np.ndarray:
    """``rows(times, Y)`` (K, C) for K states ``Y`` (K, n) at ``times`` (K,) s, evaluated in blocks of about
    ``elements`` work elements, ``per_state`` of them a state (the (K, 3, NM) arrays: 3 NM)."""
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    times = np.atleast_1d(np.asarray(times, dtype=float))
    per = max(1, elements // per_state)
    if len(Y) <= per:
        return rows(times, Y)
    return np.concatenate([rows(times[a:a + per], Y[a:a + per]) for a in range(0, len(Y), per)])


def _rows(core, times: np.ndarray, Y: np.ndarray) -> np.ndarray:
    sl = core._slices
    x, eta, v, om_b, eta_d, xi = (Y[:, sl[k]] for k in ("x", "eta", "v", "omega", "eta_dot", "xi"))
    K = len(Y)
    R = quat_matrices(Y[:, sl["quat"]])
    r = np.einsum("kij,fj->kfi", R, core.s)                 # levers of the feet (K, 3, 3)
    F = x[:, None, :] + r                                   # feet
    feet = _surface(core, F)
    wx, wy = feet.dx(eta), feet.dy(eta)
    D = np.zeros((K, 5, 3))                                 # row directions: e_y, e_y, then the normals
    D[:, :2, 1] = 1.0
    kept = slice(2, 5) if core.planar else slice(0, 5)     # planar: no rail rows
    D[:, 2:, 0], D[:, 2:, 1], D[:, 2:, 2] = -wx, -wy, 1.0
    Grot = cross(r[:, ROW_FOOT], D)                        # (K, 5, 3): r_k x d
    Gm = -feet.shapes()                                     # (K, 3, NM): modal part of the surface rows
    w_s = np.einsum("kij,kj->ki", R, om_b)
    L = np.einsum("kij,kj->ki", R, om_b @ core.Ib.T)
    Is_inv = R @ core.Ib_inv @ R.transpose(0, 2, 1)
    wr = cross(w_s[:, None, :], r)
    vf = v[:, None, :] + wr                                 # foot velocities (K, 3, 3)
    cen = cross(w_s[:, None, :], wr)                       # omega x (omega x r)
    wxx, wyy, wxy = feet.dxx(eta), feet.dyy(eta), feet.dxy(eta)
    pxd, pyd = feet.dx(eta_d), feet.dy(eta_d)
    c = (D * cen[:, ROW_FOOT]).sum(axis=2)
    fx, fy = vf[..., 0], vf[..., 1]
    c[:, 2:] -= wxx * fx * fx + 2.0 * wxy * fx * fy + wyy * fy * fy + 2.0 * (pxd * fx + pyd * fy)
    A = D @ D.transpose(0, 2, 1) / core.m + Grot @ Is_inv @ Grot.transpose(0, 2, 1)
    A[:, 2:, 2:] += Gm @ Gm.transpose(0, 2, 1)
    b = -c + np.einsum("kri,ki->kr", Grot, np.einsum("kij,kj->ki", Is_inv, cross(w_s, L)))
    b[:, 2:] += _dot(Gm, core.omega2 * eta)
    moving = getattr(core, "base", None) is not None
    if moving:                                              # the base's fictitious forces join the applied ones
        bstate = [core.base.motion.at(float(t)) for t in times]
        Qb = _base_forces(core, bstate, x, R, v, w_s, eta, eta_d)
        b -= (D @ (Qb[:, :3, None] / core.m))[..., 0] + np.einsum(
            "kri,ki->kr", Grot, np.einsum("kij,kj->ki", Is_inv, Qb[:, 3:6]))
        b[:, 2:] -= _dot(Gm, Qb[:, 6:])
    lam = np.zeros((K, 5))
    lam[:, kept] = np.linalg.solve(A[:, kept, kept], b[:, kept, None])[..., 0]
    rowf = lam[..., None] * D                               # (K, 5, 3) force of each row
    forces = rowf[:, 2:].copy()                             # surface rows of A, B, C ...
    forces[:, :2] += rowf[:, :2]                            # ... plus the rail rows of A, B
    # The nine position constraints at the material points xi (Eq. 15-17 for the free cart).
    if core.planar:
        P = xi.reshape(K, 3, 2)
    else:
        P = np.empty((K, 3, 2))
        P[:, :2, 1] = core.yr
        P[:, :, 0], P[:, 2, 1] = xi[:, :3], xi[:, 3]
    at = _surface(core, P)
    S = np.concatenate([P, at.value(eta)[..., None]], axis=2)
    residual = np.abs(F - S).max(axis=(1, 2))
    n = np.ones((K, 3, 3))                                  # unit normals at xi, toward the cart
    n[..., 0], n[..., 1] = -at.dx(eta), -at.dy(eta)
    n /= np.sqrt((n * n).sum(axis=2))[..., None]
    energy = 0.5 * (core.m * (v * v).sum(1) + ((om_b @ core.Ib) * om_b).sum(1)
                    + (eta_d * eta_d).sum(1) + (core.omega2 * eta * eta).sum(1))
    cols = [times, x, euler123_angles(R), eta @ core.model.mid_row, xi, eta, energy, residual, forces.reshape(K, 9),
            (forces * n).sum(axis=2)]
    if moving:                 # energy_inertial, base_power; base_work nan (the runner fills it)
        fc = np.concatenate([(lam[..., None] * D).sum(axis=1), (lam[..., None] * Grot).sum(axis=1)], axis=1)
        eta_dd = -core.omega2 * eta + np.einsum("kr,krn->kn", lam[:, 2:], Gm) + Qb[:, 6:]
        cols += list(_base_columns(core, bstate, x, R, v, w_s, eta, eta_d, eta_dd, fc)) + [np.full(K, np.nan)]
    return np.column_stack(cols)


def _base_arrays(bstate):
    """a0, v0, omega, alpha (K, 3) each and skew(omega), B = skew(alpha) + skew(omega)^2 (K, 3, 3) of the
    :class:`tricontact.sim.bodies.base_motion.BaseState` s of a block."""
    a0, v0, om, al = (np.array([getattr(b, k) for b in bstate]) for k in ("a0", "v0", "omega", "alpha"))
    Wx, Al = _skew(om), _skew(al)
    return a0, v0, om, al, Wx, Al + Wx @ Wx


def _skew(w: np.ndarray) -> np.ndarray:
    """skew(w) (K, 3, 3) of vectors w (K, 3)."""
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return out


def _base_forces(core, bstate, x, R, v, w_s, eta, eta_d) -> np.ndarray:
    """The moving base's fictitious generalised forces (K, 6 + NM) of a block of states
    (:meth:`tricontact.sim.integrators.trig_core.TrigCore.base_force`, one state at a time there): the cart's
    ``-m (a0 + alpha x x + omega x (omega x x) + 2 omega x v)``, the torque ``-(I (alpha + omega x w) + W x I W
    - w x I w)`` (``w = w_s`` the relative angular velocity, I = R I_b R^T, W = omega + w), the modes' ``-f``
    of :meth:`tricontact.sim.bodies.base_motion.PlateInertia.modal_inertial_force`."""
    a0, _, om, al, Wx, B = _base_arrays(bstate)
    pl = core.base.plate
    Is = R @ core.Ib @ R.transpose(0, 2, 1)
    W = om + w_s
    iw = lambda u: np.einsum("kij,kj->ki", Is, u)        # noqa: E731
    Q = np.empty((len(x), 6 + core.nm))
    Q[:, :3] = -core.m * (a0 + cross(al, x) + cross(om, cross(om, x)) + 2.0 * cross(om, v))
    Q[:, 3:6] = -(iw(al + cross(om, w_s)) + cross(W, iw(W)) - cross(w_s, iw(w_s)))
    Q[:, 6:] = -(a0 @ pl.A + np.einsum("kij,ijn->kn", B, pl.E) + np.einsum("kij,ijnl,kl->kn", B, pl.K, eta)
                 + 2.0 * np.einsum("kij,ijnl,kl->kn", Wx, pl.K, eta_d))
    return Q


def _axial(Y: np.ndarray) -> np.ndarray:
    """``eps_ijk Y_jk`` (K, 3) of (K, 3, 3) matrices (:func:`tricontact.sim.bodies.base_motion.axial`)."""
    return np.stack([Y[:, 1, 2] - Y[:, 2, 1], Y[:, 2, 0] - Y[:, 0, 2], Y[:, 0, 1] - Y[:, 1, 0]], axis=1)


def _base_columns(core, bstate, x, R, v, w_s, eta, eta_d, eta_dd, fc):
    """``energy_inertial`` (K,) J and ``base_power`` (K,) W of a block (:mod:`tricontact.sim.observables.base_energy`
    in these coordinates): the plate's kinetic energy with its transport, its strain energy and the cart's with
    its absolute velocity ``v0 + omega x x + v`` and angular velocity ``omega + w``; the power ``v0 . F + omega . G``
    of the base's reactions with the plate's ``int a dm``, ``int r x a dm`` from ``eta_dd`` (K, NM) and the cart's
    from the contact forces on it ``fc`` (K, 6) (force, moment about its mass centre: ``m a`` and ``d/dt_N (I W)``)."""
    a0, v0, om, _, Wx, B = _base_arrays(bstate)
    pl = core.base.plate
    Ee = np.einsum("ijn,kn->kij", pl.E, eta)

    def moment(e):                                      # int r (Phi e)^T dm (K, 3, 3): PlateInertia.moment_of
        return np.einsum("ijn,kn->kji", pl.E, e) + np.einsum("ijnl,kn,kl->kij", pl.K, eta, e)

    M2 = pl.second + Ee + Ee.transpose(0, 2, 1) + np.einsum("ijnl,kn,kl->kij", pl.K, eta, eta)
    Jp = np.trace(M2, axis1=1, axis2=2)[:, None, None] * np.eye(3) - M2
    dot = lambda a, b: (a * b).sum(axis=1)              # noqa: E731
    Ae, Aed, Aedd = eta @ pl.A.T, eta_d @ pl.A.T, eta_dd @ pl.A.T
    N_d = moment(eta_d)
    t_plate = (0.5 * pl.mass * dot(v0, v0) + dot(v0, cross(om, pl.first + Ae)) + dot(v0, Aed)
               + 0.5 * dot(om, np.einsum("kij,kj->ki", Jp, om)) + dot(om, _axial(N_d)) + 0.5 * dot(eta_d, eta_d))
    strain = 0.5 * (core.omega2 * eta * eta).sum(axis=1)
    Is = R @ core.Ib @ R.transpose(0, 2, 1)
    V = v0 + cross(om, x) + v
    W = om + w_s
    t_cart = 0.5 * core.m * dot(V, V) + 0.5 * dot(W, np.einsum("kij,kj->ki", Is, W))
    centre = pl.first + Ae
    F = pl.mass * a0 + np.einsum("kij,kj->ki", B, centre) + 2.0 * cross(om, Aed) + Aedd + fc[:, :3]
    G = (cross(centre, a0) + _axial(M2 @ B.transpose(0, 2, 1)) + 2.0 * _axial(N_d @ Wx.transpose(0, 2, 1))
         + _axial(moment(eta_dd)) + cross(x, fc[:, :3]) + fc[:, 3:6])
    return t_plate + strain + t_cart, dot(v0, F) + dot(om, G)


def outputs_trig(core, y: np.ndarray, t: float = 0.0) -> dict:
    """The inertial formulation's output channels of one state ``y`` at time t (s: a moving base's law) (the keys
    and values of :func:`tricontact.sim.dynamics.inertial.outputs_inertial`, and a moving base's ``base``), from
    :func:`channel_rows`; a test holds them to it."""
    r = channel_rows(core, np.array([t], dtype=float), y[None, :])[0]
    nm, o = core.nm, 8 + (6 if core.planar else 4)          # o: the first modal column, after xi
    out = dict(X=r[1], Y=r[2], Z=r[3], roll=r[4], pitch=r[5], yaw=r[6], w_mid=r[7], xi=r[8:o],
               eta=r[o:o + nm], energy=r[o + nm], residual=r[o + 1 + nm],
               forces=r[o + 2 + nm:o + 11 + nm].reshape(3, 3))
    if getattr(core, "base", None) is not None:             # energy_inertial, base_power, base_work (nan)
        out["base"] = tuple(r[o + 14 + nm:o + 17 + nm])
    return out
