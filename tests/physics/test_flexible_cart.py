"""The flexible cart (tricontact.sim.bodies.flexible_cart) in the deck's frame, the exact lumped model (``cart.frame =
"deck"``; the shipped scene runs the mean axes' model, tests/physics/test_mean_axes.py): leg modes, inertia invariants,
conservation, rigid limit.

Each tolerance is a named constant with its reason.
"""
import numpy as np
import pytest

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.bodies.flexible_cart import CANTILEVER_BETA1_L, bar_stiffness, cantilever_stiffness, lumped_masses
from tricontact.sim.dynamics.eliminated import mass_and_forces
from tricontact.sim.core.errors import SceneError
from tricontact.sim.contact.kinematics import cart_kinematics
from tricontact.sim.core.rotations import cross

from ..conftest import random_state

#: Energy constant over 100 s to the same relative bound as the paper scene (tests/physics/test_physics.py).
ENERGY_REL_BOUND = 1e-10
#: Constraint residual at every sample, as for the paper scene.
RESIDUAL_BOUND = 1e-12
#: Two formulations at tol 1e-12 over 20 s: both carry ~1e-13 m of integration error.
FORMULATION_TOL = 1e-10
#: The two kinetic-energy forms are one algebraic identity: rounding only (T ~ 1e2 J).
INVARIANT_TOL = 1e-10


#: The shipped scene in the deck's frame, on the hinge chain's formulation.
DECK = {"cart.frame": "deck", "solver.formulation": "eliminated"}


@pytest.fixture(scope="module")
def flex_scene():
    return load_scene("paper-flexible-cart", DECK)


@pytest.fixture(scope="module")
def flex_model(flex_scene):
    return build_model(flex_scene)


def _fundamental(K, m):
    from scipy.linalg import eigh
    return np.sqrt(eigh(K, np.diag(m), eigvals_only=True)[0])


@pytest.mark.parametrize("kind", ["bending", "axial"])
def test_leg_fundamental_converges_to_the_closed_form(kind):
    """Lumped-mass leg: first frequency -> the continuous cantilever's at second order in h."""
    L, mass, stiff = 1.0, 2.0, 2.5
    mu = mass / L
    if kind == "bending":
        exact = CANTILEVER_BETA1_L**2 * np.sqrt(stiff / (mu * L**4))
    else:
        exact = 0.5 * np.pi * np.sqrt(stiff / (mu * L**2))
    errs = []
    for n in (8, 16, 32):
        K = cantilever_stiffness(n, L, stiff)[3] if kind == "bending" else bar_stiffness(n, L, stiff)
        errs.append(abs(_fundamental(K, lumped_masses(n, mass)) / exact - 1.0))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((1.8 < orders) & (orders < 2.2)), orders
    assert errs[-1] < 1e-3


def test_invariants_of_the_undeformed_cart_are_the_scenes(flex_scene, flex_model):
    """Mass, mass centre at the b2 origin, principal inertias and unit modal masses."""
    inv = flex_model.cart.invariants()
    assert inv["mass"] == pytest.approx(flex_scene.cart.mass, rel=1e-14)
    np.testing.assert_allclose(inv["first_moment"], 0.0, atol=1e-12)
    np.testing.assert_allclose(inv["inertia"], np.diag(flex_scene.cart.inertia), atol=1e-12)
    np.testing.assert_allclose(inv["modal_mass"], np.eye(flex_model.cart.n_modes), atol=1e-12)
    # the modes vanish at q (on the deck): zero rows at the deck points
    assert np.all(flex_model.cart_phi[3:5] == 0)


def test_point_sum_mass_matrix_matches_the_floating_frame_invariants(flex_model):
    """1/2 nu_dot^T M nu_dot (point sums, tricontact.sim.dynamics.eliminated) against the floating-frame form from the
    modal inertia invariants: 1/2 m V^2 + m V.(w x R c) + 1/2 w.J w + V.R S zd + w.R Sr zd + 1/2 zd^2."""
    model = flex_model
    lay = model.layout
    rng = np.random.default_rng(5)
    npl = model.n_plate_modes
    for _ in range(3):
        y = random_state(model, rng)
        q, v = y[lay.q], y[lay.v]
        kin = cart_kinematics(model, q, v)
        M, _ = mass_and_forces(model, kin, q[6:])
        T_points = 0.5 * v @ M @ v - 0.5 * v[6:6 + npl] @ v[6:6 + npl]
        zeta, zd = q[6 + npl:], v[6 + npl:]
        inv = model.cart.invariants(zeta)
        R, w = kin.R, kin.omega
        V = kin.J[3] @ v                          # the b2 origin (point 3, no elastic motion)
        T_inv = (0.5 * inv["mass"] * V @ V + V @ cross(w, R @ inv["first_moment"])
                 + 0.5 * w @ R @ inv["inertia"] @ R.T @ w + V @ R @ inv["S"] @ zd
                 + w @ R @ inv["Srot"] @ zd + 0.5 * zd @ inv["modal_mass"] @ zd)
        assert abs(T_points - T_inv) < INVARIANT_TOL * max(1.0, abs(T_inv))


@pytest.fixture(scope="module")
def flex_run(flex_model):
    return run(flex_model, t_end=100.0)


def test_energy_conserved_and_constraints_held(flex_run):
    assert flex_run.finished, flex_run.status
    e = flex_run["energy"]
    assert np.ptp(e) / e[0] < ENERGY_REL_BOUND
    assert np.max(flex_run["residual"]) <= RESIDUAL_BOUND
    # the legs really deform: the bending modes swing at ~1e-2 sqrt(kg) m (README)
    assert max(np.max(np.abs(flex_run[n])) for n in flex_run.names if n.startswith("zeta")) > 1e-3


