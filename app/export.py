"""Exports of a run's history: one self-contained HTML replay, and a CSV (pure functions plus a worker thread).

The replay (:func:`replay_html`) draws the history's samples with the app's own painter
(:class:`tricontact.app.painter.ScenePainter`) into an offline viser server on a free 127.0.0.1
port that no browser connects to, records the scene messages with viser's scene serializer
(``server.get_scene_serializer()``, ``insert_sleep`` between frames) and turns them into one HTML
page with viser's player (``as_html()``): it opens from disk with no server and no network.  A
panel added to the page shows the run's parameters and the paper's Fig. 4 plot of the same window
(:func:`tricontact.sim.plot_fig4`, embedded as a base64 PNG).  Frames are the history's samples
(every :data:`tricontact.app.timeline.SAMPLE_DT` s), thinned to ``fps`` frames per simulated
second; they play at real time (the player has its own speed control).  Positions are rounded to
a power-of-two fraction of the body's size (:func:`quantum_for`, far below a pixel) so that the
recording compresses (half the size of raw floats, measured on the paper scene); grid lines are
left out, the deflection colours kept.

A replay larger than a cap is refused before it is drawn (:func:`estimate_bytes`, a per-vertex
figure measured on the paper scene; the message names the option that lowers it).

The CSV (:func:`window_trajectory`, :func:`csv_bytes`) has every channel of the model at each
sample (:func:`tricontact.sim.channels` of its state), the work of a run's sources filled in from
the history, and a header with the scene's TOML, as the headless runner writes.
"""
from __future__ import annotations

import base64
import contextlib
import html
import io
import math
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tricontact.sim import (InputError, Trajectory, __version__, body_of, channel_names, channels, plot_fig4,
                            write_csv)

from .painter import ScenePainter, ViewSettings, forces_of, frame_of_sample
from .timeline import SAMPLE_DT, Sample

#: Replay frames per simulated second (the history's samples are 0.1 s apart: 10 is every one).
REPLAY_FPS = 10.0
#: Replay grid, vertices along the body's longer side.
REPLAY_GRID = 61
#: Largest replay written, MB (a file that can be mailed; 100 s of the paper scene at the defaults
#: is about a third of it).
REPLAY_MAX_MB = 25.0
#: Estimated bytes per grid vertex and frame of a replay, base64 in the HTML included (measured:
#: 100 s of the paper scene at 10 frames/s, 61 x 61, with the deflection colours: see
#: tests/app/test_export.py), and the fixed part: viser's player, the plot and the first frame.
BYTES_PER_VERTEX_FRAME = 3.3
FIXED_BYTES = 1.5e6
#: Replay positions are rounded to the power of two nearest this fraction of the body's size (a
#: 25 m plate: 2^-8 m, about 4 mm, a fifth of a pixel with the plate 1400 px wide; it halves the
#: file, measured: 8.1 kB against 5.9 kB a frame for the plate and cart of the paper scene).
QUANTUM_FRACTION = 1.6e-4
#: The replay's deflection colours: every n-th grid line, joining every m-th vertex along it, in
#: this many colour levels (at 61 x 61: 12 lines each way of 30 segments; 10 kB a frame for the
#: live view's every-3rd line at full resolution, 2.5 kB like this, measured).
REPLAY_COLOUR_EVERY = 5
REPLAY_COLOUR_STEP = 2
REPLAY_COLOUR_LEVELS = 32
#: Most points of the replay's trace (thinned evenly along the path).
REPLAY_TRACE_POINTS = 200


class ExportTooLarge(InputError):
    """A replay would exceed the size cap; the message says by how much and what lowers it."""


def quantum_for(size: float) -> float:
    """The rounding step of replay positions for a body of larger side ``size`` (m): a power of two, m."""
    return 2.0 ** round(math.log2(QUANTUM_FRACTION * size))


def frame_samples(samples: tuple[Sample, ...], fps: float) -> tuple[Sample, ...]:
    """The samples a replay at ``fps`` frames per simulated second shows (every k-th, k >= 1)."""
    if not samples:
        return ()
    stride = max(1, int(round(1.0 / (fps * SAMPLE_DT))))
    return samples[::stride]


def grid_vertices(samples: tuple[Sample, ...], grid: int) -> int:
    """Vertices of the replay grid of the samples' body (:func:`tricontact.app.plate_view.grid_shape`)."""
    from .plate_view import grid_shape

    b = samples[0].model.basis
    nx, ny = grid_shape(grid, b.length_x, b.length_y)
    return nx * ny


