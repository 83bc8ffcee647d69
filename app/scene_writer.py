"""The scene writer: the one writer of the 3D scene, the cameras and the GUI readouts (a thread).

About :data:`~tricontact.app.sim_thread.FRAME_RATE` times a second it takes the newest
:class:`~tricontact.app.sim_thread.Snapshot` and, inside one ``server.atomic()`` block,
draws it with the :class:`~tricontact.app.painter.ScenePainter` (the flexible body, its colours
by deflection, the rails, the cart, the contact markers, the force arrows and the trace on the
surface; :mod:`tricontact.app.painter` says how); at lower rates it writes the status text, the
charts (with a dot at the instant shown), the timeline slider's span and the readouts under the
controls.  Heavy geometry (faces, the cart mesh, the mode table) is made once per model.  All
positions in the body frame b1, metres.

One instant per frame: everything drawn of a snapshot travels as *property* updates (mesh
vertices, point and line positions, arrow ends), never as pose messages.  viser's client applies
a node's pose in its render loop as soon as the message arrives but a mesh's vertices one React
commit later, so a cart moved by its pose is drawn a frame apart from the plate it stands on (off
the plate, into it or under it while a run plays).  The cart mesh
(:func:`tricontact.app.cart_mesh.mesh_parts`) and the contact markers are therefore meshes whose
vertices are posed here, in b1, each frame, and the client applies them in the same commit as the
plate's (a browser test reads the drawn feet and plate back from the client in every frame).

Scales chosen from the run (reset when a new run starts): the force arrows' length per newton,
so that the largest contact force seen so far is drawn about :data:`ARROW_FRACTION` of the body's
size long (a 1-2-5 number of newtons per metre, said in the legend), and the colour map's range,
the largest deflection seen so far rounded up to two significant digits (said by the colour bar).

Cameras are per browser: a view button moves the camera of the browser that pressed it;
"Follow the cart" keeps that browser's camera on the drawn cart every frame until another view is
picked.  In classroom mode a viewer can also show an instant of the history in its own browser
(:meth:`SceneWriter.post_browser_view`): a painter of its own writes that instant into the
browser's own scene, whose nodes shadow the shared ones of the same names for it alone, until it
goes back to the shared view (its nodes removed).
"""
from __future__ import annotations

import dataclasses
import math
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field

import numpy as np
import viser

from tricontact.sim import Model

from .background_thread import BackgroundThread
from .energy_panel import energy_chart, energy_markdown
from .gui import PAUSE_TEXT, PLAY_TEXT, Controls, GuiHandles
from .mode_panel import ModeView, mode_amplitude, mode_frame, mode_markdown, mode_peak
from .painter import Frame, ScenePainter, ViewSettings, colour_bar_css, forces_of, frame_of_sample
from .readouts import CHARTS, chart_series, chart_unit, status_markdown
from .sim_thread import FRAME_RATE, SimThread, Snapshot
from .timeline import summary
from .units import nice_125, si

