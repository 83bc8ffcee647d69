"""A compiled (numba) inner loop of the trig / trig4 step: the fast path of ``ConstrainedTrig.advance_many``.

Issue 4 allows numba "only with a measured gain and a pure-numpy path that still works": the
numpy code of :mod:`tricontact.sim.integrators.trig_core` and :mod:`tricontact.sim.integrators.trig` stays the
reference and the fallback, and this module translates it into loops over plain float64 / int64
arrays and scalars, helper by helper.  It imports nothing of the project: the solver
(:meth:`tricontact.sim.integrators.trig.ConstrainedTrig.advance_many`) gathers its constants and calls
:func:`_advance`.

================================================  ======================================
the numpy reference                               here
================================================  ======================================
``trig_core.TrigCore.tables``, ``.rows``          :func:`_rows`
``trig_core.TrigCore._block``                     :func:`_block`, :func:`_modal_blocks`
``trig_core.TrigCore.step`` (Newton, rotation)    :func:`_step`, :func:`_rotation`
``trig.ConstrainedTrig._unpack`` / ``_pack``      :func:`_unpack`, :func:`_pack`
``trig.ConstrainedTrig._step_impl``               :func:`_advance` (the substeps, predictor, checks)
``dgetrf`` / ``dgetrs``                           :func:`_lu_factor`, :func:`_lu_solve`
================================================  ======================================

Not translated: the phi-functions.  The weights of every distinct substep length (one for
``trig``, three for ``trig4``'s triple jump, more when a step ends on ``t_bound`` or the step
length moves by an ulp with t) come from ``TrigCore.weights`` (:class:`tricontact.sim.integrators.trig_core._Weights`),
computed in Python and passed in as arrays, so they have one definition; so do the step ends
(``ConstrainedTrig.step_ends``, which ``_step_impl`` uses too).  Every tolerance and
iteration limit is read from :mod:`tricontact.sim.integrators.trig_core` at each call and passed in as arguments: numba
would freeze a global at compile time, and its cache is keyed on this file alone, so a
changed constant there would otherwise keep its old value here.

Agreement: the same operations in the same order where it is cheap to keep them; the sums
over modes run in index order where numpy's BLAS blocks them (the Jacobian's 36 modal sums
as three passes of twelve independent ones), and the 10 x 10 LU is a plain partial-pivoting
one (LAPACK's dgetrf pivots the same way, rounds differently).  So the two paths agree to
rounding, not bit for bit (tests/unit/test_trig_kernel.py measures it).  No ``fastmath``.
``error_model="numpy"``: a zero pivot or a square root of a negative number gives inf / nan,
as in numpy, which Newton's finiteness check then turns into a clean failure, rather than
raising.  ``nogil``: a batch releases the GIL (the app's UI thread runs meanwhile).

Import: numba is imported here only, inside ``try``; :mod:`tricontact.sim.integrators.trig` imports this module
lazily, at the first batch of a run whose kernel is numba, so runs of other methods never pay
numba's import.  Without numba the module imports, :data:`AVAILABLE` is False, the functions
below stay plain (uncompiled) Python and are not called: ``advance_many`` takes its numpy
path.  Compiled code is cached in ``sim/integrators/__pycache__`` (``cache=True``; numba's
``NUMBA_CACHE_DIR`` moves it).  Start-up (``python -m benchmarks.trig_kernel``): the first
compile of a cold cache takes 20-30 s; afterwards a process pays numba's import (0.15-0.3 s)
and, at its first batch, numba's own initialisation and the cache load (0.3-0.45 s).

Size: one module (~650 lines, :func:`_step` ~150 and :func:`_advance` ~100 lines) because numba
compiles and caches per file and inlines only what it sees: the translation stays one compilation
unit, each function the counterpart of one numpy function named in the table above, its stages
in the same order.
"""
from __future__ import annotations

import math

import numpy as np

try:
    import numba
except ImportError as exc:          # numba (a dependency) is missing or broken: the numpy loop runs
    numba = None
    IMPORT_ERROR: str | None = str(exc)
else:
    IMPORT_ERROR = None

#: numba imports: the compiled kernel can run.
AVAILABLE: bool = numba is not None


def _jit(fn):
    """``numba.njit`` with the module's options (module docstring); identity without numba."""
    if numba is None:
        return fn
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)


