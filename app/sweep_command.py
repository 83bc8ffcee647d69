"""``tricontact sweep``: a parameter study of one scene, as a resumable CSV and a chart.

    tricontact sweep --scene paper --grid cart.mass=50:200:40 --metric max:w_mid --metric maxabs:fC_n \\
        --out study [--grid KEY=V1,V2,...] [--set KEY=VALUE] [--t-end S] [--workers N | --scheduler tcp://host:port]

Each point of the grid (the Cartesian product of the ``--grid`` axes) is one headless run
(:func:`tricontact.sim.sweep.run_point`) reduced to its summary columns and the ``--metric``
values.  Rows go to ``DIR/sweep.csv`` one flushed line as each point completes; ``DIR/sweep.json``
holds the sweep's definition, so that a rerun of the same command skips the points the CSV has and
appends the others, while a different sweep into the same directory is refused.  Points run on
``--workers`` local processes (1: serially, in this process) or on the Dask cluster at
``--scheduler`` (``distributed`` is imported only then).  A point whose worker died is resubmitted
(:data:`tricontact.sim.sweep.MAX_RESUBMITS` times); a point whose run failed is a row with its status.
A one- or two-key grid also gets ``DIR/sweep.png``: each metric against the first key, one line per
value of the second.  ``--envelope CHANNEL`` adds ``DIR/envelope.csv`` (two rows per point: the largest and
smallest CHANNEL while A1 stood in each bin of stations along the rail) and ``DIR/envelope.png``.

Each point runs as ``tricontact --headless`` would run its scene: ``auto`` at the headless accuracy unless
``--tol`` or ``--accuracy`` say otherwise (:func:`tricontact.sim.runner.default_accuracy`), to the scene's
``output.t_end`` or, where the scene ends on its drive's arrival (``output.end = "arrival"``), over its own
whole crossing (``--t-end`` gives every point one time instead).  The output directory is checked before
any point runs, and a grid whose every point is refused stops before it starts
(:func:`tricontact.sim.sweep.check_points`).

Exit status: 0 when every point has a row (runs that stopped included: see ``finished``), 1 when a
point was lost to worker deaths (rerun to retry it), 2 on bad input, 130 when interrupted (rerun to
finish).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence, TextIO

import numpy as np

from tricontact.sim import InputError, Scene, default_accuracy, load_scene, parse_override, parse_value, planned_end
from tricontact.sim.sweep import (DEFAULT_WORKERS, SUMMARY_COLUMNS, InlineExecutor, SweepOutcome, TableAppender,
                                  canonical, check_metrics, check_points, done_points, grid_points, parse_metric,
                                  point_key, process_pool, read_csv, run_sweep, sweep_channels, ENVELOPE_KEY,
                                  envelope_edges)
from tricontact.app.outputs import check_writable

#: Exit status of bad input, as ``tricontact``'s (:data:`tricontact.app.cli.EXIT_BAD_INPUT`; not imported
#: from there: the cli imports this module, and the layering contract allows no cycle).
EXIT_BAD_INPUT = 2
#: Exit status when some point has no row after the sweep (lost to worker deaths).
EXIT_INCOMPLETE = 1
#: Exit status of an interrupted sweep (128 + SIGINT, as the headless command's).
EXIT_INTERRUPTED = 130
#: File names inside --out.
CSV_NAME, JSON_NAME, PNG_NAME = "sweep.csv", "sweep.json", "sweep.png"
#: The envelope's files inside --out (``--envelope``).
ENVELOPE_CSV, ENVELOPE_PNG = "envelope.csv", "envelope.png"
#: Version of the sweep.json layout (a rerun refuses a directory written with another).
DEFINITION_FORMAT = 1
#: Seconds to wait for a Dask scheduler to answer before --scheduler is refused.
SCHEDULER_TIMEOUT = 10.0
#: Characters of the progress bar between its brackets.
BAR_WIDTH = 30
#: Lines of progress when stderr is not a terminal (one per tenth of the points), instead of one
#: line redrawn in place.
PLAIN_PROGRESS_LINES = 10
#: Most grid keys a chart shows (x axis, then one line per value of the second).
CHART_KEYS = 2
#: Metric panels per row of the chart.
CHART_COLUMNS = 3


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``tricontact sweep: error: ...``, exit 2), like ``tricontact``'s."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="tricontact sweep",
                description="Run one scene over a grid of parameter values and reduce each run to metrics: "
                            "DIR/sweep.csv (one row per point, resumable), DIR/sweep.json, DIR/sweep.png.")
    p.add_argument("--scene", default="paper",
                   help="shipped scene name or path to a scene TOML file (default: paper)")
    p.add_argument("--grid", action="append", default=[], required=True, metavar="KEY=START:STOP:N",
                   help="one axis of the grid: N evenly spaced values from START to STOP (both included), "
                        "or a list KEY=V1,V2,...; repeat for the Cartesian product (the last key varies fastest), "
                        "e.g. --grid cart.mass=50:200:4 --grid initial.eta1=-10,-20")
    p.add_argument("--metric", action="append", default=[], required=True, metavar="REDUCER:CHANNEL",
                   help="a number per run: max, min, final, mean or maxabs of a trajectory channel over its "
                        "samples, e.g. max:w_mid, maxabs:fC_n, final:X (repeatable)")
    p.add_argument("--out", required=True, type=Path, metavar="DIR",
                   help="directory of sweep.csv, sweep.json and sweep.png; a rerun of the same sweep resumes it")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="a scene key held fixed at every point, e.g. --set plate.modes=8 (repeatable)")
    p.add_argument("--t-end", type=float, metavar="S",
                   help="simulated time of each run, s (default: the scene's output.t_end, or each point's whole "
                        "crossing where the scene ends on its drive's arrival, output.end = \"arrival\")")
    p.add_argument("--dt-out", type=float, metavar="S",
                   help="sample interval the metrics reduce over, s (default: the scene's)")
    p.add_argument("--tol", type=float, help="integrator tolerance (default: the scene's); turns the default "
                                             "--accuracy off: DOP853 at this tol, as tricontact --headless --tol")
    p.add_argument("--accuracy", type=float, metavar="METRES",
                   help="the global error target of --method auto at every point, m (default: the scene's, else "
                        "1e-9 as tricontact --headless: the same method and step per point as the headless run)")
    p.add_argument("--workers", type=int, default=DEFAULT_WORKERS, metavar="N",
                   help="local worker processes; 1 runs the points serially in this process "
                        "(default: %(default)s; ignored with --scheduler)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the points on the Dask cluster at this address (needs dask.distributed on "
                        "this machine and tricontact on the workers)")
    p.add_argument("--envelope", metavar="CHANNEL",
                   help="also write DIR/envelope.csv and DIR/envelope.png: each point's largest and smallest CHANNEL "
                        "(e.g. w_mid) against the station of A1 along the rail, in bins of 1/100 of its length")
    p.add_argument("--no-plot", action="store_true", help="do not write sweep.png")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def parse_grid(items: Sequence[str], param: str = "--grid") -> dict[str, list[Any]]:
    """``KEY=START:STOP:N`` and ``KEY=V1,V2,...`` texts as a grid ``{key: [values]}``.

    ``START:STOP:N``: N >= 1 evenly spaced floats from START to STOP (``np.linspace``), integers
    when START and STOP are integers and every value is one.  Values of a list are TOML values
    (numbers, ``true``, strings).  Raises :class:`InputError` naming ``param`` and the item.
    """
    grid: dict[str, list[Any]] = {}
    for item in items:
        key, sep, spec = item.partition("=")
        key, spec = key.strip(), spec.strip()
        if not sep or not key or not spec:
            raise InputError(param, item, "must be KEY=START:STOP:N or KEY=V1,V2,..., e.g. cart.mass=50:200:4")
        if key in grid:
            raise InputError(param, item, f"{key} is already an axis of the grid")
        if ":" in spec:
            grid[key] = _linspace(item, spec, param)
        else:
            texts = [t.strip() for t in spec.split(",")]
            if not all(texts):
                raise InputError(param, item, "a list KEY=V1,V2,... has an empty value")
            grid[key] = [parse_value(t) for t in texts]
        cells = [canonical(v) for v in grid[key]]
        if len(set(cells)) != len(cells):
            raise InputError(param, item, "gives the same value twice")
    return grid


def _linspace(item: str, spec: str, param: str) -> list[Any]:
    parts = [parse_value(t.strip()) for t in spec.split(":")]
    if len(parts) != 3:
        raise InputError(param, item, "a range must be START:STOP:N, e.g. cart.mass=50:200:4")
    start, stop, n = parts
    for name, v in (("START", start), ("STOP", stop)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(param, item, f"{name} must be a finite number")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError(param, item, "N must be an integer >= 1")
    if n == 1 and start != stop:
        raise InputError(param, item, "N = 1 needs START = STOP (one value)")
    values = np.linspace(start, stop, n)
    if isinstance(start, int) and isinstance(stop, int) and np.all(values == np.round(values)):
        return [int(round(v)) for v in values]
    return [float(v) for v in values]


def sweep_definition(scene: str, grid: dict, overrides: dict, metrics: list[str], t_end: float,
                     envelope: str | None = None) -> dict[str, Any]:
    """What makes two runs of the command the same sweep (stored as sweep.json; JSON values only): the
    scene's name or path, the fixed values (``--set``, ``--t-end``, ``--dt-out``, ``--tol`` as scene keys),
    the grid, the metrics, and the simulated time of each run (s)."""
    return json.loads(json.dumps({
        "format": DEFINITION_FORMAT, "scene": scene, "set": overrides, "grid": grid, "metrics": metrics,
        "t_end": t_end, **({"envelope": envelope} if envelope else {}),
    }))


def prepare_out(out: Path, definition: dict[str, Any]) -> None:
    """Create ``out`` and its sweep.json, or check that the one there defines the same sweep."""
    json_path, csv_path = out / JSON_NAME, out / CSV_NAME
    if json_path.exists():
        try:
            old = json.loads(json_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError("--out", str(out), f"its {JSON_NAME} is not a sweep definition ({exc})") from None
        if old != definition:
            fields = ", ".join(k for k in definition if old.get(k) != definition[k]) or "format"
            raise InputError("--out", str(out), f"holds a different sweep (its {fields} differ, see {json_path}); "
                                                f"give another --out, or delete the directory to start over")
        return
    if csv_path.exists():
        raise InputError("--out", str(out), f"has a {CSV_NAME} without {JSON_NAME}: not a sweep this command "
                                            f"can resume; give another --out")
    out.mkdir(parents=True, exist_ok=True)
    tmp = json_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(definition, indent=2) + "\n")
    tmp.replace(json_path)


class ProgressBar:
    """``[####----] 12/40 points, 3 failed, 1 resubmitted`` on ``stream``: redrawn in place on a
    terminal, else a line each tenth of the points.  ``failed``: rows whose run did not finish."""

    def __init__(self, total: int, done: int, failed: int, stream: TextIO, enabled: bool = True):
        self.total, self.done, self.failed, self.resubmitted = total, done, failed, 0
        self.stream = stream
        self.enabled = enabled
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self._next_line = 0
        self.draw()

    def text(self) -> str:
        filled = BAR_WIDTH * self.done // max(self.total, 1)
        extra = f", {self.resubmitted} resubmitted" if self.resubmitted else ""
        return (f"[{'#' * filled}{'-' * (BAR_WIDTH - filled)}] {self.done}/{self.total} points, "
                f"{self.failed} failed{extra}")

    def draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + self.text())
            self.stream.flush()
        elif force or self.done >= self._next_line:
            self.stream.write(self.text() + "\n")
            self.stream.flush()
            self._next_line = self.done + max(1, math.ceil(self.total / PLAIN_PROGRESS_LINES))

    def row(self, row: dict[str, Any]) -> None:
        self.done += 1
        self.failed += not row["finished"]
        self.draw(force=self.done == self.total)

    def resubmit(self, _index: int, exc: BaseException) -> None:
        self.resubmitted += 1
        self.draw(force=True)

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _order(v: Any) -> tuple:
    """Sort key of parameter values: numbers by value, before anything else by text."""
    return (0, float(v), "") if isinstance(v, (int, float)) and not isinstance(v, bool) else (1, 0.0, str(v))


def plot_sweep(rows: list[dict[str, Any]], keys: list[str], metrics: list[str], path: Path) -> Path:
    """Each metric against the first key, one line per value of the second (if any); runs that did not
    finish as red crosses.  ``rows`` as :func:`tricontact.sim.sweep.read_csv` returns them."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    first, rest = keys[0], keys[1:]
    ncols = min(CHART_COLUMNS, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig = Figure(figsize=(4.6 * ncols, 3.6 * nrows))      # no pyplot: no global figure state
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    groups: dict[Any, list[dict]] = {}
    for r in rows:
        groups.setdefault(r[rest[0]] if rest else None, []).append(r)
    for ax, metric in zip(axes.flat, metrics):
        for label, rs in sorted(groups.items(), key=lambda kv: _order(kv[0])):
            rs = sorted(rs, key=lambda r: _order(r[first]))
            ok = [r for r in rs if r["finished"]]
            ax.plot([r[first] for r in ok], [r[metric] for r in ok], "o-", ms=3,
                    label=None if label is None else f"{rest[0]} = {label:g}" if isinstance(label, float)
                    else f"{rest[0]} = {label}")
            bad = [r for r in rs if not r["finished"] and math.isfinite(r[metric])]
            ax.plot([r[first] for r in bad], [r[metric] for r in bad], "rx")
        ax.set_xlabel(first)
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
        if rest and ax is axes.flat[0]:
            ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def envelope_columns(keys: list[str], edges: np.ndarray) -> list[str]:
    """Columns of envelope.csv: the grid keys, ``bound`` (max or min), then one per station bin, named by its
    centre (m)."""
    centres = 0.5 * (edges[1:] + edges[:-1])
    return list(keys) + ["bound"] + [f"s={c:.6g}" for c in centres]


def envelope_rows(row: dict[str, Any], keys: list[str], names: list[str]) -> list[dict[str, Any]]:
    """The two envelope.csv rows (max, min) of one point's row (its :data:`ENVELOPE_KEY`; nan if it has none)."""
    hi, lo = row.get(ENVELOPE_KEY) or ([math.nan] * (len(names) - len(keys) - 1),) * 2
    out = []
    for bound, values in (("max", hi), ("min", lo)):
        r: dict[str, Any] = {k: row[k] for k in keys}
        r["bound"] = bound
        r.update({n: float(v) for n, v in zip(names[len(keys) + 1:], values)})
        out.append(r)
    return out


def plot_envelope(rows: list[dict[str, Any]], keys: list[str], channel: str, path: Path) -> Path:
    """The envelope of ``channel`` against the station of A1: each point's max and min (thin lines coloured by
    the first key), and the envelope over every point (thick).  ``rows``: envelope.csv read back."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    names = [k for k in rows[0] if k.startswith("s=")] if rows else []
    s = np.array([float(n[2:]) for n in names])
    fig = Figure(figsize=(8.0, 4.2))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    first = [r[keys[0]] for r in rows]
    nums = [v for v in first if isinstance(v, (int, float))]
    lo_v, hi_v = (min(nums), max(nums)) if nums else (0.0, 1.0)
    cmap = colormaps["viridis"]
    table = {b: np.array([[r[n] for n in names] for r in rows if r["bound"] == b], dtype=float) for b in ("max", "min")}
    for r in rows:
        v = r[keys[0]]
        colour = cmap((v - lo_v) / (hi_v - lo_v) if isinstance(v, (int, float)) and hi_v > lo_v else 0.5)
        ax.plot(s, [r[n] for n in names], lw=0.5, alpha=0.5, color=colour)
    with np.errstate(all="ignore"):
        if len(table["max"]):
            ax.plot(s, np.nanmax(table["max"], axis=0), "k-", lw=1.6, label="envelope over the points")
        if len(table["min"]):
            ax.plot(s, np.nanmin(table["min"], axis=0), "k-", lw=1.6)
    ax.set_xlabel("station of A1 along rail 1, s (m)")
    ax.set_ylabel(channel)
    ax.set_title(f"{channel} against the cart's position; thin lines coloured by {keys[0]} "
                 f"({lo_v:g} to {hi_v:g})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


@dataclass(frozen=True)
class Plan:
    """A checked sweep: the scene (``--set``, ``--t-end``, ``--dt-out``, ``--tol`` applied), the grid, its
    points, the metric names, the simulated time of each run (s) and the definition stored in sweep.json."""

    scene: Scene
    grid: dict[str, list[Any]]
    points: list[dict[str, Any]]
    metrics: list[str]
    t_end: float
    definition: dict[str, Any]
    #: The accuracy target of every point, m (0: none: DOP853 at the scene's tol), as the headless command's.
    accuracy: float = 0.0
    #: Whether each point ends on its drive's arrival (its own crossing) rather than at ``t_end``.
    on_arrival: bool = False
    #: The channel of envelope.csv (``--envelope``), or None.
    envelope: str | None = None

    @property
    def columns(self) -> list[str]:
        return list(self.grid) + list(SUMMARY_COLUMNS) + self.metrics


def plan_from_args(args: argparse.Namespace) -> Plan:
    """Check every option (and the metrics against the scene's channels) before anything is written
    or run; raises :class:`InputError` naming the option."""
    grid = parse_grid(args.grid)
    overrides = dict(parse_override(item) for item in args.overrides)
    if both := sorted(set(overrides) & set(grid)):
        raise InputError("--set", f"{both[0]}={overrides[both[0]]}", "sets a key that is also an axis of --grid")
    metrics = [parse_metric(m, "--metric").name for m in args.metric]
    if args.workers < 1:
        raise InputError("--workers", args.workers, "must be at least 1")
    for option, key, v in (("--t-end", "output.t_end", args.t_end), ("--dt-out", "output.dt_out", args.dt_out),
                           ("--tol", "solver.tol", args.tol), ("--accuracy", "solver.accuracy", args.accuracy)):
        if v is None:
            continue
        if option in ("--t-end", "--dt-out") and not (math.isfinite(v) and v > 0):
            raise InputError(option, v, "must be a positive number of seconds")
        if key in grid:
            raise InputError(option, v, f"sets {key}, which is also an axis of --grid")
        overrides[key] = v          # checked with the scene, and the same sweep as --set KEY=VALUE
    if args.t_end is not None:      # a time given ends each run there, not on its drive's arrival
        overrides["output.end"] = "t_end"
    check_writable("--out", args.out, directory=True)
    scene = load_scene(args.scene, overrides)
    points = grid_points(grid)
    check_points(scene, points)
    channels = sweep_channels(scene, points)
    check_metrics(metrics, channels, "--metric")
    if args.envelope is not None and args.envelope not in channels:
        raise InputError("--envelope", args.envelope, "no such channel in this scene's runs")
    accuracy = default_accuracy(scene, given=("tol",) if args.tol is not None else ())
    end = planned_end(scene)
    return Plan(scene, grid, points, metrics, end.t,
                sweep_definition(args.scene, grid, overrides, metrics, scene.output.t_end, args.envelope), accuracy,
                end.kind != "t_end", args.envelope)


@dataclass
class Workers:
    """Where the points run: the executor, how many points it takes at a time (None: all), a factory
    replacing a broken one (local pools), and a description for the summary line."""

    executor: Executor
    max_in_flight: int | None
    new_executor: Callable[[], Executor] | None
    where: str


@contextmanager
def open_workers(args: argparse.Namespace) -> Iterator[Workers]:
    """The executor of ``--scheduler`` or ``--workers`` (no process starts before the first point);
    shut down on leaving: after its work, or at once on an exception (an interrupt)."""
    client = None
    if args.scheduler:
        try:
            import distributed
        except ImportError:
            raise InputError("--scheduler", args.scheduler,
                             "needs dask.distributed: pip install 'tricontact[dask]'") from None
        try:
            client = distributed.Client(args.scheduler, timeout=SCHEDULER_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError("--scheduler", args.scheduler, f"cannot connect ({exc})") from None
        workers = Workers(client.get_executor(pure=False), None, None, f"the Dask cluster at {args.scheduler}")
    elif args.workers == 1:
        workers = Workers(InlineExecutor(), 1, None, "this process (serial)")
    else:
        def pool() -> Executor:
            return process_pool(args.workers)
        workers = Workers(pool(), args.workers, pool, f"{args.workers} local processes")
    try:
        yield workers
    except BaseException:
        if client is None:
            workers.executor.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        workers.executor.shutdown()
    finally:
        if client is not None:
            client.close()


def run_plan(plan: Plan, workers: Workers, table: TableAppender,
             bar: ProgressBar, todo: list[dict[str, Any]], envelope: TableAppender | None = None) -> SweepOutcome:
    """Run the points ``todo`` of ``plan``, appending each row to ``table`` (and its envelope's two rows to
    ``envelope``) as it arrives."""
    keys = list(plan.grid)

    def on_row(_index: int, row: dict[str, Any]) -> None:
        if envelope is not None:
            for r in envelope_rows(row, keys, envelope.names):
                envelope.write(r)
        table.write(row)
        bar.row(row)
    return run_sweep(todo, workers.executor, scene=plan.scene, t_end=None, metrics=plan.metrics, accuracy=plan.accuracy,
                     envelope=plan.envelope,
                     max_in_flight=workers.max_in_flight,
                     new_executor=workers.new_executor, on_row=on_row, on_resubmit=bar.resubmit)


def main(argv: list[str] | None = None) -> int:
    """Run the sweep the options describe; return the exit status."""
    args = build_parser().parse_args(argv)
    t0 = time.perf_counter()
    csv_path = args.out / CSV_NAME
    bar: ProgressBar | None = None
    try:
        plan = plan_from_args(args)
        keys = list(plan.grid)
        with open_workers(args) as workers:
            prepare_out(args.out, plan.definition)
            env_table = (TableAppender(args.out / ENVELOPE_CSV, envelope_columns(keys, envelope_edges(plan.scene)),
                                       "--out") if plan.envelope else None)
            with TableAppender(csv_path, plan.columns, "--out") as table:
                done = done_points(csv_path, keys)
                todo = [p for p in plan.points if point_key(p, keys) not in done]
                if done:
                    print(f"resuming: {len(plan.points) - len(todo)} of {len(plan.points)} points already in "
                          f"{csv_path}", file=sys.stderr)
                failed = sum(not r["finished"] for r in read_csv(csv_path)) if done else 0
                bar = ProgressBar(len(plan.points), len(plan.points) - len(todo), failed, sys.stderr, not args.quiet)
                try:
                    outcome = run_plan(plan, workers, table, bar, todo, env_table) if todo else None
                finally:
                    if env_table is not None:
                        env_table.close()
                bar.close()
    except InputError as exc:
        print(f"tricontact sweep: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        print(f"interrupted: {bar.done if bar else 0} of {bar.total if bar else '?'} points in {csv_path}; "
              f"rerun the same command to finish", file=sys.stderr)
        return EXIT_INTERRUPTED
    wall = time.perf_counter() - t0
    written = [str(csv_path)]
    if not args.no_plot and len(keys) <= CHART_KEYS:
        written.append(str(plot_sweep(read_csv(csv_path), keys, plan.metrics, args.out / PNG_NAME)))
    if plan.envelope:
        written.append(str(args.out / ENVELOPE_CSV))
        if not args.no_plot:
            written.append(str(plot_envelope(read_csv(args.out / ENVELOPE_CSV), keys, plan.envelope,
                                             args.out / ENVELOPE_PNG)))
    if outcome is None:
        print(f"all {len(plan.points)} points already in {csv_path}; nothing to run")
        return 0
    cpu = sum(r["cpu_seconds"] for r in outcome.rows.values())
    length = "their whole crossing" if plan.on_arrival else f"{plan.t_end:g} s"
    print(f"{len(outcome.rows)} points of {length} on {workers.where}: wall {wall:.2f} s, CPU of the runs "
          f"{cpu:.2f} s, {sum(not r['finished'] for r in outcome.rows.values())} did not finish, "
          f"{outcome.resubmitted} resubmitted; wrote {', '.join(written)}")
    for i, why in outcome.lost.items():
        print(f"tricontact sweep: point {todo[i]} has no row: {why}", file=sys.stderr)
    if outcome.lost:
        print(f"tricontact sweep: {len(outcome.lost)} points missing; rerun the same command to retry them",
              file=sys.stderr)
        return EXIT_INCOMPLETE
    return 0


if __name__ == "__main__":
    sys.exit(main())
