"""Headless runner: assemble, step, sample, and stop cleanly.

:class:`Simulation` is the one loop both the headless command and the web app
use: it assembles the initial state, owns a :class:`~tricontact.sim.integrators.stepper.Stepper` and
returns states at requested times from the steps' dense output.  :func:`run`
samples a whole run on a regular grid into a :class:`~tricontact.sim.io.trajectory.Trajectory`.
A run that must stop keeps every sample up to its last good step, and its status
says why and when.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable

import numpy as np

from .core.version import __version__
from .bodies.basis import SimplySupportedPlate
from .core.errors import InputError, Interrupted, NonFiniteState, RunStopped
from .scenes.methods import OPEN_HORIZON, HEADLESS_ACCURACY, TRIG_METHODS, TRIG_ORDERS, plan_auto, plan_trig
from .model import Model
from .bodies.drive import arrival_time, profile_from_scene, settled_from
from .io.trajectory import Trajectory
from .observables.channels import channel_names, row
from .integrators.stepper import Stepper, make_formulation, work_terms
from .integrators.trig_core import N_WORKS
from .observables.energy_balance import WorkSampler, fill_work_rows, work_sources

#: Seconds of wall clock between two progress callbacks.
PROGRESS_INTERVAL = 1.0
#: Most steps of one batch (:meth:`Simulation.sample_blocks`): a few ms to tens of ms of work,
#: so that ``should_stop`` is polled often and a block's output channels fit in cache.
BATCH_STEPS = 1000
#: Most bytes of the states one batch records.
BATCH_BYTES = 1 << 22
#: A sample time within this fraction of a step of a fixed-step solver's step end is that step end
#: (as :data:`tricontact.sim.integrators.trig_core.DT_SNAP` merges a last step shorter than it).
GRID_TOL = 1e-9


class Simulation:
    """A simulation in progress: model, stepper and the latest committed state.

    Parameters
    ----------
    model : Model
    t_end : float
        Simulated time at which the run ends, s (``inf`` for an open-ended run).
    method, tol, stabilization, formulation, dt, kernel : optional overrides of the scene's
        ``solver`` settings (see :mod:`tricontact.sim.integrators.stepper` and :mod:`tricontact.sim.integrators.formulations`).
    projection : bool, optional
        Shorthand: True means ``stabilization = "projection"``, False ``"none"``.

    Notes
    -----
    The scene's solver is taken as it stands (the web UI sets its own target, ``VIEW_ACCURACY``);
    :func:`run` is where the one default of the API, the sweep and the command line is applied
    (:func:`default_accuracy`), and where a run ends on its drive's arrival (:func:`planned_end`).
    """

    def __init__(self, model: Model, t_end: float = math.inf, method: str | None = None,
                 tol: float | None = None, projection: bool | None = None, stabilization: str | None = None,
                 formulation: str | None = None, dt: float | None = None, kernel: str | None = None):
        if projection is not None:
            stabilization = "projection" if projection else "none"
        overrides = {f"solver.{key}": value for key, value in dict(
            method=method, tol=tol, stabilization=stabilization, formulation=formulation, dt=dt,
            kernel=kernel).items() if value is not None}
        if overrides:       # through the scene, which checks them: its TOML in a CSV header is the run
            model = dataclasses.replace(model, scene=model.scene.replace(**overrides))
        #: What ``auto`` planned (:func:`tricontact.sim.scenes.methods.plan_auto`), None for a given method.
        self.plan = None
        sv, top = model.scene.solver, float(model.basis.frequencies.max())
        horizon = t_end if math.isfinite(t_end) else OPEN_HORIZON
        if sv.method == "auto":
            self.plan = plan_auto(model.scene, top, horizon, model.fundamental)
        elif sv.method in TRIG_METHODS and not sv.dt > 0:      # a trig method without a step: plan it
            self.plan = plan_trig(model.scene, sv.method, top, horizon, sv.accuracy or HEADLESS_ACCURACY,
                                  model.fundamental)
        if self.plan is not None and self.plan.overrides:     # what it implies, through the scene as well
            model = dataclasses.replace(model, scene=model.scene.replace(**self.plan.overrides))
        sv = model.scene.solver
        self.model = model
        self.method = self.plan.method if self.plan is not None else sv.method
        #: Why this method: for ``auto``, what it picked and the reason (and a trig method's planned step).
        self.method_reason = self.plan.reason if self.plan is not None else "given"
        self.tol = sv.tol
        self.stabilization = sv.stabilization
        dt = sv.dt if sv.dt > 0 else None
        if model.foot_modes is None:
            self.y0_eliminated, self.assembly_iterations = initial_state(model)
        else:                   # the cart in its mean axes has no hinge-chain model: its formulation assembles it
            self.y0_eliminated, self.assembly_iterations = None, 0
        self.formulation = make_formulation(model, sv.formulation, self.method,
                                            self.y0_eliminated)
        self.y0 = (self.y0_eliminated if self.formulation.name == "eliminated"
                   else self.formulation.assemble(model, self.y0_eliminated))
        bound = t_end if math.isfinite(t_end) else 1e300
        self.stepper = Stepper(model, self.y0, 0.0, bound, method=self.method, tol=self.tol,
                               stabilization=self.stabilization, formulation=self.formulation, dt=dt,
                               baumgarte=(sv.baumgarte_alpha, sv.baumgarte_beta))

    @property
    def stopped(self) -> RunStopped | None:
        return self.stepper.stopped

    @property
    def done(self) -> bool:
        return self.stepper.status != "running"

    @property
    def t(self) -> float:
        """Time of the last committed step, s."""
        return self.stepper.t

    def describe(self) -> str:
        """One line naming the method, stabilisation and formulation of the run."""
        return (f"method={self.method} tol={self.tol:g} stabilization={self.stabilization} "
                f"formulation={self.formulation.name}")

    def states_at(self, times: np.ndarray, should_stop: Callable[[], str | bool | None] | None = None):
        """Yield ``(t, state)`` (the formulation's own state) for each of the increasing ``times``.

        Steps as far as needed; stops early (without raising) when the stepper fails
        or ``should_stop()`` returns something true (a string is taken as the reason),
        in which case ``stopped`` says why.
        """
        st = self.stepper
        i = 0
        n = len(times)
        while i < n and times[i] <= st.t:      # times already covered (e.g. t = 0)
            yield float(times[i]), (st.y.copy() if times[i] == st.t else st.dense_output()(times[i]))
            i += 1
        while i < n and st.status == "running":
            if _stop_requested(st, should_stop):
                return
            st.step()
            dense = None
            end = st.t if st.status != "failed" else st.valid_until
            while i < n and times[i] <= end and (st.status != "failed" or end > st.t_old):
                if times[i] == st.t and st.status != "failed":
                    yield float(times[i]), st.y.copy()
                else:
                    dense = dense or st.dense_output()
                    yield float(times[i]), dense(times[i])
                i += 1

    def sample_blocks(self, times: np.ndarray, should_stop: Callable[[], str | bool | None] | None = None,
                      works: bool = False):
        """Yield ``(t (K,), states (K, n))`` blocks for the increasing ``times``: :meth:`states_at` in blocks.

        Where the solver batches its steps (``trig``, ``trig4``: :meth:`Stepper.advance_many`) and
        the times fall on its step ends (``dt_out`` a multiple of ``dt``), the steps up to a block's
        last sample run in one call and its states are the recorded step ends; where they fall between
        step ends, the steps up to the last sample a batch reaches run in one call and the samples come
        from the dense output of the steps holding them (:meth:`Stepper.advance_sampling`: any ``dt``
        keeps the batched path).  A batch stops short
        before a step that would fail (and at the step limit): the samples from there on come from
        :meth:`states_at`, whose normal :meth:`Stepper.step` stops the run with every check and
        sample of a run without batches.  Otherwise the blocks are single samples of :meth:`states_at`.

        ``works``: the blocks are ``(t, states, works (K, 4))`` with the work the solver integrates itself
        (:meth:`Stepper.track_work`, :meth:`Stepper.works_at`) at each sample; for samples on step ends.
        """
        st = self.stepper
        times = np.asarray(times, dtype=float)
        for block in self._blocks(times, should_stop, works):
            if not works:
                yield block[:2]
            elif block[2] is None:          # single samples: the work at the step end they fall on
                yield block[0], block[1], np.array([st.works_at(float(t)) for t in block[0]], dtype=float)
            else:
                yield block[0], block[1], work_terms(block[2])

    def _blocks(self, times: np.ndarray, should_stop, works: bool):
        """:meth:`sample_blocks`' blocks as ``(t, states, tracked works (K, N_WORKS) of a batch or None)``."""
        st = self.stepper
        grid = st.step_grid()
        i, n = 0, len(times)
        if grid is not None:
            t0, dt = grid
            k = np.rint((times - t0) / dt)
            on = np.abs(times - (t0 + k * dt)) <= GRID_TOL * dt     # samples on step ends
            k = k.astype(np.int64)                                   # ... and their step numbers
            need = np.floor((times - t0) / dt + GRID_TOL).astype(np.int64) + 1     # steps to reach each sample
            size = len(st.y)
            most = max(1, min(BATCH_STEPS, BATCH_BYTES // (8 * size)))
            buf = np.empty((most, size))
            wbuf = np.empty((most, N_WORKS)) if works else None
        while grid is not None and i < n and st.status == "running":
            if times[i] > st.t and _stop_requested(st, should_stop):     # before every batch
                return
            if not on[i] and times[i] > st.t:
                # Samples between step ends (a dt that does not divide dt_out): the steps up to the one holding
                # the last sample within a batch, in one batch, and the samples (those on step ends among them)
                # from the dense output of the steps holding them (Stepper.advance_sampling).
                n_cur = int(round((st.t - t0) / dt))
                j = max(i, int(np.searchsorted(need, n_cur + most, side="right")) - 1)  # the last within a batch
                done, states = st.advance_sampling(times[i:j + 1], int(max(1, min(need[j] - n_cur, most))), buf)
                if done:
                    if len(states):
                        yield times[i:i + len(states)], states, None
                        i += len(states)
                    continue
                for t, y in self.states_at(times[i:i + 1], should_stop):     # a step that fails: alone
                    yield np.array([t]), y[None, :], None
                i += 1
                continue
            j = i                                   # the block's last sample
            if times[i] > st.t:
                n_cur = int(round((st.t - t0) / dt))
                if k[i] - n_cur > most:             # no sample within a batch: steps only
                    if st.advance_many(most, buf, wbuf) == most:
                        continue
                else:
                    while j + 1 < n and on[j + 1] and k[j + 1] - n_cur <= most:
                        j += 1
                    n_batch = int(k[j]) - n_cur
                    done = st.advance_many(n_batch, buf, wbuf)
                    reached = i + int(np.searchsorted(k[i:j + 1] - n_cur, done, side="right"))
                    if reached > i:
                        rows_ = k[i:reached] - n_cur - 1
                        yield times[i:reached], buf[rows_], (wbuf[rows_] if works else None)
                        i = reached
                    if i > j:
                        continue
            # The rest of the block, after a batch that stopped short: single steps, which stop as they do.
            for t, y in self.states_at(times[i:j + 1], should_stop):
                yield np.array([t]), y[None, :], None
            i = j + 1
        # The rest: steps one at a time; or, after the last step (a step longer than the output interval),
        # the samples inside it from its dense output; or, of a run stopped before its first step, its start.
        if i < n and (st.status in ("running", "finished") or st.nsteps == 0):
            for t, y in self.states_at(times[i:], should_stop):
                yield np.array([t]), y[None, :], None

    def output_rows(self, times: np.ndarray, states: np.ndarray) -> np.ndarray:
        """Channel rows (K, C) of :func:`tricontact.sim.observables.channels.channel_names` for ``states`` (K, n) at ``times`` (K,) s."""
        block = getattr(self.formulation, "output_rows", None)
        if block is not None:
            return block(self.model, times, states)
        return np.array([row(self.model, t, self.outputs(y, t)) for t, y in zip(times, states)])

    def advance_to(self, t_target: float) -> np.ndarray | None:
        """Approach-1 state at ``t_target`` (>= the last step's start), or None if the run stopped first."""
        for _, state in self.states_at(np.array([float(t_target)])):
            return self.formulation.to_eliminated(self.model, state)
        return None

    def outputs(self, state: np.ndarray, t: float = np.nan) -> dict:
        """Channel values of one of this run's states at time t, s (see :mod:`tricontact.sim.observables.channels`)."""
        return self.formulation.outputs(self.model, state, t)   # t: a drive's reference (tricontact.sim.bodies.drive)


#: Static starts (``initial.static``) solved in this process, by the static problem (:func:`static_key`): their
#: plate modes' amplitudes (NM,) sqrt(kg) m, the next start's first guess.  A sweep's points that share a
#: static problem (a speed sweep: the speed only launches the cart) pay for its solve once per worker.
_STATIC_STARTS: dict[str, np.ndarray] = {}
#: Most static starts kept per process (the oldest is dropped).
STATIC_MEMO_SIZE = 64
#: Keys the static start does not read: the cart's launch (``drive.speed``), where its travel ends, the run's
#: length, output and solver (but the kinematics, ``solver.small_angle``), and the first guess (``initial.etaN``).
STATIC_FREE_KEYS = {"drive": ("speed", "end_station"), "output": None, "solver": None}


def static_key(scene) -> str | None:
    """The static problem of ``scene`` as text (equal texts: the same static start), or None where no static
    start is memoised: no ``initial.static``, or a flexible cart (its modes are not scene keys)."""
    if not scene.initial.static or scene.cart.modes:
        return None
    from .scenes.scene import scene_to_dict
    data = scene_to_dict(scene)
    for key in ("name", "description"):
        data.pop(key, None)
    for section, names in STATIC_FREE_KEYS.items():
        if names is None:
            data.pop(section, None)
        else:
            for n in names:
                data.get(section, {}).pop(n, None)
    data["initial"] = {k: v for k, v in data["initial"].items() if not k.startswith("eta")}
    data["small_angle"] = scene.solver.small_angle
    return repr(sorted((k, sorted(v.items()) if isinstance(v, dict) else v) for k, v in data.items()))


def initial_state(model: Model) -> tuple[np.ndarray, int]:
    """:func:`tricontact.sim.dynamics.assembly.assemble`'s initial state of ``model`` and its Newton iterations; a
    static start whose problem this process has solved (:data:`_STATIC_STARTS`) starts its Newton iteration from
    that solution, which meets the static start's test at once (one residual: the same convergence test)."""
    from .dynamics.assembly import assemble

    key = static_key(model.scene)
    eta = _STATIC_STARTS.get(key) if key is not None else None
    if eta is None:
        y0, iterations = assemble(model)
    else:
        guess = {f"initial.eta{k + 1}": float(v) for k, v in enumerate(eta)}
        y0, iterations = assemble(dataclasses.replace(model, scene=model.scene.replace(**guess)))
    if key is not None:
        if len(_STATIC_STARTS) >= STATIC_MEMO_SIZE and key not in _STATIC_STARTS:
            _STATIC_STARTS.pop(next(iter(_STATIC_STARTS)))
        _STATIC_STARTS[key] = np.array(y0[model.layout.q][6:6 + model.n_plate_modes])
    return y0, iterations


def _stop_requested(st, should_stop) -> bool:
    """Whether ``should_stop()`` asks the run to stop now; if so the stepper is stopped, ``stopped`` saying why
    (a string it returns is the reason)."""
    why = should_stop() if should_stop is not None else None
    if why:
        st.status = "failed"
        st.stopped = Interrupted(st.t, why if isinstance(why, str) else "stop requested")
    return bool(why)


def mode_order(basis) -> str:
    """The header's ``eta1=(1,1) eta2=(2,1) ...``: the (i, k) of each sine mode (labels such as
    "1119" do not say whether they are (1,119) or (11,19)), else the basis's labels."""
    if isinstance(basis, SimplySupportedPlate):
        names = [f"({i},{k})" for i, k in basis.modes]
    else:
        names = list(basis.labels)
    return " ".join(f"eta{n + 1}={name}" for n, name in enumerate(names))


def on_step_grid(sim: Simulation, times: np.ndarray) -> bool:
    """Whether every one of ``times`` (s), and every breakpoint where the method restarts, is a step end of
    ``sim``'s fixed-step solver (within :data:`GRID_TOL` of a step); False for an adaptive one."""
    grid = sim.stepper.step_grid()
    if grid is None:
        return False
    t0, dt = grid
    every = np.concatenate([times, sim.stepper.breakpoints()])
    return bool(np.all(np.abs(every - (t0 + np.rint((every - t0) / dt) * dt)) <= GRID_TOL * dt))


def sample_times(t_end: float, dt_out: float) -> np.ndarray:
    """Regular output grid 0, dt, 2 dt, ... up to and including ``t_end``."""
    n = int(math.floor(t_end / dt_out + 1e-9))
    times = np.arange(n + 1) * dt_out
    if t_end - times[-1] > 1e-9 * dt_out:
        times = np.append(times, t_end)
    return times


@dataclasses.dataclass(frozen=True)
class PlannedEnd:
    """How a run of a scene ends (:func:`planned_end`).

    ``kind``: ``"t_end"`` (at ``t``), ``"arrival"`` (a prescribed travel's arrival, known before the run:
    ``t = arrival + after``) or ``"settle"`` (a PD drive's arrival, found during the run when it has settled
    at ``drive.target``: the run ends ``max(after, drive.settle_hold)`` s after it, or at the cap ``t`` =
    ``output.t_end`` if it never settles).  ``t`` (s) bounds the stepper; ``arrival`` (s, nan when found
    during the run or none); ``after`` (s) of free vibration after the arrival (``output.after_arrival``).
    """

    kind: str
    t: float
    arrival: float = math.nan
    after: float = 0.0


def planned_end(scene, t_end: float | None = None) -> PlannedEnd:
    """How a run of ``scene`` ends: at ``t_end`` (s) when given; else as ``output.end`` says: ``"t_end"`` at
    ``output.t_end``, ``"arrival"`` on the drive's arrival (:func:`tricontact.sim.bodies.drive.arrival_time`)
    plus ``output.after_arrival`` s."""
    o = scene.output
    if t_end is not None or o.end != "arrival":
        return PlannedEnd("t_end", o.t_end if t_end is None else float(t_end))
    arrival = arrival_time(scene)
    if math.isfinite(arrival):
        return PlannedEnd("arrival", arrival + o.after_arrival, arrival, o.after_arrival)
    return PlannedEnd("settle", o.t_end, math.nan, o.after_arrival)


def _arrival_words(scene) -> str:
    """Where a scene's travel arrives, for a status line."""
    d = scene.drive
    if d.mode == "prescribed" and d.profile == "constant":
        return f"at drive.end_station = {d.end_station:g} m"
    return f"at drive.target = {d.target:g} m" + (", settled" if d.mode != "prescribed" else "")


#: ``accuracy`` of :func:`run` (and of ``tricontact sweep`` and ``tricontact --headless``) when the caller
#: gives none: :func:`default_accuracy`.
DEFAULT_ACCURACY = "default"
#: Solver options whose choice turns the default target off (:func:`default_accuracy`): ``auto`` would replace
#: them (a trigonometric method implies its tol, formulation and stabilisation).
CHOICES_WITHOUT_DEFAULT = ("tol", "stabilization", "formulation", "projection")


def default_accuracy(scene, accuracy: float | str | None = DEFAULT_ACCURACY, given: tuple[str, ...] = ()) -> float:
    """The accuracy target (m; 0: none) a run of ``scene`` takes: the one default of :func:`run`,
    ``tricontact sweep`` and ``tricontact --headless``.

    ``accuracy`` a number: that target.  None (or 0): none, the scene's solver as written (``auto`` then
    runs DOP853 at ``solver.tol``: the reference runs of the tests).  :data:`DEFAULT_ACCURACY`: the scene's
    ``solver.accuracy`` if it has one, else :data:`~tricontact.sim.scenes.methods.HEADLESS_ACCURACY` (``auto``
    on the fast core where it applies), unless the solver was asked for otherwise: ``given`` (the solver options
    the caller chose) holds one of :data:`CHOICES_WITHOUT_DEFAULT`, or the scene sets one of them away from its
    default (``solver.tol``, ``solver.stabilization``, ``solver.formulation``); then none: DOP853 at that
    tol, as ``--tol`` asks.
    """
    if accuracy is None:
        return 0.0
    if not isinstance(accuracy, str):
        return float(accuracy)
    if accuracy != DEFAULT_ACCURACY:
        raise InputError("accuracy", accuracy, f"must be a number of metres, None or {DEFAULT_ACCURACY!r}")
    if scene.solver.accuracy > 0:
        return float(scene.solver.accuracy)
    if set(given) & set(CHOICES_WITHOUT_DEFAULT):
        return 0.0
    sv, default = scene.solver, type(scene.solver)()
    chosen = any(getattr(sv, k) != getattr(default, k) for k in CHOICES_WITHOUT_DEFAULT if hasattr(default, k))
    return 0.0 if chosen else HEADLESS_ACCURACY


def run(model: Model, t_end: float | None = None, dt_out: float | None = None,
        method: str | None = None, tol: float | None = None,
        progress: Callable[[float, float], None] | None = None,
        should_stop: Callable[[], bool] | None = None, accuracy: float | str | None = DEFAULT_ACCURACY,
        **solver) -> Trajectory:
    """Run a scene's model and sample it every ``dt_out`` up to ``t_end``.

    Parameters
    ----------
    model : Model
        The constant model (:func:`tricontact.sim.build_model`); its scene's ``[solver]`` is the default of every
        option below.
    t_end : float, optional
        End time, s. None: as the scene's ``output.end`` says (:func:`planned_end`: ``output.t_end``, or the
        drive's arrival plus ``output.after_arrival``).
    dt_out : float, optional
        Output interval, s (default the scene's ``output.dt_out``); the samples are :func:`sample_times`.
    method : str, optional
        ``"auto"``, ``"dop853"``, ``"trig"``, ``"trig4"``, ``"trig6"``, ... (``solver.method``).
    tol : float, optional
        DOP853's relative and absolute tolerance (``solver.tol``); a ``tol`` given turns the default ``accuracy``
        off.
    progress : callable ``(t, t_end)``, optional
        Called about every :data:`PROGRESS_INTERVAL` s of wall clock, with the times in s.
    should_stop : callable ``() -> bool | str``, optional
        Polled between output blocks; a true value ends the run there (a string is the reason the status
        gives; ``Trajectory.ended`` is then "stopped").
    accuracy : float or None
        The global error target ``auto`` plans for, m (:func:`default_accuracy`: by default the scene's
        ``solver.accuracy``, else :data:`~tricontact.sim.scenes.methods.HEADLESS_ACCURACY`, as
        ``tricontact --headless``). None: the scene's solver as written (DOP853 at ``solver.tol`` under auto).
    **solver
        The other :class:`Simulation` overrides: ``stabilization``, ``formulation``, ``dt`` (s).

    Returns
    -------
    Trajectory
        Every channel (:func:`~tricontact.sim.observables.channels.channel_names`) at every sample, (n, channels),
        SI units; ``finished``, ``status`` and the provenance ``header``. A run that must stop (a diverging step,
        the cart off the plate, a stop asked for) returns the samples so far with ``finished = False`` and a
        status naming the reason and the time.

    Raises
    ------
    InputError
        On bad input, before the run, naming the parameter and its value.
    """
    given = tuple(k for k, v in dict(solver, tol=tol, method=method).items() if v is not None)
    target = default_accuracy(model.scene, accuracy, given)
    if target != model.scene.solver.accuracy:
        model = dataclasses.replace(model, scene=model.scene.replace(**{"solver.accuracy": target}))
    end = planned_end(model.scene, t_end)
    dt_out = model.scene.output.dt_out if dt_out is None else float(dt_out)
    cpu0 = time.process_time()
    sim = Simulation(model, end.t, method=method, tol=tol, **solver)
    sim.stepper.ready_kernel()         # a compiled kernel for every step, also those taken one at a time
    names = channel_names(sim.model)   # its scene holds the overrides: the CSV header is the run
    blocks = _blocks(sim, names, sample_times(end.t, dt_out), should_stop)
    rows, arrival = _collect(sim, names, end, blocks, progress)
    return _trajectory(sim, names, rows, end, arrival, dt_out, time.process_time() - cpu0)


def _blocks(sim: Simulation, names: list[str], times: np.ndarray, should_stop):
    """The run's output as blocks ``(channel rows (B, channels), t (B,))`` at the sample ``times`` (s): the
    channels of each block's states, and where the model has work sources their works up to each sample
    (integrated by the trig steps on their grid, else by quadrature on the dense output)."""
    model = sim.model
    if not work_sources(model):
        return ((sim.output_rows(tb, states), tb) for tb, states in sim.sample_blocks(times, should_stop))
    if on_step_grid(sim, times) and sim.stepper.track_work():
        blocks = sim.sample_blocks(times, should_stop, works=True)   # trig*: integrated by the steps
    else:                           # by quadrature on the dense output (tricontact.sim.observables.energy_balance)
        blocks = iter(WorkSampler(model, sim, times, should_stop))
    return ((fill_work_rows(names, sim.output_rows(tb, states), works), tb) for tb, states, works in blocks)


def _collect(sim: Simulation, names: list[str], end, blocks, progress) -> tuple[list[np.ndarray], float]:
    """The channel rows of ``blocks`` (:func:`_blocks`) up to the travel's end (``end``: :func:`planned_end`; a PD
    drive's arrival found from the samples of s and s_dot), and the arrival time s (nan: none); a non-finite row
    stops the run (``sim.stepper`` failed)."""
    model, rows, last = sim.model, [], time.perf_counter()
    arrival, t_stop = end.arrival, (end.t if end.kind == "arrival" else math.inf)
    settle = None
    if end.kind == "settle":        # a PD drive: its arrival from the samples of s and s_dot
        settle = (names.index("s"), names.index("s_dot"), profile_from_scene(model.scene).t_end)
    for values, tb in blocks:
        good = np.all(np.isfinite(values), axis=1)
        if not good.all():          # e.g. an energy that overflows: stop, do not write it
            bad = int(np.argmin(good))
            rows.append(values[:bad])
            sim.stepper.status = "failed"
            sim.stepper.stopped = NonFiniteState(float(tb[bad]), "an output channel became non-finite")
            break
        rows.append(values)
        if settle is not None and tb[-1] >= settle[2] and not math.isfinite(arrival):
            so_far = np.concatenate(rows)
            arrival = settled_from(so_far[:, 0], so_far[:, settle[0]], so_far[:, settle[1]], model.scene, settle[2])
            if math.isfinite(arrival):
                t_stop = arrival + max(end.after, model.scene.drive.settle_hold)
        if tb[-1] >= t_stop * (1.0 - GRID_TOL):        # the travel is done: a clean end
            rows[-1] = values[tb <= t_stop * (1.0 + GRID_TOL)]
            break
        if progress is not None and time.perf_counter() - last > PROGRESS_INTERVAL:
            progress(float(tb[-1]), end.t)
            last = time.perf_counter()
    return rows, arrival


def _trajectory(sim: Simulation, names: list[str], rows: list[np.ndarray], end, arrival: float, dt_out: float,
                cpu: float) -> Trajectory:
    """The :class:`Trajectory` of a run: its rows, its status line (how it ended, the counters, ``cpu`` s) and
    its header (the version, the scene and options as run, the method and why)."""
    st, model, t_end = sim.stepper, sim.model, end.t
    counters = (f"steps {st.nsteps}, rhs evaluations {st.nfev}, projections {st.nprojections}, "
                f"newton iterations {st.nnewton}, cpu {cpu:.3f} s")
    arrived = sim.stopped is None and math.isfinite(arrival)
    t_last = float(rows[-1][-1, 0]) if rows and len(rows[-1]) else st.t
    if arrived:
        status = (f"finished at t = {t_last:.6g} s: crossing done, arrived {_arrival_words(model.scene)} at "
                  f"t = {arrival:.6g} s, then {t_last - arrival:.6g} s after ({counters})")
    elif sim.stopped is None:
        why = (f": not arrived (the drive did not settle at drive.target by output.t_end = {t_end:g} s) "
               if end.kind == "settle" else " ")
        status = f"finished at t = {st.t:.6g} s{why}({counters})"
    else:
        status = f"{sim.stopped} ({counters})"
    header = {
        "tricontact": __version__,
        "scene": model.scene.name,
        "options": f"{sim.describe()} small_angle={model.small_angle} "
                   f"t_end={t_end:g} dt_out={dt_out:g} modes={model.n_modes}",
        "method": sim.method_reason if sim.method_reason != "given" else f"{sim.method} (given)",
        "end": (f"arrival at t = {arrival:.9g} s (crossing done), then {t_last - arrival:.9g} s after"
                if arrived else "t_end" if sim.stopped is None else "stopped"),
        "mode order": mode_order(model.basis),
        "scene toml": model.scene.to_toml().strip(),
    }
    traj = Trajectory(names, np.concatenate(rows) if rows else np.zeros((0, len(names))), status,
                      sim.stopped is None, header)
    traj.cpu_seconds = cpu
    traj.stepper = st
    traj.method = sim.method
    traj.model = model                          # with the scene as run (overrides and auto's plan applied)
    traj.predicted_error = sim.plan.predicted if sim.plan is not None else math.nan
    #: Why the run ended: "arrival" (the travel done, :func:`planned_end`), "t_end", or "stopped" (see status).
    traj.ended = "arrival" if arrived else "t_end" if sim.stopped is None else "stopped"
    #: When the travel arrived, s (nan: it did not, or the scene has none).
    traj.arrival_time = float(arrival) if arrived else math.nan
    return traj


#: Channels whose error ``accuracy`` bounds (the issue's: the cart's mass centre and the plate's midpoint).
ACCURACY_CHANNELS = ("X", "Y", "Z", "w_mid")
#: The finer run of :func:`estimate_error` for a scipy method: its tol divided by this.
CHECK_TOL_FACTOR = 100.0


def estimate_error(traj: Trajectory) -> tuple[float, str]:
    """An estimate (m) of the largest error of :data:`ACCURACY_CHANNELS` of a finished run ``traj`` of
    :func:`run`, by a second, finer run of the same scene, and how it was made.

    A fixed-step method of order p runs again at half the step: Richardson's estimate
    ``|y_h - y_h/2| 2^p / (2^p - 1)``; an adaptive method at its tol / :data:`CHECK_TOL_FACTOR`:
    ``|y_tol - y_fine|`` (the fine run's own error is about that factor smaller).
    """
    model = traj.model
    sv = model.scene.solver
    t_end, dt_out = float(traj.t[-1]), float(traj.t[1] - traj.t[0]) if len(traj.t) > 1 else model.scene.output.dt_out
    orders = {**TRIG_ORDERS, "rk4": 4, "midpoint": 2}
    if sv.method in orders:
        p = orders[sv.method]
        fine = run(model, t_end=t_end, dt_out=dt_out, dt=sv.dt / 2.0, accuracy=None)
        factor, how = 2.0 ** p / (2.0 ** p - 1.0), f"{sv.method} at dt {sv.dt / 2:.4g} s (Richardson, order {p})"
    else:
        tol = max(sv.tol / CHECK_TOL_FACTOR, 1e-14)
        fine = run(model, t_end=t_end, dt_out=dt_out, tol=tol, method=traj.method, accuracy=None)
        factor, how = 1.0, f"{traj.method} at tol {tol:.2g}"
    n = min(len(fine.t), len(traj.t))
    diff = max(float(np.abs(traj[c][:n] - fine[c][:n]).max()) for c in ACCURACY_CHANNELS)
    return factor * diff, how
