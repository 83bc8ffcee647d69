"""The simulation thread: the one owner of the simulation state.

Threads and who writes what (DESIGN.md, "The app"):

* GUI callbacks (viser's pool threads) only *post intents* -- restart with a new
  :class:`~tricontact.app.run_request.RunRequest`, play/pause, time scale, single step -- into one
  lock-guarded slot and wake the thread.  A newer restart replaces an older one
  that has not been applied yet, so rapid slider moves coalesce to the newest value.
* This thread takes the intents at the top of each iteration, between integrator
  steps (a step boundary), builds a fresh model and assembly for a restart, and
  advances the run by the simulated time it owes: wall clock x time scale since
  the last anchor.  It never integrates for more than :data:`STEP_BUDGET_FRACTION`
  of a frame before publishing, so the UI never stalls; when it falls behind by
  more than :data:`MAX_LAG` it drops the debt and the snapshot says it cannot
  keep up.
* After each iteration it publishes an immutable :class:`Snapshot` (read-only
  arrays) that the render loop reads; the rolling chart history is read through
  :meth:`SimThread.history`.
* Any exception is caught and shown in the snapshot; the thread keeps running
  and a restart (reset) recovers.

States are read from the stepper's dense output (one interpolant per accepted
step, cached), following the stepper contract of :mod:`tricontact.sim.integrators.stepper`.

Size: one module (~810 lines) because it is the one owner of the simulation state: the intents it
takes, the run it steps, the history it keeps and the snapshots it publishes share that state and
its lock, and a split would let a second module write it.
"""
from __future__ import annotations

import inspect
import math
import sys
import threading
import time
import traceback
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from tricontact.sim import (InputError, Model, Scene, Simulation, build_model, cart_points_exact, cart_rotation,
                            mass_centre, channel_names, channels, row, energy_parts, euler123_angles,
                            gauss_legendre, net_of_terms, power_terms, work_sources)

from .background_thread import BackgroundThread
from .method_choice import keeps_constraints_itself, reference_stabilization
from .run_request import RunRequest, travel_end
from .timeline import CHART_CHANNELS, ENERGY_CHANNELS, SAMPLE_DT, WINDOW, WORK_TERMS, Sample, Timeline, make_sample

#: Snapshots published per second of wall clock, Hz (the render loop runs at the same rate).
FRAME_RATE = 30.0
#: Fraction of a frame period the thread may spend integrating before it publishes.
STEP_BUDGET_FRACTION = 0.7
#: Wall-clock seconds the simulation may fall behind its pacing target before the
#: debt is dropped (re-anchored) and the readout says it cannot keep up.
MAX_LAG = 0.25
#: Seconds the "cannot keep up" flag stays up after the debt was last dropped.
LAG_HOLD = 1.0
#: Achieved / requested real-time factor below which the readout says it cannot keep up.
LAG_RATIO = 0.85
#: Wall-clock window over which the achieved real-time factor is measured, s.
RTF_WINDOW = 1.0
#: Full readouts (contact forces, energy, residual: one saddle-point solve each) per second of wall clock, Hz.
READOUT_RATE = 5.0
#: Simulated time between two history samples (charts, timeline, replay frames), s.
HISTORY_DT = SAMPLE_DT
#: Simulated time the history holds, s (the paper's Fig. 4 spans 100 s).
HISTORY_WINDOW = WINDOW
#: Wall-clock limit of one single-step request, s (at many modes a step is slow).
SINGLE_STEP_BUDGET = 2.0
#: Default time scale: simulated seconds per wall-clock second.
DEFAULT_TIME_SCALE = 5.0
#: Time-scale limits the thread accepts.
TIME_SCALE_RANGE = (0.1, 100.0)

#: What a run does at its clean end (:func:`travel_end`): wait there, or start again from t = 0.
END_PAUSE, END_LOOP = "pause", "loop"
#: Words of a prescribed crossing's clean end.
CROSSING_DONE = "crossing done"

#: Chart channels kept in the history, in order (lengths in m, angles in rad).
HISTORY_CHANNELS = ("t",) + CHART_CHANNELS


