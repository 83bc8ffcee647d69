"""Parameter sweeps: a grid of scene values mapped over any ``concurrent.futures``-style executor.

A grid is a dict of dotted scene keys (as ``--set`` takes them) to lists of values,
e.g. ``{"cart.mass": [50, 100], "plate.youngs_modulus": [6.9e10, 1e11],
"initial.eta1": [-10, -20]}``; its points are the Cartesian product, in the order
the keys are given (the last key varies fastest).  Each point is one headless run
(:func:`run_point`, a module-level function so that it pickles to other processes
or to Dask workers) that returns a summary row, never raises: a point whose scene
is refused or whose run had to stop says so in ``finished`` and ``status``.

Metrics (``REDUCER:CHANNEL``, :func:`parse_metric`) reduce one channel of a point's
trajectory to one number, e.g. ``max:w_mid``, ``maxabs:fC_n``, ``final:X``; each is a
column of the row after :data:`SUMMARY_COLUMNS`, named by its text.

The executor is anything with ``submit(fn, *args) -> concurrent.futures.Future``:
``concurrent.futures.ProcessPoolExecutor`` (the default, :data:`DEFAULT_WORKERS`
processes), :class:`InlineExecutor` (serial, in the calling process),
``ThreadPoolExecutor``, or a Dask ``Client.get_executor(pure=False)``.
:func:`run_sweep` is the engine: it hands each finished row to a callback as it
arrives and resubmits a point whose future failed because its worker or process died
(at most :data:`MAX_RESUBMITS` times), while a point whose *run* failed is a row.
:class:`TableAppender` and :func:`done_points` append rows to a CSV one flushed line at
a time and tell which points a table already holds, so that a sweep can resume.
"""
from __future__ import annotations

import csv
import functools
import itertools
import math
import numbers
import re
import time
from collections import deque
from concurrent.futures import (FIRST_COMPLETED, BrokenExecutor, Executor, Future, ProcessPoolExecutor,
                                wait)
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from .core.errors import InputError, TricontactError

if TYPE_CHECKING:
    from .scenes.scene import Scene

#: Worker processes of the default executor.
DEFAULT_WORKERS = 2
#: Times one point is resubmitted after its worker or process died before it is given up: a point that
#: kills every worker it meets (a crash in compiled code) must not loop forever, and three deaths in a
#: row of innocent points is far beyond chance.
MAX_RESUBMITS = 3
#: Names of the exceptions (of any module, so that no optional package is imported to know them) by
#: which a future says that its worker died or went away, not that the point's run failed: Dask's
#: after its own retries, a lost connection, a task cancelled by the cluster.  ``BrokenExecutor``
#: (a process pool whose process died) is recognised by class.
WORKER_LOSS_ERRORS = frozenset({"KilledWorker", "CommClosedError", "FutureCancelledError", "CancelledError"})

#: Environment variables of the BLAS libraries' thread counts: a worker process runs one point at a time on one
#: core (the sweep parallelises over points), so each gets one BLAS thread (:func:`process_pool`); BLAS threads
#: on top of the workers oversubscribe the cores (on 2 loaded cores a point's static start took 50x longer).
BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
                    "NUMEXPR_NUM_THREADS")


def process_pool(max_workers: int = DEFAULT_WORKERS) -> ProcessPoolExecutor:
    """The default executor: ``max_workers`` fresh (spawned) processes with one BLAS thread each
    (:data:`BLAS_THREAD_VARS`, set in this process's environment where unset, so that the workers read them when
    they import numpy).  A worker keeps what a point sets up for the next: the compiled trig kernel, once
    loaded, and the static starts it solved (:func:`tricontact.sim.runner.initial_state`)."""
    import multiprocessing
    import os
    for var in BLAS_THREAD_VARS:
        os.environ.setdefault(var, "1")
    return ProcessPoolExecutor(max_workers=max_workers, mp_context=multiprocessing.get_context("spawn"))


#: Summary columns of a row after the parameters, in order (units in :func:`run_point`).
SUMMARY_COLUMNS = ("finished", "status", "t_reached", "energy_drift", "max_residual", "peak_fA", "peak_fB",
                   "peak_fC", "X_min", "X_max", "steps", "cpu_seconds")


def _final(v: np.ndarray) -> float:
    return v[-1]


def _maxabs(v: np.ndarray) -> float:
    return np.max(np.abs(v))


