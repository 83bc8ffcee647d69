"""The stepper: owns the change of state, in the manner of scipy's ``OdeSolver``.

Contract (every method in this package keeps it):

1. ``Stepper(model, y0, t0, t_bound, ...)`` starts at a state on the constraints.
2. ``step()`` advances by one accepted step.  ``t`` and ``y`` change only when a
   step is accepted and, if the stabilisation corrects states, after the correction.
3. ``status`` is ``"running"``, ``"finished"`` (``t == t_bound``) or ``"failed"``;
   after a failure ``step()`` refuses to run (raises ``RuntimeError``) and
   ``stopped`` holds the :class:`~tricontact.sim.core.errors.RunStopped` that explains it.
4. Counters: ``nfev`` right-hand-side evaluations, ``nsteps`` accepted steps,
   ``nprojections`` corrected states and ``nnewton`` Newton iterations (those of the
   projections and of implicit stage equations).
5. ``dense_output()`` interpolates the last accepted step (its end is the
   committed, corrected state).
6. Limits: ``max_steps`` accepted steps and ``max_wall_time`` seconds of wall
   clock; reaching either fails with :class:`~tricontact.sim.core.errors.LimitReached`.

Methods (``METHODS``): scipy's ``solve_ivp`` family -- ``dop853`` (Hairer, Norsett
and Wanner, *Solving ODEs I*, Sec. II.10; the default), ``rk45``, ``radau``,
``bdf``, ``lsoda``; the fixed-step ``rk4`` and ``midpoint`` (A-stable, symmetric;
:mod:`tricontact.sim.integrators.fixed_step`); and ``nullspace``, DOP853 on independent coordinates
(:class:`~tricontact.sim.integrators.formulations.NullSpace`), exact on the constraints at every stage; and
``trig``/``trig4`` (:mod:`tricontact.sim.integrators.trig`), the plate's modes exact, steps not bound by the top mode.

Stabilisation (``STABILIZATIONS``), for the index-1 forms:

* ``none`` -- plain index-1 integration: the constraints drift;
* ``baumgarte`` -- Baumgarte's feedback in the acceleration constraints
  (J. Baumgarte, *Comput. Methods Appl. Mech. Eng.* 1, 1-16, 1972), gains alpha,
  beta in 1/s;
* ``projection`` -- geometric constraint control (S. Yoon, R. M. Howe and D. T.
  Greenwood, *J. Mech. Des.* 116, 1058-1064, 1994; paper Ref. 17): after each
  accepted step positions, then velocities, brought back onto the constraints;
* ``energy`` -- geometric plus energy constraint control (Yoon et al.): after the
  projection the rates are scaled so the total energy equals its initial value.
  Scaling all rates by one factor keeps every (linear, homogeneous) velocity
  constraint and is the smallest change in the kinetic-energy metric that
  restores the energy integral of this conservative system.  Where the strain
  energy alone exceeds the initial energy (at a loose tolerance near a turning
  point) no scaling of the rates can restore it; the step is left as projected and
  counted in ``nenergy_skipped``.
"""
from __future__ import annotations

import time

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK45, Radau
from scipy.optimize import brentq

from ..dynamics.assembly import ProjectionStats, check_xi_on_plate, plate_margin
from ..bodies.drive import prescribed_drive, rhs_breakpoints
from ..core.errors import (ContactLeftPlate, FootLiftsOff, InputError, LimitReached, NonFiniteState, RunStopped,
                           StepSizeCollapse)
from ..observables.channels import normal_forces
from .fixed_step import RK4, ImplicitMidpoint
from .formulations import FORMULATIONS, Formulation, NullSpace
from ..scenes.methods import FIXED_STEP, TRIG_METHODS, check_combination
from ..model import Model
from .trig import ConstrainedTrig, ConstrainedTrig4, ConstrainedTrig6, TrigInertial
from .trig_core import N_WORKS

