"""Hinge-chain kinematics and contact constraints against finite differences.

A missing quadratic-velocity term shows up as slow constraint drift that projection
would hide, so every Jacobian and every bias acceleration is checked here pointwise,
for exact and small-angle kinematics and both p-frame rotation maps.
"""
import numpy as np
import pytest

from tricontact.sim import build_model
from tricontact.sim.contact.constraints import ELIMINATING_ROWS, eliminate, gamma, jacobians, plate_surface, residual
from tricontact.sim.contact.kinematics import cart_kinematics, cart_points_exact, cart_rotation

from ..conftest import random_state

#: Central first differences, h = 1e-6, on quantities of size ~10: truncation ~1e-11, rounding ~1e-9.
FD1_TOL = 2e-8
#: Central second differences, h = 1e-4: truncation ~1e-8 x third derivative, rounding ~1e-7.
FD2_TOL = 5e-6


def variants(paper_scene):
    return {
        "exact-euler": build_model(paper_scene),
        "exact-exp": build_model(paper_scene.replace(**{"hinge.p_frame": "exp"})),
        "small-angle": build_model(paper_scene.replace(**{"solver.small_angle": True})),
        "exact-9modes": build_model(paper_scene.replace(**{"plate.modes": 10})),
        # the flexible cart (tricontact.sim.bodies.flexible_cart): its lumped leg masses are points too
        "exact-flexcart": build_model(paper_scene.replace(**{"cart.modes": 6})),
    }


def positions(model, q, xi):
    kin = cart_kinematics(model, q, np.zeros_like(q))
    return kin.points, residual(kin.points, plate_surface(model, xi, q[6:]))


@pytest.fixture(scope="module")
def models(paper_scene):
    return variants(paper_scene)


@pytest.mark.parametrize("name", ["exact-euler", "exact-exp", "small-angle", "exact-9modes", "exact-flexcart"])
def test_jacobians_and_bias_against_finite_differences(models, name):
    check_derivatives_against_finite_differences(models[name], np.random.default_rng(7))


def check_derivatives_against_finite_differences(model, rng, states=3):
    """Point Jacobians and bias accelerations, ``Phi_q``, ``Phi_xi`` and gamma, at random states,
    against central differences along the straight path (q + s v, xi + s xi_dot)."""
    lay = model.layout
    for _ in range(states):
        y = random_state(model, rng)
        q, v, xi = y[lay.q], y[lay.v], y[lay.xi]
        xid = rng.normal(0, 0.3, lay.n_xi)
        kin = cart_kinematics(model, q, v)
        surf = plate_surface(model, xi, q[6:])
        Phi_q, Phi_xi = jacobians(model, kin, surf)
        assert Phi_xi.shape == (9, lay.n_xi)
        h = 1e-6
        # Point velocities and the constraint Jacobians.
        pp, rp = positions(model, q + h * v, xi + h * xid)
        pm, rm = positions(model, q - h * v, xi - h * xid)
        np.testing.assert_allclose(kin.J @ v, (pp - pm) / (2 * h), atol=FD1_TOL)
        np.testing.assert_allclose(Phi_q @ v + Phi_xi @ xid, (rp - rm) / (2 * h), atol=FD1_TOL)
        # Bias accelerations: second derivative along the straight path.
        h2 = 1e-4
        p2p, r2p = positions(model, q + h2 * v, xi + h2 * xid)
        p2m, r2m = positions(model, q - h2 * v, xi - h2 * xid)
        p0, r0 = positions(model, q, xi)
        np.testing.assert_allclose(kin.bias, (p2p - 2 * p0 + p2m) / h2**2, atol=FD2_TOL)
        g = gamma(kin, surf, xid, q[6:], v[6:])
        np.testing.assert_allclose(g, (r2p - 2 * r0 + r2m) / h2**2, atol=FD2_TOL)


