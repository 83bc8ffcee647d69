"""The structured O(NM) saddle-point solve and the fast right-hand side against the dense reference.

``tricontact.sim.core.saddle_point`` solves Eq. 25 in cart-space variables through a 5 x 5 Schur complement;
``tricontact.sim.dynamics.fused`` fuses the stages for the transverse plate.  Both must agree with the
staged path and its dense null-space solve (``tricontact.sim.dynamics.eliminated.solve_saddle``) to rounding,
and keep a clear error on singular constraints.
"""
import warnings

import numpy as np
import pytest

from tricontact.sim import build_model
from tricontact.sim.dynamics.eliminated import evaluate, evaluate_staged, mass_and_forces, solve_saddle
from tricontact.sim.core.errors import SingularConstraints
from tricontact.sim.contact.kinematics import cart_kinematics
from tricontact.sim.core.saddle_point import solve_cart_space, solve_saddle_structured

from ..conftest import random_state

#: Agreement with the dense solve, relative to the largest component: rounding of
#: a (6 + NM)-square QR and a 6 x 6 change of variables, with margin.
AGREE_RTOL = 1e-11
MODES = [4, 16, 64]


def model_for(scene, modes, **extra):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")               # equal-frequency pairs cut at 16 or 64 modes
        return build_model(scene.replace(**{"plate.modes": modes, **extra}))


def close(a, b, rtol=AGREE_RTOL):
    scale = max(np.abs(b).max(), 1e-300)
    assert np.abs(a - b).max() <= rtol * scale, np.abs(a - b).max() / scale


def cart_pieces(model, kin):
    Mc = np.zeros((6, 6))
    Mc[:3, :3] = model.mass * np.eye(3)
    Mc[3:, 3:] = model.inertia if model.small_angle else kin.R @ model.inertia @ kin.R.T
    return Mc, np.vstack([kin.J[3], kin.Jw])


@pytest.mark.parametrize("modes", MODES)
def test_structured_solve_agrees_with_dense(paper_scene, modes):
    model = model_for(paper_scene, modes)
    lay = model.layout
    rng = np.random.default_rng(modes)
    for _ in range(3):
        y = random_state(model, rng)
        q, v = y[lay.q], y[lay.v]
        kin = cart_kinematics(model, q, v)
        M, Q = mass_and_forces(model, kin, q[6:])
        Mc, Jcart = cart_pieces(model, kin)
        np.testing.assert_allclose(Jcart.T @ Mc @ Jcart + np.diag([0.0] * 6 + [1.0] * modes), M,
                                   atol=1e-9 * np.abs(M).max())
        J = rng.normal(size=(5, model.n_coords))
        c = rng.normal(size=5)
        a_d, lam_d = solve_saddle(M, Q, J, c)
        a_s, lam_s = solve_saddle_structured(Mc, Jcart, Q, J, c)
        close(a_s, a_d)
        close(lam_s, lam_d)


@pytest.mark.parametrize("modes", MODES)
@pytest.mark.parametrize("variant", [{}, {"hinge.p_frame": "exp"}, {"solver.small_angle": True},
                                     {"plate.frozen": True}])
def test_fast_rhs_agrees_with_staged_dense_path(paper_scene, modes, variant):
    model = model_for(paper_scene, modes, **variant)
    rng = np.random.default_rng(3 + modes)
    for _ in range(3):
        y = random_state(model, rng)
        ref = evaluate_staged(model, y, 0.0)
        fast = evaluate(model, y, 0.0)
        close(fast.derivative, ref.derivative)
        close(fast.forces, ref.forces)
        close(fast.xi_dot, ref.xi_dot)
        # The lazily formed intermediate results are those of the staged path.
        np.testing.assert_array_equal(fast.surf.U, ref.surf.U)
        np.testing.assert_array_equal(fast.kin.J, ref.kin.J)