@dataclass(frozen=True, eq=False)
class Snapshot:
    """What the render loop may show: one immutable picture of the simulation.

    seq : int -- increases with every publish.
    run_id : int -- increases with every run started (0: none yet).
    spec, model : the running run's definition and model (None before the first run); while an
        instant of the history is viewed, the model of that instant's run.
    t : float -- display time of the state shown, s: the run's simulated time plus its
        ``spec.clock_start`` (a run resumed from an instant continues that instant's clock).
    q : (6 + NM,) generalised coordinates (hinge y in m, theta in rad, eta in sqrt(kg) m).
    xi : (n_xi,) contact coordinates, m (4 on the rails, 6 in planar mode; :mod:`tricontact.sim.core.state`).
    points : (P, 3) A2, B2, C2, the cart's b2 origin (its undeformed mass centre) and, for a
        flexible cart, the deck centre and the lumped leg points, in b1, m
        (:func:`tricontact.sim.contact.kinematics.cart_points_exact`).
    rotation : (3, 3) rotation of the cart frame b2 in b1.
    readout : dict channel name -> value (:func:`tricontact.sim.observables.channels.channels`), refreshed at
        :data:`READOUT_RATE`; ``readout["t"]`` says when; empty before the first.  A run
        whose energy is not conserved (:func:`work_sources`) adds ``work``: the work its
        sources did since t = 0, J (:class:`_WorkMeter`), and each source's share
        (:data:`tricontact.app.timeline.WORK_TERMS`, J).
    readout_state : (2 (6 + NM) + n_xi,) read-only approach-1 state of the readout's instant
        (``readout["t"]``; the instant of the history shown while ``viewing``), or None before the
        first readout: what the energy and mode panels show, all of one instant.
    energy0 : float -- energy of the assembled initial state, J (with a moving base the
        inertial energy ``energy_inertial``, the one the base's work changes).
    reference : dict or None -- the stabilised reference run's ``t``, ``drift``, ``residual`` and
        ``stabilization`` (its name).
    reference_pose : tuple or None -- the reference run's ``(q, xi, points, rotation)`` at ``reference["t"]``
        (as ``q``, ``xi``, ``points``, ``rotation`` above): where its cart is, drawn as a ghost beside this one.
    playing, time_scale : the pacing the user asked for.
    rtf : float or None -- achieved real-time factor (simulated s per wall s) over :data:`RTF_WINDOW`.
    lagging : bool -- the simulation cannot keep up with the requested time scale.
    stopped : str or None -- why the run stopped (e.g. a contact point left the plate).
    finished : str or None -- the run reached its clean end ("crossing done": its travel arrived,
        :func:`travel_end`); it waits there, or starts again when the end action is "loop".
    halted : bool -- the run was halted by an exception (shown in ``error``).
    error : str or None -- the last change that could not be applied, or an exception.
    notice : str -- warnings from building the model (e.g. a split equal-frequency pair).
    method : str -- the integrator the run uses (``auto`` resolved to what it picked).
    keeps_constraints : bool -- the run is unstabilised because its method accepts no stabilisation:
        it solves the constraints itself (trig's step ends, nullspace's coordinates).
    solver_scene : Scene or None -- the scene as run, ``auto``'s plan applied (its solver settings: the
        step, stabilisation and formulation it picked); ``model.scene`` is the scene as asked.
    viewing : bool -- the state shown is an instant of the history (scrubbed), not the live run;
        the live run is paused at ``live_t``.
    live_t : float -- display time of the live run, s (equal to ``t`` unless ``viewing``).
    restart_requested_at : float or None -- ``time.perf_counter()`` when the GUI
        message that started this run arrived.
    view_requested_at : float or None -- ``time.perf_counter()`` when the view of the instant shown
        was asked for (while ``viewing``).
    view_taken_at : float or None -- the ``received_at`` stamp of the newest view request the thread
        has taken (:meth:`SimThread.post_view`), shown or not (a restart, Back to live or an empty
        history drop it): a snapshot whose stamp is older than a request is of the time before it.
    published_at : float -- ``time.perf_counter()`` of this publish.
    """

    seq: int = 0
    run_id: int = 0
    spec: RunRequest | None = None
    model: Model | None = None
    t: float = 0.0
    q: np.ndarray | None = None
    xi: np.ndarray | None = None
    points: np.ndarray | None = None
    rotation: np.ndarray | None = None
    readout: dict[str, float] = field(default_factory=dict)
    readout_state: np.ndarray | None = None
    energy0: float = math.nan
    reference: dict[str, float] | None = None
    reference_pose: tuple | None = None
    playing: bool = True
    time_scale: float = DEFAULT_TIME_SCALE
    rtf: float | None = None
    lagging: bool = False
    stopped: str | None = None
    finished: str | None = None
    halted: bool = False
    error: str | None = None
    notice: str = ""
    method: str = ""
    keeps_constraints: bool = False
    solver_scene: Scene | None = None
    viewing: bool = False
    live_t: float = 0.0
    restart_requested_at: float | None = None
    view_requested_at: float | None = None
    view_taken_at: float | None = None
    published_at: float = 0.0

    @property
    def readout_t(self) -> float:
        """Display time of the readout's instant (``readout_state``), s: the instant of the history shown
        while ``viewing``, else the live readout's (on the run's clock, a resumed run's included)."""
        if self.viewing:
            return self.t
        return self.readout.get("t", math.nan) + (self.spec.clock_start if self.spec else 0.0)


