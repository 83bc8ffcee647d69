"""The applied forces and the work along a step: the MT drive's (:func:`_drive_force`), the moving base's
fictitious forces (:func:`_base_force`) and reactions' power (:func:`_base_power`), their sum with the ``[load]``
(:func:`_applied_force`) and the works of a converged step by quadrature along its own motion
(:func:`_substep_work`).
"""
from __future__ import annotations

import math

import numpy as np

from .common import (_body_to_space, _BS_A0, _BS_AL, _BS_OM, _BS_TMP, _BS_V0, _jit, _mat3, _mat3_bt,
                     _rotation)
from .points import _feet, _foot_rates, _material, _shapes_at


# ---------------------------------------------------------------------------- the applied forces
@_jit
def _drive_force(sys, ref, st, om, mat, lever, out):
    """The MT drive's generalised force ``out`` (6 + NM,) ``Phi_A^T (F t_hat)`` at the state ``st`` (``om`` its
    space-frame angular velocity): the controller's force (saturated) of ``s = xi1`` and its rate against the
    reference ``ref`` (3,) (s m, v m/s, a m/s^2) along the deformed rail's unit tangent at A1, on the cart at
    foot A and, reacting, on the body.  A1 is foot A's material point on the truss (:func:`_material` into
    ``mat``), else ``(F_A.x, y_r)``; ``lever`` (2, 3, 3) scratch: this state's levers and feet."""
    body, ctl = sys.body, sys.ctl
    amp, x, R = body.amp, st.x, st.R
    r, F = lever[0], lever[1]
    _feet(body, x, R, st.eta, r, F)             # (no flexible cart: a drive with one is refused)
    P, A, U, UX, ae = mat.P, mat.A, mat.U, mat.UX, mat.ae
    if body.in_plane:
        _material(F, st.eta, body, sys.tol, sys.lim, mat)
    else:                                       # u_xy = 0: A1 = (F_A.x, y_r), A = I
        P[0, 0], P[0, 1] = F[0, 0], body.yr
        _shapes_at(body.surface, P, np.int64(1), U, UX, mat.UY, None)
        A[0, 0, 0], A[0, 0, 1], A[0, 1, 0], A[0, 1, 1] = 1.0, 0.0, 0.0, 1.0
        for n in range(st.eta.size):
            ae[n] = amp[n] * st.eta[n]
    rate = _foot_rates(st.v, om, r, st.eta_dot, amp, mat, np.int64(0))[0]
    force = ctl.feedforward_mass * ref[2] + ctl.kp * (ref[0] - P[0, 0]) + ctl.kd * (ref[1] - rate)
    force = min(max(force, -ctl.max_force), ctl.max_force)
    t0, t1, t2 = 1.0, 0.0, 0.0
    for n in range(st.eta.size):
        t0 += UX[0, 0, n] * ae[n]
        t1 += UX[0, 1, n] * ae[n]
        t2 += UX[0, 2, n] * ae[n]
    scale = force / math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    f0, f1, f2 = t0 * scale, t1 * scale, t2 * scale
    out[0], out[1], out[2] = f0, f1, f2
    out[3] = r[0, 1] * f2 - r[0, 2] * f1
    out[4] = r[0, 2] * f0 - r[0, 0] * f2
    out[5] = r[0, 0] * f1 - r[0, 1] * f0
    for n in range(st.eta.size):
        out[6 + n] = -(amp[n] * U[0, 0, n] * f0 + amp[n] * U[0, 1, n] * f1 + amp[n] * U[0, 2, n] * f2)


@_jit
def _cross_add(a, b, scale, out):
    """``out += scale (a x b)`` (3,)."""
    out[0] += scale * (a[1] * b[2] - a[2] * b[1])
    out[1] += scale * (a[2] * b[0] - a[0] * b[2])
    out[2] += scale * (a[0] * b[1] - a[1] * b[0])