#: Reducers of a metric ``REDUCER:CHANNEL`` over the samples of a run (the output grid, every dt_out);
#: ``mean`` is the mean of those samples.  Each takes a (K,) array, K >= 1.
REDUCERS: dict[str, Callable[[np.ndarray], float]] = {
    "max": np.max, "min": np.min, "final": _final, "mean": np.mean, "maxabs": _maxabs,
}


def _amplification(traj, channel: str) -> float:
    from .observables.amplification import dynamic_amplification
    return dynamic_amplification(traj, channel)


#: Reducers of a metric over a whole trajectory (its model and its stations, not one channel's samples
#: alone): ``amplification:w_mid`` is the dynamic amplification at the plate's midpoint
#: (:func:`tricontact.sim.observables.amplification.dynamic_amplification`: the largest |w_mid| over the largest
#: static midpoint deflection along the cart's load path; dimensionless).
TRAJECTORY_REDUCERS: dict[str, Callable[[Any, str], float]] = {"amplification": _amplification}
#: Channels each trajectory reducer takes.
TRAJECTORY_CHANNELS = {"amplification": ("w_mid",)}
#: Bins of stations along the rail of an envelope (:func:`run_point`'s ``envelope``): over the plate's length.
ENVELOPE_BINS = 100
#: The key of a row holding a point's envelope (not a CSV column): ``(max (B,), min (B,))``.
ENVELOPE_KEY = "envelope"


def envelope_edges(scene: "Scene") -> np.ndarray:
    """Bin edges (:data:`ENVELOPE_BINS` + 1,) m of stations along the rail: 0 to ``plate.length_x``."""
    return np.linspace(0.0, float(scene.plate.length_x), ENVELOPE_BINS + 1)


@dataclass(frozen=True)
class Metric:
    """One channel of a trajectory reduced to one number: ``reducer`` (a key of :data:`REDUCERS`)
    of ``channel`` (a trajectory column, in its units)."""

    reducer: str
    channel: str

    @property
    def name(self) -> str:
        """The metric's text and its column name, ``REDUCER:CHANNEL``."""
        return f"{self.reducer}:{self.channel}"

    def __call__(self, traj) -> float:
        """The value over ``traj``'s samples (NaN for a trajectory without samples)."""
        if self.reducer in TRAJECTORY_REDUCERS:
            return float(TRAJECTORY_REDUCERS[self.reducer](traj, self.channel))
        v = traj[self.channel]
        return float(REDUCERS[self.reducer](v)) if len(v) else math.nan


def parse_metric(text: str, param: str = "metric") -> Metric:
    """``REDUCER:CHANNEL`` (e.g. ``max:w_mid``) as a :class:`Metric`; the channel is checked later
    (:func:`check_metrics`, it depends on the scene).  Raises :class:`InputError` naming ``param``."""
    reducer, sep, channel = str(text).strip().partition(":")
    reducers = ", ".join([*REDUCERS, *TRAJECTORY_REDUCERS])
    if not sep or not reducer or not channel:
        raise InputError(param, text, f"must be REDUCER:CHANNEL, e.g. max:w_mid; reducers are {reducers}")
    if reducer not in REDUCERS and reducer not in TRAJECTORY_REDUCERS:
        raise InputError(param, text, f"unknown reducer {reducer!r}; reducers are {reducers}")
    if reducer in TRAJECTORY_CHANNELS and channel not in TRAJECTORY_CHANNELS[reducer]:
        raise InputError(param, text, f"{reducer} is taken at {', '.join(TRAJECTORY_CHANNELS[reducer])}")
    return Metric(reducer, channel)


def _channel_list(names: Sequence[str]) -> str:
    """Channel names for a message, each run of ``eta1, eta2, ...`` (or zeta, xi) as ``eta1..etaN``."""
    out: list[str] = []
    runs: dict[str, int] = {}
    for n in names:
        m = re.fullmatch(r"(eta|zeta|xi)(\d+)", n)
        if m:
            if m.group(1) not in runs:
                out.append(m.group(1))
            runs[m.group(1)] = max(runs.get(m.group(1), 0), int(m.group(2)))
        else:
            out.append(n)
    return ", ".join(f"{n}1..{n}{runs[n]}" if n in runs else n for n in out)


def check_metrics(metrics: Iterable[Metric | str], names: Sequence[str], param: str = "metric") -> list[Metric]:
    """The metrics, parsed, after checking each channel is one of ``names`` and no metric is repeated."""
    out: list[Metric] = []
    for m in metrics:
        metric = m if isinstance(m, Metric) else parse_metric(m, param)
        if metric.channel not in names:
            raise InputError(param, metric.name, f"no channel {metric.channel!r} in this scene's runs; "
                                                 f"channels are {_channel_list(names)}")
        if metric in out:
            raise InputError(param, metric.name, "given twice")
        out.append(metric)
    return out


