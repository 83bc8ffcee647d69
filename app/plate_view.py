"""Geometry of what is drawn: the flexible body's grid, its rails, and the cart pose under exaggeration.

Pure numpy; no viser.  All positions in the body frame b1 (the plate's; with a
moving base, the base frame), in metres.

Two ways to deflect the grid, chosen by :func:`body_grid`:

* the analytic plate (a basis with ``sine_tables``,
  :meth:`tricontact.sim.bodies.basis.SimplySupportedPlate.sine_tables`): ``W = c Sx E Sy^T`` with
  ``E[i-1, k-1] = eta_ik`` -- O(nx I K + nx K ny) per frame, never a dense
  (vertices x modes) product (:class:`PlateGrid`);
* any other basis (the FE plate :class:`tricontact.sim.bodies.fe_plate.FEPlate`, the truss
  :class:`tricontact.sim.bodies.truss.CantileverTruss`, a flexible cart's
  :class:`tricontact.sim.bodies.flexible_cart.WithCartModes` around either): the basis is evaluated once
  at the grid's material points into a table (V, 3, NM), and each frame deflects the
  vertices by one (3 V, NM) @ (NM,) product, all three displacement components
  (the truss's modes are vector-valued; a component no mode moves, as x and y of an
  FE plate, is left out of the table) (:class:`ModalGrid`).

A basis read from a finite-element tool's mesh (``plate.basis = "file"`` with a ``.frd``, ``.vtu`` or
``.xdmf``: its ``surface_mesh``) is drawn as that mesh: its own nodes, its elements split into linear
triangles (a quadratic element's mid-side nodes are vertices), each node deflected by the modes the
simulation evaluates there (:class:`MeshGrid`); its grid lines and colour lines are the elements' edges
(up to :data:`MAX_EDGE_SEGMENTS`; a finer mesh keeps the regular grid's), and the rails and trace stay on
the regular grid over it.

Exaggeration k is view-only: a material point r of the reference surface z = 0
with displacement u is drawn at ``r + k u`` (for the transverse plate, z = k w).
A contact point is drawn the same way from its material point
(:func:`drawn_contact_points`), and the drawn cart is the rigid pose that best maps
its three feet onto the drawn contact points (Kabsch), so its feet stay on the
drawn surface; at k = 1 that is the simulated pose exactly.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

#: Height of the drawn rails above the drawn surface, m (keeps them from z-fighting the plate).
RAIL_LIFT = 0.03


#: Most element-edge segments drawn as a tool's mesh's lines (each frame sends them, twice with the
#: colours); a finer mesh is drawn with the regular grid's lines over its triangles.
MAX_EDGE_SEGMENTS = 6000


#: Fewest grid vertices along the shorter side of an elongated body (the truss's face is 11 times
#: longer than wide: its torsion and in-plane bending vary linearly across it).
MIN_SHORT_SIDE = 5


class _GridView:
    """What both grids share: the grid lines and the outline drawn from the vertices.

    Subclasses hold ``xs`` (nx,), ``ys`` (ny,) and ``faces`` and implement ``vertices``.
    """

    xs: np.ndarray
    ys: np.ndarray
    faces: np.ndarray

    def vertices(self, eta: np.ndarray, exaggeration: float = 1.0) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    @property
    def surface_faces(self) -> np.ndarray:
        """Triangles (F, 3) of the drawn surface mesh: the grid's ``faces`` (a tool's mesh: its own)."""
        return self.faces

    #: Whether :meth:`grid_lines` and :meth:`grid_line_values` take the surface mesh's vertices and values
    #: (:meth:`surface_vertices`; a tool's mesh drawn with its element edges) rather than the grid's.
    lines_on_surface = False

    def surface_vertices(self, eta: np.ndarray, exaggeration: float = 1.0,
                         vertices: np.ndarray | None = None) -> np.ndarray:
        """Vertices of the drawn surface mesh, m: the grid's :meth:`vertices` (``vertices`` if already
        computed this frame); a tool's mesh: its nodes (:class:`MeshGrid`)."""
        return self.vertices(eta, exaggeration) if vertices is None else vertices

    def grid_lines(self, eta: np.ndarray, exaggeration: float = 1.0, every: int = 5,
                   vertices: np.ndarray | None = None, step: int = 1) -> np.ndarray:
        """Every ``every``-th grid line in x and y on the drawn surface, (L, 2, 3) m (shows the deflection).

        ``vertices``: this frame's :meth:`vertices` if already computed (saves a second product);
        ``step``: the lines' segments join every ``step``-th vertex along them.
        """
        V = self.vertices(eta, exaggeration) if vertices is None else np.asarray(vertices)
        out = V[segment_index(len(self.xs), len(self.ys), every, step)]
        out[:, :, 2] += RAIL_LIFT / 2
        return out

    def grid_line_values(self, values: np.ndarray, every: int = 5, step: int = 1) -> np.ndarray:
        """Per-vertex ``values`` (nx ny, ...) at the ends of :meth:`grid_lines`' segments, (L, 2, ...),
        in the same order (for per-vertex colours of the lines)."""
        return np.asarray(values)[segment_index(len(self.xs), len(self.ys), every, step)]

    def outline(self) -> np.ndarray:
        """The edge of the undeformed reference surface z = 0, (4, 2, 3) m."""
        a, b = self.xs[-1], self.ys[-1]
        c = np.array([[0, 0, 0], [a, 0, 0], [a, b, 0], [0, b, 0]], dtype=float)
        return np.stack([c, np.roll(c, -1, axis=0)], axis=1)