@dataclass
class _Intents:
    """The lock-guarded slot GUI callbacks write into (see :class:`SimThread`)."""

    restart: RunRequest | None = None
    restart_at: float | None = None
    playing: bool = True
    time_scale: float = DEFAULT_TIME_SCALE
    steps: int = 0
    view: float | None = None          # display time of the history instant to show, s
    view_at: float | None = None       # time.perf_counter() when it was asked for
    end_action: str = END_PAUSE


class _Cursor:
    """Reads states of one :class:`~tricontact.sim.Simulation` at increasing times.

    Steps the simulation's stepper as far as needed and interpolates inside the
    last accepted step with its dense output, built once per step.
    """

    def __init__(self, simulation: Simulation, model: Model):
        self.simulation = simulation
        self.model = model
        self.stepper = simulation.stepper
        self.formulation = getattr(simulation, "formulation", None)
        conv = getattr(self.formulation, "to_eliminated", None)
        self._to_eliminated_takes_t = conv is not None and "t" in inspect.signature(conv).parameters
        self._names = channel_names(model)
        self._dense = None
        self._dense_key = math.nan

    @property
    def failed(self) -> bool:
        return self.stepper.status == "failed"

    def reach(self, t_target: float, deadline: float,
              on_step: Callable[["_Cursor", float], None] | None = None) -> float:
        """Step until the last step ends at or after ``t_target``, the run fails or
        ``time.perf_counter()`` passes ``deadline`` (at least one step is taken when
        one is needed).  ``on_step(cursor, t_upto)`` runs before each step and at the
        end, while the interval up to ``t_upto`` can still be read (chart samples).
        Returns the latest time a state can be read at, s."""
        st = self.stepper
        while st.t < t_target and st.status == "running":
            if on_step is not None:
                on_step(self, st.t)
            st.step()
            if time.perf_counter() > deadline:
                break
        t_reached = min(float(t_target), self.valid_time())
        if on_step is not None:
            on_step(self, t_reached)
        return t_reached

    def valid_time(self) -> float:
        """Latest time a state can be read at: the last step's end, or after a
        failure the time up to which the failed step is still good, s."""
        st = self.stepper
        if st.status != "failed":
            return st.t
        valid = getattr(st, "valid_until", None)
        try:
            t_old = st.t_old
        except TypeError:          # failed before any step was taken
            t_old = st.t
        return float(valid) if valid is not None and valid >= t_old else float(t_old)

    def state_at(self, t: float) -> np.ndarray:
        """Flat state at ``t`` within the last accepted step (or its end), a fresh array."""
        st = self.stepper
        if t == st.t and not self.failed:
            return np.array(st.y)
        if self._dense_key != st.t or self._dense is None:
            self._dense = st.dense_output()
            self._dense_key = st.t
        return np.asarray(self._dense(t), dtype=float)

    def eliminated(self, y: np.ndarray, t: float) -> np.ndarray:
        """The approach-1 state (:mod:`tricontact.sim.core.state` layout) of a state ``y`` of the run's formulation."""
        f = self.formulation
        if f is None or getattr(f, "name", "eliminated") == "eliminated":
            return y
        return f.to_eliminated(self.model, y, t) if self._to_eliminated_takes_t else f.to_eliminated(self.model, y)

    def readout(self, t: float, y: np.ndarray) -> dict[str, float]:
        """Channel values (:func:`tricontact.sim.observables.channels.channel_names`) of a state ``y`` of the run's formulation
        at time ``t`` (s; a drive's reference and a moving base depend on it)."""
        if self.formulation is None:
            values = channels(self.model, t, y)
        else:
            values = row(self.model, t, self.formulation.outputs(self.model, y, t))
        return dict(zip(self._names, map(float, values)))


