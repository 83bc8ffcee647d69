"""The step of trig / trig4 / trig6, written once in the numba-compilable subset of numpy.

The physics of :mod:`tricontact.sim.integrators.trig_core`'s module docstring (paper Eq. 15-17 and 25-28): the
body's point evaluation (:func:`_shapes_at`, one branch per body kind: the analytic plate's sine tables, nodal
BFS modes, the truss), the feet-on-surface rows (:func:`_rows`; the truss's material points :func:`_material`),
the applied forces (:func:`_drive_force`, :func:`_base_force`, the load), one step's Newton iteration with its
closed-form updates (:func:`_step`), the work along a step (:func:`_substep_work`) and a batch of steps with its
predictor and checks (:func:`_advance`).  :meth:`tricontact.sim.integrators.trig.ConstrainedTrig.advance_many`
gathers the constants (:class:`Body` and arrays) once per solver and calls :func:`_advance`.  The weights of each
substep length (the phi-functions, ``trig_core._Weights``) and the step ends are computed in Python and passed in.

Compiled with ``cache=True`` (numba caches per file, in ``sim/integrators/__pycache__``; ``NUMBA_CACHE_DIR``
moves it), ``nogil`` (a batch releases the GIL), ``error_model="numpy"`` (a zero pivot or a square root of a
negative number gives inf / nan, which Newton's finiteness check turns into a clean failure).  No ``fastmath``.
The same functions run uncompiled: under ``NUMBA_DISABLE_JIT=1`` (debugging), without numba, and as the web UI's
plain copy while the compiled kernel loads (:func:`tricontact.sim.integrators.trig._plain_kernel`, ``PLAIN``).
Tolerances and iteration limits are passed in (``tol``, ``lim``), not read as globals: numba freezes a global at
compile time and its cache is keyed on this file alone.  The module imports nothing of the project.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

try:
    import numba
except ImportError as exc:          # numba (a dependency) is missing or broken: the functions run as plain Python
    numba = None
    IMPORT_ERROR: str | None = str(exc)
else:
    IMPORT_ERROR = None

#: numba imports (else the functions below stay plain Python).
AVAILABLE: bool = numba is not None


def _jit(fn):
    """``numba.njit`` with the module's options (module docstring); identity without numba."""
    if numba is None or globals().get("PLAIN"):        # the uncompiled copy (trig._plain_kernel)
        return fn
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)


#: The body and cart constants of the step (:func:`_rows`, :func:`_shapes_at`), built once per solver: the feet
#: ``s`` (3, 3) m in b2 from the mass centre, the rails' ``yr`` m; the analytic plate's harmonics ``hx`` (I,),
#: ``hy`` (K,) 1/m, mode -> harmonic ``ii``, ``kk`` (NM,), wavenumbers ``kx``, ``ky`` (NM,) 1/m; the modes' scale
#: ``amp`` (NM,) (amplitude and filter); work ``tab``; the kind (:data:`KIND_SINES` ...); the nodal grid ``xs``,
#: ``ys``, ``cell``, ``elements``, ``dofs`` (N, 4, NM); the truss's ``tb`` (NM, 6), ``fam`` (NM,), ``geo`` (2,);
#: the material solves of the rows and of the work (``mat``, ``mat_w``, :func:`_material`); a flexible cart's
#: shapes at the feet ``cps`` (3, 3, NM) in b2.  Placeholders of size 1 where the kind has none.
Body = namedtuple("Body", ("s", "yr", "hx", "hy", "ii", "kk", "kx", "ky", "amp", "tab", "kind", "xs", "ys", "cell",
                           "elements", "dofs", "tb", "fam", "geo", "mat", "mat_w", "cps"))

#: Why :func:`_advance` stopped: index into :data:`REASONS` (``advance_many``'s reason strings).
OK, NEWTON, NON_FINITE, LEFT_PLATE = 0, 1, 2, 3
REASONS = ("", "newton", "non-finite", "left plate")
#: Rows of a weight set (7, NM), :class:`tricontact.sim.integrators.trig_core._Weights`' attributes in this order.
WEIGHT_NAMES = ("cos", "msin", "sin_over", "qa", "qb", "pa", "pb", "cos_d")
#: The flat state's blocks in the offset vector ``lay`` (:meth:`tricontact.sim.core.state.InertialLayout.slices`).
LAYOUT = ("x", "quat", "eta", "v", "omega", "eta_dot", "xi", "xi_dot")
_X, _QUAT, _ETA, _V, _OMEGA, _ETA_DOT, _XI, _XI_DOT = range(8)
#: Entries of the float tolerance vector ``tol`` and the integer limit vector ``lim`` (then 1 in planar contact,
#: whose rail rows are zero and whose rail multipliers identity rows,
#: ``tricontact.sim.integrators.trig_core.RAIL_ROWS``; and 1 with a prescribed drive, whose row :data:`_DRIVE_ROW`
#: is otherwise an identity row; then the number of a flexible cart's modes, the last of the NM, whose shapes at the
#: feet ``cps`` (3, 3, NM) in b2 move the feet: ``TrigCore.foot_modes``, 0 for the rigid cart).
_POS, _VEL, _SLOW, _ROT_TOL, _ROT_MAX, _MAT_TOL, _DRIVE_TOL = 0, 1, 2, 3, 4, 5, 6
_NEWTON_MAX, _ROT_ITER, _MAT_ITER, _PLANAR, _PRESCRIBED, _CART = 0, 1, 2, 3, 4, 5
#: The body kinds of :func:`_rows`: the analytic plate's sine tables, nodal BFS modes (FE, file), and
#: the truss (modes with in-plane components: material points, every row with a modal part).
KIND_SINES, KIND_NODAL, KIND_TRUSS = 0, 1, 2
#: Entries of the drive's constant vector ``ctl``: the PD drive on (1.0) or off, and the controller's feed-forward
#: mass (kg), gains kp (N/m), kd (N s/m) and saturation (N) (:class:`tricontact.sim.bodies.drive.Controller`); the
#: ``[load]`` on (its constant force the ``load`` argument).  (A prescribed drive is ``lim[_PRESCRIBED]``.)
_CTL_ON, _CTL_FFM, _CTL_KP, _CTL_KD, _CTL_MAX, _CTL_LOAD = 0, 1, 2, 3, 4, 5
#: Its length.
CTL_SIZE = 6
#: Entries of the moving base's law vector ``bl`` (:class:`tricontact.sim.bodies.base_motion.BaseMotion`): on (1.0)
#: or off, rotates, translates, the axis n (3), the centre c (3, m), rate (rad/s) and angular acceleration
#: (rad/s^2), the direction d (3), the law (1.0 sinusoid, 0.0 constant acceleration), velocity (m/s),
#: acceleration (m/s^2), amplitude (m), frequency (Hz).
(_BL_ON, _BL_ROT, _BL_TRANS, _BL_N, _BL_C, _BL_RATE, _BL_ACC, _BL_D, _BL_SIN, _BL_VEL, _BL_TACC, _BL_AMP,
 _BL_FREQ) = 0, 1, 2, 3, 6, 9, 10, 11, 14, 15, 16, 17, 18
