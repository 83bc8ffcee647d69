"""One step and a batch of steps (paper Eq. 25-28 in the closed-form updates of docs/trig-step.md):
the Newton system in the multipliers (:func:`_jacobian`), the free flow and closed-form end state
(:func:`_free_flow`, :func:`_update`), the step-end residual (:func:`_residual`), one step's Newton iteration
(:func:`_step`), the flat state's unpacking and packing (:func:`_unpack`, :func:`_pack`), a batch
(:func:`_advance`) and the same stages at K given states between step ends (:func:`at_states`).
"""
from __future__ import annotations

import math

import numpy as np

from .common import (_body_to_space, Buffers, _DRIVE_ROW, _ETA, _ETA_DOT, Flow, Forces, _G_POOL, _jit,
                     LEFT_PLATE, _mat3, _mat3_bt, Material, NEWTON, Newton, Node, NON_FINITE, _NR, OK, _OMEGA, _QUAT,
                     _quat_matrix, _rotation, State, _SURFACE, _turn_quat, _V, _vec3, _X, _XI, _XI_DOT)
from .points import _contact_coordinates, _feet, _material, _rows
from .forces import _applied_force, _drive_force, _reference, _substep_work


# ---------------------------------------------------------------------------- the Newton system
@_jit
def _modal_blocks(G0, G1, qa, qb, pa, pb, M):
    """The modal parts of the four Jacobian blocks (:func:`_block`'s last term),
    ``M[b, i, j] = sum_n (G1[2 + i, 6 + n] w_b[n]) Ga[2 + j, 6 + n]`` with ``(w_b, Ga)`` =
    ``(qa, G0), (qb, G1), (pa, G0), (pb, G1)``, over the surface rows (the rails' rows have no
    modal part): per row i one pass over the modes with twelve independent sums."""
    a0, a1, a2 = G0[_SURFACE, 6:], G0[_SURFACE + 1, 6:], G0[_SURFACE + 2, 6:]
    e0, e1, e2 = G1[_SURFACE, 6:], G1[_SURFACE + 1, 6:], G1[_SURFACE + 2, 6:]
    for i in range(3):
        b = G1[_SURFACE + i, 6:]
        q0 = q1 = q2 = Q0 = Q1 = Q2 = p0 = p1 = p2 = P0 = P1 = P2 = 0.0
        for n in range(qa.size):
            bqa, bqb, bpa, bpb = b[n] * qa[n], b[n] * qb[n], b[n] * pa[n], b[n] * pb[n]
            q0 += bqa * a0[n]
            q1 += bqa * a1[n]
            q2 += bqa * a2[n]
            Q0 += bqb * e0[n]
            Q1 += bqb * e1[n]
            Q2 += bqb * e2[n]
            p0 += bpa * a0[n]
            p1 += bpa * a1[n]
            p2 += bpa * a2[n]
            P0 += bpb * e0[n]
            P1 += bpb * e1[n]
            P2 += bpb * e2[n]
        M[0, i, 0], M[0, i, 1], M[0, i, 2] = q0, q1, q2
        M[1, i, 0], M[1, i, 1], M[1, i, 2] = Q0, Q1, Q2
        M[2, i, 0], M[2, i, 1], M[2, i, 2] = p0, p1, p2
        M[3, i, 0], M[3, i, 1], M[3, i, 2] = P0, P1, P2


@_jit
def _modal_blocks_all(G0, G1, qa, qb, pa, pb, M):
    """:func:`_modal_blocks` over all rows (the truss: the rails' and the drive's rows have modal parts too),
    ``M[b, i, j]`` (4, nr, nr), each sum over the modes in index order."""
    for i in range(_NR):
        for j in range(_NR):
            q = Q = p = P = 0.0
            for n in range(qa.size):
                b, a, e = G1[i, 6 + n], G0[j, 6 + n], G1[j, 6 + n]
                q += b * qa[n] * a
                Q += b * qb[n] * e
                p += b * pa[n] * a
                P += b * pb[n] * e
            M[0, i, j], M[1, i, j], M[2, i, j], M[3, i, j] = q, Q, p, P