@_jit
def _base_state(law, t, bs):
    """``BaseMotion.at``: the base's ``a0``, ``omega``, ``alpha`` and ``v0`` (b1) at time t (s) into the rows of
    ``bs`` (5, 3) (:data:`_BS_A0` ...) from its :class:`BaseLaw`."""
    th = rate = acc = 0.0
    if law.rotates:
        acc = law.angular_acceleration
        th, rate = law.rate * t + 0.5 * acc * t * t, law.rate + acc * t
    sd = sdd = 0.0
    if law.translates:
        if law.sinusoid:
            w = 2.0 * np.pi * law.frequency
            sn, cs = math.sin(w * t), math.cos(w * t)
            sd, sdd = law.amplitude * w * cs, -law.amplitude * w * w * sn
        else:
            sd, sdd = law.velocity + law.acceleration * t, law.acceleration
    n, c = law.axis, law.centre
    n0, n1, n2 = n[0], n[1], n[2]
    st, ct = math.sin(th), 1.0 - math.cos(th)
    # C0 = I + sin(th) K + (1 - cos th) K K, K = skew(n); d in b1 = C0^T d
    K = ((0.0, -n2, n1), (n2, 0.0, -n0), (-n1, n0, 0.0))
    a0, om, al, v0, tmp = bs[_BS_A0], bs[_BS_OM], bs[_BS_AL], bs[_BS_V0], bs[_BS_TMP]
    for j in range(3):
        dj = 0.0
        for i in range(3):
            kk = K[i][0] * K[0][j] + K[i][1] * K[1][j] + K[i][2] * K[2][j]
            c0 = (1.0 if i == j else 0.0) + st * K[i][j] + ct * kk
            dj += c0 * law.direction[i]
        tmp[j] = dj
    for i in range(3):
        om[i] = rate * n[i]
        al[i] = acc * n[i]
        v0[i] = sd * tmp[i]
        a0[i] = sdd * tmp[i]
    _cross_add(om, c, -1.0, v0)
    _cross_add(al, c, -1.0, a0)
    w0 = om[1] * c[2] - om[2] * c[1]
    w1 = om[2] * c[0] - om[0] * c[2]
    w2 = om[0] * c[1] - om[1] * c[0]
    a0[0] -= om[1] * w2 - om[2] * w1
    a0[1] -= om[2] * w0 - om[0] * w2
    a0[2] -= om[0] * w1 - om[1] * w0


@_jit
def _applied_force(sys, ref, t, st, om, mat, lever, out):
    """``out`` (6 + NM,): the applied generalised forces of the state ``st`` at time t (s), ``om`` its space-frame
    (relative) angular velocity: the drive's (:func:`_drive_force`; ``mat`` its material solve, ``lever`` its
    scratch), the moving base's (:func:`_base_force`) and the constant ``[load]``."""
    if sys.ctl.drive:
        _drive_force(sys, ref, st, om, mat, lever, out)
    else:
        out[:] = 0.0
    if sys.base.on:
        _base_force(sys.base, t, st, om, sys.m, out)
    if sys.ctl.load:
        for c in range(out.size):
            out[c] += sys.load[c]


