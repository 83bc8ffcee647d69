"""Plate modes from a finite-element tool's shell mesh, resampled onto the nodal Hermite grid (paper Sec. VI, Eq. 20).

The paper takes the modes from an FE model and interpolates displacements and slopes between its
nodes.  A tool's shell mesh (:mod:`tricontact.sim.bodies.mesh_files`: CalculiX ``.frd``, or the neutral
meshio format) is unstructured and its elements are C0: the transverse displacement ``w`` is
continuous across element edges, its slopes jump there.  The contact kinematics need ``w``, its
slopes and its second derivatives at any material point, and the compiled step evaluates one kind of
nodal modes, the Bogner-Fox-Schmit (BFS) grid of :class:`tricontact.sim.bodies.fe_plate.NodalPlateModes`.
So a mesh's modes are resampled onto such a grid once, and the result is a ``NodalPlateModes`` that
the model, the fast core and the canonical signs take as they take an ``.npz`` of nodal modes.

Checks (:func:`check_shell`), each refusing the file in one line with
:class:`~tricontact.sim.core.errors.InputError` (parameter ``plate.mode_file``):

1. finite nodes, displacements and frequencies; frequencies >= 0;
2. the reference surface is plane and is the plate's plane: every node within
   :data:`PLANE_TOLERANCE` of one z = const (that plane becomes z = 0);
3. the mesh spans the plate: its extent is ``0..a x 0..b`` and its area ``a b`` (no hole), both to
   :data:`SPAN_TOLERANCE`; a factor of 1000 is named as a mm/m mix-up;
4. unit modal mass, as CalculiX normalises: ``G_ik = int rho h u_i . u_k dA`` over the mesh with the
   elements' own shape functions (consistent mass, all three components) -- or, where closer to I, by
   the reduced 2 x 2 Gauss rule (CalculiX's S8R) or with the row-sum lumped mass (CalculiX's S4) -- has
   ``max |G - I| <= MASS_TOLERANCE``; modal masses all off by one factor are named as a mass-unit or
   material mismatch with the scene's ``plate.density`` and ``plate.thickness``;
5. the frequencies' unit: the highest mode's frequency within a factor :data:`FREQUENCY_UNIT_FACTOR`
   of Weyl's law for a plate of the scene's material, ``Omega_N ~ 4 pi N sqrt(D/(rho h)) / A``
   (the count of a plate's modes below Omega, whatever its edges), which catches Hz given as rad/s;
Transverse or not (at the scene): a flat plate's bending modes have no in-plane displacement of the
mid-surface in linear theory, so where the in-plane share of every kept mode's modal mass is below
:data:`IN_PLANE_NEGLIGIBLE` the modes are transverse, ``u = w e3``, and only ``w`` is kept.  Otherwise
(a reference surface off the mid-surface, a deck with in-plane flexibility, membrane modes) all three
components are kept, ``u_x`` and ``u_y`` resampled as ``w`` is, and the feet find their material points
on the moving face (:class:`tricontact.sim.bodies.fe_plate.NodalPlateModes` with in-plane DOFs).

Resampling (:func:`resample`): the L2 (mass-weighted least-squares) projection of each mode's ``w``
(and of ``u_x``, ``u_y``), as the elements interpolate it, onto the BFS space of a uniform ``nx x ny`` grid: ``M c = int rho h
N^T w_FE dA`` with the BFS consistent mass M, the right side by 4 x 4 Gauss points in each grid cell,
where the mesh's elements are located and evaluated.  The BFS interpolant is C1: where the FE slopes
jump at an element edge, the projection takes the least-squares compromise between the two sides
(its slope there is neither side's but lies between them, to the projection's O(h^3) accuracy for
smooth modes).  The projected modes are then made exactly mass-orthonormal under M by the symmetric
(Lowdin) correction ``c (c^T M c)^(-1/2)`` (:func:`orthonormal`; ``c^T M c`` summed over the kept
components), the smallest change that does so.  The grid has the mesh's
node spacing by default (``sqrt(a b / n)``).  The errors against the element interpolation (values
and slopes, at the mesh's own Gauss points) go into the basis's ``import_report``.

The resampled table is cached (:func:`cache_dir`) under the SHA-256 of the file (and of an XDMF's
``.h5`` beside it), the grid, the material and :data:`CACHE_VERSION`, so a second import reads one
``.npz``.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from ..core.errors import InputError
from .fe_plate import NodalPlateModes, shape_functions
from .mesh_files import ShellModes, element_edges, linear_triangles, read_shell_modes

__all__ = ["MeshField", "check_shell", "resample", "orthonormal", "load_mesh_modes", "default_grid", "cache_dir",
           "CANONICAL_RTOL"]

#: Largest distance of a node from the mesh's plane, relative to the plate's larger side.
PLANE_TOLERANCE = 1e-6
#: Largest mismatch of the mesh's extent (relative to the plate's side) and area (relative to a b).
SPAN_TOLERANCE = 1e-6
#: Largest ``|G - I|`` of the file's modes under the mesh's consistent mass: the .frd's 6-digit
#: displacements, the shell's rotary inertia (h^2/12 |grad w|^2) and a tool's own mass matrix
#: (lumped, or the expanded bricks') all lie below it; a wrong unit or material lies far above.
MASS_TOLERANCE = 5e-3
#: In-plane share of a mode's modal mass below which the modes are taken as transverse (``u = w e3``): their
#: in-plane displacement is then below 1e-6 of the transverse one (1e-7 m at the paper's 0.3 m deflections, under
#: the 1e-6 m the fast core is run to), while a flat plate's bending modes carry ~1e-26 (the reader's rounding).
IN_PLANE_NEGLIGIBLE = 1e-12
#: The cached table's keys of the modes with all three components (``mode_dofs`` + FULL, ...).
FULL = "_3d"
#: How far the highest frequency may lie from Weyl's law before its unit is doubted (a factor 2 pi
#: separates Hz from rad/s; a plate's N-th mode lies within ~1.6 of Weyl's estimate once N >= 4).
FREQUENCY_UNIT_FACTOR = 4.0
#: Fewest Hermite cells per side of the resampling grid.
GRID_MIN_CELLS = 8
#: Most Hermite cells per side of the resampling grid.
GRID_MAX_CELLS = 200
#: Nearest element centres tried for each point located in the mesh.
LOCATE_CANDIDATES = 8
#: Newton steps of an element's inverse map (exact in one for straight-edged linear elements).
LOCATE_ITERATIONS = 8
#: Slack of the inside test in natural coordinates (a point on an edge belongs to both elements).
INSIDE_TOLERANCE = 1e-9
#: Relative precision of a file's modes in the canonical rules (:func:`tricontact.sim.bodies.fe_plate.canonical_modes`):
#: a shell solver splits a square plate's degenerate pairs by ~5e-5 and leaves ~1e-5 of a normalised mode's
#: integral on an antisymmetric mode.
CANONICAL_RTOL = 1e-4
#: Version of the cached table's layout and of the resampling; a change invalidates the cache.
CACHE_VERSION = 6

_G4, _W4 = np.polynomial.legendre.leggauss(4)
_G4, _W4 = 0.5 * (_G4 + 1.0), 0.5 * _W4                       # on [0, 1]
_G3, _W3 = np.polynomial.legendre.leggauss(3)                  # on [-1, 1]
_QUAD_R = np.array([(a, b) for a in _G3 for b in _G3])
_QUAD_W = np.array([wa * wb for wa in _W3 for wb in _W3])
_G2 = np.array([-1.0, 1.0]) / np.sqrt(3.0)                       # 2 x 2 Gauss: the reduced rule of C3D20R's mass
_QUAD2_R = np.array([(a, b) for a in _G2 for b in _G2])
_QUAD2_W = np.ones(4)
# Strang-Fix / Dunavant 6-point rule, degree 4, on the triangle (0,0), (1,0), (0,1) (weights sum to 1/2).
_A, _B = 0.445948490915965, 0.091576213509771
_TRI_R = np.array([(_A, _A), (1 - 2 * _A, _A), (_A, 1 - 2 * _A), (_B, _B), (1 - 2 * _B, _B), (_B, 1 - 2 * _B)])
_TRI_W = 0.5 * np.array([0.223381589678011] * 3 + [0.109951743655322] * 3)
_CORNERS = np.array([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])
_MIDS = np.array([(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)])


def shell_shape(kind: str, r: np.ndarray):
    """Shape functions of a shell element at natural points ``r`` (m, 2): N (m, k) and dN/dr (m, 2, k).

    Triangles on (0,0), (1,0), (0,1) (``tri3``, ``tri6`` with mid-sides 1-2, 2-3, 3-1); quadrilaterals
    on [-1, 1]^2 (``quad4`` bilinear, ``quad8`` serendipity with mid-sides 1-2, 2-3, 3-4, 4-1).
    """
    r = np.atleast_2d(r)
    p, q = r[:, 0], r[:, 1]
    if kind in ("tri3", "tri6"):
        L = np.stack([1.0 - p - q, p, q], axis=1)
        dL = np.array([[-1.0, 1.0, 0.0], [-1.0, 0.0, 1.0]])          # dL_i / d(p, q)
        if kind == "tri3":
            return L, np.broadcast_to(dL, (r.shape[0], 2, 3)).copy()
        N = np.empty((r.shape[0], 6))
        dN = np.empty((r.shape[0], 2, 6))
        N[:, :3] = L * (2.0 * L - 1.0)
        dN[:, :, :3] = (4.0 * L - 1.0)[:, None, :] * dL[None]
        for c, (i, j) in enumerate(((0, 1), (1, 2), (2, 0))):
            N[:, 3 + c] = 4.0 * L[:, i] * L[:, j]
            dN[:, :, 3 + c] = 4.0 * (L[:, i, None] * dL[None, :, j] + L[:, j, None] * dL[None, :, i])
        return N, dN
    xi, eta = p[:, None], q[:, None]
    ci, ce = _CORNERS[:, 0], _CORNERS[:, 1]
    if kind == "quad4":
        N = 0.25 * (1 + xi * ci) * (1 + eta * ce)
        dN = np.stack([0.25 * ci * (1 + eta * ce), 0.25 * ce * (1 + xi * ci)], axis=1)
        return N, dN
    Nc = 0.25 * (1 + xi * ci) * (1 + eta * ce) * (xi * ci + eta * ce - 1)
    dNc = np.stack([0.25 * ci * (1 + eta * ce) * (2 * xi * ci + eta * ce),
                    0.25 * ce * (1 + xi * ci) * (xi * ci + 2 * eta * ce)], axis=1)
    mi, me = _MIDS[:, 0], _MIDS[:, 1]
    on_x = mi == 0.0                                                  # mid-sides of the edges along xi
    Nm = np.where(on_x, 0.5 * (1 - xi**2) * (1 + eta * me), 0.5 * (1 + xi * mi) * (1 - eta**2))
    dNm = np.stack([np.where(on_x, -xi * (1 + eta * me), 0.5 * mi * (1 - eta**2)),
                    np.where(on_x, 0.5 * me * (1 - xi**2), -eta * (1 + xi * mi))], axis=1)
    return np.hstack([Nc, Nm]), np.concatenate([dNc, dNm], axis=2)


def _rule(kind, reduced=False):
    if kind.startswith("tri"):
        return _TRI_R, _TRI_W
    return (_QUAD2_R, _QUAD2_W) if reduced else (_QUAD_R, _QUAD_W)


class MeshField:
    """The elements of a plane shell mesh: point location, interpolation and quadrature.

    Parameters
    ----------
    shell : ShellModes
        The mesh (its z is ignored here: :func:`check_shell` has checked that it is plane).
    """

    def __init__(self, shell: ShellModes):
        self.shell = shell
        self.xy = shell.nodes[:, :2]
        self.blocks, centres, start = [], [], 0
        for kind, conn in shell.blocks:
            X = self.xy[conn]                                           # (E, k, 2)
            self.blocks.append((kind, conn, X, start))
            centres.append(X.mean(axis=1))
            start += conn.shape[0]
        self.n_elements = start
        self.tree = cKDTree(np.concatenate(centres))

    def _invert(self, kind, X, pts):
        """Natural coordinates (m, 2) of points ``pts`` (m, 2) in elements ``X`` (m, k, 2), and inside flags."""
        r = np.full((pts.shape[0], 2), 1.0 / 3.0 if kind.startswith("tri") else 0.0)
        for _ in range(LOCATE_ITERATIONS):
            N, dN = shell_shape(kind, r)
            x = np.einsum("mk,mkd->md", N, X)
            J = np.einsum("mak,mkd->mda", dN, X)                         # dx_d / dr_a
            r = r + np.linalg.solve(J, (pts - x)[:, :, None])[:, :, 0]
        t = INSIDE_TOLERANCE
        if kind.startswith("tri"):
            inside = (r[:, 0] >= -t) & (r[:, 1] >= -t) & (r.sum(axis=1) <= 1.0 + t)
        else:
            inside = np.all(np.abs(r) <= 1.0 + t, axis=1)
        return r, inside & np.all(np.isfinite(r), axis=1)

    def locate(self, pts):
        """Block, element and natural coordinates of points ``pts`` (P, 2) in m; the rows not found.

        The :data:`LOCATE_CANDIDATES` nearest element centres are tried first, then, for the points still
        not found (long, thin elements), four times as many.
        """
        P = pts.shape[0]
        blk = np.full(P, -1, dtype=np.int64)
        elem = np.zeros(P, dtype=np.int64)
        nat = np.zeros((P, 2))
        todo, tried = np.arange(P), 0
        for k in (LOCATE_CANDIDATES, 4 * LOCATE_CANDIDATES):
            k = min(k, self.n_elements)
            if not todo.size or k <= tried:
                break
            cand = self.tree.query(pts[todo], k=k)[1].reshape(todo.size, k)
            rows_all = todo
            for j in range(tried, k):
                live = blk[rows_all] < 0
                g, rows_j = cand[live, j], rows_all[live]
                for b, (kind, conn, X, start) in enumerate(self.blocks):
                    sel = (g >= start) & (g < start + conn.shape[0])
                    if not sel.any():
                        continue
                    rows, e = rows_j[sel], g[sel] - start
                    try:
                        r, ok = self._invert(kind, X[e], pts[rows])
                    except np.linalg.LinAlgError:
                        raise InputError("plate.mode_file", self.shell.source,
                                         f"has a degenerate {kind} element (zero area) near "
                                         f"({pts[rows[0], 0]:.6g}, {pts[rows[0], 1]:.6g}) m") from None
                    blk[rows[ok]], elem[rows[ok]], nat[rows[ok]] = b, e[ok], r[ok]
                if not np.any(blk[rows_all] < 0):
                    break
            todo, tried = todo[blk[todo] < 0], k
        return blk, elem, nat, todo

    def interpolation_matrices(self, pts):
        """Sparse (P, n) matrices of the element interpolation at ``pts`` (P, 2): value, d/dx, d/dy.

        Raises InputError naming the first point outside the mesh.
        """
        blk, elem, nat, missing = self.locate(pts)
        if missing.size:
            x, y = pts[missing[0]]
            raise InputError("plate.mode_file", self.shell.source,
                             f"its mesh does not cover the plate at ({x:.6g}, {y:.6g}) m (a hole or a gap)")
        rows, cols, vals = [], [], [[], [], []]
        for b, (kind, conn, X, _) in enumerate(self.blocks):
            r = np.flatnonzero(blk == b)
            if not r.size:
                continue
            e = elem[r]
            N, dN = shell_shape(kind, nat[r])
            J = np.einsum("mak,mkd->mda", dN, X[e])
            dNx = np.einsum("mak,mad->mdk", dN, np.linalg.inv(J))          # dN/dx_d (J[d, a] = dx_d/dr_a)
            rows.append(np.repeat(r, conn.shape[1]))
            cols.append(conn[e].ravel())
            for v, a in zip(vals, (N, dNx[:, 0], dNx[:, 1])):
                v.append(a.ravel())
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        shape = (pts.shape[0], self.xy.shape[0])
        return tuple(sp.csr_matrix((np.concatenate(v), (rows, cols)), shape=shape) for v in vals)

    def interpolate(self, pts, values):
        """Element interpolation of nodal ``values`` (n, NM) at ``pts`` (P, 2): value (P, NM), gradient (P, 2, NM)."""
        P, Dx, Dy = self.interpolation_matrices(pts)
        return P @ values, np.stack([Dx @ values, Dy @ values], axis=1)

    def gauss_points(self, reduced=False):
        """The mesh's quadrature, per block ``(kind, conn, N (q, k), points (Q, 2) m, weights (Q,) m^2)``
        (weights |det J| w); 3 x 3 Gauss points on quadrilaterals, 2 x 2 if ``reduced``, 6 on triangles."""
        out = []
        for kind, conn, X, _ in self.blocks:
            r, w = _rule(kind, reduced)
            N, dN = shell_shape(kind, r)
            J = np.einsum("qak,ekd->eqda", dN, X)
            det = np.abs(np.linalg.det(J))                                  # (E, q)
            pts = np.einsum("qk,ekd->eqd", N, X)
            out.append((kind, conn, N, pts.reshape(-1, 2), (det * w).reshape(-1)))
        return out


def _bad(shell, reason):
    return InputError("plate.mode_file", shell.source, reason)


def _weighted_gram(U, w):
    """``sum_q w_q U_q^T U_q`` (NM, NM) of displacements ``U`` (Q, 3, NM) with weights ``w`` (Q,), as one product."""
    flat = U.reshape(-1, U.shape[2])
    return (flat * np.repeat(w, U.shape[1])[:, None]).T @ flat


def check_shell(shell: ShellModes, length_x, length_y, thickness, density, youngs_modulus, poisson_ratio) -> dict:
    """Checks 1-5 of the module docstring; returns ``{"gram": (NM, NM), "mass": "consistent" | "reduced" | "lumped",
    "in_plane": (NM,), "field": MeshField}``.

    The nodes of ``shell`` are moved to z = 0 in place of their plane's z (the arrays are the reader's).
    """
    for name, arr in (("node coordinates", shell.nodes), ("displacements", shell.modes),
                      ("frequencies", shell.frequencies)):
        bad = ~np.isfinite(arr)
        if bad.any():
            raise _bad(shell, f"has {int(bad.sum())} non-finite {name} (NaN or inf)")
    if np.any(shell.frequencies < 0):
        raise _bad(shell, f"has a negative frequency ({shell.frequencies.min():g} rad/s)")
    size = max(length_x, length_y)
    z = shell.nodes[:, 2]
    off = np.abs(z - z.mean()).max()
    if off > PLANE_TOLERANCE * size:
        c = shell.nodes - shell.nodes.mean(axis=0)
        normal = np.linalg.svd(c, full_matrices=False)[2][-1]
        flat = np.abs(c @ normal).max()
        if flat <= PLANE_TOLERANCE * size:
            raise _bad(shell, f"lies in a plane tilted from the x-y plane (normal {np.round(normal, 6).tolist()}); "
                              "the plate's plane is z = const")
        raise _bad(shell, f"is not plane: its nodes lie up to {flat:.3g} m off their mean plane")
    shell.nodes[:, 2] = 0.0
    lo, hi = shell.nodes[:, :2].min(axis=0), shell.nodes[:, :2].max(axis=0)
    want = np.array([length_x, length_y])
    if np.abs(lo).max() > SPAN_TOLERANCE * size or np.abs(hi - want).max() > SPAN_TOLERANCE * size:
        span = hi - lo
        ratio = span / want
        hint = " (coordinates in mm?)" if np.allclose(ratio, 1000.0, rtol=1e-3) else \
            " (coordinates in km?)" if np.allclose(ratio, 1e-3, rtol=1e-3) else ""
        raise _bad(shell, f"its mesh spans {lo[0]:g}..{hi[0]:g} x {lo[1]:g}..{hi[1]:g} m, not the scene's plate "
                          f"0..{length_x:g} x 0..{length_y:g} m{hint}")
    field = MeshField(shell)
    mu_h = density * thickness
    nm = shell.n_modes
    gram, inplane, area = np.zeros((nm, nm)), np.zeros(nm), 0.0
    lumped = np.zeros(shell.nodes.shape[0])                          # row sums of the consistent mass, kg
    for kind, conn, N, _, w in field.gauss_points():
        U = np.einsum("qk,ekcm->eqcm", N, shell.modes[conn]).reshape(-1, 3, nm)    # (Q, 3, NM)
        gram += _weighted_gram(U, mu_h * w)
        inplane += mu_h * np.einsum("q,qcm->m", w, U[:, :2] ** 2)
        area += w.sum()
        np.add.at(lumped, conn, mu_h * np.einsum("eq,qk->ek", w.reshape(conn.shape[0], -1), N))
    reduced = np.zeros((nm, nm))
    for kind, conn, N, _, w in field.gauss_points(reduced=True):
        U = np.einsum("qk,ekcm->eqcm", N, shell.modes[conn]).reshape(-1, 3, nm)
        reduced += _weighted_gram(U, mu_h * w)
    if abs(area - length_x * length_y) > SPAN_TOLERANCE * length_x * length_y:
        raise _bad(shell, f"its elements do not cover the plate: {area:.9g} m^2 of its {length_x * length_y:.9g} m^2 "
                          "(a hole, a gap or overlapping elements)")
    # The mass the tool normalised with: consistent, consistent by the reduced rule (CalculiX's S8R), or
    # lumped (CalculiX's S4); they differ on the modes the mesh barely resolves.  The closest is checked.
    masses = {"consistent": gram, "reduced": reduced,
              "lumped": np.einsum("n,ncm,nck->mk", lumped, shell.modes, shell.modes)}
    mass = min(masses, key=lambda k: np.abs(masses[k] - np.eye(nm)).max())
    gram = masses[mass]
    dev = np.abs(gram - np.eye(nm))
    if dev.max() > MASS_TOLERANCE:
        d = np.diag(gram)
        material = f"plate.density = {density:g} kg/m^3, plate.thickness = {thickness:g} m"
        if np.ptp(d) <= MASS_TOLERANCE * d.mean() and abs(d.mean() - 1.0) > 10 * MASS_TOLERANCE:
            raise _bad(shell, f"its modal masses are {d.mean():.4g}, not 1, with {material}: the file's mass "
                              "unit or its material differs from the scene's")
        i, k = np.unravel_index(np.argmax(dev), dev.shape)
        raise _bad(shell, f"its modes are not mass-normalised: int rho h u_{i + 1} . u_{k + 1} dA = "
                          f"{gram[i, k]:.6g} (off by {dev.max():.3g} > {MASS_TOLERANCE:g}) with {material}")
    rigidity = youngs_modulus * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))
    weyl = 4.0 * np.pi * nm * np.sqrt(rigidity / mu_h) / (length_x * length_y)
    ratio = shell.frequencies[-1] / weyl
    if not (1.0 / FREQUENCY_UNIT_FACTOR <= ratio <= FREQUENCY_UNIT_FACTOR):
        raise _bad(shell, f"its highest frequency {shell.frequencies[-1]:.6g} rad/s is {ratio:.3g} times what mode "
                          f"{nm} of a plate of the scene's material has (Weyl's law, {weyl:.6g} rad/s): a unit "
                          "mismatch (Hz for rad/s?) or another material than plate.youngs_modulus, plate.thickness")
    return {"gram": gram, "mass": mass, "in_plane": inplane / np.maximum(np.diag(gram), 1e-300), "field": field}


def default_grid(shell: ShellModes, length_x, length_y) -> tuple[int, int]:
    """Hermite cells (nx, ny) with the mesh's node spacing ``sqrt(a b / n)``."""
    s = np.sqrt(length_x * length_y / shell.nodes.shape[0])
    return tuple(int(np.clip(round(L / s), GRID_MIN_CELLS, GRID_MAX_CELLS)) for L in (length_x, length_y))