@_jit
def _block(Ga, Gb, wt, m, Is_inv, modal, J, r0, c0, tmp, m0, m1):
    """A Jacobian block into ``J[r0:r0 + nr, c0:c0 + nr]``: ``Gb diag(wt/m, wt Is^-1, we) Ga^T``,
    d(Gb-rows of the update)/d(lambda on Ga-rows), its modal part on the rows ``m0 .. m1 - 1`` (the surface
    rows :data:`_SURFACE` .. 4, or all on the truss) from :func:`_modal_blocks`; ``tmp`` (nr, 3) scratch."""
    cm = wt / m
    nr = _NR
    for i in range(nr):                         # Gb[:, 3:6] @ (wt Is^-1)
        for j in range(3):
            tmp[i, j] = (Gb[i, 3] * (wt * Is_inv[0, j]) + Gb[i, 4] * (wt * Is_inv[1, j])
                         + Gb[i, 5] * (wt * Is_inv[2, j]))
    for i in range(nr):
        for j in range(nr):
            cart = (cm * Gb[i, 0]) * Ga[j, 0] + (cm * Gb[i, 1]) * Ga[j, 1] + (cm * Gb[i, 2]) * Ga[j, 2]
            rot = tmp[i, 0] * Ga[j, 3] + tmp[i, 1] * Ga[j, 4] + tmp[i, 2] * Ga[j, 5]
            J[r0 + i, c0 + j] = cart + rot
            if m0 <= i < m1 and m0 <= j < m1:
                J[r0 + i, c0 + j] += modal[i - m0, j - m0]


@_jit
def _lu_factor(A, piv):
    """LU factorisation with partial pivoting of A (n, n) in place, row swaps in ``piv`` (n,)
    (LAPACK's dgetrf: the first largest |pivot| of the column; unit lower L below the diagonal)."""
    n = A.shape[0]
    for j in range(n):
        p, big = j, abs(A[j, j])
        for i in range(j + 1, n):
            if abs(A[i, j]) > big:
                p, big = i, abs(A[i, j])
        piv[j] = p
        if p != j:
            for c in range(n):
                A[j, c], A[p, c] = A[p, c], A[j, c]
        d = A[j, j]
        for i in range(j + 1, n):
            A[i, j] = A[i, j] / d
            f = A[i, j]
            for c in range(j + 1, n):
                A[i, c] -= f * A[j, c]


@_jit
def _lu_solve(A, piv, b):
    """Solve ``A x = b`` in place in b (n,) with :func:`_lu_factor`'s A and piv (dgetrs)."""
    n = A.shape[0]
    for j in range(n):
        p = piv[j]
        if p != j:
            b[j], b[p] = b[p], b[j]
    for i in range(n):
        for k in range(i):
            b[i] -= A[i, k] * b[k]
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            b[i] -= A[i, k] * b[k]
        b[i] = b[i] / A[i, i]


@_jit
def _jacobian(h, W, m, Is_inv, G0, G1, nw, m0, m1, planar, prescribed):
    """The Newton matrix ``nw.J`` (2 nr, 2 nr) of the step-end equations in the multipliers, LU-factorised:
    blocks ``G1 W G0^T``, ``G1 W G1^T`` with the weights h^2/3, h^2/6, h/2, h/2 on the cart, ``qa .. pb`` on the
    modes (docs/trig-step.md); identity rows for planar contact's rails and an absent drive row."""
    qa, qb, pa, pb = W[3], W[4], W[5], W[6]
    M, J, tmp = nw.M, nw.J, nw.tmp
    z, nr = np.int64(0), np.int64(_NR)           # typed offsets: one compiled _block
    hh6, h2 = h * h / 6.0, h / 2.0
    if m0 == 0:
        _modal_blocks_all(G0, G1, qa, qb, pa, pb, M)
    else:
        _modal_blocks(G0, G1, qa, qb, pa, pb, M)
    _block(G0, G1, h * h / 3.0, m, Is_inv, M[0], J, z, z, tmp, m0, m1)
    _block(G1, G1, hh6, m, Is_inv, M[1], J, z, nr, tmp, m0, m1)
    _block(G0, G1, h2, m, Is_inv, M[2], J, nr, z, tmp, m0, m1)
    _block(G1, G1, h2, m, Is_inv, M[3], J, nr, nr, tmp, m0, m1)
    if planar:                                  # the rail rows: identity, their multipliers stay 0
        J[0, 0] = J[1, 1] = J[nr, nr] = J[nr + 1, nr + 1] = 1.0
    if not prescribed:                          # no prescribed drive: its row is an identity row too
        J[_DRIVE_ROW, _DRIVE_ROW] = J[nr + _DRIVE_ROW, nr + _DRIVE_ROW] = 1.0
    _lu_factor(J, nw.piv)


# ---------------------------------------------------------------------------- one step
@_jit
def _free_flow(h, W, a, Ib_inv, fl):
    """The step's free flow from the state ``a``: the modes' cos/sin update ``fl.e_free``, ``fl.ed_free``, the
    cart's drift ``fl.x_free``, the space-frame inverse inertia ``fl.Is_inv`` and angular velocity ``fl.wbar``."""
    cos, msin, sin_over, cos_d = W[0], W[1], W[2], W[7]
    for n in range(a.eta.size):
        fl.e_free[n] = cos[n] * a.eta[n] + sin_over[n] * a.eta_dot[n]
        fl.ed_free[n] = msin[n] * a.eta[n] + cos_d[n] * a.eta_dot[n]
    for i in range(3):
        fl.x_free[i] = a.x[i] + h * a.v[i]
    _mat3(a.R, Ib_inv, fl.T)
    _mat3_bt(fl.T, a.R, fl.Is_inv)
    _vec3(fl.Is_inv, a.L, fl.wbar)


