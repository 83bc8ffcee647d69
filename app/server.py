"""The web app: a viser server, the simulation thread and the scene writer, started and stopped together.

``serve(scene, host, port)`` is what ``python -m tricontact`` runs; :func:`create_app`
builds the same app for tests and benchmarks (``port=0`` picks a free port).
The server binds 127.0.0.1 unless told otherwise, refuses a busy port instead of
moving to the next one, hides viser's Share button (which would contact an
outside service), and stops the simulation thread before the server.
"""
from __future__ import annotations

import errno
import math
import secrets
import signal
import socket
import sys
import threading
import time
from dataclasses import dataclass

import viser

from tricontact.sim import Scene, InputError, load_kernel_in_background, load_scene

from .export import Exporter, ReplayStyle
from .gui import DEFAULT_EXAGGERATION, Controls, GuiHandles, build_gui, run_scene
from .mode_panel import ModeView
from .readouts import parameters_text
from .scene_writer import DEFAULT_GRID, SceneWriter
from .run_request import presets
from .sim_thread import DEFAULT_TIME_SCALE, SimThread
from .timeline import SAMPLE_DT

#: Address served by default: this machine only.
DEFAULT_HOST = "127.0.0.1"
#: Port served by default.
DEFAULT_PORT = 8080
#: Exit status when the server cannot start (busy port, bad address).
EXIT_CANNOT_SERVE = 2
#: Interval at which the main thread checks for a stop request, s.
MAIN_POLL = 0.2
#: Title shown in the viser title bar.
TITLE = "tricontact"
#: Bytes of randomness in a generated presenter key (printed at start; 6 bytes: 8 URL-safe characters).
PRESENTER_KEY_BYTES = 6
#: Labels of the per-browser controls of classroom mode: the key field, the viewer's own timeline.
PRESENTER_KEY_LABEL = "Presenter key"
OWN_VIEW_LABEL = "My view t (s)"
#: A viewer's own line while it shows the shared view.
OWN_VIEW_LIVE = "**your view: live**, the presenter's run"


class PortBusyError(InputError):
    """The requested port is taken; the message says how to choose another."""

    def __init__(self, host: str, port: int):
        super().__init__("--port", port, f"is already in use on {host}; choose a free one, e.g. --port {port + 1}")


def check_port_free(host: str, port: int) -> None:
    """Raise :class:`PortBusyError` if ``(host, port)`` cannot be bound (port 0 always can)."""
    if port == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)   # as asyncio's server does
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                raise PortBusyError(host, port) from None
            raise InputError("--host", host, f"cannot be bound ({exc.strerror})") from None


@dataclass
class App:
    """A running app: server, simulation thread, GUI and render loop."""

    server: viser.ViserServer
    runner: SimThread
    gui: GuiHandles
    controls: Controls
    scene_writer: SceneWriter
    host: str
    port: int
    exporter: Exporter | None = None
    presenter_key: str | None = None

    @property
    def url(self) -> str:
        host = self.host
        if host in ("0.0.0.0", "::", ""):
            host = socket.gethostname()
        return f"http://{'[' + host + ']' if ':' in host else host}:{self.port}/"

    def close(self) -> None:
        """Stop the simulation thread, then the scene writer, then the server (an export in progress
        is left to its daemon thread)."""
        self.runner.stop()
        self.scene_writer.stop()
        self.server.stop()


def _start_label(scene: Scene) -> str:
    """The preset label of the command-line scene: its name, marked if ``--set`` changed it."""
    try:
        shipped = load_scene(scene.name)
    except InputError:
        return scene.name
    return scene.name if shipped.to_toml() == scene.to_toml() else f"{scene.name} (command line)"


def create_app(scene: Scene, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, grid: int = DEFAULT_GRID,
               time_scale: float = DEFAULT_TIME_SCALE, exaggeration: float = DEFAULT_EXAGGERATION,
               playing: bool = True, presenter: bool = False, presenter_key: str | None = None) -> App:
    """Start the server and the threads for ``scene``; raises :class:`PortBusyError` or ``InputError``.

    ``presenter``: classroom mode.  Every browser starts as a viewer (it watches, moves its own
    camera and exports, but its changes to the run are put back with a message); a browser
    becomes a presenter by typing ``presenter_key`` (generated when None, and kept in
    ``App.presenter_key``) into its "Presenter key" field.
    """
    if grid < 2:
        raise InputError("--grid", grid, "must be >= 2")
    check_port_free(host, port)
    server = viser.ViserServer(host=host, port=port, label=TITLE, verbose=False)
    actual = server.get_port()
    if port != 0 and actual != port:        # lost a race for the port: viser moved on silently
        server.stop()
        raise PortBusyError(host, port)
    server.gui.configure_theme(show_share_button=False, control_width="large", dark_mode=False)
    table = presets(scene, _start_label(scene))
    start = next(iter(table))
    gui = build_gui(server, table, start, time_scale, exaggeration)
    runner = SimThread(table[start].spec({}), time_scale=time_scale, playing=playing)
    sinks: dict[str, object] = {}
    controls = Controls(gui, runner, table, start, camera_sink=lambda client, view: sinks["camera"](client, view),
                        export_sink=lambda client, kind: sinks["export"](client, kind), presenter=presenter)
    key = (presenter_key or secrets.token_urlsafe(PRESENTER_KEY_BYTES)) if presenter else None
    runner.post_time_scale(controls.time_scale())
    runner.post_restart(controls.current_spec())   # the sliders' values (clipped to their ranges)
    mode_view = ModeView(gui.mode_panel, runner, controls.refused)
    scene_writer = SceneWriter(server, runner, gui, controls, grid=grid, mode_view=mode_view)
    exporter = Exporter(runner.timeline, lambda: _describe_export(runner, scene_writer), controls.set_export_note,
                        ran=lambda: (run_scene(runner.latest()), runner.latest().method))
    sinks["camera"] = scene_writer.post_camera
    sinks["export"] = exporter.post
    server.on_client_disconnect(lambda client: scene_writer.forget_client(client.client_id))
    if presenter:
        gui.classroom.visible = True
        server.on_client_connect(lambda client: _classroom_client(client, controls, scene_writer, key))
        server.on_client_disconnect(lambda client: controls.forget(client.client_id))
    runner.start()
    load_kernel_in_background(lambda text: print(text, file=sys.stderr, flush=True))   # numpy steps until then
    scene_writer.start()
    return App(server, runner, gui, controls, scene_writer, host, actual, exporter, key)