def _grid(length_x, length_y, nx, ny):
    xs, ys = np.linspace(0.0, length_x, nx + 1), np.linspace(0.0, length_y, ny + 1)
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    nodes = np.column_stack([gx.ravel(), gy.ravel()])                 # node i + (nx+1) j, as FEPlate's
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    n0 = (ix + (nx + 1) * iy).ravel()
    return xs, ys, nodes, np.column_stack([n0, n0 + 1, n0 + nx + 2, n0 + nx + 1])


def resample(field: MeshField, length_x, length_y, thickness, density, grid, components=(2,)):
    """L2 projection of the mesh's displacement components ``components`` (0 u_x, 1 u_y, 2 w) onto a BFS grid
    (module docstring), unnormalised.

    Returns ``(nodes (N, 2), elements (E, 4), dofs (N, C, 4, NM), grams (C, NM, NM))``: the grid, the nodal
    value, x- and y-slope and twist of each component per mode, and each component's share
    ``c^T M c`` of the projected modes' Gram matrix (:func:`orthonormal` corrects them).
    """
    nx, ny = grid
    xs, ys, nodes, elems = _grid(length_x, length_y, nx, ny)
    hx, hy = length_x / nx, length_y / ny
    s, t = np.repeat(_G4, 4), np.tile(_G4, 4)
    wg = np.repeat(_W4, 4) * np.tile(_W4, 4) * hx * hy
    N = shape_functions(s, t, hx, hy)[0]                               # (16 points, 4 nodes, 4 dofs)
    cx, cy = np.meshgrid(xs[:-1], ys[:-1], indexing="xy")              # cell e = i + nx j: lower-left corner
    pts = np.stack([cx.ravel()[:, None] + s * hx, cy.ravel()[:, None] + t * hy], axis=2).reshape(-1, 2)
    shell = field.shell
    nm, nc = shell.n_modes, len(components)
    u = field.interpolate(pts, shell.modes[:, list(components), :].reshape(-1, nc * nm))[0]
    u = u.reshape(nx * ny, 16, nc * nm)                                 # (cells, 16, C NM)
    mu_h = density * thickness
    rhs_e = mu_h * np.einsum("g,gnk,cgm->cnkm", wg, N, u)
    rhs = np.zeros((nodes.shape[0], 4, nc * nm))
    np.add.at(rhs, elems, rhs_e)
    # The BFS mass is rho h (Mx kron My) with the 1-D Hermite masses (the shape functions are products):
    # the DOF (node i + (nx+1) j, kind (kx, ky)) is (2 i + kx, 2 j + ky) of the two 1-D spaces.
    mx, my = _hermite_mass(nx, hx), _hermite_mass(ny, hy)
    R = _to_kron(rhs, nx, ny)                                          # (2(nx+1), 2(ny+1), C NM)
    C = np.einsum("ab,cd,bdm->acm", np.linalg.inv(mx), np.linalg.inv(my), R, optimize=True) / mu_h
    MC = mu_h * np.einsum("ab,cd,bdm->acm", mx, my, C, optimize=True)
    C, MC = C.reshape(-1, nc, nm), MC.reshape(-1, nc, nm)
    grams = np.einsum("ncm,nck->cmk", C, MC)
    dofs = _from_kron(C.reshape(C.shape[0], nc * nm), nx, ny).reshape(nodes.shape[0], 4, nc, nm)
    return nodes, elems, dofs.transpose(0, 2, 1, 3), grams