@pytest.mark.parametrize("modes", [4, 16])
def test_fast_rhs_agrees_with_baumgarte(paper_scene, modes):
    model = model_for(paper_scene, modes)
    y = random_state(model, np.random.default_rng(1))
    ref = evaluate_staged(model, y, 0.0, baumgarte=(2.0, 3.0))
    fast = evaluate(model, y, 0.0, baumgarte=(2.0, 3.0))
    close(fast.derivative, ref.derivative)
    close(fast.forces, ref.forces)


def test_structured_solve_raises_on_near_singular_constraints(paper_scene):
    model = model_for(paper_scene, 16)
    lay = model.layout
    rng = np.random.default_rng(5)
    y = random_state(model, rng)
    kin = cart_kinematics(model, y[lay.q], y[lay.v])
    M, Q = mass_and_forces(model, kin, y[lay.q][6:])
    Mc, Jcart = cart_pieces(model, kin)
    J = rng.normal(size=(5, model.n_coords))
    J[4] = J[1] + 1e-13 * rng.normal(size=model.n_coords)    # two rows agree to 1e-13
    with pytest.raises(SingularConstraints, match="singular"):
        solve_saddle(M, Q, J, np.zeros(5), t=2.5)
    with pytest.raises(SingularConstraints, match="singular") as info:
        solve_saddle_structured(Mc, Jcart, Q, J, np.zeros(5), t=2.5)
    assert info.value.t == 2.5
    # Exactly dependent cart rows with a frozen plate: the Schur complement is singular.
    Kc = rng.normal(size=(5, 6))
    Kc[3] = 2.0 * Kc[0]
    with pytest.raises(SingularConstraints, match="singular"):
        solve_cart_space(np.eye(6), np.zeros(6), Kc, None, None, np.zeros(5), t=1.0)


def test_structured_solve_accepts_well_conditioned_constraints():
    rng = np.random.default_rng(8)
    Kc = rng.normal(size=(5, 6))
    Ke = rng.normal(size=(5, 40))
    x_c, x_e, lam = solve_cart_space(np.eye(6) * 0.01, rng.normal(size=6), Kc, Ke, rng.normal(size=40),
                                     rng.normal(size=5))
    assert np.all(np.isfinite(lam)) and x_e.shape == (40,)


@pytest.mark.parametrize("variant", [{}, {"solver.small_angle": True}, {"plate.modes": 16}])
def test_fast_energy_and_residual_pieces_agree_with_the_stages(paper_scene, variant):
    from tricontact.sim.contact.constraints import plate_surface, residual
    from tricontact.sim.dynamics.eliminated import constraint_residual
    from tricontact.sim.contact.kinematics import cart_points_exact, cart_velocity
    from tricontact.sim.dynamics.fused import contact_positions
    model = build_model(paper_scene.replace(**variant))
    lay = model.layout
    y = random_state(model, np.random.default_rng(12))
    q, v, xi = y[lay.q], y[lay.v], y[lay.xi]
    kin = cart_kinematics(model, q, v)
    vc, omega, R = cart_velocity(model, q, v)
    np.testing.assert_allclose(vc, kin.J[3] @ v, atol=1e-13)
    np.testing.assert_allclose(omega, kin.omega, atol=1e-14)
    np.testing.assert_allclose(R, kin.R, atol=1e-15)
    surf = plate_surface(model, xi, q[6:])
    np.testing.assert_allclose(contact_positions(model, xi, q[6:]), surf.S, atol=1e-14)
    np.testing.assert_allclose(constraint_residual(model, y), residual(cart_points_exact(model, q), surf),
                               atol=1e-14)
    # The surface normals of the output channels: closed form against the tangents' cross product.
    from tricontact.sim.observables.channels import surface_normals
    from tricontact.sim.core.rotations import cross
    nrm = cross(surf.tx, surf.ty)
    np.testing.assert_allclose(surface_normals(model, xi, q[6:]), nrm / np.linalg.norm(nrm, axis=1)[:, None],
                               atol=1e-15)