def grid_points(grid: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """The Cartesian product of a grid as a list of ``{key: value}`` dicts (last key fastest)."""
    keys = list(grid)
    for k in keys:
        if isinstance(grid[k], (str, bytes)) or not len(grid[k]):
            raise InputError(k, grid[k], "a sweep grid's values must be a non-empty list")
        cells = [canonical(v) for v in grid[k]]
        if len(set(cells)) != len(cells):
            raise InputError(k, list(grid[k]), "a sweep grid's values must differ from each other")
    return [dict(zip(keys, combo)) for combo in itertools.product(*(list(grid[k]) for k in keys))]


def _scene_of(scene: "str | Path | Scene") -> "Scene":
    from .scenes.scene import Scene, load_scene
    return scene if isinstance(scene, Scene) else load_scene(scene)


def sweep_channels(scene: "str | Path | Scene", points: Sequence[Mapping[str, Any]]) -> tuple[str, ...]:
    """Trajectory channel names of the sweep's runs, to check metrics before any run.

    They are those of the model at the first point whose scene loads and builds (the names depend on
    the scene: its mode count, a drive, a moving base).  ``scene`` is a name, a TOML path or a
    :class:`~tricontact.sim.scenes.scene.Scene`.  When no point builds (an unknown key, say), raises
    the first point's :class:`InputError`: every run would be refused.
    """
    from .model import build_model
    from .observables.channels import channel_names
    base = _scene_of(scene)
    first: InputError | None = None
    for p in points:
        try:
            return channel_names(build_model(base.replace(**dict(p))))
        except InputError as exc:
            first = first or exc
    if first is None:
        return channel_names(build_model(base))
    raise first


def check_points(scene: "str | Path | Scene", points: Sequence[Mapping[str, Any]]) -> None:
    """Raise before any run when every point's scene is refused (checked as each point loads it: the one
    validation pass, no model built): :class:`InputError` naming the grid's key(s) and the first refusal.
    A grid with some good points passes (the refused ones are rows saying why)."""
    base = _scene_of(scene)
    first: InputError | None = None
    for p in points:
        try:
            base.replace(**dict(p))
            return
        except InputError as exc:
            first = first or exc
    if first is not None:
        keys = ", ".join(points[0]) if points else ""
        raise InputError(first.parameter, first.value,
                         f"{first.reason}; every point of the grid ({keys}) is refused, so the sweep does not start")


def failed_row(params: Mapping[str, Any], status: str, metrics: Sequence[Metric | str] = (),
               cpu_seconds: float = 0.0) -> dict[str, Any]:
    """The row of a point without a trajectory: ``finished`` False, ``status``, NaN numbers."""
    row: dict[str, Any] = dict(params)
    row.update({c: math.nan for c in SUMMARY_COLUMNS})
    row.update(finished=False, status=status, steps=0, cpu_seconds=cpu_seconds)
    row.update({(m.name if isinstance(m, Metric) else m): math.nan for m in metrics})
    return row


def run_point(params: Mapping[str, Any], scene: "str | Path | Scene" = "paper", t_end: float | None = None,
              dt_out: float | None = None, tol: float | None = None,
              metrics: Sequence[str] = (), accuracy: float | str | None = "default",
              envelope: str | None = None) -> dict[str, Any]:
    """One headless run of ``scene`` (name, TOML path or Scene) with ``params`` set; its summary row.

    Row: the parameters, then ``finished`` (bool), ``status`` (str), ``t_reached`` (s),
    ``energy_drift`` (largest |E - E0| / E0 over the samples), ``max_residual`` (m,
    largest constraint residual over the samples), ``peak_fA/B/C`` (N, largest
    magnitude of each contact force), ``X_min``, ``X_max`` (m, range of the cart's
    mass-centre x), ``steps`` and ``cpu_seconds`` (the run's CPU, s), then one column per
    metric (``"max:w_mid"``: the channel's units), over the samples the run has: a run that
    had to stop is reduced up to its stop (``t_reached``).  ``t_end`` None: the scene's.
    A metric whose channel this point's run lacks makes the point refused.  ``accuracy``: as
    :func:`tricontact.sim.runner.run`'s (by default the scene's, else the headless command's target: the same
    method and step as ``tricontact --headless`` picks for the point's scene).  ``envelope``: a channel
    whose envelope against the station of A1 (:func:`tricontact.sim.observables.amplification.envelope`
    over :func:`envelope_edges`) the row carries under :data:`ENVELOPE_KEY` as two lists (max, min).
    """
    from .model import build_model
    from .observables.channels import channel_names
    from .runner import run
    parsed = [parse_metric(m) for m in metrics]
    row: dict[str, Any] = dict(params)
    cpu0 = time.process_time()
    try:
        model = build_model(_scene_of(scene).replace(**dict(params)))
        check_metrics(parsed, channel_names(model))
        traj = run(model, t_end, dt_out=dt_out, tol=tol, accuracy=accuracy)
    except TricontactError as exc:
        return failed_row(params, f"refused: {exc}", parsed, time.process_time() - cpu0)
    e = traj["energy"]
    forces = {p: np.linalg.norm(np.column_stack([traj[f"f{p}_{c}"] for c in "xyz"]), axis=1) for p in "ABC"}
    empty = len(e) == 0
    row.update(
        finished=bool(traj.finished),
        status=traj.status,
        t_reached=float(traj.t[-1]) if not empty else 0.0,
        energy_drift=math.nan if empty else float(np.max(np.abs(e - e[0])) / abs(e[0])),
        max_residual=math.nan if empty else float(np.max(traj["residual"])),
        **{f"peak_f{p}": (math.nan if empty else float(forces[p].max())) for p in "ABC"},
        X_min=math.nan if empty else float(traj["X"].min()),
        X_max=math.nan if empty else float(traj["X"].max()),
        steps=int(traj.stepper.nsteps),
        cpu_seconds=float(traj.cpu_seconds),
    )
    row.update({m.name: m(traj) for m in parsed})
    if envelope is not None:
        from .observables.amplification import STATION_CHANNEL, envelope as bins
        hi, lo = bins(traj[STATION_CHANNEL], traj[envelope], envelope_edges(traj.model.scene))
        row[ENVELOPE_KEY] = (hi.tolist(), lo.tolist())
    return row


class InlineExecutor(Executor):
    """An executor that runs each call when it is submitted, in the calling process: the serial
    baseline, with no process to start and none to die."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:       # noqa: BLE001 -- handed to the future, as any executor does
            future.set_exception(exc)
        return future


def worker_died(exc: BaseException) -> bool:
    """Whether a future's exception says its worker or process died (resubmit), not its run."""
    return isinstance(exc, BrokenExecutor) or type(exc).__name__ in WORKER_LOSS_ERRORS


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did: ``rows`` by point index (input order), ``lost``: the points
    given up after :data:`MAX_RESUBMITS` worker deaths (index -> why), ``resubmitted``: count."""

    rows: dict[int, dict[str, Any]] = field(default_factory=dict)
    lost: dict[int, str] = field(default_factory=dict)
    resubmitted: int = 0


@dataclass(frozen=True)
class PointRun:
    """The run options every point of a sweep shares: :func:`run_point`'s keywords (``scene`` a name, TOML path or
    Scene; ``t_end``, ``dt_out`` s; ``tol``; ``metrics`` ``REDUCER:CHANNEL`` texts; ``accuracy`` m; ``envelope``
    a channel)."""

    scene: "str | Path | Scene" = "paper"
    t_end: float | None = None
    dt_out: float | None = None
    tol: float | None = None
    metrics: Sequence[str] = ()
    accuracy: float | str | None = "default"
    envelope: str | None = None


def run_sweep(points: Sequence[Mapping[str, Any]], executor: Executor, *,
              on_row: Callable[[int, dict], None] | None = None,
              on_resubmit: Callable[[int, BaseException], None] | None = None,
              max_in_flight: int | None = None, new_executor: Callable[[], Executor] | None = None,
              max_resubmits: int = MAX_RESUBMITS, **run: Any) -> SweepOutcome:
    """Run ``points`` (a list of ``{key: value}``) on ``executor`` as :func:`run_point` rows.

    1. At most ``max_in_flight`` points are submitted at a time (None: all at once).  With a process
       pool, ``max_in_flight`` equal to its process count means that a dying process can only
       have taken down points that were running.
    2. ``on_row(index, row)`` is called in this thread as each row arrives (completion order).
    3. A future that fails because its worker died (:func:`worker_died`) is resubmitted, at most
       ``max_resubmits`` times per point, then the point is ``lost`` (no row).  A broken executor
       (a process pool after a process died) is shut down and replaced by ``new_executor()``; without
       ``new_executor`` the points not yet run are lost.  Executors made here are shut down here.
    4. Any other exception of a future is the point's row, ``status = "error: ..."``: a run is
       deterministic, so running it again would fail again.  ``KeyboardInterrupt`` propagates.

    ``run``: the points' run options, the fields of :class:`PointRun` (``scene``, ``t_end``, ``dt_out``, ``tol``,
    ``metrics``, ``accuracy``, ``envelope``).
    """
    options = PointRun(**run)
    metrics = tuple(parse_metric(m).name for m in options.metrics)
    fn = functools.partial(run_point, **{**options.__dict__, "metrics": metrics})
    limit = max_in_flight or max(len(points), 1)
    queue = deque(range(len(points)))
    deaths = [0] * len(points)
    in_flight: dict[Future, int] = {}
    out = SweepOutcome()
    made: list[Executor] = []

    def settle(future: Future) -> BaseException | None:
        """Record one finished future; return the exception if it broke the executor."""
        i = in_flight.pop(future)
        try:
            row = future.result()
        except Exception as exc:       # noqa: BLE001 -- classified: a dead worker or the point's row
            if not worker_died(exc):
                row = failed_row(points[i], f"error: {type(exc).__name__}: {exc}", metrics)
            else:
                deaths[i] += 1
                if deaths[i] > max_resubmits:
                    out.lost[i] = f"its worker died {deaths[i]} times (last: {type(exc).__name__}: {exc})"
                else:
                    queue.appendleft(i)
                    out.resubmitted += 1
                    if on_resubmit is not None:
                        on_resubmit(i, exc)
                return exc if isinstance(exc, BrokenExecutor) else None
        out.rows[i] = row
        if on_row is not None:
            on_row(i, row)
        return None

    try:
        while queue or in_flight:
            broken: BaseException | None = None
            while queue and len(in_flight) < limit:
                i = queue.popleft()
                try:
                    in_flight[executor.submit(fn, points[i])] = i
                except BrokenExecutor as exc:
                    queue.appendleft(i)
                    broken = exc
                    break
            if in_flight:
                done, _ = wait(list(in_flight), return_when=FIRST_COMPLETED)
                for future in done:
                    broken = settle(future) or broken
            if broken is None:
                continue
            for future in wait(list(in_flight)).done:    # the rest of a broken pool fails at once
                settle(future)
            executor.shutdown(wait=False, cancel_futures=True)
            if new_executor is None:
                for i in queue:
                    out.lost[i] = f"the executor broke ({type(broken).__name__}: {broken}) and nothing replaces it"
                queue.clear()
                break
            executor = new_executor()
            made.append(executor)
    finally:
        for ex in made:
            ex.shutdown(wait=False, cancel_futures=True)
    return out


def sweep(grid: Mapping[str, Sequence[Any]], executor=None, scene: "str | Path | Scene" = "paper",
          t_end: float | None = None, dt_out: float | None = None, tol: float | None = None,
          max_workers: int = DEFAULT_WORKERS, metrics: Sequence[str] = (),
          accuracy: float | str | None = "default") -> list[dict[str, Any]]:
    """Run every point of ``grid`` on ``executor``; the rows in grid order.

    ``executor`` None makes (and shuts down) a :func:`process_pool` of ``max_workers``, replaced by a
    new one if a process dies.  ``metrics`` (``REDUCER:CHANNEL`` texts) are checked against the
    scene's channels before any run (:class:`InputError`).  The scene's values are checked by each
    point (a refused point is a row saying why); a point lost to worker deaths (:func:`run_sweep`)
    is a row with ``status = "lost: ..."``; a grid whose every point is refused raises before any run
    (:func:`check_points`).  ``t_end`` None: each point's scene's (``output.end``: its whole crossing
    where the scene ends on arrival).  ``accuracy``: as :func:`run_point`'s.  With a Dask client pass ``client.get_executor(pure=False)``,
    so that a resubmitted point is a new task.
    """
    points = grid_points(grid)
    check_points(scene, points)
    if metrics:
        check_metrics(metrics, sweep_channels(scene, points))
    kwargs = dict(scene=scene, t_end=t_end, dt_out=dt_out, tol=tol, metrics=tuple(metrics), accuracy=accuracy)
    if executor is not None:
        outcome = run_sweep(points, executor, **kwargs)
    else:
        def pool() -> Executor:
            return process_pool(max_workers)
        with pool() as ex:
            outcome = run_sweep(points, ex, max_in_flight=max_workers, new_executor=pool, **kwargs)
    for i, why in outcome.lost.items():
        outcome.rows[i] = failed_row(points[i], f"lost: {why}", metrics)
    return [outcome.rows[i] for i in range(len(points))]


def _is_metric(name: str) -> bool:
    return (name.partition(":")[0] in REDUCERS or name.partition(":")[0] in TRAJECTORY_REDUCERS) and ":" in name


def columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """Column names of a table: every parameter key in first-seen order, then :data:`SUMMARY_COLUMNS`,
    then the metrics (``REDUCER:CHANNEL``) in first-seen order."""
    params: list[str] = []
    metrics: list[str] = []
    for r in rows:
        for k in r:
            if k in SUMMARY_COLUMNS or k == ENVELOPE_KEY:
                continue
            names = metrics if _is_metric(k) else params
            if k not in names:
                names.append(k)
    return params + list(SUMMARY_COLUMNS) + metrics


def _cell(v: Any) -> Any:
    """A value as the CSV writes it: floats by ``repr`` (they read back exactly)."""
    return repr(float(v)) if isinstance(v, float) else v


def canonical(v: Any) -> str:
    """The text by which a parameter value is matched to a table's cell: numbers as the repr of
    their float (``50``, ``50.0`` and the cell ``"50"`` agree), anything else as ``str``."""
    if isinstance(v, str):
        try:
            return repr(float(v))
        except ValueError:
            return v
    if isinstance(v, numbers.Real) and not isinstance(v, bool):
        return repr(float(v))
    return str(v)


def write_csv(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Write a sweep table as CSV (one header line, one line per point); returns the path."""
    path = Path(path)
    names = columns(rows)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=names)
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(v) for k, v in r.items() if k != ENVELOPE_KEY})
    return path


