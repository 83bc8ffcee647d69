"""The work done on a run by its non-conservative sources, and the quadrature that integrates it.

Three sources make a scene's energy change (:func:`work_sources`):

* ``"base"`` -- a prescribed base motion: the power of the base's reactions on the plate,
  :func:`tricontact.sim.observables.base_energy.base_power` (``E`` is then the inertial energy
  :func:`tricontact.sim.observables.base_energy.inertial_energy`);
* ``"drive"`` -- the applied loads (:mod:`tricontact.sim.bodies.drive`): the MT's drive, its
  power on both bodies ``F |t_x| s_dot`` (a prescribed drive: ``lambda_s s_dot`` of its
  multiplier, the same), less the truss's modal damping's dissipation
  ``sum 2 zeta Omega eta_dot^2``, plus the ``[load]``'s power ``Q_load . nu_dot``
  (:mod:`tricontact.sim.bodies.load`) (:class:`tricontact.sim.bodies.drive.Loads`).

Their sum is the external power (:func:`external_power`), and the balance

    E(t) - E(0) = W(t),   W(t) = int_0^t P_ext dt                                        (1)

holds for the true motion: the contacts are frictionless and act between coincident points,
so they do no work (:mod:`tricontact.sim.observables.base_energy`, :mod:`tricontact.sim.bodies.drive`).  ``E`` is the inertial energy
with a moving base, else the energy.

``W`` has no closed form; :func:`gauss_legendre` integrates ``P_ext`` by the
:data:`WORK_NODES`-point Gauss-Legendre rule over an interval of the steps' dense output.  Its
error over a piece of length h is ``h^9 P^(8) (4!)^4 / (9 (8!)^3)`` (Abramowitz and Stegun
25.4.30; 5.6e-10 h^9 P^(8)), far below the integrator's where the power is smooth on the scale of
h.  The same rule serves:

* the runner (:class:`WorkSampler`): pieces are the output intervals, cut at the right-hand
  side's jumps (:func:`tricontact.sim.bodies.drive.rhs_breakpoints`, the feed-forward's steps at the profile's
  corners), since no polynomial rule converges across a jump, and into equal parts of at most
  :data:`PIECE_PHASE` of the fastest motion (:func:`fastest_frequency`): an output interval may
  span periods of the top modes (mt-truss: dt_out 0.5 s, 18.3 rad/s), which a 4-point rule does
  not resolve;
* the web app's meter (``tricontact.app.sim_thread._WorkMeter``): pieces are the accepted steps (the
  stepper ends a step on every jump).
"""
from __future__ import annotations

import functools
from typing import Callable

import numpy as np

from .base_energy import base_power
from ..bodies.drive import has_loads, rhs_breakpoints
from ..dynamics.eliminated import evaluate

#: Gauss-Legendre nodes per piece (an output interval in the runner, a step in the app) in the
#: quadrature of the external power: exact for polynomials of degree 7.
WORK_NODES = 4
#: Largest phase (rad) of the fastest motion (:func:`fastest_frequency`) over one piece of the
#: runner's quadrature.  The power is quadratic in the rates (``F s_dot`` with ``F`` linear in
#: ``s_dot``; ``2 zeta Omega eta_dot^2``), so its fastest terms run at twice the top frequency:
#: pi gives them one period per 4-node piece (the balance's closure against this phase: docs/mt-truss.md).
PIECE_PHASE = np.pi
#: Index of W_drive in the terms ``(W_base, W_drive, D_damping, W_load)``.
DRIVE_TERM = 1
#: Output channel of the total work W of the balance (1) in the module docstring (J), in scenes with a drive or modal damping
#: (a moving base alone: its ``base_work`` column is W).
WORK_COLUMNS = ("external_work",)


def work_sources(model) -> tuple[str, ...]:
    """What does work on a run, making its energy change: ``"base"`` (a prescribed base motion,
    :mod:`tricontact.sim.observables.base_energy`), ``"drive"`` (the applied loads of :mod:`tricontact.sim.bodies.drive`: the
    MT's drive, controlled or prescribed, the truss's modal damping, and the ``[load]`` section's
    force and gravity, :mod:`tricontact.sim.bodies.load`); empty for the paper's conservative scenes."""
    out = ("base",) if model.base is not None else ()
    if has_loads(model.scene):
        out += ("drive",)
    return out


