"""The body's point evaluation and the feet-on-surface rows (paper Eq. 11, 15-17): one evaluation per body kind
(:func:`_sines_points` Eq. 27, :func:`_nodal_points` Sec. VI, :func:`_truss_point` Sec. VII) dispatched by
:func:`_shapes_at` (at any points, with the curvatures: :func:`points_at`, the trig runs' output channels), the
feet (:func:`_feet`), a material-point solve (:func:`_material`), the rows (:func:`_rows`), the feet's material
rates (:func:`_foot_rates`) and the contact coordinates of a state (:func:`_contact_coordinates`).
"""
from __future__ import annotations

import math

import numpy as np

from .common import (_DRIVE_ROW, _jit, KIND_NODAL, KIND_SINES, _NR, _row_foot, _SURFACE, _TB_B, _TB_BL,
                     _TB_DEN, _TB_NORM, _TB_NUM, _TB_SIGMA, _XI, _XI_DOT)


# ---------------------------------------------------------------------------- the body's point evaluation
@_jit
def _hermite(s, h, v, d, dd):
    """1-D cubic Hermite functions on [0, h] at local s: values ``v`` (4,), first and second x-derivatives ``d``,
    ``dd`` (4,) (``tricontact.sim.bodies.fe_plate._hermite``: value and slope at node 0, then at node 1)."""
    s2 = s * s
    s3 = s2 * s
    v[0], v[1], v[2], v[3] = 1.0 - 3.0 * s2 + 2.0 * s3, h * (s - 2.0 * s2 + s3), 3.0 * s2 - 2.0 * s3, h * (s3 - s2)
    d[0], d[1] = (6.0 * s2 - 6.0 * s) / h, 1.0 - 4.0 * s + 3.0 * s2
    d[2], d[3] = (6.0 * s - 6.0 * s2) / h, 3.0 * s2 - 2.0 * s
    dd[0], dd[1] = (12.0 * s - 6.0) / (h * h), (6.0 * s - 4.0) / h
    dd[2], dd[3] = (6.0 - 12.0 * s) / (h * h), (6.0 * s - 2.0) / h


@_jit
def _truss_point(truss, x, y, k, U, UX, UY, C):
    """``tricontact.sim.bodies.truss.CantileverTruss.evaluate`` at the rail-face point (x, y) m into point k of
    ``U``, ``UX``, ``UY`` (K, 3, NM), and of ``C`` (K, 3, 3, NM: xx, xy, yy) unless None: the mode
    displacements and their derivatives per unit of ``amp``; ``fam`` 0 bending z, 1 bending y, 2 torsion (the
    module's ``FAMILIES``)."""
    tb, fam = truss.tb, truss.fam
    half, d = truss.geo[0], truss.geo[1]
    Y = y - half
    for n in range(fam.size):
        b, norm = tb[n, _TB_B], tb[n, _TB_NORM]
        z = b * x
        c, sn = math.cos(z), math.sin(z)
        if fam[n] == 2:                     # T_n = sin(k x) (cantilever_shape's torsion rows)
            f, f1, f2, f3 = norm * sn, norm * b * c, -norm * b * b * sn, -norm * b * b * b * c
        else:                               # cantilever_shape, without cancellation
            sigma = tb[n, _TB_SIGMA]
            aez = tb[n, _TB_NUM] * math.exp(z - tb[n, _TB_BL]) / tb[n, _TB_DEN]
            bez = 0.5 * (1.0 + sigma) * math.exp(-z)
            f = norm * (aez + bez - c + sigma * sn)
            f1 = norm * (b * (aez - bez + sn + sigma * c))
            f2 = norm * (b * b * (aez + bez + c - sigma * sn))
            f3 = norm * (b * b * b * (aez - bez - sn - sigma * c))
        for i in range(3):
            U[k, i, n] = 0.0
            UX[k, i, n] = 0.0
            UY[k, i, n] = 0.0
        if C is not None:
            for j in range(3):
                for i in range(3):
                    C[k, j, i, n] = 0.0
        if fam[n] == 0:                     # bending z: u = (-d w', 0, w)
            U[k, 0, n], U[k, 2, n] = -d * f1, f
            UX[k, 0, n], UX[k, 2, n] = -d * f2, f1
            if C is not None:
                C[k, 0, 0, n], C[k, 0, 2, n] = -d * f3, f2
        elif fam[n] == 1:                   # bending y: u = (-Y v', v, 0)
            U[k, 0, n], U[k, 1, n] = -Y * f1, f
            UX[k, 0, n], UX[k, 1, n] = -Y * f2, f1
            UY[k, 0, n] = -f1
            if C is not None:
                C[k, 0, 0, n], C[k, 0, 1, n], C[k, 1, 0, n] = -Y * f3, f2, -f2
        else:                               # torsion: u = (0, -d theta, Y theta)
            U[k, 1, n], U[k, 2, n] = -d * f, Y * f
            UX[k, 1, n], UX[k, 2, n] = -d * f1, Y * f1
            UY[k, 2, n] = f
            if C is not None:
                C[k, 0, 1, n], C[k, 0, 2, n], C[k, 1, 2, n] = -d * f2, Y * f2, f1