#: Its length.
BASE_LAW_SIZE = 19
#: Rows of the base state ``bs`` (5, 3) of :func:`_base_state`: a0, omega, alpha, v0 (b1 components), scratch.
_BS_A0, _BS_OM, _BS_AL, _BS_V0, _BS_TMP = 0, 1, 2, 3, 4
#: Entries of a truss mode's row of ``tb`` (NM, 6) (:func:`tricontact.sim.bodies.truss.kernel_table`): the
#: beam wavenumber b (1/m), sigma, the numerator and denominator of ``A e^z = N e^(z - bL) / D``, b L,
#: and the mass normalisation; a torsion mode's: k (1/m), 0, 0, 0, 0, its normalisation.
_TB_B, _TB_SIGMA, _TB_NUM, _TB_DEN, _TB_BL, _TB_NORM = 0, 1, 2, 3, 4, 5
#: Buffers of G (nr, 6 + NM) in the pool of :func:`_advance`: at most five are in use at once
#: (the committed end rows and their predecessor, a substep's start rows and its
#: predecessor, the predicted guess), and Newton needs one more than the guess.
_G_POOL = 6
#: The five rows' order (:data:`tricontact.sim.observables.channel_blocks.ROW_FOOT`): rails A.y, B.y (feet 0, 1; no modal
#: part on a transverse body), then the surface rows A.z, B.z, C.z (row 2 + k on foot k); a prescribed drive's
#: row on foot A follows (:data:`_DRIVE_ROW`; no modal part on a transverse body).
_SURFACE = 2
_DRIVE_ROW = 5
#: The rows the kernel always carries: the five and the prescribed drive's, an identity row (``g = 0``, ``G = 0``,
#: ``J[i, i] = 1``, its multipliers 0) without one, as planar contact's rail rows are.  A constant: loops with a trip
#: count known to the compiler are faster than over ``G.shape[0]`` (docs/speed.md); :func:`_advance` maps the
#: solver's five rows and multipliers in and out.
_NR = 6


@_jit
def _row_foot(row):
    """The foot (0, 1, 2 = A, B, C) of a row: rails A, B; surfaces A, B, C; the drive's A."""
    if row < _SURFACE:
        return row
    if row < _DRIVE_ROW:
        return row - _SURFACE
    return 0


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
def _truss_point(x, y, k, tb, fam, geo, U, UX, UY):
    """``tricontact.sim.bodies.truss.CantileverTruss.evaluate`` at the rail-face point (x, y) m into point k of
    ``U``, ``UX``, ``UY`` (K, 3, NM): the mode displacements (per component, mode) and their x- and y-derivatives,
    as the basis gives them (the filter's ``amp`` not applied).  ``tb`` (NM, 6) the modes' constants
    (:data:`_TB_B` ...), ``fam`` (NM,) 0 bending z, 1 bending y, 2 torsion (the module's ``FAMILIES``), ``geo``
    (2,) the face's half width and the axis depth d, m."""
    half, d = geo[0], geo[1]
    Y = y - half
    for n in range(fam.size):
        b, norm = tb[n, _TB_B], tb[n, _TB_NORM]
        z = b * x
        c, sn = math.cos(z), math.sin(z)
        if fam[n] == 2:                     # T_n = sin(k x) (cantilever_shape's torsion rows)
            f, f1, f2 = norm * sn, norm * b * c, -norm * b * b * sn
        else:                               # cantilever_shape, without cancellation
            sigma = tb[n, _TB_SIGMA]
            aez = tb[n, _TB_NUM] * math.exp(z - tb[n, _TB_BL]) / tb[n, _TB_DEN]
            bez = 0.5 * (1.0 + sigma) * math.exp(-z)
            f = norm * (aez + bez - c + sigma * sn)
            f1 = norm * (b * (aez - bez + sn + sigma * c))
            f2 = norm * (b * b * (aez + bez + c - sigma * sn))
        for i in range(3):
            U[k, i, n] = 0.0
            UX[k, i, n] = 0.0
            UY[k, i, n] = 0.0
        if fam[n] == 0:                     # bending z: u = (-d w', 0, w)
            U[k, 0, n], U[k, 2, n] = -d * f1, f
            UX[k, 0, n], UX[k, 2, n] = -d * f2, f1
        elif fam[n] == 1:                   # bending y: u = (-Y v', v, 0)
            U[k, 0, n], U[k, 1, n] = -Y * f1, f
            UX[k, 0, n], UX[k, 1, n] = -Y * f2, f1
            UY[k, 0, n] = -f1
        else:                               # torsion: u = (0, -d theta, Y theta)
            U[k, 1, n], U[k, 2, n] = -d * f, Y * f
            UX[k, 1, n], UX[k, 2, n] = -d * f1, Y * f1
            UY[k, 2, n] = f


@_jit
def _truss_sample(P, tb, fam, geo, U, UX, UY):
    """:func:`_truss_point` at the three rail-face points ``P`` (3, 2) m."""
    for k in range(3):
        _truss_point(P[k, 0], P[k, 1], k, tb, fam, geo, U, UX, UY)


@_jit
def _sines_points(P, n_points, tab, hx, hy, ii, kk, kx, ky, U, UX, UY):
    """The analytic plate's modes ``sin(kx x) sin(ky y)`` (per unit amplitude: the amplitude is in ``Body.amp``)
    at the points ``P[:n_points]`` (K, 2) m into ``U``, ``UX``, ``UY`` (K, 3, NM), the z component (u = psi e3: the
    in-plane ones stay as allocated, zero); the harmonics ``hx``, ``hy`` (1/m) once per point in ``tab[:, 0]``,
    gathered per mode by ``ii``, ``kk``; ``kx``, ``ky`` (NM,) the modes' wavenumbers, 1/m."""
    for k in range(n_points):
        for j in range(hx.size):
            tab[0, 0, j], tab[1, 0, j] = math.sin(P[k, 0] * hx[j]), math.cos(P[k, 0] * hx[j])
        for j in range(hy.size):
            tab[2, 0, j], tab[3, 0, j] = math.sin(P[k, 1] * hy[j]), math.cos(P[k, 1] * hy[j])
        for n in range(ii.size):
            i, j = ii[n], kk[n]
            sx, cx, sy, cy = tab[0, 0, i], tab[1, 0, i], tab[2, 0, j], tab[3, 0, j]
            U[k, 2, n], UX[k, 2, n], UY[k, 2, n] = sx * sy, kx[n] * (cx * sy), ky[n] * (sx * cy)


@_jit
def _nodal_points(P, n_points, xs, ys, cell, elements, dofs, hv, U, UX, UY):
    """Nodal BFS modes (an FE plate, a mode file: ``tricontact.sim.bodies.fe_plate.NodalPlateModes.evaluate``) at the
    points ``P[:n_points]`` (K, 2) m into ``U``, ``UX``, ``UY`` (K, 3, NM), the z component (the in-plane ones stay
    as allocated, zero): the element of the tensor grid ``xs`` (NX,), ``ys`` (NY,) holding each point (``cell`` ->
    element, ``elements`` (E, 4) its corners counter-clockwise from the lower left), the Hermite products of the
    local coordinates and the nodal modes ``dofs`` (N, 4, NM) (w, w_x, w_y, w_xy per node); ``hv`` (4, 4) work."""
    for k in range(n_points):
        x, y = P[k, 0], P[k, 1]
        i = min(max(np.searchsorted(xs, x, side="right") - 1, 0), xs.size - 2)
        j = min(max(np.searchsorted(ys, y, side="right") - 1, 0), ys.size - 2)
        hx, hy = xs[i + 1] - xs[i], ys[j + 1] - ys[j]
        _hermite((x - xs[i]) / hx, hx, hv[0], hv[1])
        _hermite((y - ys[j]) / hy, hy, hv[2], hv[3])
        e = cell[i, j]
        for n in range(dofs.shape[2]):
            U[k, 2, n] = UX[k, 2, n] = UY[k, 2, n] = 0.0
        for c in range(4):                      # corners (0,0), (1,0), (1,1), (0,1)
            cx = 1 if (c == 1 or c == 2) else 0
            cy = 1 if c >= 2 else 0
            node = elements[e, c]
            for q in range(4):                  # dofs w, w_x, w_y, w_xy
                ax, ay = 2 * cx + (q & 1), 2 * cy + (q >> 1)
                nv, nx_, ny_ = hv[0, ax] * hv[2, ay], hv[1, ax] * hv[2, ay], hv[0, ax] * hv[3, ay]
                for n in range(dofs.shape[2]):
                    dn = dofs[node, q, n]
                    U[k, 2, n] += nv * dn
                    UX[k, 2, n] += nx_ * dn
                    UY[k, 2, n] += ny_ * dn