def fastest_frequency(model) -> float:
    """The fastest angular frequency (rad/s) in the power of a run: the top modal frequency
    (none on a frozen plate, whose modes do not move) and a sinusoidal base translation's."""
    omega = 0.0
    if not model.scene.plate.frozen and len(model.omega2):
        omega = float(np.sqrt(np.max(model.omega2)))
    motion = model.base.motion if model.base is not None else None
    if motion is not None and motion.translates and motion.law == "sinusoid":
        omega = max(omega, 2.0 * np.pi * motion.frequency)
    return omega


def power_terms(model, flat: np.ndarray, t: float) -> np.ndarray:
    """The four powers of the balance (1) at an approach-1 state.

    One evaluation of the equations of motion serves all four; a conservative scene costs none.

    Parameters
    ----------
    model : Model
    flat : ndarray, (2 n_coords + n_xi,)
        The state in the eliminated formulation's layout.
    t : float
        Time, s.

    Returns
    -------
    ndarray, (4,)
        ``(P_base, P_drive, P_damping, P_load)``, W: the power of the base's reactions (0 on a fixed base), the
        drive's power on both bodies (a prescribed drive's from its multiplier), the modal damping's dissipation
        (>= 0), and the ``[load]``'s ``Q_load . nu_dot`` (:mod:`tricontact.sim.bodies.load`).
    """
    out = np.zeros(4)
    if model.base is None and not has_loads(model.scene):
        return out
    ev = evaluate(model, flat, t)
    if model.base is not None:
        out[0] = base_power(model, flat, t, ev.nu_ddot, ev.kin)
    if ev.loads is not None:
        out[1], out[2], out[3] = ev.loads.drive_power, ev.loads.damping_power, ev.loads.load_power
    return out


def net_of_terms(terms) -> float | np.ndarray:
    """The net of the four terms ``(base, drive, damping, load)`` of :func:`power_terms` (W), or of their
    integrals (J): ``base + drive - damping + load``, the right-hand side of the balance (1); terms (4,) give a
    float, terms (4, K) an array (K,)."""
    base, drive, damping, load = terms
    net = base + drive - damping + load
    return float(net) if np.ndim(net) == 0 else net


def external_power(model, flat: np.ndarray, t: float) -> float:
    """External power P_ext (W) of the balance (1) at an approach-1 state ``flat`` at time t (s):
    ``P_base + P_drive - P_damping + P_load`` (:func:`power_terms`, :func:`net_of_terms`); 0 for a
    conservative scene.

    Another formulation's state converts first with ``formulation.to_eliminated``.
    """
    return net_of_terms(power_terms(model, flat, t))


@functools.lru_cache(maxsize=None)
def _legendre_rule(nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1] (leggauss costs ~0.1 ms: computed once per count)."""
    return np.polynomial.legendre.leggauss(nodes)


def gauss_nodes(a: float, b: float, nodes: int = WORK_NODES) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (n,) s, increasing inside (a, b), and weights (n,) s (summing to b - a) of the
    ``nodes``-point Gauss-Legendre rule on [a, b]."""
    g, w = _legendre_rule(nodes)
    h = b - a
    return a + 0.5 * h * (g + 1.0), 0.5 * h * w


def gauss_legendre(power: Callable[[float], float | np.ndarray], a: float, b: float,
                   nodes: int = WORK_NODES) -> float | np.ndarray:
    """``int_a^b power(t) dt`` by the ``nodes``-point Gauss-Legendre rule (exact for polynomials of degree
    2 nodes - 1).

    Parameters
    ----------
    power : callable
        ``power(t) -> float or ndarray``, W; called once at each node of :func:`gauss_nodes`, in increasing
        order, so that a caller may serve it from a dense output (the app) or from a stream of states sampled at
        those nodes (:class:`WorkSampler`).
    a, b : float
        The interval, s.
    nodes : int
        Nodes of the rule (:data:`WORK_NODES` by default).

    Returns
    -------
    float or ndarray
        The work, J (of the shape ``power`` returns); 0 for b <= a.
    """
    if b <= a:
        return 0.0
    total = 0.0
    for t, w in zip(*gauss_nodes(a, b, nodes)):
        total = total + w * power(float(t))
    return total


