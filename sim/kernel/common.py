"""The kernel's constants, work arrays and small algebra: the NamedTuples a step reads and writes (:class:`System`,
:class:`Body`, :class:`State`, :class:`Buffers`, ...), their index constants, :func:`_jit` (numba's options and
the package's cache) and the 3-vector, rotation and quaternion helpers.
"""
from __future__ import annotations

import hashlib
import math
import os
import sys
from collections import namedtuple
from pathlib import Path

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
#: The uncompiled copy of the package (:func:`tricontact.sim.kernel.loading.plain_copy` sets its ``PLAIN``).
PLAIN: bool = bool(getattr(sys.modules.get(__package__ or ""), "PLAIN", False))


def _kernel_opt() -> int:
    """LLVM's optimisation level for the kernel's compile: ``TRICONTACT_KERNEL_OPT`` (1, 2 or 3; level 0 leaves
    code numba cannot cache), by default 1."""
    text = os.environ.get("TRICONTACT_KERNEL_OPT", "1").strip()
    if text not in ("1", "2", "3"):
        raise ValueError(f"TRICONTACT_KERNEL_OPT = {text!r}: must be 1, 2 or 3 (LLVM's optimisation level of the "
                         "trig kernel's compile; unset: 1)")
    return int(text)


#: LLVM's optimisation level for the kernel's compile (numba's default is 3): level 1 steps as fast on the
#: benchmark settings and compiles in 0.71 of the time (docs/speed.md, "The cold compile"); part of the
#: cache's stamp (:func:`_package_stamp`).
KERNEL_OPT = _kernel_opt()


def _package_stamp() -> str:
    """SHA-256 of :data:`KERNEL_OPT` and every module of the package: the freshness of each cached function
    (numba's own stamp is its file's, and a function's cache holds the compiled code of what it calls in the
    package's other modules)."""
    digest = hashlib.sha256(f"opt {KERNEL_OPT}".encode())
    for path in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _cache_class():
    """numba's ``FunctionCache`` with its locators stamped by :func:`_package_stamp`; None where numba's caching
    internals differ (then plain ``cache=True``)."""
    try:
        from numba.core import caching
        stamp = _package_stamp()

        def stamped(locator):
            return type(locator.__name__, (locator,), {"get_source_stamp": lambda self: stamp})

        impl = type("PackageCacheImpl", (caching.CompileResultCacheImpl,),
                    {"_locator_classes": [stamped(c) for c in caching.CompileResultCacheImpl._locator_classes]})
        return type("PackageCache", (caching.FunctionCache,), {"_impl_class": impl})
    except (ImportError, AttributeError, TypeError):
        return None


_CACHE = _cache_class() if numba is not None and not PLAIN else None


def _jit(fn=None, *, allocates=False, entry=False):
    """``numba.njit`` with the package's options (its docstring) and its cache (:func:`_package_stamp`); identity
    without numba, under ``NUMBA_DISABLE_JIT=1`` and in the plain copy.  Only a function that ``allocates`` arrays
    keeps numba's reference counting: the others take their NamedTuples of arrays without an incref and decref of
    every array per call.  Only an ``entry`` (called from Python) gets numba's Python wrapper, whose unboxing of
    the NamedTuples is a large part of a small function's compile, and is compiled at :data:`KERNEL_OPT`
    (:func:`_at_kernel_opt`) with all it calls."""
    if fn is None:
        return lambda f: _jit(f, allocates=allocates, entry=entry)
    if numba is None or PLAIN or numba.config.DISABLE_JIT:        # njit returns fn itself under DISABLE_JIT
        return fn
    options = dict(nogil=True, error_model="numpy", _nrt=allocates, no_cpython_wrapper=not entry,
                   no_cfunc_wrapper=True)
    if _CACHE is None:
        dispatcher = numba.njit(cache=True, **options)(fn)
    else:
        dispatcher = numba.njit(**options)(fn)
        dispatcher._cache = _CACHE(fn)                # what cache=True does (Dispatcher.enable_caching)
    if entry:
        dispatcher.compile = _at_kernel_opt(dispatcher.compile)
    return dispatcher


def _at_kernel_opt(compile_signature):
    """``Dispatcher.compile`` run with numba's optimisation level at :data:`KERNEL_OPT` (its pass pipelines read
    ``numba.config.OPT`` as each library is finalised: the entry and every function it compiles), under numba's
    compiler lock so that no other thread's compile runs at that level; unchanged where numba's config differs."""
    from numba.core.compiler_lock import global_compiler_lock

    def compile_at_opt(sig):
        with global_compiler_lock:
            level = numba.config.OPT
            try:
                numba.config.OPT = type(level)(KERNEL_OPT)
            except (TypeError, ValueError):
                return compile_signature(sig)
            try:
                return compile_signature(sig)
            finally:
                numba.config.OPT = level
    return compile_at_opt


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
#: ``elements`` (E, 4) corners, ``dofs`` (N, 4, NM) nodal values of w, ``in_plane`` (N, 2, 4, NM) those of u_x,
#: u_y (a placeholder (1, 2, 4, 1) for transverse modes); ``hv`` (6, 4) scratch.
Nodal = namedtuple("Nodal", ("xs", "ys", "cell", "elements", "dofs", "in_plane", "hv"))
#: The truss's modes: ``tb`` (NM, 6) (:data:`_TB_B` ...), family ``fam`` (NM,), ``geo`` (2,) m: the face's half
#: width and the axis depth.
Truss = namedtuple("Truss", ("tb", "fam", "geo"))
#: A body's point evaluation as :func:`tricontact.sim.kernel.points._shapes_at` reads it: its ``kind``
#: (:data:`KIND_SINES` ...) and the kind's tables (:func:`surface_of`: placeholders of size 1 for the others).
Surface = namedtuple("Surface", ("kind", "sines", "nodal", "truss"))
#: The body and the cart: whether the body's modes move its face ``in_plane`` (the truss, a mode file's in-plane
#: components: material points, every row with a modal part), the feet ``s`` (3, 3) m in b2 from the mass
#: centre, the rails' ``yr`` m, the modes' scale ``amp`` (NM,), planar contact, a flexible cart's ``n_cart``
#: modes (the last of the NM) with shapes at the feet ``cps`` (3, 3, NM) in b2, and the body's :class:`Surface`.
Body = namedtuple("Body", ("in_plane", "s", "yr", "amp", "planar", "n_cart", "cps", "surface"))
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

