"""The flexible cart in its mean axes (``cart.frame = "mean"``, the shipped paper-flexible-cart scene;
tricontact.sim.bodies.flexible_cart.mean_axes): the free-free modes, the model against the exact lumped one, the
fast path against the general path, conservation, outputs, the start.

Each tolerance is a named constant with its reason.
"""
import numpy as np
import pytest
from scipy.linalg import eigh

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.bodies.flexible_cart import build_flexible_cart
from tricontact.sim.core.errors import SceneError
from tricontact.sim.contact.kinematics import cart_points_exact
from tricontact.sim.dynamics.inertial import contacts, energy_inertial, evaluate_inertial, layout_of
from tricontact.sim.integrators.formulations import Inertial
from tricontact.sim.observables.channel_blocks import channel_rows
from tricontact.sim.observables.channels import channel_names, row
from tricontact.sim.observables.energy_parts import energy_parts
from tricontact.sim.runner import Simulation

#: The shipped scene in the deck's frame (the exact lumped model, the hinge chain's formulation).
DECK = {"cart.frame": "deck", "solver.formulation": "eliminated"}
#: Trigonometric and general runs of the mean axes' model (no projection on the trig step: it is its own).
TRIG = {"solver.formulation": "inertial", "solver.stabilization": "none"}
#: Rounding of the modal algebra: the invariants are sums of ~30 products of O(1) terms (kg m, kg m^2).
ALGEBRA_TOL = 1e-12
#: The free-free frequencies from the reduced problem against the full (6 + NMc) one: two eigensolvers'
#: rounding on frequencies of 10-40 rad/s.
FREQUENCY_RTOL = 1e-9
#: The issue's bound on a body's fast path against its general path (X, Y, Z, w_mid over 20 s), m.
FAST_PATH_TOL = 1e-9
#: The step of that comparison: trig6 at 0.05 s (h Omega_max 1.97) measured 5.4e-10 m against DOP853 tol 1e-12.
FAST_PATH_DT = 0.05
#: Energy over a run, relative, as for the deck frame's cart (tests/physics/test_flexible_cart.py); measured
#: 3e-15 (DOP853, projected) and 8e-13 (trig6 at 0.05 s).
ENERGY_REL_BOUND = 1e-10
#: The model's difference from the exact lumped model is second order in the deflection: halving the plate's
#: amplitude (and so the contact forces and the legs' deflection) divides it by ~4 (measured 4.8 and 4.3 over
#: 20 s, the cart's travel being itself not linear in the amplitude); a first-order difference would give 2.
SECOND_ORDER_RATIO = 3.0
#: ... and small: 7.7e-6 m over 20 s at the scene's amplitude, where the legs deflect by up to 1e-2 m (README).
MODEL_DIFFERENCE_BOUND = 2e-5
#: Half the central difference's interval, s, for the cart's momentum rate from the dense output (truncation
#: ``h^2 |d^3 v/dt^3| / 6``, the legs' modes at up to 35 rad/s ringing in it).
NEWTON_STEP = 1e-3
#: The output rows' total contact force against ``m dv/dt``, relative to its largest value: the difference's
#: truncation and the run's error (measured 6.4e-8 on 5.3 N).
NEWTON_MATCH = 1e-6
#: A block's rows against its states' rows one at a time: the same arithmetic per state.
SAME_ROWS = 1e-13
#: The legs' settle (tricontact.sim.dynamics.assembly.SETTLE_TOL): cart-mode accelerations against elastic ones.
SETTLED_TOL = 1e-11


@pytest.fixture(scope="module")
def mean_scene():
    return load_scene("paper-flexible-cart")


@pytest.fixture(scope="module")
def mean_model(mean_scene):
    return build_model(mean_scene)


def _whole_cart(cart):
    """Each mode's linear and angular momentum per unit rate over the legs and the deck, (3, NMc) each, and
    its modal mass matrix (NMc, NMc), b2, about the undeformed mass centre."""
    a, alpha = cart.deck_modes
    d = a + np.cross(alpha.T, cart.deck_centre).T                  # the deck centre's displacement
    inv = cart.invariants()
    linear = inv["S"] + cart.deck_mass * d
    angular = inv["Srot"] + cart.deck_mass * np.cross(cart.deck_centre, d.T).T + cart.deck_inertia @ alpha
    mass = inv["modal_mass"] + cart.deck_mass * d.T @ d + alpha.T @ cart.deck_inertia @ alpha
    return linear, angular, mass