class _WorkMeter:
    """The work ``W(t) = int_0^t P dt`` (J) of a run's work sources (:func:`tricontact.sim.observables.energy_balance.work_sources`), step by step.

    ``P`` (W) is :func:`tricontact.sim.observables.energy_balance.external_power`: the power of the base's reactions plus the
    drive's power less the modal damping's dissipation plus the load's, so that ``E(t) - E(0) = W(t)`` with
    ``E`` the inertial energy for a moving base, else the energy.  Each of its four terms
    (:func:`tricontact.sim.power_terms`, :data:`tricontact.app.timeline.WORK_TERMS`) is integrated on its own,
    and W is their balance, as the runner's sampler forms it.  Each accepted step's interval
    is integrated by :func:`tricontact.sim.observables.energy_balance.gauss_legendre` on the step's dense output (the rule the
    runner's :class:`tricontact.sim.observables.energy_balance.WorkSampler` applies per output interval; a step is as smooth,
    and ends on every jump of the right-hand side).
    """

    def __init__(self, cursor: _Cursor):
        self.cursor = cursor
        self.done_until = cursor.stepper.t          # W is complete up to here
        self.done = np.zeros(len(WORK_TERMS))

    def power(self, t: float) -> np.ndarray:
        """The power terms (P_base, P_drive, P_damping, P_load) (4,) at time t (s) within the last accepted step, W."""
        c = self.cursor
        return power_terms(c.model, c.eliminated(c.state_at(t), t), t)

    def _integral(self, a: float, b: float) -> np.ndarray:
        return np.asarray(gauss_legendre(self.power, a, b)) * np.ones(len(WORK_TERMS))

    def advance(self) -> None:
        """Add the last accepted step (call before every step: its dense output is still readable)."""
        end = self.cursor.valid_time()
        self.done += self._integral(self.done_until, end)
        self.done_until = max(self.done_until, end)

    def terms_at(self, t: float) -> np.ndarray:
        """Each source's work up to t (:data:`tricontact.app.timeline.WORK_TERMS`) (4,) J, for t within the
        last accepted step; a buffer stop's impulse before t (the stepper's ``stops``) in the drive's."""
        out = self.done + self._integral(self.done_until, t) - self._integral(t, self.done_until)
        out[WORK_TERMS.index("work_drive")] += sum(w for t_stop, w in self.cursor.stepper.stops if t_stop < t)
        return out

    def at(self, t: float) -> float:
        """W(t), J, for t within the last accepted step."""
        return net_of_terms(self.terms_at(t))


@dataclass
class _Run:
    """A run in progress; owned by the simulation thread."""

    run_id: int
    spec: RunRequest
    model: Model
    cursor: _Cursor
    reference: _Cursor | None
    energy0: float
    notice: str
    restart_requested_at: float | None
    work: _WorkMeter | None = None
    t: float = 0.0
    raw: np.ndarray | None = None          # state in the formulation's layout
    state: np.ndarray | None = None        # the same state in the approach-1 layout
    stopped: str | None = None
    finished: str | None = None
    end: float = math.inf                  # run time of the clean end (travel_end), s
    halted: bool = False
    reference_stabilization: str | None = None
    keeps_constraints: bool = False
    solver_scene: Scene | None = None


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


