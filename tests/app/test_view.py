"""A correct, legible picture, read back from the scene writer's nodes (no browser): force arrows
scaled to the run with their legend, the deflection colours and their bar, the trace on the drawn
surface, and the per-browser camera views.

Each tolerance is a named constant with its reason.
"""
import contextlib

import numpy as np
import pytest

from tricontact.app.painter import COOL_WARM, TRACE_LIFT, colour_map, srgb_to_linear, surface_at
from tricontact.app.plate_view import RAIL_LIFT
from tricontact.app.scene_writer import ARROW_FRACTION, arrow_scale, camera_view, colour_limit
from tricontact.app.units import si

from .conftest import wait_until

#: Moreland's cool-warm is symmetric in CIE L* by design; its nine control points, interpolated in
#: RGB, keep it within 1.9 (measured).
LSTAR_SYMMETRY = 2.5
#: Positions travel as float32 (viser's buffers): 25 m to ~2e-6 m.
FLOAT32_TOL = 1e-5


def drawn(app, predicate, what):
    """Wait until the scene writer has drawn a snapshot for which ``predicate(snapshot)`` holds."""
    return wait_until(lambda: (s := app.runner.latest()).model is not None and predicate(s)
                      and app.scene_writer.stats.last_frame_seq >= s.seq and s, what=what)


def test_the_colour_map_is_symmetric_about_zero_and_perceptual_at_its_ends():
    w = np.linspace(-1.0, 1.0, 41)
    c = colour_map(w, 1.0).astype(int)
    np.testing.assert_array_equal(c[20], COOL_WARM[4])                      # zero: the map's grey
    np.testing.assert_array_equal(c[0], COOL_WARM[0])
    np.testing.assert_array_equal(c[-1], COOL_WARM[-1])
    np.testing.assert_array_equal(colour_map([5.0, -5.0], 1.0), colour_map([1.0, -1.0], 1.0))   # clipped
    Y = srgb_to_linear(c / 255.0) @ np.array([0.2126, 0.7152, 0.0722])    # relative luminance (sRGB)
    L = 116.0 * np.cbrt(Y) - 16.0                                           # CIE L* (all above the toe here)
    assert np.abs(L - L[::-1]).max() < LSTAR_SYMMETRY                       # as light below zero as above
    assert np.all(np.diff(L[:21]) > 0) and np.all(np.diff(L[20:]) < 0)      # lightness rises to zero, then falls
    assert colour_limit(0.304) == pytest.approx(0.31) and colour_limit(2.5e-6) == pytest.approx(2.5e-6)


def test_arrows_are_scaled_to_the_run_with_a_legend(make_app):
    app = make_app(grid=21, time_scale=10.0)
    snap = drawn(app, lambda s: s.t > 3.0 and "fA_z" in s.readout, "forces drawn")
    writer = app.scene_writer
    size = writer.painter.size()
    f_max = writer._largest_force
    n_per_m = arrow_scale(f_max, size)
    assert ARROW_FRACTION * size / 2.5 < f_max / n_per_m <= ARROW_FRACTION * size   # 1-2-5 steps: within 2.5x
    wait_until(lambda: app.gui.legend.content == f"arrows: 1 m = {si(n_per_m, 'N')}", what="the legend")
    snap = drawn(app, lambda s: "fA_z" in s.readout, "a frame with forces")
    arrows = writer.painter.nodes["forces"].points
    forces = np.array([[snap.readout[f"f{p}_{c}"] for c in "xyz"] for p in "ABC"])
    lengths = np.linalg.norm(arrows[:, 1] - arrows[:, 0], axis=1)
    scale = 1.0 / arrow_scale(writer._largest_force, size)
    np.testing.assert_allclose(lengths, np.linalg.norm(forces, axis=1) * scale, rtol=FLOAT32_TOL)