@_jit
def _base_force(base, t, st, om_rel, m, out):
    """``out`` (6 + NM,) += the moving base's fictitious generalised force at the state ``st`` at time t (s)
    (``om_rel`` the space-frame relative angular velocity): the cart's ``-m (a0 + alpha x x + omega x (omega x x)
    + 2 omega x v)``, the torque ``-(I (alpha + omega x w) + W x I W - w x I w)``, the modes' ``-f`` of
    ``PlateInertia.modal_inertial_force``; leaves the base's frame in ``base.frame`` and B, omega~ in
    ``base.mats[2]``, ``base.mats[3]``."""
    x, R, v, eta, eta_dot = st.x, st.R, st.v, st.eta, st.eta_dot
    A, Ebl, Kbl, kmask, bs = base.A, base.E, base.K, base.kmask, base.frame
    _base_state(base.law, t, bs)
    a0, om, al, tmp = bs[_BS_A0], bs[_BS_OM], bs[_BS_AL], bs[_BS_TMP]
    # the cart's translation
    for i in range(3):
        tmp[i] = a0[i]
    _cross_add(al, x, 1.0, tmp)
    w0 = om[1] * x[2] - om[2] * x[1]
    w1 = om[2] * x[0] - om[0] * x[2]
    w2 = om[0] * x[1] - om[1] * x[0]
    tmp[0] += om[1] * w2 - om[2] * w1
    tmp[1] += om[2] * w0 - om[0] * w2
    tmp[2] += om[0] * w1 - om[1] * w0
    _cross_add(om, v, 2.0, tmp)
    for i in range(3):
        out[i] += -m * tmp[i]
    # its rotation: I_s = R Ib R^T, W = omega + w
    Is, T, B, Wx = base.mats[0], base.mats[1], base.mats[2], base.mats[3]
    _mat3(R, base.Ib, T)
    _mat3_bt(T, R, Is)
    W0, W1, W2 = om[0] + om_rel[0], om[1] + om_rel[1], om[2] + om_rel[2]
    u0 = al[0] + (om[1] * om_rel[2] - om[2] * om_rel[1])
    u1 = al[1] + (om[2] * om_rel[0] - om[0] * om_rel[2])
    u2 = al[2] + (om[0] * om_rel[1] - om[1] * om_rel[0])
    IW0 = Is[0, 0] * W0 + Is[0, 1] * W1 + Is[0, 2] * W2
    IW1 = Is[1, 0] * W0 + Is[1, 1] * W1 + Is[1, 2] * W2
    IW2 = Is[2, 0] * W0 + Is[2, 1] * W1 + Is[2, 2] * W2
    Iw0 = Is[0, 0] * om_rel[0] + Is[0, 1] * om_rel[1] + Is[0, 2] * om_rel[2]
    Iw1 = Is[1, 0] * om_rel[0] + Is[1, 1] * om_rel[1] + Is[1, 2] * om_rel[2]
    Iw2 = Is[2, 0] * om_rel[0] + Is[2, 1] * om_rel[1] + Is[2, 2] * om_rel[2]
    for i in range(3):
        ang = Is[i, 0] * u0 + Is[i, 1] * u1 + Is[i, 2] * u2
        if i == 0:
            ang += (W1 * IW2 - W2 * IW1) - (om_rel[1] * Iw2 - om_rel[2] * Iw1)
        elif i == 1:
            ang += (W2 * IW0 - W0 * IW2) - (om_rel[2] * Iw0 - om_rel[0] * Iw2)
        else:
            ang += (W0 * IW1 - W1 * IW0) - (om_rel[0] * Iw1 - om_rel[1] * Iw0)
        out[3 + i] += -ang
    # the modes: B = skew(alpha) + skew(omega)^2, f = A^T a0 + B : E + (B : K) eta + 2 (W : K) eta_dot
    Wx[0, 0], Wx[0, 1], Wx[0, 2] = 0.0, -om[2], om[1]
    Wx[1, 0], Wx[1, 1], Wx[1, 2] = om[2], 0.0, -om[0]
    Wx[2, 0], Wx[2, 1], Wx[2, 2] = -om[1], om[0], 0.0
    _mat3(Wx, Wx, B)
    B[0, 1] -= al[2]
    B[0, 2] += al[1]
    B[1, 0] += al[2]
    B[1, 2] -= al[0]
    B[2, 0] -= al[1]
    B[2, 1] += al[0]
    nm = eta.size
    for n in range(nm):
        f = a0[0] * A[0, n] + a0[1] * A[1, n] + a0[2] * A[2, n]
        for i in range(3):
            for j in range(3):
                f += B[i, j] * Ebl[i, j, n]
        for i in range(3):
            for j in range(3):
                if kmask[i, j]:
                    b, w = B[i, j], 2.0 * Wx[i, j]
                    Kn = Kbl[i, j, n]
                    for k in range(nm):
                        f += b * (Kn[k] * eta[k]) + w * (Kn[k] * eta_dot[k])
        out[6 + n] += -f


@_jit
def _reference(piece, t, ref):
    """``tricontact.sim.bodies.drive.reference_on_piece``: the reference ``ref`` (3,) (s m, v m/s, a m/s^2) at
    time t (s) of the profile's piece ``piece`` (4,) = (t_piece s, and its s, v, a there)."""
    d = t - piece[0]
    ref[0] = piece[1] + piece[2] * d + 0.5 * piece[3] * d * d
    ref[1] = piece[2] + piece[3] * d
    ref[2] = piece[3]


@_jit
def _plate_moment(Ebl, Kbl, kmask, eta, xv, transpose_E, out):
    """``out`` (3, 3) = ``E x`` (or its transpose) + ``sum_kl K[:, :, k, l] eta_k x_l`` of the plate's invariants
    (``PlateInertia.moment_of``: transposed; ``second_moment``'s terms: both)."""
    nm = eta.size
    for i in range(3):
        for j in range(3):
            a = 0.0
            for n in range(nm):
                a += (Ebl[j, i, n] if transpose_E else Ebl[i, j, n]) * xv[n]
            if kmask[i, j]:
                Kij = Kbl[i, j]
                for k in range(nm):
                    b = 0.0
                    for l in range(nm):
                        b += Kij[k, l] * xv[l]
                    a += eta[k] * b
            out[i, j] = a


