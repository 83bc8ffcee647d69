"""Fixed-step integrators written to scipy's ``OdeSolver`` contract.

* :class:`RK4` -- the classical explicit Runge-Kutta method of order 4 (Hairer,
  Norsett and Wanner, *Solving ODEs I*, Sec. II.1).  Stable for the undamped
  oscillators of the plate modes while ``h Omega_max < 2 sqrt(2) = 2.83``.
* :class:`ImplicitMidpoint` -- ``y1 = y0 + h f(t + h/2, (y0 + y1)/2)``: A-stable,
  symmetric (time-reversible) and symplectic, of order 2 (Hairer, Lubich and
  Wanner, *Geometric Numerical Integration*, Sec. II.1, VI.3).  The stage equation
  is solved by a simplified Newton iteration with a finite-difference Jacobian
  that is reused across steps and refreshed when the iteration converges slowly.

Both give cubic Hermite dense output between steps.  Counters: ``nfev`` (scipy's),
``nnewton`` (Newton iterations) and ``njev`` (Jacobian evaluations).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import DenseOutput, OdeSolver
from scipy.linalg import lu_factor, lu_solve

#: Newton iterations allowed per implicit-midpoint step (over all Jacobian refreshes).
NEWTON_MAX_ITER = 40
#: Jacobian refreshes allowed within one step.
JACOBIAN_MAX_REFRESH = 6
#: Convergence rate |dK_k| / |dK_k-1| above which the Jacobian is refreshed at the current iterate.
SLOW_RATE = 0.2
#: Newton convergence: update norm (RMS, scaled by ``1 + |y|``) below this.
NEWTON_TOL = 1e-13
#: Relative perturbation of the finite-difference Jacobian columns.
JACOBIAN_EPS = 1e-7


class HermiteDenseOutput(DenseOutput):
    """Cubic Hermite interpolant of a step from its end values and slopes."""

    def __init__(self, t_old, t, y_old, f_old, y, f):
        super().__init__(t_old, t)
        self.h = t - t_old
        self.y_old, self.f_old, self.y1, self.f1 = y_old, f_old, y, f

    def _call_impl(self, t):
        s = (np.atleast_1d(t) - self.t_old) / self.h
        out = cubic_hermite(s, self.h, self.y_old[:, None], self.f_old[:, None], self.y1[:, None], self.f1[:, None])
        return out[:, 0] if np.ndim(t) == 0 else out


def cubic_hermite(s, h, y0, f0, y1, f1):
    """The cubic through ``y0`` and ``y1`` with slopes ``f0`` and ``f1`` at the fraction ``s`` of a step of length h
    (every argument broadcast against the others: one step at K fractions, or K steps at one each)."""
    return ((2 * s**3 - 3 * s**2 + 1) * y0 + (s**3 - 2 * s**2 + s) * h * f0 + (3 * s**2 - 2 * s**3) * y1
            + (s**3 - s**2) * h * f1)


class _FixedStep(OdeSolver):
    """Common part: step size, end-of-step derivative, Hermite dense output."""

    def __init__(self, fun, t0, y0, t_bound, dt: float, **_ignored):
        super().__init__(fun, t0, y0, t_bound, vectorized=False)
        self.dt = float(dt)
        self.f = self.fun(self.t, self.y)
        self.nnewton = 0
        self.njev = 0
        self._old = None

    def _step_impl(self):
        h = min(self.dt, self.t_bound - self.t)
        y_new = self._advance(self.t, self.y, self.f, h)
        if y_new is None:
            return False, "the implicit stage equation did not converge"
        f_new = self.fun(self.t + h, y_new)
        self._old = (self.t, self.y, self.f)
        self.t, self.y, self.f = self.t + h, y_new, f_new
        return True, None

    @property
    def step_size(self):
        return self.dt

    def _dense_output_impl(self):
        t_old, y_old, f_old = self._old
        return HermiteDenseOutput(t_old, self.t, y_old, f_old, self.y, self.f)


class RK4(_FixedStep):
    """Classical fixed-step RK4; ``dt`` in s."""

    def _advance(self, t, y, f, h):
        k2 = self.fun(t + h / 2, y + h / 2 * f)
        k3 = self.fun(t + h / 2, y + h / 2 * k2)
        k4 = self.fun(t + h, y + h * k3)
        return y + h / 6 * (f + 2 * k2 + 2 * k3 + k4)


class ImplicitMidpoint(_FixedStep):
    """Fixed-step implicit midpoint rule; ``dt`` in s."""

    def __init__(self, fun, t0, y0, t_bound, dt: float, **_ignored):
        super().__init__(fun, t0, y0, t_bound, dt)
        self._lu = None
        self._lu_h = None

    def _jacobian(self, t, y, f):
        n = y.size
        J = np.empty((n, n))
        for j in range(n):
            d = JACOBIAN_EPS * max(1.0, abs(y[j]))
            yp = y.copy()
            yp[j] += d
            J[:, j] = (self.fun(t, yp) - f) / d
        self.njev += 1
        return J

    def _refresh(self, t, y, h):
        J = self._jacobian(t, y, self.fun(t, y))
        self._lu = lu_factor(np.eye(y.size) - h / 2 * J)
        self._lu_h = h

    def _advance(self, t, y, f, h):
        """Solve ``K = f(t + h/2, y + h/2 K)`` by Newton's method; ``y + h K``, or None."""
        tm = t + h / 2
        if self._lu is None or self._lu_h != h:
            self._refresh(t, y, h)
        K = f.copy()
        scale = 1.0 + np.abs(y)
        previous = np.inf
        refreshes = 0
        for _ in range(NEWTON_MAX_ITER):
            r = K - self.fun(tm, y + h / 2 * K)
            dK = lu_solve(self._lu, r)
            K -= dK
            self.nnewton += 1
            if not np.all(np.isfinite(K)):
                return None
            size = np.sqrt(np.mean((h * dK / scale) ** 2))
            if size < NEWTON_TOL:
                return y + h * K
            if size > SLOW_RATE * previous and refreshes < JACOBIAN_MAX_REFRESH:
                self._refresh(tm, y + h / 2 * K, h)      # slow: Jacobian at the current iterate
                refreshes += 1
            previous = size
        self._lu = None
        return None
