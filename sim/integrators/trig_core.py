"""The constrained trigonometric step's constants: phi-function weights, compositions, tolerances, the kernel's tables.

``solver.method = "trig"`` (order 2), ``"trig4"`` (Yoshida's triple jump, order 4) or ``"trig6"`` (Kahan and Li's
s9odr6a, order 6), ``solver.dt`` the step, on the inertial formulation's state
(:mod:`tricontact.sim.dynamics.inertial`).  A step takes the constraint forces ``G^T lambda`` linear in time over
it, advances the modes exactly by variation of constants (:func:`phi_functions`, :func:`damped_weights`), the
cart by the same weights at Omega = 0 and its rotation by the mean angular momentum, and solves the step-end
positions and velocities onto the contact rows of paper Eq. 15-17 by Newton's method, so the step is its own
projection.  The derivation, each body's rows and the applied forces: ``docs/trig-step.md``.  The step itself is
:mod:`tricontact.sim.kernel` (its constants from :meth:`TrigCore.kernel_constants`); the solver
that runs it, :class:`tricontact.sim.integrators.trig.ConstrainedTrig`.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..bodies.drive import prescribed_drive
from ..bodies.surface_points import sine_tables
from ..scenes.methods import TRANSVERSE_BASES
from ..dynamics.inertial import feet_b2, layout_of
from ..model import Model
from ..observables.energy_balance import PIECE_PHASE, WORK_NODES, gauss_nodes

#: Residual (m) at which the material point of a foot on a body with in-plane mode components (the
#: truss) is taken as found: a tenth of :data:`POSITION_TOL`, so that the rows are exact to it.
MATERIAL_TOL = 1e-13
#: Newton iterations for a foot's material point (quadratic from the last step's point: 2-3 suffice).
MATERIAL_MAX_ITER = 20
#: Change of the applied end force (the drive's and the moving base's generalised force's largest component,
#: N) between two Newton iterates at which it is taken as settled: its effect on the step's end (h^2/6 per
#: unit modal mass, h^2/(6 m) on the cart) is below 1e-14 m on the MT's truss at 0.05 s.  (The base's
#: fictitious forces depend on the end velocities through the Coriolis terms, 2 omega = 0.02 1/s on
#: paper-rotating-base: each iterate shrinks their change by ~h omega, so they settle with the contact rows.)
DRIVE_FORCE_TOL = 1e-9
#: Below this |h_omega| = |h Omega| the phi-functions are summed as series: 1 - cos and
#: h_omega - sin lose about 2 log10(1/h_omega) digits; at 0.2 the directly computed c3 keeps ~1e-14
#: relative and the series' first omitted term (h_omega^14/17!) is below 1e-25.
SERIES_H_OMEGA = 0.2
#: Terms of the series.
SERIES_TERMS = 7
#: Step-end position residual (max |g|, m) at which Newton stops: six orders below the
#: 1e-6 m accuracy the method is run for, and not accumulated (every step end is solved
#: onto the constraints afresh); each further order costs about one more iteration.
POSITION_TOL = 1e-12
#: Step-end velocity residual (max |g'|, m/s) at which Newton stops: over a step of at most
#: a few seconds it moves a foot off the surface by well under 1e-9 m, which the next step's
#: position equations remove (1e-12 m/s would cost a third iteration per step).
VELOCITY_TOL = 1e-10
#: The same for ``trig6``: a residual left at a step end is biased (the predictor's error has a sign) and its
#: effect on the free coordinate (the cart's X along the rail) adds up over the steps; at this tol order 6 holds
#: down to the rounding (docs/performance.md).
VELOCITY_TOL_LONG = 1e-13
#: A Newton iteration that shrinks the residual by less than this factor rebuilds the Jacobian
#: at the current end rows (the contact normals turned within the step).
SLOW_RATE = 0.5
#: Newton iterations allowed per step (each O(NM)); beyond, the step fails cleanly.
NEWTON_MAX_ITER = 25
#: Fixed-point iterations for the mid rotation per Newton iteration, and their tolerance
#: (rad/s on w_bar; the cart turns at ~1e-3 rad/s, each iteration gains ~h |omega|).
ROTATION_MAX_ITER = 20
ROTATION_TOL = 1e-17
#: A step turning the cart by more than this (rad) is a diverging iteration (the cart turns
#: by milliradians per step at the steps this method is stable for).
ROTATION_MAX_ANGLE = 1.0
#: The works a step integrates (:func:`tricontact.sim.kernel.forces._substep_work`): the drive's, the damping's dissipation, the base's,
#: the ``[load]``'s.
N_WORKS = 4
#: A last step shorter than this fraction of dt is merged into the one before it.
DT_SNAP = 1e-9
#: Yoshida's triple jump: substeps g1 h, g2 h, g1 h give order 4 from a symmetric order-2 step.
_G1 = 1.0 / (2.0 - 2.0 ** (1.0 / 3.0))
#: The prescribed drive's row (``xi1 = s_ref(t)``, a rheonomic constraint on foot A's material x): the sixth
#: row when the model has one (:attr:`TrigCore.nr`), after the five of :func:`tricontact.sim.kernel.common._row_foot`.
DRIVE_ROW = 5
TRIPLE_JUMP = (_G1, 1.0 - 2.0 * _G1, _G1)
#: Kahan and Li's s9odr6a: nine symmetric substeps of order 6 (Math. Comp. 66, 1997, Table 3).
_KL = (0.39216144400731413928, 0.33259913678935943860, -0.70624617255763935981, 0.082213596293550800230,
       0.79854399093482996340)
KAHAN_LI_6 = _KL + _KL[-2::-1]
#: The substeps (fractions of the step) of each order's composition.
COMPOSITIONS = {2: (1.0,), 4: TRIPLE_JUMP, 6: KAHAN_LI_6}


def phi_functions(h_omega: np.ndarray):
    """``c1 = sin(h_omega)/h_omega``, ``c2 = (1 - cos h_omega)/h_omega^2``, ``c3 = (h_omega - sin h_omega)/h_omega^3`` elementwise.

    Even functions of h_omega, equal to 1, 1/2, 1/6 at 0; series below :data:`SERIES_H_OMEGA`.
    """
    h_omega = np.asarray(h_omega, dtype=float)
    x2 = h_omega * h_omega
    small = np.abs(h_omega) < SERIES_H_OMEGA
    out = []
    for shift in (1, 2, 3):
        series = np.zeros_like(h_omega)
        for k in reversed(range(SERIES_TERMS)):           # sum (-1)^k x^2k / (2k + shift)!
            series = series * (-x2) + 1.0 / math.factorial(2 * k + shift)
        out.append(series)
    with np.errstate(divide="ignore", invalid="ignore"):
        s, c = np.sin(h_omega), np.cos(h_omega)
        direct = (s / h_omega, (1.0 - c) / x2, (h_omega - s) / (x2 * h_omega))
    return tuple(np.where(small, ser, d) for ser, d in zip(out, direct))


#: Terms of the Taylor series of :func:`_expm_batch`, and the norm its matrices are scaled below: the
#: first omitted term is below 0.5^18 / 18! ~ 6e-22 of the result.
EXPM_TERMS, EXPM_NORM = 18, 0.5


def _expm_batch(M: np.ndarray) -> np.ndarray:
    """``exp(M_k)`` of a stack of small matrices (K, n, n) at once: scaling and squaring with a Taylor
    series (C. Moler and C. Van Loan, SIAM Rev. 45, 3-49, 2003, method 3), the whole stack in one pass
    (scipy's ``expm`` takes one matrix a call)."""
    norm = np.abs(M).sum(axis=1).max(axis=1)                  # the 1-norm of each
    squarings = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / EXPM_NORM))).astype(int)
    A = M / (2.0 ** squarings)[:, None, None]
    E = np.broadcast_to(np.eye(M.shape[1]), M.shape).copy()
    term = E.copy()
    for k in range(1, EXPM_TERMS + 1):
        term = term @ A / k
        E += term
    for _ in range(int(squarings.max(initial=0))):            # each matrix squared its own number of times
        more = squarings > 0
        E[more] = E[more] @ E[more]
        squarings = squarings - more
    return E