def test_formulations_agree(flex_scene):
    sc = flex_scene.replace(**{"solver.tol": 1e-12})
    a = run(build_model(sc), t_end=20.0)
    b = run(build_model(sc.replace(**{"solver.formulation": "augmented"})), t_end=20.0)
    assert a.finished and b.finished
    for name in ("X", "Y", "Z", "roll", "pitch", "w_mid", "zeta1", "zeta4", "xi3", "xi4"):
        assert np.max(np.abs(a[name] - b[name])) < FORMULATION_TOL, name


#: Stiffening 100x then 10000x: the positions' distance to the rigid cart shrinks as 1/k
#: (quasi-static deflection F/k); a ratio within [30, 300] per 100x is first order.
STIFFEN_RATIO_RANGE = (30.0, 300.0)
#: The soft legs the stiffening starts from (EI in N m^2, EA in N: first modes 3.9 and 3.5 rad/s);
#: 10000x stiffer puts them at 390 and 350 rad/s, still cheap for DOP853 over 5 s.
SOFT_EI, SOFT_EA = 2.5, 10.0
#: At 10000x the legs' tip stiffness EA/L is 1e5 N/m, so the ~2.6 N contact loads still compress
#: them by ~2.6e-5 m: positions may differ from the rigid cart's by that (measured X 1.5e-7,
#: Z 1.5e-5, w_mid 2.6e-7 m); we accept 4x it.  Forces by the same fraction of the load, 1e-5 x
#: 2.6 N (measured 3e-4 N at C): we accept 1e-3 N.
STIFF_POSITION_BOUND, STIFF_FORCE_BOUND = 1e-4, 1e-3


@pytest.mark.slow
def test_stiffened_legs_converge_to_the_rigid_cart(flex_scene, paper_scene):
    """Positions, angles and contact forces, the legs starting at their quasi-static deflection
    (cart.start_deflected, the default; undeformed legs would ring with a force amplitude set
    by the initial load whatever k, README)."""
    t_end = 5.0
    rigid = run(build_model(paper_scene), t_end=t_end)
    diffs = []
    for factor in (1e2, 1e4):
        sc = flex_scene.replace(**{"cart.leg_bending_stiffness": SOFT_EI * factor,
                                   "cart.leg_axial_stiffness": SOFT_EA * factor})
        tr = run(build_model(sc), t_end=t_end)
        assert tr.finished, tr.status
        diffs.append({n: np.max(np.abs(tr[n] - rigid[n])) for n in ("X", "Z", "w_mid", "roll", "pitch",
                                                                     "fA_n", "fB_n", "fC_n")})
    for name in diffs[0]:
        ratio = diffs[0][name] / diffs[1][name]
        assert STIFFEN_RATIO_RANGE[0] < ratio < STIFFEN_RATIO_RANGE[1], (name, ratio, diffs)
    for name in ("X", "Z", "w_mid"):
        assert diffs[1][name] < STIFF_POSITION_BOUND, (name, diffs[1][name])
    assert diffs[1]["fC_n"] < STIFF_FORCE_BOUND


#: The settled start: cart-mode accelerations against their elastic ones (tricontact.sim.dynamics.assembly.SETTLE_TOL).
SETTLED_TOL = 1e-11


def test_contact_points_are_the_legs_tips(flex_model):
    """A2, B2, C2 (rows 0-2 of the cart points) move with the leg modes as the feet's lumped masses do."""
    lay = flex_model.layout
    y = random_state(flex_model, np.random.default_rng(3))
    kin = cart_kinematics(flex_model, y[lay.q], y[lay.v])
    tips = 5 + flex_model.cart.foot_rows
    np.testing.assert_array_equal(kin.points[:3], kin.points[tips])
    np.testing.assert_array_equal(kin.J[:3], kin.J[tips])
    assert np.max(np.abs(flex_model.cart_phi[:3])) > 0


def test_legs_start_settled(flex_model, flex_scene):
    from tricontact.sim.dynamics.assembly import assemble
    from tricontact.sim.dynamics.eliminated import evaluate

    npl = flex_model.n_plate_modes
    y0, _ = assemble(flex_model)
    zeta = y0[6 + npl:flex_model.n_coords]
    assert np.max(np.abs(zeta)) > 1e-3                 # the initial loads do deflect the soft legs
    zdd = evaluate(flex_model, y0).nu_ddot[6 + npl:]
    assert np.max(np.abs(zdd)) <= SETTLED_TOL * np.max(np.abs(flex_model.omega2[npl:] * zeta))
    raw, _ = assemble(build_model(flex_scene.replace(**{"cart.start_deflected": False})))
    assert np.all(raw[6 + npl:flex_model.n_coords] == 0)


@pytest.mark.parametrize("key, value, match", [
    ("cart.leg_mass", 40.0, "three legs must weigh less"),
    ("cart.leg_mass", 15.0, "impossible inertia"),
    ("cart.modes", 100, "the legs have"),
    ("cart.leg_bending_stiffness", -1.0, "finite and > 0"),
    ("cart.leg_axial_stiffness", 0.0, "must be > 0"),
    ("cart.leg_elements", 0, "1..64"),
    ("solver.formulation", "inertial", "flexible cart"),
    ("solver.small_angle", True, "exact"),
    ("solver.method", "nullspace", "null-space"),
    ("solver.method", "trig4", "constant mass matrix"),
    ("cart.frame", "floating", "deck, mean"),
])
def test_bad_flexible_cart_input(key, value, match):
    with pytest.raises(SceneError, match=match) as err:
        build_model(load_scene("paper-flexible-cart", {**DECK, key: value}))
    assert key in str(err.value) or (key == "solver.method" and "cart.modes" in str(err.value))