@_jit
def _end_forces(lam, G0, G1, fo, rows):
    """The generalised forces at the step's ends (6 + NM,), ``fa = G0^T lam_a``, ``fb = G1^T lam_b`` (the modal
    part from the rows ``m0 .. m1 - 1``, ``rows = (m0, m1, applied)``), plus the applied ``fd_a``, ``fd_b``."""
    m0, m1, applied = rows
    fa, fb, nr = fo.fa, fo.fb, _NR
    for c in range(6):
        a = b = 0.0
        for i in range(nr):
            a += lam[i] * G0[i, c]
            b += lam[nr + i] * G1[i, c]
        fa[c], fb[c] = a, b
    for n in range(fa.size - 6):
        a = b = 0.0
        for i in range(m0, m1):
            a += lam[i] * G0[i, 6 + n]
            b += lam[nr + i] * G1[i, 6 + n]
        fa[6 + n], fb[6 + n] = a, b
    if applied:
        for c in range(fa.size):
            fa[c] = fa[c] + fo.fd_a[c]
            fb[c] = fb[c] + fo.fd_b[c]


@_jit
def _update(h, W, a, b, fo, fl, m, Ib_inv, tol, n_rot):
    """The closed-form end state ``b`` under the linear force ``fa -> fb``: the cart's translation h^2 (f_a/3 +
    f_b/6), h (f_a + f_b)/2 and angular momentum; ``R_1 = exp(h [w_bar]) R`` with ``w_bar`` at the mid rotation
    ``exp(h/2 [w_bar]) R`` (a fixed point, at most ``n_rot`` iterations); the modes exactly
    (docs/trig-step.md).  False when the rotation diverges (a clean failure)."""
    fa, fb, s6, p6, wbar = fo.fa, fo.fb, fl.s6, fl.p6, fl.wbar
    hh6, h2 = h * h / 6.0, h / 2.0
    for i in range(6):
        s6[i] = (2.0 * hh6) * (fa[i] + 0.5 * fb[i])
        p6[i] = h2 * (fa[i] + fb[i])
    for i in range(3):
        b.x[i] = fl.x_free[i] + s6[i] / m
        fl.Lbar[i] = a.L[i] + s6[3 + i] / h
        b.v[i] = a.v[i] + p6[i] / m
        b.L[i] = a.L[i] + p6[3 + i]
    for _r in range(n_rot):
        if not _rotation(h2 * wbar[0], h2 * wbar[1], h2 * wbar[2], tol.max_angle, fl.E):
            return False
        _mat3(fl.E, a.R, fl.Rm)
        _body_to_space(fl.Rm, Ib_inv, fl.Lbar, fl.t23, fl.w_new)
        dw = 0.0
        for i in range(3):
            d = abs(fl.w_new[i] - wbar[i])
            if not math.isnan(dw) and (d > dw or math.isnan(d)):     # numpy's max: nan wins
                dw = d
            wbar[i] = fl.w_new[i]
        if dw <= tol.rotation:
            break
    if not _rotation(h * wbar[0], h * wbar[1], h * wbar[2], tol.max_angle, fl.E):
        return False
    _mat3(fl.E, a.R, b.R)
    qa, qb, pa, pb = W[3], W[4], W[5], W[6]
    for n in range(a.eta.size):
        b.eta[n] = fl.e_free[n] + qa[n] * fa[6 + n] + qb[n] * fb[6 + n]
        b.eta_dot[n] = fl.ed_free[n] + pa[n] * fa[6 + n] + pb[n] * fb[6 + n]
    _body_to_space(b.R, Ib_inv, b.L, fl.t23, b.om)
    return True