def damped_weights(h, Omega: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The exact step of damped modes ``eta'' + c eta' + Omega^2 eta = f(t)``, f linear in time over the
    step: rows ``(cos, msin, sin_over, cos_d, qa, qb, pa, pb)`` (8, NM) of :class:`_Weights`, from the
    exponential of the augmented matrix ``[[A h, h b, 0], [0, 0, 1], [0, 0, 0]]`` per mode (A =
    [[0, 1], [-Omega^2, -c]], b = e_2): its first two columns give exp(A h), the third ``h phi_1(A h) b``
    (the response to a constant force), the fourth ``h phi_2(A h) b`` (to the ramp f_b - f_a) (N. J. Higham,
    *Functions of Matrices*, 2008, Sec. 10.7.4; any h Omega, any damping).  ``h`` (K,) step lengths: (8, K, NM)."""
    hh = np.asarray(h, dtype=float)[..., None]
    M = np.zeros(hh.shape[:-1] + (Omega.size, 4, 4))
    M[..., 0, 1] = hh
    M[..., 1, 0] = -Omega * Omega * hh
    M[..., 1, 1] = -c * hh
    M[..., 1, 2] = hh
    M[..., 2, 3] = 1.0
    E = _expm_batch(M.reshape(-1, 4, 4)).reshape(M.shape)
    c1, c2 = E[..., :2, 2], E[..., :2, 3]
    return np.stack([E[..., 0, 0], E[..., 1, 0], E[..., 0, 1], E[..., 1, 1], c1[..., 0] - c2[..., 0], c2[..., 0],
                     c1[..., 1] - c2[..., 1], c2[..., 1]])


class _Weights:
    """The step-length-dependent constants of one step of length h (s, may be negative).

    ``eta_1 = cos eta + sin_over eta_dot + qa Fe_a + qb Fe_b`` and ``eta_1' = msin eta + cos_d eta_dot +
    pa Fe_a + pb Fe_b`` per mode; without damping ``cos_d = cos`` (the phi-functions), with damping
    ``c = 2 zeta Omega`` > 0 on some mode from :func:`damped_weights`.
    """

    def __init__(self, h: float, Omega: np.ndarray, damping: np.ndarray | None = None):
        self.h = h
        if damping is not None and np.any(damping > 0):
            (self.cos, self.msin, self.sin_over, self.cos_d, self.qa, self.qb, self.pa,
             self.pb) = damped_weights(h, Omega, damping)
            return
        h_omega = h * Omega
        c1, c2, c3 = phi_functions(h_omega)
        self.cos = self.cos_d = np.cos(h_omega)
        self.msin = -Omega * np.sin(h_omega)          # d/dt of cos: eta' row of the free flow
        self.sin_over = h * c1                    # sin(h_omega)/Omega
        self.qa, self.qb = h * h * (c2 - c3), h * h * c3
        self.pa, self.pb = h * (c1 - c2), h * c2


class TrigCore:
    """The model's constants as the trigonometric step reads them (docs/trig-step.md), and the step's weights.

    A configuration is ``(x (3,) m, R (3, 3), eta (NM,))``, velocities ``(v (3,) m/s,
    L (3,) kg m^2/s space-frame angular momentum, eta_dot (NM,))``, all in b1.
    """

    def __init__(self, model: Model):
        self.model = model
        basis = model.basis
        plate = getattr(basis, "plate", basis)   # a flexible cart's modes come after the plate's (WithCartModes)
        #: Whether the modes are transverse (``u = psi e3``: the feet's x, y are their material points);
        #: otherwise (the truss, a mode file with in-plane components) a foot's material point solves
        #: ``P + u_xy(P) eta = F_xy`` (:func:`tricontact.sim.kernel.points._material`).
        self.transverse = model.scene.plate.basis in TRANSVERSE_BASES and not getattr(plate, "in_plane", False)
        self.basis = basis
        #: A flexible cart in its mean axes (:func:`tricontact.sim.bodies.flexible_cart.mean_axes`): its free-free
        #: modes' displacements at the feet (3, 3, NM), b2, zero in the plate's columns, or None (a rigid cart).
        #: The feet from the mass centre are then ``s_k + Psi_k eta`` (the kernel's ``_feet``), every row has a modal
        #: part in the cart's columns (``d . R Psi_k``), and the plate's quantities are zero there.
        self.foot_modes = model.foot_modes
        #: The cart's modes: the last ``n_cart`` of the NM.
        self.n_cart = 0 if self.foot_modes is None else model.n_modes - model.n_plate_modes
        #: Whether ``xi`` and ``xi_dot`` between step ends are recomputed from the interpolated configuration
        #: (the truss's material points, a flexible cart's moving feet) instead of interpolated as the rigid
        #: cart's feet's x, y (``ConstrainedTrig.dense_states``).
        self.xi_from_configuration = not self.transverse or self.foot_modes is not None
        #: The modes' amplitudes the contacts see (the trig filter scales them): the sine tables' (the cart's
        #: columns 0), else 1 (mode shapes as the basis gives them).
        tables = sine_tables(basis)
        self.amp = 1.0 if tables is None else tables.amp.copy()
        self.Omega = np.sqrt(model.omega2)
        self.omega2 = model.omega2
        #: Modal damping 2 zeta Omega (NM,) 1/s, or None (the truss's ``damping_ratio``: exact in the step).
        self.damping = model.damping if model.damping is not None and np.any(model.damping > 0) else None
        #: The prescribed drive (:class:`tricontact.sim.bodies.drive.PrescribedDrive`) or None: its row
        #: :data:`DRIVE_ROW` holds ``xi1 = s_ref(t)``.
        self.prescribed = prescribed_drive(model)
        #: The MT's PD drive (:class:`tricontact.sim.bodies.drive.Controller`) or None: its force at the
        #: steps' ends joins the contact forces' linear-in-time interpolation
        #: (:func:`tricontact.sim.kernel.forces._drive_force`).
        self.controller = None if self.prescribed is not None else model.controller
        #: The drive's reference profile (PD or prescribed), or None.
        self.profile = None if model.controller is None else model.controller.profile
        #: The constraint rows: the five of :func:`tricontact.sim.kernel.common._row_foot`, and the prescribed drive's.
        self.nr = 6 if self.prescribed is not None else 5
        #: The ``[load]``'s constant generalised force (6 + NM,) on ``[x, rotation, eta]``, or None: the cart's
        #: ``F + m g`` at its mass centre (no moment), the plate's self-weight on the modes.
        self.load = None
        if model.load is not None:
            self.load = np.concatenate([model.load.force + model.mass * model.load.gravity, np.zeros(3),
                                        model.load.modal])
        #: The moving base (:class:`tricontact.sim.bodies.base_motion.MovingBase`) or None: its fictitious forces
        #: (:func:`tricontact.sim.kernel.forces._base_force`) join the applied forces of the state with the drive's.
        self.base = model.base
        self.m = model.mass
        self.Ib = model.inertia
        self.Ib_inv = model.inertia_inv
        self.s = feet_b2(model)                   # (3, 3) feet from the mass centre, b2
        self.yr = model.rail1_y
        #: Planar contact (xi (6,): the feet's x, y; no rail rows): docs/trig-step.md.
        self.planar = model.planar
        self.nm = model.n_modes
        self._slices = layout_of(model).slices()
        self._weights: dict[float, _Weights] = {}
        self._quadratures: dict[float, tuple] = {}
        self.newton_iterations = 0
        #: Newton's velocity stop, m/s (:data:`VELOCITY_TOL`; ``trig6`` sets :data:`VELOCITY_TOL_LONG`).
        self.velocity_tol = VELOCITY_TOL
        #: ``(kernel module, its constants of this core)`` (:meth:`kernel_constants`), or
        #: None before the first use.
        self.kernel_data = None

    def weights(self, h: float) -> _Weights:
        w = self._weights.get(h)
        if w is None:
            w = self._weights[h] = _Weights(h, self.Omega, self.damping)
        return w

    def quadrature(self, h: float) -> tuple[np.ndarray, np.ndarray, list]:
        """The work's rule over a step of length h (s, signed): nodes tau (Q,) s into the step, weights (Q,)
        s (summing to h), and the modes' :class:`_Weights` of length tau at each (the step's own motion
        there); Gauss-Legendre on pieces of at most :data:`PIECE_PHASE` rad of the top mode,
        :data:`WORK_NODES` nodes each (the runner's rule, :class:`tricontact.sim.observables.energy_balance.WorkSampler`)."""
        q = self._quadratures.get(h)
        if q is None:
            top = float(self.Omega.max()) if self.Omega.size else 0.0
            pieces = max(1, math.ceil(abs(h) * top / PIECE_PHASE))
            edges = h * np.arange(pieces + 1) / pieces
            nodes = [gauss_nodes(a, b, WORK_NODES) for a, b in zip(edges[:-1], edges[1:])]
            taus = np.concatenate([n[0] for n in nodes])
            q = self._quadratures[h] = (taus, np.concatenate([n[1] for n in nodes]),
                                        [_Weights(float(tau), self.Omega, self.damping) for tau in taus])
        return q

    def kernel_constants(self, kernel) -> KernelConstants:
        """This core's constants for the module ``kernel`` (:func:`_kernel_constants`), gathered once per module and
        kept: its material solves carry from one step to the next."""
        if self.kernel_data is None or self.kernel_data[0] is not kernel:
            self.kernel_data = (kernel, _kernel_constants(kernel, self))
        return self.kernel_data[1]


class KernelConstants(NamedTuple):
    """A :class:`TrigCore`'s constants for one kernel module (:meth:`TrigCore.kernel_constants`)."""
    #: The kernel's :class:`~tricontact.sim.kernel.System` (its material solves carry over steps).
    system: tuple
    #: Substep length h (s) -> the kernel's weight rows (8, NM) of :meth:`TrigCore.weights`.
    weights: dict
    #: Substep length h (s) -> the work's rule as the kernel's arrays (nodes, weights, modal weights).
    rules: dict
    #: The rule's placeholders (1, 1), (1, 1), (1, 1, 8, NM) where no work is tracked.
    no_rule: tuple
    #: The forces' placeholder (0, 2, 6 + NM) where none are recorded.
    no_forces: np.ndarray


def _kernel_constants(kernel, c: TrigCore) -> KernelConstants:
    """The constants of a :class:`TrigCore` ``c`` for the module ``kernel`` (:class:`KernelConstants`)."""
    f = kernel.writable
    basis, nm = c.model.basis, c.nm
    ncol = 6 + nm
    amp = np.array(np.broadcast_to(c.amp, c.Omega.shape), dtype=float)     # writable: one signature
    cart_feet = np.zeros((3, 3, nm)) if c.foot_modes is None else f(c.foot_modes, dtype=float)
    body = kernel.Body(not c.transverse, f(c.s, dtype=float), float(c.yr), amp, bool(c.planar), int(c.n_cart),
                       cart_feet, kernel.surface_of(basis.kernel_table()))

    new_material = getattr(kernel.new_material, "py_func", kernel.new_material)   # its Python source, not a call
    d = c.controller
    gains = (0.0,) * 4 if d is None else (float(d.feedforward_mass), float(d.kp), float(d.kd), float(d.max_force))
    ctl = kernel.Control(d is not None, *gains, c.load is not None, c.prescribed is not None)
    tol = kernel.Tolerances(POSITION_TOL, c.velocity_tol, SLOW_RATE, ROTATION_TOL, ROTATION_MAX_ANGLE,
                            MATERIAL_TOL, DRIVE_FORCE_TOL)
    lim = kernel.Limits(NEWTON_MAX_ITER, ROTATION_MAX_ITER, MATERIAL_MAX_ITER)
    lay = np.array([c._slices[name].start for name in kernel.LAYOUT], dtype=np.int64)
    system = kernel.System(float(c.m), f(c.Ib, dtype=float), f(c.Ib_inv, dtype=float), body, new_material(nm),
                           new_material(nm), lay, float(basis.length_x), float(basis.length_y), tol, lim, ctl,
                           _base_constants(kernel, c), np.zeros(ncol) if c.load is None else f(c.load, dtype=float),
                           np.zeros(nm) if c.damping is None else f(c.damping, dtype=float))
    return KernelConstants(system, {}, {}, (np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1, 8, nm))),
                           np.zeros((0, 2, ncol)))



