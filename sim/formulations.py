"""A small projected DOP853 driver for the check formulations (:mod:`sim.inertial`, :mod:`sim.augmented`).

``integrate(fun, y0, times, project=..., rtol=..., atol=...)`` steps scipy's DOP853
(Hairer, Norsett and Wanner, *Solving ODEs I*, Sec. II.10) from ``times[0]`` to
``times[-1]``; after every accepted step the optional ``project(y, t)`` puts the
state back on the constraints (geometric constraint control, Yoon et al., paper
Ref. 17) and the solver restarts its derivative there, as :mod:`sim.stepper` does.
States at the requested times come from each step's dense output.  With
``project=None`` it is plain ``solve_ivp(method="DOP853", dense_output)`` sampling.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import DOP853


@dataclass
class Integration:
    """Sampled states ``ys`` (K, size) at ``times`` (K,), with counters and CPU seconds."""

    times: np.ndarray
    ys: np.ndarray
    nfev: int
    nsteps: int
    nprojections: int
    cpu_seconds: float


def integrate(fun, y0, times, project=None, rtol: float = 1e-12, atol: float = 1e-14) -> Integration:
    """Integrate ``y' = fun(t, y)`` and sample at the increasing ``times`` (s).

    Raises ``RuntimeError`` if the solver fails (the message says when and why).
    """
    times = np.asarray(times, dtype=float)
    cpu0 = time.process_time()
    counter = [0]

    def f(t, y):
        counter[0] += 1
        return fun(t, y)

    solver = DOP853(f, times[0], np.array(y0, dtype=float), times[-1], rtol=rtol, atol=atol)
    out = np.empty((len(times), len(y0)))
    out[0] = y0
    i, nsteps, nproj = 1, 0, 0
    while i < len(times):
        msg = solver.step()
        if solver.status == "failed":
            raise RuntimeError(f"DOP853 failed at t = {solver.t:.6g} s: {msg}")
        nsteps += 1
        dense = solver.dense_output()
        while i < len(times) and times[i] <= solver.t:
            out[i] = solver.y if times[i] == solver.t else dense(times[i])
            i += 1
        if project is not None and solver.status == "running":
            y_new = project(solver.y, solver.t)
            if not np.array_equal(y_new, solver.y):
                nproj += 1
                solver.y = y_new
                solver.f = f(solver.t, y_new)
    return Integration(times, out, counter[0], nsteps, nproj, time.process_time() - cpu0)