def estimate_bytes(n_frames: int, vertices: int) -> float:
    """Estimated size of a replay of ``n_frames`` frames of a ``vertices``-vertex grid, bytes."""
    return FIXED_BYTES + BYTES_PER_VERTEX_FRAME * n_frames * vertices


def check_size(n_frames: int, vertices: int, max_mb: float, fps_option: str = "--html-fps",
               grid_option: str = "--html-grid", cap_option: str = "--html-max-mb") -> None:
    """Raise :class:`ExportTooLarge` when the estimate exceeds ``max_mb`` MB (options named in the message)."""
    est = estimate_bytes(n_frames, vertices)
    if est > max_mb * 1e6:
        raise ExportTooLarge(cap_option, max_mb, f"the replay of {n_frames} frames of a {vertices}-vertex grid would "
                             f"be about {est / 1e6:.0f} MB, over this cap: lower {fps_option} (frames per simulated "
                             f"second) or {grid_option}, shorten the run, or raise {cap_option}")


def fps_within(samples: tuple[Sample, ...], grid: int, max_mb: float, fps: float = REPLAY_FPS) -> float:
    """The highest frame rate up to ``fps`` (a divisor of the samples' rate) whose replay stays under
    ``max_mb`` MB, or 0 when even one frame per ten simulated seconds does not."""
    v = grid_vertices(samples, grid)
    base = 1.0 / SAMPLE_DT
    for stride in range(max(1, int(round(base / fps))), int(round(10 * base)) + 1):
        if estimate_bytes(len(samples[::stride]), v) <= max_mb * 1e6:
            return base / stride
    return 0.0


@contextlib.contextmanager
def _quiet_stdout():
    """viser prints a panel when a server starts and a line when it stops, even with verbose=False."""
    with contextlib.redirect_stdout(io.StringIO()):
        yield


def replay_scales(frames: tuple[Sample, ...], grid: int) -> tuple[float, float]:
    """(largest contact force, N; largest deflection on the grid, m) over the frames."""
    from .plate_view import body_grid

    force, deflection, grids = 0.0, 0.0, {}
    for s in frames:
        model = s.model
        if id(model) not in grids:
            sc = model.scene
            grids[id(model)] = body_grid(model.basis, grid, (sc.rails.rail1_y, sc.rails.rail2_y))
        g = grids[id(model)]
        deflection = max(deflection, float(np.max(np.abs(g.vertices(s.q[6:], 1.0)[:, 2]))))
        f = forces_of(dict(zip(channel_names(model), map(float, channels(model, s.run_time, s.state)))))
        if f is not None:
            force = max(force, float(np.max(np.linalg.norm(f, axis=1))))
    return force, deflection


@dataclass(frozen=True)
class ReplayStyle:
    """What the replay shows: the live view's exaggeration and toggles."""

    exaggeration: float = 10.0
    forces: bool = True
    trace: bool = True
    colours: bool = True


def replay_html(samples: tuple[Sample, ...], title: str, parameters: str, style: ReplayStyle = ReplayStyle(),
                fps: float = REPLAY_FPS, grid: int = REPLAY_GRID, max_mb: float = REPLAY_MAX_MB,
                fig4: bytes | None = None, progress=None, run_scene=None) -> str:
    """One self-contained HTML page that replays ``samples`` (see the module docstring).

    ``parameters``: text of the run's parameters shown in the page's panel; ``fig4``: a PNG of
    the window's Fig. 4 (made here when None); ``progress(done, total)`` is called while drawing;
    ``run_scene``: the scene as run, whose TOML the page shows (the samples' own when None).
    Raises :class:`ExportTooLarge` (before drawing) when the estimate exceeds ``max_mb`` MB.
    """
    import viser

    from .scene_writer import arrow_scale, camera_view, colour_limit

    frames = frame_samples(samples, fps)
    if not frames:
        raise ValueError("no history to replay")
    check_size(len(frames), grid_vertices(frames, grid), max_mb)
    if fig4 is None:
        fig4 = fig4_png(window_trajectory(samples), title)
    force, deflection = replay_scales(frames, grid)
    hist_t = np.array([s.t for s in samples])
    hist_xy = np.array([s.chart[:2] for s in samples])
    with _quiet_stdout():
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        painter = ScenePainter(server.scene, grid, grid_lines=False)
        model = frames[0].model
        painter.setup(model)
        size = painter.size()
        sc = model.scene
        server.scene.set_up_direction("+z")
        position, look_at = camera_view("Overview", model.basis.length_x, model.basis.length_y,
                                        (sc.rails.rail1_y, sc.rails.rail2_y), np.zeros(3))
        server.initial_camera.position = position
        server.initial_camera.look_at = look_at
        server.initial_camera.up = (0.0, 0.0, 1.0)
        view = ViewSettings(exaggeration=style.exaggeration, forces=style.forces, trace=style.trace,
                            colours=style.colours, metres_per_newton=1.0 / arrow_scale(force, size),
                            colour_limit=colour_limit(deflection), quantum=quantum_for(size),
                            colour_every=REPLAY_COLOUR_EVERY, colour_step=REPLAY_COLOUR_STEP,
                            colour_levels=REPLAY_COLOUR_LEVELS)
        recorder = server.get_scene_serializer()
        dt = frame_dt = (frames[1].t - frames[0].t) if len(frames) > 1 else SAMPLE_DT
        for k, s in enumerate(frames):
            if s.model is not painter.model:
                painter.setup(s.model)
            trace = hist_xy[: int(np.searchsorted(hist_t, s.t + 1e-9, side="right"))]
            if len(trace) > REPLAY_TRACE_POINTS:
                trace = trace[np.linspace(0, len(trace) - 1, REPLAY_TRACE_POINTS).round().astype(int)]
            painter.paint(frame_of_sample(s, trace), view)
            if k + 1 < len(frames):
                dt = frames[k + 1].t - s.t
            recorder.insert_sleep(max(dt, 0.0) if k + 1 < len(frames) else frame_dt)
            if progress is not None and k % 50 == 0:
                progress(k, len(frames))
        page = recorder.as_html()
    finally:
        with _quiet_stdout():
            server.stop()
    return _with_panel(page, title, parameters, fig4, frames, run_scene)