class TableAppender:
    """A sweep table open for appending: the header once, then one flushed line per row.

    An existing file must have the header ``names`` (else :class:`InputError` on ``param``); a last
    line cut short (a process killed while writing it) is dropped, so its point runs again.
    """

    def __init__(self, path: str | Path, names: Sequence[str], param: str = "table"):
        self.path = Path(path)
        self.names = list(names)
        fresh = not self.path.exists() or self.path.stat().st_size == 0
        if not fresh:
            text = self.path.read_text()
            header = next(csv.reader([text.partition("\n")[0]]), [])
            if header != self.names:
                raise InputError(param, str(self.path), f"has columns {header}, not this sweep's {self.names}")
            if not text.endswith("\n"):
                self.path.write_text(text[:text.rfind("\n") + 1])
        self._fh = self.path.open("a", newline="")
        self._writer = csv.DictWriter(self._fh, fieldnames=self.names)
        if fresh:
            self._writer.writeheader()
            self._fh.flush()

    def write(self, row: Mapping[str, Any]) -> None:
        """Append one row (a :func:`run_point` dict) and flush it to the file."""
        self._writer.writerow({k: _cell(v) for k, v in row.items() if k != ENVELOPE_KEY})
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> "TableAppender":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def done_points(path: str | Path, keys: Sequence[str]) -> dict[tuple[str, ...], int]:
    """How many complete rows a table holds per point: ``{(canonical value per key), ...: count}``.
    A missing file holds none; a last line cut short is not counted."""
    path = Path(path)
    if not path.exists():
        return {}
    text = path.read_text()
    counts: dict[tuple[str, ...], int] = {}
    for r in csv.DictReader(text[:text.rfind("\n") + 1].splitlines()):
        key = point_key(r, keys)
        counts[key] = counts.get(key, 0) + 1
    return counts


def point_key(params: Mapping[str, Any], keys: Sequence[str]) -> tuple[str, ...]:
    """A point's identity in a table: the canonical text of its value of each key, in order."""
    return tuple(canonical(params[k]) for k in keys)


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read a table written by :func:`write_csv` (numbers back as float/int, ``finished`` as bool)."""
    out = []
    with Path(path).open(newline="") as fh:
        for r in csv.DictReader(fh):
            row: dict[str, Any] = {}
            for k, v in r.items():
                if k == "finished":
                    row[k] = v == "True"
                elif k == "status":
                    row[k] = v
                else:
                    try:
                        row[k] = int(v)
                    except ValueError:
                        try:
                            row[k] = float(v)
                        except ValueError:
                            row[k] = v
            out.append(row)
    return out
