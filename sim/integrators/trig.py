"""``trig`` and ``trig4`` as scipy ``OdeSolver`` s: the step of :mod:`tricontact.sim.integrators.trig_core` run
one at a time or many per call (:meth:`ConstrainedTrig.advance_many`), both through
:mod:`tricontact.sim.kernel`, and the checks and notes that go with it
(the models the method applies to, the numerical resonances at h Omega ~ k pi, the mode filter).
"""
from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.integrate import DenseOutput, OdeSolver

from ..core.errors import InputError
from .fixed_step import cubic_hermite
from .trig_core import COMPOSITIONS, DT_SNAP, N_WORKS, VELOCITY_TOL, VELOCITY_TOL_LONG, TrigCore, _linear_force_flow
from .formulations import Inertial
from ..dynamics.inertial import layout_of, quat_rate
from ..model import Model
from ..core.rotations import cross, quat_matrices
from ..bodies.surface_points import kernel_points
from ..observables.channel_blocks import channel_outputs, channel_rows
from ..observables.channels import channel_names


class StepCarry(NamedTuple):
    """What a trig solver's steps carry from one to the next besides ``t`` and ``y`` (replaced, not edited, by
    every batch of steps)."""

    #: The multipliers (2 nr,) N of the last step's end: its position rows, then its velocity rows.
    lam: np.ndarray
    #: The last substep's length, s (0: no history, no predictor).
    h_prev: float
    #: ``(y, G)``: the rows G (nr, 6 + NM) at the state array y (the step's end), or None.
    rows: tuple | None
    #: The rows (nr, 6 + NM) at the last substep's start (the predictor's), or None.
    G_prev: np.ndarray | None
    #: The work since the start (N_WORKS,) J at ``t``, and at ``t_old``.
    works: np.ndarray
    works_old: np.ndarray
    #: ``(t_old, y_old, fa, fb)``: the last step and its generalised forces at both ends (its dense output), or None.
    dense: tuple | None


