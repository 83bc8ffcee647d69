"""Modal results of finite-element tools on shell meshes, read into a :class:`ShellModes` (paper Sec. VI).

Two sources (docs/fe-import.md describes both for a user of another tool):

* :func:`read_frd` -- CalculiX's result file ``.frd`` of a ``*FREQUENCY`` step written with
  ``*NODE FILE, OUTPUT=2D`` and ``U``: the nodes, the shell elements (S3, S4, S4R, S6, S8, S8R; the
  ``.frd`` knows them by shape: tr3, qu4, tr6, qu8), each mode's nodal displacement vector and its
  eigenvalue ``Omega^2`` (record ``1PGK``, 7 digits; the ``100C`` header's frequency in Hz has 6).
  Without ``OUTPUT=2D`` CalculiX writes the shells expanded into 3-D bricks (he20, he8, pe15): such a
  file is refused with the hint to add ``OUTPUT=2D`` (the expanded nodes are not mapped back).
* :func:`read_neutral` -- a mesh written by meshio (``.vtu``, or ``.xdmf`` with XML data) with the
  point data ``mode_1`` ... ``mode_N`` (n, 3) and the frequencies as point data ``frequencies_rad_s``
  or ``frequencies_hz`` of shape (n, N), every row the same (meshio writes field data to neither
  format); field data of that name and shape (N,), as VTK writes it, is read too.
  :func:`write_neutral` writes it.

:func:`write_plate_deck` writes a CalculiX input deck of a rectangular plate (the example's and the
tests' models).  Every reader raises :class:`~tricontact.sim.core.errors.InputError` with the file as
its value and one line saying what is wrong.
"""
from __future__ import annotations

import shutil
import subprocess
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import InputError

__all__ = ["ShellModes", "ELEMENT_KINDS", "read_frd", "read_neutral", "write_neutral", "read_shell_modes",
           "write_plate_deck", "run_calculix", "linear_triangles", "element_edges", "MESH_SUFFIXES"]

#: Element kinds a shell mesh may hold: kind -> nodes per element (corners counter-clockwise, then the
#: mid-side nodes of edges 1-2, 2-3, ...: CalculiX's and VTK's order, the same).
ELEMENT_KINDS = {"tri3": 3, "quad4": 4, "tri6": 6, "quad8": 8}
#: The ``.frd`` element type codes of the supported shells, and the CalculiX elements that give them.
_FRD_SHELLS = {7: ("tri3", "S3"), 9: ("quad4", "S4, S4R"), 8: ("tri6", "S6"), 10: ("quad8", "S8, S8R")}
#: The other ``.frd`` element codes, named in the refusal.
_FRD_OTHER = {1: "he8 (C3D8)", 2: "pe6 (C3D6)", 3: "te4 (C3D4)", 4: "he20 (C3D20)", 5: "pe15 (C3D15)",
              6: "te10 (C3D10)", 11: "be2 (B31)", 12: "be3 (B32)"}
_SOLID = {1, 2, 3, 4, 5, 6}
#: meshio cell types of the neutral format and their kinds.
_MESHIO = {"triangle": "tri3", "quad": "quad4", "triangle6": "tri6", "quad8": "quad8"}
#: File suffixes :func:`read_shell_modes` reads.
MESH_SUFFIXES = (".frd", ".vtu", ".xdmf")


@dataclass(frozen=True)
class ShellModes:
    """A tool's modal result on a shell mesh, as read (no check beyond the file's own form).

    nodes : (n, 3) float -- node coordinates, m.
    blocks : tuple of (kind, (E, k) int) -- elements by kind (:data:`ELEMENT_KINDS`), zero-based node rows.
    modes : (n, 3, NM) float -- nodal displacements (x, y, z) of each mode, m per sqrt(kg) m.
    frequencies : (NM,) float -- natural frequencies Omega, rad/s.
    source : str -- the file, for messages.
    """

    nodes: np.ndarray
    blocks: tuple
    modes: np.ndarray
    frequencies: np.ndarray
    source: str

    @property
    def n_modes(self) -> int:
        return self.modes.shape[2]


def _bad(path, reason):
    return InputError("plate.mode_file", str(path), reason)


