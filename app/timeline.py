"""The run's history: a bounded buffer of immutable samples the UI can scrub, chart, resume from and export.

The simulation thread is the only writer (:meth:`Timeline.append`, :meth:`Timeline.restart`);
the render loop, the controls and the exporter read immutable :class:`Sample` values from any
thread.  A sample holds what it takes to draw an instant again, to chart it, to compute its
readouts and to start a new run from it: the approach-1 state (:mod:`tricontact.sim`'s flat
layout ``[q (6+NM) | v (6+NM) | xi (n_xi)]``), the chart channels, the energy's parts and the work
done so far (in total and by each source).  Samples are taken every :data:`SAMPLE_DT` of simulated time
on the steps' dense output; the buffer keeps the last :data:`WINDOW` s of them, and at most
:data:`MAX_BYTES` of states.
"""
from __future__ import annotations

import bisect
import math
import threading
from collections import deque
from dataclasses import dataclass, field

import numpy as np

#: Simulated time between two samples, s (the paper's Fig. 4 sample interval; also the replay's frame step).
SAMPLE_DT = 0.1
#: Simulated time the buffer spans, s (the paper's Fig. 4 spans 100 s).
WINDOW = 100.0
#: Most bytes of states the buffer holds (at 1024 modes a state is 16.5 kB: 1001 samples are 16.5 MB).
MAX_BYTES = 256 * 1024 * 1024
#: Chart channels each sample carries, in order (lengths in m, angles in rad).
CHART_CHANNELS = ("X", "Y", "roll", "pitch", "w_mid")
#: Energy channels each sample carries, J: the parts of :func:`tricontact.sim.energy_parts` that sum
#: to the ``energy`` channel, in order.
ENERGY_CHANNELS = ("plate_kinetic", "plate_strain", "cart_kinetic", "cart_strain")
#: Work of each source since the run's t = 0 (J), in the order of :func:`tricontact.sim.power_terms`:
#: the moving base's, the drive's, the modal damping's dissipation (>= 0, taken away), the load's.
WORK_TERMS = ("work_base", "work_drive", "damping_loss", "work_load")


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


_NAN_ENERGIES = _frozen(np.full(len(ENERGY_CHANNELS), math.nan))
_NAN_WORKS = _frozen(np.full(len(WORK_TERMS), math.nan))


@dataclass(frozen=True, eq=False)
class Sample:
    """One buffered instant of a run.

    t : float -- display time, s (the run's own time plus its clock start: a run resumed from an
        instant continues that instant's clock).
    run_time : float -- the run's own simulated time, s (what its equations see).
    run_id : int -- the run it belongs to.
    model : the run's (constant) model.
    state : (2 (6 + NM) + n_xi,) read-only approach-1 state (q, v, xi).
    chart : (len(CHART_CHANNELS),) read-only chart values (m, rad).
    work : float -- work of the run's sources since its t = 0, J (nan for a conservative run).
    energy0 : float -- the run's initial energy, J (the reference of its drift or balance).
    energies : (len(ENERGY_CHANNELS),) read-only energy parts at the instant, J (nan: not computed).
    works : (len(WORK_TERMS),) read-only work of each source since t = 0, J (nan for a conservative run);
        ``work = work_base + work_drive - damping_loss + work_load``.
    """

    t: float
    run_time: float
    run_id: int
    model: object
    state: np.ndarray
    chart: np.ndarray
    work: float = math.nan
    energy0: float = math.nan
    energies: np.ndarray = field(default_factory=lambda: _NAN_ENERGIES)
    works: np.ndarray = field(default_factory=lambda: _NAN_WORKS)

    @property
    def q(self) -> np.ndarray:
        """Generalised coordinates (6 + NM,): hinge y (m), theta (rad), eta (sqrt(kg) m)."""
        return self.state[self.model.layout.q]

    @property
    def v(self) -> np.ndarray:
        """Generalised velocities (6 + NM,)."""
        return self.state[self.model.layout.v]

    @property
    def xi(self) -> np.ndarray:
        """Contact coordinates (n_xi,), m."""
        return self.state[self.model.layout.xi]


def make_sample(t: float, run_time: float, run_id: int, model, state, chart, work: float = math.nan,
                energy0: float = math.nan, energies=None, works=None) -> Sample:
    """A :class:`Sample` with read-only copies of the arrays (``energies``, ``works``: None for nan)."""
    return Sample(float(t), float(run_time), int(run_id), model, _frozen(state), _frozen(chart), float(work),
                  float(energy0), _NAN_ENERGIES if energies is None else _frozen(energies),
                  _NAN_WORKS if works is None else _frozen(works))