class SimThread(BackgroundThread):
    """Background thread running the simulation of a :class:`RunRequest`, paced to the wall clock.

    Parameters
    ----------
    spec : RunRequest
        The first run (started as soon as the thread starts).
    time_scale : float
        Simulated seconds per wall-clock second.
    playing : bool
        Start running (True) or paused at t = 0.
    frame_rate : float
        Snapshots published per second, Hz.
    simulation_factory : callable, optional
        ``factory(model, stabilization) -> Simulation`` (``stabilization`` None: the
        scene's); tests substitute it.
    timeline : Timeline, optional
        The history buffer this thread writes (default: a new one of :data:`HISTORY_WINDOW` s).
    """

    thread_name = "tricontact-sim"

    def __init__(self, spec: RunRequest, time_scale: float = DEFAULT_TIME_SCALE, playing: bool = True,
                 frame_rate: float = FRAME_RATE,
                 simulation_factory: Callable[[Model, str | None], Simulation] | None = None,
                 timeline: Timeline | None = None):
        super().__init__()
        self._lock = threading.Lock()
        self._intents = _Intents(restart=spec, playing=playing, time_scale=_clamp_scale(time_scale))
        self._wake = threading.Event()
        self._period = 1.0 / frame_rate
        self._factory = simulation_factory or (lambda model, stab: Simulation(model, stabilization=stab))
        self._latest = Snapshot(playing=playing, time_scale=self._intents.time_scale)
        self._published = threading.Condition()
        #: The run's history (written by this thread only; read from any).
        self.timeline = timeline or Timeline(HISTORY_WINDOW, HISTORY_DT)
        # Owned by the thread from here on.
        self._run: _Run | None = None
        self._run_count = 0
        self._seq = 0
        self._playing = playing
        self._scale = self._intents.time_scale
        self._anchor = (0.0, time.perf_counter())   # (simulated t, wall clock) of the pacing anchor
        self._lag_until = 0.0
        self._rtf_samples: deque[tuple[float, float]] = deque()
        self._readout: dict[str, float] = {}
        self._readout_state: np.ndarray | None = None
        self._next_readout = 0.0
        self._next_history_t = 0.0
        self._history_t0 = 0.0
        self._history_k = 0
        self._reference: dict[str, float] | None = None
        self._reference_pose: tuple | None = None
        self._error: str | None = None
        self._view: Sample | None = None            # the history instant shown instead of the live run
        self._view_readout: dict[str, float] = {}
        self._view_requested_at: float | None = None
        self._view_published_for: float | None = None
        self._view_taken_at: float | None = None   # Snapshot.view_taken_at
        #: perf_counter() of a view request -> of the publish that showed it, s (the benchmark reads them).
        self.view_latencies: list[float] = []

    # ---- lifecycle (start, stop, alive: tricontact.app.background_thread.Worker) ----------------------------------------------
    def _wake_up(self) -> None:
        self._wake.set()

    # ---- intents (any thread) --------------------------------------------------------------------------
    def post_restart(self, spec: RunRequest, received_at: float | None = None) -> None:
        """Restart from a fresh assembly of ``spec`` at the next step boundary (newest wins)."""
        with self._lock:
            self._intents.restart = spec
            self._intents.restart_at = time.perf_counter() if received_at is None else received_at
        self._wake.set()

    def post_playing(self, playing: bool) -> None:
        """Play (True: back to the live run if an instant of the history is shown) or pause."""
        with self._lock:
            self._intents.playing = bool(playing)
            if playing:
                self._intents.view = None
        self._wake.set()

    def post_end_action(self, action: str) -> None:
        """What a run does at its clean end: :data:`END_PAUSE` (wait there) or :data:`END_LOOP` (start again)."""
        if action not in (END_PAUSE, END_LOOP):
            raise InputError("end action", action, f"must be {END_PAUSE!r} or {END_LOOP!r}")
        with self._lock:
            self._intents.end_action = action
        self._wake.set()

    def post_time_scale(self, time_scale: float) -> None:
        with self._lock:
            self._intents.time_scale = _clamp_scale(time_scale)
        self._wake.set()

    def post_step(self) -> None:
        """Advance by one output interval of the scene (``output.dt_out``), paused or not."""
        with self._lock:
            self._intents.steps += 1
        self._wake.set()

    def post_view(self, t: float, received_at: float | None = None) -> None:
        """Pause the live run and show the history instant nearest to display time ``t`` (s)."""
        with self._lock:
            self._intents.view = float(t)
            self._intents.view_at = time.perf_counter() if received_at is None else received_at
            self._intents.playing = False
        self._wake.set()

    # ---- reading (any thread) --------------------------------------------------------------------------
    def latest(self) -> Snapshot:
        """The newest published snapshot (immutable)."""
        return self._latest

    def wait_newer(self, seq: int, timeout: float) -> Snapshot:
        """The newest snapshot once its ``seq`` differs from ``seq``, or after ``timeout`` s anyway."""
        with self._published:
            self._published.wait_for(lambda: self._latest.seq != seq, timeout)
            return self._latest

    def history(self) -> dict[str, np.ndarray]:
        """Chart history: :data:`HISTORY_CHANNELS` -> (K,) arrays over the timeline (t the display time)."""
        return self.timeline.chart_arrays()

    # ---- the thread ------------------------------------------------------------------------------------
    def _main(self) -> None:
        next_tick = time.perf_counter()
        while not self._stop.is_set():
            self._wake.clear()
            try:
                self._iterate()
            except Exception as exc:  # shown in the UI; the thread and the server keep running
                self._error = f"{type(exc).__name__}: {exc}"
                traceback.print_exc(file=sys.stderr)
                if self._run is not None:
                    self._run.halted = True
            try:
                self._publish()
            except Exception as exc:
                self._error = f"{type(exc).__name__} while publishing: {exc}"
                traceback.print_exc(file=sys.stderr)
            next_tick += self._period
            now = time.perf_counter()
            if next_tick < now:          # no catching up on missed frames
                next_tick = now
            self._wake.wait(next_tick - now)

    def _take_intents(self):
        with self._lock:
            it = self._intents
            out = (it.restart, it.restart_at, it.playing, it.time_scale, it.steps, it.view, it.view_at)
            it.restart, it.restart_at, it.steps, it.view_at = None, None, 0, None
        return out

    def _iterate(self) -> None:
        restart, restart_at, playing, scale, steps, view, view_at = self._take_intents()
        now = time.perf_counter()
        if view_at is not None:
            self._view_taken_at = view_at
        if restart is not None:
            with self._lock:                 # a new run shows itself, not an instant of the old one
                self._intents.view = view = None
            self._start_run(restart, restart_at)
        self._set_view(view, view_at)
        if playing != self._playing or scale != self._scale:
            self._playing, self._scale = playing, scale
            self._reanchor(now)
        run = self._run
        if run is not None and run.finished is not None and self._playing and self._end_action() == END_LOOP \
                and self._view is None:
            self._start_run(run.spec, None)            # the crossing again, from t = 0
            run = self._run
        if run is None or run.halted or run.stopped is not None or run.finished is not None:
            return
        if steps:
            if self._view is not None:       # Step leaves the history for the live run
                with self._lock:
                    self._intents.view = None
                self._set_view(None, None)
            target = run.t + steps * run.model.scene.output.dt_out
            self._advance(run, target, now + SINGLE_STEP_BUDGET)
            self._reanchor(time.perf_counter())
        elif self._playing:
            sim0, wall0 = self._anchor
            target = sim0 + (now - wall0) * self._scale
            self._advance(run, target, now + STEP_BUDGET_FRACTION * self._period)
            after = time.perf_counter()
            if (sim0 + (after - wall0) * self._scale) - run.t > MAX_LAG * self._scale:
                self._reanchor(after)
                self._lag_until = after + LAG_HOLD

    def _end_action(self) -> str:
        with self._lock:
            return self._intents.end_action

    def _set_view(self, view: float | None, requested_at: float | None) -> None:
        """Show the history instant nearest ``view`` (display time, s), or the live run (None)."""
        if view is None:
            self._view, self._view_readout = None, {}
            return
        sample = self.timeline.nearest(view)
        if sample is None:
            return
        if sample is not self._view:
            self._view = sample
            self._view_readout = sample_readout(sample)
        if requested_at is not None:
            self._view_requested_at = requested_at

    def _reanchor(self, now: float) -> None:
        self._anchor = (self._run.t if self._run is not None else 0.0, now)
        self._rtf_samples.clear()

    def _start_run(self, spec: RunRequest, requested_at: float | None) -> None:
        """Build and assemble ``spec``; on bad input keep the current run and show the message."""
        try:
            # (warnings.catch_warnings is not thread-safe: the model's warnings go to stderr,
            # and the split-pair notice is worked out here)
            scene = spec.scene()
            model = build_model(scene)
            simulation = self._factory(model, None)
            reference, notes = None, [split_pair_notice(model)]
            planned = getattr(simulation, "model", model).scene      # auto's plan applied (its method's settings)
            ref_stab = reference_stabilization(planned)
            keeps = ref_stab is None and planned.solver.stabilization == "none" and keeps_constraints_itself(planned)
            if ref_stab is not None:
                try:
                    reference = self._factory(model, ref_stab)
                except InputError as exc:
                    notes.append(f"no stabilised reference run: {exc}")
        except InputError as exc:
            self._error = f"not applied: {exc}"
            return
        self._run_count += 1
        cursor = _Cursor(simulation, model)
        t0 = cursor.stepper.t
        raw = cursor.state_at(t0)
        sources = work_sources(model)
        first = cursor.readout(t0, raw)
        energy0 = first["energy_inertial" if "base" in sources else "energy"]
        self._run = _Run(self._run_count, spec, model, cursor, _Cursor(reference, model) if reference else None,
                         energy0, "; ".join(n for n in notes if n), requested_at,
                         work=_WorkMeter(cursor) if sources else None, t=t0, raw=raw,
                         state=cursor.eliminated(raw, t0), reference_stabilization=ref_stab, keeps_constraints=keeps,
                         solver_scene=planned, end=travel_end(scene))
        state = self._run.state
        self._error = None
        self._readout, self._reference = {}, None
        self._reference_pose = None
        self._readout_state = None
        self._next_readout = 0.0
        self._view, self._view_readout = None, {}
        self.timeline.restart(keep_until=spec.clock_start if spec.clock_start > 0 else None)
        self._history_t0 = run_t = self._run.t
        self._record_history(self._run, run_t, state, cursor)
        self._history_k = 1
        self._next_history_t = run_t + HISTORY_DT
        self._reanchor(time.perf_counter())

    def _advance(self, run: _Run, target: float, deadline: float) -> None:
        """Advance ``run`` toward ``target`` (s) within ``deadline``; record history samples on the way."""
        cur = run.cursor
        target = min(target, run.end)

        def sample(c: _Cursor, t_valid: float) -> None:
            if run.work is not None:
                run.work.advance()
            while self._next_history_t <= t_valid:
                ts = self._next_history_t
                self._record_history(run, ts, c.eliminated(c.state_at(ts), ts), c)
                self._history_k += 1              # k dt, not a sum of dt's: the samples stay on the grid
                self._next_history_t = self._history_t0 + self._history_k * HISTORY_DT

        t_new = cur.reach(target, deadline, sample)
        if t_new > run.t or cur.failed:
            run.t = t_new
            run.raw = cur.state_at(t_new)
            run.state = cur.eliminated(run.raw, t_new)
        if cur.failed:
            run.stopped = str(cur.stepper.stopped)
        elif run.t >= run.end:
            run.finished = CROSSING_DONE
        if run.reference is not None and not run.reference.failed:
            t_ref = run.reference.reach(run.t, deadline + STEP_BUDGET_FRACTION * self._period)
            ref = run.reference.readout(t_ref, run.reference.state_at(t_ref))
            self._reference = {"t": t_ref + run.spec.clock_start, "drift": _drift(ref["energy"], run.energy0),
                               "residual": ref["residual"], "stabilization": run.reference_stabilization}
            rs = run.reference.eliminated(run.reference.state_at(t_ref), t_ref)
            q_ref = rs[run.model.layout.q]
            self._reference_pose = (_readonly(q_ref), _readonly(rs[run.model.layout.xi]),
                                    _readonly(cart_points_exact(run.model, q_ref)),
                                    _readonly(cart_rotation(run.model, q_ref)))

    def _record_history(self, run: _Run, t: float, state: np.ndarray, cursor: _Cursor) -> None:
        """Append the history sample of ``run`` at its time ``t`` (s), ``state`` its approach-1 state."""
        model = run.model
        q = state[model.layout.q]
        cm = mass_centre(model, q)             # the X, Y channels (a flexible cart's current mass centre)
        roll, pitch, _ = euler123_angles(cart_rotation(model, q))
        chart = (cm[0], cm[1], roll, pitch, float(model.mid_row @ q[6:]))
        works = run.work.terms_at(t) if run.work is not None else None
        parts = energy_parts(model, state)
        self.timeline.append(make_sample(t + run.spec.clock_start, t, run.run_id, model, state, chart,
                                         net_of_terms(works) if works is not None else math.nan, run.energy0,
                                         [parts[k] for k in ENERGY_CHANNELS], works))

    def _publish(self) -> None:
        now = time.perf_counter()
        run = self._run
        fields: dict[str, Any] = {}
        if run is not None and run.state is not None:
            q = run.state[run.model.layout.q]
            if now >= self._next_readout or not self._readout:
                self._readout = run.cursor.readout(run.t, run.raw)
                self._readout_state = _readonly(run.state)
                if run.work is not None:
                    works = run.work.terms_at(run.t)
                    self._readout["work"] = net_of_terms(works)
                    self._readout.update(zip(WORK_TERMS, map(float, works)))
                self._next_readout = now + 1.0 / READOUT_RATE
            running = self._playing and not run.halted and run.stopped is None and run.finished is None
            if running:
                self._rtf_samples.append((now, run.t))
                while len(self._rtf_samples) > 2 and now - self._rtf_samples[0][0] > RTF_WINDOW:
                    self._rtf_samples.popleft()
            rtf = None
            if len(self._rtf_samples) >= 2 and self._rtf_samples[-1][0] - self._rtf_samples[0][0] > 0.25 * RTF_WINDOW:
                (w0, s0), (w1, s1) = self._rtf_samples[0], self._rtf_samples[-1]
                rtf = (s1 - s0) / (w1 - w0)
            full = len(self._rtf_samples) >= 2 and self._rtf_samples[-1][0] - self._rtf_samples[0][0] > 0.5 * RTF_WINDOW
            lagging = running and (now < self._lag_until or (full and rtf is not None and rtf < LAG_RATIO * self._scale))
            live_t = run.t + run.spec.clock_start
            fields = dict(run_id=run.run_id, spec=run.spec, model=run.model, t=live_t, q=_readonly(q),
                          xi=_readonly(run.state[run.model.layout.xi]),
                          points=_readonly(cart_points_exact(run.model, q)),
                          rotation=_readonly(cart_rotation(run.model, q)), readout=dict(self._readout),
                          readout_state=self._readout_state,
                          energy0=run.energy0, reference=dict(self._reference) if self._reference else None,
                          reference_pose=self._reference_pose if self._reference else None,
                          rtf=rtf, lagging=lagging, stopped=run.stopped, finished=run.finished, halted=run.halted, notice=run.notice,
                          method=run.cursor.simulation.method if hasattr(run.cursor.simulation, "method") else "",
                          keeps_constraints=run.keeps_constraints, solver_scene=run.solver_scene, live_t=live_t,
                          restart_requested_at=run.restart_requested_at)
            view = self._view
            if view is not None:             # an instant of the history instead of the live state
                fields.update(model=view.model, t=view.t, q=view.q, xi=view.xi,
                              points=_readonly(cart_points_exact(view.model, view.q)),
                              rotation=_readonly(cart_rotation(view.model, view.q)),
                              readout=dict(self._view_readout), readout_state=view.state, energy0=view.energy0,
                              reference=None, reference_pose=None, rtf=None,
                              lagging=False, viewing=True, view_requested_at=self._view_requested_at)
        self._seq += 1
        snap = Snapshot(seq=self._seq, playing=self._playing and self._view is None, time_scale=self._scale,
                        error=self._error, view_taken_at=self._view_taken_at, published_at=now, **fields)
        with self._published:
            self._latest = snap
            self._published.notify_all()
        if self._view is not None and self._view_requested_at is not None and \
                self._view_requested_at != self._view_published_for:
            self.view_latencies.append(time.perf_counter() - self._view_requested_at)
            self._view_published_for = self._view_requested_at


