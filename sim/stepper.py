"""The stepper: owns the change of state, in the manner of scipy's ``OdeSolver``.

Contract (every stepper in this package keeps it):

1. ``Stepper(model, y0, t0, t_bound, ...)`` starts at a state on the constraints.
2. ``step()`` advances by one accepted step.  ``t`` and ``y`` change only when a
   step is accepted and, if the method projects, after the projection.
3. ``status`` is ``"running"``, ``"finished"`` (``t == t_bound``) or ``"failed"``;
   after a failure ``step()`` refuses to run (raises ``RuntimeError``) and
   ``stopped`` holds the :class:`~sim.errors.RunStopped` that explains it.
4. Counters: ``nfev`` right-hand-side evaluations, ``nsteps`` accepted steps,
   ``nprojections`` projections and ``nnewton`` Gauss-Newton iterations in them.
5. ``dense_output()`` interpolates the last accepted step (its end is the
   committed, projected state).
6. Limits: ``max_steps`` accepted steps and ``max_wall_time`` seconds of wall
   clock; reaching either fails with :class:`~sim.errors.LimitReached`.

The default method is scipy's DOP853 (Hairer, Norsett and Wanner, *Solving ODEs
I*, Sec. II.10) on the index-1 equations, with geometric constraint control after
every accepted step (Yoon et al., paper Ref. 17): positions and velocities
projected back onto the constraints, so the constraint residual stays at rounding
level however long the run.
"""
from __future__ import annotations

import time

import numpy as np
from scipy.integrate import DOP853, RK45
from scipy.optimize import brentq

from .assembly import ProjectionStats, check_on_plate, plate_margin, project
from .dynamics import rhs
from .errors import ContactLeftPlate, LimitReached, NonFiniteState, RunStopped, StepSizeCollapse
from .model import Model

#: scipy solver class of each method name.
METHOD_CLASSES = {"dop853": DOP853, "rk45": RK45}
#: Absolute tolerance per unit of relative tolerance: components are m, rad,
#: sqrt(kg) m and their rates; 1e-2 puts the absolute floor at 1 % of the
#: relative one, below the size of any angle or modal amplitude that matters.
ATOL_PER_RTOL = 1e-2


class Stepper:
    """One integration from ``t0`` towards ``t_bound`` (see the module contract).

    Parameters
    ----------
    model : Model
    y0 : (2n + 4,) flat state on the constraints
    t0, t_bound : float, s
    method : str
        Key of :data:`METHOD_CLASSES`.
    tol : float
        Local relative error tolerance (absolute: ``tol * ATOL_PER_RTOL``).
    projection : bool
        Project onto the constraints after every accepted step.
    max_steps : int
    max_wall_time : float, s
    """

    def __init__(self, model: Model, y0, t0: float, t_bound: float, method: str = "dop853",
                 tol: float = 1e-10, projection: bool = True, max_steps: int = 2_000_000,
                 max_wall_time: float = 3600.0):
        self.model = model
        self.method = method
        self.projection = projection
        self.max_steps = max_steps
        self.max_wall_time = max_wall_time
        self.nfev = 0
        self.nsteps = 0
        self._proj = ProjectionStats()
        self.status = "running" if t_bound > t0 else "finished"
        self.stopped: RunStopped | None = None
        #: After a failure: the last time up to which ``dense_output()`` is still valid, s.
        self.valid_until = t0
        self._started = time.perf_counter()
        y0 = np.array(y0, dtype=float)
        self._t_start, self._y_start = float(t0), y0
        self._solver = None
        try:
            if not np.all(np.isfinite(y0)):
                raise NonFiniteState(t0, "the initial state is non-finite")
            self._solver = METHOD_CLASSES[method](self._fun, t0, y0, t_bound, rtol=tol,
                                                  atol=tol * ATOL_PER_RTOL)
        except RunStopped as exc:        # the right-hand side already fails at t0
            self.status = "failed"
            self.stopped = exc

    @property
    def nprojections(self) -> int:
        return self._proj.projections

    @property
    def nnewton(self) -> int:
        return self._proj.newton_iterations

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

    def _fun(self, t, y):
        self.nfev += 1
        f = rhs(self.model, t, y)
        if not np.all(np.isfinite(f)):
            what = "state" if not np.all(np.isfinite(y)) else "right-hand side"
            raise NonFiniteState(t, f"the {what} became non-finite")
        return f

    def step(self) -> None:
        """Advance by one accepted step, or fail with ``stopped`` set."""
        if self.status != "running":
            raise RuntimeError(f"step() called on a stepper whose status is {self.status!r}")
        s = self._solver
        try:
            message = s.step()
            if s.status == "failed":
                raise StepSizeCollapse(s.t, f"step size collapsed ({message})")
            if not np.all(np.isfinite(s.y)):
                raise NonFiniteState(s.t, "the state became non-finite")
            if self.projection:
                y_new = project(self.model, s.y, self._proj, s.t)
                if y_new is not s.y:
                    s.y = y_new
                    s.f = self._fun(s.t, y_new)
            check_on_plate(self.model, s.y, s.t)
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
        except RunStopped as exc:
            self.status = "failed"
            self.stopped = exc
            self.valid_until = self.t_old
            return
        self.status = "finished" if s.status == "finished" else "running"

    def _leaving_time(self) -> float:
        """Time within the last step at which a contact point reached the plate's edge."""
        dense = self._solver.dense_output()
        xi = self.model.layout.xi

        def margin(t: float) -> float:
            return plate_margin(self.model, dense(t)[xi])

        t0, t1 = float(self._solver.t_old), float(self._solver.t)
        if margin(t0) < 0:
            return t0
        return brentq(margin, t0, t1, xtol=1e-12)

    def _leaving_message(self, t: float) -> str:
        try:
            check_on_plate(self.model, self._solver.dense_output()(min(t + 1e-9, self._solver.t)), t)
        except ContactLeftPlate as exc:
            return exc.reason
        return "a contact point left the plate"

    def dense_output(self):
        """Interpolant of the last accepted step, callable on times in [t_old, t]."""
        return self._solver.dense_output()