@_jit
def _residual(h, W, b, G1, G1n, lam, v_ref, fo, nw, fl, m, rows):
    """The step-end residual ``nw.res`` (2 nr,) = ``[g + G1n W_q dfb + ..., g' + G1n W_p dfb + ...]``: the rows'
    values ``nw.g1`` and rates ``nw.gd1`` at the end state ``b`` (the drive's row's rate less ``v_ref`` m/s),
    corrected to first order for the end force applied along the iterate's rows ``G1`` instead of its new ones
    ``G1n`` and for the applied end force's change (``dfb = lam_b (G1n - G1) + (fd_new - fd_b)``); the cart and
    rotation columns first, then the modes in one pass.  Returns ``(max |g|, |res| m, max |g'|, |res'| m/s, all
    finite)``."""
    m0, m1, applied = rows
    qb, pb, nr = W[4], W[6], _NR
    dfb, gd1, aq, ap, rot, res, g1 = fo.dfb, nw.gd1, nw.aq, nw.ap, fl.rot, nw.res, nw.g1
    fd_new, fd_b, v1, om1, ed1 = fo.fd_new, fo.fd_b, b.v, b.om, b.eta_dot
    hh6, h2 = h * h / 6.0, h / 2.0
    wq0, wp0 = hh6 / m, h2 / m                  # the cart entries of the end-force weights
    for c in range(6):
        a = 0.0
        for i in range(nr):
            a += lam[nr + i] * (G1n[i, c] - G1[i, c])
        if applied:
            a = a + (fd_new[c] - fd_b[c])
        dfb[c] = a
    _vec3(fl.Is_inv, dfb[3:6], rot)
    for i in range(nr):
        gd1[i] = (G1n[i, 0] * v1[0] + G1n[i, 1] * v1[1] + G1n[i, 2] * v1[2]
                  + G1n[i, 3] * om1[0] + G1n[i, 4] * om1[1] + G1n[i, 5] * om1[2])
        aq[i] = G1n[i, 0] * (wq0 * dfb[0]) + G1n[i, 1] * (wq0 * dfb[1]) + G1n[i, 2] * (wq0 * dfb[2])
        ap[i] = G1n[i, 0] * (wp0 * dfb[0]) + G1n[i, 1] * (wp0 * dfb[1]) + G1n[i, 2] * (wp0 * dfb[2])
    for n in range(ed1.size):
        c = 6 + n
        d = 0.0
        for i in range(m0, m1):
            d += lam[nr + i] * (G1n[i, c] - G1[i, c])
        if applied:
            d = d + (fd_new[c] - fd_b[c])
        dq, dp = qb[n] * d, pb[n] * d
        for i in range(m0, m1):
            gn = G1n[i, c]
            gd1[i] += gn * ed1[n]
            aq[i] += gn * dq
            ap[i] += gn * dp
    gd1[_DRIVE_ROW] -= v_ref                    # a prescribed drive's rate on the reference's
    pos = vel = 0.0
    finite = True
    for i in range(nr):
        bq = G1n[i, 3] * (hh6 * rot[0]) + G1n[i, 4] * (hh6 * rot[1]) + G1n[i, 5] * (hh6 * rot[2])
        bp = G1n[i, 3] * (h2 * rot[0]) + G1n[i, 4] * (h2 * rot[1]) + G1n[i, 5] * (h2 * rot[2])
        res[i] = g1[i] + aq[i] + bq
        res[nr + i] = gd1[i] + ap[i] + bp
        pos = max(pos, abs(g1[i]), abs(res[i]))
        vel = max(vel, abs(gd1[i]), abs(res[nr + i]))
        finite = finite and math.isfinite(res[i]) and math.isfinite(res[nr + i])
        finite = finite and math.isfinite(g1[i]) and math.isfinite(gd1[i])
    return pos, vel, finite