@_jit
def _shapes_at(body, P, n_points, U, UX, UY):
    """The body's point evaluation, chosen by ``body.kind`` (:data:`KIND_SINES`, :data:`KIND_NODAL`,
    :data:`KIND_TRUSS`): the mode shapes and their x- and y-slopes at the material points ``P[:n_points]`` (K, 2) m
    into ``U``, ``UX``, ``UY`` (K, 3, NM), per unit of ``body.amp``.  A new body kind adds one branch here."""
    if body.kind == KIND_SINES:
        _sines_points(P, n_points, body.tab, body.hx, body.hy, body.ii, body.kk, body.kx, body.ky, U, UX, UY)
    elif body.kind == KIND_NODAL:
        _nodal_points(P, n_points, body.xs, body.ys, body.cell, body.elements, body.dofs, body.tab[0], U, UX, UY)
    else:
        for k in range(n_points):
            _truss_point(P[k, 0], P[k, 1], k, body.tb, body.fam, body.geo, U, UX, UY)


@_jit
def _solve2(A, k, b0, b1, transposed):
    """``A_k^-1 (b0, b1)``, or ``A_k^-T (b0, b1)``, of foot k's in-plane tangents ``A`` (3, 2, 2) (Cramer's rule)."""
    a00, a11 = A[k, 0, 0], A[k, 1, 1]
    a01, a10 = (A[k, 1, 0], A[k, 0, 1]) if transposed else (A[k, 0, 1], A[k, 1, 0])
    det = a00 * a11 - a01 * a10
    return (a11 * b0 - a01 * b1) / det, (a00 * b1 - a10 * b0) / det


@_jit
def _material(F, eta, amp, tb, fam, geo, tol, lim, mat):
    """The feet's material points ``P`` (3, 2) m solving ``P + u_xy(P) eta = F_xy``
    (Newton from the last solve moved with the feet, or from F_xy), with the modes at P and the
    in-plane tangents ``A = I + [u_x eta, u_y eta]_xy`` (3, 2, 2), into the work tuple ``mat`` =
    ``(P, F_last (3, 3), eta_last (NM,), has_last (1,), A, U, UX, UY, ae (NM,), res (3, 2))``; the same
    feet and modes as the last call keep its result."""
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
        ae[n] = amp[n] * eta[n]
    for _ in range(lim[_MAT_ITER]):
        _truss_sample(P, tb, fam, geo, U, UX, UY)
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
        if big <= tol[_MAT_TOL]:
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
def _truss_rows(F, eta, yr, amp, tb, fam, geo, tol, lim, mat, g, G):
    """The truss's rows (trig_core's module docstring, bodies with in-plane mode components): the values ``g`` (nr,) and their foot directions and modal parts
    (``G[:, :3]``, ``G[:, 6:]``; the levers' columns are :func:`_rows`' own) from the material points
    (:func:`_material`): rail ``d = (A^-T e_y, 0)``, surface ``d = (-A^-T (w_x, w_y), 1)``, modal part
    ``-d . U(P)`` with the filter's ``amp``."""
    _material(F, eta, amp, tb, fam, geo, tol, lim, mat)
    P, A, U, UX, UY, ae = mat[0], mat[4], mat[5], mat[6], mat[7], mat[8]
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
            g[k] = P[k, 1] - yr
            G[k, 0], G[k, 1] = _solve2(A, k, 0.0, 1.0, True)
            G[k, 2] = 0.0
    if lim[_PRESCRIBED]:                        # a prescribed drive: xi1 = P_A.x, d = (A^-T e_x, 0)
        g[_DRIVE_ROW] = P[0, 0]
        G[_DRIVE_ROW, 0], G[_DRIVE_ROW, 1] = _solve2(A, 0, 1.0, 0.0, True)
    else:                                       # none: an identity row
        g[_DRIVE_ROW] = G[_DRIVE_ROW, 0] = G[_DRIVE_ROW, 1] = 0.0
    G[_DRIVE_ROW, 2] = 0.0
    for row in range(_NR):
        k = _row_foot(row)
        d0, d1, d2 = G[row, 0], G[row, 1], G[row, 2]
        for n in range(nm):
            G[row, 6 + n] = -(d0 * (amp[n] * U[k, 0, n]) + d1 * (amp[n] * U[k, 1, n]) + d2 * (amp[n] * U[k, 2, n]))


@_jit
def _foot_rates(v, om, r, eta_dot, amp, mat, k):
    """The material rate ``P_dot`` of foot k, ``A^-1 (F_dot_xy - u_xy(P) eta_dot)`` with ``F_dot = v + om x
    r_k``, from the last :func:`_material` solve: (x, y) m/s."""
    A, U = mat[4], mat[5]
    b0 = v[0] + (om[1] * r[k, 2] - om[2] * r[k, 1])
    b1 = v[1] + (om[2] * r[k, 0] - om[0] * r[k, 2])
    for n in range(eta_dot.size):
        ad = amp[n] * eta_dot[n]
        b0 -= U[k, 0, n] * ad
        b1 -= U[k, 1, n] * ad
    return _solve2(A, k, b0, b1, False)