def _fixed(lines, widths, path):
    """Fixed-width numeric columns of ``lines`` (all the same layout) as float (len(lines), len(widths)).

    The ``.frd`` runs its E12.5 fields together (``1.0E+00-5.0E-03``).  Integer fields and E12.5 fields
    of digits are decoded from their characters (exactly: an integer mantissa over a power of ten);
    a block with anything else (``NaN``, another layout) is parsed as text with a blank after every field.
    """
    total, k = sum(widths), len(widths)
    buf = np.frombuffer("".join(s.ljust(total)[:total] for s in lines).encode("ascii", "replace"), dtype=np.uint8)
    buf = buf.reshape(len(lines), total)
    out = np.empty((len(lines), k))
    at, fast = 0, True
    for j, w in enumerate(widths):
        f = buf[:, at:at + w]
        at += w
        if j == 0 or w != 12:                                   # the record key and integer fields
            d = f.astype(np.int64) - 48
            blank, minus = f == 32, f == 45
            if np.any(~blank & ~minus & ((d < 0) | (d > 9))):
                fast = False
                break
            d[blank | minus] = 0
            v = d @ (10 ** np.arange(w - 1, -1, -1, dtype=np.int64))
            out[:, j] = np.where(minus.any(axis=1), -v, v)
            continue
        digits = f[:, [1, 3, 4, 5, 6, 7, 10, 11]].astype(np.int64) - 48
        if (np.any((digits < 0) | (digits > 9)) or np.any(f[:, 2] != 46) or np.any(f[:, 8] != 69)
                or np.any((f[:, 0] != 32) & (f[:, 0] != 45)) or np.any((f[:, 9] != 43) & (f[:, 9] != 45))):
            fast = False
            break
        mant = digits[:, :6] @ (10 ** np.arange(5, -1, -1, dtype=np.int64))
        e = np.where(f[:, 9] == 45, -1, 1) * (10 * digits[:, 6] + digits[:, 7]) - 5
        big = np.minimum(np.abs(e), 22)                          # 10^k is exact in a float up to k = 22
        val = np.where(e >= 0, mant * 10.0 ** big, mant / 10.0 ** big)
        out[:, j] = np.where(f[:, 0] == 45, -val, val)
        for r in np.flatnonzero(np.abs(e) > 22):                 # the rare rest, as text
            out[r, j] = float(f[r].tobytes().decode("ascii"))
    if fast:
        return out
    spaced = np.full((len(lines), total + k), 32, dtype=np.uint8)
    at = 0
    for j, w in enumerate(widths):
        spaced[:, at + j:at + j + w] = buf[:, at:at + w]
        at += w
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)      # numpy warns, not raises, on a bad number
        try:
            vals = np.fromstring(spaced.tobytes().decode("ascii", "replace"), sep=" ")
        except (ValueError, DeprecationWarning):
            raise _bad(path, "has a malformed number in a data line of the .frd") from None
    if vals.size != len(lines) * k:
        raise _bad(path, "has a malformed data line in the .frd (a field is blank)")
    return vals.reshape(len(lines), k)