@_jit
def _step(sys, h, W, ref, bt, a, b, Gs, slots, lam, ws):
    """One step of length h (s, may be negative) from the state ``a`` into ``b`` on the constraints with rows
    ``Gs[i0]`` (docs/trig-step.md): Newton on the multipliers ``lam`` (2 nr,) N from the end rows
    ``Gs[i1]``, each iterate's end rows into ``Gs[sa]`` or ``Gs[sb]`` (``slots = (i0, i1, sa, sb)``).

    ``W`` (8, NM) the step's weights (:data:`WEIGHT_NAMES`), ``ref`` (2, 3) the drive's reference at the step's
    start and end (a prescribed drive's row holds the end's s and v), ``bt`` (2,) the start and end times (s).
    Returns ``(converged, index in Gs of the end rows, Newton iterations)``; converged, ``lam`` holds the
    multipliers, ``ws.forces.fa``, ``.fb`` the generalised forces at the ends (applied ones included; ``.fp_a``,
    ``.fp_b`` a prescribed drive's part) and ``b`` the end state.
    """
    i0, cur, sa, sb = slots
    body, ctl, tol, lim, m, Ib_inv = sys.body, sys.ctl, sys.tol, sys.lim, sys.m, sys.Ib_inv
    fl, fo, nw, mat, lever = ws.flow, ws.forces, ws.newton, sys.mat, ws.node.lever
    every = body.in_plane or body.n_cart > 0     # every row has a modal part
    m0 = 0 if every else _SURFACE               # the rows with a modal part: m0 .. m1 - 1
    m1 = _NR if every else _DRIVE_ROW
    applied = ctl.drive or sys.base.on or ctl.load
    rows = (m0, m1, applied)
    v_ref = ref[1, 1] if ctl.prescribed else 0.0
    _free_flow(h, W, a, Ib_inv, fl)
    G0 = Gs[i0]
    lu_ok = False
    previous = np.inf
    iterations = 0
    if applied:                                 # the applied forces at the start, and the end's first guess
        _applied_force(sys, ref[0], bt[0], a, fl.wbar, mat, lever, fo.fd_a)
        for c in range(fo.fd_a.size):
            fo.fd_b[c] = fo.fd_a[c]
    for _ in range(lim.newton):
        G1 = Gs[cur]
        _end_forces(lam, G0, G1, fo, rows)
        if not _update(h, W, a, b, fo, fl, m, Ib_inv, tol, lim.rotation):
            return False, cur, iterations
        new = sb if cur == sa else sa
        G1n = Gs[new]
        _rows(b, body, tol, lim, ctl.prescribed, mat, nw.g1, G1n)
        if ctl.prescribed:                      # xi1 on the reference at the step's end
            nw.g1[_DRIVE_ROW] -= ref[1, 0]
        iterations += 1
        settled = True
        if applied:                             # the applied end force at this iterate's end state
            _applied_force(sys, ref[1], bt[1], b, b.om, mat, lever, fo.fd_new)
        pos, vel, finite = _residual(h, W, b, G1, G1n, lam, v_ref, fo, nw, fl, m, rows)
        if not finite:
            return False, new, iterations
        if applied:
            change = 0.0
            for c in range(fo.fd_new.size):
                change = max(change, abs(fo.fd_new[c] - fo.fd_b[c]))
                fo.fd_b[c] = fo.fd_new[c]
            settled = change <= tol.drive
        if pos <= tol.position and vel <= tol.velocity and settled:
            _finish(h, a, b, G0, G1, lam, fo, fl, ctl.prescribed)
            return True, new, iterations
        size = pos + abs(h) * vel               # residual in m (h < 0 in trig4's middle substep)
        if size > tol.slow * previous:          # slow: the Jacobian at the current rows
            lu_ok = False
        previous = size
        if not lu_ok:
            _jacobian(h, W, m, fl.Is_inv, G0, G1n, nw, m0, m1, body.planar, ctl.prescribed)
            lu_ok = True
        _lu_solve(nw.J, nw.piv, nw.res)
        for i in range(2 * _NR):
            lam[i] = lam[i] - nw.res[i]
        cur = new
    return False, cur, iterations


@_jit
def _finish(h, a, b, G0, G1, lam, fo, fl, prescribed):
    """A converged step's quaternion ``b.quat = q(h w_bar) (x) a.quat`` and a prescribed drive's row force at
    its ends ``fo.fp_a``, ``fo.fp_b`` (its work)."""
    rot = fl.rot
    for i in range(3):
        rot[i] = h * fl.wbar[i]
    _turn_quat(rot, a.quat, b.quat)
    if prescribed:
        for c in range(fo.fa.size):
            fo.fp_a[c] = lam[_DRIVE_ROW] * G0[_DRIVE_ROW, c]
            fo.fp_b[c] = lam[_NR + _DRIVE_ROW] * G1[_DRIVE_ROW, c]


# ---------------------------------------------------------------------------- the flat state
@_jit
def _unpack(y, lay, Ib, st):
    """The flat inertial state ``y`` as the step's start ``st`` (quat normalised, ``R = quat_matrix(quat)``,
    ``L = R (I_b omega_b)``); ``lay`` the layout's offsets (:data:`LAYOUT`)."""
    o, q = lay[_OMEGA], lay[_QUAT]
    n = math.sqrt(y[q] * y[q] + y[q + 1] * y[q + 1] + y[q + 2] * y[q + 2] + y[q + 3] * y[q + 3])
    for i in range(4):
        st.quat[i] = y[q + i] / n
    _quat_matrix(st.quat, st.R)
    for i in range(3):
        st.x[i] = y[lay[_X] + i]
        st.v[i] = y[lay[_V] + i]
    Iw0 = Ib[0, 0] * y[o] + Ib[0, 1] * y[o + 1] + Ib[0, 2] * y[o + 2]
    Iw1 = Ib[1, 0] * y[o] + Ib[1, 1] * y[o + 1] + Ib[1, 2] * y[o + 2]
    Iw2 = Ib[2, 0] * y[o] + Ib[2, 1] * y[o + 1] + Ib[2, 2] * y[o + 2]
    for i in range(3):
        st.L[i] = st.R[i, 0] * Iw0 + st.R[i, 1] * Iw1 + st.R[i, 2] * Iw2
    for n in range(st.eta.size):
        st.eta[n] = y[lay[_ETA] + n]
        st.eta_dot[n] = y[lay[_ETA_DOT] + n]


