"""The step of trig / trig4 / trig6, written once in the numba-compilable subset of numpy.

The physics of :mod:`tricontact.sim.integrators.trig_core`'s module docstring (paper Eq. 15-17 and 25-28): the
body's point evaluation (:func:`_shapes_at`, one branch per body kind), the feet-on-surface rows (:func:`_rows`),
the applied forces (:func:`_applied_force`), one step's Newton iteration over its closed-form updates
(:func:`_step`), the work along a step (:func:`_substep_work`) and a batch of steps (:func:`_advance`).  The
constants are NamedTuples (:class:`System`, built once per solver by
:meth:`tricontact.sim.integrators.trig.ConstrainedTrig.advance_many`); the phi-function weights of each substep
length (``trig_core._Weights``) and the step ends come from Python.

Compiled with ``cache=True`` (numba caches per file, in ``sim/integrators/__pycache__``; ``NUMBA_CACHE_DIR``
moves it), ``nogil`` and ``error_model="numpy"`` (a zero pivot or the square root of a negative number gives inf
or nan, which Newton's finiteness check turns into a clean failure); no ``fastmath``.  The same functions run
uncompiled under ``NUMBA_DISABLE_JIT=1``, without numba, and as the web UI's plain copy while the compiled
kernel loads (:func:`tricontact.sim.integrators.trig._plain_kernel`, ``PLAIN``).  Tolerances are passed in, not
read as globals (numba freezes a global at compile time); the module imports nothing of the project.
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


def _jit(fn=None, *, allocates=False):
    """``numba.njit`` with the module's options (module docstring); identity without numba.  Only a function that
    ``allocates`` arrays keeps numba's reference counting: the others take their NamedTuples of arrays without an
    incref and decref of every array per call."""
    if fn is None:
        return lambda f: _jit(f, allocates=allocates)
    if numba is None or globals().get("PLAIN"):        # the uncompiled copy (trig._plain_kernel)
        return fn
    return numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=allocates)(fn)


#: Newton's stops (trig_core): position m, velocity m/s, the gain below which the Jacobian is rebuilt, the mid
#: rotation's rad/s and the diverging step's angle rad, a material point's m, the applied end force's N.
Tolerances = namedtuple("Tolerances", ("position", "velocity", "slow", "rotation", "max_angle", "material", "drive"))
#: Iterations allowed: Newton's per step, the mid rotation's per iteration, a material point's.
Limits = namedtuple("Limits", ("newton", "rotation", "material"))
#: The applied forces: the PD drive on, its feed-forward mass kg, gains kp N/m, kd N s/m and saturation N
#: (:class:`tricontact.sim.bodies.drive.Controller`); the ``[load]`` on; a prescribed drive's row on.
Control = namedtuple("Control", ("drive", "feedforward_mass", "kp", "kd", "max_force", "load", "prescribed"))
#: The moving base's law (:class:`tricontact.sim.bodies.base_motion.BaseMotion`): rotates, translates, the axis
#: n (3,), the centre c (3,) m, rate rad/s, angular acceleration rad/s^2, the direction d (3,), a sinusoid (else
#: constant acceleration), velocity m/s, acceleration m/s^2, amplitude m, frequency Hz.
BaseLaw = namedtuple("BaseLaw", ("rotates", "translates", "axis", "centre", "rate", "angular_acceleration",
                                 "direction", "sinusoid", "velocity", "acceleration", "amplitude", "frequency"))
#: The moving base (off: ``on`` False): its law, the plate's invariants A (3, NM), E (3, 3, NM), K (3, 3, NM, NM)
#: and ``kmask`` (3, 3) the blocks of K that are not zero, the cart's body inertia ``Ib`` (3, 3) kg m^2, the
#: plate's mass kg (row 0), first (row 1) and second moments (rows 2-4) ``moments`` (5, 3), ``omega2`` (NM,)
#: rad^2/s^2; scratch: ``frame`` (5, 3) (:data:`_BS_A0` ...), ``mats`` (4, 3, 3), ``force`` (6 + NM,),
#: ``eta_ddot`` (NM,), ``m3`` (3, 3, 3), ``v4`` (4, 3).
Base = namedtuple("Base", ("on", "law", "A", "E", "K", "kmask", "Ib", "moments", "omega2", "frame", "mats", "force",
                           "eta_ddot", "m3", "v4"))
#: The analytic plate's sine tables: harmonics ``hx`` (I,), ``hy`` (K,) 1/m, mode -> harmonic ``ii``, ``kk``
#: (NM,), wavenumbers ``kx``, ``ky`` (NM,) 1/m, ``tab`` (4, 1, max(I, K)) scratch.
Sines = namedtuple("Sines", ("hx", "hy", "ii", "kk", "kx", "ky", "tab"))
#: Nodal BFS modes on a tensor grid ``xs`` (NX,), ``ys`` (NY,) m: ``cell`` (NX - 1, NY - 1) -> element,
#: ``elements`` (E, 4) corners, ``dofs`` (N, 4, NM) nodal values; ``hv`` (4, 4) scratch.
Nodal = namedtuple("Nodal", ("xs", "ys", "cell", "elements", "dofs", "hv"))
#: The truss's modes: ``tb`` (NM, 6) (:data:`_TB_B` ...), family ``fam`` (NM,), ``geo`` (2,) m: the face's half
#: width and the axis depth.
Truss = namedtuple("Truss", ("tb", "fam", "geo"))
#: The body and the cart: ``kind`` (:data:`KIND_SINES` ...), the feet ``s`` (3, 3) m in b2 from the mass centre,
#: the rails' ``yr`` m, the modes' scale ``amp`` (NM,), planar contact, a flexible cart's ``n_cart`` modes (the
#: last of the NM) with shapes at the feet ``cps`` (3, 3, NM) in b2, and the kind's tables (placeholders of size 1
#: for the other kinds).
Body = namedtuple("Body", ("kind", "s", "yr", "amp", "planar", "n_cart", "cps", "sines", "nodal", "truss"))
#: A material-point solve (:func:`_material`) and the shapes at K = 3 points: ``P`` (3, 2) m, the feet and modes
#: of the last solve ``F_last`` (3, 3), ``eta_last`` (NM,), ``has`` (1,), the tangents ``A`` (3, 2, 2), shapes
#: and slopes ``U``, ``UX``, ``UY`` (3, 3, NM), ``ae = amp eta`` (NM,), residual ``res`` (3, 2).
Material = namedtuple("Material", ("P", "F_last", "eta_last", "has", "A", "U", "UX", "UY", "ae", "res"))
#: A solver's constants: cart mass ``m`` kg, ``Ib``, ``Ib_inv`` (3, 3), the :class:`Body`, the material solves of
#: the rows and of the work, ``lay`` (8,) the flat state's offsets (:data:`LAYOUT`), the plate's ``length_x``,
#: ``length_y`` m, :class:`Tolerances`, :class:`Limits`, :class:`Control`, :class:`Base`, the ``[load]``'s force
#: (6 + NM,) and the modal damping (NM,) 1/s.
System = namedtuple("System", ("m", "Ib", "Ib_inv", "body", "mat", "mat_w", "lay", "length_x", "length_y", "tol",
                               "lim", "ctl", "base", "load", "damping"))
#: A batch: ``n_steps``, every ``record_every``-th recorded, ``n_sub`` substeps per step; step k's weight set
#: ``step_set[k]``, substep q's length ``hs[q]`` s and weights ``W[q]`` (8, NM) (:data:`WEIGHT_NAMES`),
#: ``q = step_set[k] n_sub + j``; step starts ``starts`` s and the drive's pieces ``pieces`` (steps, 4); whether
#: the steps integrate the work (its rule ``tq``, ``wq`` (Q,) s, ``Wq`` (Q, 8, NM) per q) and check their ends.
Schedule = namedtuple("Schedule", ("n_steps", "record_every", "n_sub", "step_set", "hs", "W", "starts", "pieces",
                                   "work", "tq", "wq", "Wq", "check"))
#: What a batch carries in and out (overwritten with the last committed step's): the flat state ``y``, the rows
#: at y ``G`` (nr, 6 + NM; none carried in: (0, 6 + NM)) and at the last substep's start ``Gp``, the multipliers
#: ``lam`` (2 nr,) N, the works ``works`` (4,) J and before the last step ``works_old``.
Carry = namedtuple("Carry", ("y", "G", "Gp", "lam", "works", "works_old"))
#: A batch's outputs: recorded states ``out`` (rows, n) and their works ``works`` (rows, 4) J, generalised forces
#: at their start and end ``forces`` (rows, 2, 6 + NM) (where it has rows); the end rows ``G`` and their
#: predecessor ``Gp``, the last step's end forces ``fab`` (2, 6 + NM) and start state ``y_old``.
Records = namedtuple("Records", ("out", "works", "forces", "G", "Gp", "fab", "y_old"))
#: A state of the step: position ``x`` (3,) m, ``quat`` (4,), ``R`` (3, 3), velocity ``v`` (3,) m/s, angular
#: momentum ``L`` (3,) kg m^2/s and velocity ``om`` (3,) rad/s (space frame), ``eta``, ``eta_dot`` (NM,), the
#: feet ``F`` and their levers ``r`` (3, 3) m.
State = namedtuple("State", ("x", "quat", "R", "v", "L", "om", "eta", "eta_dot", "F", "r"))
#: A step's free flow and rotation scratch: the modes' free update ``e_free``, ``ed_free`` (NM,), the cart's drift
#: ``x_free`` (3,), ``s6``, ``p6`` (6,), ``Is_inv``, ``E``, ``Rm``, ``T`` (3, 3), ``wbar``, ``w_new``, ``Lbar``,
#: ``rot`` (3,), ``t23`` (2, 3).
Flow = namedtuple("Flow", ("e_free", "ed_free", "x_free", "s6", "p6", "Is_inv", "E", "Rm", "T", "wbar", "w_new",
                           "Lbar", "rot", "t23"))
#: A step's generalised forces (6 + NM,): at its ends ``fa``, ``fb``, the end force's lag ``dfb``, the applied
#: ones ``fd_a``, ``fd_b``, ``fd_new``, a prescribed drive's ``fp_a``, ``fp_b``, the step's start force
#: ``fa_first``.
Forces = namedtuple("Forces", ("fa", "fb", "dfb", "fd_a", "fd_b", "fd_new", "fp_a", "fp_b", "fa_first"))
#: The Newton system: ``J`` (2 nr, 2 nr), ``piv``, ``res`` (2 nr,), ``g1``, ``gd1``, ``aq``, ``ap`` (nr,), the
#: modal blocks ``M`` (4, nr, nr), ``tmp`` (nr, 3).
Newton = namedtuple("Newton", ("J", "piv", "res", "g1", "gd1", "aq", "ap", "M", "tmp"))
#: The work's quadrature node and the substep's references: the drive's levers and feet ``lever`` (2, 3, 3), the
#: node's :class:`State` ``q``, its force ``f`` and drive force ``fd`` (6 + NM,), its reference ``ref`` (3,); the
#: substep's references ``refs`` (2, 3) and times ``bt`` (2,) s.
Node = namedtuple("Node", ("lever", "q", "f", "fd", "ref", "refs", "bt"))
#: A batch's work arrays (:func:`_buffers`), in groups so that a stage takes only its own.
Buffers = namedtuple("Buffers", ("flow", "forces", "newton", "node"))

#: Why :func:`_advance` stopped: index into :data:`REASONS` (``advance_many``'s reason strings).
OK, NEWTON, NON_FINITE, LEFT_PLATE = 0, 1, 2, 3
REASONS = ("", "newton", "non-finite", "left plate")
#: Rows of a weight set (8, NM), :class:`tricontact.sim.integrators.trig_core._Weights`' attributes in this order.
WEIGHT_NAMES = ("cos", "msin", "sin_over", "qa", "qb", "pa", "pb", "cos_d")
#: The flat state's blocks in the offset vector ``lay`` (:meth:`tricontact.sim.core.state.InertialLayout.slices`).
LAYOUT = ("x", "quat", "eta", "v", "omega", "eta_dot", "xi", "xi_dot")
_X, _QUAT, _ETA, _V, _OMEGA, _ETA_DOT, _XI, _XI_DOT = range(8)
#: The body kinds of :func:`_shapes_at`: the analytic plate's sine tables, nodal BFS modes (FE, file), and the
#: truss (modes with in-plane components: material points, every row with a modal part).
KIND_SINES, KIND_NODAL, KIND_TRUSS = 0, 1, 2
#: Rows of the base frame ``Base.frame`` (5, 3) of :func:`_base_state`: a0, omega, alpha, v0 (b1), scratch.
_BS_A0, _BS_OM, _BS_AL, _BS_V0, _BS_TMP = 0, 1, 2, 3, 4
#: A truss mode's row of ``tb`` (:func:`tricontact.sim.bodies.truss.kernel_table`): the beam wavenumber b 1/m,
#: sigma, the numerator and denominator of ``A e^z = N e^(z - bL) / D``, b L, the mass normalisation (torsion: k
#: 1/m, 0, 0, 0, 0, its normalisation).
_TB_B, _TB_SIGMA, _TB_NUM, _TB_DEN, _TB_BL, _TB_NORM = 0, 1, 2, 3, 4, 5
#: Buffers of G (nr, 6 + NM) in :func:`_advance`'s pool: at most five in use at once (the committed end rows and
#: their predecessor, a substep's start rows and its predecessor, the predicted guess), Newton needs one more.
_G_POOL = 6
#: The rows (:data:`tricontact.sim.observables.channel_blocks.ROW_FOOT`): rails A.y, B.y, surfaces A.z, B.z, C.z
#: (row 2 + k on foot k), then a prescribed drive's on foot A (an identity row without one, as planar contact's
#: rail rows are: ``g = 0``, ``G = 0``, ``J[i, i] = 1``, multipliers 0).  :data:`_NR` a constant trip count.
_SURFACE = 2
_DRIVE_ROW = 5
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



# ---------------------------------------------------------------------------- the body's point evaluation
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
def _truss_point(truss, x, y, k, U, UX, UY):
    """``tricontact.sim.bodies.truss.CantileverTruss.evaluate`` at the rail-face point (x, y) m into point k of
    ``U``, ``UX``, ``UY`` (K, 3, NM): the mode displacements and their x- and y-derivatives per unit of ``amp``;
    ``fam`` 0 bending z, 1 bending y, 2 torsion (the module's ``FAMILIES``)."""
    tb, fam = truss.tb, truss.fam
    half, d = truss.geo[0], truss.geo[1]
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
def _sines_points(sines, P, n_points, U, UX, UY):
    """The analytic plate's modes ``sin(kx x) sin(ky y)`` per unit amplitude at the points ``P[:n_points]`` (K, 2)
    m into the z component of ``U``, ``UX``, ``UY`` (K, 3, NM) (the in-plane ones stay zero); the harmonics once
    per point in ``tab[:, 0]``, gathered per mode by ``ii``, ``kk``."""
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


@_jit
def _nodal_points(nodal, P, n_points, U, UX, UY):
    """Nodal BFS modes (``tricontact.sim.bodies.fe_plate.NodalPlateModes.evaluate``) at the points ``P[:n_points]``
    (K, 2) m into the z component of ``U``, ``UX``, ``UY`` (K, 3, NM): the grid element holding each point, the
    Hermite products of its local coordinates and the nodal values (w, w_x, w_y, w_xy per node)."""
    xs, ys, cell, elements, dofs, hv = nodal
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
    """The body's point evaluation by ``body.kind``: the mode shapes and their x- and y-slopes at the material
    points ``P[:n_points]`` (K, 2) m into ``U``, ``UX``, ``UY`` (K, 3, NM), per unit of ``body.amp``.  A new body
    kind adds one branch here."""
    if body.kind == KIND_SINES:
        _sines_points(body.sines, P, n_points, U, UX, UY)
    elif body.kind == KIND_NODAL:
        _nodal_points(body.nodal, P, n_points, U, UX, UY)
    else:
        for k in range(n_points):
            _truss_point(body.truss, P[k, 0], P[k, 1], k, U, UX, UY)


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
        _shapes_at(body, P, 3, U, UX, UY)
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
def _truss_rows(F, eta, body, tol, lim, prescribed, mat, g, G):
    """The truss's rows (bodies with in-plane mode components, trig_core's module docstring): values ``g`` (nr,)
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
def _transverse_rows(F, eta, body, prescribed, mat, g, G):
    """The rows of a transverse body (``u = psi e3``): surface values ``g = F.z - w``, normals ``(-w_x, -w_y, 1)``
    and modal parts ``-psi_k`` at the feet; the rails' ``F.y - y_r`` along e_y (zero rows in planar contact); a
    prescribed drive's ``xi1 = F_A.x`` along e_x (an identity row without one)."""
    amp, nm = body.amp, eta.size
    U, UX, UY = mat.U, mat.UX, mat.UY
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
def _rows(st, body, tol, lim, prescribed, mat, g, G):
    """The feet-on-surface rows (paper Eq. 15-17 as five holonomic rows, and a prescribed drive's
    :data:`_DRIVE_ROW`) of the configuration ``st.x``, ``st.R``, ``st.eta``: values ``g`` (nr,) m, gradient
    ``G`` (nr, 6 + NM) on ``[v, omega_space, eta_dot]``, per row ``[d, r_k x d, -psi_k]``; the feet ``st.F`` and
    levers ``st.r`` (3, 3) m.  A flexible cart's ``n_cart`` modes move the feet (``s_k + Psi_k eta``, ``cps``) and
    add ``d . R Psi_k`` to every row's modal part."""
    s, cps, x, R, eta, r, F = body.s, body.cps, st.x, st.R, st.eta, st.r, st.F
    nm, nc = eta.size, body.n_cart
    for k in range(3):                          # r_k = R (s_k + Psi_k eta), F_k = x + r_k
        s0, s1, s2 = s[k, 0], s[k, 1], s[k, 2]
        for n in range(nm - nc, nm):
            s0 += cps[k, 0, n] * eta[n]
            s1 += cps[k, 1, n] * eta[n]
            s2 += cps[k, 2, n] * eta[n]
        for i in range(3):
            r[k, i] = s0 * R[i, 0] + s1 * R[i, 1] + s2 * R[i, 2]
            F[k, i] = x[i] + r[k, i]
    if body.kind == KIND_TRUSS:
        _truss_rows(F, eta, body, tol, lim, prescribed, mat, g, G)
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
    for k in range(3):
        for i in range(3):
            r[k, i] = body.s[k, 0] * R[i, 0] + body.s[k, 1] * R[i, 1] + body.s[k, 2] * R[i, 2]
            F[k, i] = x[i] + r[k, i]
    P, A, U, UX, ae = mat.P, mat.A, mat.U, mat.UX, mat.ae
    if body.kind == KIND_TRUSS:
        _material(F, st.eta, body, sys.tol, sys.lim, mat)
    else:                                       # u_xy = 0: A1 = (F_A.x, y_r), A = I
        P[0, 0], P[0, 1] = F[0, 0], body.yr
        _shapes_at(body, P, 1, U, UX, mat.UY)
        A[0, 0, 0], A[0, 0, 1], A[0, 1, 0], A[0, 1, 1] = 1.0, 0.0, 0.0, 1.0
        for n in range(st.eta.size):
            ae[n] = amp[n] * st.eta[n]
    rate = _foot_rates(st.v, om, r, st.eta_dot, amp, mat, 0)[0]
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
    """The power (W) of the base's reactions ``v0 . F + omega . G`` (``TrigCore``'s module docstring) at the state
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
    modes (trig_core's module docstring); identity rows for planar contact's rails and an absent drive row."""
    qa, qb, pa, pb = W[3], W[4], W[5], W[6]
    M, J, nr, tmp = nw.M, nw.J, _NR, nw.tmp
    hh6, h2 = h * h / 6.0, h / 2.0
    if m0 == 0:
        _modal_blocks_all(G0, G1, qa, qb, pa, pb, M)
    else:
        _modal_blocks(G0, G1, qa, qb, pa, pb, M)
    _block(G0, G1, h * h / 3.0, m, Is_inv, M[0], J, 0, 0, tmp, m0, m1)
    _block(G1, G1, hh6, m, Is_inv, M[1], J, 0, nr, tmp, m0, m1)
    _block(G0, G1, h2, m, Is_inv, M[2], J, nr, 0, tmp, m0, m1)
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
    ``exp(h/2 [w_bar]) R`` (a fixed point, at most ``n_rot`` iterations); the modes exactly (trig_core's module
    docstring).  False when the rotation diverges (a clean failure)."""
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
    ``Gs[i0]`` (trig_core's module docstring): Newton on the multipliers ``lam`` (2 nr,) N from the end rows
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
    every = body.kind == KIND_TRUSS or body.n_cart > 0     # every row has a modal part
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
    """The step's end ``st`` into the flat inertial state ``y`` (``omega_b = I_b^-1 R^T L``; xi the feet's x, y and
    xi_dot their velocities ``v + om x r_k``, all six in planar contact; on the truss the material points of the
    last :func:`_material` solve, the end state's, and their rates; a flexible cart's modes add ``R Psi_k
    eta_dot`` to the feet's velocities)."""
    lay, body = sys.lay, sys.body
    x, R, v, L, om, eta_dot, F = st.x, st.R, st.v, st.L, st.om, st.eta_dot, st.F
    nm, nc, cps, Ib_inv = st.eta.size, body.n_cart, body.cps, sys.Ib_inv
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
    o, d = lay[_XI], lay[_XI_DOT]
    if body.kind == KIND_TRUSS:
        P, mat, amp = sys.mat.P, sys.mat, body.amp
        y[o], y[o + 1], y[o + 2], y[o + 3] = P[0, 0], P[1, 0], P[2, 0], P[2, 1]
        y[d] = _foot_rates(v, om, st.r, eta_dot, amp, mat, 0)[0]
        y[d + 1] = _foot_rates(v, om, st.r, eta_dot, amp, mat, 1)[0]
        y[d + 2], y[d + 3] = _foot_rates(v, om, st.r, eta_dot, amp, mat, 2)
        return
    r = st.r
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
            ig = _spare(cg, cp, i0, ip, -1)
            _predict(hs / hp, lam, Gs[i0], Gs[ip], Gs[ig])
            sa = ig
        else:
            ig = i0
            sa = _spare(cg, cp, i0, -1, -1)
        ip = i0
        sb = _spare(cg, cp, i0, sa, -1)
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


@_jit(allocates=True)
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
    cg, cp = 0, 1
    y_new, trial, fa_first = np.empty_like(y), np.empty(carry.works.size), ws.forces.fa_first
    end = s1 if sch.n_sub % 2 == 1 else s0
    done = rows = iterations = 0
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