#: Integrator class of each method name (``nullspace`` integrates with DOP853; ``auto`` is
#: resolved per scene by :class:`~tricontact.sim.runner.Simulation`, and means DOP853 if it gets here).
METHOD_CLASSES = {"auto": DOP853, "dop853": DOP853, "rk45": RK45, "radau": Radau, "bdf": BDF, "lsoda": LSODA,
                  "rk4": RK4, "midpoint": ImplicitMidpoint, "nullspace": DOP853,
                  "trig": ConstrainedTrig, "trig4": ConstrainedTrig4, "trig6": ConstrainedTrig6}
#: Absolute tolerance per unit of relative tolerance: components are m, rad,
#: sqrt(kg) m and their rates; 1e-2 puts the absolute floor at 1 % of the
#: relative one, below the size of any angle or modal amplitude that matters.
ATOL_PER_RTOL = 1e-2
#: Smallest kinetic energy (J) the energy control will rescale; below it, it skips.
ENERGY_MIN_KINETIC = 1e-12
#: Unilateral contacts: the lift-off time is the least normal force's zero within the step, found
#: to this many seconds (as a foot's leaving the plate).
LIFT_OFF_XTOL = 1e-12
#: ... and the feet lifting off are those within this fraction of the largest normal force of the
#: least one (two feet whose forces cross zero together by symmetry, A and B in the paper scene at 1e-4).
LIFT_OFF_FORCE_TOL = 1e-9


def _lift_off_text(mask: np.ndarray) -> str:
    """``"foot B lifts off"`` / ``"feet A and B lift off"`` for the feet (A, B, C) marked in ``mask`` (3,)."""
    names = [p for p, m in zip("ABC", mask) if m]
    feet = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    if len(names) == 1:
        return f"foot {feet} lifts off (its normal force would turn tensile; rails.unilateral = true)"
    return f"feet {feet} lift off (their normal forces would turn tensile; rails.unilateral = true)"


#: A time within this fraction of a step end (of 1 s) is that step end, for :meth:`Stepper.works_at` (the
#: samples' grid against the steps' accumulated ends: a few ulps apart).
WORK_TIME_TOL = 1e-9


#: Where a trig solver keeps W_drive among its ``N_WORKS`` works (the order :func:`work_terms` undoes).
TRIG_DRIVE_WORK = 0


def work_terms(works) -> np.ndarray:
    """``(W_base, W_drive, D_damping, W_load)`` (..., 4) J of the ``(W_drive, D_damping, W_base, W_load)`` (...,
    ``N_WORKS``) a trig solver integrates (:meth:`Stepper.track_work`)."""
    works = np.asarray(works, dtype=float)
    return works[..., [2, 0, 1, 3]]