def read_frd(path) -> ShellModes:
    """Nodes, shell elements and modes of a CalculiX ``.frd`` (module docstring); ASCII format only."""
    path = Path(path)
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError as exc:
        raise _bad(path, f"cannot be read: {exc.strerror}") from None
    if not lines or not lines[0].startswith("    1C"):
        raise _bad(path, "is not a CalculiX .frd result file (its first line is not the 1C header)")
    ids = coords = None
    blocks, modes, freqs, other = {}, [], [], set()
    eig = None
    i, n = 0, len(lines)
    while i < n:
        s = lines[i]
        key = s[:6]
        if key == "    2C":              # nodes
            long = s[73:75].strip() != "0" if len(s) > 73 else True
            j = i + 1
            while j < n and lines[j].startswith(" -1"):
                j += 1
            if j == i + 1:
                raise _bad(path, "has an empty node block")
            w = 10 if long else 5
            tab = _fixed(lines[i + 1:j], (3, w, 12, 12, 12), path)
            ids, coords = tab[:, 1].astype(np.int64), tab[:, 2:5]
            i = j
        elif key == "    3C":            # elements
            i = _frd_elements(lines, i, blocks, other)
        elif s.startswith("    1PGK"):
            eig = float(s[8:].split()[0])
            i += 1
        elif s.startswith("  100C"):       # a result block
            try:
                ictype = int(s[56:58])
                value = float(s[12:24])
                long = s[73:75].strip() != "0" if len(s) > 73 else True
            except ValueError:
                raise _bad(path, f"has a malformed result header on line {i + 1}") from None
            name = lines[i + 1][5:13].strip() if i + 1 < n else ""
            j = i + 2
            while j < n and lines[j].startswith(" -5"):
                j += 1
            k = j
            while k < n and lines[k].startswith(" -1"):
                k += 1
            if name == "DISP":
                if ictype != 2:
                    what = {0: "static", 1: "time step", 3: "load step"}.get(ictype, f"type {ictype}")
                    raise _bad(path, f"holds a {what} result, not a modal one (run a *FREQUENCY step)")
                w = 10 if long else 5
                tab = _fixed(lines[j:k], (3, w, 12, 12, 12), path)
                modes.append((tab[:, 1].astype(np.int64), tab[:, 2:5]))
                freqs.append(np.sqrt(eig) if eig is not None and eig >= 0 else 2.0 * np.pi * value)
                eig = None
            i = k
        else:
            i += 1
    if ids is None:
        raise _bad(path, "has no node block (2C)")
    return _frd_shells(path, ids, coords, blocks, other, modes, np.array(freqs))


def _frd_elements(lines, i, blocks, other) -> int:
    """Read the element block (``3C``) at line ``i``: each element a ``-1`` line (number, type, group,
    material) and ``-2`` lines of node numbers.  Shells go to ``blocks`` (kind -> node-number lists), other
    types' numbers to ``other``.  Returns the line after the block."""
    s, n = lines[i], len(lines)
    w = 10 if (s[73:75].strip() != "0" if len(s) > 73 else True) else 5
    j = i + 1
    while j < n and lines[j].startswith(" -1"):
        etype = int(lines[j][3 + w:3 + w + 5])
        j += 1
        conn = []
        while j < n and lines[j].startswith(" -2"):
            body = lines[j][3:]
            conn += [int(body[k:k + w]) for k in range(0, len(body.rstrip()), w)]
            j += 1
        if etype in _FRD_SHELLS:
            kind = _FRD_SHELLS[etype][0]
            blocks.setdefault(kind, []).append(conn[:ELEMENT_KINDS[kind]])
        else:
            other.add(etype)
    return j


def _frd_shells(path, ids, coords, blocks, other, modes, freqs) -> ShellModes:
    """The shell mesh and modes of an ``.frd`` from its blocks as read: node numbers ``ids`` (N,) and
    ``coords`` (N, 3) m, ``blocks`` (kind -> node numbers), the other element types, ``modes`` (node numbers,
    (n, 3) displacements) and ``freqs`` (NM,) rad/s; refuses 3-D elements, other types and an empty result."""
    solid = sorted(other & _SOLID)
    if solid:
        names = ", ".join(_FRD_OTHER[t] for t in solid)
        raise _bad(path, f"has 3-D elements ({names}): CalculiX expanded the shells; write the modes with "
                         "*NODE FILE, OUTPUT=2D")
    if other:
        names = ", ".join(_FRD_OTHER.get(t, f"type {t}") for t in sorted(other))
        raise _bad(path, f"has unsupported element types ({names}); shells S3, S4, S4R, S6, S8, S8R are read")
    if not blocks:
        raise _bad(path, "has no elements")
    if not modes:
        raise _bad(path, "holds no modes (a *FREQUENCY step with *NODE FILE, OUTPUT=2D and U writes them)")
    row = np.full(ids.max() + 1, -1, dtype=np.int64)
    row[ids] = np.arange(ids.size)
    out_blocks = []
    for kind in ELEMENT_KINDS:
        if kind in blocks:
            conn = np.array(blocks[kind], dtype=np.int64)
            if conn.max() >= row.size or np.any(row[conn] < 0):
                raise _bad(path, f"has {kind} elements on nodes that are not in its node block")
            out_blocks.append((kind, row[conn]))
    # Only the nodes the shells use (a deck's reference nodes of other parts are not the plate).
    used = np.unique(np.concatenate([c.ravel() for _, c in out_blocks]))
    phi = np.zeros((ids.size, 3, len(modes)))
    for m, (nid, u) in enumerate(modes):
        if nid.max() >= row.size or np.any(row[nid] < 0):
            raise _bad(path, f"mode {m + 1} has displacements of nodes that are not in its node block")
        phi[row[nid], :, m] = u
    return _compact(coords, out_blocks, phi, freqs, used, str(path))