@_jit
def _drive_force(ref, ctl, x, R, v, om, eta, eta_dot, body, mat, tol, lim, r, F, out):
    """The MT drive's generalised force ``out`` (6 + NM,) at a state (``om`` the
    space-frame angular velocity), ``Phi_A^T (F t_hat)``: the controller's force (``ctl``, saturated) of
    ``s = xi1`` and its rate against the reference ``ref`` (3,) (s, v, a of the profile's piece) along the
    deformed rail's unit tangent ``t_x`` at A1, on the cart at foot A and, reacting, on the body.  On the truss
    A1 is foot A's material point (:func:`_material`, into ``mat``); on a transverse body ``(F_A.x, y_r)``,
    evaluated by :func:`_shapes_at` into point 0 of ``mat``'s shapes.  ``r``, ``F`` (3, 3) scratch: the levers
    and feet of this state."""
    amp = body.amp
    for k in range(3):
        for i in range(3):
            r[k, i] = body.s[k, 0] * R[i, 0] + body.s[k, 1] * R[i, 1] + body.s[k, 2] * R[i, 2]
            F[k, i] = x[i] + r[k, i]
    P, A, U, UX, UY, ae = mat[0], mat[4], mat[5], mat[6], mat[7], mat[8]
    if body.kind == KIND_TRUSS:
        _material(F, eta, amp, body.tb, body.fam, body.geo, tol, lim, mat)
    else:                                       # u_xy = 0: A1 = (F_A.x, y_r), A = I
        P[0, 0], P[0, 1] = F[0, 0], body.yr
        _shapes_at(body, P, 1, U, UX, UY)
        A[0, 0, 0], A[0, 0, 1], A[0, 1, 0], A[0, 1, 1] = 1.0, 0.0, 0.0, 1.0
        for n in range(eta.size):
            ae[n] = amp[n] * eta[n]
    rate = _foot_rates(v, om, r, eta_dot, amp, mat, 0)[0]
    force = ctl[_CTL_FFM] * ref[2] + ctl[_CTL_KP] * (ref[0] - P[0, 0]) + ctl[_CTL_KD] * (ref[1] - rate)
    force = min(max(force, -ctl[_CTL_MAX]), ctl[_CTL_MAX])
    t0, t1, t2 = 1.0, 0.0, 0.0
    for n in range(eta.size):
        t0 += UX[0, 0, n] * ae[n]
        t1 += UX[0, 1, n] * ae[n]
        t2 += UX[0, 2, n] * ae[n]
    scale = force / math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    f0, f1, f2 = t0 * scale, t1 * scale, t2 * scale
    out[0], out[1], out[2] = f0, f1, f2
    out[3] = r[0, 1] * f2 - r[0, 2] * f1
    out[4] = r[0, 2] * f0 - r[0, 0] * f2
    out[5] = r[0, 0] * f1 - r[0, 1] * f0
    for n in range(eta.size):
        out[6 + n] = -(amp[n] * U[0, 0, n] * f0 + amp[n] * U[0, 1, n] * f1 + amp[n] * U[0, 2, n] * f2)


@_jit
def _cross_add(a, b, scale, out):
    """``out += scale (a x b)`` (3,)."""
    out[0] += scale * (a[1] * b[2] - a[2] * b[1])
    out[1] += scale * (a[2] * b[0] - a[0] * b[2])
    out[2] += scale * (a[0] * b[1] - a[1] * b[0])


@_jit
def _base_state(bl, t, bs):
    """``BaseMotion.at``: the base's ``a0``, ``omega``, ``alpha`` and ``v0`` (b1 components) at time t (s) in
    the rows of ``bs`` (5, 3) (:data:`_BS_A0` ...) from the law ``bl`` (:data:`_BL_ON` ...)."""
    th = rate = acc = 0.0
    if bl[_BL_ROT] > 0.0:
        acc = bl[_BL_ACC]
        th, rate = bl[_BL_RATE] * t + 0.5 * acc * t * t, bl[_BL_RATE] + acc * t
    sd = sdd = 0.0
    if bl[_BL_TRANS] > 0.0:
        if bl[_BL_SIN] > 0.0:
            w = 2.0 * np.pi * bl[_BL_FREQ]
            sn, cs = math.sin(w * t), math.cos(w * t)
            sd, sdd = bl[_BL_AMP] * w * cs, -bl[_BL_AMP] * w * w * sn
        else:
            sd, sdd = bl[_BL_VEL] + bl[_BL_TACC] * t, bl[_BL_TACC]
    n0, n1, n2 = bl[_BL_N], bl[_BL_N + 1], bl[_BL_N + 2]
    st, ct = math.sin(th), 1.0 - math.cos(th)
    # C0 = I + sin(th) K + (1 - cos th) K K, K = skew(n); d in b1 = C0^T d
    K = ((0.0, -n2, n1), (n2, 0.0, -n0), (-n1, n0, 0.0))
    a0, om, al, v0, tmp = bs[_BS_A0], bs[_BS_OM], bs[_BS_AL], bs[_BS_V0], bs[_BS_TMP]
    for j in range(3):
        dj = 0.0
        for i in range(3):
            kk = K[i][0] * K[0][j] + K[i][1] * K[1][j] + K[i][2] * K[2][j]
            c0 = (1.0 if i == j else 0.0) + st * K[i][j] + ct * kk
            dj += c0 * bl[_BL_D + i]
        tmp[j] = dj
    c = bl[_BL_C:_BL_C + 3]
    for i in range(3):
        om[i] = rate * bl[_BL_N + i]
        al[i] = acc * bl[_BL_N + i]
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
def _applied_force(drive, base, ref, ctl, bc, load, t, x, R, v, om, eta, eta_dot, body, mat, tol, lim, r, F, m, out):
    """``out`` (6 + NM,): the applied generalised forces of a state at time t (s), ``om`` the space-frame (relative)
    angular velocity: the drive's (:func:`_drive_force`, with ``drive``; ``mat`` its material solve, ``r``, ``F``
    its scratch), the moving base's (:func:`_base_force`, with ``base``) and the constant ``load`` (6 + NM,)
    (with ``ctl[_CTL_LOAD]``)."""
    if drive:
        _drive_force(ref, ctl, x, R, v, om, eta, eta_dot, body, mat, tol, lim, r, F, out)
    else:
        out[:] = 0.0
    if base:
        _base_force(bc, t, x, R, v, om, eta, eta_dot, m, out)
    if ctl[_CTL_LOAD] > 0.0:
        for c in range(out.size):
            out[c] += load[c]


@_jit
def _base_force(bc, t, x, R, v, om_rel, eta, eta_dot, m, out):
    """``out`` (6 + NM,) += the moving base's fictitious generalised force at a state
    at time t (s) (``om_rel`` the space-frame relative angular velocity): the cart's ``-m (a0 + alpha x x +
    omega x (omega x x) + 2 omega x v)``, the torque ``-(I (alpha + omega x w) + W x I W - w x I w)``, the
    modes' ``-f`` of ``PlateInertia.modal_inertial_force``.  ``bc = (bl, A, E, K, kmask, Ib, bs, I3, ...)``: the
    law, the plate's invariants (A (3, NM), E (3, 3, NM), K (3, 3, NM, NM) and the (3, 3) blocks of K that
    are not zero), the cart's body inertia, scratch (5, 3) and (4, 3, 3) (the base state, then B and
    omega~ in I3[2], I3[3]); the rest :func:`_base_power`'s."""
    bl, A, Ebl, Kbl, kmask, Ib, bs, I3 = bc[0], bc[1], bc[2], bc[3], bc[4], bc[5], bc[6], bc[7]
    _base_state(bl, t, bs)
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
    Is, T, B, Wx = I3[0], I3[1], I3[2], I3[3]
    _mat3(R, Ib, T)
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
def _base_power(bc, t, x, R, v, om_rel, eta, eta_dot, f, damping, m):
    """The power (W) of the base's reactions ``v0 . F + omega . G`` at a state at time
    t (s) moved by the generalised force ``f`` (6 + NM,).  From ``bc`` (:func:`_base_force`) besides: ``pv``
    (5, 3) the plate's mass (kg, row 0), first (row 1) and second moments (rows 2-4), ``omega2`` (NM,) and the
    scratch ``bw = (fb (6 + NM,), eta_ddot (NM,), (3, 3, 3), (4, 3))``."""
    pv, omega2, bw = bc[8], bc[9], bc[10]
    fbase, edd, M3, V4 = bw
    fbase[:] = 0.0
    _base_force(bc, t, x, R, v, om_rel, eta, eta_dot, m, fbase)   # also leaves the base state, B and omega~ in bc
    A, Ebl, Kbl, kmask, bs, I3 = bc[1], bc[2], bc[3], bc[4], bc[6], bc[7]
    a0, om, v0 = bs[_BS_A0], bs[_BS_OM], bs[_BS_V0]
    B, Wx = I3[2], I3[3]
    nm = eta.size
    for n in range(nm):
        edd[n] = -omega2[n] * eta[n] + f[6 + n]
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