#: Default plate grid resolution (vertices per side).
DEFAULT_GRID = 61
#: Status text updates per second, Hz.
STATUS_RATE = 5.0
#: Chart updates per second, Hz (each chart update resends its arrays).
CHART_RATE = 4.0
#: A chart's x range is its data's, rounded out to a 1-2-5 step of about this fraction of their span
#: (the axis changes once every few updates, and the curve fills at least ~90 % of the width) ...
X_RANGE_QUANTUM = 0.1
#: ... and of at least this span, s (a run's first instants).
MIN_X_SPAN = 1.0
#: Most points of the trace drawn (the history's samples, thinned evenly beyond this).
TRACE_POINTS = 600
#: The largest contact force seen is drawn about this fraction of the body's larger side long.
ARROW_FRACTION = 0.1
#: Smallest deflection range of the colour map, m (a body at rest is not coloured by rounding noise).
MIN_COLOUR_LIMIT = 1e-9
#: Overview: camera placement relative to the plate centre, in plate lengths (x, y, z) ...
CAMERA_OFFSET = (-0.26, -1.02, 0.79)
#: ... and the shift of its look-at point from the plate centre, in plate lengths (x, y): toward the view's
#: right, so that the whole plate stands left of the control panel (which covers the right third).
LOOK_SHIFT = (0.4, -0.08)
#: "Along the rail": camera behind the plate's x = 0 edge on the rails' mid-line, in plate lengths (x, z).
RAIL_VIEW = (-0.35, 0.12)
#: "Follow the cart": camera offset from the drawn cart, in plate lengths (x, y, z).
FOLLOW_OFFSET = (-0.2, -0.35, 0.22)
#: Cart close-up: camera offset from the drawn cart in units of the cart's foot span (the paper's 4 m
#: legs: 7 m away, the cart a third of the view) ...
CLOSE_UP_OFFSET = (-0.9, -1.5, 0.9)
#: ... and the span taken when the cart has none, as a fraction of the body's larger side.
CLOSE_UP_FALLBACK = 0.15


@dataclass
class RenderStats:
    """Counters the benchmark and tests read (written by the render loop only)."""

    frames: int = 0                       # atomic blocks published with a new snapshot
    restart_latencies: list[float] = field(default_factory=list)   # s, GUI message -> first frame of the run
    last_frame_at: float = 0.0
    last_frame_seq: int = -1              # the snapshot drawn last
    view_latencies: list[float] = field(default_factory=list)     # s, view request -> first frame drawing it


def frame_camera(server: viser.ViserServer, length_x: float, length_y: float) -> None:
    """Initial camera of every client: the whole plate and the cart in view, z up."""
    position, look_at = camera_view("Overview", length_x, length_y, (1.0, 1.0), np.zeros(3))
    server.scene.set_up_direction("+z")
    server.initial_camera.position = position
    server.initial_camera.look_at = look_at
    server.initial_camera.up = (0.0, 0.0, 1.0)


def camera_view(view: str, length_x: float, length_y: float, rails: tuple[float, float],
                cart: np.ndarray, cart_span: float = 0.0) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Camera ``(position, look_at)`` in b1, m, of one of :data:`tricontact.app.gui.CAMERA_VIEWS`.

    Overview: the whole body from the front left, looking a little right of its centre (the
    control panel covers the right); along the rail: from behind x = 0 on the rails' mid-line,
    low, down the length; follow the cart: from behind and left of the drawn cart ``cart`` (3,); cart
    close-up: the cart (its feet ``cart_span`` m apart at most) and the body around it, at
    :data:`CLOSE_UP_OFFSET` spans.
    """
    cx, cy, size = length_x / 2, length_y / 2, max(length_x, length_y)
    if view == "Along the rail":
        y = 0.5 * (rails[0] + rails[1])
        return (RAIL_VIEW[0] * size, y, RAIL_VIEW[1] * size), (0.75 * length_x, y, 0.0)
    if view == "Follow the cart":
        c = np.asarray(cart, dtype=float)
        return (tuple(float(v) for v in c + np.array(FOLLOW_OFFSET) * size),
                (float(c[0]), float(c[1]), float(c[2])))
    if view == "Cart close-up":            # the cart and the plate it bends around it, from the front left
        c = np.asarray(cart, dtype=float)
        span = cart_span if cart_span and cart_span > 0 else CLOSE_UP_FALLBACK * size
        return (tuple(float(v) for v in c + np.array(CLOSE_UP_OFFSET) * span),
                (float(c[0]), float(c[1]), float(c[2])))
    ox, oy, oz = CAMERA_OFFSET
    return (cx + ox * size, cy + oy * size, oz * size), (cx + LOOK_SHIFT[0] * size, cy + LOOK_SHIFT[1] * size, 0.0)


def cart_span(scene) -> float:
    """The largest distance between two of the cart's feet A, B, C (its legs' x, y in b2), m."""
    c = scene.cart
    feet = np.array([c.leg_a, c.leg_b, c.leg_c], dtype=float)[:, :2]
    return float(max(np.linalg.norm(feet[i] - feet[j]) for i in range(3) for j in range(i + 1, 3)))


def arrow_scale(largest_force: float, size: float) -> float:
    """Newtons per metre of arrow: a 1-2-5 number that draws ``largest_force`` (N) at most
    :data:`ARROW_FRACTION` of ``size`` (m) long."""
    return nice_125(max(largest_force, 1e-30) / (ARROW_FRACTION * size))


def colour_limit(largest_deflection: float) -> float:
    """The colour map's range, m: the largest deflection seen rounded up to two significant digits."""
    x = max(largest_deflection, MIN_COLOUR_LIMIT)
    unit = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.ceil(x / unit * (1 - 1e-12)) * unit


