"""The truss drawn as a truss (:mod:`tricontact.app.truss_view`): its undeformed geometry, its deformation
against the body's own displacements, and the painter drawing it in place frame after frame.

Each tolerance is a named constant with its reason.
"""
import numpy as np
import pytest

from tricontact.app.painter import FIGURE_RAIL_COLOUR, MEMBER_COLOUR, MEMBER_PREFIX, colour_map
from tricontact.app.plate_view import RAIL_LIFT, drawn_contact_points
from tricontact.app.truss_view import (BATTENS, CHORDS, DIAGONALS, bay_count, figure_of_model, truss_figure,
                                       truss_members)
from tricontact.sim import build_model, load_scene, material_points
from tricontact.sim.contact.constraints import plate_surface

from .conftest import wait_until

#: Undeformed geometry: node coordinates are sums and products of the scene's lengths (50 m, 4.6 m,
#: 2.3 m) and i / bays: a few ulps of 50 m (7e-15 m each).
GEOMETRY_TOL = 1e-12
#: The figure's node displacement against the body's closed forms evaluated here in another order
#: (each family's formula from the truss module's table): rounding of double products, relative to
#: the largest displacement of the mode.
DISPLACEMENT_RTOL = 1e-12
#: Drawn minus reference coordinates: subtracting a 50 m coordinate loses its ulp, 7e-15 m.
COORDINATE_TOL = 1e-12
#: Positions travel as float32 (viser's buffers): 50 m to ~4e-6 m.
FLOAT32_TOL = 1e-5
#: A drawn foot against the drawn rail under it, as a fraction of the rail's drawn height range: the rail
#: is drawn straight between grid vertices (2.5 m apart at grid 21) over a smooth deflection, whose
#: chord error over one segment is well under 0.1 % of the range; a larger gap is a foot drawn off the rail.
FOOT_ON_RAIL_FRACTION = 1e-3
#: A modal amplitude that, at the truss's view exaggeration (1e5), moves the drawn truss by
#: decimetres: sqrt(kg) m or sqrt(kg m^2) rad.
AMPLITUDE = 1e-3
EXAGGERATION = 1e5


@pytest.fixture(scope="module")
def truss():
    return build_model(load_scene("mt-truss"))


def _lengths(figure, name):
    group = next(g for g in figure.groups if g.name == name)
    ends = figure.reference[group.members]
    return group, np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)


def test_undeformed_truss_has_the_bodys_dimensions_and_square_bays(truss):
    scene = truss.scene
    L, W, d = scene.plate.length_x, scene.plate.length_y, scene.truss.axis_depth
    fig = figure_of_model(truss)
    assert fig.bays == bay_count(L, W, 2 * d) == 11 and fig.bay_length == pytest.approx(L / 11)
    assert (fig.width, fig.depth) == (W, 2 * d)
    ref = fig.reference
    assert ref[:, 0].min() == 0.0 and ref[:, 0].max() == pytest.approx(L, abs=GEOMETRY_TOL)
    # four chords, each straight: at one corner (y, z) of the section, x from 0 to L in equal bays
    chords, lengths = _lengths(fig, CHORDS)
    assert len(chords.members) == 4 * fig.bays
    np.testing.assert_allclose(lengths, fig.bay_length, rtol=0, atol=GEOMETRY_TOL)
    corners = set()
    for c in range(4):
        line = ref[np.r_[chords.members[c::4, 0], chords.members[c::4, 1][-1:]]]   # the chord's nodes in order
        assert np.ptp(line[:, 1]) == 0.0 and np.ptp(line[:, 2]) == 0.0          # straight, along x
        np.testing.assert_allclose(np.diff(line[:, 0]), fig.bay_length, rtol=0, atol=GEOMETRY_TOL)
        corners.add((line[0, 1], line[0, 2]))
    assert corners == {(0.0, 0.0), (W, 0.0), (W, -2 * d), (0.0, -2 * d)}   # the rail face's edges and the bottom
    # battens go round every station's section; diagonals span one bay across one side
    battens, lengths = _lengths(fig, BATTENS)
    assert len(battens.members) == 4 * (fig.bays + 1)
    np.testing.assert_allclose(np.ptp(ref[battens.members][:, :, 0], axis=1), 0.0, atol=GEOMETRY_TOL)
    np.testing.assert_allclose(np.sort(lengths)[[0, -1]], [min(W, 2 * d), max(W, 2 * d)], atol=GEOMETRY_TOL)
    diagonals, lengths = _lengths(fig, DIAGONALS)
    assert len(diagonals.members) == 4 * fig.bays
    np.testing.assert_allclose(lengths, np.hypot(fig.bay_length, W), atol=GEOMETRY_TOL)   # W = 2 d: square section
    # the rails lie on the rail face between its edge chords
    assert 0.0 < scene.rails.rail1_y < scene.rails.rail2_y < W


