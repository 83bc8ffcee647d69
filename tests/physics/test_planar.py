"""The three-DOF extension (paper Sec. VI, ``rails.mode = "planar"``): the cart free in x, y and yaw.

Physics checked: on a frozen flat plate the frictionless feet carry no in-plane force,
so the mass centre moves in a straight line at constant speed and the cart spins at a
constant rate (errors converge with the integrator's tolerance); on the flexible plate
the energy is conserved; with the rails imposed again the planar model reproduces the
paper's one-DOF model; the planar Jacobians and gamma match finite differences; bad
input is refused naming its key; a foot leaving the plate sideways stops the run.
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tricontact.sim import InputError, SceneError, build_model, load_scene, run
from tricontact.sim.dynamics.assembly import assemble
from tricontact.sim.contact.constraints import PLANAR_ELIMINATING_ROWS, eliminate, jacobians, plate_surface
from tricontact.sim.dynamics.eliminated import constraint_residual, evaluate, rhs
from tricontact.sim.contact.kinematics import cart_kinematics
from tricontact.sim.observables.channels import channel_names
from tricontact.sim.contact.planar import planar_state_from_rails, rails_state_from_planar
from tricontact.sim.dynamics.planar_on_rails import rhs_on_rails
from tricontact.sim.runner import Simulation

from ..conftest import random_state
from ..unit.test_kinematics import check_derivatives_against_finite_differences
from .test_physics import ENERGY_REL_BOUND

#: The launch of the frozen-flat runs: mass-centre velocity (m/s) and yaw rate (rad/s).
VX, VY, YAW_RATE = 0.05, 0.02, 0.02
#: Global error of a 100 s run per unit of the integrator's relative tolerance, for the
#: mass-centre position (m; components ~10 m, DOP853 with dense output; measured 7-27).
POSITION_ERR_PER_TOL = 100.0
#: The same for the yaw angle (rad; ~2 rad at the end; measured 0.03-0.05).
YAW_ERR_PER_TOL = 1.0
#: Z, roll and pitch are held by the normal constraints, exactly on the flat plate: rounding of ~10 m coordinates.
ROUNDING = 1e-12
#: Contact forces on the frozen flat plate: nothing accelerates, so only rounding (N).
FORCE_ROUNDING = 1e-10
#: Largest position residual of any sample, m (the core requirement the paper scene meets).
RESIDUAL_BOUND = 1e-12
#: Planar-on-rails against the rails model, both DOP853 at rtol 1e-12: the difference of
#: two global errors on ~10 m coordinates (measured 4e-12 m).
RAILS_MATCH_TOL = 1e-9
#: A1 must leave the rail by more than this (m) over 20 s when the rails are not imposed:
#: the rail carries a lateral force in the paper scene (measured: millimetres).
OFF_RAIL_MIN = 1e-4


def flat_scene(**overrides):
    base = {"rails.mode": "planar", "plate.frozen": True, "initial.eta1": 0.0,
            "initial.cart_vx": VX, "initial.cart_vy": VY, "initial.yaw_rate": YAW_RATE}
    return load_scene("paper", {**base, **overrides})


def straight_line_errors(tol):
    tr = run(build_model(flat_scene(**{"solver.tol": tol})), t_end=100.0, dt_out=0.5)
    assert tr.finished, tr.status
    t = tr.t
    x0, y0, yaw0 = tr["X"][0], tr["Y"][0], tr["yaw"][0]
    pos = max(np.abs(tr["X"] - (x0 + VX * t)).max(), np.abs(tr["Y"] - (y0 + VY * t)).max())
    yaw = np.abs(np.unwrap(tr["yaw"]) - (yaw0 + YAW_RATE * t)).max()
    held = max(np.abs(tr["Z"] - tr["Z"][0]).max(), np.abs(tr["roll"]).max(), np.abs(tr["pitch"]).max())
    force = np.abs(tr.data[:, tr.names.index("fA_x"):tr.names.index("fC_z") + 1]).max()
    return pos, yaw, held, force, tr


def test_frozen_flat_plate_straight_line_constant_speed_and_spin():
    errors = {}
    for tol in (1e-8, 1e-11):
        pos, yaw, held, force, tr = straight_line_errors(tol)
        errors[tol] = (pos, yaw)
        assert pos <= POSITION_ERR_PER_TOL * tol, (tol, pos)
        assert yaw <= YAW_ERR_PER_TOL * tol, (tol, yaw)
        assert held <= ROUNDING, held
        assert force <= FORCE_ROUNDING, force
        # The feet really slide in both directions (xi2, xi4 are the y of A1, B1).
        assert np.ptp(tr["xi2"]) > 1.0 and np.ptp(tr["xi4"]) > 1.0
    # The errors are the integrator's: they fall with its tolerance (1000x tighter, at least 100x smaller).
    assert errors[1e-11][0] < errors[1e-8][0] / 100
    assert errors[1e-11][1] < errors[1e-8][1] / 100


def test_initial_velocity_is_the_launch():
    model = build_model(load_scene("paper-planar"))
    y0, _ = assemble(model)
    lay = model.layout
    kin = cart_kinematics(model, y0[lay.q], y0[lay.v])
    sc = model.scene.initial
    np.testing.assert_allclose(kin.J[3][:2] @ y0[lay.v], [sc.cart_vx, sc.cart_vy], atol=1e-15)
    assert kin.omega[2] == pytest.approx(sc.yaw_rate, abs=1e-15)
    el = eliminate(*jacobians(model, kin, plate_surface(model, y0[lay.xi], y0[lay.q][6:])))
    np.testing.assert_allclose(el.J5 @ y0[lay.v], 0, atol=1e-14)
    assert np.abs(constraint_residual(model, y0)).max() <= RESIDUAL_BOUND


def test_flexible_plate_conserves_energy():
    model = build_model(load_scene("paper-planar"))
    tr = run(model)
    assert tr.finished, tr.status
    e = tr["energy"]
    assert np.ptp(e) / e[0] <= ENERGY_REL_BOUND, np.ptp(e) / e[0]
    assert tr["residual"].max() <= RESIDUAL_BOUND
    # A genuinely planar run: it travels and turns, and its feet leave the line y = 15 m.
    assert np.ptp(tr["X"]) > 1.0 and np.ptp(tr["Y"]) > 0.1 and np.ptp(np.unwrap(tr["yaw"])) > 1.0
    assert np.ptp(tr["xi2"]) > 0.1
    names = channel_names(model)
    assert names[8:14] == ("xi1", "xi2", "xi3", "xi4", "xi5", "xi6") and names[14] == "eta1"


@pytest.mark.parametrize("overrides", [{}, {"initial.cart_speed": 0.3, "initial.eta_dot2": 3.0, "initial.eta3": 5.0}])
def test_restricted_to_rails_reproduces_the_one_dof_model(overrides):
    """The planar model plus the constraints y_A1 = y_B1 = rail1_y is the rails model.

    Mechanically the two are the same system (rail 1 takes the lateral forces at A and
    B), in different coordinates and with different eliminations; the rails run uses
    the fast path, the restricted planar run the planar Jacobians, elimination and gamma.
    """
    rails = build_model(load_scene("paper", overrides))
    planar_keys = {k: v for k, v in overrides.items() if k != "initial.cart_speed"}
    planar = build_model(load_scene("paper", {"rails.mode": "planar", **planar_keys}))
    y0 = assemble(rails)[0]
    yp0 = planar_state_from_rails(rails, planar, y0)
    assert np.abs(constraint_residual(planar, yp0)).max() <= RESIDUAL_BOUND
    t_eval = np.linspace(0.0, 20.0, 41)
    opts = dict(method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t_eval)
    ref = solve_ivp(lambda t, y: rhs(rails, t, y), (0.0, 20.0), y0, **opts)
    res = solve_ivp(lambda t, y: rhs_on_rails(planar, t, y), (0.0, 20.0), yp0, **opts)
    back = np.array([rails_state_from_planar(planar, rails, y) for y in res.y.T])
    assert np.abs(back - ref.y.T).max() <= RAILS_MATCH_TOL
    # The rails are doing work: unrestricted, the same start drifts off rail 1.
    free = solve_ivp(lambda t, y: rhs(planar, t, y), (0.0, 20.0), yp0, **opts)
    assert np.abs(free.y[planar.layout.xi][1] - rails.rail1_y).max() > OFF_RAIL_MIN


@pytest.fixture(scope="module")
def planar_models():
    sc = load_scene("paper-planar")
    return {
        "exact-euler": build_model(sc),
        "exact-exp": build_model(sc.replace(**{"hinge.p_frame": "exp"})),
        "p-moved": build_model(sc.replace(**{"hinge.p_node": [12.0, 6.0, 0.0]})),
        "exact-10modes": build_model(sc.replace(**{"plate.modes": 10})),
    }


@pytest.mark.parametrize("name", ["exact-euler", "exact-exp", "p-moved", "exact-10modes"])
def test_planar_jacobians_and_gamma_against_finite_differences(planar_models, name):
    """Phi_xi (9, 6) and gamma with the y-rates of A1 and B1 (their w_xy, w_yy, U_y terms)."""
    model = planar_models[name]
    assert model.layout.n_xi == 6 and not model.fused_path
    check_derivatives_against_finite_differences(model, np.random.default_rng(5))


def test_planar_elimination_is_frictionless_and_consistent(planar_models):
    model = planar_models["exact-euler"]
    lay = model.layout
    y = random_state(model, np.random.default_rng(8))
    q, v, xi = y[lay.q], y[lay.v], y[lay.xi]
    kin = cart_kinematics(model, q, v)
    Phi_q, Phi_xi = jacobians(model, kin, plate_surface(model, xi, q[6:]))
    el = eliminate(Phi_q, Phi_xi)
    assert el.J5.shape == (3, model.n_coords) and el.xi_of_v.shape == (6, model.n_coords)
    np.testing.assert_allclose(el.L @ Phi_xi, 0, atol=1e-14)     # no force along either tangent
    xid = el.xi_of_v @ v
    np.testing.assert_allclose((Phi_q @ v + Phi_xi @ xid)[PLANAR_ELIMINATING_ROWS], 0, atol=1e-13)
    v_ok = v.copy()
    v_ok[:6] -= np.linalg.lstsq(el.J5[:, :6], el.J5 @ v, rcond=None)[0]
    np.testing.assert_allclose(Phi_q @ v_ok + Phi_xi @ (el.xi_of_v @ v_ok), 0, atol=1e-13)
    # Three rigid DOFs remain: the kept constraints leave a 3-dimensional space of cart rates.
    assert np.linalg.matrix_rank(el.J5[:, :6]) == 3
    # The contact forces of a right-hand side are normal to the deformed plate at each foot.
    ev = evaluate(model, y)
    surf = plate_surface(model, xi, q[6:])
    scale = np.abs(ev.forces).max()
    np.testing.assert_allclose(np.einsum("kj,kj->k", ev.forces, surf.tx), 0, atol=1e-12 * scale)
    np.testing.assert_allclose(np.einsum("kj,kj->k", ev.forces, surf.ty), 0, atol=1e-12 * scale)


BAD_PLANAR = [
    ({"rails.mode": "circular"}, "rails.mode", "circular"),
    ({"rails.mode": "planar", "initial.cart_speed": 0.5}, "initial.cart_speed", 0.5),
    ({"initial.cart_vx": 0.1}, "initial.cart_vx", 0.1),                    # rails mode
    ({"initial.yaw_rate": 0.1}, "initial.yaw_rate", 0.1),
    ({"rails.mode": "planar", "initial.cart_vy": float("nan")}, "initial.cart_vy", float("nan")),
    ({"rails.mode": "planar", "initial.cart_vx": 2e3}, "initial.cart_vx", 2e3),
    ({"rails.mode": "planar", "initial.yaw_rate": -1e9}, "initial.yaw_rate", -1e9),
    ({"rails.mode": "planar", "solver.formulation": "augmented"}, "solver.formulation", "augmented"),
    ({"rails.mode": "planar", "solver.method": "nullspace", "solver.stabilization": "none"},
     "solver.method", "nullspace"),
    ({"rails.mode": "planar", "initial.a1_x": 24.0}, "initial.a1_x", 24.0),   # B1 outside the plate
    ({"rails.mode": "planar", "solver.small_angle": True}, "solver.small_angle", True),
    ({"rails.mode": "planar", "plate.basis": "truss"}, "plate.basis", "truss"),
]


@pytest.mark.parametrize("overrides,key,value", BAD_PLANAR)
def test_bad_planar_input_names_the_key(overrides, key, value):
    with pytest.raises(SceneError) as info:
        load_scene("paper", overrides)
    assert info.value.parameter == key
    assert repr(value) in str(info.value), str(info.value)


def test_foot_leaving_the_plate_sideways_stops_cleanly():
    """C1 starts at y = 19 m; launched at 1 m/s along y on the flat plate it reaches y = 25 m at t = 6 s."""
    model = build_model(flat_scene(**{"initial.cart_vx": 0.0, "initial.cart_vy": 1.0, "initial.yaw_rate": 0.0}))
    sim = Simulation(model, t_end=20.0)
    list(sim.states_at(np.array([20.0])))
    assert sim.stopped is not None and "C1" in sim.stopped.reason and "left the plate" in sim.stopped.reason
    assert sim.stepper.valid_until == pytest.approx(6.0, abs=1e-9)
    tr = run(model, t_end=20.0)
    assert not tr.finished and "C1" in tr.status
    assert tr.t[-1] <= 6.0 < tr.t[-1] + 0.1 + 1e-9          # every sample up to the stop kept
    assert np.all(np.isfinite(tr.data)) and tr["xi6"][-1] <= 25.0


@pytest.mark.parametrize("option,value", [("formulation", "augmented"),
                                          ("method", "nullspace")])
def test_planar_run_refuses_unsupported_overrides(option, value):
    """Options given to the run (not through the scene) are refused the same way."""
    model = build_model(load_scene("paper-planar"))
    kwargs = {option: value, **({"stabilization": "none"} if value == "nullspace" else {})}
    with pytest.raises(InputError) as info:
        Simulation(model, t_end=1.0, **kwargs)
    assert info.value.parameter == f"solver.{option}" and info.value.value == value


def test_planar_model_refuses_small_angle_kinematics():
    with pytest.raises(SceneError) as info:
        build_model(load_scene("paper-planar"), small_angle=True)
    assert info.value.parameter == "solver.small_angle"


def test_flexible_cart_over_the_plate_in_planar_mode_conserves_energy():
    """Planar mode composes with the flexible cart (its modes after the plate's): 20 s, energy and residual."""
    scene = load_scene("paper-flexible-cart", {"rails.mode": "planar", "initial.cart_speed": 0.0,
                                               "initial.cart_vx": VX, "initial.cart_vy": VY,
                                               "initial.yaw_rate": YAW_RATE})
    tr = run(build_model(scene), t_end=20.0, dt_out=0.5)
    assert tr.finished, tr.status
    e = tr["energy"]
    assert np.ptp(e) / e[0] <= ENERGY_REL_BOUND and tr["residual"].max() <= RESIDUAL_BOUND
    assert np.ptp(tr["xi2"]) > 0.01                 # A1 left the line y = 15 m