class ConstrainedTrig(OdeSolver):
    """``trig`` / ``trig4`` in scipy's ``OdeSolver`` contract (fixed step ``dt`` in s).

    Works on the inertial formulation's flat state (:class:`~tricontact.sim.core.state.InertialLayout`);
    ``model`` gives the plate and the cart.  Counters: ``nnewton`` (Newton iterations, each
    one O(NM) evaluation of the plate at the three feet); ``nfev`` counts only calls of
    ``fun`` (none: the method needs no right-hand side).
    """

    #: Order of the method: 2 (one symmetric step), 4 or 6 (its compositions, ``trig_core.COMPOSITIONS``).
    ORDER = 2
    #: Newton's velocity stop of the method's steps, m/s (``trig_core.VELOCITY_TOL``, ``VELOCITY_TOL_LONG``).
    VELOCITY_STOP = VELOCITY_TOL

    def __init__(self, fun, t0, y0, t_bound, dt: float, model: Model | None = None, kernel: str = "auto",
                 trig_filter: str = "none", run_end: float | None = None, track_work: bool = False, **_ignored):
        check_trig_model(model, len(y0))
        super().__init__(fun, t0, y0, t_bound, vectorized=False)
        self.core = TrigCore(model)
        self.core.velocity_tol = self.VELOCITY_STOP
        #: The inner loop: always :mod:`tricontact.sim.kernel` (compiled once loaded; its plain
        #: Python source while a background load runs, :func:`load_kernel_in_background`).
        self.kernel = _resolve_kernel(kernel)
        self.dt = float(dt)
        self.order = self.ORDER
        if trig_filter != "none":       # the contacts see the mode shapes filtered (both kernels read core.amp)
            self.core.amp = np.broadcast_to(self.core.amp, self.core.Omega.shape) * mode_filter(
                trig_filter, self.dt * self.core.Omega)
        self.lay = layout_of(model)
        self.sl = self.lay.slices()
        self._t0 = float(t0)
        self._n = 0
        #: What the steps carry from one to the next besides ``t`` and ``y`` (:class:`StepCarry`).
        self.carry = StepCarry(np.zeros(2 * self.core.nr), 0.0, None, None, np.zeros(N_WORKS), np.zeros(N_WORKS),
                               None)
        self._row = np.empty((1, self.y.size))       # a single compiled step's output row
        #: Whether steps integrate the work of the drive, damping, moving base and load
        #: (:func:`tricontact.sim.kernel.forces._substep_work`; :attr:`works`).
        self.track_work = bool(track_work)

    @property
    def works(self) -> np.ndarray:
        """The work since the start, ``(W_drive, D_damping, W_base, W_load)`` (N_WORKS,) J, at ``t``."""
        return self.carry.works

    @property
    def works_old(self) -> np.ndarray:
        """:attr:`works` at ``t_old``."""
        return self.carry.works_old

    def start_works(self, works: np.ndarray, impulse: np.ndarray | None = None) -> None:
        """Count the work on from ``works`` (N_WORKS,) J (a solver restarted where another stopped), and from
        ``works + impulse`` after an impulse's work ``impulse`` (N_WORKS,) J at the restart (a buffer stop): the
        work at the restart's instant is ``works``, its left limit."""
        after = works if impulse is None else works + impulse
        self.carry = self.carry._replace(works=after, works_old=works)

    @property
    def nnewton(self) -> int:
        return self.core.newton_iterations

    @property
    def step_size(self):
        return self.dt

    @property
    def t_grid(self) -> tuple[float, float]:
        """``(t0, dt)``: the step ends are ``t0 + k dt`` (the last one ``t_bound``)."""
        return self._t0, self.dt

    def step_ends(self, n_steps: int) -> np.ndarray:
        """The ends (s) of the next steps, at most ``n_steps``, up to and including ``t_bound``:
        ``min(t0 + n dt, t_bound)``, a last step shorter than ``DT_SNAP dt`` merged into the one
        before it.  One definition for :meth:`_step_impl` and :mod:`tricontact.sim.kernel`."""
        n_steps = min(n_steps, int((self.t_bound - self.t) / self.dt) + 2)
        ends = np.minimum(self._t0 + np.arange(self._n + 1, self._n + 1 + n_steps) * self.dt, self.t_bound)
        ends[self.t_bound - ends < DT_SNAP * self.dt] = self.t_bound
        last = np.flatnonzero(ends >= self.t_bound)
        return ends[: last[0] + 1] if last.size else ends

    def _step_impl(self):
        t = self.t
        done, _, reason = self._advance_kernel(1, 1, self._row, check=False)
        if done == 1:
            self.t_old = t
            return True, None
        return False, f"the step's Newton iteration did not converge (dt = {self.dt:g} s)"

    def advance_many(self, n_steps: int, record_every: int, out: np.ndarray, works_out: np.ndarray | None = None,
                     forces_out: np.ndarray | None = None, times_out: np.ndarray | None = None) -> tuple[int, int, str]:
        """Up to ``n_steps`` steps, as that many :meth:`step` calls would take them; ``(steps done,
        rows written, reason)``.

        The state after every ``record_every``-th step (counted from this call's start) goes to
        the next row of ``out`` (>= n_steps // record_every, len(y)), preallocated by the caller.
        Stops at ``t_bound`` (``status`` "finished") and *before* a step that would fail:
        Newton's iteration not converging (or the diverging-rotation guard), a non-finite end
        state, a contact point off the plate (as :func:`tricontact.sim.dynamics.assembly.check_xi_on_plate`).  The
        solver then stays at the last good step's end, so that the next :meth:`step` redoes that
        step and fails as it always does.  ``reason``: "" when all ``n_steps`` were done, else
        "newton", "non-finite", "left plate" or "t_bound".  ``works_out`` (rows of ``out``, ``N_WORKS``): the
        work :attr:`works` after each recorded step (with :attr:`track_work`); ``forces_out`` (rows, 2, :attr:`n_force`)
        its generalised constraint forces at its start and end and ``times_out`` (rows,) its end, s (what
        :meth:`dense_states` needs of the step).  ``t``, ``y``, the multipliers, the
        Newton count, ``t_old`` (the last step's start) and the last step's dense output end as after
        those steps.

        The steps are :mod:`tricontact.sim.kernel`'s (:meth:`_advance_kernel`).
        """
        if self.status != "running":
            raise RuntimeError(f"advance_many() called on a solver whose status is {self.status!r}")
        if not (record_every >= 1 and out.ndim == 2 and out.shape[1] == self.y.size and out.dtype == float
                and out.shape[0] >= max(n_steps, 0) // record_every):
            raise ValueError(f"advance_many() needs record_every >= 1 and a float array out of at least "
                             f"({max(n_steps, 0) // max(record_every, 1)}, {self.y.size}), not {record_every} "
                             f"and {out.dtype} {out.shape}")
        if n_steps <= 0:
            return 0, 0, ""
        if self.t >= self.t_bound:                      # nothing to integrate: step() finishes it
            return 0, 0, "t_bound"
        return self._advance_kernel(n_steps, record_every, out, works_out, forces_out, times_out)

    @property
    def n_force(self) -> int:
        """The length of a generalised force, ``6 + NM`` (rows of ``forces_out``, :meth:`advance_many`)."""
        return 6 + self.core.nm

    def ready_kernel(self) -> bool:
        """Load the compiled kernel now (compiling it on a cold cache, :func:`_first_compiled_call`), so that
        single steps (:meth:`step`: samples between step ends, the work's quadrature) take it too; True.  A
        headless run calls it before its first step (:func:`tricontact.sim.runner.run`); the web app does not
        wait for it (:func:`load_kernel_in_background`: its steps run the kernel's plain source until then)."""
        from ..kernel import loading
        if not loading.ready and loading.background is None:
            _first_compiled_call(self, loading.compiled(), 0, 1, self._row)
        return True

    def _pieces(self, starts: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The drive's reference per step, (steps, 4): the profile's piece holding the step's middle
        (``t_piece``) as ``(t_piece, s, v, a)`` there (the kernel's ``_reference``); zeros
        without a drive."""
        pieces = np.zeros((h.size, 4))
        if self.core.profile is not None:
            profile = self.core.profile
            for k, (t, hk) in enumerate(zip(starts.tolist(), h.tolist())):
                middle = t + 0.5 * hk
                pieces[k] = (middle, *profile.at(middle))
        return pieces

    def _kernel_rule(self, kernel, data, hs: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The work's rule over a substep of length hs (:meth:`TrigCore.quadrature`) as the kernel's arrays:
        nodes (Q,) s, weights (Q,) s and the modes' weights at each node (Q, 8, NM) (cached)."""
        rule = data.rules.get(hs)
        if rule is None:
            taus, wts, modal = self.core.quadrature(hs)
            rule = data.rules[hs] = (taus, wts, np.stack([_weight_rows(kernel, W) for W in modal]))
        return rule

    def _kernel_weights(self, kernel, data, hs: float) -> np.ndarray:
        """The weights (8, NM) of a substep of length hs from ``TrigCore.weights`` (cached)."""
        w = data.weights.get(hs)
        if w is None:
            w = data.weights[hs] = _weight_rows(kernel, self.core.weights(hs))
        return w

    def _advance_kernel(self, n_steps: int, record_every: int, out: np.ndarray, works_out: np.ndarray | None = None,
                        forces_out: np.ndarray | None = None, times_out: np.ndarray | None = None,
                        check: bool = True) -> tuple[int, int, str]:
        """:meth:`advance_many` (its docstring; arguments checked there) through the kernel: compiled once this
        process has it (the first call compiles or loads it, :func:`_first_compiled_call`), its plain Python
        source while a background load is under way (:func:`load_kernel_in_background`: the web UI does not
        wait).  ``check`` False: a step whose end is non-finite or off the plate is committed (a single
        :meth:`step`, whose caller checks it)."""
        from ..kernel import loading
        kernel = loading.in_use()
        if loading.ready or kernel is not loading.compiled():     # loaded already, or the plain copy meanwhile
            return self._run_kernel(kernel, n_steps, record_every, out, works_out, forces_out, times_out, check)
        return _first_compiled_call(self, kernel, n_steps, record_every, out, works_out, forces_out, times_out, check)

    def _run_kernel(self, kernel, n_steps: int, record_every: int, out: np.ndarray,
                    works_out: np.ndarray | None = None, forces_out: np.ndarray | None = None,
                    times_out: np.ndarray | None = None, check: bool = True) -> tuple[int, int, str]:
        """:meth:`_advance_kernel` through the module ``kernel`` (:mod:`tricontact.sim.kernel`,
        compiled, or its plain copy): returns ``(steps done, rows written, reason)`` and updates this solver."""
        data = self.core.kernel_constants(kernel)
        ends = self.step_ends(max(n_steps, 1))      # (n_steps 0: the kernel called for no step, to load it)
        n = ends.size if n_steps > 0 else 0
        if ends.size == 0:
            return 0, 0, "t_bound"
        starts = np.concatenate([[self.t], ends[:-1]])
        h = ends - starts
        fractions = COMPOSITIONS[self.order]
        h_unique, step_set = np.unique(h, return_inverse=True)
        hs_sets = np.array([hu * frac for hu in h_unique for frac in fractions])
        W_sets = np.stack([self._kernel_weights(kernel, data, float(hs)) for hs in hs_sets])
        if self.track_work:             # each substep length's rule, padded with zero weights to one shape
            rules = [self._kernel_rule(kernel, data, float(hs)) for hs in hs_sets]
            size = max(r[0].size for r in rules)
            tq_sets, wq_sets = np.zeros((len(rules), size)), np.zeros((len(rules), size))
            Wq_sets = np.zeros((len(rules), size, 8, self.core.nm))
            for q, (tq, wq, Wq) in enumerate(rules):
                tq_sets[q, :tq.size], wq_sets[q, :tq.size], Wq_sets[q, :tq.size] = tq, wq, Wq
        else:
            tq_sets, wq_sets, Wq_sets = data.no_rule
        c = self.carry
        works, works_old = np.array(c.works, dtype=float), np.array(c.works_old, dtype=float)
        if works_out is None:
            works_out = np.empty((max(n // record_every, 1), N_WORKS))
        y = np.array(self.y, dtype=float)
        shape = (self.core.nr, self.n_force)
        carried = c.rows is not None and c.rows[0] is self.y      # the rows at y, or none (the kernel's)
        G = np.array(c.rows[1], dtype=float) if carried else np.zeros((0, shape[1]))
        Gp = np.zeros(shape) if c.G_prev is None else np.array(c.G_prev, dtype=float)
        lam = np.array(c.lam, dtype=float)
        G_out, Gp_out = np.empty(shape), np.empty(shape)
        fab, y_old = np.empty((2, shape[1])), np.empty_like(y)
        schedule = kernel.Schedule(n, int(record_every), len(fractions), step_set.astype(np.int64).ravel(), hs_sets,
                                   W_sets, starts, self._pieces(starts, h), self.track_work, tq_sets, wq_sets, Wq_sets,
                                   check)
        records = kernel.Records(out, works_out, data.no_forces if forces_out is None else forces_out, G_out,
                                 Gp_out, fab, y_old)
        done, rows, code, iterations, h_prev = kernel._advance(
            data.system, schedule, kernel.Carry(y, G, Gp, lam, works, works_old), float(c.h_prev), records)
        if times_out is not None:
            times_out[:rows] = ends[record_every - 1::record_every][:rows]
        if done:
            self.t_old = float(starts[done - 1])
            self.t = float(ends[done - 1])
            self.y = y
            self._n += done
            self.carry = StepCarry(lam, float(h_prev), (y, G_out), Gp_out, works, works_old,
                                   (self.t_old, y_old, fab[0], fab[1]))
            self.core.newton_iterations += int(iterations)
            if self.t >= self.t_bound:
                self.status = "finished"
        reason = kernel.REASONS[code]
        if code == kernel.OK and done < n_steps:
            reason = "t_bound"
        return int(done), int(rows), reason

    def _derivatives(self, Y: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Time derivatives (K, n) of the flat inertial states ``Y`` (K, n) under the generalised constraint forces
        ``F`` (K, 6 + NM) (the rigid cart's Newton and Euler equations, the loaded modes, the feet's x, y rates
        and accelerations as xi's)."""
        c, sl = self.core, self.sl
        quat = Y[:, sl["quat"]] / np.linalg.norm(Y[:, sl["quat"]], axis=1)[:, None]
        R = quat_matrices(quat)
        omega_b, v = Y[:, sl["omega"]], Y[:, sl["v"]]
        a = F[:, :3] / c.m
        torque_b = np.einsum("kji,kj->ki", R, F[:, 3:6])
        wdot_b = (torque_b - cross(omega_b, omega_b @ c.Ib.T)) @ c.Ib_inv.T
        w_s, alpha_s = np.einsum("kij,kj->ki", R, omega_b)[:, None], np.einsum("kij,kj->ki", R, wdot_b)[:, None]
        if c.xi_from_configuration:    # unused: xi, xi_dot between step ends come from the state (_refresh_xi)
            xi_dot = xi_ddot = 0.0
        else:                    # xi are the rigid cart's feet's x, y: their rates and accelerations
            r = np.einsum("fj,kij->kfi", c.s, R)            # (K, 3, 3): the feet from the mass centre, b1
            wr = cross(w_s, r)
            vf = v[:, None] + wr
            af = a[:, None] + cross(alpha_s, r) + cross(w_s, wr)
            if c.planar:         # all six
                xi_dot, xi_ddot = vf[:, :, :2].reshape(len(Y), -1), af[:, :, :2].reshape(len(Y), -1)
            else:
                xi_dot, xi_ddot = (np.stack([u[:, 0, 0], u[:, 1, 0], u[:, 2, 0], u[:, 2, 1]], axis=1) for u in (vf, af))
        eta, eta_dot = Y[:, sl["eta"]], Y[:, sl["eta_dot"]]
        damping = 0.0 if c.damping is None else c.damping * eta_dot
        out = np.empty_like(Y)
        out[:, sl["x"]], out[:, sl["eta"]], out[:, sl["v"]], out[:, sl["omega"]] = v, eta_dot, a, wdot_b
        out[:, sl["quat"]] = quat_rate(quat, omega_b)
        out[:, sl["eta_dot"]] = -c.omega2 * eta - damping + F[:, 6:]
        out[:, sl["xi"]], out[:, sl["xi_dot"]] = xi_dot, xi_ddot
        return out

    def dense_steps(self, t0: np.ndarray, y0: np.ndarray, t1: np.ndarray, y1: np.ndarray, fa: np.ndarray,
                    fb: np.ndarray) -> tuple:
        """What the dense output of K steps of this method needs besides the steps: step j from ``(t0[j], y0[j])``
        to ``(t1[j], y1[j])`` (s; flat states (K, n)) under the generalised constraint forces ``fa[j]`` at its start
        and ``fb[j]`` at its end ((K, 6 + NM); a drive's and a base's included).  Returns the steps and their
        lengths, the states' derivatives at both ends, and the defect of the modes' linear-force prediction at the
        end (zero for ``trig``, the composition's for ``trig4``), for :meth:`dense_states`."""
        c, se, sd = self.core, self.sl["eta"], self.sl["eta_dot"]
        h = t1 - t0
        e_end, d_end = _linear_force_flow(h, h, y0[:, se], y0[:, sd], fa[:, 6:], fb[:, 6:], c.Omega, c.damping)
        return (t0, y0, y1, fa, fb, h, self._derivatives(y0, fa), self._derivatives(y1, fb), y1[:, se] - e_end,
                y1[:, sd] - d_end)

    def dense_states(self, t: np.ndarray, steps: tuple) -> np.ndarray:
        """States (K, n) at the times ``t`` (K,) s, sample j inside step j of ``steps`` (:meth:`dense_steps`; or one
        step for all): cubic Hermite for the cart and xi from the step's end states and derivatives; the modes by
        their exact response to the step's linear force, the end defect spread linearly; on a body with in-plane
        mode components and under a flexible cart xi and xi_dot recomputed from the interpolated configuration
        (``TrigCore.xi_from_configuration``).  A step's dense output
        (:meth:`dense_output`) and the samples between step ends of a batch
        (:meth:`tricontact.sim.integrators.stepper.Stepper.advance_sampling`)."""
        c, se, sd = self.core, self.sl["eta"], self.sl["eta_dot"]
        t0, y0, y1, fa, fb, h, f0, f1, de, dd = steps
        s = t - t0
        u, hk = (s / h)[:, None], h[:, None]
        out = cubic_hermite(u, hk, y0, f0, y1, f1)
        k = len(t)
        e, d = _linear_force_flow(s, np.broadcast_to(h, s.shape), *(np.broadcast_to(a, (k, a.shape[1])) for a in
                                  (y0[:, se], y0[:, sd], fa[:, 6:], fb[:, 6:])), c.Omega, c.damping)
        out[:, se] = e + u * de
        out[:, sd] = d + u * dd
        if c.xi_from_configuration:
            self._refresh_xi(out)
        return out

    def _refresh_xi(self, Y: np.ndarray) -> None:
        """Set ``xi``, ``xi_dot`` of the flat states ``Y`` (K, n) in place from their carts and modes (a body with
        in-plane mode components, a flexible cart: the contact points are functions of the configuration, not
        interpolated), as the steps' ends have them (the kernel's ``at_states``)."""
        from ..kernel import loading
        kernel = loading.in_use()
        Z = np.ascontiguousarray(Y, dtype=float)
        kernel.at_states(self.core.kernel_constants(kernel).system, Z, np.zeros((0, 3)), np.zeros(0))
        if Z is not Y:
            Y[:] = Z

    def _dense_output_impl(self):
        if self.carry.dense is None:
            raise RuntimeError("no dense output before the first step")
        t_old, y_old, fa, fb = self.carry.dense
        return StepDenseOutput(self, t_old, y_old, self.t, self.y, fa, fb)


class StepDenseOutput(DenseOutput):
    """The dense output of one step of :class:`ConstrainedTrig` from ``(t_old, y_old)`` to ``(t, y)`` under the
    generalised constraint forces ``fa``, ``fb`` at its ends: :meth:`ConstrainedTrig.dense_states` at the times
    asked, the step's part (:meth:`ConstrainedTrig.dense_steps`) computed once."""

    def __init__(self, solver: ConstrainedTrig, t_old: float, y_old: np.ndarray, t: float, y: np.ndarray,
                 fa: np.ndarray, fb: np.ndarray):
        super().__init__(t_old, t)
        self._solver = solver
        self._steps = solver.dense_steps(np.array([t_old]), y_old[None], np.array([t]), y[None], fa[None], fb[None])

    def _call_impl(self, t):
        out = self._solver.dense_states(np.atleast_1d(np.asarray(t, dtype=float)), self._steps)
        return out[0] if np.ndim(t) == 0 else out.T


def _weight_rows(kernel, W) -> np.ndarray:
    """A :class:`tricontact.sim.integrators.trig_core._Weights` as the kernel's rows (8, NM) (its ``WEIGHT_NAMES``)."""
    return np.ascontiguousarray([getattr(W, name) for name in kernel.WEIGHT_NAMES], dtype=float)


#: A first compiled call longer than this is reported with its time, s (a cache load takes a fraction of it).
COMPILE_REPORT_SECONDS = 2.0
#: Niceness of the web UI's background compile (:func:`load_kernel_in_background`): it takes what CPU the
#: server and its simulation leave.
BACKGROUND_NICE = 10


def _first_compiled_call(solver: "ConstrainedTrig", kernel, n_steps: int, record_every: int, out: np.ndarray,
                         *records):
    """The process's first call of the compiled kernel, saying what it does when numba must compile it
    (no cache on disk yet: once per install) and how long it took."""
    from ..kernel import loading
    import sys
    import time

    if not _kernel_cached(kernel):
        print("tricontact: compiling the trig kernel with numba (once per install, about a minute; "
              "cached for later runs) ...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    # Every entry at once, whatever the first call needs: a later first sample (at_states) or output row
    # (points_at) compiles nothing.
    system = solver.core.kernel_constants(kernel).system
    kernel.at_states(system, np.zeros((0, solver.y.size)), np.zeros((0, 3)), np.zeros(0))
    body = system.body
    kernel_points(kernel.points_at, body.surface, body.amp, np.zeros((1, 3, 2)), not body.in_plane)
    result = solver._run_kernel(kernel, n_steps, record_every, out, *records)
    took = time.perf_counter() - t0
    loading.ready = True
    if took > COMPILE_REPORT_SECONDS:
        print(f"tricontact: the trig kernel was ready after {took:.1f} s", file=sys.stderr, flush=True)
    return result


def _kernel_cached(kernel) -> bool:
    """Whether numba's cache on disk holds every entry of the compiled package ``kernel`` (``_advance``,
    ``at_states``, ``points_at``: each is cached apart); True where numba's internals differ (nothing said
    beforehand)."""
    try:
        return all(Path(f._cache._cache_file._index_path).exists()
                   for f in (kernel._advance, kernel.at_states, kernel.points_at))
    except AttributeError:
        return True


def compile_kernel() -> float:
    """Compile the kernel (or load it from numba's cache) in this process, on a small solver of the paper
    scene (one signature serves every body); the seconds it took.  What the web UI's background process
    runs (:func:`load_kernel_in_background`)."""
    from ..kernel import loading
    import time

    from ..model import build_model
    from ..scenes.scene import load_scene
    t0 = time.perf_counter()
    model = build_model(load_scene("paper"))
    solver = ConstrainedTrig(None, 0.0, Inertial().assemble(model), 1.0, dt=0.1, model=model, kernel="numba")
    if not loading.ready:
        _first_compiled_call(solver, loading.compiled(), 0, 1, solver._row)
    return time.perf_counter() - t0


@contextlib.contextmanager
def _cache_lock():
    """An exclusive lock, across processes, on numba's cache of the kernel (a file beside its index): one
    process compiles and writes the cache at a time, and none loads it half written (nor compiles it again
    in-process, holding its GIL, on finding an index another process is writing).  Waiting for the lock
    releases the GIL.  No lock where fcntl is missing."""
    try:
        import fcntl

        from .. import kernel as trig_kernel
        folder = Path(trig_kernel.step._advance._cache._cache_file._index_path).parent
        folder.mkdir(parents=True, exist_ok=True)
        handle = open(folder / "trig_kernel.compile.lock", "w")
    except (ImportError, AttributeError, OSError):
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def compile_kernel_locked() -> float:
    """:func:`compile_kernel` under :func:`_cache_lock` (what the background process runs)."""
    with _cache_lock():
        return compile_kernel()


def load_kernel_in_background(report=print) -> bool:
    """Make the compiled kernel ready without the caller waiting (the web UI: its steps run in numpy until
    then, and take the kernel from the next step on): a background thread runs :func:`compile_kernel` in a
    child process at low priority (a cold cache compiles there, holding neither this process's GIL nor its
    core), then loads numba's cache here.  ``report(text)`` is told when a compile starts
    and when the kernel is ready (not for a cache that was warm).  Once per process; False when numba is
    not installed or the kernel is ready already."""
    from ..kernel import loading
    import importlib.util
    import threading

    if loading.ready or loading.background is not None or importlib.util.find_spec("numba") is None:
        return False

    def run():
        import os
        import subprocess
        import sys
        import time

        t0 = time.perf_counter()
        cached = _kernel_cached(loading.compiled())
        if not cached:
            report("tricontact: compiling the trig kernel in the background (once per install, about a minute); "
                   "the steps run in numpy meanwhile")
            subprocess.run([sys.executable, "-c", "from tricontact.sim.integrators.trig import compile_kernel_locked; "
                            "compile_kernel_locked()"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           preexec_fn=(lambda: os.nice(BACKGROUND_NICE)) if hasattr(os, "nice") else None)
        compile_kernel_locked()             # a load of the cache the child (or another process) wrote
        if not cached:
            report(f"tricontact: the trig kernel was ready after {time.perf_counter() - t0:.0f} s; the steps use it")

    loading.background = threading.Thread(target=run, name="tricontact-kernel", daemon=True)
    loading.background.start()
    return True


def _resolve_kernel(kernel: str) -> str:
    """``kernel`` ("auto" or "numba": the step is the kernel's either way) checked; "numba"."""
    from ..scenes.methods import KERNELS
    if kernel not in KERNELS:
        raise InputError("solver.kernel", kernel, f"must be one of {', '.join(KERNELS)} (the step is "
                         "tricontact.sim.kernel's: compiled, or plain Python under NUMBA_DISABLE_JIT=1)")
    return "numba"


def mode_filter(name: str, h_omega: np.ndarray) -> np.ndarray:
    """Weights (NM,) of the mode shapes the contacts see, at ``h_omega = dt Omega`` per mode.

    ``"none"``: 1.  ``"average"``: 1 below h_omega = pi; from pi on ``sinc(h_omega/2) = sin(h_omega/2)/(h_omega/2)``,
    the mean of the free oscillation ``cos(Omega t)`` over a step centred on its end.  A step
    cannot resolve such a mode (fewer than two steps per period), and a foot that sees it
    through its step mean no longer meets the numerical resonances h Omega_k near k pi
    (the mollified impulse method's idea: B. Garcia-Archilla, J. M. Sanz-Serna and R. D. Skeel,
    SIAM J. Sci. Comput. 20, 930-963, 1999).  The filtered constraints are a conservative model
    of their own: the feet sit on the filtered plate, off the plate itself by the filtered modes'
    share (the ``residual`` column shows it); with every h_omega < pi the filter is the identity.
    """
    h_omega = np.abs(np.asarray(h_omega, dtype=float))
    if name == "none":
        return np.ones_like(h_omega)
    if name == "average":
        return np.where(h_omega < math.pi, 1.0, np.sinc(h_omega / (2.0 * math.pi)))
    raise InputError("solver.trig_filter", name, "must be none or average")


def resonance_note(model: Model, dt: float, trig_filter: str = "none") -> str | None:
    """A note for a trig run whose step puts the top mode beyond h Omega = pi, else None.

    There some mode can lie near a numerical resonance h Omega_k = k pi, and over long runs at
    many modes the energy can grow (docs/speed.md, ``python -m benchmarks.trig_resonance``:
    1024 modes at dt 0.05 s stop at t = 39.8 s; 256 modes at dt 0.1 s lose 31 % in 300 s;
    100 modes held at every dt tried).  ``dt < pi / Omega_max`` avoids every resonance.
    """
    top = float(np.sqrt(model.omega2).max())
    if dt * top <= math.pi or trig_filter != "none":
        return None
    return (f"h Omega_max = {dt * top / math.pi:.2f} pi (dt {dt:g} s, top mode {top:.4g} rad/s): over long runs "
            f"with many modes trig can meet numerical resonances (h Omega_k near k pi) and gain energy "
            f"(docs/speed.md); dt < pi / Omega_max = {math.pi / top:.3g} s avoids them, and so does "
            f"--set solver.trig_filter=average (the unresolved modes seen by their step mean)")


def check_trig_model(model: Model | None, size: int | None = None) -> None:
    """Refuse a call without the model or with another formulation's state (what the method models
    was checked with the scene: :mod:`tricontact.sim.scenes.validate`)."""
    if model is None:
        raise InputError("solver.method", "trig", "the trigonometric method needs the model")
    if size is not None and size != layout_of(model).slices()["xi_dot"].stop:
        raise InputError("solver.formulation", model.scene.solver.formulation,
                         "the trigonometric methods move the inertial formulation's state: "
                         "use formulation = inertial")


class ConstrainedTrig4(ConstrainedTrig):
    """``trig4``: :class:`ConstrainedTrig`'s step composed as Yoshida's triple jump (order 4)."""

    ORDER = 4


class ConstrainedTrig6(ConstrainedTrig):
    """``trig6``: :class:`ConstrainedTrig`'s step composed as Kahan and Li's nine substeps (order 6), Newton
    stopped at ``trig_core.VELOCITY_TOL_LONG``."""

    ORDER = 6
    VELOCITY_STOP = VELOCITY_TOL_LONG


class TrigInertial(Inertial):
    """The inertial formulation as the trigonometric methods run it: the same state, functions and output channels
    (:func:`tricontact.sim.observables.channel_blocks.channel_rows`: the inertial formulation's equations with the
    drive, the damping, the load and a moving base's fictitious forces in its applied forces, a prescribed drive's
    row in its system), with the powers of K states at once.  (Its ``rhs``, the inertial formulation's, has no
    base forces: a moving base is refused to the inertial formulation under other methods,
    :mod:`tricontact.sim.scenes.validate`.)"""

    def __init__(self, model: Model):
        check_trig_model(model)
        self._core = TrigCore(model)

    def points(self, P: np.ndarray):
        """The body's modes at the material points ``P`` (K, 3, 2) m through the step's own point evaluation
        (:func:`tricontact.sim.bodies.surface_points.kernel_points`: the kernel's ``points_at``, compiled, or its
        plain copy while a background compile is under way), with their curvatures for the acceleration rows."""
        from ..kernel import loading
        kernel = loading.in_use()
        body = self._core.kernel_constants(kernel).system.body
        return kernel_points(kernel.points_at, body.surface, body.amp, P, not body.in_plane)

    def outputs(self, model, y, t=np.nan):
        return channel_outputs(model, y, t, self.points)

    def output_rows(self, model, times, states):
        """:meth:`Inertial.output_rows` through the step's own point evaluation (:meth:`points`)."""
        return channel_rows(model, times, states, self.points)

    def power_terms(self, model, y, t):
        """``(P_base, P_drive, P_damping, P_load)`` (4,) W at an inertial state y at time t (s): :meth:`power_rows`
        of one state."""
        return self.power_rows(model, np.array([t], dtype=float), np.asarray(y)[None])[0]

    def power_rows(self, model, times, states) -> np.ndarray:
        """``(P_base, P_drive, P_damping, P_load)`` (K, 4) W of K inertial states at ``times`` (K,) s: the base's
        power and a prescribed drive's ``lam s_dot`` from the output rows (:meth:`output_rows`), the PD drive's from
        the kernel's ``at_states`` (each state's generalised force at the profile's reference, on the velocities
        ``[v, omega, eta_dot]``), ``sum c eta_dot^2`` and the load's force on the velocities."""
        from ..kernel import loading
        core = self._core
        sl = core._slices
        states = np.array(states, dtype=float)
        v, eta_dot = states[:, sl["v"]], states[:, sl["eta_dot"]]
        out = np.zeros((len(times), 4))
        if core.base is not None or core.prescribed is not None:
            rows, names = self.output_rows(model, times, states), channel_names(model)
            if core.base is not None:
                out[:, 0] = rows[:, names.index("base_power")]
            if core.prescribed is not None:
                out[:, 1] = rows[:, names.index("drive_power")]
        if core.controller is not None:         # the PD drive's, at the profile's reference
            kernel = loading.in_use()
            refs = np.array([core.profile.at(float(t)) for t in times], dtype=float).reshape(len(times), 3)
            power = np.empty(len(times))
            kernel.at_states(core.kernel_constants(kernel).system, states, refs, power)
            out[:, 1] = power
        if core.damping is not None:
            out[:, 2] = (eta_dot * eta_dot) @ core.damping
        if core.load is not None:
            out[:, 3] = v @ core.load[:3] + eta_dot @ core.load[6:]
        return out