@_jit
def _sines_points(sines, P, n_points, U, UX, UY, C):
    """The analytic plate's modes ``sin(kx x) sin(ky y)`` per unit amplitude at the points ``P[:n_points]`` (K, 2)
    m into the z component of ``U``, ``UX``, ``UY`` (K, 3, NM), and of ``C`` (K, 3, 3, NM: xx, xy, yy) unless
    None (the in-plane ones stay zero); the harmonics once per point in ``tab[:, 0]``, gathered per mode by
    ``ii``, ``kk``."""
    hx, hy, ii, kk, kx, ky, tab = sines
    for k in range(n_points):
        for j in range(hx.size):
            tab[0, 0, j], tab[1, 0, j] = math.sin(P[k, 0] * hx[j]), math.cos(P[k, 0] * hx[j])
        for j in range(hy.size):
            tab[2, 0, j], tab[3, 0, j] = math.sin(P[k, 1] * hy[j]), math.cos(P[k, 1] * hy[j])
        for n in range(ii.size):
            i, j = ii[n], kk[n]
            sx, cx, sy, cy = tab[0, 0, i], tab[1, 0, i], tab[2, 0, j], tab[3, 0, j]
            U[k, 2, n], UX[k, 2, n], UY[k, 2, n] = sx * sy, kx[n] * (cx * sy), ky[n] * (sx * cy)
            if C is not None:
                C[k, 0, 2, n], C[k, 1, 2, n] = -(kx[n] * kx[n]) * (sx * sy), (kx[n] * ky[n]) * (cx * cy)
                C[k, 2, 2, n] = -(ky[n] * ky[n]) * (sx * sy)