def orthonormal(dofs, grams):
    """The projected modes ``dofs`` (N, C, 4, NM) made exactly mass-orthonormal by the symmetric (Lowdin)
    correction ``c (c^T M c)^(-1/2)``, ``c^T M c`` the sum of the components' ``grams`` (C, NM, NM); with
    ``loss = max |c^T M c - I|`` before it."""
    gram = grams.sum(axis=0)
    loss = float(np.abs(gram - np.eye(gram.shape[0])).max())
    lam, V = np.linalg.eigh(0.5 * (gram + gram.T))
    return dofs @ ((V / np.sqrt(lam)) @ V.T), loss


def _hermite_mass(n, h):
    """1-D consistent mass (2(n+1), 2(n+1)) of n cubic Hermite elements of length h (DOFs value, slope per node)."""
    me = h / 420.0 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                               [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    m = np.zeros((2 * n + 2, 2 * n + 2))
    for e in range(n):
        m[2 * e:2 * e + 4, 2 * e:2 * e + 4] += me
    return m


def _to_kron(dofs, nx, ny):
    """Nodal (N, 4, NM) BFS DOFs as (2(nx+1), 2(ny+1), NM) over the two 1-D Hermite spaces."""
    d = dofs.reshape(ny + 1, nx + 1, 2, 2, -1)                          # (j, i, ky, kx, m): kind = kx + 2 ky
    return d.transpose(1, 3, 0, 2, 4).reshape(2 * nx + 2, 2 * ny + 2, -1)


def _from_kron(C, nx, ny):
    """The inverse of :func:`_to_kron`: (N, 4, NM)."""
    d = C.reshape(nx + 1, 2, ny + 1, 2, -1).transpose(2, 0, 3, 1, 4)
    return d.reshape((nx + 1) * (ny + 1), 4, -1)


def interpolation_error(field: MeshField, basis: NodalPlateModes, density, thickness) -> dict:
    """The resampled modes against the element interpolation at the mesh's own Gauss points, over the
    components the basis has (w; or u_x, u_y, w).

    ``value`` (NM,): ``sqrt(int rho h |u_grid - u_FE|^2 dA)`` (a mass-normalised mode has norm 1);
    ``slope`` (NM,): ``|grad u_grid - grad u_FE|`` over ``|grad u_FE|``, both L2 over the plate.
    """
    shell, mu_h = field.shell, density * thickness
    comps = [0, 1, 2] if basis.in_plane else [2]
    nm = basis.n_modes                                               # the file's first nm modes
    num_v = num_s = den_s = 0.0
    for kind, conn, _, pts, w in field.gauss_points():
        fe, gfe = field.interpolate(pts, shell.modes[:, comps, :nm].reshape(-1, len(comps) * nm))
        fe, gfe = fe.reshape(-1, len(comps), nm), gfe.reshape(-1, 2, len(comps), nm)
        smp = basis.evaluate(pts[:, 0], pts[:, 1])
        dv = smp.u[:, comps] - fe
        ds = np.stack([smp.ux[:, comps], smp.uy[:, comps]], axis=1) - gfe
        num_v = num_v + mu_h * np.einsum("q,qcm->m", w, dv**2)
        num_s = num_s + mu_h * np.einsum("q,qdcm->m", w, ds**2)
        den_s = den_s + mu_h * np.einsum("q,qdcm->m", w, gfe**2)
    return {"value": np.sqrt(num_v), "slope": np.sqrt(num_s / np.maximum(den_s, 1e-300))}


def cache_dir() -> Path:
    """Where resampled tables are kept: ``$TRICONTACT_CACHE_DIR``, else ``$XDG_CACHE_HOME/tricontact/fe-modes``
    (``~/.cache`` when unset)."""
    if os.environ.get("TRICONTACT_CACHE_DIR"):
        return Path(os.environ["TRICONTACT_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "tricontact" / "fe-modes"


def _file_hash(path: Path) -> str:
    h = hashlib.sha256()
    for p in (path, path.with_suffix(".h5")):
        if p == path or (path.suffix == ".xdmf" and p.is_file()):
            with open(p, "rb") as f:
                for chunk in iter(lambda: f.read(1 << 20), b""):
                    h.update(chunk)
    return h.hexdigest()


def load_mesh_modes(path, length_x, length_y, thickness, density, youngs_modulus, poisson_ratio,
                    n_modes=None, grid=None, cache=True, margin=0.0) -> NodalPlateModes:
    """The modes of a shell-mesh file, checked and resampled onto a BFS grid (module docstring).

    Parameters
    ----------
    path : str or Path
        ``.frd``, ``.vtu`` or ``.xdmf`` (:func:`tricontact.sim.bodies.mesh_files.read_shell_modes`).
    length_x, length_y, thickness, density, youngs_modulus, poisson_ratio : float
        The scene's plate (m, m, m, kg/m^3, Pa, 1): the mesh must span it; the checks use its material.
    n_modes : int, optional
        The modes the scene keeps: each must be a bending mode (check 6); all when None.
    grid : (nx, ny), optional
        Hermite cells; :func:`default_grid` when None.
    cache : bool
        Read and write the resampled table in :func:`cache_dir`.
    margin : float
        Passed to :class:`~tricontact.sim.bodies.fe_plate.NodalPlateModes`.

    Returns
    -------
    NodalPlateModes
        As stored (not yet canonical), with ``frequencies`` the file's (rad/s) and an ``import_report``
        dict: ``grid``, ``nodes`` (the mesh's), ``gram_error`` (file against the mesh's mass),
        ``projection_loss``, ``value_error`` and ``slope_error`` (NM,) (:func:`interpolation_error`),
        ``in_plane`` (NM,), ``mass`` (the mass the file's modes are normalised with: "consistent", "reduced",
        "lumped"), ``cached`` (bool); and ``surface_mesh``, the file's own mesh as a viewer draws it:
        ``(nodes (n, 2) m, triangles (T, 3) int, edges (S, 2) int)``
        (:func:`~tricontact.sim.bodies.mesh_files.linear_triangles`,
        :func:`~tricontact.sim.bodies.mesh_files.element_edges`).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("plate.mode_file", str(path), "does not exist")
    material = (float(length_x), float(length_y), float(thickness), float(density), float(youngs_modulus),
                float(poisson_ratio))
    digest = _file_hash(path)
    table = None
    store = None
    if cache:
        key = hashlib.sha256(repr((CACHE_VERSION, digest, material, grid)).encode()).hexdigest()[:24]
        store = cache_dir() / f"{key}.npz"
        try:
            with np.load(store, allow_pickle=False) as d:
                table = {k: d[k] for k in d.files}
        except (OSError, ValueError, EOFError):
            table = None
    if table is None:
        shell = read_shell_modes(path)
        info = check_shell(shell, *material)
        field = info["field"]
        g = default_grid(shell, length_x, length_y) if grid is None else tuple(int(v) for v in grid)
        table = {"nodes": None, "elements": None, "frequencies": shell.frequencies,
                 "grid": np.array(g), "mesh_nodes": np.array(shell.nodes.shape[0]),
                 "gram_error": np.array(np.abs(info["gram"] - np.eye(shell.n_modes)).max()),
                 "in_plane": info["in_plane"], "mass": np.array(info["mass"]),
                 "surface_nodes": np.ascontiguousarray(shell.nodes[:, :2]),
                 "surface_triangles": linear_triangles(shell.blocks), "surface_edges": element_edges(shell.blocks)}
        # The transverse variant holds the modes before the first with an in-plane part (the scene's kept modes
        # choose it when they are all before it), the variant with three components all modes, where one has.
        moving = np.flatnonzero(info["in_plane"] > IN_PLANE_NEGLIGIBLE)
        n_bending = int(moving[0]) if moving.size else shell.n_modes
        comps = (0, 1, 2) if moving.size else (2,)
        table["nodes"], table["elements"], raw, grams = resample(field, length_x, length_y, thickness, density, g,
                                                                 comps)
        variants = ([("", [len(comps) - 1], n_bending)] if n_bending else []) + \
            ([(FULL, [0, 1, 2], shell.n_modes)] if moving.size else [])
        for suffix, keep, count in variants:
            dofs, loss = orthonormal(raw[:, keep, :, :count], grams[keep][:, :count, :count])
            variant = NodalPlateModes(table["nodes"], table["elements"], dofs if len(keep) == 3 else dofs[:, 0],
                                      shell.frequencies[:count], thickness, density, source=str(path), margin=margin)
            err = interpolation_error(field, variant, density, thickness)
            table.update({"mode_dofs" + suffix: variant.all_dofs(), "projection_loss" + suffix: np.array(loss),
                          "value_error" + suffix: err["value"], "slope_error" + suffix: err["slope"]})
        cached = False
        if store is not None:
            try:
                store.parent.mkdir(parents=True, exist_ok=True)
                tmp = store.with_suffix(f".{os.getpid()}.tmp.npz")
                np.savez(tmp, **table)
                os.replace(tmp, store)
            except OSError:
                pass                                   # an unwritable cache: the import still works
    else:
        cached = True
    inplane = table["in_plane"]
    n = inplane.size if n_modes is None else min(int(n_modes), inplane.size)
    key = FULL if inplane[:n].max() > IN_PLANE_NEGLIGIBLE else ""
    dofs = table["mode_dofs" + key]
    out = NodalPlateModes(table["nodes"], table["elements"], dofs, table["frequencies"][:dofs.shape[-1]],
                          thickness, density, source=str(path), margin=margin)
    out.import_report = {"grid": tuple(int(v) for v in table["grid"]), "nodes": int(table["mesh_nodes"]),
                         "gram_error": float(table["gram_error"]), "projection_loss": float(table["projection_loss" + key]),
                         "value_error": table["value_error" + key], "slope_error": table["slope_error" + key],
                         "in_plane": inplane, "mass": str(table["mass"]), "cached": cached}
    out.surface_mesh = (table["surface_nodes"], table["surface_triangles"], table["surface_edges"])
    return out