@dataclass(frozen=True, eq=False)
class PlateGrid(_GridView):
    """A regular (nx x ny) grid over the analytic plate and the sine tables to deflect it.

    xs : (nx,) and ys : (ny,) grid lines, m.
    faces : (2 (nx-1)(ny-1), 3) triangle vertex indices (vertex ``ix * ny + iy``).
    Sx : (nx, I) and Sy : (ny, K) sine tables; index : (NMp, 2) zero-based (i-1, k-1) of each
    plate mode (the first NMp entries of eta; a flexible cart's modes follow and do not move the plate).
    amplitude : float -- the modes' normalisation c, 1/sqrt(kg).
    rail_ys : (2,) material y of the rails, m; Sy_rails : (2, K).
    """

    xs: np.ndarray
    ys: np.ndarray
    faces: np.ndarray
    Sx: np.ndarray
    Sy: np.ndarray
    index: np.ndarray
    amplitude: float
    rail_ys: np.ndarray
    Sy_rails: np.ndarray

    def deflection(self, eta: np.ndarray) -> np.ndarray:
        """Plate deflection w on the grid, (nx, ny) m, for modal amplitudes eta (NM,) sqrt(kg) m."""
        return self.amplitude * (self.Sx @ self._amplitudes(eta)) @ self.Sy.T

    def vertices(self, eta: np.ndarray, exaggeration: float = 1.0) -> np.ndarray:
        """Drawn vertices (nx ny, 3), m: the grid with z = exaggeration x deflection."""
        nx, ny = len(self.xs), len(self.ys)
        out = np.empty((nx, ny, 3))
        out[:, :, 0] = self.xs[:, None]
        out[:, :, 1] = self.ys[None, :]
        out[:, :, 2] = exaggeration * self.deflection(eta)
        return out.reshape(-1, 3)

    def rail_segments(self, eta: np.ndarray, exaggeration: float = 1.0) -> np.ndarray:
        """The two rails as line segments on the drawn surface, (2 (nx-1), 2, 3) m."""
        w = exaggeration * self.amplitude * (self.Sx @ self._amplitudes(eta)) @ self.Sy_rails.T  # (nx, 2)
        segs = []
        for r, y in enumerate(self.rail_ys):
            pts = np.column_stack([self.xs, np.full_like(self.xs, y), w[:, r] + RAIL_LIFT])
            segs.append(np.stack([pts[:-1], pts[1:]], axis=1))
        return np.concatenate(segs)

    def _amplitudes(self, eta: np.ndarray) -> np.ndarray:
        """The (I, K) table E of the plate's modes: the first NMp entries of eta (plate modes first)."""
        E = np.zeros((self.Sx.shape[1], self.Sy.shape[1]))
        E[self.index[:, 0], self.index[:, 1]] = eta[:len(self.index)]
        return E


