"""The general (mode-table) view of any basis, and the flexible cart's deformed legs.

Each tolerance is a named constant with its reason.
"""
import numpy as np
import pytest

from tricontact.app.cart_view import cart_figure
from tricontact.app.plate_view import (ModalGrid, PlateGrid, body_grid, drawn_contact_points, drawn_points, grid_shape,
                            modal_grid, plate_grid)
from tricontact.sim import build_model, load_scene
from tricontact.sim.dynamics.assembly import assemble
from tricontact.sim.integrators.formulations import Inertial
from tricontact.sim.contact.constraints import material_points, plate_surface
from tricontact.sim.contact.kinematics import cart_points_exact, cart_rotation

#: The two views evaluate the same sines in a different order: rounding of ~1 m values.
SAME_VIEW_TOL = 1e-12
#: A leg point's drawn position at k = 1 against cart_points_exact: the same products, rounding only.
LEG_TOL = 1e-12
#: The rigid best fit of the exaggerated feet onto the drawn contact points: within a few per cent
#: of the drawn deflection of the feet (as for the rigid cart, tests/app/test_plate_view.py).
FIT_FRACTION = 0.05
#: The FE plate's mode 1 (Bogner-Fox-Schmit, C1 cubic) converges to the analytic (1,1) at order 4
#: in the element size: halving it divides the drawn error by ~16.
FE_ORDER_RANGE = (3.5, 4.5)
RAILS = (15.0, 19.0)


@pytest.fixture(scope="module")
def paper9():
    with pytest.warns(UserWarning, match="same frequency"):     # 9 modes split the (4,1)/(1,4) pair
        return build_model(load_scene("paper", {"plate.modes": 9}))


@pytest.fixture(scope="module", params=["deck", "mean"])
def flex(request):
    """The flexible cart's model and its start as an approach-1 state (the web UI draws from that): in the deck's
    frame the hinge chain's assembly, in the mean axes the inertial formulation's, converted."""
    if request.param == "deck":
        model = build_model(load_scene("paper-flexible-cart", {"cart.frame": "deck",
                                                               "solver.formulation": "eliminated"}))
        return model, assemble(model)[0]
    model = build_model(load_scene("paper-flexible-cart"))
    return model, Inertial().to_eliminated(model, Inertial().assemble(model))


def _hips(model, q):
    """The hips in b2 (clamped to the deck, cart.leg_length above the undeformed feet; in the mean axes moved with
    the deck, ``FlexibleCart.deck_modes``), (3, 3) m."""
    hips = model.d_points[:3] + model.r_q + [0.0, 0.0, model.scene.cart.leg_length]
    if model.cart.deck_modes is None:
        return hips
    a, alpha = model.cart.deck_modes @ q[6 + model.n_plate_modes:]
    return hips + a + np.cross(alpha, hips)


@pytest.fixture(scope="module")
def truss():
    return build_model(load_scene("mt-truss"))


def test_general_view_equals_the_sine_tables_on_the_analytic_plate(paper9):
    rng = np.random.default_rng(7)
    sine, table = plate_grid(paper9.basis, 17, RAILS), modal_grid(paper9.basis, 17, RAILS)
    assert isinstance(sine, PlateGrid) and isinstance(table, ModalGrid)
    assert isinstance(body_grid(paper9.basis, 17, RAILS), PlateGrid)
    np.testing.assert_array_equal(sine.faces, table.faces)
    for k in (1.0, 7.0):
        eta = rng.normal(0.0, 20.0, paper9.n_modes)
        np.testing.assert_allclose(table.vertices(eta, k), sine.vertices(eta, k), rtol=0, atol=SAME_VIEW_TOL)
        np.testing.assert_allclose(table.rail_segments(eta, k), sine.rail_segments(eta, k), rtol=0, atol=SAME_VIEW_TOL)
        np.testing.assert_allclose(table.grid_lines(eta, k), sine.grid_lines(eta, k), rtol=0, atol=SAME_VIEW_TOL)


def test_sine_view_of_a_flexible_cart_scene_uses_the_plate_modes_only(flex):
    model, y0 = flex
    eta = y0[model.layout.q][6:]
    assert len(eta) > model.n_plate_modes and np.any(eta[model.n_plate_modes:])   # the legs start deflected
    sine, table = body_grid(model.basis, 15, RAILS), modal_grid(model.basis, 15, RAILS)
    assert isinstance(sine, PlateGrid)
    np.testing.assert_allclose(sine.vertices(eta, 5.0), table.vertices(eta, 5.0), rtol=0, atol=SAME_VIEW_TOL)


def test_truss_view_moves_all_three_components_onto_the_deformed_face(truss):
    """The drawn vertices at k = 1 are the deformed face r + u(r) eta that the contacts see
    (tricontact.sim.contact.constraints.plate_surface), in-plane components included (the truss's modes are vector-valued)."""
    grid = body_grid(truss.basis, 31, (1.1, 3.5))
    assert isinstance(grid, ModalGrid) and list(grid.components) == [0, 1, 2]
    assert (len(grid.xs), len(grid.ys)) == grid_shape(31, 50.0, 4.6) == (31, 5)
    eta = np.random.default_rng(3).normal(0.0, 1.0, truss.n_modes)
    V = grid.vertices(eta).reshape(len(grid.xs), len(grid.ys), 3)
    for ix, iy in ((30, 4), (12, 0), (20, 2)):
        x, y = grid.xs[ix], grid.ys[iy]
        S = plate_surface(truss, np.array([x, x, x, y]), eta).S[2]            # C1 at (x, y)
        np.testing.assert_allclose(V[ix, iy], S, rtol=0, atol=SAME_VIEW_TOL)
    u = truss.basis.evaluate(grid.reference[:, 0], grid.reference[:, 1]).u @ eta   # (V, 3)
    assert np.all(np.abs(u).max(axis=0) > 1e-6)                               # x, y and z all move
    k = 1e3
    np.testing.assert_allclose(grid.vertices(eta, k), grid.reference + k * u, rtol=0, atol=SAME_VIEW_TOL)


