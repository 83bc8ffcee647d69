"""Plate modes from finite elements (paper Sec. VI, Eq. 20).

The paper assumes the component modal analysis of each elastic body is done
beforehand and that "the terms on the right side of Eq. (20) can be obtained by
interpolation" of the nodal mode-shape data at the moving contact points.  This
module supplies both halves:

* :class:`FEPlate` -- a built-in modal analysis of a uniform rectangular
  Kirchhoff plate with Bogner-Fox-Schmit (BFS) elements, and
* :func:`load_modes_npz` / :func:`save_modes_npz` -- nodal mode shapes read from
  (or written to) a documented ``.npz`` file,

both returning a :class:`NodalPlateModes`, which implements
:class:`tricontact.sim.bodies.basis.ModalBasis` by interpolating the mode displacement AND its
first and second derivatives with the element's own shape functions.

Element
-------
BFS rectangle, 16 DOF: ``w, w_x, w_y, w_xy`` at its four corner nodes, ordered
counter-clockwise from the lower-left corner (x0,y0), (x1,y0), (x1,y1), (x0,y1).
The shape functions are products of 1-D cubic Hermite polynomials (value and
slope functions) in x and y, so ``w`` and both slopes are continuous across
element edges (C1 conforming).  Consistent mass ``int mu h N^T N dA`` and
stiffness ``int B^T D B dA`` (``B = [N_xx; N_yy; 2 N_xy]``,
``D = E h^3/(12(1-nu^2)) [[1,nu,0],[nu,1,0],[0,0,(1-nu)/2]]``) by 4 x 4 Gauss
quadrature, assembled with ``scipy.sparse``.

Boundary conditions (``boundary=``):

* ``"simply_supported"``: on the edges x = 0, a: ``w = w_y = 0`` (w vanishes
  along the edge, hence its tangential slope); on y = 0, b: ``w = w_x = 0``.
  The normal slope and the twist ``w_xy`` stay free (the analytic modes have
  ``w_xy != 0`` at the corners);
* ``"clamped"``: ``w = w_x = w_y = w_xy = 0`` at every edge node;
* ``"free"``: no constraint.  The three rigid modes (frequency 0) are kept.

Modes come from ``scipy.sparse.linalg.eigsh`` in shift-invert mode, with
``sigma = 0`` for supported plates and a small negative shift for the free
plate (its stiffness is singular).  ``eigsh`` returns them mass-normalised:
``int mu h w_i w_k dA = delta_ik``.

Canonical eigenvectors
----------------------
Eigenvectors have an arbitrary sign and, for equal frequencies, an arbitrary
rotation within the group.  They are made canonical so that ``initial.eta1 = -20``
means the same deflection on the analytic and the FE basis.  References are the
analytic simply supported shapes of :class:`tricontact.sim.bodies.basis.SimplySupportedPlate` in
the order of :func:`tricontact.sim.bodies.basis.select_plate_modes` (mode n of the FE basis is
compared with analytic mode n), interpolated onto the nodes:

1. Modes whose frequencies agree to a relative 1e-6 (plus 1e-6 of the
   fundamental, for the free plate's rigid modes) form a group.  A group of g > 1
   modes Phi is rotated by the orthogonal Q that minimises
   ``||Phi Q - R||_M`` (least-squares / orthogonal Procrustes: with
   ``C = Phi^T M R = U S V^T``, ``Q = U V^T``), R the g analytic references of the
   same indices.  This fixes the rotation and the signs: the square plate's pair
   is aligned with the analytic (2,1) and (1,2) shapes.
2. A single mode gets the sign that makes ``int w dA`` positive; where that
   integral is ~0 (below 1e-6 of ``sqrt(A/(mu h))``, the size of a normalised
   mode's integral) the sign that makes its mass-weighted overlap with the
   analytic shape of the same index positive; where that too is ~0 (possible for
   clamped or free plates), the sign that makes its largest nodal ``w`` positive.

Modes of a file get the same rules (:func:`canonical_modes`, which the model
applies to ``plate.basis = "file"``), so ``initial.eta1 = -20`` means the same
deflection on imported modes too; :func:`load_modes_npz` alone returns them as
stored.

Second derivatives
------------------
Only ``w`` and its first derivatives are continuous across element edges; the
second derivatives ``w_xx, w_xy, w_yy`` of C1 elements are piecewise continuous
and jump at element edges (at an edge, the element to the right / above is used;
at the far edges x = a, y = b the last element).  The quadratic-velocity term of
the contact accelerations (the ``xi_dot^2 w_xx`` ... terms of the differentiated
constraints) therefore is piecewise continuous in the contact position: the
equations stay well defined, but the right-hand side has a kink (a jump in its
derivative in time) whenever a foot crosses an element edge.  The adaptive
integrator sees this as a local loss of smoothness and shortens its steps there;
the error control keeps the result within tolerance, at the cost of a few
rejected steps per crossing.  Refining the mesh shrinks the jumps (they are the
interpolation error of the second derivatives, O(h^2) for smooth modes).

File format (``.npz``)
----------------------
``nodes`` (N, 2) float
    Material coordinates (x, y) in m; the nodes must form a tensor-product grid
    starting at (0, 0) (spacings may vary), plate ``0..a x 0..b``.
``elements`` (E, 4) int
    Node indices of each rectangle, counter-clockwise from the lower-left corner;
    every grid cell exactly once.
``mode_dofs`` (N, 4, NM) float
    Per node and mode: ``w, w_x, w_y, w_xy`` in m, 1, 1, 1/m per sqrt(kg) m of
    modal amplitude (the slopes are required: they are what Eq. 20 interpolates).
    Modes that also move the face in its plane give (N, 3, 4, NM): the same four
    for each of ``u_x, u_y, w`` (the mass check then sums all three components).
``frequencies`` (NM,) float
    Natural frequencies in rad/s.
``thickness``, ``density`` float
    h in m and mu in kg/m^3 (needed for the mass-normalisation check).
Optional: ``youngs_modulus``, ``poisson_ratio`` (float), ``boundary`` (str),
``labels`` (NM,) str, ``format`` (str, "tricontact-fe-modes-1").

On loading, the modes must be mass-normalised with the BFS consistent mass of
the file's mesh: ``max |Phi^T M Phi - I|`` below ``tolerance`` (default 1e-6),
else :class:`tricontact.sim.core.errors.InputError` says so (they are not renormalised silently).

Size: one module (~660 lines) because the element's shape functions are used by all of it -- the
modal analysis, the interpolation at the moving contacts, the canonical signs and the file
format, whose ``mode_dofs`` are those shape functions' nodal values; split, each part would
import the others' internals.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .basis import ModalSample, SimplySupportedPlate, mid_surface_rotation, select_plate_modes
from ..core.errors import InputError

__all__ = ["FEPlate", "NodalPlateModes", "canonical_modes", "load_modes_npz", "save_modes_npz", "element_matrices",
           "shape_functions", "BOUNDARIES", "FORMAT"]

BOUNDARIES = ("simply_supported", "clamped", "free")
FORMAT = "tricontact-fe-modes-1"
#: Relative precision of the modes in the canonical rules ("Canonical eigenvectors"): frequencies that agree
#: to it form one group; a normalised mode's integral below it (times sqrt(A/(mu h))) counts as zero.
CANONICAL_RTOL = 1e-6

# Element corner (ix, iy) of local node c, and (x-kind, y-kind) of DOF k (0 value, 1 slope).
_CORNER = np.array([(0, 0), (1, 0), (1, 1), (0, 1)])
_KIND = np.array([(0, 0), (1, 0), (0, 1), (1, 1)])
_XI = 2 * _CORNER[:, None, 0] + _KIND[None, :, 0]  # (4 nodes, 4 dofs) index into 1-D x functions
_YI = 2 * _CORNER[:, None, 1] + _KIND[None, :, 1]

_GP, _GW = np.polynomial.legendre.leggauss(4)
_GP, _GW = 0.5 * (_GP + 1.0), 0.5 * _GW  # on [0, 1]


def _hermite(s, h):
    """1-D cubic Hermite functions on [0, h] at local s in [0, 1]: (P, 4) value, d/dx, d2/dx2.

    Order: value at node 0, slope at node 0, value at node 1, slope at node 1.
    """
    s = np.asarray(s, dtype=float)[:, None]
    h = np.asarray(h, dtype=float).reshape(-1, 1) if np.ndim(h) else float(h)
    s2, s3 = s * s, s * s * s
    v = np.hstack([1 - 3 * s2 + 2 * s3, h * (s - 2 * s2 + s3), 3 * s2 - 2 * s3, h * (s3 - s2)])
    d = np.hstack([(6 * s2 - 6 * s) / h, 1 - 4 * s + 3 * s2, (6 * s - 6 * s2) / h, 3 * s2 - 2 * s])
    dd = np.hstack([(12 * s - 6) / h**2, (6 * s - 4) / h, (6 - 12 * s) / h**2, (6 * s - 2) / h])
    return v, d, dd


def shape_functions(s, t, hx, hy):
    """BFS shape functions at local (s, t) in [0,1]^2 of elements hx x hy.

    Returns six arrays (P, 4, 4) (element node, DOF w/w_x/w_y/w_xy): N, N_x, N_y,
    N_xx, N_xy, N_yy (derivatives with respect to the material x, y).
    """
    X = _hermite(s, hx)
    Y = _hermite(t, hy)
    f = lambda i, j: X[i][:, _XI] * Y[j][:, _YI]  # noqa: E731
    return f(0, 0), f(1, 0), f(0, 1), f(2, 0), f(1, 1), f(0, 2)


def element_matrices(hx, hy, thickness, density, youngs_modulus=None, poisson_ratio=None):
    """Consistent mass (16, 16) and, with E and nu given, stiffness (16, 16) of one element.

    DOFs node-major (4 nodes x [w, w_x, w_y, w_xy]); 4 x 4 Gauss quadrature.
    """
    s = np.repeat(_GP, 4)
    t = np.tile(_GP, 4)
    wgt = np.repeat(_GW, 4) * np.tile(_GW, 4) * hx * hy
    N, _, _, Nxx, Nxy, Nyy = (a.reshape(16, 16) for a in shape_functions(s, t, hx, hy))
    mass = density * thickness * np.einsum("g,gi,gj->ij", wgt, N, N)
    if youngs_modulus is None:
        return mass, None
    rig = youngs_modulus * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))
    Dm = rig * np.array([[1.0, poisson_ratio, 0.0], [poisson_ratio, 1.0, 0.0],
                         [0.0, 0.0, 0.5 * (1.0 - poisson_ratio)]])
    B = np.stack([Nxx, Nyy, 2.0 * Nxy], axis=1)  # (G, 3, 16)
    stiff = np.einsum("g,gai,ab,gbj->ij", wgt, B, Dm, B)
    return mass, 0.5 * (stiff + stiff.T)


def _assemble(elements, n_nodes, mats):
    """Sparse (4N, 4N) matrix from per-element (E, 16, 16) matrices."""
    edofs = (4 * elements[:, :, None] + np.arange(4)).reshape(-1, 16)
    rows = np.repeat(edofs, 16, axis=1).ravel()
    cols = np.tile(edofs, (1, 16)).ravel()
    n = 4 * n_nodes
    return sp.coo_matrix((mats.ravel(), (rows, cols)), shape=(n, n)).tocsc()


@dataclass(frozen=True)
class PlateMaterial:
    """What a nodal basis records of the plate its modes are of: Young's modulus E (Pa) and Poisson's ratio nu
    (None: unknown) and the edges' condition (one of :data:`BOUNDARIES`, or "unknown")."""

    youngs_modulus: float | None = None
    poisson_ratio: float | None = None
    boundary: str = "unknown"


