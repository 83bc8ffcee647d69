"""Drawn geometry: sine-table deflection, rails, the cart pose under exaggeration, quaternions."""
import numpy as np
import pytest

from tricontact.app.plate_view import drawn_points, exaggerated_cart_pose, grid_faces, plate_grid
from tricontact.sim import build_model, load_scene
from tricontact.sim.contact.kinematics import cart_points_exact, cart_rotation


@pytest.fixture(scope="module")
def model9():
    with pytest.warns(UserWarning, match="same frequency"):     # 9 modes split the (4,1)/(1,4) pair
        return build_model(load_scene("paper", {"plate.modes": 9}))


def test_sine_tables_match_the_basis(model9):
    grid = plate_grid(model9.basis, 13, (15.0, 19.0))
    eta = np.random.default_rng(1).normal(0, 10, model9.n_modes)
    X, Y = np.meshgrid(grid.xs, grid.ys, indexing="ij")
    dense = model9.basis.evaluate(X.ravel(), Y.ravel()).u[:, 2, :] @ eta
    V = grid.vertices(eta, 3.0)
    np.testing.assert_allclose(V[:, 2], 3.0 * dense, atol=1e-12)
    np.testing.assert_allclose(V[:, 0], X.ravel())
    rails = grid.rail_segments(eta, 1.0)
    assert rails.shape == (2 * 12, 2, 3)
    w_rail = model9.basis.evaluate(grid.xs, np.full(13, 15.0)).u[:, 2, :] @ eta
    np.testing.assert_allclose(rails[:12, 0, 2] - 0.03, w_rail[:-1], atol=1e-12)


def test_faces_cover_the_grid():
    F = grid_faces(4, 3)
    assert F.shape == (2 * 3 * 2, 3) and F.max() == 11 and len(np.unique(F)) == 12


def test_cart_pose_is_exact_at_no_exaggeration_and_feet_stay_on_the_drawn_plate(paper_model, paper_y0):
    q = paper_y0[paper_model.layout.q]
    pts, R = cart_points_exact(paper_model, q), cart_rotation(paper_model, q)
    legs = np.array([paper_model.scene.cart.leg_a, paper_model.scene.cart.leg_b, paper_model.scene.cart.leg_c])
    R1, p1 = exaggerated_cart_pose(legs, pts[:3], R, pts[3], 1.0)
    np.testing.assert_allclose(R1, R)
    for k in (3.0, 10.0):
        Rk, pk = exaggerated_cart_pose(legs, pts[:3], R, pts[3], k)
        np.testing.assert_allclose(Rk.T @ Rk, np.eye(3), atol=1e-12)
        assert np.linalg.det(Rk) > 0
        feet = pk + legs @ Rk.T
        target = drawn_points(pts[:3], k)
        # rigid best fit: within a few per cent of the drawn deflection of the feet
        assert np.max(np.linalg.norm(feet - target, axis=1)) < 0.05 * k * np.max(np.abs(pts[:3, 2])) + 1e-9