def _compact(coords, blocks, phi, freqs, used, source) -> ShellModes:
    new = np.full(coords.shape[0], -1, dtype=np.int64)
    new[used] = np.arange(used.size)
    return ShellModes(coords[used], tuple((k, new[c]) for k, c in blocks), phi[used], freqs, source)


def _mode_keys(point_data):
    keys = [k for k in point_data if k.startswith("mode_") and k[5:].isdigit()]
    return sorted(keys, key=lambda k: int(k[5:]))


def read_neutral(path) -> ShellModes:
    """A meshio mesh of the neutral format (module docstring; docs/fe-import.md)."""
    path = Path(path)
    try:
        import meshio
    except ImportError:
        raise _bad(path, "needs the package meshio to be read (pip install tricontact[fe])") from None
    try:
        mesh = meshio.read(path)
    except ModuleNotFoundError as exc:        # meshio's XDMF reader imports h5py even for XML data
        if path.suffix != ".xdmf":
            raise _bad(path, f"needs the package {exc.name} to be read") from None
        mesh = _read_xdmf_xml(path, meshio)
    except Exception as exc:  # meshio raises many kinds for a broken file
        raise _bad(path, f"cannot be read by meshio: {exc}") from None
    blocks, bad = [], set()
    for cb in mesh.cells:
        if cb.type in _MESHIO:
            blocks.append((_MESHIO[cb.type], np.asarray(cb.data, dtype=np.int64)))
        elif cb.type not in ("vertex", "line", "line3"):
            bad.add(cb.type)
    if bad:
        raise _bad(path, f"has unsupported cell types ({', '.join(sorted(bad))}); shells triangle, quad, "
                         "triangle6, quad8 are read")
    if not blocks:
        raise _bad(path, "has no shell cells (triangle, quad, triangle6, quad8)")
    keys = _mode_keys(mesh.point_data)
    if not keys:
        raise _bad(path, "holds no modes (point data mode_1 ... mode_N)")
    if [int(k[5:]) for k in keys] != list(range(1, len(keys) + 1)):
        raise _bad(path, f"its mode keys must run mode_1 ... mode_{len(keys)} without a gap")
    pts = np.asarray(mesh.points, dtype=float)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    phi = np.empty((pts.shape[0], 3, len(keys)))
    for m, k in enumerate(keys):
        u = np.asarray(mesh.point_data[k], dtype=float)
        if u.shape != (pts.shape[0], 3):
            raise _bad(path, f"point data {k} has shape {u.shape}, not ({pts.shape[0]}, 3)")
        phi[:, :, m] = u
    freq = _frequencies(mesh, len(keys), path)
    used = np.unique(np.concatenate([c.ravel() for _, c in blocks]))
    if used.min() < 0 or used.max() >= pts.shape[0]:
        raise _bad(path, "has cells on points it does not have")
    order = {k: i for i, k in enumerate(ELEMENT_KINDS)}
    blocks.sort(key=lambda b: order[b[0]])
    merged = []
    for kind in ELEMENT_KINDS:
        parts = [c for k, c in blocks if k == kind]
        if parts:
            merged.append((kind, np.concatenate(parts)))
    return _compact(pts, merged, phi, freq, used, str(path))


#: XDMF topology types of the neutral format and their meshio cell types.
_XDMF_TYPES = {"Triangle": "triangle", "Quadrilateral": "quad", "Triangle_6": "triangle6",
               "Quadrilateral_8": "quad8", "Tri_6": "triangle6", "Quad_8": "quad8"}