@_jit
def _substep_work(h, t0, piece, ctl, damping, tq, wq, Wq, x, R, v, L, eta, eta_dot, fa, fb, fpa, fpb, wbar, m,
                  Ib_inv, rc, tol, lim, ww, bc, out):
    """``out`` (4,) += the drive's work (the PD drive's at the state, a prescribed drive's
    from its row's force ``fpa -> fpb`` (6 + NM,) linear in the step), the damping's dissipation and the base's
    work (J, :func:`_base_power`; ``bc`` its constants and scratch; the load's, ``out[3]``, is
    :func:`_advance`'s) over the converged step of length h from time ``t0`` (s): the powers at the nodes ``tq`` (Q,) s of the rule
    ``wq`` (Q,) s (zero weights pad it), along the step's own motion (the modes by their weights
    ``Wq`` (Q, 8, NM) of length tau under the linear force ``fa -> fb``, the cart's translation and angular
    momentum under it, its rotation ``exp(tau [wbar]) R``).  ``ww`` work arrays (:func:`_advance`)."""
    s, amp, tb, fam, geo, matw = rc[0], rc[8], rc[16], rc[17], rc[18], rc[20]
    e_n, d_n, f, fd, vec, mats, dF = ww
    xq, vq, Lq, om, ref = vec[0], vec[1], vec[2], vec[3], vec[4]
    E, Rq, dr, tmp = mats[0], mats[1], mats[2], mats[3]
    nm, ncol = eta.size, fa.size
    drive = ctl[_CTL_ON] > 0.0
    prescribed = lim[_PRESCRIBED] > 0
    base = bc[0][_BL_ON] > 0.0
    for i in range(tq.size):
        w = wq[i]
        if w == 0.0:
            continue
        tau = tq[i]
        W = Wq[i]
        for c in range(ncol):
            f[c] = fa[c] + (fb[c] - fa[c]) / h * tau
        for n in range(nm):
            d_n[n] = W[1, n] * eta[n] + W[7, n] * eta_dot[n] + W[5, n] * fa[6 + n] + W[6, n] * f[6 + n]
        for n in range(nm):
            out[1] += w * (damping[n] * (d_n[n] * d_n[n]))
        if not (drive or base or prescribed):
            continue
        for n in range(nm):
            e_n[n] = W[0, n] * eta[n] + W[2, n] * eta_dot[n] + W[3, n] * fa[6 + n] + W[4, n] * f[6 + n]
        for k in range(3):
            dfk = (fb[k] - fa[k]) / h
            xq[k] = x[k] + tau * v[k] + (0.5 * tau * tau) * fa[k] / m + (tau * tau * tau / 6.0) * dfk / m
            vq[k] = v[k] + tau * fa[k] / m + (0.5 * tau * tau) * dfk / m
            Lq[k] = L[k] + tau * fa[3 + k] + (0.5 * tau * tau) * ((fb[3 + k] - fa[3 + k]) / h)
        _rotation(tau * wbar[0], tau * wbar[1], tau * wbar[2], math.inf, E)       # (the step's turn: no guard)
        _mat3(E, R, Rq)
        _body_to_space(Rq, Ib_inv, Lq, tmp[:2], om)
        if drive:
            _reference(piece, t0 + tau, ref)
            _drive_force(ref, ctl, xq, Rq, vq, om, e_n, d_n, rc, matw, tol, lim, dr, dF, fd)
            p = fd[0] * vq[0] + fd[1] * vq[1] + fd[2] * vq[2] + fd[3] * om[0] + fd[4] * om[1] + fd[5] * om[2]
            for n in range(nm):
                p += fd[6 + n] * d_n[n]
            out[0] += w * p
        if prescribed:                          # the row's force at tau on the velocities
            frac = tau / h
            p = 0.0
            for c in range(3):
                p += ((fpa[c] + (fpb[c] - fpa[c]) * frac) * vq[c]
                      + (fpa[3 + c] + (fpb[3 + c] - fpa[3 + c]) * frac) * om[c])
            for n in range(nm):
                p += (fpa[6 + n] + (fpb[6 + n] - fpa[6 + n]) * frac) * d_n[n]
            out[0] += w * p
        if base:
            out[2] += w * _base_power(bc, t0 + tau, xq, Rq, vq, om, e_n, d_n, f, damping, m)


@_jit
def _rows(x, R, eta, body, tol, lim, g, G, r, F):
    """The feet-on-surface rows (paper Eq. 15-17 as five holonomic rows): the constraint values ``g`` (nr,) m,
    their gradient ``G`` (nr, 6 + NM) on ``[v, omega_space, eta_dot]``, the feet's levers ``r`` (3, 3) and the feet
    ``F`` (3, 3), m, of the configuration ``x`` (3,) m, ``R`` (3, 3), ``eta`` (NM,).

    Rows A.y, B.y, A.z, B.z, C.z (and a prescribed drive's xi1, :data:`_DRIVE_ROW`); per row ``[d, r_k x d,
    -psi_k]`` with ``d = e_y`` (rails), the normal ``(-w_x, -w_y, 1)``, ``w = psi . eta``, or e_x (the drive's);
    the shapes from the body's point evaluation (:func:`_shapes_at`) at the feet, on the truss at their material
    points (:func:`_truss_rows`).  A flexible cart in its mean axes (``lim[_CART]`` modes, the last, shapes
    ``body.cps`` (3, 3, NM) at the feet in b2): the feet ``s_k + Psi_k eta`` and every row's modal part
    ``d . R Psi_k`` in its columns.
    """
    s, yr, amp, kind, mat, cps = body.s, body.yr, body.amp, body.kind, body.mat, body.cps
    nm = eta.size
    nc = lim[_CART]
    for k in range(3):                          # r_k = R s_k (s_k + Psi_k eta), F_k = x + r_k
        s0, s1, s2 = s[k, 0], s[k, 1], s[k, 2]
        for n in range(nm - nc, nm):
            s0 += cps[k, 0, n] * eta[n]
            s1 += cps[k, 1, n] * eta[n]
            s2 += cps[k, 2, n] * eta[n]
        for i in range(3):
            r[k, i] = s0 * R[i, 0] + s1 * R[i, 1] + s2 * R[i, 2]
            F[k, i] = x[i] + r[k, i]
    if kind == KIND_TRUSS:
        _truss_rows(F, eta, yr, amp, body.tb, body.fam, body.geo, tol, lim, mat, g, G)
    else:                                       # u = psi e3: w, w_x, w_y at foot k; its row's modal part -psi_k
        U, UX, UY = mat[5], mat[6], mat[7]
        _shapes_at(body, F, 3, U, UX, UY)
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
    rail = 0.0 if lim[_PLANAR] else 1.0         # planar contact: zero rail rows
    for row in range(_SURFACE if kind != KIND_TRUSS else 0):     # the rails: y of feet A, B; direction e_y
        g[row] = rail * (F[row, 1] - yr)
        G[row, 0], G[row, 1], G[row, 2] = 0.0, rail, 0.0
        for n in range(nm):
            G[row, 6 + n] = 0.0
    if kind != KIND_TRUSS:                      # a prescribed drive: xi1 = F_A.x, direction e_x (or an identity row)
        on = 1.0 if lim[_PRESCRIBED] else 0.0
        g[_DRIVE_ROW] = on * F[0, 0]
        G[_DRIVE_ROW, 0], G[_DRIVE_ROW, 1], G[_DRIVE_ROW, 2] = on, 0.0, 0.0
        for n in range(nm):
            G[_DRIVE_ROW, 6 + n] = 0.0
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