@_jit
def _axial_abt(M, B, scale, out):
    """``out += scale axial(M B^T)`` (3,): ``axial(Y) = (Y_12 - Y_21, Y_20 - Y_02, Y_01 - Y_10)``."""
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        yjk = M[j, 0] * B[k, 0] + M[j, 1] * B[k, 1] + M[j, 2] * B[k, 2]
        ykj = M[k, 0] * B[j, 0] + M[k, 1] * B[j, 1] + M[k, 2] * B[j, 2]
        out[i] += scale * (yjk - ykj)


@_jit
def _base_power(base, t, st, om_rel, f, damping, m):
    """The power (W) of the base's reactions ``v0 . F + omega . G`` (docs/trig-step.md) at the state
    ``st`` at time t (s) moved by the generalised force ``f`` (6 + NM,)."""
    x, eta, eta_dot = st.x, st.eta, st.eta_dot
    fbase, edd, M3, V4 = base.force, base.eta_ddot, base.m3, base.v4
    fbase[:] = 0.0
    _base_force(base, t, st, om_rel, m, fbase)  # also leaves the base's frame, B and omega~ in base
    A, Ebl, Kbl, kmask, bs, pv = base.A, base.E, base.K, base.kmask, base.frame, base.moments
    a0, om, v0 = bs[_BS_A0], bs[_BS_OM], bs[_BS_V0]
    B, Wx = base.mats[2], base.mats[3]
    nm = eta.size
    for n in range(nm):
        edd[n] = -base.omega2[n] * eta[n] + f[6 + n]
        edd[n] = edd[n] - damping[n] * eta_dot[n]
    centre, Aed, F, G = V4[0], V4[1], V4[2], V4[3]
    for i in range(3):
        c = pv[1, i]
        ad = add = 0.0
        for n in range(nm):
            c += A[i, n] * eta[n]
            ad += A[i, n] * eta_dot[n]
            add += A[i, n] * edd[n]
        centre[i], Aed[i] = c, ad
        F[i] = pv[0, 0] * a0[i] + add + (f[i] - fbase[i])
    for i in range(3):
        F[i] += B[i, 0] * centre[0] + B[i, 1] * centre[1] + B[i, 2] * centre[2]
        G[i] = f[3 + i] - fbase[3 + i]
    _cross_add(om, Aed, 2.0, F)
    _cross_add(centre, a0, 1.0, G)
    M2, N = M3[0], M3[1]
    _plate_moment(Ebl, Kbl, kmask, eta, eta, True, M2)          # second moment: second + E eta + (E eta)^T + K eta eta
    for i in range(3):
        for j in range(3):
            e = 0.0
            for n in range(nm):
                e += Ebl[i, j, n] * eta[n]
            M2[i, j] += pv[2 + i, j] + e
    _axial_abt(M2, B, 1.0, G)
    _plate_moment(Ebl, Kbl, kmask, eta, eta_dot, True, N)
    _axial_abt(N, Wx, 2.0, G)
    _plate_moment(Ebl, Kbl, kmask, eta, edd, True, N)
    for i in range(3):
        G[i] += N[(i + 1) % 3, (i + 2) % 3] - N[(i + 2) % 3, (i + 1) % 3]
    fc = M3[2, 0]
    for i in range(3):
        fc[i] = f[i] - fbase[i]
    _cross_add(x, fc, 1.0, G)
    return (v0[0] * F[0] + v0[1] * F[1] + v0[2] * F[2]) + (om[0] * G[0] + om[1] * G[1] + om[2] * G[2])