def test_members_join_neighbouring_stations_and_alternate():
    chords, battens, diagonals = truss_members(3)
    assert chords.shape == (12, 2) and battens.shape == (16, 2) and diagonals.shape == (12, 2)
    assert np.all(chords[:, 1] - chords[:, 0] == 4)                         # same corner, next station
    assert np.all(battens // 4 == battens[:, :1] // 4)                      # within one station
    assert np.all(np.abs(diagonals[:, 1] // 4 - diagonals[:, 0] // 4) == 1)
    assert tuple(diagonals[0]) == (0, 5) and tuple(diagonals[4]) == (5, 8)  # bay 0 rises, bay 1 falls


def _section_displacement(basis, d, points, j):
    """The displacement (P, 3) of points (P, 3) per unit of mode j, from the truss module's table
    (rigid section, offset (0, Y, d + z) from the axis; tricontact.sim.bodies.truss's docstring)."""
    mode = basis.modes[j]
    f, f1 = basis.axial_functions(points[:, 0])[:2, :, j]
    Y, Z = points[:, 1] - basis.length_y / 2, d + points[:, 2]
    zero = np.zeros_like(f)
    if mode.family == "z":                    # w = f, psi = (0, -w', 0)
        return np.column_stack([-Z * f1, zero, f])
    if mode.family == "y":                    # v = f, psi = (0, 0, v')
        return np.column_stack([-Y * f1, f, zero])
    return np.column_stack([zero, -Z * f, Y * f])   # torsion: theta = f, psi = (theta, 0, 0)


def test_one_mode_moves_every_node_by_the_bodys_displacement_times_the_exaggeration(truss):
    basis, d = truss.basis, truss.scene.truss.axis_depth
    fig = truss_figure(basis, d)
    for j in range(truss.n_modes):
        eta = np.zeros(truss.n_modes)
        eta[j] = AMPLITUDE
        u = AMPLITUDE * _section_displacement(basis, d, fig.reference, j)
        drawn = fig.nodes(eta, EXAGGERATION) - fig.reference
        scale = EXAGGERATION * np.abs(u).max()
        np.testing.assert_allclose(drawn, EXAGGERATION * u, rtol=0, atol=DISPLACEMENT_RTOL * scale + COORDINATE_TOL,
                                   err_msg=basis.labels[j])
        np.testing.assert_allclose(fig.normal_deflection(eta), u[:, 2], rtol=0, atol=DISPLACEMENT_RTOL * scale)
    # the bottom chords move opposite to the face along x in bending z (the section turns about the axis)
    eta = np.zeros(truss.n_modes)
    eta[basis.labels.index("z1")] = AMPLITUDE
    u = fig.nodes(eta) - fig.reference
    top, bottom = fig.reference[:, 2] == 0.0, fig.reference[:, 2] < 0.0
    np.testing.assert_allclose(u[bottom, 0], -u[top, 0], rtol=0, atol=COORDINATE_TOL)


def test_face_nodes_are_drawn_where_the_contacts_see_the_face(truss):
    """A node on the rail face (z = 0) at k = 1 is the deformed face point the contact code sees
    (plate_surface), and at any k it is drawn where a contact point there is drawn."""
    fig = figure_of_model(truss)
    eta = np.random.default_rng(5).normal(0.0, AMPLITUDE, truss.n_modes)
    face = np.flatnonzero(fig.reference[:, 2] == 0.0)
    nodes1, nodes_k = fig.nodes(eta), fig.nodes(eta, EXAGGERATION)
    for n in face[::5]:
        x, y = fig.reference[n, :2]
        xi = np.array([10.0, 12.4, x, y])                                    # C1 at the node
        S = plate_surface(truss, xi, eta).S
        np.testing.assert_allclose(nodes1[n], S[2], rtol=0, atol=COORDINATE_TOL)
        drawn = drawn_contact_points(S, material_points(truss, xi), EXAGGERATION)[2]
        np.testing.assert_allclose(nodes_k[n], drawn, rtol=0, atol=EXAGGERATION * COORDINATE_TOL)


def _drawn(app, predicate, what):
    return wait_until(lambda: (s := app.runner.latest()).model is not None and predicate(s)
                      and app.scene_writer.stats.last_frame_seq >= s.seq and s, what=what)


def test_the_truss_scene_draws_the_truss_and_updates_it_in_place(make_app):
    app = make_app(load_scene("mt-truss"), grid=21, time_scale=20.0)
    writer, g = app.scene_writer, app.gui
    _drawn(app, lambda s: s.t > 0.1, "the first frames")
    painter = writer.painter
    fig = painter.figure
    handles = {grp.name: painter.nodes[MEMBER_PREFIX + grp.name] for grp in fig.groups}
    assert set(handles) == {CHORDS, BATTENS, DIAGONALS}
    assert "plate" not in painter.nodes and "colours" not in painter.nodes      # no flat strip
    names = [h.name for h in list(painter.nodes.values()) + painter.cart_nodes]
    assert "/truss/chords" in names and not any("plate" in name for name in names), names
    assert tuple(painter.nodes["rails"].colors) == FIGURE_RAIL_COLOUR
    # while the drive moves the transporter (from t = 5 s) the members move, in the same nodes
    first = handles[CHORDS].points.copy()
    _drawn(app, lambda s: s.t > 8.0 and np.any(s.q[6:]), "the drive bending the truss")
    wait_until(lambda: not np.array_equal(handles[CHORDS].points, first), what="the chords to move")
    assert all(painter.nodes[MEMBER_PREFIX + name] is h for name, h in handles.items())   # updated, not re-added
    # paused, one frame's members are the figure of that frame's state, at the view's exaggeration
    g.play.value = True
    snap = _drawn(app, lambda s: not s.playing, "paused")
    snap = _drawn(app, lambda s: s.seq > snap.seq + 1, "a paused frame drawn")
    k = float(g.exaggeration.value)
    nodes = fig.nodes(snap.q[6:], k)
    for grp in fig.groups:
        np.testing.assert_allclose(handles[grp.name].points, fig.segments(grp, nodes), rtol=0, atol=FLOAT32_TOL)
    assert np.abs(nodes - fig.reference).max() > 100 * FLOAT32_TOL                # visibly deformed
    # deflection colours on the members, or their plain colour
    limit = writer.view_settings().colour_limit
    w = fig.normal_deflection(snap.q[6:])
    chords = next(grp for grp in fig.groups if grp.name == CHORDS)
    expect = colour_map(fig.segment_values(chords, w).ravel(), limit, linear=True).reshape(-1, 2, 3)
    assert np.all(np.abs(handles[CHORDS].colors.astype(int) - expect.astype(int)) <= 1)   # the map's rounding
    g.show_colours.value = False
    _drawn(app, lambda s: s.seq > snap.seq + 3, "frames without colours")
    assert tuple(handles[CHORDS].colors) == MEMBER_COLOUR
    # the feet are drawn on the drawn rails (A and B on rail 1, at the rails' height less their lift)
    frame = writer._frame(app.runner.latest())
    feet = drawn_contact_points(frame.points[:3], material_points(frame.model, frame.xi), k)
    rails = painter.nodes["rails"].points
    nx = len(writer._grid.xs)
    rail1 = np.concatenate([rails[:nx - 1, 0], rails[nx - 2:nx - 1, 1]])
    for foot in feet[:2]:
        z = np.interp(foot[0], rail1[:, 0], rail1[:, 2])
        gap = abs(foot[2] - (z - RAIL_LIFT))
        print(f"foot gap {gap:.3e} m of a drawn rail height range {np.ptp(rail1[:, 2]):.3e} m")
        assert gap < FOOT_ON_RAIL_FRACTION * np.ptp(rail1[:, 2]) + FLOAT32_TOL