@_jit
def _nodal_points(nodal, P, n_points, U, UX, UY, C):
    """Nodal BFS modes (``tricontact.sim.bodies.fe_plate.NodalPlateModes.evaluate``) at the points ``P[:n_points]``
    (K, 2) m into ``U``, ``UX``, ``UY`` (K, 3, NM), and ``C`` (K, 3, 3, NM: xx, xy, yy) unless None: the grid
    element holding each point, the Hermite products of its local coordinates and the nodal values (w, w_x, w_y,
    w_xy per node) of w into the z component, and of u_x, u_y into the others where the modes have them
    (``nodal.in_plane``; else those stay zero); ``hv`` (6, 4) the Hermite rows of x (value, d, dd), then of y."""
    xs, ys, cell, elements, dofs, membrane, hv = nodal
    nm = dofs.shape[2]
    lo = 0 if membrane.shape[0] == dofs.shape[0] else 2     # the first component the modes have
    for k in range(n_points):
        x, y = P[k, 0], P[k, 1]
        i = min(max(np.searchsorted(xs, x, side="right") - 1, 0), xs.size - 2)
        j = min(max(np.searchsorted(ys, y, side="right") - 1, 0), ys.size - 2)
        hx, hy = xs[i + 1] - xs[i], ys[j + 1] - ys[j]
        _hermite((x - xs[i]) / hx, hx, hv[0], hv[1], hv[2])
        _hermite((y - ys[j]) / hy, hy, hv[3], hv[4], hv[5])
        e = cell[i, j]
        for c in range(lo, 3):
            for n in range(nm):
                U[k, c, n] = UX[k, c, n] = UY[k, c, n] = 0.0
                if C is not None:
                    C[k, 0, c, n] = C[k, 1, c, n] = C[k, 2, c, n] = 0.0
        for c in range(4):                      # corners (0,0), (1,0), (1,1), (0,1)
            cx = 1 if (c == 1 or c == 2) else 0
            cy = 1 if c >= 2 else 0
            node = elements[e, c]
            for q in range(4):                  # dofs w, w_x, w_y, w_xy
                ax, ay = 2 * cx + (q & 1), 2 * cy + (q >> 1)
                nv, nx_, ny_ = hv[0, ax] * hv[3, ay], hv[1, ax] * hv[3, ay], hv[0, ax] * hv[4, ay]
                nxx, nxy, nyy = hv[2, ax] * hv[3, ay], hv[1, ax] * hv[4, ay], hv[0, ax] * hv[5, ay]
                for n in range(nm):
                    dn = dofs[node, q, n]
                    U[k, 2, n] += nv * dn
                    UX[k, 2, n] += nx_ * dn
                    UY[k, 2, n] += ny_ * dn
                    if C is not None:
                        C[k, 0, 2, n] += nxx * dn
                        C[k, 1, 2, n] += nxy * dn
                        C[k, 2, 2, n] += nyy * dn
                for comp in range(lo, 2):       # u_x, u_y
                    for n in range(nm):
                        dn = membrane[node, comp, q, n]
                        U[k, comp, n] += nv * dn
                        UX[k, comp, n] += nx_ * dn
                        UY[k, comp, n] += ny_ * dn
                        if C is not None:
                            C[k, 0, comp, n] += nxx * dn
                            C[k, 1, comp, n] += nxy * dn
                            C[k, 2, comp, n] += nyy * dn


@_jit
def _shapes_at(surface, P, n_points, U, UX, UY, C):
    """The body's point evaluation by ``surface.kind`` (a :class:`~tricontact.sim.kernel.common.Surface`): the
    mode shapes and their x- and y-slopes at the material points ``P[:n_points]`` (K, 2) m into ``U``, ``UX``,
    ``UY`` (K, 3, NM), and their curvatures xx, xy, yy into ``C`` (K, 3, 3, NM) unless it is None (the step's
    rows need none: numba compiles that call without the curvatures' code), per unit of the body's ``amp``.  A new
    body kind adds one branch here."""
    if surface.kind == KIND_SINES:
        _sines_points(surface.sines, P, n_points, U, UX, UY, C)
    elif surface.kind == KIND_NODAL:
        _nodal_points(surface.nodal, P, n_points, U, UX, UY, C)
    else:
        for k in range(n_points):
            _truss_point(surface.truss, P[k, 0], P[k, 1], k, U, UX, UY, C)


@_jit(entry=True)
def points_at(surface, P, U, UX, UY, C):
    """The body's point evaluation (:func:`_shapes_at`) at the material points ``P`` (n, 2) m (K states' three feet
    are n = 3 K points): shapes, slopes ``U``, ``UX``, ``UY`` (n, 3, NM) and curvatures ``C`` (n, 3, 3, NM: xx, xy,
    yy), per unit of the body's ``amp``; b1 components.  The components a kind never moves (the analytic plate's
    in-plane ones) are left as passed."""
    _shapes_at(surface, P, P.shape[0], U, UX, UY, C)


# ---------------------------------------------------------------------------- the rows (Eq. 15-17)
@_jit
def _solve2(A, k, b0, b1, transposed):
    """``A_k^-1 (b0, b1)``, or ``A_k^-T (b0, b1)``, of foot k's in-plane tangents ``A`` (3, 2, 2) (Cramer's rule)."""
    a00, a11 = A[k, 0, 0], A[k, 1, 1]
    a01, a10 = (A[k, 1, 0], A[k, 0, 1]) if transposed else (A[k, 0, 1], A[k, 1, 0])
    det = a00 * a11 - a01 * a10
    return (a11 * b0 - a01 * b1) / det, (a00 * b1 - a10 * b0) / det