class Stepper:
    """One integration from ``t0`` towards ``t_bound`` (see the module contract).

    Parameters
    ----------
    model : Model
    y0 : flat state of ``formulation`` on the constraints
    t0, t_bound : float, s
    method : str
        Key of :data:`METHOD_CLASSES`.
    tol : float
        Local relative error tolerance of adaptive methods (absolute: ``tol * ATOL_PER_RTOL``).
    stabilization : str
        One of :data:`STABILIZATIONS`.
    formulation : Formulation
        How ``y0`` is laid out; defaults to the eliminated formulation.
    dt : float, optional
        Step of fixed-step methods, s.
    baumgarte : (alpha, beta), 1/s

    The run's limits and the trigonometric methods' options are the scene's (``model.scene.solver``, where
    :class:`tricontact.sim.runner.Simulation` puts its overrides): ``max_steps``, ``max_wall_time`` s, ``kernel``
    (:data:`tricontact.sim.scenes.methods.KERNELS`) and ``trig_filter``
    (:data:`tricontact.sim.scenes.methods.TRIG_FILTERS`).
    """

    def __init__(self, model: Model, y0, t0: float, t_bound: float, method: str = "dop853",
                 tol: float = 1e-9, stabilization: str = "projection", formulation: Formulation | None = None,
                 dt: float | None = None, baumgarte: tuple[float, float] = (1.0, 1.0)):
        self.formulation = formulation or FORMULATIONS["eliminated"]
        check_combination(method, stabilization, "eliminated" if method == "nullspace" else self.formulation.name, dt)
        sv = model.scene.solver
        kernel, trig_filter = sv.kernel, sv.trig_filter
        self.model = model
        self.method = method
        self.stabilization = stabilization
        self.baumgarte = baumgarte
        self.max_steps = sv.max_steps
        self.max_wall_time = sv.max_wall_time
        self.nfev = 0
        self.nsteps = 0
        self.nprojections = 0
        self.nenergy_skipped = 0
        self._proj = ProjectionStats()
        self.status = "running" if t_bound > t0 else "finished"
        self.stopped: RunStopped | None = None
        #: The prescribed travel's impulsive stops so far (:meth:`_restart_at_breakpoint`): ``(t, dW)``, the
        #: time (s) and the work of the stop's impulse on the system (J, <= 0: the energy the plastic impact took).
        self.stops: list[tuple[float, float]] = []
        #: After a failure: the last time up to which ``dense_output()`` is still valid, s.
        self.valid_until = t0
        self._started = time.perf_counter()
        y0 = np.array(y0, dtype=float)
        self._t_start, self._y_start = float(t0), y0
        self._solver = None
        self._velocity_index = self.formulation.velocity_index(model)
        #: Unilateral contacts (``rails.unilateral``): every step end's normal forces are checked.
        self._unilateral = bool(model.scene.rails.unilateral)
        try:
            if not np.all(np.isfinite(y0)):
                raise NonFiniteState(t0, "the initial state is non-finite")
            self.energy0 = self.formulation.energy(model, y0)
            if self._unilateral:         # a foot already pulling at t0 lifts off there
                self._check_contacts(y0, t0)
            options = {"dt": dt} if method in FIXED_STEP else {"rtol": tol, "atol": tol * ATOL_PER_RTOL}
            if method in TRIG_METHODS:      # tricontact.sim.integrators.trig needs the plate and the cart, not just f(t, y)
                options.update(model=model, kernel=kernel, trig_filter=trig_filter, run_end=float(t_bound))
            elif trig_filter != "none":
                raise InputError("solver.trig_filter", trig_filter, f"filters the contacts of the trigonometric "
                                 f"methods (trig, trig4, trig6), not of {method}")
            self._options, self._t_final = options, float(t_bound)
            #: Times in (t0, t_bound) where the right-hand side jumps (a drive's reference corners,
            #: :func:`tricontact.sim.bodies.drive.rhs_breakpoints`): a step ends on each, and the method restarts there.
            self._breaks = [b for b in rhs_breakpoints(model) if t0 < b < t_bound]
            self._solver = METHOD_CLASSES[method](self._fun, t0, y0, self._segment_end(t0), **options)
        except RunStopped as exc:        # the right-hand side already fails at t0
            self.status = "failed"
            self.stopped = exc

    @property
    def nnewton(self) -> int:
        return self._proj.newton_iterations + getattr(self._solver, "nnewton", 0)

    @property
    def t(self) -> float:
        return float(self._solver.t) if self._solver else self._t_start

    @property
    def t_old(self) -> float:
        old = self._solver.t_old if self._solver else None
        return self._t_start if old is None else float(old)

    @property
    def y(self) -> np.ndarray:
        """Committed state; a read-only view."""
        y = (self._solver.y if self._solver else self._y_start).view()
        y.setflags(write=False)
        return y

    @property
    def step_size(self) -> float | None:
        return self._solver.step_size if self._solver else None

    #: Latest time the right-hand side is evaluated at in the current segment (:meth:`_segment_end`).
    _t_cap = np.inf

    def _fun(self, t, y):
        self.nfev += 1
        if t > self._t_cap:     # the segment's last stages: the left limit of a jump at its end
            t = self._t_cap
        if self.stabilization == "baumgarte":
            f = self.formulation.rhs_baumgarte(self.model, t, y, *self.baumgarte)
        else:
            f = self.formulation.rhs(self.model, t, y)
        if not np.all(np.isfinite(f)):
            what = "state" if not np.all(np.isfinite(y)) else "right-hand side"
            raise NonFiniteState(t, f"the {what} became non-finite")
        return f

    def _correct(self, t: float, y: np.ndarray) -> np.ndarray:
        """Projection and energy control of a step's end state (Yoon et al.)."""
        y_new = self.formulation.project(self.model, y, t, self._proj)
        if self.stabilization == "energy":
            model, form = self.model, self.formulation
            eta = form.eta(model, y_new)
            potential = 0.5 * float((model.omega2 * eta) @ eta)
            kinetic = form.energy(model, y_new) - potential
            target = self.energy0 - potential
            if kinetic > ENERGY_MIN_KINETIC and target > 0:
                y_new = np.array(y_new)
                y_new[self._velocity_index] *= np.sqrt(target / kinetic)
            else:
                self.nenergy_skipped += 1
        return y_new

    def step(self) -> None:
        """Advance by one accepted step, or fail with ``stopped`` set."""
        if self.status != "running":
            raise RuntimeError(f"step() called on a stepper whose status is {self.status!r}")
        try:
            s = self._restart_at_breakpoint()
            message = s.step()
            if s.status == "failed":
                raise StepSizeCollapse(s.t, f"step size collapsed ({message})")
            if not np.all(np.isfinite(s.y)):
                raise NonFiniteState(s.t, "the state became non-finite")
            if self.stabilization in ("projection", "energy"):
                y_new = self._correct(s.t, s.y)
                if y_new is not s.y:
                    self.nprojections += 1
                    s.y = y_new
                    s.f = self._fun(s.t, y_new)
            self._check_on_plate(s.y, s.t)
            if self._unilateral:
                self._check_contacts(s.y, s.t)
            self.nsteps += 1
            if self.nsteps >= self.max_steps and s.status == "running":
                raise LimitReached(s.t, f"reached solver.max_steps = {self.max_steps}")
            if time.perf_counter() - self._started > self.max_wall_time and s.status == "running":
                raise LimitReached(s.t, f"reached solver.max_wall_time = {self.max_wall_time:g} s")
        except ContactLeftPlate:
            self.status = "failed"
            self.valid_until = self._leaving_time()
            self.stopped = ContactLeftPlate(self.valid_until, self._leaving_message(self.valid_until))
            return
        except FootLiftsOff:
            self.status = "failed"
            self.valid_until = self._lift_off_time()
            self.stopped = FootLiftsOff(self.valid_until, self._lift_off_reason(self.valid_until))
            return
        except RunStopped as exc:
            self.status = "failed"
            self.stopped = exc
            # A limit stops after a good step: its samples are kept; otherwise the step is not.
            self.valid_until = self.t if isinstance(exc, LimitReached) else self.t_old
            return
        self.status = "finished" if s.status == "finished" and s.t >= self._t_final else "running"

    def track_work(self) -> bool:
        """Let the solver integrate the work of the drive and damping in its own steps, if it can
        (``trig``, ``trig4``: ``ConstrainedTrig.track_work``), from the start (before any step);
        whether it does.  Then :meth:`works_at` gives the work at its step ends."""
        if self._solver is None or not hasattr(self._solver, "track_work") or self.nsteps:
            return False
        self._solver.track_work = True
        self._options["track_work"] = True
        return True

    def works_at(self, t: float) -> np.ndarray | None:
        """``(W_base, W_drive, D_damping, W_load)`` (4,) J from the start to t (s), the last step's start or
        end, integrated by a solver that tracks it (:meth:`track_work`); else None (nan at another time)."""
        s = self._solver
        if not getattr(s, "track_work", False):
            return None
        near = lambda a: a is not None and abs(t - a) <= WORK_TIME_TOL * max(1.0, abs(t))   # noqa: E731
        return work_terms(s.works if near(s.t) else s.works_old if near(s.t_old) else np.full(N_WORKS, np.nan))

    def ready_kernel(self) -> bool:
        """Load a compiled inner loop of the solver now, if it has one (``trig``, ``trig4``:
        ``ConstrainedTrig.ready_kernel``); whether its single steps take it."""
        ready = getattr(self._solver, "ready_kernel", None)
        return bool(ready()) if ready is not None else False

    def _restart_at_breakpoint(self):
        """The solver, restarted on a breakpoint its segment ended on (the work it tracks carried on)."""
        s = self._solver
        if s.status == "finished" and s.t < self._t_final:
            old, y, work = s, s.y, 0.0
            drive = prescribed_drive(self.model)
            jump = drive.profile.velocity_after(s.t) if drive is not None else None
            if jump is not None:        # a buffer stop: its plastic impact, and the work of its impulse
                y = self.formulation.stop(self.model, s.y, jump)
                work = self.formulation.energy(self.model, y) - self.formulation.energy(self.model, s.y)
                self.stops.append((float(s.t), work))
            s = self._solver = METHOD_CLASSES[self.method](self._fun, old.t, y, self._segment_end(old.t),
                                                           **self._options)
            if getattr(old, "track_work", False):
                impulse = np.zeros(N_WORKS)
                impulse[TRIG_DRIVE_WORK] = work
                s.start_works(old.works, impulse)
        return s

    def breakpoints(self) -> list[float]:
        """The times (s) where the method restarts (:func:`tricontact.sim.bodies.drive.rhs_breakpoints` inside the run)."""
        return list(self._breaks)

    def advance_sampling(self, times: np.ndarray, n_steps: int, out: np.ndarray) -> tuple[int, np.ndarray]:
        """Up to ``n_steps`` steps in one batch (:meth:`advance_many`, ``out`` its rows) and the states (K, len(y))
        at the first K of the increasing ``times`` (all after :attr:`t`) that the steps done reach, each from the
        dense output of the step holding it (``ConstrainedTrig.dense_steps`` and ``dense_states``, K at once): the
        samples between step ends of a ``dt`` that does not divide ``dt_out``, at a batch's cost.  Returns
        ``(steps done, states)``."""
        t_start, y_start = self.t, self.y.copy()
        forces = np.empty((n_steps, 2, self._solver.n_force))
        ends = np.empty(n_steps)
        done = self.advance_many(n_steps, out, None, forces, ends)
        if done == 0:
            return 0, np.empty((0, y_start.size))
        ends = ends[:done]
        times = times[:int(np.searchsorted(times, ends[-1], side="right"))]
        # The steps holding the samples (ends[k - 1] < t <= ends[k]), each step's part of the dense output once.
        k, per_sample = np.unique(np.searchsorted(ends, times, side="left"), return_inverse=True)
        starts, start_states = ends[np.maximum(k - 1, 0)], out[np.maximum(k - 1, 0)]
        starts[k == 0], start_states[k == 0] = t_start, y_start
        solver = self._solver
        steps = solver.dense_steps(starts, start_states, ends[k], out[k], forces[k, 0], forces[k, 1])
        return done, solver.dense_states(times, tuple(a[per_sample] for a in steps))

    def step_grid(self) -> tuple[float, float] | None:
        """``(t0, dt)`` of a solver whose step ends are ``t0 + k dt`` and which batches steps
        (:meth:`advance_many`: ``trig``, ``trig4``, whose stabilisation is always "none"), else None."""
        return getattr(self._solver, "t_grid", None)

    def advance_many(self, n_steps: int, out: np.ndarray, works_out: np.ndarray | None = None,
                     forces_out: np.ndarray | None = None, times_out: np.ndarray | None = None) -> int:
        """Up to ``n_steps`` steps in one call of a solver that batches them (``trig``, ``trig4``):
        the state after each into the rows of ``out`` (>= n_steps, len(y)); returns the number done.

        The batch stops before a step that would fail, one step before the step limit, or at the
        bound, so that the next :meth:`step` does the failing or last step with every check and
        stop of this class; the wall-clock limit is checked after the batch (its steps are kept).
        A solver without batches does none (returns 0), nor does a run with unilateral contacts (every step's
        normal forces are checked, :meth:`step`).  ``works_out`` (rows of ``out``, ``N_WORKS``): the tracked work
        ``(W_drive, D_damping)`` after each step (:meth:`track_work`); ``forces_out`` and ``times_out`` each step's
        generalised constraint forces at its ends and its end time (``ConstrainedTrig.advance_many``).  A breakpoint
        inside the batch restarts the method there, as :meth:`step` does, and the batch goes on.
        """
        n_steps = min(n_steps, self.max_steps - self.nsteps - 1)
        if self.step_grid() is None or n_steps <= 0 or self.status != "running" or self._unilateral:
            return 0
        done = 0
        while done < n_steps:
            part = self._restart_at_breakpoint().advance_many(
                n_steps - done, 1, out[done:], *(None if a is None else a[done:] for a in (works_out, forces_out,
                                                                                          times_out)))[0]
            done += part
            if part == 0 or not (self._solver.status == "finished" and self._solver.t < self._t_final):
                break
        self.nsteps += done
        if self._solver.status == "finished" and self._solver.t >= self._t_final:
            self.status = "finished"
        elif time.perf_counter() - self._started > self.max_wall_time:      # after good steps: all kept
            self.status = "failed"
            self.stopped = LimitReached(self.t, f"reached solver.max_wall_time = {self.max_wall_time:g} s")
            self.valid_until = self.t
        return done

    def _segment_end(self, t: float) -> float:
        """The first breakpoint after t, or the final bound; sets the time cap of the right-hand side.

        A segment ending on a breakpoint evaluates its right-hand side at most one ulp before
        it (``_t_cap``), so its last stage sees the left limit of the jump, not the next phase.
        """
        end = next((b for b in self._breaks if b > t), self._t_final)
        self._t_cap = float(np.nextafter(end, -np.inf)) if end < self._t_final else np.inf
        return end

    def _margin(self, y: np.ndarray) -> float:
        return plate_margin(self.model, self.formulation.xi(self.model, y))

    def _check_on_plate(self, y: np.ndarray, t: float) -> None:
        check_xi_on_plate(self.model, self.formulation.xi(self.model, y), t)

    def _leaving_time(self) -> float:
        """Time within the last step at which a contact point reached the plate's edge."""
        dense = self._solver.dense_output()

        def margin(t: float) -> float:
            return self._margin(dense(t))

        t0, t1 = float(self._solver.t_old), float(self._solver.t)
        if margin(t0) < 0:
            return t0
        return brentq(margin, t0, t1, xtol=1e-12)

    def _leaving_message(self, t: float) -> str:
        y = self._solver.dense_output()(min(t + 1e-9, self._solver.t))
        try:
            self._check_on_plate(y, t)
        except ContactLeftPlate as exc:
            return exc.reason
        return "a contact point left the plate"

    def _normal_forces(self, y: np.ndarray, t: float) -> np.ndarray:
        """fA_n, fB_n, fC_n (3,) N at the formulation's state y at time t (s)."""
        return normal_forces(self.model, self.formulation.outputs(self.model, y, t))

    def _check_contacts(self, y: np.ndarray, t: float) -> None:
        """Raise :class:`FootLiftsOff` when a foot's normal force at (t, y) is tensile (``rails.unilateral``)."""
        f = self._normal_forces(y, t)
        if np.min(f) < 0.0:
            raise FootLiftsOff(t, _lift_off_text(f < 0.0))

    def _lift_off_time(self) -> float:
        """Time within the last step at which the least normal force reached zero (the step's start
        if it was already tensile there: the initial state)."""
        dense = self._solver.dense_output()

        def least(t: float) -> float:
            return float(np.min(self._normal_forces(dense(t), t)))

        t0, t1 = float(self._solver.t_old), float(self._solver.t)
        if least(t0) <= 0.0:
            return t0
        return brentq(least, t0, t1, xtol=LIFT_OFF_XTOL)

    def _lift_off_reason(self, t: float) -> str:
        """Which feet lift off at t (s): those whose force is within :data:`LIFT_OFF_FORCE_TOL` of the least."""
        f = self._normal_forces(self._solver.dense_output()(t), t)
        return _lift_off_text((f < 0.0) | (f <= f.min() + LIFT_OFF_FORCE_TOL * max(1.0, float(np.max(np.abs(f))))))

    def dense_output(self):
        """Interpolant of the last accepted step, callable on times in [t_old, t]."""
        return self._solver.dense_output()


def make_formulation(model: Model, name: str, method: str, y_full: np.ndarray | None = None) -> Formulation:
    """The formulation object of a run (``nullspace`` builds one from the assembled state).

    What each formulation models was checked with the scene (:mod:`tricontact.sim.scenes.validate`)."""
    if method == "nullspace":
        return NullSpace(model, y_full)
    if method in TRIG_METHODS and name == "inertial":     # the same formulation, O(NM) output channels
        return TrigInertial(model)
    return FORMULATIONS[name]