@dataclass(frozen=True, eq=False)
class ModalGrid(_GridView):
    """A regular (nx x ny) grid over any basis, deflected through a table of its mode shapes.

    xs, ys, faces : as :class:`PlateGrid`.
    reference : (V, 3) undeformed vertices (x, y, 0), m, V = nx ny (vertex ``ix * ny + iy``).
    components : (C,) the displacement components (0, 1, 2 = x, y, z of b1) some mode moves
        anywhere on the grid: all three for the truss, z alone for an FE plate.
    table : (C V, NM) mode displacements at the vertices, row ``C v + j`` the component
        ``components[j]`` of vertex v, m per modal unit (``basis.evaluate(...).u`` reshaped).
    rail_reference : (2 nx, 3) and rail_table (2 nx C, NM): the same along the two rails.
    """

    xs: np.ndarray
    ys: np.ndarray
    faces: np.ndarray
    reference: np.ndarray
    components: np.ndarray
    table: np.ndarray
    rail_reference: np.ndarray
    rail_table: np.ndarray

    def _deflect(self, reference: np.ndarray, table: np.ndarray, eta: np.ndarray, k: float) -> np.ndarray:
        return deflect(reference, self.components, table, eta, k)

    def vertices(self, eta: np.ndarray, exaggeration: float = 1.0) -> np.ndarray:
        """Drawn vertices (V, 3), m: ``reference + exaggeration x u`` with u = table @ eta."""
        return self._deflect(self.reference, self.table, eta, exaggeration)

    def rail_segments(self, eta: np.ndarray, exaggeration: float = 1.0) -> np.ndarray:
        """The two rails as line segments on the drawn surface, (2 (nx-1), 2, 3) m."""
        pts = self._deflect(self.rail_reference, self.rail_table, eta, exaggeration)
        pts[:, 2] += RAIL_LIFT
        nx = len(self.xs)
        return np.concatenate([np.stack([r[:-1], r[1:]], axis=1) for r in (pts[:nx], pts[nx:])])


@dataclass(frozen=True, eq=False)
class MeshGrid(ModalGrid):
    """A :class:`ModalGrid` whose surface is drawn as a finite-element tool's own mesh.

    mesh_reference : (M, 3) the mesh's nodes (x, y, 0), m.
    mesh_faces : (T, 3) uint32 its elements as linear triangles on those nodes
        (:func:`tricontact.sim.bodies.mesh_files.linear_triangles`).
    mesh_table : (C M, NM) the modes' displacements at the nodes, as ``table`` (the basis evaluated
        there: the field the contact points move on).
    mesh_edges : (S, 2) node pairs of the elements' edges drawn as the lines, or None (more than
        :data:`MAX_EDGE_SEGMENTS`: the grid's lines).
    The grid (``xs``, ``ys``, ``table``) carries the rails and the trace (and the lines without ``mesh_edges``).
    """

    mesh_reference: np.ndarray = None
    mesh_faces: np.ndarray = None
    mesh_table: np.ndarray = None
    mesh_edges: np.ndarray | None = None

    @property
    def lines_on_surface(self) -> bool:
        return self.mesh_edges is not None

    def grid_lines(self, eta: np.ndarray, exaggeration: float = 1.0, every: int = 5,
                   vertices: np.ndarray | None = None, step: int = 1) -> np.ndarray:
        """The elements' edges on the drawn mesh, (S, 2, 3) m (``vertices``: this frame's
        :meth:`surface_vertices`; ``every`` and ``step`` unused); without ``mesh_edges`` the grid's lines
        (``vertices`` then the grid's)."""
        if self.mesh_edges is None:
            return super().grid_lines(eta, exaggeration, every, vertices, step)
        V = self.surface_vertices(eta, exaggeration) if vertices is None else np.asarray(vertices)
        out = V[self.mesh_edges]
        out[:, :, 2] += RAIL_LIFT / 2
        return out

    def grid_line_values(self, values: np.ndarray, every: int = 5, step: int = 1) -> np.ndarray:
        """Per-node ``values`` (M, ...) at the ends of :meth:`grid_lines`' segments, (S, 2, ...) (without
        ``mesh_edges``: per grid vertex, as the grid's)."""
        if self.mesh_edges is None:
            return super().grid_line_values(values, every, step)
        return np.asarray(values)[self.mesh_edges]

    @property
    def surface_faces(self) -> np.ndarray:
        return self.mesh_faces

    def surface_vertices(self, eta: np.ndarray, exaggeration: float = 1.0,
                         vertices: np.ndarray | None = None) -> np.ndarray:
        """The mesh's nodes deflected, (M, 3) m: ``mesh_reference + exaggeration x u``."""
        return deflect(self.mesh_reference, self.components, self.mesh_table, eta, exaggeration)