def record_history(spec: RunRequest, t_end: float, window: float | None = None,
                   progress: Callable[[float, float], None] | None = None,
                   should_stop: Callable[[], bool] | None = None) -> tuple[Timeline, str | None]:
    """Run ``spec`` to simulated time ``t_end`` (s) as fast as it goes, without a thread, recording the
    history the app records of the same run (a replay's frames: :mod:`tricontact.app.export`).

    ``window``: simulated time the history keeps, s (default: all of it).  ``progress(t, t_end)``
    is called about once a second; ``should_stop()`` true ends the run early.  Returns the
    timeline and why the run stopped early (None if it reached ``t_end``).  Raises ``InputError``
    for a spec the model refuses.
    """
    recorder = SimThread(spec, playing=False,
                         timeline=Timeline(window if window else t_end + 2 * HISTORY_DT, HISTORY_DT))
    recorder._start_run(spec, None)
    run = recorder._run
    if run is None:
        raise InputError("scene", spec.label or spec.base.name, recorder._error or "could not be started")
    run.reference = None                      # no stabilised reference beside it: only this run is recorded
    last = time.perf_counter()
    while recorder._next_history_t <= t_end + 1e-9 * max(1.0, t_end) and run.stopped is None \
            and run.finished is None:
        if should_stop is not None and should_stop():
            return recorder.timeline, "interrupted"
        recorder._advance(run, max(t_end, recorder._next_history_t), time.perf_counter() + 1.0)
        if progress is not None and time.perf_counter() - last > 1.0:
            progress(run.t, t_end)
            last = time.perf_counter()
    return recorder.timeline, run.stopped