class Timeline:
    """The bounded, thread-safe buffer of :class:`Sample` (appended in increasing time).

    Parameters
    ----------
    window : float
        Simulated time kept, s.
    sample_dt : float
        Interval between samples, s (sets the sample count the window holds).
    max_bytes : int
        Most bytes of states kept (the count is cut for large models).
    """

    def __init__(self, window: float = WINDOW, sample_dt: float = SAMPLE_DT, max_bytes: int = MAX_BYTES):
        self.window = float(window)
        self.sample_dt = float(sample_dt)
        self.max_bytes = int(max_bytes)
        self._lock = threading.Lock()
        self._samples: deque[Sample] = deque()
        self._times: deque[float] = deque()
        self._version = 0
        self._charts: tuple[int, dict[str, np.ndarray]] | None = None   # (version, chart_arrays) cache

    # ---- writing (the simulation thread) -------------------------------------------------------------
    def _cap(self, sample: Sample) -> int:
        by_window = int(round(self.window / self.sample_dt)) + 1
        by_bytes = max(2, self.max_bytes // max(1, sample.state.nbytes))
        return min(by_window, by_bytes)

    def append(self, sample: Sample) -> None:
        """Add the newest sample (its ``t`` after every buffered one), dropping the oldest beyond the cap."""
        with self._lock:
            self._samples.append(sample)
            self._times.append(sample.t)
            cap = self._cap(sample)
            while len(self._samples) > cap:
                self._samples.popleft()
                self._times.popleft()
            self._version += 1

    def restart(self, keep_until: float | None = None) -> None:
        """Forget the buffer (a new run), or keep the samples at or before ``keep_until`` (s: a run
        resumed from that instant continues the timeline)."""
        with self._lock:
            if keep_until is None:
                self._samples.clear()
                self._times.clear()
            else:
                while self._times and self._times[-1] > keep_until + 1e-9 * max(1.0, abs(keep_until)):
                    self._samples.pop()
                    self._times.pop()
                if self._times and self._times[-1] >= keep_until - 1e-9 * max(1.0, abs(keep_until)):
                    self._samples.pop()           # the resumed run records this instant itself
                    self._times.pop()
            self._version += 1

    # ---- reading (any thread) ------------------------------------------------------------------------
    @property
    def version(self) -> int:
        """Increases with every change (readers cache on it)."""
        return self._version

    def samples(self) -> tuple[Sample, ...]:
        """Every buffered sample, oldest first (an immutable copy of the buffer)."""
        with self._lock:
            return tuple(self._samples)

    def __len__(self) -> int:
        return len(self._samples)

    def span(self) -> tuple[float, float] | None:
        """(first, last) display time buffered, s, or None when empty."""
        with self._lock:
            return (self._times[0], self._times[-1]) if self._times else None

    def nbytes(self) -> int:
        """Bytes of the buffered arrays (states, chart values)."""
        with self._lock:
            return sum(s.state.nbytes + s.chart.nbytes for s in self._samples)

    def nearest(self, t: float) -> Sample | None:
        """The buffered sample nearest to display time ``t`` (s), or None when empty."""
        with self._lock:
            if not self._times:
                return None
            k = bisect.bisect_left(self._times, t)
            if k == len(self._times) or (k > 0 and t - self._times[k - 1] <= self._times[k] - t):
                k -= 1
            return self._samples[k]

    def chart_arrays(self) -> dict[str, np.ndarray]:
        """``t`` and every :data:`CHART_CHANNELS` as (K,) read-only arrays (m, rad), and the energy
        channels (J): :data:`ENERGY_CHANNELS`, ``energy0`` and ``work``; made once per version."""
        with self._lock:
            cached = self._charts
            version = self._version
            if cached is not None and cached[0] == version:
                return cached[1]
            samples = tuple(self._samples)
        out = {"t": np.array([s.t for s in samples], dtype=float)}
        values = np.array([s.chart for s in samples], dtype=float).reshape(-1, len(CHART_CHANNELS))
        out.update({name: values[:, k] for k, name in enumerate(CHART_CHANNELS)})
        energies = np.array([s.energies for s in samples], dtype=float).reshape(-1, len(ENERGY_CHANNELS))
        out.update({name: energies[:, k] for k, name in enumerate(ENERGY_CHANNELS)})
        out["energy0"] = np.array([s.energy0 for s in samples], dtype=float)
        out["work"] = np.array([s.work for s in samples], dtype=float)
        for a in out.values():
            a.setflags(write=False)
        with self._lock:
            if self._version == version:
                self._charts = (version, out)
        return out


def summary(timeline: Timeline) -> str:
    """One line: the buffer's span, sample count and memory ("history 0.0-100.0 s, 1001 states, 4.2 MB")."""
    span = timeline.span()
    if span is None:
        return "history: empty"
    mb = timeline.nbytes() / 1e6
    return (f"history {span[0]:.1f}-{span[1]:.1f} s, {len(timeline)} states every {timeline.sample_dt:g} s, "
            f"{mb:.1f} MB (keeps the last {timeline.window:g} s)")


__all__ = ["CHART_CHANNELS", "ENERGY_CHANNELS", "WORK_TERMS", "MAX_BYTES", "SAMPLE_DT", "WINDOW", "Sample", "Timeline", "make_sample", "summary"]
