"""Drawing one instant into a viser scene: the live scene writer's and the replay exporter's one painter.

:class:`ScenePainter` holds the scene nodes of one scene API (``server.scene`` of the live app,
or of the exporter's offline server) and draws a :class:`Frame` with :class:`ViewSettings`:
the flexible body -- its grid mesh (:mod:`tricontact.app.plate_view`) with its colour by deflection
and grid lines, or, for a body drawn as a figure (:data:`FIGURE_OF_BODY`: the truss's chords,
battens and diagonals, :mod:`tricontact.app.truss_view`), that figure's members coloured by
deflection --, rails, the cart (:mod:`tricontact.app.cart_view`, :mod:`tricontact.app.cart_mesh`: the
paper's cart, or the Mobile Transporter on the truss), the contact markers, the force arrows and
the trace of the cart on the surface.  All positions in the body frame b1, metres.

One instant per frame: everything drawn travels as property updates (mesh vertices, point and
line positions, arrow ends), never as pose messages, which viser's client applies a frame apart
from vertex updates (a browser test, ``tests/app/test_picture.py``, reads it back).

Colour by deflection: viser 1.1.1's meshes take one colour each (``add_mesh_simple`` has no
vertex colours, a GLB cannot stream its vertices), but its line segments take a colour per end
point.  So the deflection colours the grid lines: about :data:`COLOUR_LINES` grid lines each way
of the drawn surface, each vertex coloured by its deflection, over the plate drawn in a neutral
grey.  (A point cloud, which also takes a colour per point, was tried: its points are squares
facing the screen, and on a surface seen from aside the nearer ones cover the rails, the trace
and the cart's feet.)  The map is Moreland's diverging cool-warm (perceptually uniform in
lightness, symmetric about zero: blue down, grey zero, red up), linear in the deflection up to
+-``colour_limit``.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import trimesh

from tricontact.sim import Model, body_of, cart_points_exact, cart_rotation, channel_names, channels, material_points

from .cart_mesh import MeshPart, cart_asset, load_cart_mesh, mesh_parts
from .cart_view import cart_figure
from .plate_view import RAIL_LIFT, ModalGrid, PlateGrid, body_grid, drawn_contact_points
from .truss_view import TrussFigure, figure_of_model

#: Colours (RGB): plate (and the neutral plate under the deflection colours), rails, plate
#: outline, contact markers, force arrows, trace.
PLATE_COLOUR = (30, 70, 130)
NEUTRAL_PLATE_COLOUR = (55, 57, 64)
RAIL_COLOUR = (235, 235, 235)
OUTLINE_COLOUR = (120, 120, 120)
CONTACT_COLOUR = (220, 30, 30)
FORCE_COLOUR = (20, 170, 60)
#: The stabilised reference run's cart beside an unstabilised one: colour and opacity (a ghost).
GHOST_COLOUR = (120, 200, 255)
GHOST_OPACITY = 0.35
TRACE_COLOUR = (250, 200, 0)
#: Bodies drawn as a figure of members rather than as their surface (``plate.basis`` -> the figure of a
#: model, :mod:`tricontact.app.truss_view`); every other body is drawn as its grid surface.  A body drawn
#: as a figure keeps its rails and trace (its undeformed outline would lie on its chords), and its
#: members take the deflection colours.
FIGURE_OF_BODY = {"truss": figure_of_model}
#: The rails' colour on a body drawn as a figure: its face is open, so they are seen against the
#: background and the light members rather than a dark surface (RGB).
FIGURE_RAIL_COLOUR = (45, 45, 55)
#: Node keys of a surface-drawn body, removed when the body changes; figure members are keyed
#: MEMBER_PREFIX + kind.  Their colour when the deflection colours are off (RGB).
BODY_NODES = ("outline", "plate", "colours", "lines")
MEMBER_PREFIX = "members:"
MEMBER_COLOUR = (150, 155, 165)
#: Grid lines drawn on the plate: every n-th grid line, colour, thickness (m).
GRID_LINE_EVERY = 5
GRID_LINE_COLOUR = (150, 190, 230)
GRID_LINE_THICKNESS = 0.03
#: Grid lines coloured by deflection: about this many each way whatever the grid (every 3rd at the
#: default 61 x 61: 1.25 m apart on the paper plate; every 5th at 101 x 101, where every 3rd cost the
#: render loop 4 % of a core more), and their thickness, as a fraction of the line spacing.
COLOUR_LINES = 20
COLOUR_LINE_THICKNESS = 0.12


def colour_every(grid: int) -> int:
    """Every how many grid lines the colour lines of a ``grid``-vertex side are (:data:`COLOUR_LINES`)."""
    return max(1, int(round((grid - 1) / COLOUR_LINES)))
#: A flexible cart's legs: colour (as the cart mesh's legs) and thickness, m.
LEG_COLOUR = (70, 70, 80)
LEG_THICKNESS = 0.2
#: Contact marker radius, m, and the subdivisions of its icosphere (1: 42 vertices); line thicknesses
#: (world units), m.
CONTACT_RADIUS = 0.25
CONTACT_SUBDIVISIONS = 1
RAIL_THICKNESS = 0.08
TRACE_THICKNESS = 0.08
OUTLINE_THICKNESS = 0.05
#: Force arrows: shaft and head radius and head length, as fractions of the body's larger side
#: (25 m plate: 0.1 m shaft, 0.25 m head 0.6 m long).
ARROW_SHAFT = 0.004
ARROW_HEAD = 0.01
ARROW_HEAD_LENGTH = 0.024
#: Height of the trace above the drawn surface, m (below the rails' RAIL_LIFT, above the grid
#: lines' RAIL_LIFT / 2, so nothing z-fights).
TRACE_LIFT = 0.75 * RAIL_LIFT
#: Moreland's cool-warm diverging map (Moreland 2009, "Diverging Color Maps for Scientific
#: Visualization"), nine control points from -1 to +1, RGB 0-255.
COOL_WARM = np.array([(59, 76, 192), (98, 130, 234), (141, 176, 254), (185, 208, 249), (221, 220, 220),
                      (245, 196, 172), (244, 152, 122), (221, 95, 75), (180, 4, 38)], dtype=float)


#: Entries of the colour map's lookup table (a frame's colours are one gather from it; 256 steps are
#: finer than the map's own 8-bit channels change; odd, so that zero and the control points have their own).
COLOUR_TABLE_SIZE = 257


def colour_map(values: np.ndarray, limit: float, linear: bool = False) -> np.ndarray:
    """Colours (N, 3) uint8 of ``values`` (N,) on the cool-warm map, -limit blue .. 0 grey .. +limit red.

    ``linear``: in linear RGB rather than sRGB.  viser's client (three.js) takes per-vertex colours
    as linear and encodes its output as sRGB, so vertex colours sent as sRGB would be drawn washed
    out; mesh colours it converts itself.  Looked up in a :data:`COLOUR_TABLE_SIZE`-entry table.
    """
    s = np.clip(np.asarray(values, dtype=float) * (1.0 / (limit if limit > 0 else 1.0)), -1.0, 1.0)
    k = np.rint((s + 1.0) * (0.5 * (COLOUR_TABLE_SIZE - 1))).astype(np.intp)
    return _colour_table(bool(linear))[k]


@functools.lru_cache(maxsize=2)
def _colour_table(linear: bool) -> np.ndarray:
    """The cool-warm map at :data:`COLOUR_TABLE_SIZE` points from -1 to 1, (T, 3) uint8, read-only."""
    x = np.linspace(0.0, len(COOL_WARM) - 1, COLOUR_TABLE_SIZE)
    k = np.minimum(np.floor(x).astype(int), len(COOL_WARM) - 2)
    f = (x - k)[:, None]
    c = COOL_WARM[k] * (1 - f) + COOL_WARM[k + 1] * f
    if linear:
        c = 255.0 * srgb_to_linear(c / 255.0)
    table = np.rint(c).astype(np.uint8)
    table.setflags(write=False)
    return table


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """The sRGB transfer function inverted (IEC 61966-2-1), on values in [0, 1]."""
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def colour_bar_css(limit_text_lo: str, limit_text_hi: str) -> str:
    """An HTML colour bar of :data:`COOL_WARM` with its end and middle labels (for viser's ``add_html``)."""
    stops = ", ".join(f"rgb({r:.0f},{g:.0f},{b:.0f}) {100 * k / (len(COOL_WARM) - 1):.1f}%"
                      for k, (r, g, b) in enumerate(COOL_WARM))
    return (f'<div style="font-size:12px;margin:2px 0 6px 0">'
            f'<div style="height:12px;border-radius:3px;background:linear-gradient(to right, {stops})"></div>'
            f'<div style="display:flex;justify-content:space-between"><span>{limit_text_lo}</span>'
            f'<span>0</span><span>{limit_text_hi}</span></div></div>')


@dataclass(frozen=True)
class ViewSettings:
    """How a frame is drawn (view only: the simulation is not affected).

    exaggeration : drawn deflection / simulated deflection.
    forces, trace, colours : whether the force arrows, the trace and the deflection colours show.
    metres_per_newton : arrow length per newton of contact force, m/N.
    colour_limit : deflection at the ends of the colour map, m.
    quantum : positions rounded to multiples of this, m (a replay file compresses better), or None.
    colour_every, colour_step : the coloured grid lines: every n-th line (None: :func:`colour_every` of
        the grid), joining every m-th vertex.
    colour_levels : the deflection colours take this many levels across the map (a replay file
        compresses better), or None (continuous).
    """

    exaggeration: float = 10.0
    forces: bool = True
    trace: bool = True
    colours: bool = True
    metres_per_newton: float = 1.0
    colour_limit: float = 1.0
    quantum: float | None = None
    colour_every: int | None = None
    colour_step: int = 1
    colour_levels: int | None = None


@dataclass(frozen=True, eq=False)
class Frame:
    """One instant to draw.

    model : its run's model; q : (6 + NM,) generalised coordinates; xi : (n_xi,) contact
    coordinates, m; points : (P, 3) the cart's points in b1 (:func:`tricontact.sim.cart_points_exact`), m;
    rotation : (3, 3) b2 in b1; forces : (3, 3) contact forces on the cart at A, B, C in b1, N, or
    None (not yet computed); trace_xy : (K, 2) the cart's mass-centre path in the plate plane up to
    this instant, m, or None.
    """

    model: Model
    q: np.ndarray
    xi: np.ndarray
    points: np.ndarray
    rotation: np.ndarray
    forces: np.ndarray | None = None
    trace_xy: np.ndarray | None = None


def forces_of(readout: dict[str, float]) -> np.ndarray | None:
    """The (3, 3) contact forces at A, B, C (N, b1) of a readout, or None when it has none."""
    if "fA_z" not in readout:
        return None
    return np.array([[readout[f"f{p}_{c}"] for c in "xyz"] for p in "ABC"])


def frame_of_sample(sample, trace_xy: np.ndarray | None = None) -> Frame:
    """The :class:`Frame` of a history sample (:class:`tricontact.app.timeline.Sample`), its contact forces
    computed from its state (:func:`tricontact.sim.channels`)."""
    model = sample.model
    readout = dict(zip(channel_names(model), map(float, channels(model, sample.run_time, sample.state))))
    return Frame(model, sample.q, sample.xi, cart_points_exact(model, sample.q), cart_rotation(model, sample.q),
                 forces_of(readout), trace_xy)


def surface_at(vertices: np.ndarray, xs: np.ndarray, ys: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Points of the drawn surface at material ``xy`` (K, 2), (K, 3) m: bilinear in the grid cell of the
    drawn vertices (nx ny, 3) (clamped to the grid)."""
    nx, ny = len(xs), len(ys)
    V = vertices.reshape(nx, ny, 3)
    x = np.clip(xy[:, 0], xs[0], xs[-1])
    y = np.clip(xy[:, 1], ys[0], ys[-1])
    i = np.clip(np.searchsorted(xs, x) - 1, 0, nx - 2)
    k = np.clip(np.searchsorted(ys, y) - 1, 0, ny - 2)
    fx = ((x - xs[i]) / (xs[i + 1] - xs[i]))[:, None]
    fy = ((y - ys[k]) / (ys[k + 1] - ys[k]))[:, None]
    return ((1 - fx) * (1 - fy) * V[i, k] + fx * (1 - fy) * V[i + 1, k] + (1 - fx) * fy * V[i, k + 1]
            + fx * fy * V[i + 1, k + 1])


class ScenePainter:
    """The scene nodes of one viser scene API and the drawing of frames into them.

    Parameters
    ----------
    scene : viser's scene API (``server.scene``).
    grid : vertices along the body's longer side.
    grid_lines : whether to draw every :data:`GRID_LINE_EVERY`-th grid line (a replay leaves them out:
        they cost as much as the plate per frame and the colours show the shape).
    """

    def __init__(self, scene, grid: int, grid_lines: bool = True):
        self.scene = scene
        self.grid_n = int(grid)
        self.draw_grid_lines = grid_lines
        self.grid: PlateGrid | ModalGrid | None = None
        self.model: Model | None = None
        self.nodes: dict[str, object] = {}
        self.cart: list[MeshPart] = []
        self.cart_nodes: list = []
        self.ghost_nodes: list = []     # the stabilised reference's cart (paint_ghost)
        self._legs_key = None
        self.figure: TrussFigure | None = None
        self._body_key = None
        sphere = trimesh.creation.icosphere(subdivisions=CONTACT_SUBDIVISIONS, radius=CONTACT_RADIUS)
        V = np.asarray(sphere.vertices, dtype=float)
        self.marker = MeshPart(V, np.concatenate([sphere.faces + k * len(V) for k in range(3)]).astype(np.uint32),
                               CONTACT_COLOUR)
        self.last_vertices: np.ndarray | None = None

    # ---- geometry, once per model ----------------------------------------------------------------------
    def setup(self, model: Model) -> bool:
        """Send the geometry of a new model: the body (its surface, or its figure: :data:`FIGURE_OF_BODY`),
        rails, cart mesh (if its legs or kind changed).  The body's nodes are named after it (its
        registry noun: ``/plate``, ``/truss/chords``).  Returns True when the body's size changed (the
        caller reframes the camera)."""
        scene = model.scene
        body = body_of(scene)
        rails = (scene.rails.rail1_y, scene.rails.rail2_y)
        old = self.grid
        self.grid = grid = body_grid(model.basis, self.grid_n, rails)
        self.model = model
        make_figure = FIGURE_OF_BODY.get(body.name)
        self.figure = make_figure(model) if make_figure is not None else None
        kind = cart_asset(scene)
        legs = (tuple(map(tuple, (scene.cart.leg_a, scene.cart.leg_b, scene.cart.leg_c))), scene.cart.modes > 0, kind)
        zero = np.zeros(model.n_modes)
        s, n = self.scene, self.nodes
        resized = old is None or old.xs[-1] != grid.xs[-1] or old.ys[-1] != grid.ys[-1]
        body_key = (body.noun, self.figure is not None)
        if body_key != self._body_key:               # another body: its nodes go, with their names
            for key in [key for key in n if key in BODY_NODES or key.startswith(MEMBER_PREFIX)]:
                n.pop(key).remove()
            self._body_key = body_key
        noun = body.noun
        size = self.size()
        if self.figure is None:
            self._setup_surface(grid, noun, resized, zero)
        else:
            self._setup_figure(self.figure, noun, zero)
        if "rails" not in n:
            n["rails"] = s.add_line_segments("/rails", grid.rail_segments(zero), RAIL_COLOUR, thickness=RAIL_THICKNESS)
            n["contacts"] = s.add_mesh_simple("/contacts", self._marker_vertices(np.zeros((3, 3))), self.marker.faces,
                                              color=CONTACT_COLOUR, cast_shadow=False)
            n["trace"] = s.add_line_segments("/trace", np.zeros((1, 2, 3)), TRACE_COLOUR, thickness=TRACE_THICKNESS,
                                             visible=False)
            n["legs"] = s.add_line_segments("/cart_legs", np.zeros((1, 2, 3)), LEG_COLOUR, thickness=LEG_THICKNESS,
                                            visible=False)
        if resized or "forces" not in n:
            if "forces" in n:
                n["forces"].remove()
            n["forces"] = s.add_arrows("/forces", np.zeros((3, 2, 3)), FORCE_COLOUR, shaft_radius=ARROW_SHAFT * size,
                                       head_radius=ARROW_HEAD * size, head_length=ARROW_HEAD_LENGTH * size)
        if self._legs_key != legs:
            for part in self.cart_nodes + self.ghost_nodes:
                part.remove()
            self.ghost_nodes = []
            self.cart = mesh_parts(load_cart_mesh(scene.cart, kind))
            self.cart_nodes = [s.add_mesh_simple(f"/cart/part{k}", part.vertices, part.faces, color=part.colour,
                                                 flat_shading=True) for k, part in enumerate(self.cart)]
            self._legs_key = legs
        rail_colour = RAIL_COLOUR if self.figure is None else FIGURE_RAIL_COLOUR
        if tuple(np.atleast_1d(n["rails"].colors)) != rail_colour:
            n["rails"].colors = np.array(rail_colour, dtype=np.uint8)
        n["legs"].visible = False
        return resized

    def _setup_surface(self, grid: PlateGrid | ModalGrid, noun: str, resized: bool, zero: np.ndarray) -> None:
        """The body drawn as its surface: the undeformed outline, the grid mesh, its deflection-coloured
        lines and its grid lines."""
        s, n = self.scene, self.nodes
        if resized or "outline" not in n:
            n["outline"] = s.add_line_segments(f"/{noun}_outline", grid.outline(), OUTLINE_COLOUR,
                                               thickness=OUTLINE_THICKNESS)
        V, faces = grid.surface_vertices(zero), grid.surface_faces    # the grid's, or a tool's own mesh
        if "plate" not in n or len(n["plate"].vertices) != len(V):   # a new vertex count: the old faces would not fit
            if "plate" in n:
                n["plate"].remove()
            n["plate"] = s.add_mesh_simple(f"/{noun}", V, faces, color=PLATE_COLOUR, flat_shading=True,
                                           side="double", cast_shadow=False, receive_shadow=True)
        else:
            n["plate"].vertices = V
            if len(n["plate"].faces) != len(faces) or not np.array_equal(n["plate"].faces, faces):
                n["plate"].faces = faces
        if resized or "colours" not in n:
            if "colours" in n:
                n["colours"].remove()
            n["colours"] = s.add_line_segments(f"/{noun}_colours", np.zeros((1, 2, 3)), np.zeros((1, 2, 3), np.uint8),
                                               thickness=COLOUR_LINE_THICKNESS * colour_every(self.grid_n)
                                               * self._spacing(),
                                               visible=False)
        if self.draw_grid_lines and "lines" not in n:
            n["lines"] = s.add_line_segments(f"/{noun}_lines", grid.grid_lines(zero, 1.0, GRID_LINE_EVERY),
                                             GRID_LINE_COLOUR, thickness=GRID_LINE_THICKNESS)

    def _setup_figure(self, figure: TrussFigure, noun: str, zero: np.ndarray) -> None:
        """The body drawn as its figure: one line-segment node per member kind, ``/<noun>/<kind>``."""
        s, n = self.scene, self.nodes
        nodes = figure.nodes(zero)
        for group in figure.groups:
            key, points = MEMBER_PREFIX + group.name, figure.segments(group, nodes)
            if key in n and len(n[key].points) == len(points):
                n[key].points = points
                continue
            if key in n:
                n[key].remove()
            n[key] = s.add_line_segments(f"/{noun}/{group.name}", points, MEMBER_COLOUR, thickness=group.thickness)

    def remove(self) -> None:
        """Remove every node this painter made (a browser's own view goes back to the shared one)."""
        for node in list(self.nodes.values()) + list(self.cart_nodes) + list(self.ghost_nodes):
            node.remove()
        self.nodes, self.cart_nodes, self.grid, self.model, self._legs_key = {}, [], None, None, None
        self.ghost_nodes = []
        self.figure, self._body_key = None, None

    def size(self) -> float:
        """The body's larger side, m."""
        return float(max(self.grid.xs[-1], self.grid.ys[-1]))

    def _spacing(self) -> float:
        g = self.grid
        return float(max(g.xs[1] - g.xs[0], g.ys[1] - g.ys[0]))

    def _marker_vertices(self, points: np.ndarray) -> np.ndarray:
        """Vertices (3 V, 3) of the three contact markers centred on ``points`` (3, 3) in b1, m."""
        return (self.marker.vertices[None, :, :] + np.asarray(points, dtype=float)[:, None, :]).reshape(-1, 3)

    # ---- one frame ---------------------------------------------------------------------------------------
    def paint(self, frame: Frame, view: ViewSettings) -> None:
        """Draw ``frame`` (its model set up by :meth:`setup`) with ``view``; call inside ``atomic()``."""
        n, grid, model = self.nodes, self.grid, self.model
        k = float(view.exaggeration)
        r = _rounder(view.quantum)
        eta = frame.q[6:]
        V = grid.vertices(eta, k)
        self.last_vertices = V
        if self.figure is None:
            self._paint_surface(V, eta, k, view, r)
        else:
            self._paint_figure(self.figure, eta, k, view, r)
        n["rails"].points = r(grid.rail_segments(eta, k))
        feet = drawn_contact_points(frame.points[:3], material_points(model, frame.xi), k)
        fig = cart_figure(model, frame.q, frame.points, frame.rotation, feet, k)
        for handle, part in zip(self.cart_nodes, self.cart):
            handle.vertices = r(part.vertices @ fig.rotation.T + fig.position)
        if fig.legs is not None:
            n["legs"].points = r(fig.legs)
        n["legs"].visible = fig.legs is not None
        n["contacts"].vertices = r(self._marker_vertices(feet))
        show_forces = bool(view.forces) and frame.forces is not None
        if show_forces:
            n["forces"].points = r(np.stack([feet, feet + view.metres_per_newton * frame.forces], axis=1))
        n["forces"].visible = show_forces
        path = frame.trace_xy
        show_trace = bool(view.trace) and path is not None and len(path) >= 2
        if show_trace:
            pts = surface_at(V, grid.xs, grid.ys, np.asarray(path, dtype=float))
            pts[:, 2] += TRACE_LIFT
            n["trace"].points = r(np.stack([pts[:-1], pts[1:]], axis=1))
        n["trace"].visible = show_trace

    def _paint_surface(self, V: np.ndarray, eta: np.ndarray, k: float, view: ViewSettings, r) -> None:
        """The surface of this frame: the mesh (vertices V (V, 3), m), its colour lines or grid lines."""
        n, grid = self.nodes, self.grid
        S = grid.surface_vertices(eta, k, V)           # the grid's, or a tool's own mesh
        n["plate"].vertices = r(S)
        V = S if grid.lines_on_surface else V          # the lines: the grid's, or the mesh's element edges
        colour = NEUTRAL_PLATE_COLOUR if view.colours else PLATE_COLOUR
        if n["plate"].color != colour:
            n["plate"].color = colour
        if view.colours:
            w = V[:, 2] / k if k else V[:, 2]              # the simulated normal deflection, m
            every, step = view.colour_every or colour_every(self.grid_n), view.colour_step
            values = grid.grid_line_values(w, every, step).ravel()
            n["colours"].points = r(grid.grid_lines(eta, k, every, vertices=V, step=step))
            n["colours"].colors = _deflection_colours(values, view)
        n["colours"].visible = bool(view.colours)
        if "lines" in n:
            if not view.colours:
                n["lines"].points = r(grid.grid_lines(eta, k, GRID_LINE_EVERY, vertices=V))
            n["lines"].visible = not view.colours

    def _paint_figure(self, figure: TrussFigure, eta: np.ndarray, k: float, view: ViewSettings, r) -> None:
        """The body's figure of this frame: every member kind's segments, coloured by deflection or plain."""
        n = self.nodes
        nodes = figure.nodes(eta, k)
        w = figure.normal_deflection(eta) if view.colours else None     # m
        for group in figure.groups:
            handle = n[MEMBER_PREFIX + group.name]
            handle.points = r(figure.segments(group, nodes))
            if view.colours:
                handle.colors = _deflection_colours(figure.segment_values(group, w).ravel(), view)
            elif handle.colors.shape != (3,):
                handle.colors = np.array(MEMBER_COLOUR, dtype=np.uint8)

    def paint_ghost(self, pose: tuple | None, view: ViewSettings) -> None:
        """Draw the stabilised reference run's cart, translucent, at ``pose`` = ``(q, xi, points, rotation)``
        (:attr:`tricontact.app.sim_thread.Snapshot.reference_pose`), or hide it (None); inside ``atomic()``."""
        if pose is None or self.model is None:
            for handle in self.ghost_nodes:
                if handle.visible:
                    handle.visible = False
            return
        if len(self.ghost_nodes) != len(self.cart):
            for handle in self.ghost_nodes:
                handle.remove()
            self.ghost_nodes = [self.scene.add_mesh_simple(f"/ghost/part{k}", part.vertices, part.faces,
                                                           color=GHOST_COLOUR, opacity=GHOST_OPACITY,
                                                           flat_shading=True, cast_shadow=False)
                                for k, part in enumerate(self.cart)]
        q, xi, points, rotation = pose
        k = float(view.exaggeration)
        r = _rounder(view.quantum)
        feet = drawn_contact_points(points[:3], material_points(self.model, xi), k)
        fig = cart_figure(self.model, q, points, rotation, feet, k)
        for handle, part in zip(self.ghost_nodes, self.cart):
            handle.vertices = r(part.vertices @ fig.rotation.T + fig.position)
            if not handle.visible:
                handle.visible = True

    def cart_position(self, frame: Frame, exaggeration: float) -> np.ndarray:
        """Where the cart is drawn (its b2 origin), (3,) m (for a camera that follows it)."""
        feet = drawn_contact_points(frame.points[:3], material_points(self.model, frame.xi), exaggeration)
        return cart_figure(self.model, frame.q, frame.points, frame.rotation, feet, exaggeration).position


def _deflection_colours(values: np.ndarray, view: ViewSettings) -> np.ndarray:
    """Per-end colours (L, 2, 3) uint8, linear RGB, of line segments whose ends have the deflections
    ``values`` (2 L,) m, on the map of ``view`` (its limit, and its levels when set)."""
    if view.colour_levels:
        half = view.colour_levels / 2
        values = np.round(np.clip(values / view.colour_limit, -1, 1) * half) / half * view.colour_limit
    return colour_map(values, view.colour_limit, linear=True).reshape(-1, 2, 3)


def _rounder(quantum: float | None):
    """``f(array) -> array`` rounding to multiples of ``quantum`` (identity for None)."""
    if not quantum:
        return lambda a: a
    return lambda a: np.round(np.asarray(a, dtype=float) / quantum) * quantum


__all__ = ["COOL_WARM", "Frame", "ScenePainter", "ViewSettings", "colour_bar_css", "colour_map", "forces_of",
           "frame_of_sample", "surface_at"]
