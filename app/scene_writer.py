"""The scene writer: the one writer of the 3D scene and of the GUI readouts (a thread).

About :data:`~tricontact.app.sim_thread.FRAME_RATE` times a second it takes the newest
:class:`~tricontact.app.sim_thread.Snapshot` and, inside one ``server.atomic()`` block,
writes the flexible body's vertices (deflected through the analytic plate's sine
tables, or through the general mode table of any other basis: :mod:`tricontact.app.plate_view`;
exaggerated), the rails, the cart (posed from the simulation's rotation matrix,
moved with the exaggerated surface) and a flexible cart's deformed legs
(:mod:`tricontact.app.cart_view`), the contact markers, the force arrows and the trace; at lower
rates the status text and the charts.  Heavy geometry (faces, the cart mesh, the mode
table) is made once per model.  All positions in the body frame b1, metres.

One instant per frame: everything drawn of a snapshot travels as *property* updates (mesh
vertices, line-segment points), never as pose messages.  viser's client applies a node's pose
in its render loop as soon as the message arrives but a mesh's vertices one React commit later,
so a cart moved by its pose is drawn a frame apart from the plate it stands on (off the plate,
into it or under it while a run plays).  The cart mesh (:func:`tricontact.app.cart_mesh.mesh_parts`)
and the contact markers are therefore meshes whose vertices are posed here, in b1, each frame,
and the client applies them in the same commit as the plate's (a browser test reads the drawn
feet and plate back from the client in every frame of a playing run).
"""
from __future__ import annotations

import math
import sys
import time
import traceback
from dataclasses import dataclass, field

import numpy as np
import trimesh
import viser

from tricontact.sim import MODAL, Model, material_points

from .cart_mesh import MeshPart, load_cart_mesh, mesh_parts
from .cart_view import cart_figure
from .gui import Controls, GuiHandles
from .plate_view import ModalGrid, PlateGrid, body_grid, drawn_contact_points
from .readouts import CHARTS, chart_data, status_markdown
from .sim_thread import FRAME_RATE, SimThread, Snapshot
from .background_thread import BackgroundThread

#: Default plate grid resolution (vertices per side).
DEFAULT_GRID = 61
#: Status text updates per second, Hz.
STATUS_RATE = 5.0
#: Chart and trace updates per second, Hz (each chart update resends its arrays).
CHART_RATE = 4.0
#: Simulated time between two trace points, s, and the most points the trace keeps.
TRACE_DT = 0.2
TRACE_POINTS = 600
#: Force-arrow length per newton of contact force, m/N (the paper scene's forces are about 1 N).
FORCE_ARROW_M_PER_N = 2.0
#: Colours (RGB): plate, rails, plate outline, contact markers, force arrows, trace.
PLATE_COLOUR = (30, 70, 130)
RAIL_COLOUR = (235, 235, 235)
OUTLINE_COLOUR = (120, 120, 120)
CONTACT_COLOUR = (220, 30, 30)
FORCE_COLOUR = (20, 170, 60)
TRACE_COLOUR = (250, 200, 0)
#: Grid lines drawn on the plate: every n-th grid line, colour, thickness (m).
GRID_LINE_EVERY = 5
GRID_LINE_COLOUR = (150, 190, 230)
GRID_LINE_THICKNESS = 0.03
#: A flexible cart's legs: colour (as the cart mesh's legs) and thickness, m.
LEG_COLOUR = (70, 70, 80)
LEG_THICKNESS = 0.2
#: Contact marker radius, m, and the subdivisions of its icosphere (1: 42 vertices); line thicknesses
#: (world units), m.
CONTACT_RADIUS = 0.25
CONTACT_SUBDIVISIONS = 1
RAIL_THICKNESS = 0.08
ARROW_THICKNESS = 0.10
TRACE_THICKNESS = 0.08
#: Camera placement relative to the plate centre, in plate lengths (x, y, z).
CAMERA_OFFSET = (-0.45, -1.1, 0.75)
#: Shift of the camera's look-at point from the plate centre, in plate lengths (x, y).
LOOK_SHIFT = (0.1, 0.0)


@dataclass
class SceneHandles:
    """The scene nodes the render loop writes."""

    plate: viser.MeshHandle
    grid_lines: viser.LineSegmentsHandle
    rails: viser.LineSegmentsHandle
    cart_parts: list          # viser.MeshHandle per colour of the cart mesh, vertices written in b1 each frame
    contacts: viser.MeshHandle   # the three contact markers as one mesh, vertices written in b1 each frame
    forces: viser.LineSegmentsHandle
    trace: viser.LineSegmentsHandle
    legs: viser.LineSegmentsHandle


@dataclass
class RenderStats:
    """Counters the benchmark and tests read (written by the render loop only)."""

    frames: int = 0                       # atomic blocks published with a new snapshot
    restart_latencies: list[float] = field(default_factory=list)   # s, GUI message -> first frame of the run
    last_frame_at: float = 0.0