def _classroom_client(client: viser.ClientHandle, controls: Controls, writer: SceneWriter, key: str) -> None:
    """A browser's own classroom controls: its role, its own view of the history (with a line that says
    what this browser shows), and the key field that makes it a presenter (all in the browser's own GUI:
    other browsers do not see them).  The key field masks what is typed (viser 1.1.1 has no password
    input: a style of this browser's page draws its characters as discs)."""
    span = writer.runner.timeline.span() or (0.0, 1.0)
    lo, hi = float(span[0]), float(max(span[1], span[0] + SAMPLE_DT))
    with client.gui.add_folder("Classroom", order=-100.0):
        role = client.gui.add_markdown("You are **watching**: the presenter runs the simulation. You can move "
                                       "your camera, look back in the history below and export it.")
        mine = client.gui.add_markdown(OWN_VIEW_LIVE)
        own = client.gui.add_slider(OWN_VIEW_LABEL, round(lo, 6), round(hi, 6), SAMPLE_DT, round(hi, 6),
                                    hint="show an earlier instant in this browser only")
        live = client.gui.add_button("My view: live", hint="back to the shared view")
        field = client.gui.add_text(PRESENTER_KEY_LABEL, "", hint="the key the app printed when it started")
        mask = client.gui.add_html(f'<style>.mantine-Flex-root:has(> * > * > label[for="{field._impl.uuid}"]) input'
                                   '{-webkit-text-security:disc}</style>')   # the field's row (its input has no id)
    writer.add_browser_slider(client.client_id, own, mine)

    @own.on_update
    def _(event) -> None:
        if not controls.programmatic():
            v = own.value
            if isinstance(v, (int, float)) and math.isfinite(v):
                writer.post_browser_view(client, float(v))

    @live.on_click
    def _(event) -> None:
        writer.post_browser_view(client, None)

    @field.on_update
    def _(event) -> None:              # this browser's own field: its value is only a request
        if secrets.compare_digest(str(field.value).strip(), key):
            controls.admit(client.client_id)
            role.content = "You are **presenting**: your changes run the simulation for everyone."
            field.visible = own.visible = live.visible = mine.visible = mask.visible = False
            writer.post_browser_view(client, None)
        else:
            role.content = "That key is not the presenter key: you are **watching**."

def _describe_export(runner: SimThread, writer: SceneWriter) -> tuple[str, str, ReplayStyle]:
    """Title, parameters and view of an export of the history (read when it starts)."""
    snap = runner.latest()
    if snap.model is None:
        return TITLE, "", ReplayStyle()
    scene = snap.model.scene
    view = writer.view_settings()
    label = snap.spec.label if snap.spec is not None else scene.name
    params = parameters_text(scene, snap.method, snap.keeps_constraints, snap.solver_scene) + \
        f" · drawn deflection x{view.exaggeration:g}"
    return (f"{label}: {scene.description}" if scene.description else label, params,
            ReplayStyle(view.exaggeration, view.forces, view.trace, view.colours))


def serve(scene: Scene, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, grid: int = DEFAULT_GRID,
          time_scale: float = DEFAULT_TIME_SCALE, presenter: bool = False, presenter_key: str | None = None) -> int:
    """Serve the web UI until Ctrl-C (or SIGTERM); returns the exit status (0 after a clean stop)."""
    try:
        app = create_app(scene, host=host, port=port, grid=grid, time_scale=time_scale, presenter=presenter,
                         presenter_key=presenter_key)
    except InputError as exc:
        print(f"tricontact: error: {exc}", file=sys.stderr)
        return EXIT_CANNOT_SERVE
    stop = threading.Event()

    def on_term(signum, frame):        # SIGTERM stops like Ctrl-C
        stop.set()

    previous = signal.signal(signal.SIGTERM, on_term)
    if host not in ("127.0.0.1", "localhost", "::1"):
        print(f"tricontact: note: serving on {host}, reachable from other machines", flush=True)
    if app.presenter_key is not None:
        print(f"tricontact: classroom mode: browsers watch; to present, type the key {app.presenter_key} "
              f"into 'Presenter key' under Classroom", flush=True)
    print(f"tricontact: serving scene '{scene.name}' at {app.url}  (Ctrl-C to stop)", flush=True)
    try:
        while not stop.wait(MAIN_POLL):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        t0 = time.perf_counter()
        app.close()
        signal.signal(signal.SIGTERM, previous)
        print(f"tricontact: stopped in {time.perf_counter() - t0:.2f} s", flush=True)
    return 0