# ---------------------------------------------------------------------------- one step
@_jit
def _step(h, W, m, Ib_inv, rc, tol, lim, ref, ctl, bt, bc, load,
          x, R, quat, v, L, eta, eta_dot,
          Gs, i0, i1, sa, sb, lam,
          x1, R1, quat1, v1, L1, om1, e1, ed1, F1, r1, wk, mw):
    """One step of length h (s, may be negative) from ``(x, R, quat, v, L,
    eta, eta_dot)`` on the constraints with rows ``Gs[i0]``.

    ``W`` (8, NM) the step's weights (:data:`WEIGHT_NAMES`); ``rc`` the plate and cart
    constants of :func:`_rows` (a tuple); ``tol``, ``lim`` the tolerances and limits.  ``ctl`` the
    drive's constants (:data:`_CTL_ON` ...) and ``ref`` (2, 3) its reference at the step's start and
    end (the profile's piece holding the whole step; a prescribed drive's row holds its end s and v; unused
    without a drive); ``bt`` (2,) the step's start and end times (s), ``bc`` the moving base's constants
    (:func:`_base_force`; off: ``bc[0][_BL_ON] = 0``) and ``load`` (6 + NM,) the ``[load]``'s constant force (with
    ``ctl[_CTL_LOAD]``).  The rows are :data:`_NR` (the drive's an identity row without a prescribed drive).  Newton
    starts from the multipliers ``lam`` (2 nr,) N and the end rows ``Gs[i1]`` (``i1`` is ``i0`` or
    ``sa``); each iterate's end rows go to ``Gs[sa]`` or ``Gs[sb]`` (neither ``i0`` nor ``i1``).
    ``wk`` (12, 6 + NM) and ``mw`` (a tuple) work arrays (:func:`_advance`).

    Returns ``(converged, index in Gs of the end rows, Newton iterations)``; when converged,
    ``lam`` holds the multipliers, ``wk[2]``, ``wk[3]`` the generalised forces at the step's ends
    (a drive's included; ``wk[10]``, ``wk[11]`` a prescribed drive's part of them) and the outputs ``x1 .. r1``
    the end state (``om1`` the space-frame angular velocity, ``F1``, ``r1`` the feet and levers).
    """
    s, yr, hx, hy, ii, kk, kx, ky, amp, tab, kind, xs, ys, cell, elements, dofs, tb, fam, geo, mat, _, cps = rc
    nm = eta.size
    nr = _NR
    every = kind == KIND_TRUSS or lim[_CART] > 0     # every row has a modal part (the truss, a flexible cart)
    m0 = 0 if every else _SURFACE               # the rows with a modal part: m0 .. m1 - 1
    m1 = nr if every else _DRIVE_ROW
    cos, msin, sin_over, qa, qb, pa, pb, cos_d = W[0], W[1], W[2], W[3], W[4], W[5], W[6], W[7]
    e_free, ed_free, fa, fb, dfb, s6, p6 = wk[0], wk[1], wk[2], wk[3], wk[4], wk[5], wk[6]
    fd_a, fd_b, fd_new = wk[7], wk[8], wk[9]
    drive = ctl[_CTL_ON] > 0.0
    base = bc[0][_BL_ON] > 0.0
    prescribed = lim[_PRESCRIBED] > 0
    applied = drive or base or ctl[_CTL_LOAD] > 0.0     # applied forces (_applied_force)
    Is_inv, E, Rm, tmp33 = mw[0], mw[1], mw[2], mw[3]
    J, piv, res, g1, gd1, v3, tmp53 = mw[4], mw[5], mw[6], mw[7], mw[8], mw[9], mw[10]
    M, aq, ap = mw[11], mw[12], mw[13]
    x_free, wbar, w_new, Lbar, rot = v3[0], v3[1], v3[2], v3[3], v3[4]
    tmp23 = v3[5:7]
    # The free flow: the modes' cos/sin update, the cart's drift.
    for n in range(nm):
        e_free[n] = cos[n] * eta[n] + sin_over[n] * eta_dot[n]
        ed_free[n] = msin[n] * eta[n] + cos_d[n] * eta_dot[n]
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
    dr, dF = mw[14], mw[15]
    if applied:                                 # the applied forces at the start, and the end's first guess
        _applied_force(drive, base, ref[0], ctl, bc, load, bt[0], x, R, v, wbar, eta, eta_dot, rc, mat, tol, lim,
                       dr, dF, m, fd_a)
        for c in range(fd_a.size):
            fd_b[c] = fd_a[c]
    for _ in range(lim[_NEWTON_MAX]):
        G1 = Gs[cur]
        # The generalised forces at the step's ends, f_a = G0^T lam_a, f_b = G1^T lam_b.
        for c in range(6):
            a = b = 0.0
            for i in range(nr):
                a += lam[i] * G0[i, c]
                b += lam[nr + i] * G1[i, c]
            fa[c], fb[c] = a, b
        for n in range(nm):
            a = b = 0.0
            for i in range(m0, m1):
                a += lam[i] * G0[i, 6 + n]
                b += lam[nr + i] * G1[i, 6 + n]
            fa[6 + n], fb[6 + n] = a, b
        if applied:
            for c in range(fa.size):
                fa[c] = fa[c] + fd_a[c]
                fb[c] = fb[c] + fd_b[c]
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
        _rows(x1, R1, e1, rc, tol, lim, g1, G1n, r1, F1)
        if prescribed:                          # xi1 on the reference at the step's end
            g1[_DRIVE_ROW] -= ref[1, 0]
        iterations += 1
        settled = True
        if applied:                             # the applied end force at this iterate's end state
            _applied_force(drive, base, ref[1], ctl, bc, load, bt[1], x1, R1, v1, om1, e1, ed1, rc, mat, tol, lim,
                           dr, dF, m, fd_new)
        # g' = G1n u1 and the lag correction (the end force applied along G1n instead of G1, and with the
        # applied forces at this iterate's end): res = [g + G1n W_q dfb + G1n[:, 3:6] hh6 Is^-1 dfb_rot,
        # g' + G1n W_p dfb + ...], dfb = lam_b (G1n - G1) + (fd_new - fd_b); the cart and rotation columns
        # first, then the modes in one pass.
        for c in range(6):
            a = 0.0
            for i in range(nr):
                a += lam[nr + i] * (G1n[i, c] - G1[i, c])
            if applied:
                a = a + (fd_new[c] - fd_b[c])
            dfb[c] = a
        _vec3(Is_inv, dfb[3:6], rot)
        for i in range(nr):
            gd1[i] = (G1n[i, 0] * v1[0] + G1n[i, 1] * v1[1] + G1n[i, 2] * v1[2]
                      + G1n[i, 3] * om1[0] + G1n[i, 4] * om1[1] + G1n[i, 5] * om1[2])
            aq[i] = G1n[i, 0] * (wq0 * dfb[0]) + G1n[i, 1] * (wq0 * dfb[1]) + G1n[i, 2] * (wq0 * dfb[2])
            ap[i] = G1n[i, 0] * (wp0 * dfb[0]) + G1n[i, 1] * (wp0 * dfb[1]) + G1n[i, 2] * (wp0 * dfb[2])
        for n in range(nm):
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
        if prescribed:                          # its rate on the reference's
            gd1[_DRIVE_ROW] -= ref[1, 1]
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
        if not finite:
            return False, new, iterations
        if applied:
            change = 0.0
            for c in range(fd_new.size):
                change = max(change, abs(fd_new[c] - fd_b[c]))
                fd_b[c] = fd_new[c]
            settled = change <= tol[_DRIVE_TOL]
        if pos <= tol[_POS] and vel <= tol[_VEL] and settled:
            for i in range(3):
                rot[i] = h * wbar[i]
            _turn_quat(rot, quat, quat1)
            if prescribed:                      # the drive's row's force at the ends (its work)
                for c in range(fa.size):
                    wk[10, c] = lam[_DRIVE_ROW] * G0[_DRIVE_ROW, c]
                    wk[11, c] = lam[nr + _DRIVE_ROW] * G1[_DRIVE_ROW, c]
            return True, new, iterations
        size = pos + abs(h) * vel               # residual in m (h < 0 in trig4's middle substep)
        if size > tol[_SLOW] * previous:        # slow: the Jacobian at the current rows
            lu_ok = False
        previous = size
        if not lu_ok:
            if m0 == 0:
                _modal_blocks_all(G0, G1n, qa, qb, pa, pb, M)
            else:
                _modal_blocks(G0, G1n, qa, qb, pa, pb, M)
            _block(G0, G1n, h * h / 3.0, m, Is_inv, M[0], J, 0, 0, tmp53, m0, m1)
            _block(G1n, G1n, hh6, m, Is_inv, M[1], J, 0, nr, tmp53, m0, m1)
            _block(G0, G1n, h2, m, Is_inv, M[2], J, nr, 0, tmp53, m0, m1)
            _block(G1n, G1n, h2, m, Is_inv, M[3], J, nr, nr, tmp53, m0, m1)
            if lim[_PLANAR]:                    # the rail rows: identity, their multipliers stay 0
                J[0, 0] = J[1, 1] = J[nr, nr] = J[nr + 1, nr + 1] = 1.0
            if not prescribed:                  # no prescribed drive: its row is an identity row too
                J[_DRIVE_ROW, _DRIVE_ROW] = J[nr + _DRIVE_ROW, nr + _DRIVE_ROW] = 1.0
            _lu_factor(J, piv)
            lu_ok = True
        _lu_solve(J, piv, res)
        for i in range(2 * nr):
            lam[i] = lam[i] - res[i]
        cur = new
    return False, cur, iterations