def test_free_free_modes_carry_no_momentum_and_unit_mass(mean_model):
    """The mean-axis conditions (no linear, no angular momentum of the deformation) over the whole cart."""
    linear, angular, mass = _whole_cart(mean_model.cart)
    assert np.abs(linear).max() < ALGEBRA_TOL * 100.0 and np.abs(angular).max() < ALGEBRA_TOL * 100.0
    np.testing.assert_allclose(mass, np.eye(mean_model.cart.n_modes), atol=ALGEBRA_TOL)


def test_free_free_frequencies_are_the_whole_linear_carts(mean_scene, mean_model):
    """An independent route: the (6 + NMc) linear cart (rigid motion and clamped modes, mass from the
    invariants, stiffness diag(0, 0, Omega^2)) has six zero frequencies and the mean axes' NMc."""
    clamped = build_flexible_cart(mean_scene.replace(**DECK).cart)
    inv = clamped.invariants()
    nc = clamped.n_modes
    M = np.zeros((6 + nc, 6 + nc))
    M[:3, :3] = inv["mass"] * np.eye(3)
    M[3:6, 3:6] = inv["inertia"]
    M[:3, 6:], M[3:6, 6:] = inv["S"], inv["Srot"]
    M[6:, :3], M[6:, 3:6] = inv["S"].T, inv["Srot"].T
    M[6:, 6:] = inv["modal_mass"]
    K = np.zeros_like(M)
    K[6:, 6:] = np.diag(clamped.frequencies**2)
    lam = eigh(K, M, eigvals_only=True)
    assert np.abs(lam[:6]).max() < ALGEBRA_TOL * lam.max()
    np.testing.assert_allclose(np.sqrt(lam[6:]), mean_model.cart.frequencies, rtol=FREQUENCY_RTOL)
    # stiffer than the clamped legs' (the cart's rigid motion takes part): Rayleigh's bound
    assert np.all(mean_model.cart.frequencies >= clamped.frequencies * (1.0 - FREQUENCY_RTOL))


def _run(scene, overrides, t_end=20.0):
    tr = run(build_model(scene.replace(**overrides)), t_end=t_end, dt_out=0.05)
    assert tr.finished, tr.status
    return tr


def _error(a, b) -> float:
    return max(float(np.abs(a[c] - b[c]).max()) for c in ("X", "Y", "Z", "w_mid"))


@pytest.fixture(scope="module")
def general_run(mean_scene):
    """The general path: DOP853 at tol 1e-12 in the inertial formulation, projected."""
    return _run(mean_scene, {"solver.method": "dop853", "solver.tol": 1e-12, "solver.accuracy": 0.0})


def test_fast_path_holds_to_the_general_path(mean_scene, general_run):
    fast = _run(mean_scene, {**TRIG, "solver.method": "trig6", "solver.dt": FAST_PATH_DT})
    assert _error(fast, general_run) < FAST_PATH_TOL
    for tr in (fast, general_run):
        e = tr["energy"]
        assert np.ptp(e) / e[0] < ENERGY_REL_BOUND
    # the legs really ring: their modes swing at ~1e-2 sqrt(kg) m
    assert max(np.abs(fast[f"zeta{j}"]).max() for j in range(1, 10)) > 1e-3


def test_fast_path_holds_to_the_general_path_on_the_fe_plate(mean_scene):
    """The compiled kernel's nodal plate under the mean axes' cart (the cart's columns padded with zero nodal
    values)."""
    fe = mean_scene.replace(**{"plate.basis": "fe"})
    general = _run(fe, {"solver.method": "dop853", "solver.tol": 1e-12, "solver.accuracy": 0.0})
    fast = _run(fe, {**TRIG, "solver.method": "trig6", "solver.dt": FAST_PATH_DT, "solver.kernel": "numba"})
    assert _error(fast, general) < FAST_PATH_TOL


def test_the_model_differs_from_the_lumped_one_at_second_order(mean_scene):
    """The mean axes' model drops the inertia's change and the legs' relative angular momentum, both
    second order in the deflection: against the exact lumped model (deck frame) at two amplitudes."""
    diffs = []
    for eta1 in (-20.0, -10.0):
        common = {"initial.eta1": eta1, "solver.method": "dop853", "solver.tol": 1e-12, "solver.accuracy": 0.0}
        diffs.append(_error(_run(mean_scene, common), _run(mean_scene, {**common, **DECK})))
    assert diffs[0] < MODEL_DIFFERENCE_BOUND
    assert diffs[0] / diffs[1] > SECOND_ORDER_RATIO, diffs