def _read_xdmf_xml(path, meshio):
    """An XDMF file whose data items are all XML, read without h5py: one uniform grid, its topology,
    geometry and node attributes, as a meshio Mesh."""
    import xml.etree.ElementTree as ET

    try:
        grid = ET.parse(path).getroot().find("Domain/Grid")
    except ET.ParseError as exc:
        raise _bad(path, f"is not XML: {exc}") from None
    if grid is None:
        raise _bad(path, "has no Domain/Grid")

    def data(el, dtype):
        item = el.find("DataItem") if el is not None else None
        if item is None:
            raise _bad(path, f"lacks a DataItem in {getattr(el, 'tag', 'its grid')}")
        if item.get("Format", "XML") != "XML":
            raise _bad(path, f"holds {item.get('Format')} data, which needs h5py; write the XDMF with XML data")
        dims = [int(v) for v in item.get("Dimensions", "").split()]
        vals = np.array(item.text.split(), dtype=dtype)
        return vals.reshape(dims) if dims and int(np.prod(dims)) == vals.size else vals

    topo = grid.find("Topology")
    kind = topo.get("TopologyType", topo.get("Type")) if topo is not None else None
    if kind not in _XDMF_TYPES:
        raise _bad(path, f"has the topology {kind!r}; one of {', '.join(_XDMF_TYPES)} is read without h5py")
    pts = data(grid.find("Geometry"), float)
    point_data = {a.get("Name"): data(a, float) for a in grid.findall("Attribute") if a.get("Center") == "Node"}
    geometry = grid.find("Geometry")
    width = 2 if geometry is not None and geometry.get("GeometryType", geometry.get("Type")) == "XY" else 3
    return meshio.Mesh(pts.reshape(-1, width), [(_XDMF_TYPES[kind], data(topo, np.int64))], point_data=point_data)


def _frequencies(mesh, nm, path):
    found = {}
    for key, scale in (("frequencies_rad_s", 1.0), ("frequencies_hz", 2.0 * np.pi)):
        for store in (mesh.field_data, mesh.point_data):
            if key in store:
                v = np.asarray(store[key], dtype=float)
                if store is mesh.point_data:        # every point carries the list
                    v = v.reshape(v.shape[0], -1)
                    if not np.all(v == v[:1]):
                        raise _bad(path, f"point data {key} must hold the same frequencies on every point")
                    v = v[0]
                found[key] = v.ravel() * scale
    if len(found) != 1:
        raise _bad(path, "must hold its frequencies in exactly one of frequencies_rad_s, frequencies_hz "
                         f"(found {', '.join(found) or 'neither'})")
    freq = next(iter(found.values()))
    if freq.shape != (nm,):
        raise _bad(path, f"has {freq.size} frequencies for its {nm} modes")
    return freq


def write_neutral(path, shell: ShellModes) -> None:
    """Write ``shell`` in the neutral format: ``.vtu`` through meshio, ``.xdmf`` as XML (one cell kind)."""
    path = Path(path)
    names = {v: k for k, v in _MESHIO.items()}
    point_data = {f"mode_{m + 1}": shell.modes[:, :, m] for m in range(shell.n_modes)}
    point_data["frequencies_rad_s"] = np.ascontiguousarray(
        np.broadcast_to(shell.frequencies, (shell.nodes.shape[0], shell.n_modes)))
    if path.suffix == ".vtu":
        import meshio

        cells = [(names[k], c) for k, c in shell.blocks]
        meshio.write(path, meshio.Mesh(shell.nodes, cells, point_data=point_data))
        return
    if path.suffix != ".xdmf" or len(shell.blocks) != 1:
        raise InputError("path", str(path), "must end in .vtu, or in .xdmf for a mesh of one cell kind")
    kind, conn = shell.blocks[0]
    xdmf_type = {"tri3": "Triangle", "quad4": "Quadrilateral", "tri6": "Triangle_6", "quad8": "Quadrilateral_8"}

    def item(a, fmt):
        a = np.asarray(a)
        dims = " ".join(str(d) for d in a.shape)
        nt = "Int" if a.dtype.kind in "iu" else "Float"
        body = "\n".join(" ".join(fmt % v for v in r) for r in a.reshape(a.shape[0], -1))
        return f'<DataItem DataType="{nt}" Dimensions="{dims}" Format="XML" Precision="8">\n{body}\n</DataItem>'

    parts = [f'<Topology TopologyType="{xdmf_type[kind]}" NumberOfElements="{conn.shape[0]}">'
             f"{item(conn, '%d')}</Topology>", f'<Geometry GeometryType="XYZ">{item(shell.nodes, "%.17g")}</Geometry>']
    for k, v in point_data.items():
        kind_attr = "Vector" if v.shape[1] == 3 and k.startswith("mode_") else "Matrix"
        parts.append(f'<Attribute Name="{k}" AttributeType="{kind_attr}" Center="Node">{item(v, "%.17g")}</Attribute>')
    path.write_text('<?xml version="1.0"?>\n<Xdmf Version="3.0">\n<Domain>\n<Grid Name="modes" GridType="Uniform">\n'
                    + "\n".join(parts) + "\n</Grid>\n</Domain>\n</Xdmf>\n")