def test_fe_plate_view_converges_to_the_analytic_plate(paper9):
    """The FE scene draws the same plate: its mode 1 drawn on the grid tends to the analytic (1,1)."""
    sine = plate_grid(paper9.basis, 21, RAILS)
    eta = np.zeros(4)
    eta[0] = -20.0
    ref = sine.vertices(np.concatenate([eta, np.zeros(paper9.n_modes - 4)]))
    errs = []
    for n in (8, 16):
        fe = build_model(load_scene("paper", {"plate.basis": "fe", "plate.fe_elements": n}))
        grid = body_grid(fe.basis, 21, RAILS)
        assert isinstance(grid, ModalGrid) and list(grid.components) == [2]     # transverse modes only
        errs.append(np.abs(grid.vertices(eta) - ref).max())
    order = np.log2(errs[0] / errs[1])
    assert FE_ORDER_RANGE[0] < order < FE_ORDER_RANGE[1], (errs, order)


def test_contact_points_are_drawn_on_the_drawn_surface(paper9, truss):
    """On the transverse plate the drawn contacts are the z-scaled ones; on the truss a contact
    at a vertex's material point is drawn at that vertex, in-plane displacement included."""
    rng = np.random.default_rng(11)
    eta = rng.normal(0.0, 10.0, paper9.n_modes)
    xi = np.array([9.0, 13.0, 11.0, 18.5])
    S = plate_surface(paper9, xi, eta).S
    r = material_points(paper9, xi)
    np.testing.assert_allclose(drawn_contact_points(S, r, 8.0), drawn_points(S, 8.0), rtol=0, atol=SAME_VIEW_TOL)
    eta_t = rng.normal(0.0, 1.0, truss.n_modes)
    grid = modal_grid(truss.basis, 21, (1.1, 3.5))
    k = 300.0
    V = grid.vertices(eta_t, k).reshape(len(grid.xs), len(grid.ys), 3)
    for ix, iy in ((20, 4), (7, 1)):
        xi_t = np.array([10.0, 12.4, grid.xs[ix], grid.ys[iy]])                # C1 at the vertex
        S_t = plate_surface(truss, xi_t, eta_t).S
        drawn = drawn_contact_points(S_t, material_points(truss, xi_t), k)
        np.testing.assert_allclose(drawn[2], V[ix, iy], rtol=0, atol=k * SAME_VIEW_TOL)


def test_flexible_cart_legs_run_from_the_hips_to_the_feet(flex):
    model, y0 = flex
    q = y0[model.layout.q]
    pts, R = cart_points_exact(model, q), cart_rotation(model, q)
    r = material_points(model, y0[model.layout.xi])
    n = len(model.cart.masses) // 3
    # k = 1: the simulated pose; every drawn leg point is its exact position
    fig = cart_figure(model, q, pts, R, drawn_contact_points(pts[:3], r, 1.0), 1.0)
    legs = fig.legs.reshape(3, n, 2, 3)
    np.testing.assert_allclose(fig.rotation, R)
    np.testing.assert_allclose(legs[:, :, 1].reshape(-1, 3), pts[5:], rtol=0, atol=LEG_TOL)
    np.testing.assert_allclose(legs[:, 1:, 0], legs[:, :-1, 1], rtol=0, atol=0)     # connected polylines
    hips = pts[3] + _hips(model, q) @ R.T
    np.testing.assert_allclose(legs[:, 0, 0], hips, rtol=0, atol=LEG_TOL)           # clamped to the deck
    # k = 10: the legs bend 10 times as much and their feet stay on the drawn plate
    k = 10.0
    feet = drawn_contact_points(pts[:3], r, k)
    fig = cart_figure(model, q, pts, R, feet, k)
    ends = fig.legs.reshape(3, n, 2, 3)[:, -1, 1]
    assert np.max(np.linalg.norm(ends - feet, axis=1)) < FIT_FRACTION * k * np.max(np.abs(pts[:3, 2])) + 1e-9
    bent = fig.legs.reshape(3, n, 2, 3)[:, :, 1] - fig.position
    rigid = (model.d_points[5:] + model.r_q) @ fig.rotation.T
    elastic = (model.cart_phi[5:] @ q[6:]) @ fig.rotation.T
    np.testing.assert_allclose(bent.reshape(-1, 3), rigid + k * elastic, rtol=0, atol=LEG_TOL)


def test_flexible_cart_legs_end_at_the_contact_points(flex):
    model, y0 = flex
    q = y0[model.layout.q]
    pts, R = cart_points_exact(model, q), cart_rotation(model, q)
    fig = cart_figure(model, q, pts, R, drawn_contact_points(pts[:3], material_points(model, y0[model.layout.xi]),
                                                             1.0), 1.0)
    n = len(model.cart.masses) // 3
    np.testing.assert_allclose(fig.legs.reshape(3, n, 2, 3)[:, -1, 1], pts[:3], rtol=0, atol=LEG_TOL)
