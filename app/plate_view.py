"""Geometry of what is drawn: the plate grid, its rails, and the cart pose under exaggeration.

Pure numpy; no viser.  All positions in the plate frame b1 (= the inertial frame;
z is the plate normal), in metres.

The plate deflection on the grid comes from the separable sine tables of the
analytic plate basis (:meth:`sim.basis.SimplySupportedPlate.sine_tables`):
``W = c Sx E Sy^T`` with ``E[i-1, k-1] = eta_ik`` -- O(nx I K + nx K ny) per frame,
never a dense (vertices x modes) product.

Exaggeration k is view-only: the drawn surface is ``z = k w(x, y)``.  The modes
are transverse, so a contact point at material (x, y) sits at (x, y, w): its
drawn position is (x, y, k w).  The drawn cart is the rigid pose that best maps
its three feet onto the drawn contact points (Kabsch), so its feet stay on the
drawn plate; at k = 1 that is the simulated pose exactly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Height of the drawn rails above the drawn surface, m (keeps them from z-fighting the plate).
RAIL_LIFT = 0.03


@dataclass(frozen=True, eq=False)
class PlateGrid:
    """A regular (n x n) grid over the plate and the tables to deflect it.

    xs : (nx,) and ys : (ny,) grid lines, m.
    faces : (2 (nx-1)(ny-1), 3) triangle vertex indices (vertex ``ix * ny + iy``).
    Sx : (nx, I) and Sy : (ny, K) sine tables; index : (NM, 2) zero-based (i-1, k-1) of each mode.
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

    def grid_lines(self, eta: np.ndarray, exaggeration: float = 1.0, every: int = 5) -> np.ndarray:
        """Every ``every``-th grid line in x and y on the drawn surface, (L, 2, 3) m (shows the deflection)."""
        nx, ny = len(self.xs), len(self.ys)
        V = self.vertices(eta, exaggeration).reshape(nx, ny, 3)
        V[:, :, 2] += RAIL_LIFT / 2
        along_y = V[::every]                 # lines x = const, (Lx, ny, 3)
        along_x = V[:, ::every].transpose(1, 0, 2)
        segs = [np.stack([L[:, :-1], L[:, 1:]], axis=2).reshape(-1, 2, 3) for L in (along_y, along_x)]
        return np.concatenate(segs)

    def outline(self) -> np.ndarray:
        """The undeformed plate edge (simply supported, w = 0), (4, 2, 3) m."""
        a, b = self.xs[-1], self.ys[-1]
        c = np.array([[0, 0, 0], [a, 0, 0], [a, b, 0], [0, b, 0]], dtype=float)
        return np.stack([c, np.roll(c, -1, axis=0)], axis=1)

    def _amplitudes(self, eta: np.ndarray) -> np.ndarray:
        E = np.zeros((self.Sx.shape[1], self.Sy.shape[1]))
        E[self.index[:, 0], self.index[:, 1]] = eta
        return E


def plate_grid(basis, n: int, rail_ys: tuple[float, float]) -> PlateGrid:
    """An (n x n) grid over a plate basis with ``length_x``, ``length_y``, ``amplitude`` and ``sine_tables``."""
    if n < 2:
        raise ValueError(f"grid resolution n = {n} must be >= 2")
    xs = np.linspace(0.0, basis.length_x, n)
    ys = np.linspace(0.0, basis.length_y, n)
    Sx, Sy, index = basis.sine_tables(xs, ys)
    _, Sy_rails, _ = basis.sine_tables(xs[:1], np.asarray(rail_ys, dtype=float))
    return PlateGrid(xs, ys, grid_faces(n, n), Sx, Sy, np.asarray(index), float(basis.amplitude),
                     np.asarray(rail_ys, dtype=float), Sy_rails)


def grid_faces(nx: int, ny: int) -> np.ndarray:
    """Two triangles per grid cell, counter-clockwise seen from +z, (2 (nx-1)(ny-1), 3)."""
    ix, iy = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    v00 = (ix * ny + iy).ravel()
    v10, v01, v11 = v00 + ny, v00 + 1, v00 + ny + 1
    return np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)]).astype(np.uint32)


def drawn_points(points: np.ndarray, exaggeration: float) -> np.ndarray:
    """Drawn positions of points on the plate surface: z scaled by the exaggeration, (P, 3) m."""
    out = np.array(points, dtype=float)
    out[:, 2] *= exaggeration
    return out


def exaggerated_cart_pose(legs: np.ndarray, feet: np.ndarray, rotation: np.ndarray, centre: np.ndarray,
                          exaggeration: float) -> tuple[np.ndarray, np.ndarray]:
    """Rigid pose of the drawn cart: rotation (3, 3) and position (3,) of its frame b2 in b1.

    legs : (3, 3) feet A2, B2, C2 in the cart frame (mass centre at the origin), m.
    feet : (3, 3) simulated feet in b1, m; rotation, centre: the simulated pose.
    At exaggeration 1 the simulated pose is returned; otherwise the least-squares
    rigid map of ``legs`` onto the drawn feet (Kabsch).
    """
    if exaggeration == 1.0:
        return np.asarray(rotation, dtype=float), np.asarray(centre, dtype=float)
    target = drawn_points(feet, exaggeration)
    lc, tc = legs.mean(axis=0), target.mean(axis=0)
    H = (legs - lc).T @ (target - tc)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return R, tc - R @ lc


def matrix_to_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a proper rotation matrix (Shepperd's method), (4,)."""
    m = np.asarray(R, dtype=float)
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return q / np.linalg.norm(q) * (1.0 if q[0] >= 0 else -1.0)