#: Each element kind split into linear triangles through all its nodes (local node numbers, counter-clockwise
#: as the element): a quadratic element's mid-side nodes become vertices (tri6: 4 triangles, quad8: the four
#: corner triangles and the quad of the mid-side nodes as two).
LINEAR_SPLIT = {"tri3": ((0, 1, 2),), "quad4": ((0, 1, 2), (0, 2, 3)),
                "tri6": ((0, 3, 5), (3, 1, 4), (5, 4, 2), (3, 4, 5)),
                "quad8": ((0, 4, 7), (4, 1, 5), (5, 2, 6), (6, 3, 7), (4, 5, 6), (4, 6, 7))}


def linear_triangles(blocks) -> np.ndarray:
    """The mesh's elements (``ShellModes.blocks``) as linear triangles on its own nodes, (T, 3) int, node
    rows, counter-clockwise as the elements (:data:`LINEAR_SPLIT`): what a viewer draws."""
    out = [conn[:, list(tri)] for kind, conn in blocks for tri in LINEAR_SPLIT[kind]]
    return np.concatenate(out).astype(np.int64) if out else np.zeros((0, 3), dtype=np.int64)


#: Each element kind's outline as a loop of its local nodes (corners and mid-side nodes in turn).
OUTLINE = {"tri3": (0, 1, 2), "quad4": (0, 1, 2, 3), "tri6": (0, 3, 1, 4, 2, 5), "quad8": (0, 4, 1, 5, 2, 6, 3, 7)}


def element_edges(blocks) -> np.ndarray:
    """The elements' outlines as straight segments between consecutive nodes, each once, (S, 2) int node
    rows (a quadratic element's edge is two segments, through its mid-side node)."""
    out = [np.stack([conn[:, list(loop)], conn[:, list(loop[1:] + loop[:1])]], axis=2).reshape(-1, 2)
           for kind, conn in blocks for loop in (OUTLINE[kind],)]
    if not out:
        return np.zeros((0, 2), dtype=np.int64)
    return np.unique(np.sort(np.concatenate(out), axis=1), axis=0).astype(np.int64)


def read_shell_modes(path) -> ShellModes:
    """:func:`read_frd` or :func:`read_neutral` by the file's suffix (:data:`MESH_SUFFIXES`)."""
    path = Path(path)
    if not path.is_file():
        raise _bad(path, "does not exist")
    if path.suffix == ".frd":
        return read_frd(path)
    if path.suffix in (".vtu", ".xdmf"):
        return read_neutral(path)
    raise _bad(path, f"has the suffix {path.suffix!r}; modes are read from .npz, {', '.join(MESH_SUFFIXES)}")