#: Why :func:`_advance` stopped: index into :data:`REASONS` (``advance_many``'s reason strings).
OK, NEWTON, NON_FINITE, LEFT_PLATE = 0, 1, 2, 3
REASONS = ("", "newton", "non-finite", "left plate")
#: Rows of a weight set (7, NM), :class:`tricontact.sim.integrators.trig_core._Weights`' attributes in this order.
WEIGHT_NAMES = ("cos", "msin", "sin_over", "qa", "qb", "pa", "pb")
#: The flat state's blocks in the offset vector ``lay`` (:meth:`tricontact.sim.core.state.InertialLayout.slices`).
LAYOUT = ("x", "quat", "eta", "v", "omega", "eta_dot", "xi", "xi_dot")
_X, _QUAT, _ETA, _V, _OMEGA, _ETA_DOT, _XI, _XI_DOT = range(8)
#: Entries of the float tolerance vector ``tol`` and the integer limit vector ``lim``.
_POS, _VEL, _SLOW, _ROT_TOL, _ROT_MAX = 0, 1, 2, 3, 4
_NEWTON_MAX, _ROT_ITER = 0, 1
#: Buffers of G (5, 6 + NM) in the pool of :func:`_advance`: at most five are in use at once
#: (the committed end rows and their predecessor, a substep's start rows and its
#: predecessor, the predicted guess), and Newton needs one more than the guess.
_G_POOL = 6
#: The five rows' order (:data:`tricontact.sim.observables.channel_blocks.ROW_FOOT`): rails A.y, B.y (feet 0, 1; no modal
#: part), then the surface rows A.z, B.z, C.z (row 2 + k on foot k).
_SURFACE = 2


# ---------------------------------------------------------------------------- 3-vectors, rotations
@_jit
def _mat3(A, B, out):
    """``out = A @ B`` (3, 3)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@_jit
def _mat3_bt(A, B, out):
    """``out = A @ B.T`` (3, 3)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2]


@_jit
def _vec3(A, v, out):
    """``out = A @ v`` (3,)."""
    for i in range(3):
        out[i] = A[i, 0] * v[0] + A[i, 1] * v[1] + A[i, 2] * v[2]


@_jit
def _body_to_space(R, Ib_inv, L, tmp, out):
    """``out = R @ (Ib_inv @ (R.T @ L))``: the space-frame angular velocity (3,) rad/s of the
    angular momentum L (3,) kg m^2/s at the rotation R; ``tmp`` (2, 3) scratch."""
    for i in range(3):
        tmp[0, i] = R[0, i] * L[0] + R[1, i] * L[1] + R[2, i] * L[2]
    _vec3(Ib_inv, tmp[0], tmp[1])
    _vec3(R, tmp[1], out)


@_jit
def _rotation(p0, p1, p2, max_angle, E):
    """``E = exp([phi])`` (3, 3) by Rodrigues' formula (``tricontact.sim.integrators.trig_core._rotation``); False (E
    untouched) for a non-finite phi or one larger than ``max_angle`` rad (a diverging step)."""
    th2 = p0 * p0 + p1 * p1 + p2 * p2
    if not th2 <= max_angle * max_angle:
        return False
    if th2 < 1e-8:
        a, b = 1.0 - th2 / 6.0 + th2 * th2 / 120.0, 0.5 - th2 / 24.0 + th2 * th2 / 720.0
    else:
        th = math.sqrt(th2)
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    c = 1.0 - b * th2
    E[0, 0], E[0, 1], E[0, 2] = c + b * p0 * p0, b * p0 * p1 - a * p2, b * p0 * p2 + a * p1
    E[1, 0], E[1, 1], E[1, 2] = b * p0 * p1 + a * p2, c + b * p1 * p1, b * p1 * p2 - a * p0
    E[2, 0], E[2, 1], E[2, 2] = b * p0 * p2 - a * p1, b * p1 * p2 + a * p0, c + b * p2 * p2
    return True


@_jit
def _turn_quat(phi, quat, out):
    """``out = q(phi) (x) quat``, normalised: the rotation vector phi (3,) rad as a quaternion
    (``tricontact.sim.integrators.trig_core._quat_of_rotvec``) times ``quat`` (``_quat_product``), ``[w, x, y, z]``."""
    th = math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    if th < 1e-8:
        pw, f = 1.0 - th * th / 8.0, 0.5 - th * th / 48.0
    else:
        pw, f = math.cos(th / 2), math.sin(th / 2) / th
    px, py, pz = f * phi[0], f * phi[1], f * phi[2]
    qw, qx, qy, qz = quat[0], quat[1], quat[2], quat[3]
    out[0] = pw * qw - px * qx - py * qy - pz * qz
    out[1] = pw * qx + px * qw + py * qz - pz * qy
    out[2] = pw * qy - px * qz + py * qw + pz * qx
    out[3] = pw * qz + px * qy - py * qx + pz * qw
    n = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3])
    for i in range(4):
        out[i] = out[i] / n