class NodalPlateModes:
    """Plate modes given by nodal BFS DOFs, interpolated with the element's shape functions: transverse
    (``u = w e3``), or with in-plane components ``u_x``, ``u_y`` interpolated as ``w`` is.

    Parameters
    ----------
    nodes : (N, 2) array
        Material coordinates in m, a tensor-product grid from (0, 0).
    elements : (E, 4) int array
        Node indices, counter-clockwise from the lower-left corner.
    mode_dofs : (N, 4, NM) or (N, 3, 4, NM) array
        ``w, w_x, w_y, w_xy`` per node and mode (mass-normalised): transverse modes, ``u = w e3``; or the same
        four per component ``u_x, u_y, w`` (modes that move the face in its plane too, read by
        :attr:`in_plane_dofs`; the mass is then ``int mu h u_i . u_k dA`` over all three).
    frequencies : (NM,) array
        rad/s.
    thickness, density : float
        h (m), mu (kg/m^3); the mass-normalisation check uses them.
    labels : sequence of str, optional
        Defaults to "fe1", "fe2", ...
    material : PlateMaterial
        What is known of the plate the modes are of (E, nu, edges); unknown by default.
    tolerance : float
        Allowed ``max |Phi^T M Phi - I|``.
    source : str
        Where the data came from, used in error messages.
    margin : float
        Points up to ``margin`` (m) outside the mesh are evaluated with the polynomials
        of the nearest edge element extended (as the analytic basis extends its sines);
        farther ones raise :class:`~tricontact.sim.core.errors.InputError` naming the point.  0 by
        default; the model uses one element width, so that the trial stages of an
        integrator step that carries a foot off the plate can be evaluated before the
        stepper stops the run with :class:`~tricontact.sim.core.errors.ContactLeftPlate`.
    """

    def __init__(self, nodes, elements, mode_dofs, frequencies, thickness, density, labels=None,
                 material: PlateMaterial = PlateMaterial(), tolerance=1e-6, source="modes", margin=0.0):
        self.source = source
        self.margin = float(margin)
        nodes = self._array("nodes", nodes, float, 2, (None, 2))
        elements = self._array("elements", elements, None, 2, (None, 4))
        if not np.issubdtype(elements.dtype, np.integer):
            if not np.all(np.isfinite(elements)) or np.any(elements != np.round(elements)):
                raise InputError(f"{source}.elements", elements.dtype, "must hold integer node indices")
            elements = elements.astype(np.int64)
        elements = elements.astype(np.int64)
        mode_dofs = np.asarray(mode_dofs, dtype=float)
        n_nodes = nodes.shape[0]
        #: The in-plane components' nodal DOFs (N, 2, 4, NM) (``u_x``, ``u_y``, each as ``w``), or None (transverse).
        self.in_plane_dofs = None
        if mode_dofs.ndim == 4 and mode_dofs.shape[:3] == (n_nodes, 3, 4):
            self.in_plane_dofs = mode_dofs[:, :2].copy()
            mode_dofs = mode_dofs[:, 2]
        if mode_dofs.ndim == 2 and mode_dofs.shape[0] == n_nodes:
            raise InputError(f"{source}.mode_dofs", mode_dofs.shape,
                             "missing slopes: nodal w only; need (N, 4, NM) = w, w_x, w_y, w_xy per node")
        if mode_dofs.ndim != 3 or mode_dofs.shape[0] != n_nodes:
            raise InputError(f"{source}.mode_dofs", mode_dofs.shape,
                             f"must have shape (N, 4, NM), or (N, 3, 4, NM) with the in-plane components, with "
                             f"N = {n_nodes} nodes")
        if mode_dofs.shape[1] != 4:
            raise InputError(f"{source}.mode_dofs", mode_dofs.shape,
                             f"missing slopes: {mode_dofs.shape[1]} DOFs per node, need 4 "
                             "(w, w_x, w_y, w_xy)")
        n_modes = mode_dofs.shape[2]
        if n_modes < 1:
            raise InputError(f"{source}.mode_dofs", mode_dofs.shape, "holds no modes")
        frequencies = np.asarray(frequencies, dtype=float)
        if frequencies.shape != (n_modes,):
            raise InputError(f"{source}.frequencies", frequencies.shape,
                             f"must have shape ({n_modes},), one per mode in mode_dofs")
        in_plane = () if self.in_plane_dofs is None else (("mode_dofs", self.in_plane_dofs),)
        for name, arr in (("nodes", nodes), ("mode_dofs", mode_dofs), *in_plane, ("frequencies", frequencies)):
            bad = ~np.isfinite(arr)
            if bad.any():
                raise InputError(f"{source}.{name}", f"{int(bad.sum())} non-finite entries",
                                 "must be finite (NaN or inf found)")
        if np.any(frequencies < 0):
            raise InputError(f"{source}.frequencies", frequencies.min(), "must be >= 0")
        for name, v in (("thickness", thickness), ("density", density)):
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"{source}.{name}", v, "must be a finite number > 0")
        if elements.min() < 0 or elements.max() >= n_nodes:
            raise InputError(f"{source}.elements", (int(elements.min()), int(elements.max())),
                             f"node indices must lie in 0..{n_nodes - 1}")
        self._grid(nodes, elements)
        self.nodes = nodes
        self.elements = elements
        self.mode_dofs = mode_dofs
        self.frequencies = frequencies.copy()
        self.frequencies.setflags(write=False)
        self.thickness = float(thickness)
        self.density = float(density)
        E, nu = material.youngs_modulus, material.poisson_ratio
        self.youngs_modulus = None if E is None else float(E)
        self.poisson_ratio = None if nu is None else float(nu)
        self.boundary = str(material.boundary)
        if labels is None:
            labels = [f"fe{i + 1}" for i in range(n_modes)]
        labels = tuple(str(s) for s in labels)
        if len(labels) != n_modes:
            raise InputError(f"{source}.labels", len(labels), f"must name the {n_modes} modes")
        self.labels = labels
        self._check_mass(tolerance)

    # -- validation ---------------------------------------------------------------------------
    def _array(self, name, value, dtype, ndim, shape):
        arr = np.asarray(value) if dtype is None else np.asarray(value, dtype=dtype)
        if arr.ndim != ndim or any(s is not None and s != d for s, d in zip(shape, arr.shape)):
            want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
            raise InputError(f"{self.source}.{name}", arr.shape, f"must have shape {want}")
        return arr

    def _grid(self, nodes, elements):
        xs = np.unique(nodes[:, 0])
        ys = np.unique(nodes[:, 1])
        src = self.source
        if xs.size < 2 or ys.size < 2 or nodes.shape[0] != xs.size * ys.size:
            raise InputError(f"{src}.nodes", nodes.shape,
                             "must form a tensor-product grid of distinct x and y coordinates")
        if xs[0] != 0.0 or ys[0] != 0.0:
            raise InputError(f"{src}.nodes", (xs[0], ys[0]), "the grid must start at (0, 0)")
        ix = np.searchsorted(xs, nodes[:, 0])
        iy = np.searchsorted(ys, nodes[:, 1])
        if np.unique(ix + xs.size * iy).size != nodes.shape[0]:
            raise InputError(f"{src}.nodes", nodes.shape, "duplicate nodes")
        ex, ey = ix[elements], iy[elements]  # (E, 4) grid indices of the corners
        cx, cy = ex[:, 0], ey[:, 0]
        want_x = cx[:, None] + _CORNER[None, :, 0]
        want_y = cy[:, None] + _CORNER[None, :, 1]
        bad = np.flatnonzero(np.any((ex != want_x) | (ey != want_y), axis=1))
        if bad.size:
            raise InputError(f"{src}.elements[{bad[0]}]", elements[bad[0]].tolist(),
                             "must be the corners of one grid cell, counter-clockwise from the lower left")
        nx, ny = xs.size - 1, ys.size - 1
        cell = np.full((nx, ny), -1, dtype=np.int64)
        cell[cx, cy] = np.arange(elements.shape[0])
        if elements.shape[0] != nx * ny or np.any(cell < 0) or \
                np.unique(cx + nx * cy).size != elements.shape[0]:
            raise InputError(f"{src}.elements", elements.shape,
                             f"must cover each of the {nx} x {ny} grid cells exactly once")
        self.xs, self.ys, self.cell = xs, ys, cell
        self.length_x, self.length_y = float(xs[-1]), float(ys[-1])

    def element_sizes(self):
        """(E,) hx and (E,) hy of the elements."""
        c = self.nodes[self.elements]
        return c[:, 2, 0] - c[:, 0, 0], c[:, 2, 1] - c[:, 0, 1]

    def mass_matrix(self):
        """Consistent BFS mass matrix (4N, 4N), sparse, DOFs node-major."""
        hx, hy = self.element_sizes()
        mats = np.empty((hx.size, 16, 16))
        cache = {}
        for e, key in enumerate(zip(hx.tolist(), hy.tolist())):
            if key not in cache:
                cache[key] = element_matrices(key[0], key[1], self.thickness, self.density)[0]
            mats[e] = cache[key]
        return _assemble(self.elements, self.nodes.shape[0], mats)

    def _check_mass(self, tolerance):
        M = self.mass_matrix()
        gram = np.zeros((self.n_modes, self.n_modes))
        for dofs in self.components():
            phi = dofs.reshape(-1, self.n_modes)
            gram += phi.T @ (M @ phi)
        dev = np.abs(gram - np.eye(self.n_modes))
        if dev.max() > tolerance:
            i, k = np.unravel_index(np.argmax(dev), dev.shape)
            u = "w" if self.in_plane_dofs is None else "u"
            what = (f"int mu h {u}_{i + 1}^2 dA = {gram[i, i]:.6g}" if i == k
                    else f"int mu h {u}_{i + 1} {u}_{k + 1} dA = {gram[i, k]:.3g}")
            raise InputError(f"{self.source}.mode_dofs", what,
                             f"modes are not mass-normalised (max |Phi^T M Phi - I| = {dev.max():.3g} "
                             f"> {tolerance:g}, with mu = {self.density:g} kg/m^3, h = "
                             f"{self.thickness:g} m); scale each mode by 1/sqrt(its modal mass)")

    def stiffened(self, factor: float) -> "NodalPlateModes":
        """The same modes on a plate ``factor`` times as stiff (E scaled by it): frequencies times ``sqrt(factor)``.

        A plate's stiffness is ``E`` times a matrix fixed by its geometry and Poisson's ratio, its mass does
        not depend on ``E``, so ``K phi = Omega^2 M phi`` keeps its eigenvectors ``phi`` (and their mass
        normalisation) and scales ``Omega^2`` by ``factor`` (Kirchhoff plate, Eq. 27 of the paper for the
        analytic plate, whose ``Omega_ik`` goes as ``sqrt(E)``).  A new basis; this one is unchanged.
        """
        factor = float(factor)
        if not (np.isfinite(factor) and factor > 0.0):
            raise InputError(f"{self.source}.stiffness factor", factor, "must be a finite number > 0")
        out = copy.copy(self)
        out.frequencies = self.frequencies * np.sqrt(factor)
        out.frequencies.setflags(write=False)
        if self.youngs_modulus is not None:
            out.youngs_modulus = self.youngs_modulus * factor
        return out

    @property
    def in_plane(self) -> bool:
        """Whether the modes move the face in its plane (:attr:`in_plane_dofs`), not only along its normal."""
        return self.in_plane_dofs is not None

    def components(self) -> list[np.ndarray]:
        """The nodal DOFs (N, 4, NM) of each displacement component the modes have: ``[w]``, or
        ``[u_x, u_y, w]``."""
        return [self.mode_dofs] if self.in_plane_dofs is None else [*self.in_plane_dofs.transpose(1, 0, 2, 3),
                                                                    self.mode_dofs]

    def all_dofs(self) -> np.ndarray:
        """The constructor's ``mode_dofs``: (N, 4, NM), or (N, 3, 4, NM) with the in-plane components."""
        return self.mode_dofs if self.in_plane_dofs is None else np.stack(self.components(), axis=1)

    # -- ModalBasis ---------------------------------------------------------------------------
    @property
    def n_modes(self) -> int:
        return self.mode_dofs.shape[2]

    def locate(self, x, y):
        """Element index and local coordinates (s, t) in [0, 1] of points (m); ValueError outside."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.atleast_1d(np.asarray(y, dtype=float))
        tol_x, tol_y = 1e-9 * self.length_x + self.margin, 1e-9 * self.length_y + self.margin
        out = ~((x >= -tol_x) & (x <= self.length_x + tol_x) & (y >= -tol_y) & (y <= self.length_y + tol_y))
        if out.any():
            j = int(np.flatnonzero(out)[0])
            raise InputError("contact point (x, y)", (float(x[j]), float(y[j])),
                             f"lies outside the FE mesh 0..{self.length_x:g} x 0..{self.length_y:g} m")
        i = np.clip(np.searchsorted(self.xs, x, side="right") - 1, 0, self.xs.size - 2)
        k = np.clip(np.searchsorted(self.ys, y, side="right") - 1, 0, self.ys.size - 2)
        hx = self.xs[i + 1] - self.xs[i]
        hy = self.ys[k + 1] - self.ys[k]
        return self.cell[i, k], (x - self.xs[i]) / hx, (y - self.ys[k]) / hy, hx, hy

    def kernel_table(self, n_cart: int = 0):
        """These modes for the compiled step's point evaluation (:func:`tricontact.sim.kernel.points._nodal_points`):
        their :class:`tricontact.sim.kernel.Nodal`, with ``n_cart`` zero modes after their own (a flexible cart's,
        which move no point of the plate)."""
        from ..kernel import Nodal, writable

        def padded(a):
            return writable(np.concatenate([a, np.zeros(a.shape[:-1] + (n_cart,))], axis=-1))
        in_plane = np.zeros((1, 2, 4, 1)) if self.in_plane_dofs is None else padded(self.in_plane_dofs)
        return Nodal(writable(self.xs), writable(self.ys), writable(self.cell, np.int64),
                     writable(self.elements, np.int64), padded(self.mode_dofs), in_plane, np.empty((6, 4)))

    def evaluate(self, x, y) -> ModalSample:
        """Modes and derivatives at material points ``(x[j], y[j])`` (m); arrays (P, 3, NM).

        Interpolated with the BFS shape functions of the element holding each point;
        second derivatives are those of that element (see the module docstring).
        """
        e, s, t, hx, hy = self.locate(x, y)
        fns = shape_functions(s, t, hx, hy)
        out = np.zeros((6, e.size, 3, self.n_modes))
        comps = self.components()
        for c, nodal in zip(range(3 - len(comps), 3), comps):
            dofs = nodal[self.elements[e]]  # (P, 4 nodes, 4 dofs, NM)
            for j, N in enumerate(fns):
                out[j, :, c, :] = np.einsum("pnk,pnkm->pm", N, dofs)
        return ModalSample(*out)

    def rotation(self, sample: ModalSample) -> np.ndarray:
        """Small rotation of the mid-surface frame, (P, 3, NM) (:func:`tricontact.sim.bodies.basis.mid_surface_rotation`)."""
        return mid_surface_rotation(sample)


class FEPlate(NodalPlateModes):
    """Mass-normalised modes of a uniform rectangular Kirchhoff plate by BFS finite elements.

    Parameters
    ----------
    length_x, length_y, thickness, density, youngs_modulus, poisson_ratio : float
        a, b, h (m), mu (kg/m^3), E (Pa), nu.
    n_modes : int
        NM, the lowest modes kept (labels "fe1" ...).
    elements : (nx, ny)
        Uniform mesh.
    boundary : "simply_supported" | "clamped" | "free"
        Same condition on all four edges (module docstring).
    margin : float
        See :class:`NodalPlateModes`.
    """

    def __init__(self, length_x, length_y, thickness, density, youngs_modulus, poisson_ratio,
                 n_modes, elements=(16, 16), boundary="simply_supported", margin=0.0):
        if boundary not in BOUNDARIES:
            raise InputError("boundary", boundary, f"must be one of {', '.join(BOUNDARIES)}")
        try:
            nx, ny = (int(v) for v in elements)
        except (TypeError, ValueError):
            raise InputError("elements", elements, "must be a pair (nx, ny) of integers") from None
        if nx < 1 or ny < 1 or (nx, ny) != tuple(elements):
            raise InputError("elements", elements, "must be a pair (nx, ny) of integers >= 1")
        if not (isinstance(n_modes, (int, np.integer)) and n_modes >= 1):
            raise InputError("n_modes", n_modes, "must be an integer >= 1")
        for name, v in (("length_x", length_x), ("length_y", length_y), ("thickness", thickness),
                        ("density", density), ("youngs_modulus", youngs_modulus)):
            if not (np.isfinite(v) and v > 0):
                raise InputError(name, v, "must be a finite number > 0")
        if not (-1.0 < poisson_ratio < 0.5):
            raise InputError("poisson_ratio", poisson_ratio, "must lie in (-1, 0.5)")
        a, b, mu_h = float(length_x), float(length_y), density * thickness
        xs, ys = np.linspace(0.0, a, nx + 1), np.linspace(0.0, b, ny + 1)
        gx, gy = np.meshgrid(xs, ys, indexing="xy")
        nodes = np.column_stack([gx.ravel(), gy.ravel()])  # node i + (nx+1) j
        ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
        n0 = (ix + (nx + 1) * iy).ravel()
        elems = np.column_stack([n0, n0 + 1, n0 + nx + 2, n0 + nx + 1])
        Me, Ke = element_matrices(a / nx, b / ny, thickness, density, youngs_modulus, poisson_ratio)
        E = elems.shape[0]
        M = _assemble(elems, nodes.shape[0], np.broadcast_to(Me, (E, 16, 16)))
        K = _assemble(elems, nodes.shape[0], np.broadcast_to(Ke, (E, 16, 16)))

        fixed = np.zeros((nodes.shape[0], 4), dtype=bool)
        on_x = np.isclose(nodes[:, 0], 0.0) | np.isclose(nodes[:, 0], a)
        on_y = np.isclose(nodes[:, 1], 0.0) | np.isclose(nodes[:, 1], b)
        if boundary == "simply_supported":
            fixed[on_x, 0] = fixed[on_x, 2] = True
            fixed[on_y, 0] = fixed[on_y, 1] = True
        elif boundary == "clamped":
            fixed[on_x | on_y, :] = True
        free = np.flatnonzero(~fixed.ravel())
        Kf, Mf = K[free][:, free], M[free][:, free]

        rig = youngs_modulus * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))
        lam_scale = rig / mu_h * (np.pi**2 * (1 / a**2 + 1 / b**2)) ** 2  # SS fundamental Omega^2
        n_extra = min(n_modes + 6, free.size - 1)  # a few more, to keep equal-frequency groups whole
        if n_extra < n_modes:
            raise InputError("n_modes", n_modes, f"the mesh has only {free.size} free DOFs")
        sigma = 0.0 if boundary != "free" else -1e-2 * lam_scale
        lam, vec = spla.eigsh(Kf, k=n_extra, M=Mf, sigma=sigma, which="LM")
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
        phi = np.zeros((4 * nodes.shape[0], n_extra))
        phi[free] = vec
        omega = np.sqrt(np.clip(lam, 0.0, None))
        phi = phi @ _canonical(phi, omega, M, nodes, a, b, thickness, density, youngs_modulus, poisson_ratio, mu_h)
        self.n_elements = (nx, ny)
        super().__init__(nodes, elems, phi.reshape(nodes.shape[0], 4, n_extra)[:, :, :n_modes],
                         omega[:n_modes], thickness, density,
                         material=PlateMaterial(youngs_modulus, poisson_ratio, boundary), tolerance=1e-8,
                         source="FEPlate", margin=margin)


def _canonical(phi, omega, M, nodes, a, b, h, mu, E, nu, mu_h, rtol=CANONICAL_RTOL):
    """Signs and equal-frequency rotations of the modes (module docstring, "Canonical eigenvectors"): the
    orthogonal ``T`` (NM, NM), block-diagonal over the groups, that makes ``phi @ T`` canonical (``phi`` the
    nodal w DOFs (4 N, NM); an in-plane component's DOFs take the same ``T``)."""
    import warnings

    n = phi.shape[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = SimplySupportedPlate(a, b, h, mu, E, nu, select_plate_modes(n, a, b))
    smp = ref.evaluate(nodes[:, 0], nodes[:, 1])
    R = np.stack([smp.u[:, 2], smp.ux[:, 2], smp.uy[:, 2], smp.uxy[:, 2]], axis=1).reshape(-1, n)
    Mphi = M @ phi
    one = np.zeros(phi.shape[0])
    one[0::4] = 1.0
    tol_omega = rtol * omega + 1e-6 * omega[omega > 1e-6 * omega.max()].min(initial=omega.max())
    groups, start = [], 0
    for i in range(1, n + 1):
        if i == n or omega[i] - omega[i - 1] > tol_omega[i]:
            groups.append((start, i))
            start = i
    T = np.eye(n)
    tol_int = rtol * np.sqrt(a * b / mu_h)
    for i0, i1 in groups:
        g = slice(i0, i1)
        if i1 - i0 > 1:
            C = Mphi[:, g].T @ R[:, g]
            U, _, Vt = np.linalg.svd(C)
            T[g, g] = U @ Vt
            continue
        v = phi[:, i0]
        integral = one @ Mphi[:, i0] / mu_h
        overlap = R[:, i0] @ Mphi[:, i0]
        if abs(integral) > tol_int:
            sgn = np.sign(integral)
        elif abs(overlap) > 1e-6:
            sgn = np.sign(overlap)
        else:
            w = v[0::4]
            sgn = np.sign(w[np.argmax(np.abs(w))]) or 1.0
        T[i0, i0] = sgn
    return T


def canonical_modes(basis: NodalPlateModes, n_modes: int | None = None, margin: float = 0.0,
                    rtol: float = CANONICAL_RTOL) -> NodalPlateModes:
    """The first ``n_modes`` modes of ``basis`` made canonical ("Canonical eigenvectors" above).

    All the basis's modes are canonicalised before the cut, so an equal-frequency group
    that the cut would split is still rotated as a whole.  ``rtol`` is the data's relative
    precision in the rules (:data:`CANONICAL_RTOL`; a tool's shell mesh has less:
    :data:`tricontact.sim.bodies.mesh_modes.CANONICAL_RTOL`).  Raises
    :class:`~tricontact.sim.core.errors.InputError` when ``n_modes`` exceeds what the basis holds.
    """
    nm = basis.n_modes
    n = nm if n_modes is None else int(n_modes)
    if not 1 <= n <= nm:
        raise InputError("plate.modes", n, f"the modes file {basis.source} holds {nm} modes")
    nodes = basis.nodes
    T = _canonical(basis.mode_dofs.reshape(-1, nm), np.asarray(basis.frequencies), basis.mass_matrix(), nodes,
                   basis.length_x, basis.length_y, basis.thickness, basis.density,
                   basis.youngs_modulus or 1.0, 0.3 if basis.poisson_ratio is None else basis.poisson_ratio,
                   basis.density * basis.thickness, rtol)
    return NodalPlateModes(nodes, basis.elements, (basis.all_dofs() @ T)[..., :n],
                           np.asarray(basis.frequencies)[:n], basis.thickness, basis.density,
                           labels=basis.labels[:n],
                           material=PlateMaterial(basis.youngs_modulus, basis.poisson_ratio, basis.boundary),
                           tolerance=1e-6, source=basis.source, margin=margin)


def save_modes_npz(path, basis: NodalPlateModes) -> None:
    """Write ``basis`` in the documented ``.npz`` format (module docstring)."""
    extra = {}
    if basis.youngs_modulus is not None:
        extra["youngs_modulus"] = basis.youngs_modulus
    if basis.poisson_ratio is not None:
        extra["poisson_ratio"] = basis.poisson_ratio
    np.savez(path, format=FORMAT, nodes=basis.nodes, elements=basis.elements, mode_dofs=basis.all_dofs(),
             frequencies=np.asarray(basis.frequencies), thickness=basis.thickness, density=basis.density,
             boundary=basis.boundary, labels=np.array(basis.labels), **extra)


_REQUIRED = ("nodes", "elements", "mode_dofs", "frequencies", "thickness", "density")


def load_modes_npz(path, tolerance: float = 1e-6) -> NodalPlateModes:
    """Read nodal plate modes from an ``.npz`` file (format in the module docstring).

    Raises :class:`tricontact.sim.core.errors.InputError` naming the key and what is wrong: a missing
    key, wrong shapes, missing slopes, NaN, a mesh that is not a grid of rectangles, or
    modes that are not mass-normalised.
    """
    src = str(path)
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise InputError("modes file", src, f"cannot be read as .npz: {exc}") from None
    with data:
        keys = set(data.files)
        missing = [k for k in _REQUIRED if k not in keys]
        if missing:
            hint = " (the slopes go into mode_dofs (N, 4, NM))" if "mode_dofs" in missing else ""
            raise InputError("modes file", src, f"lacks {', '.join(missing)}{hint}")
        if "format" in keys and str(data["format"]) != FORMAT:
            raise InputError(f"{src}.format", str(data["format"]), f"expected {FORMAT!r}")

        def scalar(k):
            v = data[k]
            if v.shape != ():
                raise InputError(f"{src}.{k}", v.shape, "must be a scalar")
            return float(v)

        return NodalPlateModes(
            data["nodes"], data["elements"], data["mode_dofs"], data["frequencies"],
            scalar("thickness"), scalar("density"),
            labels=[str(s) for s in data["labels"]] if "labels" in keys else None,
            material=PlateMaterial(scalar("youngs_modulus") if "youngs_modulus" in keys else None,
                                   scalar("poisson_ratio") if "poisson_ratio" in keys else None,
                                   str(data["boundary"]) if "boundary" in keys else "unknown"),
            tolerance=tolerance, source=src)