def test_the_contact_forces_of_the_output_rows_move_the_cart_by_newtons_law(mean_model):
    """The contact forces of the output channels (tricontact.sim.observables.channel_blocks, what every inertial run
    reports) against the cart's momentum rate along a DOP853 run of the mean axes' model: ``m dv/dt = sum f_k``
    (no load), dv/dt by central differences of the run's dense output; and the rows of a block are its states'
    rows one at a time."""
    sim = Simulation(mean_model, 3.0, method="dop853", tol=1e-12, formulation="inertial", stabilization="none")
    centres = np.array([0.5, 1.3, 2.1, 2.9])
    times = (centres[:, None] + np.array([-NEWTON_STEP, 0.0, NEWTON_STEP])).ravel()
    ts, ys = map(np.array, zip(*sim.states_at(times)))
    v = ys[:, layout_of(mean_model).slices()["v"]].reshape(len(centres), 3, 3)
    momentum_rate = mean_model.mass * (v[:, 2] - v[:, 0]) / (2.0 * NEWTON_STEP)
    rows = channel_rows(mean_model, ts, ys)
    names = channel_names(mean_model)
    forces = rows[:, [names.index(f"f{p}_{c}") for p in "ABC" for c in "xyz"]].reshape(len(centres), 3, 3, 3)
    total = forces[:, 1].sum(axis=1)                          # at the centre times
    assert np.abs(total).max() > 1.0                          # the feet carry force ...
    assert np.abs(total - momentum_rate).max() <= NEWTON_MATCH * np.abs(total).max()   # ... that moves the cart
    single = np.array([row(mean_model, t, Inertial().outputs(mean_model, y, t)) for t, y in zip(ts, ys)])
    np.testing.assert_allclose(single, rows, rtol=SAME_ROWS, atol=SAME_ROWS)


def test_the_hinge_chain_draws_the_cart_where_it_is(mean_model):
    """The web UI draws from the hinge state (formulation.to_eliminated): its feet and parts energy are the
    mean axes' model's."""
    y = Inertial().assemble(mean_model)
    st = layout_of(mean_model).unpack(y)
    feet = contacts(mean_model, st.x, st.quat, st.eta, st.xi).feet[0]
    hinge = Inertial().to_eliminated(mean_model, y)
    np.testing.assert_allclose(cart_points_exact(mean_model, hinge[mean_model.layout.q])[:3], feet,
                               atol=ALGEBRA_TOL * 100.0)
    parts = energy_parts(mean_model, hinge)
    total = parts["plate_kinetic"] + parts["plate_strain"] + parts["cart_kinetic"] + parts["cart_strain"]
    assert total == pytest.approx(energy_inertial(mean_model, y), rel=ALGEBRA_TOL)


def test_legs_start_settled(mean_model, mean_scene):
    y = Inertial().assemble(mean_model)
    sl, npl = layout_of(mean_model).slices(), mean_model.n_plate_modes
    zeta = y[sl["eta"]][npl:]
    assert np.max(np.abs(zeta)) > 1e-3                 # the initial loads do deflect the soft legs
    zdd = evaluate_inertial(mean_model, y).derivative[sl["eta_dot"]][npl:]
    assert np.max(np.abs(zdd)) <= SETTLED_TOL * np.max(np.abs(mean_model.omega2[npl:] * zeta))
    raw = Inertial().assemble(build_model(mean_scene.replace(**{"cart.start_deflected": False})))
    assert np.all(raw[sl["eta"]][npl:] == 0)


def test_auto_runs_it_on_the_trigonometric_step(mean_scene):
    tr = run(build_model(mean_scene.replace(**{"solver.accuracy": 1e-9})), t_end=5.0)
    assert tr.method.startswith("trig") and tr.finished


@pytest.mark.parametrize("key, value, match", [
    ("solver.formulation", "eliminated", "inertial formulation"),
    ("initial.static", True, "mean axes"),
    ("load.gravity", [0.0, 0.0, -9.81], "mean axes"),
    ("plate.basis", "truss", "mean axes"),
])
def test_what_the_mean_axes_do_not_model_is_refused(key, value, match):
    with pytest.raises(SceneError, match=match) as err:
        load_scene("paper-flexible-cart", {key: value})
    assert key in str(err.value)
