"""The truss drawn as a truss: chords, battens and diagonals, deformed by the truss's modes.

Pure numpy; no viser.  Positions in the body frame b1 (the truss's: material x along the
truss from the clamp at x = 0, y across its rail face, z the face's normal toward the Mobile
Transporter), metres.

The body (:mod:`tricontact.sim.bodies.truss`, the paper's Sec. VII) is a beam of rigid cross-sections:
its rail face is the material surface z = 0, 0 <= x <= L, 0 <= y <= width, and its axis runs at
y = width / 2, depth ``axis_depth`` = d below the face.  The section is doubly symmetric about the
axis, so the figure is a box truss of depth 2 d: four chords (longerons) along x at the corners
(y, z) = (0, 0), (width, 0), (width, -2 d), (0, -2 d) -- the two at z = 0 are the edges of the rail
face --, at every bay station a square frame of four battens, and in every bay one diagonal on
each of the four sides, alternating in direction from bay to bay (a Warren pattern).

Bays: the truss's parameters give its length, width and depth but no bay length, so the figure
takes square bays, the usual proportion of a box truss (diagonals at about 45 degrees): the
bay count is ``round(L / max(width, 2 d))``, at least one.  The 50 m x 4.6 m x 4.6 m truss of
``mt-truss`` gets 11 bays of 4.55 m.

Deformation: a node is rigidly attached to the cross-section through its face point (x, y, 0), so
its displacement is that face point's ``u`` plus the section's small rotation ``psi`` crossed with
the offset (0, 0, z) -- ``u + psi x (0, 0, z)`` -- both evaluated by the body itself
(``basis.evaluate(x, y).u`` and ``basis.rotation(sample)``) once per model into a table (3 N, NM);
each frame a node is drawn at ``r + k u`` (one (3 N, NM) @ (NM,) product,
:func:`tricontact.app.plate_view.deflect`), the exaggeration k the same as the rest of the picture's.
Face nodes (z = 0) are thus drawn exactly where the drawn face grid and rails are.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .plate_view import deflect

#: Member kinds, in drawing order, with their drawn thickness, m (world units): the chords carry
#: the truss and are drawn thickest, then the battens, then the diagonals.
CHORDS, BATTENS, DIAGONALS = "chords", "battens", "diagonals"
MEMBER_THICKNESS = {CHORDS: 0.14, BATTENS: 0.09, DIAGONALS: 0.06}
#: Corners of the cross-section in (y, z) as fractions of (width, depth), going round the section:
#: the rail face's two edges first (z = 0), then the bottom face (z = -depth).
SECTION_CORNERS = ((0.0, 0.0), (1.0, 0.0), (1.0, -1.0), (0.0, -1.0))
#: Displacement components a node's table holds (x, y, z of b1): the truss's modes move all three.
COMPONENTS = np.array([0, 1, 2])


def bay_count(length: float, width: float, depth: float) -> int:
    """Bays of a box truss of ``length`` x ``width`` x ``depth`` (m) with square bays (at least one)."""
    return max(1, int(round(length / max(width, depth, 1e-300))))


@dataclass(frozen=True, eq=False)
class MemberGroup:
    """One kind of member: its name (:data:`CHORDS` ...), its ends (S, 2) as node indices, its thickness, m."""

    name: str
    members: np.ndarray
    thickness: float


@dataclass(frozen=True, eq=False)
class TrussFigure:
    """A box truss over a truss basis and the table that deforms it.

    reference : (N, 3) undeformed nodes in b1, m; node ``4 i + c`` is corner c
        (:data:`SECTION_CORNERS`) of station i (x = i bay_length), i = 0..bays.
    groups : the chords, battens and diagonals (:class:`MemberGroup`), their members indexing ``reference``.
    table : (3 N, NM) node displacements, row ``3 n + j`` the component j (x, y, z of b1) of node n,
        m per modal unit (sqrt(kg) m bending, sqrt(kg m^2) rad torsion: see the basis).
    bays : int; bay_length, width, depth : m.
    """

    reference: np.ndarray
    groups: tuple[MemberGroup, ...]
    table: np.ndarray
    bays: int
    bay_length: float
    width: float
    depth: float

    def nodes(self, eta: np.ndarray, exaggeration: float = 1.0) -> np.ndarray:
        """Drawn nodes (N, 3), m: ``reference + exaggeration x u``, u = table @ eta (eta (NM,) modal amplitudes)."""
        return deflect(self.reference, COMPONENTS, self.table, eta, exaggeration)

    def normal_deflection(self, eta: np.ndarray) -> np.ndarray:
        """The simulated displacement along z (the face's normal) of every node, (N,) m (for the colours)."""
        return self.table[2::3] @ eta

    def segments(self, group: MemberGroup, nodes: np.ndarray) -> np.ndarray:
        """The drawn members of ``group`` (S, 2, 3), m, from this frame's :meth:`nodes` (N, 3)."""
        return nodes[group.members]

    def segment_values(self, group: MemberGroup, values: np.ndarray) -> np.ndarray:
        """Per-node ``values`` (N, ...) at the ends of ``group``'s members, (S, 2, ...) (for per-end colours)."""
        return np.asarray(values)[group.members]


def truss_nodes(length: float, width: float, depth: float, bays: int) -> np.ndarray:
    """Undeformed nodes (4 (bays + 1), 3) of the box truss, m (node ``4 i + c``: corner c of station i)."""
    xs = np.linspace(0.0, length, bays + 1)
    corners = np.array(SECTION_CORNERS) * np.array([width, depth])
    out = np.empty((bays + 1, len(corners), 3))
    out[:, :, 0] = xs[:, None]
    out[:, :, 1:] = corners[None, :, :]
    return out.reshape(-1, 3)


def truss_members(bays: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Node-index pairs of the chords (4 bays, 2), battens (4 (bays + 1), 2) and diagonals (4 bays, 2).

    Chords join corner c of station i to corner c of station i + 1; battens go round each station's
    section; the diagonal of side (c, c + 1) in bay i runs from corner c at station i to corner c + 1
    at station i + 1 in even bays, the other way in odd ones.
    """
    nc = len(SECTION_CORNERS)
    i = np.arange(bays)[:, None]
    c = np.arange(nc)[None, :]
    c1 = (c + 1) % nc
    chords = np.stack([nc * i + c, nc * (i + 1) + c], axis=-1).reshape(-1, 2)
    s = np.arange(bays + 1)[:, None]
    battens = np.stack([nc * s + c, nc * s + c1], axis=-1).reshape(-1, 2)
    even = (i % 2 == 0)
    start = np.where(even, nc * i + c, nc * i + c1)
    end = np.where(even, nc * (i + 1) + c1, nc * (i + 1) + c)
    diagonals = np.stack([start, end], axis=-1).reshape(-1, 2)
    return chords, battens, diagonals


def section_displacements(basis, points: np.ndarray) -> np.ndarray:
    """Mode displacements (P, 3, NM) of points (P, 3) rigidly attached to the truss's cross-sections, m per
    modal unit: ``u + psi x (0, 0, z)`` with u and psi the basis's own at the face point (x, y, 0)."""
    sample = basis.evaluate(points[:, 0], points[:, 1])
    psi = basis.rotation(sample)                                             # (P, 3, NM) rad per modal unit
    z = points[:, 2][:, None]
    u = np.array(sample.u, dtype=float)
    u[:, 0, :] += psi[:, 1, :] * z                                           # psi x (0, 0, z) = (psi_y z, -psi_x z, 0)
    u[:, 1, :] -= psi[:, 0, :] * z
    return u


def truss_figure(basis, axis_depth: float) -> TrussFigure:
    """The box truss (see the module docstring) over ``basis`` (``length_x`` L, ``length_y`` the width,
    ``evaluate``, ``rotation``), ``axis_depth`` d m below the rail face: depth 2 d, square bays."""
    length, width, depth = float(basis.length_x), float(basis.length_y), 2.0 * float(axis_depth)
    bays = bay_count(length, width, depth)
    reference = truss_nodes(length, width, depth, bays)
    chords, battens, diagonals = truss_members(bays)
    table = np.ascontiguousarray(section_displacements(basis, reference).reshape(3 * len(reference), -1))
    groups = tuple(MemberGroup(name, members, MEMBER_THICKNESS[name])
                   for name, members in ((CHORDS, chords), (BATTENS, battens), (DIAGONALS, diagonals)))
    return TrussFigure(reference, groups, table, bays, length / bays, width, depth)


def figure_of_model(model) -> TrussFigure:
    """The truss figure of a truss scene's model (its basis and ``scene.truss.axis_depth``)."""
    return truss_figure(model.basis, model.scene.truss.axis_depth)


__all__ = ["BATTENS", "CHORDS", "DIAGONALS", "MEMBER_THICKNESS", "MemberGroup", "TrussFigure", "bay_count",
           "figure_of_model", "section_displacements", "truss_figure", "truss_members", "truss_nodes"]