@_jit
def _material(F, eta, body, tol, lim, mat):
    """The feet's material points ``mat.P`` (3, 2) m solving ``P + u_xy(P) eta = F_xy`` (Newton from the last
    solve moved with the feet, or from F_xy), with the shapes at P and the tangents ``A = I + [u_x eta,
    u_y eta]_xy``; the same feet and modes as the last call keep its result."""
    P, Fl, el, has, A, U, UX, UY, ae, res = mat
    nm = eta.size
    if has[0] == 1:
        same = True
        for k in range(3):
            for i in range(3):
                same = same and F[k, i] == Fl[k, i]
        for n in range(nm):
            same = same and eta[n] == el[n]
        if same:
            return
        for k in range(3):
            for i in range(2):
                P[k, i] = P[k, i] + (F[k, i] - Fl[k, i])
    else:
        for k in range(3):
            P[k, 0], P[k, 1] = F[k, 0], F[k, 1]
    for n in range(nm):
        ae[n] = body.amp[n] * eta[n]
    for _ in range(lim.material):
        _shapes_at(body.surface, P, P.shape[0], U, UX, UY, None)
        big = 0.0
        for k in range(3):
            for i in range(2):
                ax = ay = u = 0.0
                for n in range(nm):
                    ax += UX[k, i, n] * ae[n]
                    ay += UY[k, i, n] * ae[n]
                    u += U[k, i, n] * ae[n]
                A[k, i, 0], A[k, i, 1] = ax, ay
                res[k, i] = P[k, i] + u - F[k, i]
                big = max(big, abs(res[k, i]))
            A[k, 0, 0] += 1.0
            A[k, 1, 1] += 1.0
        if big <= tol.material:
            break
        for k in range(3):                      # P -= A^-1 res, per foot
            d0, d1 = _solve2(A, k, res[k, 0], res[k, 1], False)
            P[k, 0] -= d0
            P[k, 1] -= d1
    for k in range(3):
        for i in range(3):
            Fl[k, i] = F[k, i]
    for n in range(nm):
        el[n] = eta[n]
    has[0] = 1


@_jit
def _in_plane_rows(F, eta, body, tol, lim, prescribed, mat, g, G):
    """The rows of a body whose modes move its face in its plane (the truss, a mode file's in-plane components;
    docs/trig-step.md): values ``g`` (nr,)
    and foot directions and modal parts (``G[:, :3]``, ``G[:, 6:]``) from the material points (:func:`_material`):
    rail ``d = (A^-T e_y, 0)``, surface ``d = (-A^-T (w_x, w_y), 1)``, modal part ``-d . U(P)`` scaled by ``amp``."""
    _material(F, eta, body, tol, lim, mat)
    P, A, U, UX, UY, ae = mat.P, mat.A, mat.U, mat.UX, mat.UY, mat.ae
    amp = body.amp
    nm = eta.size
    for k in range(3):
        w = wx = wy = 0.0
        for n in range(nm):
            w += U[k, 2, n] * ae[n]
            wx += UX[k, 2, n] * ae[n]
            wy += UY[k, 2, n] * ae[n]
        row = _SURFACE + k
        g[row] = F[k, 2] - w
        d0, d1 = _solve2(A, k, wx, wy, True)
        G[row, 0], G[row, 1], G[row, 2] = -d0, -d1, 1.0
        if k < _SURFACE:                        # the rail of foot k: its material y
            g[k] = P[k, 1] - body.yr
            G[k, 0], G[k, 1] = _solve2(A, k, 0.0, 1.0, True)
            G[k, 2] = 0.0
    if prescribed:                              # a prescribed drive: xi1 = P_A.x, d = (A^-T e_x, 0)
        g[_DRIVE_ROW] = P[0, 0]
        G[_DRIVE_ROW, 0], G[_DRIVE_ROW, 1] = _solve2(A, np.int64(0), 1.0, 0.0, True)
    else:                                       # none: an identity row
        g[_DRIVE_ROW] = G[_DRIVE_ROW, 0] = G[_DRIVE_ROW, 1] = 0.0
    G[_DRIVE_ROW, 2] = 0.0
    for row in range(_NR):
        k = _row_foot(row)
        d0, d1, d2 = G[row, 0], G[row, 1], G[row, 2]
        for n in range(nm):
            G[row, 6 + n] = -(d0 * (amp[n] * U[k, 0, n]) + d1 * (amp[n] * U[k, 1, n]) + d2 * (amp[n] * U[k, 2, n]))