def deflect(reference: np.ndarray, components: np.ndarray, table: np.ndarray, eta: np.ndarray,
            exaggeration: float) -> np.ndarray:
    """Drawn points (P, 3), m: ``reference`` (P, 3) moved by ``exaggeration`` x the displacement
    ``table @ eta`` of their ``components`` (C,) (table (C P, NM), row ``C p + j`` the component
    ``components[j]`` of point p, m per modal unit; eta (NM,) modal amplitudes)."""
    out = reference.copy()
    out[:, components] += exaggeration * (table @ eta).reshape(len(reference), -1)
    return out


@functools.lru_cache(maxsize=32)
def segment_index(nx: int, ny: int, every: int, step: int) -> np.ndarray:
    """Vertex indices (L, 2) of the segments along every ``every``-th grid line x = const, then
    y = const, joining every ``step``-th vertex (and the last) along each line (vertex ``ix * ny + iy``).
    Made once per grid shape: a frame's lines are then one gather from its vertices."""
    iy = np.unique(np.r_[np.arange(0, ny, step), ny - 1])
    ix = np.unique(np.r_[np.arange(0, nx, step), nx - 1])
    lines = [np.arange(0, nx, every)[:, None] * ny + iy[None, :],          # lines x = const, (Lx, m)
             ix[None, :] * ny + np.arange(0, ny, every)[:, None]]          # lines y = const, (Ly, m)
    segs = [np.stack([L[:, :-1], L[:, 1:]], axis=2).reshape(-1, 2) for L in lines]
    out = np.concatenate(segs)
    out.setflags(write=False)
    return out


def grid_shape(n: int, length_x: float, length_y: float) -> tuple[int, int]:
    """Vertices per side (nx, ny): ``n`` along the longer side, the shorter in proportion
    (at least :data:`MIN_SHORT_SIDE`, at most ``n``); a square gets (n, n)."""
    if n < 2:
        raise ValueError(f"grid resolution n = {n} must be >= 2")
    short = lambda ratio: int(min(n, max(MIN_SHORT_SIDE, round(n * ratio))))
    if length_x >= length_y:
        return n, short(length_y / length_x)
    return short(length_x / length_y), n


def body_grid(basis, n: int, rail_ys: tuple[float, float]) -> PlateGrid | ModalGrid:
    """The grid of a basis: sine tables when it has them (the analytic plate, alone or with a
    flexible cart's modes), else the general mode table (:class:`ModalGrid`)."""
    if hasattr(basis, "sine_tables"):
        return plate_grid(basis, n, rail_ys)
    if getattr(basis, "surface_mesh", None) is not None:
        return mesh_grid(basis, n, rail_ys)
    return modal_grid(basis, n, rail_ys)


def plate_grid(basis, n: int, rail_ys: tuple[float, float]) -> PlateGrid:
    """A grid (:func:`grid_shape`) over a plate basis with ``length_x``, ``length_y``, ``amplitude``
    and ``sine_tables``."""
    nx, ny = grid_shape(n, basis.length_x, basis.length_y)
    xs = np.linspace(0.0, basis.length_x, nx)
    ys = np.linspace(0.0, basis.length_y, ny)
    Sx, Sy, index = basis.sine_tables(xs, ys)
    _, Sy_rails, _ = basis.sine_tables(xs[:1], np.asarray(rail_ys, dtype=float))
    return PlateGrid(xs, ys, grid_faces(nx, ny), Sx, Sy, np.asarray(index), float(basis.amplitude),
                     np.asarray(rail_ys, dtype=float), Sy_rails)


def modal_grid(basis, n: int, rail_ys: tuple[float, float]) -> ModalGrid:
    """A grid (:func:`grid_shape`) over any :class:`~tricontact.sim.bodies.basis.ModalBasis`, its mode table
    evaluated once (``basis.evaluate`` at the V vertices and along the rails)."""
    nx, ny = grid_shape(n, basis.length_x, basis.length_y)
    xs = np.linspace(0.0, basis.length_x, nx)
    ys = np.linspace(0.0, basis.length_y, ny)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    reference = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    u = basis.evaluate(X.ravel(), Y.ravel()).u                           # (V, 3, NM)
    rx = np.concatenate([xs, xs])
    ry = np.repeat(np.asarray(rail_ys, dtype=float), nx)
    rail_reference = np.column_stack([rx, ry, np.zeros(rx.size)])
    ur = basis.evaluate(rx, ry).u
    moved = np.any(u != 0.0, axis=(0, 2)) | np.any(ur != 0.0, axis=(0, 2))
    comps = np.flatnonzero(moved) if moved.any() else np.array([2])
    tables = [np.ascontiguousarray(a[:, comps, :].reshape(-1, a.shape[2])) for a in (u, ur)]
    return ModalGrid(xs, ys, grid_faces(nx, ny), reference, comps, tables[0], rail_reference, tables[1])