def test_the_surface_is_coloured_by_its_deflection_with_a_bar_in_metres(make_app):
    app = make_app(grid=21, time_scale=10.0)
    drawn(app, lambda s: s.t > 1.0, "t > 1 s")
    writer, g = app.scene_writer, app.gui
    g.play.value = True                           # paused: every frame draws the same state
    snap = drawn(app, lambda s: not s.playing, "paused")
    snap = drawn(app, lambda s: s.seq > snap.seq + 1, "a paused frame drawn")
    node = writer.painter.nodes["colours"]
    assert node.visible and g.show_colours.value
    grid = writer._grid
    k = float(g.exaggeration.value)
    V = writer.painter.last_vertices
    w = V[:, 2] / k
    limit = writer.view_settings().colour_limit
    ends = node.points.reshape(-1, 3).copy()
    colours = node.colors.reshape(-1, 3).copy()
    V = writer.painter.last_vertices.copy()
    w = V[:, 2] / k
    # every coloured line end lies on a grid vertex and has that vertex's colour
    nx, ny = len(grid.xs), len(grid.ys)
    ix = np.rint(ends[:, 0] / (grid.xs[1] - grid.xs[0])).astype(int)
    iy = np.rint(ends[:, 1] / (grid.ys[1] - grid.ys[0])).astype(int)
    vertex = ix * ny + iy
    np.testing.assert_allclose(ends[:, 2], V[vertex, 2] + RAIL_LIFT / 2, atol=FLOAT32_TOL)   # on the surface
    # within one frame's lag the limit may have grown: compare against the frame's own limit
    expect = colour_map(w[vertex], limit, linear=True)
    assert np.all(np.abs(colours.astype(int) - expect.astype(int)) <= 1)   # rounding of the map
    wait_until(lambda: f"+{si(colour_limit(writer._largest_deflection), 'm')}" in g.colour_bar.content,
               what="the colour bar's range")
    g.show_colours.value = False
    drawn(app, lambda s: s.seq > snap.seq + 2, "two more frames")
    assert not node.visible and writer.painter.nodes["lines"].visible


def test_the_trace_lies_on_the_drawn_surface_in_the_plate_plane(make_app):
    app = make_app(grid=21, time_scale=20.0)
    drawn(app, lambda s: s.t > 5.0, "t > 5 s drawn")
    writer = app.scene_writer
    app.gui.play.value = True                     # paused: every frame draws the same state
    snap = drawn(app, lambda s: not s.playing, "paused")
    drawn(app, lambda s: s.seq > snap.seq + 1, "a paused frame drawn")
    trace = writer.painter.nodes["trace"].points.copy()
    V = writer.painter.last_vertices.copy()
    grid = writer._grid
    pts = np.concatenate([trace[:, 0], trace[-1:, 1]])
    on_surface = surface_at(V, grid.xs, grid.ys, pts[:, :2])
    np.testing.assert_allclose(pts[:, 2], on_surface[:, 2] + TRACE_LIFT, atol=FLOAT32_TOL)
    h = app.runner.history()
    assert np.allclose(pts[0, :2], [h["X"][0], h["Y"][0]], atol=FLOAT32_TOL)   # the mass centre's path
    cart_z = writer.painter.cart_position(writer._frame(app.runner.latest()), float(app.gui.exaggeration.value))[2]
    assert np.all(pts[:, 2] < cart_z - 0.5)                        # on the plate, not at the cart's height


class FakeClient:
    """A browser as the scene writer sees it: an id, an atomic block and a camera it writes."""

    def __init__(self, client_id):
        self.client_id = client_id
        self.camera = type("Camera", (), {})()
        self.moves = 0

    @contextlib.contextmanager
    def atomic(self):
        yield
        self.moves += 1


def test_camera_views_move_the_camera_of_the_browser_that_asked(make_app):
    app = make_app(grid=21, time_scale=20.0)
    drawn(app, lambda s: s.t > 0.5, "a frame")
    writer, model = app.scene_writer, app.runner.latest().model
    a, b = FakeClient(1), FakeClient(2)
    writer.post_camera(a, "Along the rail")
    wait_until(lambda: a.moves >= 1, what="the rail view")
    rails = (model.scene.rails.rail1_y, model.scene.rails.rail2_y)
    expect = camera_view("Along the rail", 25.0, 25.0, rails, np.zeros(3))
    assert tuple(a.camera.position) == pytest.approx(expect[0]) and tuple(a.camera.look_at) == pytest.approx(expect[1])
    assert b.moves == 0                                            # another browser's camera is its own
    writer.post_camera(b, "Follow the cart")
    wait_until(lambda: b.moves >= 3, what="following the cart frame after frame")
    snap = app.runner.latest()
    cart = writer.painter.cart_position(writer._frame(snap), float(app.gui.exaggeration.value))
    # On the drawn cart: in the plate plane it moves slowly (cm between frames); its drawn height follows
    # the 10x exaggerated plate, which a frame or two later (a loaded machine) moves by tenths of a metre.
    assert np.linalg.norm(np.array(b.camera.look_at)[:2] - cart[:2]) < 0.5
    writer.post_camera(b, "Overview")
    wait_until(lambda: tuple(b.camera.position) == pytest.approx(camera_view("Overview", 25.0, 25.0, rails,
                                                                             np.zeros(3))[0]), what="overview")
    n = b.moves
    drawn(app, lambda s: s.seq > snap.seq + 3, "more frames")
    assert b.moves == n                                            # it no longer follows