def write_plate_deck(path, plate, elements, n_modes, kind="S8R", jitter=0.0, seed=0, edges="held",
                     in_plane_shear_modulus=None) -> None:
    """A CalculiX input deck of a uniform rectangular plate, simply supported, for its ``n_modes`` lowest modes.

    ``plate`` is ``(length_x, length_y, thickness, density, youngs_modulus, poisson_ratio)`` (m, m, m, kg/m^3,
    Pa, 1), as a scene's ``[plate]`` has them.

    ``elements`` (nx, ny) rectangles, as ``kind`` "S8R"/"S8"/"S4"/"S4R" elements or, for "S6"/"S3", each
    split into two triangles.  ``jitter`` moves every inner corner node by up to that fraction of an
    element side (seeded), with straight edges (the mid-side nodes at the middle).  The edges hold
    ``w = 0`` and the in-plane displacements (the bending modes do not depend on the latter).  The step
    writes ``*NODE FILE, OUTPUT=2D`` and ``U``, which :func:`read_frd` reads.

    A deck with in-plane modes among its lowest: ``in_plane_shear_modulus`` G12, Pa, makes the material
    orthotropic in the plate's plane (``*ELASTIC, TYPE=ENGINEERING CONSTANTS``: E and nu in every
    direction, the transverse shear moduli ``E / (2 (1 + nu))``, the in-plane one G12), so a soft G12
    brings the membrane shear modes down among the bending modes (the twisting rigidity is then
    ``G12 h^3 / 12``).  ``edges="sliding"`` holds ``w`` and the in-plane displacement along each edge
    only (the one normal to it free, and no normal stress): the plate's membrane modes are then
    ``u = A cos(i pi x/a) sin(k pi y/b), v = B sin(i pi x/a) cos(k pi y/b)``, as its bending modes
    ``sin sin``.  (CalculiX's ``OUTPUT=2D`` writes a shell node's displacement as the mean of its
    expanded nodes, the mid-surface's whatever ``*SHELL SECTION, OFFSET``: a flat plate's bending modes
    have no in-plane displacement there.)
    """
    length_x, length_y, thickness, density, youngs_modulus, poisson_ratio = plate
    nx, ny = elements
    if edges not in ("held", "sliding"):
        raise InputError("edges", edges, 'must be "held" (w and the in-plane displacements) or "sliding" '
                                         "(w and the in-plane displacement along the edge)")
    if in_plane_shear_modulus is not None and not in_plane_shear_modulus > 0:
        raise InputError("in_plane_shear_modulus", in_plane_shear_modulus, "must be > 0 Pa (or None: isotropic)")
    quad, quadratic = kind in ("S8R", "S8", "S4", "S4R"), kind in ("S8R", "S8", "S6")
    if kind not in ("S8R", "S8", "S4", "S4R", "S6", "S3"):
        raise InputError("kind", kind, "must be one of S3, S4, S4R, S6, S8, S8R")
    r = 2 if quadratic else 1
    gx = np.linspace(0.0, length_x, r * nx + 1)
    gy = np.linspace(0.0, length_y, r * ny + 1)
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    if jitter:
        rng = np.random.default_rng(seed)
        inner = np.zeros(X.shape, dtype=bool)
        inner[r:-r:r, r:-r:r] = True
        X[inner] += jitter * length_x / nx * rng.uniform(-1, 1, inner.sum())
        Y[inner] += jitter * length_y / ny * rng.uniform(-1, 1, inner.sum())
        if quadratic:              # mid-side and centre nodes at the middle of the moved corners
            X[1::2, :] = 0.5 * (X[:-1:2, :] + X[2::2, :])
            Y[1::2, :] = 0.5 * (Y[:-1:2, :] + Y[2::2, :])
            X[:, 1::2] = 0.5 * (X[:, :-1:2] + X[:, 2::2])
            Y[:, 1::2] = 0.5 * (Y[:, :-1:2] + Y[:, 2::2])
            if not quad:            # a triangle's diagonal mid-side node: the middle of that diagonal
                X[1::2, 1::2] = 0.5 * (X[:-1:2, :-1:2] + X[2::2, 2::2])
                Y[1::2, 1::2] = 0.5 * (Y[:-1:2, :-1:2] + Y[2::2, 2::2])
    used = np.ones(X.shape, dtype=bool)
    if quad and quadratic:
        used[1::2, 1::2] = False          # the 8-node elements have no centre node
    num = np.zeros(X.shape, dtype=np.int64)
    num[used] = np.arange(1, used.sum() + 1)
    elems = []
    for j in range(ny):
        for i in range(nx):
            I, J = r * i, r * j
            if quad and quadratic:
                elems.append([num[I, J], num[I + 2, J], num[I + 2, J + 2], num[I, J + 2], num[I + 1, J],
                              num[I + 2, J + 1], num[I + 1, J + 2], num[I, J + 1]])
            elif quad:
                elems.append([num[I, J], num[I + 1, J], num[I + 1, J + 1], num[I, J + 1]])
            elif quadratic:
                a, b, c, d = num[I, J], num[I + 2, J], num[I + 2, J + 2], num[I, J + 2]
                elems.append([a, b, c, num[I + 1, J], num[I + 2, J + 1], num[I + 1, J + 1]])
                elems.append([a, c, d, num[I + 1, J + 1], num[I + 1, J + 2], num[I, J + 1]])
            else:
                a, b, c, d = num[I, J], num[I + 1, J], num[I + 1, J + 1], num[I, J + 1]
                elems += [[a, b, c], [a, c, d]]
    edge = np.zeros(X.shape, dtype=bool)
    edge[[0, -1], :] = edge[:, [0, -1]] = True
    out = ["** A simply supported rectangular plate for its modes (tricontact, docs/fe-import.md)", "*NODE, NSET=NALL"]
    out += [f"{num[i, j]}, {X[i, j]:.15g}, {Y[i, j]:.15g}, 0" for j in range(X.shape[1]) for i in range(X.shape[0])
            if used[i, j]]
    out.append(f"*ELEMENT, TYPE={kind}, ELSET=PLATE")
    out += [f"{e + 1}, " + ", ".join(str(v) for v in nodes) for e, nodes in enumerate(elems)]
    sets = {"EDGES": edge}
    if edges == "sliding":
        sets["XEDGES"], sets["YEDGES"] = np.zeros_like(edge), np.zeros_like(edge)
        sets["XEDGES"][[0, -1], :] = True                 # x = 0, a: v held
        sets["YEDGES"][:, [0, -1]] = True                 # y = 0, b: u held
    for name, nodes in sets.items():
        out.append(f"*NSET, NSET={name}")
        ev = sorted(num[nodes & used].tolist())
        out += [", ".join(str(v) for v in ev[k:k + 16]) + "," for k in range(0, len(ev), 16)]
    out += ["*BOUNDARY", *(["EDGES, 1, 3"] if edges == "held" else ["EDGES, 3, 3", "XEDGES, 2, 2", "YEDGES, 1, 1"])]
    E, nu = f"{youngs_modulus:.15g}", f"{poisson_ratio:.15g}"
    if in_plane_shear_modulus is None:
        out += ["*MATERIAL, NAME=PLATE", "*ELASTIC", f"{E}, {nu}"]
    else:                   # E1, E2, E3, nu12, nu13, nu23, G12, G13, G23 (eight to a line)
        g = f"{youngs_modulus / (2.0 * (1.0 + poisson_ratio)):.15g}"
        out += ["*MATERIAL, NAME=PLATE", "*ELASTIC, TYPE=ENGINEERING CONSTANTS",
                f"{E}, {E}, {E}, {nu}, {nu}, {nu}, {in_plane_shear_modulus:.15g}, {g}", g]
    out += ["*DENSITY", f"{density:.15g}", "*SHELL SECTION, ELSET=PLATE, MATERIAL=PLATE", f"{thickness:.15g}",
            "*STEP", "*FREQUENCY", f"{int(n_modes)}", "*NODE FILE, OUTPUT=2D", "U", "*END STEP"]
    Path(path).write_text("\n".join(out) + "\n")


#: Longest a CalculiX run may take, s (a 100-mode 32 x 32 S8R model takes seconds).
CALCULIX_TIMEOUT = 600.0


def run_calculix(deck) -> Path:
    """Solve the CalculiX input deck ``deck`` (``NAME.inp``) with ``ccx NAME`` in its folder, and return its
    result ``NAME.frd`` beside it.  ``FileNotFoundError`` where ``ccx`` is not on PATH (Debian:
    ``apt-get install calculix-ccx``); ``subprocess.CalledProcessError`` where it fails."""
    deck = Path(deck)
    ccx = shutil.which("ccx")
    if ccx is None:
        raise FileNotFoundError("ccx (CalculiX) is not on PATH: apt-get install calculix-ccx")
    subprocess.run([ccx, deck.stem], cwd=deck.parent, check=True, capture_output=True, timeout=CALCULIX_TIMEOUT)
    return deck.with_suffix(".frd")