@_jit
def _transverse_rows(F, eta, body, prescribed, mat, g, G):
    """The rows of a transverse body (``u = psi e3``): surface values ``g = F.z - w``, normals ``(-w_x, -w_y, 1)``
    and modal parts ``-psi_k`` at the feet; the rails' ``F.y - y_r`` along e_y (zero rows in planar contact); a
    prescribed drive's ``xi1 = F_A.x`` along e_x (an identity row without one)."""
    amp, nm = body.amp, eta.size
    U, UX, UY = mat.U, mat.UX, mat.UY
    _shapes_at(body.surface, F, F.shape[0], U, UX, UY, None)
    for k in range(3):
        row = _SURFACE + k
        psi = G[row, 6:]
        w = wx = wy = 0.0
        for n in range(nm):
            ae = amp[n] * eta[n]
            w += U[k, 2, n] * ae
            wx += UX[k, 2, n] * ae
            wy += UY[k, 2, n] * ae
            psi[n] = U[k, 2, n] * -amp[n]
        g[row] = F[k, 2] - w
        G[row, 0], G[row, 1], G[row, 2] = -wx, -wy, 1.0
    rail = 0.0 if body.planar else 1.0
    for row in range(_SURFACE):                 # the rails: y of feet A, B; direction e_y
        g[row] = rail * (F[row, 1] - body.yr)
        G[row, 0], G[row, 1], G[row, 2] = 0.0, rail, 0.0
        for n in range(nm):
            G[row, 6 + n] = 0.0
    on = 1.0 if prescribed else 0.0
    g[_DRIVE_ROW] = on * F[0, 0]
    G[_DRIVE_ROW, 0], G[_DRIVE_ROW, 1], G[_DRIVE_ROW, 2] = on, 0.0, 0.0
    for n in range(nm):
        G[_DRIVE_ROW, 6 + n] = 0.0


@_jit
def _feet(body, x, R, eta, r, F):
    """The feet ``F = x + r_k`` and their levers ``r``, ``r_k = R (s_k + Psi_k eta)`` (3, 3) m of the configuration
    ``x`` (3,) m, ``R`` (3, 3), ``eta`` (NM,) (``Psi_k`` a flexible cart's modes at the feet, ``body.cps``)."""
    s, cps = body.s, body.cps
    nm, nc = eta.size, body.n_cart
    for k in range(3):
        s0, s1, s2 = s[k, 0], s[k, 1], s[k, 2]
        for n in range(nm - nc, nm):
            s0 += cps[k, 0, n] * eta[n]
            s1 += cps[k, 1, n] * eta[n]
            s2 += cps[k, 2, n] * eta[n]
        for i in range(3):
            r[k, i] = s0 * R[i, 0] + s1 * R[i, 1] + s2 * R[i, 2]
            F[k, i] = x[i] + r[k, i]


@_jit
def _rows(st, body, tol, lim, prescribed, mat, g, G):
    """The feet-on-surface rows (paper Eq. 15-17 as five holonomic rows, and a prescribed drive's
    :data:`_DRIVE_ROW`) of the configuration ``st.x``, ``st.R``, ``st.eta``: values ``g`` (nr,) m, gradient
    ``G`` (nr, 6 + NM) on ``[v, omega_space, eta_dot]``, per row ``[d, r_k x d, -psi_k]``; the feet ``st.F`` and
    levers ``st.r`` (3, 3) m (:func:`_feet`).  A flexible cart's ``n_cart`` modes move the feet (``s_k + Psi_k
    eta``, ``cps``) and add ``d . R Psi_k`` to every row's modal part."""
    cps, R, eta, r, F = body.cps, st.R, st.eta, st.r, st.F
    nm, nc = eta.size, body.n_cart
    _feet(body, st.x, R, eta, r, F)
    if body.in_plane:
        _in_plane_rows(F, eta, body, tol, lim, prescribed, mat, g, G)
    else:
        _transverse_rows(F, eta, body, prescribed, mat, g, G)
    for row in range(_NR):                      # r_k x d
        k = _row_foot(row)
        d0, d1, d2 = G[row, 0], G[row, 1], G[row, 2]
        G[row, 3] = r[k, 1] * d2 - r[k, 2] * d1
        G[row, 4] = r[k, 2] * d0 - r[k, 0] * d2
        G[row, 5] = r[k, 0] * d1 - r[k, 1] * d0
        if nc > 0:                              # the cart's modes: (R^T d) . Psi_k
            e0 = d0 * R[0, 0] + d1 * R[1, 0] + d2 * R[2, 0]
            e1 = d0 * R[0, 1] + d1 * R[1, 1] + d2 * R[2, 1]
            e2 = d0 * R[0, 2] + d1 * R[1, 2] + d2 * R[2, 2]
            for n in range(nm - nc, nm):
                G[row, 6 + n] += e0 * cps[k, 0, n] + e1 * cps[k, 1, n] + e2 * cps[k, 2, n]