def _base_constants(kernel, core):
    """The moving base's :class:`~tricontact.sim.kernel.Base` of a :class:`TrigCore` (placeholders
    and ``on`` False without one)."""
    f, nm = kernel.writable, core.nm
    moments = np.zeros((5, 3))
    if core.base is None:
        law = kernel.BaseLaw(False, False, np.zeros(3), np.zeros(3), 0.0, 0.0, np.zeros(3), False, 0.0, 0.0, 0.0, 0.0)
        plate = (np.zeros((3, nm)), np.zeros((3, 3, nm)), np.zeros((1, 1, 1, 1)), np.zeros((3, 3), dtype=np.int64))
    else:                       # its law and the plate's modal invariants
        bm, pl = core.base.motion, core.base.plate
        law = kernel.BaseLaw(bool(bm.rotates), bool(bm.translates), f(bm.axis, dtype=float),
                             f(bm.centre, dtype=float), float(bm.rate), float(bm.angular_acceleration),
                             f(bm.direction, dtype=float), bm.law == "sinusoid", float(bm.velocity),
                             float(bm.acceleration), float(bm.amplitude), float(bm.frequency))
        plate = (f(pl.A, dtype=float), f(pl.E, dtype=float), f(pl.K, dtype=float),
                 f(np.any(pl.K != 0.0, axis=(2, 3)), dtype=np.int64))
        moments[0, 0], moments[1], moments[2:] = pl.mass, pl.first, pl.second
    return kernel.Base(core.base is not None, law, *plate, f(core.Ib, dtype=float), moments,
                       f(core.omega2, dtype=float), np.zeros((5, 3)), np.zeros((4, 3, 3)), np.zeros(6 + nm),
                       np.zeros(nm), np.zeros((3, 3, 3)), np.zeros((4, 3)))