def frame_camera(server: viser.ViserServer, length_x: float, length_y: float) -> None:
    """Initial camera of every client: the whole plate and the cart in view, z up."""
    cx, cy, size = length_x / 2, length_y / 2, max(length_x, length_y)
    ox, oy, oz = CAMERA_OFFSET
    server.scene.set_up_direction("+z")
    server.initial_camera.position = (cx + ox * size, cy + oy * size, oz * size)
    # Look a little right of the centre, so the plate sits left of the control panel.
    server.initial_camera.look_at = (cx + LOOK_SHIFT[0] * size, cy + LOOK_SHIFT[1] * size, 0.0)
    server.initial_camera.up = (0.0, 0.0, 1.0)


class SceneWriter(BackgroundThread):
    """Publishes snapshots of ``runner`` into ``server`` at ``frame_rate`` (a thread).

    Parameters
    ----------
    server : viser.ViserServer
    runner : SimThread
    gui : GuiHandles
    controls : Controls
        Read for the view settings and the eta1 readout.
    grid : int
        Plate grid resolution, vertices per side.
    """

    thread_name = "tricontact-render"

    def __init__(self, server: viser.ViserServer, runner: SimThread, gui: GuiHandles, controls: Controls,
                 grid: int = DEFAULT_GRID, frame_rate: float = FRAME_RATE):
        super().__init__()
        self.server = server
        self.runner = runner
        self.gui = gui
        self.controls = controls
        self.grid_n = int(grid)
        self.period = 1.0 / frame_rate
        self.stats = RenderStats()
        self._scene: SceneHandles | None = None
        self._grid: PlateGrid | ModalGrid | None = None
        self._model: Model | None = None
        self._legs: tuple | None = None
        self._cart: list[MeshPart] = []
        sphere = trimesh.creation.icosphere(subdivisions=CONTACT_SUBDIVISIONS, radius=CONTACT_RADIUS)
        V = np.asarray(sphere.vertices, dtype=float)
        self._marker = MeshPart(V, np.concatenate([sphere.faces + k * len(V) for k in range(3)]).astype(np.uint32),
                                CONTACT_COLOUR)
        self._seq = -1
        self._run_id = -1
        self._trace: list[np.ndarray] = []
        self._trace_t = -math.inf
        self._next_status = 0.0
        self._next_chart = 0.0
        self._last_text = ""
        self._last_eta1_text = ""
        self._error: str | None = None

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
        with self.server.atomic():
            if snap.model is not None and new:
                if snap.model is not self._model:
                    self._setup_model(snap.model)
                self._write_scene(snap)
            if status_due:
                self._write_status(snap, now)
            if now >= self._next_chart:
                self._write_charts(snap)
                self._next_chart = now + 1.0 / CHART_RATE
        if new:
            self._seq = snap.seq
            self.stats.frames += 1
            self.stats.last_frame_at = time.perf_counter()
            if snap.run_id != self._run_id:
                self._run_id = snap.run_id
                if snap.restart_requested_at is not None:
                    self.stats.restart_latencies.append(self.stats.last_frame_at - snap.restart_requested_at)
        return new

    def _setup_model(self, model: Model) -> None:
        """Send the geometry of a new model once: plate faces, rails, cart mesh (if its legs changed)."""
        scene = model.scene
        rails = (scene.rails.rail1_y, scene.rails.rail2_y)
        old = self._grid
        self._grid = grid = body_grid(model.basis, self.grid_n, rails)
        self._model = model
        # the cart mesh depends on the legs and on whether they bend (a flexible cart: deck only)
        legs = (tuple(map(tuple, (scene.cart.leg_a, scene.cart.leg_b, scene.cart.leg_c))), scene.cart.modes > 0)
        zero = np.zeros(model.n_modes)
        s = self.server.scene
        if self._scene is None or old is None or old.xs[-1] != grid.xs[-1] or old.ys[-1] != grid.ys[-1]:
            frame_camera(self.server, model.basis.length_x, model.basis.length_y)
            s.add_line_segments("/plate_outline", grid.outline(), OUTLINE_COLOUR, thickness=0.05)
        if self._scene is None:
            plate = s.add_mesh_simple("/plate", grid.vertices(zero), grid.faces, color=PLATE_COLOUR,
                                      flat_shading=True, side="double", cast_shadow=False, receive_shadow=True)
            lines = s.add_line_segments("/plate_lines", grid.grid_lines(zero, 1.0, GRID_LINE_EVERY),
                                        GRID_LINE_COLOUR, thickness=GRID_LINE_THICKNESS)
            rail_h = s.add_line_segments("/rails", grid.rail_segments(zero), RAIL_COLOUR, thickness=RAIL_THICKNESS)
            self._cart = mesh_parts(load_cart_mesh(scene.cart))
            cart_parts = self._add_cart_parts()
            contacts = s.add_mesh_simple("/contacts", self._marker_vertices(np.zeros((3, 3))), self._marker.faces,
                                         color=CONTACT_COLOUR, cast_shadow=False)
            forces = s.add_line_segments("/forces", np.zeros((3, 2, 3)), FORCE_COLOUR, thickness=ARROW_THICKNESS)
            trace = s.add_line_segments("/trace", np.zeros((1, 2, 3)), TRACE_COLOUR, thickness=TRACE_THICKNESS,
                                        visible=False)
            leg_lines = s.add_line_segments("/cart_legs", np.zeros((1, 2, 3)), LEG_COLOUR, thickness=LEG_THICKNESS,
                                            visible=False)
            self._scene = SceneHandles(plate, lines, rail_h, cart_parts, contacts, forces, trace, leg_lines)
        else:
            h = self._scene
            V = grid.vertices(zero)
            if len(h.plate.vertices) != len(V):      # a new vertex count: the old faces would not fit
                h.plate.remove()
                h.plate = s.add_mesh_simple("/plate", V, grid.faces, color=PLATE_COLOUR, flat_shading=True,
                                            side="double", cast_shadow=False, receive_shadow=True)
            else:
                h.plate.vertices = V
                if len(h.plate.faces) != len(grid.faces) or not np.array_equal(h.plate.faces, grid.faces):
                    h.plate.faces = grid.faces
            if self._legs != legs:
                for part in h.cart_parts:
                    part.remove()
                self._cart = mesh_parts(load_cart_mesh(scene.cart))
                h.cart_parts = self._add_cart_parts()
            h.legs.visible = False
        self._legs = legs

    def _add_cart_parts(self) -> list:
        """One simple mesh per colour of the cart (:attr:`_cart`), drawn at the origin until the first frame."""
        return [self.server.scene.add_mesh_simple(f"/cart/part{k}", part.vertices, part.faces, color=part.colour,
                                                  flat_shading=True)
                for k, part in enumerate(self._cart)]

    def _marker_vertices(self, points: np.ndarray) -> np.ndarray:
        """Vertices (3 V, 3) of the three contact markers centred on ``points`` (3, 3) in b1, m."""
        return (self._marker.vertices[None, :, :] + np.asarray(points, dtype=float)[:, None, :]).reshape(-1, 3)

    def _write_scene(self, snap: Snapshot) -> None:
        h, grid, model = self._scene, self._grid, self._model
        k = float(self.controls.accepted(self.gui.exaggeration))   # a client may send any value
        eta = snap.q[MODAL]
        V = grid.vertices(eta, k)
        h.plate.vertices = V
        h.grid_lines.points = grid.grid_lines(eta, k, GRID_LINE_EVERY, vertices=V)
        h.rails.points = grid.rail_segments(eta, k)
        feet = drawn_contact_points(snap.points[:3], material_points(model, snap.xi), k)
        fig = cart_figure(model, snap.q, snap.points, snap.rotation, feet, k)
        pos = fig.position
        for handle, part in zip(h.cart_parts, self._cart):
            handle.vertices = part.vertices @ fig.rotation.T + pos
        if fig.legs is not None:
            h.legs.points = fig.legs
        h.legs.visible = fig.legs is not None
        h.contacts.vertices = self._marker_vertices(feet)
        show_forces = bool(self.gui.show_forces.value) and "fA_z" in snap.readout
        if show_forces:
            r = snap.readout
            f = np.array([[r[f"f{p}_x"], r[f"f{p}_y"], r[f"f{p}_z"]] for p in "ABC"])
            h.forces.points = np.stack([feet, feet + FORCE_ARROW_M_PER_N * f], axis=1)
        h.forces.visible = show_forces
        if snap.run_id != self._run_id:
            self._trace, self._trace_t = [], -math.inf
        if snap.t >= self._trace_t + TRACE_DT:
            self._trace.append(pos.copy())
            self._trace = self._trace[-TRACE_POINTS:]
            self._trace_t = snap.t

    def _write_status(self, snap: Snapshot, now: float) -> None:
        text = status_markdown(snap)
        if self._error:
            text += f"  \n**error:** {self._error}"
        if text != self._last_text:
            self.gui.status.content = text
            self._last_text = text
        eta_text = self.controls.eta1_equivalent()
        if eta_text != self._last_eta1_text:
            self.gui.eta1_equivalent.content = eta_text
            self._last_eta1_text = eta_text
        self._next_status = now + 1.0 / STATUS_RATE

    def _write_charts(self, snap: Snapshot) -> None:
        history = self.runner.history()
        if len(history["t"]):
            for key, handle in self.gui.charts.items():
                handle.data = chart_data(history, key)
        h = self._scene
        if h is not None:
            show = bool(self.gui.show_trace.value) and len(self._trace) >= 2
            if show:
                pts = np.array(self._trace)
                h.trace.points = np.stack([pts[:-1], pts[1:]], axis=1)
            h.trace.visible = show


__all__ = ["CHARTS", "DEFAULT_GRID", "SceneWriter", "RenderStats", "SceneHandles", "frame_camera"]