# ---------------------------------------------------------------------------- the flat state
@_jit
def _unpack(y, lay, Ib, x, quat, R, v, L, eta, eta_dot):
    """The flat inertial state ``y`` as the step's start (quat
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
def _pack(x, quat, R, v, L, om, eta, eta_dot, F, r, Ib_inv, lay, kind, amp, mat, cps, nc, y):
    """The step's end into the flat inertial state ``y``
    (``omega_b = I_b^-1 R^T L``; xi the feet's x, y; xi_dot the feet's velocities
    ``v + om x r_k``, om in space components, all six in planar contact (``lay``'s xi block 6 long); on the
    truss (``kind``) the material points of the last :func:`_material` solve, the end state's, and their
    rates; a flexible cart's ``nc`` modes add ``R Psi_k eta_dot`` to the feet's velocities, ``Psi_k`` = ``cps[k]``);
    ``lay`` the layout's offsets."""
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
    if kind == KIND_TRUSS:
        P = mat[0]
        y[o], y[o + 1], y[o + 2], y[o + 3] = P[0, 0], P[1, 0], P[2, 0], P[2, 1]
        y[d] = _foot_rates(v, om, r, eta_dot, amp, mat, 0)[0]
        y[d + 1] = _foot_rates(v, om, r, eta_dot, amp, mat, 1)[0]
        y[d + 2], y[d + 3] = _foot_rates(v, om, r, eta_dot, amp, mat, 2)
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


@_jit
def _on_plate(y, lay, yr, length_x, length_y):
    """``tricontact.sim.dynamics.assembly.check_xi_on_plate`` passes: A1 = (xi1, y_r), B1 = (xi2, y_r), C1 = (xi3, xi4)
    inside [0, a] x [0, b] (planar: A1, B1, C1 = the pairs of xi (6,)); False for nan."""
    o = lay[_XI]
    if lay[_XI_DOT] - o == 6:
        for k in range(3):
            if not (0.0 <= y[o + 2 * k] <= length_x and 0.0 <= y[o + 2 * k + 1] <= length_y):
                return False
        return True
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
             record_every, out, m, Ib, Ib_inv, rc, lay, length_x, length_y, tol, lim, starts, pieces, ctl, bc, load,
             work, damping, tq_sets, wq_sets, Wq_sets, works, works_old, works_out, G_out, Gp_out, fab_out, y_old,
             fab_rows, check):
    """``n_steps`` successive steps of ``ConstrainedTrig`` from the flat state ``y``.

    ``y`` (the inertial layout, offsets ``lay``), ``lam`` (2 nr,) and ``h_prev`` are the committed
    state, multipliers and last substep length (0: no history); ``G_in`` (nr, 6 + NM) the rows
    at ``y`` and ``Gp_in`` the rows at the last substep's start.  Step k has ``n_sub`` substeps; substep j's length
    and weights are ``hs_sets[q]``, ``W_sets[q]`` (8, NM), ``q = step_set[k] n_sub + j``; step k starts
    at ``starts[k]`` s, and a drive (``ctl``) follows the profile's piece ``pieces[k]`` (4,)
    (:func:`_reference`); ``bc`` the moving base's constants (:func:`_base_force`), ``load`` the ``[load]``'s force
    (6 + NM,).  With ``work`` true each substep adds its drive's work, the damping's dissipation, the base's work
    (:func:`_substep_work`, damping ``damping`` (NM,) 1/s, the rule ``tq_sets[q]``, ``wq_sets[q]``, ``Wq_sets[q]``)
    and the load's (its force on the substep's displacement) to ``works`` (4,) J, committed with the step;
    recorded rows get the committed ``works`` in ``works_out``, and ``works_old`` is what they were before the last committed step;
    where ``fab_rows`` (rows, 2, 6 + NM) has rows, a recorded step's generalised forces at its start and end go there too
    (its dense output's: the samples between step ends of a batch, ``ConstrainedTrig.dense_states``).

    A step is committed (``y``, ``lam`` overwritten) only when its Newton iterations converge,
    its end state is finite and its contact points are on the plate; else the batch stops
    before it.  Every ``record_every``-th committed state goes to the next row of ``out``.
    Returns ``(steps done, rows written, reason code, Newton iterations of the steps done,
    h_prev)``; the committed rows and their predecessor go to ``G_out``, ``Gp_out``, and the last
    committed step's generalised forces at its start and end (its first substep's f_a, its last's f_b:
    the dense output's) to ``fab_out`` (2, 6 + NM), the state it started from to ``y_old``.
    """
    nr_in, ncol = G_out.shape                  # the solver's rows: 5, or 6 with a prescribed drive
    nr = _NR
    nm = ncol - 6
    yr = rc[1]
    # G buffers: the committed end rows at cg, their predecessor at cp; a step's trial
    # substeps use the others, so a failed step leaves the committed ones untouched.  The kernel's _NR rows:
    # the solver's, then (without a prescribed drive) the drive's identity row, zero.
    Gs = np.zeros((_G_POOL, nr, ncol))
    if G_in.shape[0] == 0:                      # no rows carried in: those of y
        x0, q0, R0, v0, L0, e0, d0 = np.empty(3), np.empty(4), np.empty((3, 3)), np.empty(3), np.empty(3), \
            np.empty(nm), np.empty(nm)
        _unpack(y, lay, Ib, x0, q0, R0, v0, L0, e0, d0)
        _rows(x0, R0, e0, rc, tol, lim, np.empty(nr), Gs[0], np.empty((3, 3)), np.empty((3, 3)))
    else:
        Gs[0, :nr_in] = G_in
    Gs[1, :nr_in] = Gp_in
    lam_c = np.zeros(2 * nr)                    # the committed multipliers in the kernel's rows
    for i in range(nr_in):
        lam_c[i], lam_c[nr + i] = lam[i], lam[nr_in + i]
    cg, cp = 0, 1
    # Two state buffers: substep j reads buffer b and writes 1 - b.
    X, Q, RR = np.empty((2, 3)), np.empty((2, 4)), np.empty((2, 3, 3))
    V, LL = np.empty((2, 3)), np.empty((2, 3))
    E, ED = np.empty((2, nm)), np.empty((2, nm))
    om, F, r = np.empty(3), np.empty((3, 3)), np.empty((3, 3))
    y_new, lam_w = np.empty_like(y), np.empty(2 * nr)
    fa_first = np.empty(ncol)
    refs2, trial, bt = np.empty((2, 3)), np.empty(works.size), np.empty(2)
    ww = (np.empty(nm), np.empty(nm), np.empty(ncol), np.empty(ncol), np.empty((5, 3)), np.empty((4, 3, 3)),
          np.empty((3, 3)))
    # _step's work arrays: e_free, ed_free, fa, fb, dfb, s6, p6 (rows of wk); Is_inv, E, Rm, a
    # 3 x 3, J, piv, res, g1, gd1, seven 3-vectors, an nr x 3, the modal blocks M, aq, ap (mw).
    # fd_a, fd_b, fd_new (the applied forces), the prescribed drive's at the ends; the drive's levers and
    # feet (mw[14], mw[15]).
    wk = np.zeros((12, ncol))
    mw = (np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((2 * nr, 2 * nr)),
          np.empty(2 * nr, dtype=np.int64), np.empty(2 * nr), np.empty(nr), np.empty(nr), np.empty((7, 3)),
          np.empty((nr, 3)), np.empty((4, nr, nr)), np.empty(nr), np.empty(nr), np.empty((3, 3)), np.empty((3, 3)))
    kind, amp, mat = rc[10], rc[8], rc[19]
    done = rows = iterations = 0
    code = OK
    for k in range(n_steps):
        _unpack(y, lay, Ib, X[0], Q[0], RR[0], V[0], LL[0], E[0], ED[0])
        for i in range(2 * nr):
            lam_w[i] = lam_c[i]
        hp, i0, ip, b = h_prev, cg, cp, 0
        ok = True
        step_iterations = 0
        t_sub = starts[k]
        trial[:] = works
        for j in range(n_sub):
            q = step_set[k] * n_sub + j
            hs = hs_sets[q]
            _reference(pieces[k], t_sub, refs2[0])
            _reference(pieces[k], t_sub + hs, refs2[1])
            bt[0], bt[1] = t_sub, t_sub + hs
            if hp != 0.0:      # predictor: the force and the rows extrapolated linearly in time
                ratio = hs / hp
                for i in range(nr):
                    la, lb = lam_w[i], lam_w[nr + i]
                    lam_w[i], lam_w[nr + i] = lb, lb + ratio * (lb - la)
                ig = _spare(cg, cp, i0, ip, -1)
                Gi, Ga, Gb = Gs[ig], Gs[i0], Gs[ip]
                for i in range(nr):
                    for c in range(ncol):
                        Gi[i, c] = Ga[i, c] + ratio * (Ga[i, c] - Gb[i, c])
                sa = ig
            else:
                ig = i0
                sa = _spare(cg, cp, i0, -1, -1)
            ip = i0
            sb = _spare(cg, cp, i0, sa, -1)
            ok, i_end, it = _step(hs, W_sets[q], m, Ib_inv, rc, tol, lim, refs2, ctl, bt, bc, load,
                                  X[b], RR[b], Q[b], V[b], LL[b], E[b], ED[b],
                                  Gs, i0, ig, sa, sb, lam_w,
                                  X[1 - b], RR[1 - b], Q[1 - b], V[1 - b], LL[1 - b], om, E[1 - b], ED[1 - b],
                                  F, r, wk, mw)
            step_iterations += it
            if not ok:
                break
            if j == 0:
                fa_first[:] = wk[2]
            if work:
                _substep_work(hs, t_sub, pieces[k], ctl, damping, tq_sets[q], wq_sets[q], Wq_sets[q],
                              X[b], RR[b], V[b], LL[b], E[b], ED[b], wk[2], wk[3], wk[10], wk[11], mw[9][1], m,
                              Ib_inv, rc, tol, lim, ww, bc, trial)
                if ctl[_CTL_LOAD] > 0.0:        # the load's work: its force on the substep's displacement
                    for i in range(3):
                        trial[3] += load[i] * (X[1 - b][i] - X[b][i])
                    for n in range(nm):
                        trial[3] += load[6 + n] * (E[1 - b][n] - E[b][n])
            t_sub += hs
            hp, i0, b = hs, i_end, 1 - b
        if not ok:
            code = NEWTON
            break
        _pack(X[b], Q[b], RR[b], V[b], LL[b], om, E[b], ED[b], F, r, Ib_inv, lay, kind, amp, mat, rc[21], lim[_CART],
              y_new)
        finite = True
        for i in range(y_new.size):
            finite = finite and math.isfinite(y_new[i])
        if check and not finite:
            code = NON_FINITE
            break
        if check and not _on_plate(y_new, lay, yr, length_x, length_y):
            code = LEFT_PLATE
            break
        # Commit the step.
        y_old[:] = y
        y[:] = y_new
        for i in range(2 * nr):
            lam_c[i] = lam_w[i]
        h_prev, cg, cp = hp, i0, ip
        iterations += step_iterations
        fab_out[0] = fa_first
        fab_out[1] = wk[3]
        works_old[:] = works
        works[:] = trial
        done += 1
        if done % record_every == 0:
            out[rows] = y
            works_out[rows] = works
            if rows < fab_rows.shape[0]:
                fab_rows[rows, 0] = fa_first
                fab_rows[rows, 1] = wk[3]
            rows += 1
    G_out[:] = Gs[cg, :nr_in]
    Gp_out[:] = Gs[cp, :nr_in]
    for i in range(nr_in):
        lam[i], lam[nr_in + i] = lam_c[i], lam_c[nr + i]
    return done, rows, code, iterations, h_prev