def _linear_force_flow(s, h, e0, d0, fa, fb, Omega, damping=None):
    """Modes at time s into a step of length h under the force ``fa + (fb - fa) s/h``: one sample (s, h
    floats; e0, d0, fa, fb (NM,)) or K samples each in its own step (s, h (K,); the others (K, NM)); damped
    modes through the weights of :func:`damped_weights` of length s."""
    many = np.ndim(s) > 0
    if many:
        s, h = np.asarray(s, dtype=float)[:, None], np.asarray(h, dtype=float)[:, None]
    if damping is not None and np.any(damping > 0):
        cos, msin, sin_over, cos_d, qa, qb, pa, pb = damped_weights(s[:, 0] if many else s, Omega, damping)
        fs = fa + (fb - fa) * (s / h)
        return cos * e0 + sin_over * d0 + qa * fa + qb * fs, msin * e0 + cos_d * d0 + pa * fa + pb * fs
    h_omega = s * Omega
    c1, c2, c3 = phi_functions(h_omega)
    cs, sn = np.cos(h_omega), np.sin(h_omega)
    df = (fb - fa) / h
    e = cs * e0 + s * c1 * d0 + s * s * c2 * fa + s ** 3 * c3 * df
    ed = -Omega * sn * e0 + cs * d0 + s * c1 * fa + s * s * c2 * df
    return e, ed