def _with_panel(page: str, title: str, parameters: str, fig4: bytes, frames: tuple[Sample, ...],
                run_scene=None) -> str:
    """``page`` with a fixed panel (title, window, parameters, the Fig. 4 PNG) before ``</body>``."""
    png = base64.b64encode(fig4).decode("ascii")
    toml = (run_scene if run_scene is not None else frames[-1].model.scene).to_toml().strip()
    panel = (
        '<div id="tricontact-panel" style="position:fixed;left:10px;top:10px;z-index:1000;max-width:32%;'
        'max-height:60%;overflow:auto;background:rgba(255,255,255,0.94);border:1px solid #ccc;border-radius:6px;'
        'padding:6px 8px;font:12px system-ui,sans-serif;color:#222">'
        f'<details><summary><b>{html.escape(title)}</b> &middot; replay of t = {frames[0].t:.1f} to '
        f'{frames[-1].t:.1f} s ({len(frames)} frames; the player\'s clock counts from the first: its 0 s is '
        f't = {frames[0].t:.1f} s) &middot; click for the parameters and the plot</summary>'
        f'<p style="margin:6px 0">{html.escape(parameters)}</p>'
        f'<img alt="Fig. 4 of this window" style="width:100%;max-width:520px" src="data:image/png;base64,{png}">'
        f'<details><summary>scene (TOML)</summary><pre style="white-space:pre-wrap">{html.escape(toml)}</pre>'
        f'</details><p style="margin:4px 0;color:#666">tricontact {__version__}: the player below the scene '
        'plays, pauses, seeks and changes speed; drag to turn the view.</p></details></div>')
    end = page.rindex("</body>")
    return page[:end] + panel + page[end:]


def check_replay_options(scene, fps: float, grid: int, max_mb: float) -> int:
    """Check the headless replay's options before the run; returns its frame count.  Raises
    ``InputError`` naming the option (a rate above the history's, a grid below 2, a size over the cap)."""
    from .plate_view import grid_shape

    if not (fps > 0 and fps <= 1.0 / SAMPLE_DT + 1e-9):
        raise InputError("--html-fps", fps, f"must be > 0 and at most {1.0 / SAMPLE_DT:g} (the history's samples are "
                         f"{SAMPLE_DT:g} s apart)")
    if grid < 2:
        raise InputError("--html-grid", grid, "must be >= 2")
    stride = max(1, int(round(1.0 / (fps * SAMPLE_DT))))
    n_frames = int(math.floor(scene.output.t_end / SAMPLE_DT + 1e-9)) // stride + 1
    nx, ny = grid_shape(grid, scene.plate.length_x, scene.plate.length_y)
    check_size(n_frames, nx * ny, max_mb)
    return n_frames