def writable(a, dtype=float) -> np.ndarray:
    """A writable C-contiguous copy of ``a`` of ``dtype``: what the kernel's tables take (a model's arrays are
    read-only, and numba compiles another signature for a read-only array)."""
    return np.array(a, dtype=dtype, order="C")


def surface_of(table) -> Surface:
    """The :class:`Surface` of a body kind's table (a :class:`Sines`, :class:`Nodal` or :class:`Truss`, which a
    body's module builds: its ``kernel_table``), the other kinds' tables placeholders of size 1 (one signature of
    the kernel for every body)."""
    z, zi = np.zeros(1), np.zeros(1, dtype=np.int64)
    tables = dict(sines=Sines(z, z, zi, zi, z, z, np.zeros((4, 1, 1))),
                  nodal=Nodal(z, z, np.zeros((1, 1), dtype=np.int64), np.zeros((1, 4), dtype=np.int64),
                              np.zeros((1, 4, 1)), np.zeros((1, 2, 4, 1)), np.zeros((6, 4))),
                  truss=Truss(np.zeros((1, 6)), zi, z))
    kinds = {"Sines": ("sines", KIND_SINES), "Nodal": ("nodal", KIND_NODAL), "Truss": ("truss", KIND_TRUSS)}
    name, kind = kinds.get(type(table).__name__, (None, None))       # by name: the plain copy's too
    if name is None:
        raise TypeError(f"surface_of: {type(table).__name__} is not a body kind's table (Sines, Nodal or Truss)")
    tables[name] = table
    return Surface(kind, **tables)


#: Why :func:`_advance` stopped: index into :data:`REASONS` (``advance_many``'s reason strings).
OK, NEWTON, NON_FINITE, LEFT_PLATE = 0, 1, 2, 3
REASONS = ("", "newton", "non-finite", "left plate")
#: Rows of a weight set (8, NM), :class:`tricontact.sim.integrators.trig_core._Weights`' attributes in this order.
WEIGHT_NAMES = ("cos", "msin", "sin_over", "qa", "qb", "pa", "pb", "cos_d")
#: The flat state's blocks in the offset vector ``lay`` (:meth:`tricontact.sim.core.state.InertialLayout.slices`).
LAYOUT = ("x", "quat", "eta", "v", "omega", "eta_dot", "xi", "xi_dot")
_X, _QUAT, _ETA, _V, _OMEGA, _ETA_DOT, _XI, _XI_DOT = range(8)
#: The body kinds of :func:`_shapes_at`: the analytic plate's sine tables, nodal BFS modes (FE, file), the truss.
KIND_SINES, KIND_NODAL, KIND_TRUSS = 0, 1, 2
#: Rows of the base frame ``Base.frame`` (5, 3) of :func:`_base_state`: a0, omega, alpha, v0 (b1), scratch.
_BS_A0, _BS_OM, _BS_AL, _BS_V0, _BS_TMP = 0, 1, 2, 3, 4
#: A truss mode's row of ``tb`` (:meth:`tricontact.sim.bodies.truss.CantileverTruss.kernel_table`): the beam
#: wavenumber b 1/m, sigma, the numerator and denominator of ``A e^z = N e^(z - bL) / D``, b L, the mass
#: normalisation (torsion: k 1/m, 0, 0, 0, 0, its normalisation).
_TB_B, _TB_SIGMA, _TB_NUM, _TB_DEN, _TB_BL, _TB_NORM = 0, 1, 2, 3, 4, 5
#: Buffers of G (nr, 6 + NM) in :func:`_advance`'s pool: at most five in use at once (the committed end rows and
#: their predecessor, a substep's start rows and its predecessor, the predicted guess), Newton needs one more.
_G_POOL = 6
#: The rows (:func:`_row_foot`): rails A.y, B.y, surfaces A.z, B.z, C.z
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
    """``E = exp([phi])`` (3, 3) by Rodrigues' formula (the compiled twin of ``tricontact.sim.core.rotations.rotvec_matrix``); False (E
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
    (``tricontact.sim.core.rotations.quat_from_rotvec``) times ``quat`` (``quat_multiply``), ``[w, x, y, z]``."""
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