@_jit
def _quat_matrix(q, R):
    """``R = quat_matrix(q)`` (3, 3) of a quaternion ``[w, x, y, z]``, normalised here
    (:func:`tricontact.sim.dynamics.inertial.quat_matrix`)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    R[0, 0], R[0, 1], R[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


# ---------------------------------------------------------------------------- the constraints
@_jit
def _hermite(s, h, v, d):
    """1-D cubic Hermite functions on [0, h] at local s: values ``v`` (4,) and x-derivatives ``d`` (4,)
    (``tricontact.sim.bodies.fe_plate._hermite``: value and slope at node 0, then at node 1)."""
    s2 = s * s
    s3 = s2 * s
    v[0], v[1], v[2], v[3] = 1.0 - 3.0 * s2 + 2.0 * s3, h * (s - 2.0 * s2 + s3), 3.0 * s2 - 2.0 * s3, h * (s3 - s2)
    d[0], d[1] = (6.0 * s2 - 6.0 * s) / h, 1.0 - 4.0 * s + 3.0 * s2
    d[2], d[3] = (6.0 * s - 6.0 * s2) / h, 3.0 * s2 - 2.0 * s


@_jit
def _nodal_surface(F, eta, xs, ys, cell, elements, dofs, amp, g, G, hv):
    """The surface rows of :func:`_rows` for a plate of nodal BFS modes (an FE plate, a mode file:
    ``tricontact.sim.bodies.fe_plate.NodalPlateModes.evaluate``): per foot the element of the tensor grid
    ``xs`` (NX,), ``ys`` (NY,) holding it (``cell`` (NX-1, NY-1) -> element, ``elements`` (E, 4) its
    corner nodes counter-clockwise from the lower left), the Hermite products of the local
    coordinates, and the nodal modes ``dofs`` (N, 4, NM) (w, w_x, w_y, w_xy per node).  ``hv`` (4, 4)
    work: the Hermite values and slopes in x, then in y."""
    nm = eta.size
    nxs, nys = xs.size, ys.size
    for k in range(3):
        i = min(max(np.searchsorted(xs, F[k, 0], side="right") - 1, 0), nxs - 2)
        j = min(max(np.searchsorted(ys, F[k, 1], side="right") - 1, 0), nys - 2)
        hx, hy = xs[i + 1] - xs[i], ys[j + 1] - ys[j]
        _hermite((F[k, 0] - xs[i]) / hx, hx, hv[0], hv[1])
        _hermite((F[k, 1] - ys[j]) / hy, hy, hv[2], hv[3])
        e = cell[i, j]
        row = _SURFACE + k
        psi = G[row, 6:]
        for n in range(nm):
            psi[n] = 0.0
        wx_n = np.zeros(nm)
        wy_n = np.zeros(nm)
        for c in range(4):                      # corners (0,0), (1,0), (1,1), (0,1)
            cx = 1 if (c == 1 or c == 2) else 0
            cy = 1 if c >= 2 else 0
            node = elements[e, c]
            for q in range(4):                  # dofs w, w_x, w_y, w_xy
                ax, ay = 2 * cx + (q & 1), 2 * cy + (q >> 1)
                nv, nx_, ny_ = hv[0, ax] * hv[2, ay], hv[1, ax] * hv[2, ay], hv[0, ax] * hv[3, ay]
                for n in range(nm):
                    dn = dofs[node, q, n]
                    psi[n] += nv * dn
                    wx_n[n] += nx_ * dn
                    wy_n[n] += ny_ * dn
        w = wx = wy = 0.0
        for n in range(nm):
            ae = amp[n] * eta[n]
            w += psi[n] * ae
            wx += wx_n[n] * ae
            wy += wy_n[n] * ae
            psi[n] = psi[n] * -amp[n]
        g[row] = F[k, 2] - w
        G[row, 0], G[row, 1], G[row, 2] = -wx, -wy, 1.0


@_jit
def _rows(x, R, eta, s, yr, hx, hy, ii, kk, kx, ky, amp, tab, kind, xs, ys, cell, elements, dofs, g, G, r, F):
    """``TrigCore.rows``: the five constraint values ``g`` (5,) m, their gradient ``G``
    (5, 6 + NM) on ``[v, omega_space, eta_dot]``, the feet's levers ``r`` (3, 3) and the feet
    ``F`` (3, 3), m, of the configuration ``x`` (3,) m, ``R`` (3, 3), ``eta`` (NM,).

    Rows A.y, B.y, A.z, B.z, C.z; per row ``[d, r_k x d, -psi_k]`` with ``d = e_y`` (rails)
    or the normal ``(-w_x, -w_y, 1)``, ``w = psi . eta``.  ``kind`` 0, the analytic plate: the
    sines and cosines of the harmonics ``i pi x / a``, ``k pi y / b`` at the three feet go to
    ``tab`` (4, 3, max(I, K)): sin x, cos x, sin y, cos y (``TrigCore.tables``), gathered per mode by
    ``ii``, ``kk``; ``kind`` 1, nodal modes: :func:`_nodal_surface` (``tab`` its work array).
    """
    nm = eta.size
    for k in range(3):                          # r_k = R s_k, F_k = x + r_k
        for i in range(3):
            r[k, i] = s[k, 0] * R[i, 0] + s[k, 1] * R[i, 1] + s[k, 2] * R[i, 2]
            F[k, i] = x[i] + r[k, i]
    if kind == 1:
        _nodal_surface(F, eta, xs, ys, cell, elements, dofs, amp, g, G, tab[0])
    for k in range(3 if kind == 0 else 0):      # the analytic plate's harmonics at the feet
        for j in range(hx.size):
            a = F[k, 0] * hx[j]
            tab[0, k, j] = math.sin(a)
            tab[1, k, j] = math.cos(a)
        for j in range(hy.size):
            a = F[k, 1] * hy[j]
            tab[2, k, j] = math.sin(a)
            tab[3, k, j] = math.cos(a)
    for k in range(3 if kind == 0 else 0):      # w, w_x, w_y at foot k; its row's modal part -psi_k
        row = _SURFACE + k
        sin_x, cos_x, sin_y, cos_y, psi = tab[0, k], tab[1, k], tab[2, k], tab[3, k], G[row, 6:]
        w = wx = wy = 0.0
        for n in range(nm):
            i, j = ii[n], kk[n]
            sx, cx, sy, cy = sin_x[i], cos_x[i], sin_y[j], cos_y[j]
            unit = sx * sy                      # psi / amplitude
            ae = amp[n] * eta[n]
            w += unit * ae
            wx += (cx * sy) * (kx[n] * ae)
            wy += (sx * cy) * (ky[n] * ae)
            psi[n] = unit * -amp[n]
        g[row] = F[k, 2] - w
        G[row, 0], G[row, 1], G[row, 2] = -wx, -wy, 1.0
    for row in range(_SURFACE):                 # the rails: y of feet A, B; direction e_y
        g[row] = F[row, 1] - yr
        G[row, 0], G[row, 1], G[row, 2] = 0.0, 1.0, 0.0
        for n in range(nm):
            G[row, 6 + n] = 0.0
    for row in range(5):                        # r_k x d
        k = row if row < _SURFACE else row - _SURFACE
        d0, d1, d2 = G[row, 0], G[row, 1], G[row, 2]
        G[row, 3] = r[k, 1] * d2 - r[k, 2] * d1
        G[row, 4] = r[k, 2] * d0 - r[k, 0] * d2
        G[row, 5] = r[k, 0] * d1 - r[k, 1] * d0


@_jit
def _modal_blocks(G0, G1, qa, qb, pa, pb, M):
    """The modal parts of the four Jacobian blocks (``TrigCore._block``'s last term),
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
def _block(Ga, Gb, wt, m, Is_inv, modal, J, r0, c0, tmp):
    """``TrigCore._block`` into ``J[r0:r0 + 5, c0:c0 + 5]``: ``Gb diag(wt/m, wt Is^-1, we) Ga^T``,
    d(Gb-rows of the update)/d(lambda on Ga-rows), its modal part (3, 3) on the surface rows
    from :func:`_modal_blocks`; ``tmp`` (5, 3) scratch."""
    cm = wt / m
    for i in range(5):                          # Gb[:, 3:6] @ (wt Is^-1)
        for j in range(3):
            tmp[i, j] = (Gb[i, 3] * (wt * Is_inv[0, j]) + Gb[i, 4] * (wt * Is_inv[1, j])
                         + Gb[i, 5] * (wt * Is_inv[2, j]))
    for i in range(5):
        for j in range(5):
            cart = (cm * Gb[i, 0]) * Ga[j, 0] + (cm * Gb[i, 1]) * Ga[j, 1] + (cm * Gb[i, 2]) * Ga[j, 2]
            rot = tmp[i, 0] * Ga[j, 3] + tmp[i, 1] * Ga[j, 4] + tmp[i, 2] * Ga[j, 5]
            J[r0 + i, c0 + j] = cart + rot
            if i >= _SURFACE and j >= _SURFACE:
                J[r0 + i, c0 + j] += modal[i - _SURFACE, j - _SURFACE]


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


# ---------------------------------------------------------------------------- one step
@_jit
def _step(h, W, m, Ib_inv, rc, tol, lim,
          x, R, quat, v, L, eta, eta_dot,
          Gs, i0, i1, sa, sb, lam,
          x1, R1, quat1, v1, L1, om1, e1, ed1, F1, r1, wk, mw):
    """``TrigCore.step``: one step of length h (s, may be negative) from ``(x, R, quat, v, L,
    eta, eta_dot)`` on the constraints with rows ``Gs[i0]``.

    ``W`` (7, NM) the step's weights (:data:`WEIGHT_NAMES`); ``rc`` the plate and cart
    constants of :func:`_rows` (a tuple); ``tol``, ``lim`` the tolerances and limits.  Newton
    starts from the multipliers ``lam`` (10,) N and the end rows ``Gs[i1]`` (``i1`` is ``i0`` or
    ``sa``); each iterate's end rows go to ``Gs[sa]`` or ``Gs[sb]`` (neither ``i0`` nor ``i1``).
    ``wk`` (7, 6 + NM) and ``mw`` (a tuple) work arrays (:func:`_advance`).

    Returns ``(converged, index in Gs of the end rows, Newton iterations)``; when converged,
    ``lam`` holds the multipliers and the outputs ``x1 .. r1`` the end state (``om1`` the
    space-frame angular velocity, ``F1``, ``r1`` the feet and levers).
    """
    s, yr, hx, hy, ii, kk, kx, ky, amp, tab, kind, xs, ys, cell, elements, dofs = rc
    nm = eta.size
    cos, msin, sin_over, qa, qb, pa, pb = W[0], W[1], W[2], W[3], W[4], W[5], W[6]
    e_free, ed_free, fa, fb, dfb, s6, p6 = wk[0], wk[1], wk[2], wk[3], wk[4], wk[5], wk[6]
    Is_inv, E, Rm, tmp33 = mw[0], mw[1], mw[2], mw[3]
    J, piv, res, g1, gd1, v3, tmp53 = mw[4], mw[5], mw[6], mw[7], mw[8], mw[9], mw[10]
    M, aq, ap = mw[11], mw[12], mw[13]
    x_free, wbar, w_new, Lbar, rot = v3[0], v3[1], v3[2], v3[3], v3[4]
    tmp23 = v3[5:7]
    # The free flow: the modes' cos/sin update, the cart's drift.
    for n in range(nm):
        e_free[n] = cos[n] * eta[n] + sin_over[n] * eta_dot[n]
        ed_free[n] = msin[n] * eta[n] + cos[n] * eta_dot[n]
    for i in range(3):
        x_free[i] = x[i] + h * v[i]
    _mat3(R, Ib_inv, tmp33)                     # space-frame inverse inertia at the start
    _mat3_bt(tmp33, R, Is_inv)
    _vec3(Is_inv, L, wbar)
    hh6, h2 = h * h / 6.0, h / 2.0
    wq0, wp0 = hh6 / m, h2 / m                  # the cart entries of the end-force weights
    G0 = Gs[i0]
    cur = i1
    lu_ok = False
    previous = np.inf
    iterations = 0
    for _ in range(lim[_NEWTON_MAX]):
        G1 = Gs[cur]
        # The generalised forces at the step's ends, f_a = G0^T lam_a, f_b = G1^T lam_b.
        for c in range(6):
            a = b = 0.0
            for i in range(5):
                a += lam[i] * G0[i, c]
                b += lam[5 + i] * G1[i, c]
            fa[c], fb[c] = a, b
        for n in range(nm):
            a = b = 0.0
            for i in range(_SURFACE, 5):
                a += lam[i] * G0[i, 6 + n]
                b += lam[5 + i] * G1[i, 6 + n]
            fa[6 + n], fb[6 + n] = a, b
        # The cart: translation h^2 (f_a/3 + f_b/6), h (f_a + f_b)/2; the angular momentum.
        for i in range(6):
            s6[i] = (2.0 * hh6) * (fa[i] + 0.5 * fb[i])
            p6[i] = h2 * (fa[i] + fb[i])
        for i in range(3):
            x1[i] = x_free[i] + s6[i] / m
            Lbar[i] = L[i] + s6[3 + i] / h
            v1[i] = v[i] + p6[i] / m
            L1[i] = L[i] + p6[3 + i]
        # w_bar at the mid rotation R_m = exp(h/2 [w_bar]) R (a fixed point).
        for _r in range(lim[_ROT_ITER]):
            if not _rotation(h2 * wbar[0], h2 * wbar[1], h2 * wbar[2], tol[_ROT_MAX], E):
                return False, cur, iterations   # diverging: a clean failure
            _mat3(E, R, Rm)
            _body_to_space(Rm, Ib_inv, Lbar, tmp23, w_new)
            dw = 0.0
            for i in range(3):
                d = abs(w_new[i] - wbar[i])
                if not math.isnan(dw) and (d > dw or math.isnan(d)):     # numpy's max: nan wins
                    dw = d
                wbar[i] = w_new[i]
            if dw <= tol[_ROT_TOL]:
                break
        if not _rotation(h * wbar[0], h * wbar[1], h * wbar[2], tol[_ROT_MAX], E):
            return False, cur, iterations
        _mat3(E, R, R1)
        # The modes, exactly for the linear force; the end angular velocity.
        for n in range(nm):
            e1[n] = e_free[n] + qa[n] * fa[6 + n] + qb[n] * fb[6 + n]
            ed1[n] = ed_free[n] + pa[n] * fa[6 + n] + pb[n] * fb[6 + n]
        _body_to_space(R1, Ib_inv, L1, tmp23, om1)
        new = sb if cur == sa else sa
        G1n = Gs[new]
        _rows(x1, R1, e1, s, yr, hx, hy, ii, kk, kx, ky, amp, tab, kind, xs, ys, cell, elements, dofs, g1, G1n, r1, F1)
        iterations += 1
        # g' = G1n u1 and the lag correction (the end force applied along G1n instead of G1):
        # res = [g + G1n W_q dfb + G1n[:, 3:6] hh6 Is^-1 dfb_rot, g' + G1n W_p dfb + ...],
        # dfb = lam_b (G1n - G1); the cart and rotation columns first, then the modes in one pass.
        for c in range(6):
            a = 0.0
            for i in range(5):
                a += lam[5 + i] * (G1n[i, c] - G1[i, c])
            dfb[c] = a
        _vec3(Is_inv, dfb[3:6], rot)
        for i in range(5):
            gd1[i] = (G1n[i, 0] * v1[0] + G1n[i, 1] * v1[1] + G1n[i, 2] * v1[2]
                      + G1n[i, 3] * om1[0] + G1n[i, 4] * om1[1] + G1n[i, 5] * om1[2])
            aq[i] = G1n[i, 0] * (wq0 * dfb[0]) + G1n[i, 1] * (wq0 * dfb[1]) + G1n[i, 2] * (wq0 * dfb[2])
            ap[i] = G1n[i, 0] * (wp0 * dfb[0]) + G1n[i, 1] * (wp0 * dfb[1]) + G1n[i, 2] * (wp0 * dfb[2])
        for n in range(nm):
            c = 6 + n
            d = 0.0
            for i in range(_SURFACE, 5):
                d += lam[5 + i] * (G1n[i, c] - G1[i, c])
            dq, dp = qb[n] * d, pb[n] * d
            for i in range(_SURFACE, 5):
                gn = G1n[i, c]
                gd1[i] += gn * ed1[n]
                aq[i] += gn * dq
                ap[i] += gn * dp
        pos = vel = 0.0
        finite = True
        for i in range(5):
            bq = G1n[i, 3] * (hh6 * rot[0]) + G1n[i, 4] * (hh6 * rot[1]) + G1n[i, 5] * (hh6 * rot[2])
            bp = G1n[i, 3] * (h2 * rot[0]) + G1n[i, 4] * (h2 * rot[1]) + G1n[i, 5] * (h2 * rot[2])
            res[i] = g1[i] + aq[i] + bq
            res[5 + i] = gd1[i] + ap[i] + bp
            pos = max(pos, abs(g1[i]), abs(res[i]))
            vel = max(vel, abs(gd1[i]), abs(res[5 + i]))
            finite = finite and math.isfinite(res[i]) and math.isfinite(res[5 + i])
            finite = finite and math.isfinite(g1[i]) and math.isfinite(gd1[i])
        if not finite:
            return False, new, iterations
        if pos <= tol[_POS] and vel <= tol[_VEL]:
            for i in range(3):
                rot[i] = h * wbar[i]
            _turn_quat(rot, quat, quat1)
            return True, new, iterations
        size = pos + abs(h) * vel               # residual in m (h < 0 in trig4's middle substep)
        if size > tol[_SLOW] * previous:        # slow: the Jacobian at the current rows
            lu_ok = False
        previous = size
        if not lu_ok:
            _modal_blocks(G0, G1n, qa, qb, pa, pb, M)
            _block(G0, G1n, h * h / 3.0, m, Is_inv, M[0], J, 0, 0, tmp53)
            _block(G1n, G1n, hh6, m, Is_inv, M[1], J, 0, 5, tmp53)
            _block(G0, G1n, h2, m, Is_inv, M[2], J, 5, 0, tmp53)
            _block(G1n, G1n, h2, m, Is_inv, M[3], J, 5, 5, tmp53)
            _lu_factor(J, piv)
            lu_ok = True
        _lu_solve(J, piv, res)
        for i in range(10):
            lam[i] = lam[i] - res[i]
        cur = new
    return False, cur, iterations


# ---------------------------------------------------------------------------- the flat state
@_jit
def _unpack(y, lay, Ib, x, quat, R, v, L, eta, eta_dot):
    """``ConstrainedTrig._unpack``: the flat inertial state ``y`` as the step's start (quat
    normalised, ``R = quat_matrix(quat)``, ``L = R (I_b omega_b)``); ``lay`` the layout's
    offsets (:data:`LAYOUT`)."""
    nm = eta.size
    o, q = lay[_OMEGA], lay[_QUAT]
    n = math.sqrt(y[q] * y[q] + y[q + 1] * y[q + 1] + y[q + 2] * y[q + 2] + y[q + 3] * y[q + 3])
    for i in range(4):
        quat[i] = y[q + i] / n
    _quat_matrix(quat, R)
    for i in range(3):
        x[i] = y[lay[_X] + i]
        v[i] = y[lay[_V] + i]
    Iw0 = Ib[0, 0] * y[o] + Ib[0, 1] * y[o + 1] + Ib[0, 2] * y[o + 2]
    Iw1 = Ib[1, 0] * y[o] + Ib[1, 1] * y[o + 1] + Ib[1, 2] * y[o + 2]
    Iw2 = Ib[2, 0] * y[o] + Ib[2, 1] * y[o + 1] + Ib[2, 2] * y[o + 2]
    for i in range(3):
        L[i] = R[i, 0] * Iw0 + R[i, 1] * Iw1 + R[i, 2] * Iw2
    for n in range(nm):
        eta[n] = y[lay[_ETA] + n]
        eta_dot[n] = y[lay[_ETA_DOT] + n]


@_jit
def _pack(x, quat, R, v, L, om, eta, eta_dot, F, r, Ib_inv, lay, y):
    """``ConstrainedTrig._pack``: the step's end into the flat inertial state ``y``
    (``omega_b = I_b^-1 R^T L``; xi the feet's x, y; xi_dot the feet's velocities
    ``v + om x r_k``, om in space components); ``lay`` the layout's offsets."""
    nm = eta.size
    for i in range(3):
        y[lay[_X] + i] = x[i]
        y[lay[_V] + i] = v[i]
    for i in range(4):
        y[lay[_QUAT] + i] = quat[i]
    RtL0 = R[0, 0] * L[0] + R[1, 0] * L[1] + R[2, 0] * L[2]
    RtL1 = R[0, 1] * L[0] + R[1, 1] * L[1] + R[2, 1] * L[2]
    RtL2 = R[0, 2] * L[0] + R[1, 2] * L[1] + R[2, 2] * L[2]
    for i in range(3):
        y[lay[_OMEGA] + i] = Ib_inv[i, 0] * RtL0 + Ib_inv[i, 1] * RtL1 + Ib_inv[i, 2] * RtL2
    for n in range(nm):
        y[lay[_ETA] + n] = eta[n]
        y[lay[_ETA_DOT] + n] = eta_dot[n]
    o, d = lay[_XI], lay[_XI_DOT]
    y[o], y[o + 1], y[o + 2], y[o + 3] = F[0, 0], F[1, 0], F[2, 0], F[2, 1]
    y[d] = v[0] + (om[1] * r[0, 2] - om[2] * r[0, 1])
    y[d + 1] = v[0] + (om[1] * r[1, 2] - om[2] * r[1, 1])
    y[d + 2] = v[0] + (om[1] * r[2, 2] - om[2] * r[2, 1])
    y[d + 3] = v[1] + (om[2] * r[2, 0] - om[0] * r[2, 2])


@_jit
def _on_plate(y, lay, yr, length_x, length_y):
    """``tricontact.sim.dynamics.assembly.check_xi_on_plate`` passes: A1 = (xi1, y_r), B1 = (xi2, y_r), C1 = (xi3, xi4)
    inside [0, a] x [0, b] (False for nan)."""
    o = lay[_XI]
    if not 0.0 <= yr <= length_y:
        return False
    for j in range(3):
        if not 0.0 <= y[o + j] <= length_x:
            return False
    return 0.0 <= y[o + 3] <= length_y


# ---------------------------------------------------------------------------- the batch
@_jit
def _spare(a, b, c, d, e):
    """The first index of the G pool (0 .. :data:`_G_POOL` - 1) that is none of a .. e."""
    for i in range(_G_POOL):
        if i != a and i != b and i != c and i != d and i != e:
            return i
    return -1


@_jit
def _advance(y, G_in, Gp_in, lam, h_prev, n_steps, step_set, hs_sets, W_sets, n_sub,
             record_every, out, m, Ib, Ib_inv, rc, lay, length_x, length_y, tol, lim, G_out, Gp_out):
    """``n_steps`` successive ``ConstrainedTrig._step_impl`` calls from the flat state ``y``.

    ``y`` (the inertial layout, offsets ``lay``), ``lam`` (10,) and ``h_prev`` are the committed
    state, multipliers and last substep length (0: no history); ``G_in`` (5, 6 + NM) the rows
    at ``y`` and ``Gp_in`` the rows at the last substep's start.  Step k has ``n_sub`` substeps; substep j's length
    and weights are ``hs_sets[q]``, ``W_sets[q]`` (7, NM), ``q = step_set[k] n_sub + j``.

    A step is committed (``y``, ``lam`` overwritten) only when its Newton iterations converge,
    its end state is finite and its contact points are on the plate; else the batch stops
    before it.  Every ``record_every``-th committed state goes to the next row of ``out``.
    Returns ``(steps done, rows written, reason code, Newton iterations of the steps done,
    h_prev)``; the committed rows and their predecessor go to ``G_out``, ``Gp_out``.
    """
    ncol = G_in.shape[1]
    nm = ncol - 6
    yr = rc[1]
    # G buffers: the committed end rows at cg, their predecessor at cp; a step's trial
    # substeps use the others, so a failed step leaves the committed ones untouched.
    Gs = np.zeros((_G_POOL, 5, ncol))
    Gs[0] = G_in
    Gs[1] = Gp_in
    cg, cp = 0, 1
    # Two state buffers: substep j reads buffer b and writes 1 - b.
    X, Q, RR = np.empty((2, 3)), np.empty((2, 4)), np.empty((2, 3, 3))
    V, LL = np.empty((2, 3)), np.empty((2, 3))
    E, ED = np.empty((2, nm)), np.empty((2, nm))
    om, F, r = np.empty(3), np.empty((3, 3)), np.empty((3, 3))
    y_new, lam_w = np.empty_like(y), np.empty(10)
    # _step's work arrays: e_free, ed_free, fa, fb, dfb, s6, p6 (rows of wk); Is_inv, E, Rm, a
    # 3 x 3, J, piv, res, g1, gd1, seven 3-vectors, a 5 x 3, the modal blocks M, aq, ap (mw).
    wk = np.empty((7, ncol))
    mw = (np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((10, 10)),
          np.empty(10, dtype=np.int64), np.empty(10), np.empty(5), np.empty(5), np.empty((7, 3)),
          np.empty((5, 3)), np.empty((4, 3, 3)), np.empty(5), np.empty(5))
    done = rows = iterations = 0
    code = OK
    for k in range(n_steps):
        _unpack(y, lay, Ib, X[0], Q[0], RR[0], V[0], LL[0], E[0], ED[0])
        for i in range(10):
            lam_w[i] = lam[i]
        hp, i0, ip, b = h_prev, cg, cp, 0
        ok = True
        step_iterations = 0
        for j in range(n_sub):
            q = step_set[k] * n_sub + j
            hs = hs_sets[q]
            if hp != 0.0:      # predictor: the force and the rows extrapolated linearly in time
                ratio = hs / hp
                for i in range(5):
                    la, lb = lam_w[i], lam_w[5 + i]
                    lam_w[i], lam_w[5 + i] = lb, lb + ratio * (lb - la)
                ig = _spare(cg, cp, i0, ip, -1)
                Gi, Ga, Gb = Gs[ig], Gs[i0], Gs[ip]
                for i in range(5):
                    for c in range(ncol):
                        Gi[i, c] = Ga[i, c] + ratio * (Ga[i, c] - Gb[i, c])
                sa = ig
            else:
                ig = i0
                sa = _spare(cg, cp, i0, -1, -1)
            ip = i0
            sb = _spare(cg, cp, i0, sa, -1)
            ok, i_end, it = _step(hs, W_sets[q], m, Ib_inv, rc, tol, lim,
                                  X[b], RR[b], Q[b], V[b], LL[b], E[b], ED[b],
                                  Gs, i0, ig, sa, sb, lam_w,
                                  X[1 - b], RR[1 - b], Q[1 - b], V[1 - b], LL[1 - b], om, E[1 - b], ED[1 - b],
                                  F, r, wk, mw)
            step_iterations += it
            if not ok:
                break
            hp, i0, b = hs, i_end, 1 - b
        if not ok:
            code = NEWTON
            break
        _pack(X[b], Q[b], RR[b], V[b], LL[b], om, E[b], ED[b], F, r, Ib_inv, lay, y_new)
        finite = True
        for i in range(y_new.size):
            finite = finite and math.isfinite(y_new[i])
        if not finite:
            code = NON_FINITE
            break
        if not _on_plate(y_new, lay, yr, length_x, length_y):
            code = LEFT_PLATE
            break
        # Commit the step.
        y[:] = y_new
        for i in range(10):
            lam[i] = lam_w[i]
        h_prev, cg, cp = hp, i0, ip
        iterations += step_iterations
        done += 1
        if done % record_every == 0:
            out[rows] = y
            rows += 1
    G_out[:] = Gs[cg]
    Gp_out[:] = Gs[cp]
    return done, rows, code, iterations, h_prev