class WorkSampler:
    """The states of a run at output times, in blocks, with the work of its sources up to each.

    Iterating yields blocks ``(tb, states, works)``: output times ``tb`` (K,) s (increasing, from the run's start,
    as :meth:`tricontact.sim.runner.Simulation.sample_blocks` gives them), their states (K, n) and
    ``works`` (K, 4) = ``(W_base, W_drive, D_damping, W_load)`` J up to each (their balance
    ``W = W_base + W_drive - D_damping + W_load``, :func:`net_of_terms`, of the balance (1)).  Between two output
    times the power terms are integrated by the :func:`gauss_legendre` rule on each piece of the interval between
    the right-hand side's jumps (:func:`tricontact.sim.bodies.drive.rhs_breakpoints`), each cut into equal parts of
    at most :data:`PIECE_PHASE` rad of :func:`fastest_frequency`, on the dense output; the nodes' powers a block
    at a time (the formulation's ``power_rows``); a buffer stop's impulse (the stepper's ``stops``) adds its work
    to W_drive after its time.  A run that stops ends the blocks at its last output time.
    """

    def __init__(self, model, sim, times: np.ndarray, should_stop=None, nodes: int = WORK_NODES):
        self.model, self.sim, self.should_stop = model, sim, should_stop
        self.times = np.asarray(times, dtype=float)
        self.nodes = nodes
        self._breaks = rhs_breakpoints(model)
        self._omega = fastest_frequency(model)

    def _pieces(self, a: float, b: float) -> list[tuple[float, float]]:
        """The quadrature's pieces of the output interval [a, b] (see the class docstring)."""
        cuts = [a, *(c for c in self._breaks if a < c < b), b]
        out = []
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            parts = max(1, int(np.ceil((hi - lo) * self._omega / PIECE_PHASE)))
            edges = lo + (hi - lo) * np.arange(parts + 1) / parts
            edges[-1] = hi
            out += list(zip(edges[:-1].tolist(), edges[1:].tolist()))
        return out

    def __iter__(self):
        # One grid of the output times and, after each, the nodes of its interval's pieces, with each entry's
        # quadrature weight (s; 0 at an output time): the work up to an output time is the weighted sum of the
        # nodes' powers before it, the rule of gauss_legendre piece by piece.
        grid, weight = [], []
        times = self.times
        for t0, t1 in zip(times, [*times[1:], None]):
            grid.append(t0)
            weight.append(0.0)
            for a, b in (self._pieces(t0, t1) if t1 is not None else ()):
                tn, wn = gauss_nodes(a, b, self.nodes)
                grid += tn.tolist()
                weight += wn.tolist()
        weight = np.array(weight)
        power_rows = self.sim.formulation.power_rows
        works, done = np.zeros(4), 0
        stops, applied = self.sim.stepper.stops, 0          # (t, dW) of each impulsive stop, as the run meets it
        for tb, states in self.sim.sample_blocks(np.array(grid), self.should_stop):
            w = weight[done:done + len(tb)]
            done += len(tb)
            node = w > 0.0
            energy = np.zeros((len(tb), 4))
            if node.any():
                energy[node] = w[node, None] * power_rows(self.model, tb[node], states[node])
            cum = works + np.cumsum(energy, axis=0)           # the work up to each entry
            while applied < len(stops) and stops[applied][0] < tb[-1]:
                t_stop, work = stops[applied]                 # a buffer stop's impulse: the drive's work
                cum[tb > t_stop, DRIVE_TERM] += work
                applied += 1
            works = cum[-1]
            out = ~node
            if out.any():
                yield tb[out], states[out], cum[out]


def fill_work_rows(names, rows: np.ndarray, works: np.ndarray) -> np.ndarray:
    """Channel rows (K, C) (columns ``names``, :func:`tricontact.sim.observables.channels.channel_names`) with their
    work columns filled in, in place, from ``works`` (K, 4) = ``(W_base, W_drive, D_damping, W_load)`` J per row:
    ``base_work`` (W_base) and ``external_work`` (W, :func:`net_of_terms`)."""
    works = np.asarray(works, dtype=float)
    if "base_work" in names:
        rows[:, names.index("base_work")] = works[:, 0]
    if "external_work" in names:
        rows[:, names.index("external_work")] = net_of_terms(works.T)
    return rows