@_jit
def _pack(st, sys, y):
    """The step's end ``st`` into the flat inertial state ``y`` (``omega_b = I_b^-1 R^T L``; xi and xi_dot by
    :func:`_contact_coordinates`, on the truss from the last :func:`_material` solve, the end state's)."""
    lay, body = sys.lay, sys.body
    x, R, v, L, eta_dot = st.x, st.R, st.v, st.L, st.eta_dot
    nm, Ib_inv = st.eta.size, sys.Ib_inv
    for i in range(3):
        y[lay[_X] + i] = x[i]
        y[lay[_V] + i] = v[i]
    for i in range(4):
        y[lay[_QUAT] + i] = st.quat[i]
    RtL0 = R[0, 0] * L[0] + R[1, 0] * L[1] + R[2, 0] * L[2]
    RtL1 = R[0, 1] * L[0] + R[1, 1] * L[1] + R[2, 1] * L[2]
    RtL2 = R[0, 2] * L[0] + R[1, 2] * L[1] + R[2, 2] * L[2]
    for i in range(3):
        y[lay[_OMEGA] + i] = Ib_inv[i, 0] * RtL0 + Ib_inv[i, 1] * RtL1 + Ib_inv[i, 2] * RtL2
    for n in range(nm):
        y[lay[_ETA] + n] = st.eta[n]
        y[lay[_ETA_DOT] + n] = eta_dot[n]
    _contact_coordinates(st, body, sys.mat, lay, y)


@_jit
def _on_plate(y, sys):
    """``tricontact.sim.dynamics.assembly.check_xi_on_plate`` passes: A1 = (xi1, y_r), B1 = (xi2, y_r), C1 = (xi3,
    xi4) inside [0, a] x [0, b] (planar: A1, B1, C1 = the pairs of xi (6,)); False for nan."""
    o, a, b, yr = sys.lay[_XI], sys.length_x, sys.length_y, sys.body.yr
    if sys.lay[_XI_DOT] - o == 6:
        for k in range(3):
            if not (0.0 <= y[o + 2 * k] <= a and 0.0 <= y[o + 2 * k + 1] <= b):
                return False
        return True
    if not 0.0 <= yr <= b:
        return False
    for j in range(3):
        if not 0.0 <= y[o + j] <= a:
            return False
    return 0.0 <= y[o + 3] <= b


# ---------------------------------------------------------------------------- the batch
@_jit
def _spare(a, b, c, d, e):
    """The first index of the G pool (0 .. :data:`_G_POOL` - 1) that is none of a .. e."""
    for i in range(_G_POOL):
        if i != a and i != b and i != c and i != d and i != e:
            return i
    return -1


@_jit(allocates=True)
def _new_state(nm):
    """A :class:`State` of NM modes (unset)."""
    return State(np.empty(3), np.empty(4), np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(3), np.empty(nm),
                 np.empty(nm), np.empty((3, 3)), np.empty((3, 3)))


@_jit(allocates=True)
def _buffers(nm):
    """A batch's :class:`Buffers` for NM modes (zeros)."""
    ncol, nr = 6 + nm, _NR
    flow = Flow(np.zeros(nm), np.zeros(nm), np.zeros(3), np.zeros(6), np.zeros(6), np.zeros((3, 3)), np.zeros((3, 3)),
                np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros((2, 3)))
    forces = Forces(np.zeros(ncol), np.zeros(ncol), np.zeros(ncol), np.zeros(ncol), np.zeros(ncol), np.zeros(ncol),
                    np.zeros(ncol), np.zeros(ncol), np.zeros(ncol))
    newton = Newton(np.zeros((2 * nr, 2 * nr)), np.zeros(2 * nr, dtype=np.int64), np.zeros(2 * nr), np.zeros(nr),
                    np.zeros(nr), np.zeros(nr), np.zeros(nr), np.zeros((4, nr, nr)), np.zeros((nr, 3)))
    node = Node(np.zeros((2, 3, 3)), _new_state(nm), np.zeros(ncol), np.zeros(ncol), np.zeros(3), np.zeros((2, 3)),
                np.zeros(2))
    return Buffers(flow, forces, newton, node)


@_jit
def _predict(ratio, lam, Ga, Gb, Gi):
    """The predictor: the multipliers (end ones onto start ones) and the rows ``Gi = Ga + ratio (Ga - Gb)``
    extrapolated linearly in time over the substep length ratio."""
    nr = _NR
    for i in range(nr):
        la, lb = lam[i], lam[nr + i]
        lam[i], lam[nr + i] = lb, lb + ratio * (lb - la)
    for i in range(nr):
        for c in range(Ga.shape[1]):
            Gi[i, c] = Ga[i, c] + ratio * (Ga[i, c] - Gb[i, c])