class SceneWriter(BackgroundThread):
    """Publishes snapshots of ``runner`` into ``server`` at ``frame_rate`` (a thread).

    Parameters
    ----------
    server : viser.ViserServer
    runner : SimThread
    gui : GuiHandles
    controls : Controls
        Read for the view settings and the readout texts.
    grid : int
        Plate grid resolution, vertices per side.
    mode_view : ModeView, optional
        The Modes panel's animation: while it shows a mode shape, that is drawn instead of the snapshot.
    """

    thread_name = "tricontact-render"

    def __init__(self, server: viser.ViserServer, runner: SimThread, gui: GuiHandles, controls: Controls,
                 grid: int = DEFAULT_GRID, frame_rate: float = FRAME_RATE, mode_view: ModeView | None = None):
        super().__init__()
        self.mode_view = mode_view
        self._mode_peak: tuple[object, int, tuple[float, float]] | None = None   # (model, mode, mode_peak)
        self._mode_shown: tuple[int, float, float] | None = None   # (mode, amplitude, colour limit) drawn last
        self._panel_model: Model | None = None
        self.server = server
        self.runner = runner
        self.gui = gui
        self.controls = controls
        self.grid_n = int(grid)
        self.period = 1.0 / frame_rate
        self.stats = RenderStats()
        self.painter = ScenePainter(server.scene, self.grid_n)
        self._model: Model | None = None
        self._seq = -1
        self._run_id = -1
        self._next_status = 0.0
        self._next_chart = 0.0
        self._texts: dict[int, str] = {}
        self._error: str | None = None
        self._largest_force = 0.0
        self._largest_deflection = 0.0
        self._trace_cache: tuple[int, np.ndarray, np.ndarray] | None = None
        self._camera_lock = threading.Lock()
        self._camera_requests: list[tuple[object, str]] = []
        self._following: dict[int, object] = {}       # client id -> client whose camera follows the cart
        self._browser_requests: list[tuple[object, float | None]] = []
        self._browser_views: dict[int, tuple[object, ScenePainter, float]] = {}   # id -> (client, painter, t)
        self._browser_sliders: dict[int, object] = {}   # id -> the browser's own timeline slider
        self._browser_lines: dict[int, object] = {}     # id -> the browser's own line of what it shows
        self._view_drawn_for: float | None = None

    # ---- for the tests and the benchmarks ------------------------------------------------------------------
    @property
    def _grid(self):
        return self.painter.grid

    @property
    def _cart(self):
        return self.painter.cart

    @property
    def _scene(self):
        return _NodeView(self.painter) if self.painter.nodes else None

    # ---- intents (any thread) ------------------------------------------------------------------------------
    def post_camera(self, client, view: str) -> None:
        """Move ``client``'s camera to ``view`` (:data:`tricontact.app.gui.CAMERA_VIEWS`) at the next frame."""
        if client is None:
            return
        with self._camera_lock:
            self._camera_requests.append((client, view))

    def forget_client(self, client_id: int) -> None:
        """A browser left: stop following the cart with its camera, forget its own view."""
        with self._camera_lock:
            self._following.pop(int(client_id), None)
            self._browser_views.pop(int(client_id), None)
            self._browser_sliders.pop(int(client_id), None)
            self._browser_lines.pop(int(client_id), None)

    def post_browser_view(self, client, t: float | None) -> None:
        """Show ``client`` alone the history instant nearest display time ``t`` (s), or the shared view (None)."""
        if client is None:
            return
        with self._camera_lock:
            self._browser_requests.append((client, t))

    def add_browser_slider(self, client_id: int, slider, line=None) -> None:
        """A browser's own timeline slider: its span follows the history's, its value the live run's
        while the browser shows the shared view; ``line``: a markdown of the browser's own that says
        what it shows (both written at the status rate)."""
        with self._camera_lock:
            self._browser_sliders[int(client_id)] = slider
            if line is not None:
                self._browser_lines[int(client_id)] = line

    def browser_views(self) -> dict[int, float]:
        """Display time each browser with a view of its own shows, s (for the tests)."""
        with self._camera_lock:
            return {cid: t for cid, (_, _, t) in self._browser_views.items()}

    def _paint_browser_views(self) -> None:
        """Apply the browsers' own view requests: paint the instant into the browser's own scene, or remove it."""
        with self._camera_lock:
            requests, self._browser_requests = self._browser_requests, []
        for client, t in requests:
            cid = client.client_id
            try:
                if t is None:
                    entry = self._browser_views.pop(cid, None)
                    if entry is not None:
                        with client.atomic():
                            entry[1].remove()
                    continue
                sample = self.runner.timeline.nearest(t)
                if sample is None:
                    continue
                _, painter, _ = self._browser_views.get(cid, (client, ScenePainter(client.scene, self.grid_n), t))
                with client.atomic():
                    if sample.model is not painter.model:
                        painter.setup(sample.model)
                    painter.paint(frame_of_sample(sample, self._trace(sample.t)), self.view_settings())
                self._browser_views[cid] = (client, painter, sample.t)
            except Exception:            # the browser left meanwhile (or a bug: shown on stderr)
                traceback.print_exc(file=sys.stderr)
                self.forget_client(cid)

    def _main(self) -> None:
        """Publish each new snapshot as it comes (the simulation thread sets the frame rate);
        wake at least once a frame period for the status readouts."""
        while not self._stop.is_set():
            self.runner.wait_newer(self._seq, self.period)
            if self._stop.is_set():
                break
            try:
                self.render_once()
            except Exception as exc:   # keep serving; show it in the status line
                self._error = f"render: {type(exc).__name__}: {exc}"
                traceback.print_exc(file=sys.stderr)

    # ---- one frame -------------------------------------------------------------------------------------
    def render_once(self) -> bool:
        """Publish the newest snapshot if it is new; True when a frame was published."""
        snap = self.runner.latest()
        now = time.perf_counter()
        new = snap.seq != self._seq
        status_due = now >= self._next_status
        if not new and not status_due:
            return False
        frame = None
        mode = self.mode_view.showing(snap) if self.mode_view is not None and snap.model is not None else None
        if mode is None:
            self._mode_shown = None
        with self.server.atomic():
            if snap.model is not None and new:
                if snap.model is not self._model:
                    if self.painter.setup(snap.model):
                        frame_camera(self.server, snap.model.basis.length_x, snap.model.basis.length_y)
                    self._model = snap.model
                if mode is not None:
                    frame, view = self._mode_frame(snap, *mode)
                else:
                    frame, view = self._frame(snap), self.view_settings(snap)
                self.painter.paint(frame, view)
                self.painter.paint_ghost(snap.reference_pose if mode is None and not snap.viewing else None, view)
            if status_due:
                self._write_status(snap, now)
            if now >= self._next_chart:
                self._write_charts(snap)
                self._next_chart = now + 1.0 / CHART_RATE
        if frame is not None:
            self._move_cameras(frame)
        self._paint_browser_views()
        for client, text in self.controls.take_notes():
            try:
                client.add_notification("tricontact", text, auto_close_seconds=8.0, color="yellow")
            except Exception:          # the client left meanwhile
                pass
        if new:
            self._seq = snap.seq
            self.stats.frames += 1
            self.stats.last_frame_at = time.perf_counter()
            self.stats.last_frame_seq = snap.seq
            if snap.viewing and snap.view_requested_at is not None and snap.view_requested_at != self._view_drawn_for:
                self.stats.view_latencies.append(self.stats.last_frame_at - snap.view_requested_at)
                self._view_drawn_for = snap.view_requested_at
            if snap.run_id != self._run_id:
                self._run_id = snap.run_id
                if snap.restart_requested_at is not None:
                    self.stats.restart_latencies.append(self.stats.last_frame_at - snap.restart_requested_at)
        return new

    def _frame(self, snap: Snapshot) -> Frame:
        """What is drawn of a snapshot: its state, its contact forces and the cart's path up to it."""
        if snap.run_id != self._run_id and not snap.viewing:
            self._largest_force, self._largest_deflection = 0.0, 0.0
        forces = forces_of(snap.readout)
        if forces is not None:
            self._largest_force = max(self._largest_force, float(np.max(np.linalg.norm(forces, axis=1))))
        return Frame(snap.model, snap.q, snap.xi, snap.points, snap.rotation, forces, self._trace(snap.t))

    def _mode_frame(self, snap: Snapshot, mode: int, phase: float) -> tuple[Frame, ViewSettings]:
        """The frame and view of ``mode`` (0-based) alone at ``phase`` (rad) of its animation
        (:mod:`tricontact.app.mode_panel`): the body at the amplitude that draws it visibly, coloured on its own
        range (the run's colour range is left as it was)."""
        model = snap.model
        if self._mode_peak is None or self._mode_peak[0] is not model or self._mode_peak[1] != mode:
            self._mode_peak = (model, mode, mode_peak(self.painter.grid, model.n_modes, mode))
        peak, peak_normal = self._mode_peak[2]
        view = self.view_settings()
        amplitude = mode_amplitude(peak, self.painter.size(), view.exaggeration)
        limit = colour_limit(amplitude * peak_normal)
        self._mode_shown = (mode, amplitude, limit)
        frame = mode_frame(model, snap.q, snap.xi, mode, amplitude * math.sin(phase))
        return frame, dataclasses.replace(view, colour_limit=limit)

    def _trace(self, t: float) -> np.ndarray | None:
        """The cart's mass-centre path (K, 2) in the plate plane, m, from the history up to display time t."""
        tl = self.runner.timeline
        if self._trace_cache is None or self._trace_cache[0] != tl.version:
            h = tl.chart_arrays()
            self._trace_cache = (tl.version, h["t"], np.column_stack([h["X"], h["Y"]]))
        _, ts, xy = self._trace_cache
        xy = xy[: int(np.searchsorted(ts, t + 1e-9, side="right"))]
        if len(xy) > TRACE_POINTS:
            xy = xy[np.linspace(0, len(xy) - 1, TRACE_POINTS).round().astype(int)]
        return xy

    def view_settings(self, snap: Snapshot | None = None) -> ViewSettings:
        """The view the GUI asks for, with the arrow and colour scales of the run so far."""
        c, g = self.controls, self.gui
        k = float(c.accepted(g.exaggeration))         # a client may send any value
        if snap is not None and snap.model is not None and self.painter.grid is not None:
            V = self.painter.last_vertices
            if V is not None and k:
                self._largest_deflection = max(self._largest_deflection, float(np.max(np.abs(V[:, 2]))) / k)
        size = self.painter.size() if self.painter.grid is not None else 1.0
        return ViewSettings(exaggeration=k, forces=bool(g.show_forces.value), trace=bool(g.show_trace.value),
                            colours=bool(g.show_colours.value),
                            metres_per_newton=1.0 / arrow_scale(self._largest_force, size),
                            colour_limit=colour_limit(self._largest_deflection))

    def _move_cameras(self, frame: Frame) -> None:
        """Apply the camera requests, and keep the following browsers' cameras on the cart."""
        with self._camera_lock:
            requests, self._camera_requests = self._camera_requests, []
            for client, view in requests:
                if view == "Follow the cart":
                    self._following[client.client_id] = client
                else:
                    self._following.pop(client.client_id, None)
            following = list(self._following.values())
        if not requests and not following:
            return
        model = frame.model
        sc = model.scene
        rails = (sc.rails.rail1_y, sc.rails.rail2_y)
        k = float(self.controls.accepted(self.gui.exaggeration))
        cart = self.painter.cart_position(frame, k)
        moves = [(client, view) for client, view in requests if view != "Follow the cart"]
        moves += [(client, "Follow the cart") for client in following]
        for client, view in moves:
            position, look_at = camera_view(view, model.basis.length_x, model.basis.length_y, rails, cart,
                                            cart_span(sc))
            try:
                with client.atomic():
                    client.camera.up_direction = (0.0, 0.0, 1.0)
                    client.camera.position = position
                    client.camera.look_at = look_at
            except Exception:           # the browser left
                self.forget_client(client.client_id)

    def _write(self, handle, text: str) -> None:
        """Write a markdown or html readout when its text changed."""
        if self._texts.get(id(handle)) != text:
            handle.content = text
            self._texts[id(handle)] = text

    def _write_status(self, snap: Snapshot, now: float) -> None:
        g, c = self.gui, self.controls
        text = status_markdown(snap)
        if self._error:
            text += f"  \n**error:** {self._error}"
        self._write(g.status, text)
        self._write(g.eta1_equivalent, c.eta1_equivalent())
        self._write(g.stiffness_readout, c.stiffness_readout())
        self._write(g.method_note, c.method_note())
        c.show_what_ran(snap)
        label, icon = (PAUSE_TEXT, viser.Icon.PLAYER_PAUSE) if snap.playing else (PLAY_TEXT, viser.Icon.PLAYER_PLAY)
        if g.play.label != label:          # the button says what a press does
            g.play.label = label
            g.play.icon = icon
        self._write(g.timeline_info, c.timeline_note() or summary(self.runner.timeline))
        self._write(g.export_info, c.export_note())
        if c.presenter_mode:
            self._write(g.classroom, c.classroom_text())
        if snap.model is not None and self.painter.grid is not None:
            size = self.painter.size()
            force = self._largest_force
            self._write(g.legend, f"arrows: 1 m = {si(arrow_scale(force, size), 'N')}" if force > 0
                        else "arrows: no contact force yet")
            lim = colour_limit(self._largest_deflection) if self._mode_shown is None else self._mode_shown[2]
            self._write(g.colour_bar, colour_bar_css(f"-{si(lim, 'm')}", f"+{si(lim, 'm')}"))
        self._write_panels(snap)
        span = self.runner.timeline.span()
        if span is not None:
            lo, hi = span
            if hi <= lo:
                hi = lo + self.runner.timeline.sample_dt
            props = {"min": round(lo, 6), "max": round(hi, 6)}
            c.show_timeline(props["min"], props["max"], round(min(max(snap.t, lo), hi), 6), snap)
            with self._camera_lock:
                sliders = list(self._browser_sliders.items())
                lines = dict(self._browser_lines)
                own = {cid: t for cid, (_, _, t) in self._browser_views.items()}
            connected = self.server.get_clients() if sliders else {}
            for cid, slider in sliders:        # the span; the value too while the browser shows the shared view
                if cid not in connected:
                    self.forget_client(cid)
                    continue
                try:
                    # the span only: a value written while the viewer types would replace what it types
                    c.show(slider, min=props["min"], max=props["max"])
                    line = lines.get(cid)
                    if line is not None:
                        text = own_view_text(own.get(cid), snap)
                        if line.content != text:
                            line.content = text
                except Exception:        # the browser left meanwhile
                    self.forget_client(cid)
        self._next_status = now + 1.0 / STATUS_RATE

    def _write_panels(self, snap: Snapshot) -> None:
        """The Energy and Modes panels' texts, of the readout's instant; the mode list follows the model."""
        g = self.gui
        self._write(g.energy.table, energy_markdown(snap))
        self._write(g.mode_panel.table, mode_markdown(snap))
        if self.mode_view is not None:
            if snap.model is not self._panel_model:
                self.mode_view.sync_options(snap.model)
                self._panel_model = snap.model
            shown = self._mode_shown
            self._write(g.mode_panel.note, self.mode_view.note_text(snap.model, shown[1] if shown else None))

    def _write_charts(self, snap: Snapshot) -> None:
        history = self.runner.history()
        if not len(history["t"]):
            return
        scene = snap.model.scene if snap.model is not None else None
        cursor = int(np.clip(np.searchsorted(history["t"], snap.t - 1e-9), 0, len(history["t"]) - 1))
        for key, handle in self.gui.charts.items():
            _update_chart(handle, *chart_series(history, key, scene if scene is not None else "plate", cursor,
                                                chart_unit(handle)))
        handle = self.gui.energy.chart
        _update_chart(handle, *energy_chart(history, scene, cursor, chart_unit(handle)))