@pytest.mark.parametrize("name", ["exact-euler", "exact-exp", "exact-9modes", "exact-flexcart"])
def test_angular_velocity_is_vee_of_Rdot_RT(models, name):
    model = models[name]
    lay = model.layout
    rng = np.random.default_rng(3)
    y = random_state(model, rng)
    q, v = y[lay.q], y[lay.v]
    kin = cart_kinematics(model, q, v)
    h = 1e-6
    R = cart_rotation(model, q)
    Rdot = (cart_rotation(model, q + h * v) - cart_rotation(model, q - h * v)) / (2 * h)
    W = Rdot @ R.T
    np.testing.assert_allclose(kin.omega, [W[2, 1], W[0, 2], W[1, 0]], atol=FD1_TOL)
    np.testing.assert_allclose(W + W.T, 0, atol=FD1_TOL)
    # Angular acceleration bias: d/ds omega(q + s v, v) = Jw-part along v is the bias.
    kp = cart_kinematics(model, q + h * v, v)
    km = cart_kinematics(model, q - h * v, v)
    np.testing.assert_allclose(kin.alpha_bias, (kp.omega - km.omega) / (2 * h), atol=FD1_TOL)


@pytest.mark.parametrize("name", ["exact-exp", "exact-flexcart"])
def test_exact_points_agree_with_model_kinematics(models, name):
    model = models[name]
    rng = np.random.default_rng(11)
    y = random_state(model, rng)
    q = y[model.layout.q]
    np.testing.assert_allclose(cart_points_exact(model, q), cart_kinematics(model, q, 0 * q).points, atol=1e-14)
    R = cart_rotation(model, q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)


def test_elimination_is_frictionless_and_consistent(models):
    model = models["exact-euler"]
    lay = model.layout
    rng = np.random.default_rng(2)
    y = random_state(model, rng)
    q, v, xi = y[lay.q], y[lay.v], y[lay.xi]
    kin = cart_kinematics(model, q, v)
    Phi_q, Phi_xi = jacobians(model, kin, plate_surface(model, xi, q[6:]))
    el = eliminate(Phi_q, Phi_xi)
    np.testing.assert_allclose(el.L @ Phi_xi, 0, atol=1e-14)        # forces do no work along tangents
    xid = el.xi_of_v @ v
    np.testing.assert_allclose((Phi_q @ v + Phi_xi @ xid)[ELIMINATING_ROWS], 0, atol=1e-13)
    # The nine velocity constraints vanish exactly when the five kept ones do.
    v_ok = v.copy()
    v_ok[:6] -= np.linalg.lstsq(el.J5[:, :6], el.J5 @ v, rcond=None)[0]
    np.testing.assert_allclose(Phi_q @ v_ok + Phi_xi @ (el.xi_of_v @ v_ok), 0, atol=1e-13)


def test_small_angle_matches_eq31_32_on_the_flat_plate(models):
    """Paper Eq. 31-32 at eta = 0 (no slopes): xi1_dot and the A2 y-constraint.

    With a deflected plate the printed equations differ from the consistent
    linearisation in their slope terms (README, "Small-angle kinematics"); on the flat
    plate every printed term must match.
    """
    model = models["small-angle"]
    lay = model.layout
    rng = np.random.default_rng(4)
    y = np.zeros(lay.size)
    y[0:3] = [2.0, 9.0, 1.0]
    y[lay.xi] = [10.0, 14.0, 12.0, 19.0]
    y[lay.v] = rng.normal(0, 1.0, model.n_coords)
    q, v, xi = y[lay.q], y[lay.v], y[lay.xi]
    kin = cart_kinematics(model, q, v)
    Phi_q, Phi_xi = jacobians(model, kin, plate_surface(model, xi, q[6:]))
    el = eliminate(Phi_q, Phi_xi)
    yd, thd, etad = v[0:3], v[3:6], v[6:]
    phi_x = model.basis.evaluate(8.0, 8.0).ux[0, 2]      # d phi_i / dx at p
    phi_y = model.basis.evaluate(8.0, 8.0).uy[0, 2]
    y3 = q[2]
    eq31 = (1 - y3) * phi_x @ etad - thd[1] + 2 * thd[2] + yd[0]
    eq32 = (1 - y3) * phi_y @ etad + thd[0] + yd[1]
    assert (el.xi_of_v @ v)[0] == pytest.approx(eq31, abs=1e-13)
    # Eq. 32 is the y row of the A constraint (minus the plate-side rate, zero along y here).
    assert (Phi_q @ v)[1] == pytest.approx(eq32, abs=1e-13)