# ---------------------------------------------------------------------------- the work along a step
@_jit
def _node_motion(h, tau, W, a, ws, sys):
    """The step's own motion at tau s into it, into ``ws.node.q``: the modes by the weights ``W`` (8, NM) of length
    tau under the linear force ``fa -> fb`` (``ws.node.f`` its value at tau), the cart's translation and angular
    momentum under it, its rotation ``exp(tau [w_bar]) R`` and angular velocity."""
    fa, fb, f, q, m = ws.forces.fa, ws.forces.fb, ws.node.f, ws.node.q, sys.m
    for n in range(a.eta.size):
        q.eta[n] = W[0, n] * a.eta[n] + W[2, n] * a.eta_dot[n] + W[3, n] * fa[6 + n] + W[4, n] * f[6 + n]
    for k in range(3):
        dfk = (fb[k] - fa[k]) / h
        q.x[k] = a.x[k] + tau * a.v[k] + (0.5 * tau * tau) * fa[k] / m + (tau * tau * tau / 6.0) * dfk / m
        q.v[k] = a.v[k] + tau * fa[k] / m + (0.5 * tau * tau) * dfk / m
        q.L[k] = a.L[k] + tau * fa[3 + k] + (0.5 * tau * tau) * ((fb[3 + k] - fa[3 + k]) / h)
    wbar, E = ws.flow.wbar, ws.flow.E
    _rotation(tau * wbar[0], tau * wbar[1], tau * wbar[2], math.inf, E)       # (the step's turn: no guard)
    _mat3(E, a.R, q.R)
    _body_to_space(q.R, sys.Ib_inv, q.L, ws.flow.t23, q.om)


@_jit
def _node_drive_power(h, tau, t, piece, sys, ws):
    """The drive's power (W) at tau s into the step (time t s) along its motion ``ws.node.q``: the PD drive's force
    (:func:`_drive_force`, the work's own material solve) or a prescribed drive's row force ``fp_a -> fp_b``
    linear in the step, on the velocities."""
    q, fd, p = ws.node.q, ws.node.fd, 0.0
    nm = q.eta.size
    if sys.ctl.drive:
        _reference(piece, t, ws.node.ref)
        _drive_force(sys, ws.node.ref, q, q.om, sys.mat_w, ws.node.lever, fd)
        p = fd[0] * q.v[0] + fd[1] * q.v[1] + fd[2] * q.v[2] + fd[3] * q.om[0] + fd[4] * q.om[1] + fd[5] * q.om[2]
        for n in range(nm):
            p += fd[6 + n] * q.eta_dot[n]
    if sys.ctl.prescribed:                      # the row's force at tau on the velocities
        fpa, fpb, frac = ws.forces.fp_a, ws.forces.fp_b, tau / h
        for c in range(3):
            p += ((fpa[c] + (fpb[c] - fpa[c]) * frac) * q.v[c]
                  + (fpa[3 + c] + (fpb[3 + c] - fpa[3 + c]) * frac) * q.om[c])
        for n in range(nm):
            p += (fpa[6 + n] + (fpb[6 + n] - fpa[6 + n]) * frac) * q.eta_dot[n]
    return p


@_jit
def _substep_work(h, t0, piece, sys, tq, wq, Wq, a, ws, out):
    """``out`` (4,) += the drive's work, the damping's dissipation and the base's work (J; the load's, ``out[3]``,
    is :func:`_advance`'s) over the converged step of length h from the state ``a`` at time ``t0`` (s): the powers
    at the nodes ``tq`` (Q,) s of the rule ``wq`` (Q,) s (zero weights pad it) along the step's own motion
    (:func:`_node_motion`, the modes' weights ``Wq`` (Q, 8, NM)), the same motion run backward from the end."""
    fa, fb, f, q, damping = ws.forces.fa, ws.forces.fb, ws.node.f, ws.node.q, sys.damping
    nm, ncol = a.eta.size, fa.size
    moved = sys.ctl.drive or sys.base.on or sys.ctl.prescribed
    for i in range(tq.size):
        w = wq[i]
        if w == 0.0:
            continue
        tau, W = tq[i], Wq[i]
        for c in range(ncol):
            f[c] = fa[c] + (fb[c] - fa[c]) / h * tau
        for n in range(nm):
            q.eta_dot[n] = W[1, n] * a.eta[n] + W[7, n] * a.eta_dot[n] + W[5, n] * fa[6 + n] + W[6, n] * f[6 + n]
        for n in range(nm):
            out[1] += w * (damping[n] * (q.eta_dot[n] * q.eta_dot[n]))
        if not moved:
            continue
        _node_motion(h, tau, W, a, ws, sys)
        if sys.ctl.drive or sys.ctl.prescribed:
            out[0] += w * _node_drive_power(h, tau, t0 + tau, piece, sys, ws)
        if sys.base.on:
            out[2] += w * _base_power(sys.base, t0 + tau, q, q.om, f, damping, sys.m)