def write_replay(scene, path: str | Path, fps: float = REPLAY_FPS, grid: int = REPLAY_GRID,
                 max_mb: float = REPLAY_MAX_MB, progress=None, should_stop=None) -> tuple[int, int, str | None]:
    """The headless runner's replay of ``scene`` to its ``output.t_end``: the app's history of the same run
    (:func:`tricontact.app.sim_thread.record_history`: the scene is run a second time, sampled every
    :data:`SAMPLE_DT` s for the picture) drawn by :func:`replay_html` and written to ``path``.

    Returns (bytes written, frames, why the run stopped early or None).
    """
    from .readouts import parameters_text
    from .run_request import RunRequest
    from .sim_thread import record_history

    check_replay_options(scene, fps, grid, max_mb)
    timeline, stopped = record_history(RunRequest(scene, label=scene.name), scene.output.t_end,
                                       progress=progress, should_stop=should_stop)
    samples = timeline.samples()
    exaggeration = body_of(scene).exaggeration[0]
    title = f"{scene.name}: {scene.description}" if scene.description else scene.name
    params = parameters_text(scene) + f" · drawn deflection x{exaggeration:g}"
    page = replay_html(samples, title, params, ReplayStyle(exaggeration=exaggeration), fps=fps, grid=grid,
                       max_mb=max_mb)
    content = page.encode("utf-8")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    tmp.write_bytes(content)
    tmp.replace(out)                        # a file at path is always whole
    return len(content), len(frame_samples(samples, fps)), stopped


def window_trajectory(samples: tuple[Sample, ...], run_scene=None, method: str = "") -> Trajectory:
    """Every channel of the samples' model at each sample, t the display time (s), as a Trajectory.

    The samples of the newest run's model only, when a resumed run changed the channels (its
    mode count); the work of a run's sources (``base_work``, ``external_work``) from the history.
    ``run_scene``: the newest run's scene as run (:func:`tricontact.app.gui.run_scene`: ``auto``'s pick
    and step written out), recorded in the header with ``method`` (what ran) so that a headless run of
    the header's scene repeats the run; the samples' own scene (as asked) when None.
    """
    model = samples[-1].model
    names = channel_names(model)
    keep = [s for s in samples if channel_names(s.model) == names]
    rows = []
    work_col = next((names.index(n) for n in ("external_work", "base_work") if n in names), None)
    for s in keep:
        row = np.array(channels(s.model, s.run_time, s.state), dtype=float)
        row[0] = s.t
        if work_col is not None and math.isfinite(s.work):
            row[work_col] = s.work
        rows.append(row)
    scene = run_scene if run_scene is not None else model.scene
    sv = scene.solver
    step = f"dt={sv.dt:g}" if sv.dt > 0 else f"tol={sv.tol:g}"
    header = {
        "tricontact": __version__,
        "scene": model.scene.name,
        "options": f"history of the web UI: t = {keep[0].t:g} to {keep[-1].t:g} s every {SAMPLE_DT:g} s, "
                   f"modes={model.n_modes}" + (f" (resumed from t = {keep[-1].t - keep[-1].run_time:g} s)"
                                               if keep[-1].t != keep[-1].run_time else ""),
        "method": f"{method or sv.method} {step} stabilization={sv.stabilization} formulation={sv.formulation}"
                  + (" (auto's pick)" if model.scene.solver.method == "auto" else ""),
        "scene toml": scene.to_toml().strip(),
    }
    return Trajectory(names, np.array(rows).reshape(-1, len(names)), "history window", True, header)


def method_line(scene, method: str = "") -> str:
    """The method and step that ran, in a line ("trig4 dt 0.1 s, none, inertial"; '' without a scene)."""
    if scene is None:
        return ""
    sv = scene.solver
    step = f"dt {sv.dt:g} s" if sv.dt > 0 else f"tol {sv.tol:g}"
    return f"{method or sv.method} {step}, stabilisation {sv.stabilization}, {sv.formulation} formulation"


def csv_bytes(traj: Trajectory) -> bytes:
    """The CSV text of a trajectory (:func:`tricontact.sim.write_csv`'s format), bytes."""
    with tempfile.TemporaryDirectory(prefix="tricontact-") as d:
        path = Path(d) / "history.csv"
        write_csv(path, traj)
        return path.read_bytes()


def fig4_png(traj: Trajectory, title: str) -> bytes:
    """The paper's Fig. 4 panels of a trajectory (:func:`tricontact.sim.plot_fig4`), PNG bytes."""
    with tempfile.TemporaryDirectory(prefix="tricontact-") as d:
        path = Path(d) / "fig4.png"
        plot_fig4(traj, path, title)
        return path.read_bytes()