@_jit
def _foot_rates(v, om, r, eta_dot, amp, mat, k):
    """The material rate ``P_dot`` of foot k, ``A^-1 (F_dot_xy - u_xy(P) eta_dot)`` with ``F_dot = v + om x r_k``,
    from the last :func:`_material` solve: (x, y) m/s."""
    A, U = mat.A, mat.U
    b0 = v[0] + (om[1] * r[k, 2] - om[2] * r[k, 1])
    b1 = v[1] + (om[2] * r[k, 0] - om[0] * r[k, 2])
    for n in range(eta_dot.size):
        ad = amp[n] * eta_dot[n]
        b0 -= U[k, 0, n] * ad
        b1 -= U[k, 1, n] * ad
    return _solve2(A, k, b0, b1, False)


@_jit
def _contact_coordinates(st, body, mat, lay, y):
    """The contact coordinates of the state ``st`` into the flat state ``y`` (``lay`` its offsets): ``xi`` the
    feet's x, y (A.x, B.x, C.x, C.y; all six in planar contact) and ``xi_dot`` their velocities ``v + om x r_k``
    (``st.F``, ``st.r`` from :func:`_feet`), a flexible cart's modes adding ``R Psi_k eta_dot``; on a body whose
    modes move the face in its plane the material points of the last :func:`_material` solve (``mat``, of these
    feet) and their rates (:func:`_foot_rates`)."""
    v, om, r, R, F, eta_dot = st.v, st.om, st.r, st.R, st.F, st.eta_dot
    nm, nc, cps = eta_dot.size, body.n_cart, body.cps
    o, d = lay[_XI], lay[_XI_DOT]
    if body.in_plane:
        P, amp = mat.P, body.amp
        y[o], y[o + 1], y[o + 2], y[o + 3] = P[0, 0], P[1, 0], P[2, 0], P[2, 1]
        y[d] = _foot_rates(v, om, r, eta_dot, amp, mat, np.int64(0))[0]
        y[d + 1] = _foot_rates(v, om, r, eta_dot, amp, mat, np.int64(1))[0]
        y[d + 2], y[d + 3] = _foot_rates(v, om, r, eta_dot, amp, mat, np.int64(2))
        return
    planar = d - o == 6                         # planar: x, y of every foot and their rates; else A.x, B.x, C.x, C.y
    for k in range(3):                          # foot k's x, y velocity
        vx = v[0] + (om[1] * r[k, 2] - om[2] * r[k, 1])
        vy = v[1] + (om[2] * r[k, 0] - om[0] * r[k, 2])
        for n in range(nm - nc, nm):            # a flexible cart's modes: R Psi_k eta_dot
            u0, u1, u2 = cps[k, 0, n] * eta_dot[n], cps[k, 1, n] * eta_dot[n], cps[k, 2, n] * eta_dot[n]
            vx += R[0, 0] * u0 + R[0, 1] * u1 + R[0, 2] * u2
            vy += R[1, 0] * u0 + R[1, 1] * u1 + R[1, 2] * u2
        if planar:
            y[o + 2 * k], y[o + 2 * k + 1] = F[k, 0], F[k, 1]
            y[d + 2 * k], y[d + 2 * k + 1] = vx, vy
        else:
            y[o + k], y[d + k] = F[k, 0], vx
            if k == 2:
                y[o + 3], y[d + 3] = F[2, 1], vy