def own_view_text(t: float | None, snap: Snapshot) -> str:
    """A viewer's own line (classroom mode): what this browser shows, the history instant ``t`` (display
    time, s) or the shared view (None), and where the run is."""
    if t is None:
        return "**your view: live**, the presenter's run"
    return (f"**your view: paused at t = {t:.2f} s** (the history, in this browser only; the run is at "
            f"t = {snap.live_t:.2f} s): *My view: live* returns")


def x_range(t: np.ndarray) -> tuple[float, float]:
    """The x range a chart of times ``t`` (s, increasing) is drawn on: its first and last time, rounded out
    to a 1-2-5 step of about :data:`X_RANGE_QUANTUM` of their span (so that it changes only every few
    updates), s."""
    t0, t1 = float(t[0]), float(t[-1])
    q = nice_125(max(t1 - t0, MIN_X_SPAN) * X_RANGE_QUANTUM)
    lo, hi = math.floor(t0 / q + 1e-9) * q, math.ceil(t1 / q - 1e-9) * q
    if hi <= lo:
        hi = lo + q
    return float(f"{lo:.12g}"), float(f"{hi:.12g}")


def _update_chart(handle, data, series, title, _bands=None) -> None:
    """Send a uPlot chart its new data, its x range when it changed (:func:`x_range`), and its title and
    series when they changed (a series or range change re-draws the chart in the browser).

    The x range is set from here: viser's client keeps an auto-ranged x axis at the bounds it had
    relative to the data, which drifts (a chart in a closed folder, a restart) until the curve sits in
    a corner; a range given is the axis, always."""
    handle.data = data
    lo, hi = x_range(data[0])
    scales = {"x": {"time": False, "range": (lo, hi)}}
    if handle.scales != scales:
        handle.scales = scales
    if handle.title != title:
        handle.title = title
    if tuple(s.get("label") for s in handle.series) != tuple(s["label"] for s in series):
        handle.series = series


class _NodeView:
    """The painter's nodes by the names the tests use (``plate``, ``contacts``, ``cart_parts`` ...)."""

    def __init__(self, painter: ScenePainter):
        self._p = painter

    def __getattr__(self, name: str):
        if name == "cart_parts":
            return self._p.cart_nodes
        if name == "grid_lines":
            return self._p.nodes["lines"]
        return self._p.nodes[name]


__all__ = ["CHARTS", "DEFAULT_GRID", "SceneWriter", "RenderStats", "arrow_scale", "camera_view", "colour_limit",
           "frame_camera"]