@_jit
def _substeps(sys, sch, k, h_prev, a, b, Gs, pool, lam, ws, works):
    """Step k of the batch ``sch`` from ``a`` (its substeps alternate ``a`` and ``b``; the end is ``b`` for an odd
    ``n_sub``) with the committed rows ``pool = (cg, cp)`` in ``Gs``: the predictor, each substep's Newton
    (:func:`_step`) and, with ``sch.work``, its work into ``works`` (4,) J.  Returns ``(converged, end rows' index,
    their predecessor's, last substep length s, Newton iterations)``."""
    cg, cp = pool
    hp, i0, ip = h_prev, cg, cp
    iterations = 0
    t_sub = sch.starts[k]
    piece = sch.pieces[k]
    refs, bt = ws.node.refs, ws.node.bt
    for j in range(sch.n_sub):
        q = sch.step_set[k] * sch.n_sub + j
        hs = sch.hs[q]
        _reference(piece, t_sub, refs[0])
        _reference(piece, t_sub + hs, refs[1])
        bt[0], bt[1] = t_sub, t_sub + hs
        if hp != 0.0:                           # the predictor: the force and the rows extrapolated in time
            ig = _spare(cg, cp, i0, ip, ip)
            _predict(hs / hp, lam, Gs[i0], Gs[ip], Gs[ig])
            sa = ig
        else:
            ig = i0
            sa = _spare(cg, cp, i0, i0, i0)
        ip = i0
        sb = _spare(cg, cp, i0, sa, sa)
        ok, i_end, it = _step(sys, hs, sch.W[q], refs, bt, a, b, Gs, (i0, ig, sa, sb), lam, ws)
        iterations += it
        if not ok:
            return False, i0, ip, hp, iterations
        if j == 0:
            for c in range(ws.forces.fa.size):  # the step's start force (the dense output's)
                ws.forces.fa_first[c] = ws.forces.fa[c]
        if sch.work:
            _substep_work(hs, t_sub, piece, sys, sch.tq[q], sch.wq[q], sch.Wq[q], a, ws, works)
            if sys.ctl.load:                    # the load's work: its force on the substep's displacement
                for i in range(3):
                    works[3] += sys.load[i] * (b.x[i] - a.x[i])
                for n in range(a.eta.size):
                    works[3] += sys.load[6 + n] * (b.eta[n] - a.eta[n])
        t_sub += hs
        hp, i0 = hs, i_end
        a, b = b, a
    return True, i0, ip, hp, iterations


@_jit(allocates=True, entry=True)
def _advance(sys, sch, carry, h_prev, rec):
    """``sch.n_steps`` successive steps of ``ConstrainedTrig`` from ``carry`` (:class:`Carry`, ``h_prev`` the last
    substep length s, 0: no history) under the constants ``sys`` (:class:`System`) and the batch ``sch``
    (:class:`Schedule`).

    A step is committed (``carry`` overwritten) only when its Newton iterations converge, its end state is finite
    and its contact points are on the plate (with ``sch.check``); else the batch stops before it.  Every
    ``record_every``-th committed state goes to the next row of ``rec.out`` (:class:`Records`).  Returns ``(steps
    done, rows written, reason code, Newton iterations of the steps done, h_prev)``.
    """
    y, lam = carry.y, carry.lam
    nr_in, ncol = rec.G.shape                   # the solver's rows: 5, or 6 with a prescribed drive
    nr, nm = _NR, ncol - 6
    # G buffers: the committed end rows at cg, their predecessor at cp; a step's trial substeps use the others,
    # so a failed step leaves the committed ones untouched.  The kernel's _NR rows: the solver's, then (without
    # a prescribed drive) the drive's identity row, zero.
    Gs = np.zeros((_G_POOL, nr, ncol))
    s0, s1, ws = _new_state(nm), _new_state(nm), _buffers(nm)
    if carry.G.shape[0] == 0:                   # no rows carried in: those of y
        _unpack(y, sys.lay, sys.Ib, s0)
        _rows(s0, sys.body, sys.tol, sys.lim, sys.ctl.prescribed, sys.mat, np.empty(nr), Gs[0])
    else:
        Gs[0, :nr_in] = carry.G
    Gs[1, :nr_in] = carry.Gp
    lam_c, lam_w = np.zeros(2 * nr), np.empty(2 * nr)      # the committed multipliers in the kernel's rows
    for i in range(nr_in):
        lam_c[i], lam_c[nr + i] = lam[i], lam[nr_in + i]
    cg, cp = np.int64(0), np.int64(1)          # typed, not literal: one compiled _substeps and _step
    y_new, trial, fa_first = np.empty_like(y), np.empty(carry.works.size), ws.forces.fa_first
    end = s1 if sch.n_sub % 2 == 1 else s0
    done, rows, iterations = np.int64(0), np.int64(0), np.int64(0)
    code = OK
    for k in range(sch.n_steps):
        _unpack(y, sys.lay, sys.Ib, s0)
        lam_w[:] = lam_c
        trial[:] = carry.works
        ok, i0, ip, hp, it = _substeps(sys, sch, k, h_prev, s0, s1, Gs, (cg, cp), lam_w, ws, trial)
        if not ok:
            code = NEWTON
            break
        _pack(end, sys, y_new)
        code = _check(y_new, sys, sch.check)
        if code != OK:
            break
        rec.y_old[:] = y                        # commit the step
        y[:] = y_new
        lam_c[:] = lam_w
        h_prev, cg, cp = hp, i0, ip
        iterations += it
        rec.fab[0] = fa_first
        rec.fab[1] = ws.forces.fb
        carry.works_old[:] = carry.works
        carry.works[:] = trial
        done += 1
        if done % sch.record_every == 0:
            _record(rows, y, carry.works, fa_first, ws.forces.fb, rec)
            rows += 1
    rec.G[:] = Gs[cg, :nr_in]
    rec.Gp[:] = Gs[cp, :nr_in]
    for i in range(nr_in):
        lam[i], lam[nr_in + i] = lam_c[i], lam_c[nr + i]
    return done, rows, code, iterations, h_prev