def sample_readout(sample: Sample) -> dict[str, float]:
    """The readout channels (:func:`tricontact.sim.channel_names`) of a history sample, computed from its
    approach-1 state at its run's time, plus ``work`` (J) when its run has work sources."""
    model = sample.model
    values = channels(model, sample.run_time, sample.state)
    out = dict(zip(channel_names(model), map(float, values)))
    out["t"] = sample.t
    if math.isfinite(sample.work):
        out["work"] = sample.work
        out.update(zip(WORK_TERMS, map(float, sample.works)))
    return out


def split_pair_notice(model: Model) -> str:
    """A note when the model's modes keep one of an equal-frequency pair and drop the other, else ''.

    Only the highest kept frequency can split a pair (every lower mode is kept).
    Frequency key (i/a)^2 + (k/b)^2, as :func:`tricontact.sim.bodies.basis.select_plate_modes` orders them.
    """
    basis = model.basis
    modes = getattr(basis, "modes", None)
    if not modes or not isinstance(modes[0], tuple):      # not the analytic plate's (i, k) (e.g. the truss's)
        return ""
    a, b = basis.length_x, basis.length_y
    kept = set(modes)
    last = max((i / a) ** 2 + (k / b) ** 2 for i, k in kept)
    for i in range(1, int(a * math.sqrt(last)) + 2):
        for k in range(1, int(b * math.sqrt(last)) + 2):
            if (i, k) not in kept and math.isclose((i / a) ** 2 + (k / b) ** 2, last, rel_tol=1e-12):
                return (f"{len(modes)} modes keep one of an equal-frequency pair and drop mode ({i},{k}); "
                        "the response loses that symmetry")
    return ""


def _drift(energy: float, energy0: float) -> float:
    """Relative energy drift (E - E0) / |E0|, dimensionless."""
    return (energy - energy0) / abs(energy0) if energy0 else math.nan


def energy_drift(snapshot: Snapshot) -> float:
    """Relative energy drift of a snapshot's latest readout, dimensionless (nan before the first,
    and for a run whose energy is not conserved: see :func:`energy_balance`)."""
    if "energy" not in snapshot.readout or "work" in snapshot.readout:
        return math.nan
    return _drift(snapshot.readout["energy"], snapshot.energy0)


def energy_balance(snapshot: Snapshot) -> float:
    """``E - E0 - W`` of a snapshot's latest readout, J: zero up to the integration error for a
    run with work sources (E the inertial energy with a moving base), nan for the others."""
    r = snapshot.readout
    if "work" not in r:
        return math.nan
    return r.get("energy_inertial", r["energy"]) - snapshot.energy0 - r["work"]


def _clamp_scale(x: float) -> float:
    lo, hi = TIME_SCALE_RANGE
    return float(min(max(float(x), lo), hi))