def mesh_grid(basis, n: int, rail_ys: tuple[float, float]) -> MeshGrid:
    """:func:`modal_grid` over a basis read from a tool's mesh, with that mesh (``basis.surface_mesh``:
    nodes (M, 2) m, triangles (T, 3), edges (S, 2)) as the drawn surface and its lines, its nodes deflected
    by ``basis.evaluate``."""
    grid = modal_grid(basis, n, rail_ys)
    nodes, triangles, edges = basis.surface_mesh
    nodes = np.asarray(nodes, dtype=float)
    reference = np.column_stack([nodes, np.zeros(len(nodes))])
    u = basis.evaluate(nodes[:, 0], nodes[:, 1]).u                     # (M, 3, NM)
    table = np.ascontiguousarray(u[:, grid.components, :].reshape(-1, u.shape[2]))
    return MeshGrid(grid.xs, grid.ys, grid.faces, grid.reference, grid.components, grid.table,
                    grid.rail_reference, grid.rail_table, reference,
                    np.ascontiguousarray(triangles, dtype=np.uint32), table,
                    np.asarray(edges, dtype=np.intp) if len(edges) <= MAX_EDGE_SEGMENTS else None)


def grid_faces(nx: int, ny: int) -> np.ndarray:
    """Two triangles per grid cell, counter-clockwise seen from +z, (2 (nx-1)(ny-1), 3)."""
    ix, iy = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    v00 = (ix * ny + iy).ravel()
    v10, v01, v11 = v00 + ny, v00 + 1, v00 + ny + 1
    return np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)]).astype(np.uint32)


def drawn_points(points: np.ndarray, exaggeration: float) -> np.ndarray:
    """Drawn positions of points on a transverse plate's surface: z scaled by the exaggeration, (P, 3) m."""
    out = np.array(points, dtype=float)
    out[:, 2] *= exaggeration
    return out


def drawn_contact_points(points: np.ndarray, material: np.ndarray, exaggeration: float) -> np.ndarray:
    """Drawn positions of the contact points on any body's surface, (3, 3) m.

    points : (3, 3) A, B, C in b1 (on the deformed surface), m; material : (3, 2) their
    material (x, y) (:func:`tricontact.sim.contact.constraints.material_points`), m.  A point r + u is drawn at
    r + k u, as the grid's vertices are; for the transverse plate that is
    :func:`drawn_points` up to k times the constraint residual.
    """
    r = np.zeros((len(material), 3))
    r[:, :2] = material
    return r + exaggeration * (np.asarray(points, dtype=float) - r)


def exaggerated_cart_pose(legs: np.ndarray, feet: np.ndarray, rotation: np.ndarray, centre: np.ndarray,
                          exaggeration: float, drawn_feet: np.ndarray | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Rigid pose of the drawn cart: rotation (3, 3) and position (3,) of its frame b2 in b1.

    legs : (3, 3) feet A2, B2, C2 in the cart frame (origin at the undeformed mass centre), m.
    feet : (3, 3) simulated feet in b1, m; rotation, centre: the simulated pose.
    drawn_feet : (3, 3) where the feet are drawn, m (default :func:`drawn_points` of ``feet``).
    At exaggeration 1 the simulated pose is returned; otherwise the least-squares
    rigid map of ``legs`` onto the drawn feet (Kabsch).
    """
    if exaggeration == 1.0:
        return np.asarray(rotation, dtype=float), np.asarray(centre, dtype=float)
    target = drawn_points(feet, exaggeration) if drawn_feet is None else np.asarray(drawn_feet, dtype=float)
    return rigid_fit(legs, target)


def rigid_fit(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The least-squares rigid map ``x -> R x + t`` of points ``source`` (K, 3) onto ``target`` (K, 3)
    (Kabsch: the SVD of the centred cross-covariance, a proper rotation): ``(R (3, 3), t (3,))``."""
    source, target = np.asarray(source, dtype=float), np.asarray(target, dtype=float)
    lc, tc = source.mean(axis=0), target.mean(axis=0)
    H = (source - lc).T @ (target - tc)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return R, tc - R @ lc