class Exporter:
    """Builds exports of the app's history in a worker thread, one at a time, and hands the file to
    the browser that asked (a download) or to ``deliver(name, content)`` when none did.

    ``note(text)`` receives progress and results (the render loop shows them);
    ``describe() -> (title, parameters, style)`` is read when an export starts.
    """

    def __init__(self, timeline, describe, note, grid: int = REPLAY_GRID, max_mb: float = REPLAY_MAX_MB,
                 deliver=None, export_dir: Path | None = None, ran=None):
        self.timeline = timeline
        #: ``ran() -> (scene as run, method)`` of the newest run (None: the samples' own scene).
        self.ran = ran
        self.describe = describe
        self.note = note
        self.grid = int(grid)
        self.max_mb = float(max_mb)
        self.deliver = deliver
        self.export_dir = Path(export_dir) if export_dir else None
        self._busy = threading.Lock()
        self._thread: threading.Thread | None = None
        self.done: list[tuple[str, int]] = []     # (file name, bytes) of the exports made, for the tests

    def post(self, client, kind: str) -> bool:
        """Start an export of ``kind`` ("html", "csv" or "png") for ``client``; False while one is being made."""
        if not self._busy.acquire(blocking=False):
            self.note("an export is being made; wait for it to finish")
            return False
        self._thread = threading.Thread(target=self._run, args=(client, kind), name="tricontact-export", daemon=True)
        self._thread.start()
        return True

    def wait(self, timeout: float = 120.0) -> bool:
        """Wait for the export in progress; True once none is."""
        if self._thread is not None:
            self._thread.join(timeout)
            return not self._thread.is_alive()
        return True

    def _run(self, client, kind: str) -> None:
        try:
            samples = self.timeline.samples()
            if not samples:
                self.note("export: no history yet")
                return
            title, parameters, style = self.describe()
            stamp = time.strftime("%Y%m%d-%H%M%S")
            t0 = time.perf_counter()
            scene, method = self.ran() if self.ran is not None else (None, "")
            if kind == "csv":
                name, content = f"tricontact-{stamp}.csv", csv_bytes(window_trajectory(samples, scene, method))
            elif kind == "png":             # the paper's Fig. 4 panels of the window, as the headless run.png
                name, content = f"tricontact-{stamp}.png", fig4_png(window_trajectory(samples, scene, method),
                                                                     f"{title}\n{method_line(scene, method)}")
            else:
                fps = fps_within(samples, self.grid, self.max_mb)
                if fps <= 0:
                    self.note(f"export refused: even 0.1 frames/s would exceed {self.max_mb:g} MB")
                    return
                note = "" if fps >= REPLAY_FPS else f" at {fps:g} frames/s to stay under {self.max_mb:g} MB"
                self.note(f"drawing the replay of t = {samples[0].t:.1f}-{samples[-1].t:.1f} s{note} ...")

                def progress(done, total):
                    self.note(f"drawing the replay{note}: frame {done} of {total} ...")

                page = replay_html(samples, title, parameters, style, fps=fps, grid=self.grid, max_mb=self.max_mb,
                                   progress=progress, run_scene=self.ran()[0] if self.ran is not None else None)
                name, content = f"tricontact-{stamp}.html", page.encode("utf-8")
            where = self._hand_over(client, name, content)
            self.done.append((name, len(content)))
            self.note(f"exported {name} ({len(content) / 1e6:.1f} MB, t = {samples[0].t:.1f}-{samples[-1].t:.1f} s, "
                      f"{time.perf_counter() - t0:.1f} s){where}")
        except Exception as exc:          # shown, and the server keeps serving
            self.note(f"export failed: {type(exc).__name__}: {exc}")
        finally:
            self._busy.release()

    def _hand_over(self, client, name: str, content: bytes) -> str:
        where = ""
        if self.export_dir is not None:
            self.export_dir.mkdir(parents=True, exist_ok=True)
            (self.export_dir / name).write_bytes(content)
            where = f", written to {self.export_dir / name}"
        if client is not None:
            client.send_file_download(name, content, save_immediately=True)
            where += ", sent to this browser"
        elif self.deliver is not None:
            self.deliver(name, content)
        return where


__all__ = ["BYTES_PER_VERTEX_FRAME", "REPLAY_FPS", "REPLAY_GRID", "REPLAY_MAX_MB", "ExportTooLarge", "Exporter",
           "ReplayStyle", "check_replay_options", "check_size", "write_replay", "csv_bytes", "estimate_bytes", "fig4_png", "fps_within", "frame_samples",
           "quantum_for", "replay_html", "window_trajectory"]