@_jit
def _check(y, sys, check):
    """Why the end state ``y`` is refused (:data:`NON_FINITE`, :data:`LEFT_PLATE`), or :data:`OK` (also without
    ``check``: a single step, whose caller checks it)."""
    if not check:
        return OK
    for i in range(y.size):
        if not math.isfinite(y[i]):
            return NON_FINITE
    return OK if _on_plate(y, sys) else LEFT_PLATE


@_jit
def _record(row, y, works, fa, fb, rec):
    """A recorded step into row ``row`` of ``rec``: its state, works and (where ``rec.forces`` has the row) its
    generalised forces at its start and end."""
    for i in range(y.size):
        rec.out[row, i] = y[i]
    for i in range(works.size):
        rec.works[row, i] = works[i]
    if row < rec.forces.shape[0]:
        for c in range(fa.size):
            rec.forces[row, 0, c] = fa[c]
            rec.forces[row, 1, c] = fb[c]


# ---------------------------------------------------------------------------- K given states
@_jit(allocates=True, entry=True)
def new_material(nm):
    """A :class:`Material` solve of NM modes (none yet: ``has`` 0): the solver's (``System.mat``, ``mat_w``, built
    from Python by :func:`tricontact.sim.integrators.trig_core._kernel_constants`) and :func:`at_states`' own."""
    return Material(np.zeros((3, 2)), np.zeros((3, 3)), np.zeros(nm), np.zeros(1, dtype=np.int64),
                    np.zeros((3, 2, 2)), np.zeros((3, 3, nm)), np.zeros((3, 3, nm)), np.zeros((3, 3, nm)),
                    np.zeros(nm), np.zeros((3, 2)))


@_jit
def _given_state(y, sys, st, mat):
    """The flat state ``y`` as ``st`` (:func:`_unpack`) with its space-frame angular velocity ``om = R omega_b``
    and its feet (:func:`_feet`); ``mat`` emptied, so that a material solve starts from the feet (each state's
    own, whatever came before it)."""
    _unpack(y, sys.lay, sys.Ib, st)
    o = sys.lay[_OMEGA]
    for i in range(3):
        st.om[i] = st.R[i, 0] * y[o] + st.R[i, 1] * y[o + 1] + st.R[i, 2] * y[o + 2]
    _feet(sys.body, st.x, st.R, st.eta, st.r, st.F)
    mat.has[0] = 0


@_jit(allocates=True, entry=True)
def at_states(sys, Y, refs, power):
    """The step's stages at K given flat states ``Y`` (K, n) (the samples between step ends, the work's nodes): their
    ``xi``, ``xi_dot`` set in place as the steps' ends have them (:func:`_contact_coordinates`; on a body whose
    modes move the face in its plane each state's material points, :func:`_material`), and, with references
    ``refs`` (K, 3) (s m, v m/s, a m/s^2; (0, 3): none), the MT drive's power ``power`` (K,) W: its generalised
    force (:func:`_drive_force`) on the velocities ``[v, omega, eta_dot]``.  One compiled entry for both."""
    nm = sys.body.amp.size
    st, mat, lever, fd = _new_state(nm), new_material(nm), np.zeros((2, 3, 3)), np.zeros(6 + nm)
    for k in range(Y.shape[0]):
        _given_state(Y[k], sys, st, mat)
        if sys.body.in_plane:
            _material(st.F, st.eta, sys.body, sys.tol, sys.lim, mat)
        _contact_coordinates(st, sys.body, mat, sys.lay, Y[k])
        if refs.shape[0] == 0:
            continue
        _drive_force(sys, refs[k], st, st.om, mat, lever, fd)      # (on the truss: the material points above)
        p = 0.0
        for i in range(3):
            p += fd[i] * st.v[i] + fd[3 + i] * st.om[i]
        for n in range(nm):
            p += fd[6 + n] * st.eta_dot[n]
        power[k] = p
