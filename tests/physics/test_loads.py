"""Loads, prescribed travel and the static start: the plate's self-weight against its
closed form and Navier's series, gravity on the cart against statics and free fall along the rail,
the load's work against its potential, the energy balance with a load on a flexible cart, the
prescribed drive against m s'' = F on a rigid truss and in balance on the flexible one, the
paper scene untouched, and bad input naming its key.  Each tolerance is a named constant with its
reason."""
import subprocess
import sys

import numpy as np
import pytest

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.bodies.drive import has_loads
from tricontact.sim.bodies.fe_plate import FEPlate
from tricontact.sim.bodies.load import quadrature_self_weight, simply_supported_self_weight
from tricontact.sim.core.errors import AssemblyError, SceneError
from tricontact.sim.dynamics.assembly import assemble
from tricontact.sim.dynamics.eliminated import evaluate_staged
from tricontact.sim.io.trajectory import read_csv
from tricontact.sim.observables import moving_force as mf

#: Closed-form self-weight against the 8-node Gauss rule on 32 cells per side (98 modes, up to
#: i = 13 half-waves, k h = 1.3 rad per cell: the rule's error ~ (k h)^16 (8!)^4 / (17 (16!)^3) is
#: ~1e-21 of each term), relative to the largest term: rounding.
SELF_WEIGHT_REL = 1e-12
#: The FE plate's quadrature: 2 and 4 Gauss nodes per element side are both exact on its bicubic
#: shapes, so they agree to rounding, relative to the largest term.
FE_EXACT_REL = 1e-12
#: Static start against the closed forms (Navier's series on the same modes plus the cart's own
#: weight on its feet): the static Newton's tolerance (1e-12 of the modal forces) and the 10 g cart's
#: tilt on the deflected plate (its shares change by the slope times the 1 cm leg height /
#: 4 m, ~1e-8 of a ~1e-7 m part): relative to the deflection.
STATIC_REL = 1e-9
#: Timoshenko's tabulated coefficient of the simply supported square plate's centre deflection
#: under uniform load, w = alpha q a^4 / D (nu = 0.3), is given to 3 digits: 0.00406.
TIMOSHENKO_ALPHA, TIMOSHENKO_DIGITS = 0.00406, 5e-6
#: A rigid cart on a frozen flat plate: forces and motion are exact to rounding of ~1e3 N sums.
EXACT_REL = 1e-12
#: Free slide along the rail, X(t) = X0 + g_x t^2/2 (a polynomial: DOP853 at tol 1e-9 is exact to
#: rounding on it), m.
SLIDE_TOL = 1e-10
#: Work of the load against its potential (an identity of the exact motion, independent of the
#: quadrature) and E - E0 - W, relative to the largest energy: the paper scene's energy bound
#: (tests/physics/test_physics.py); measured 3.9e-14 and 6.6e-13 over 20 s of the paper scene.
WORK_REL = 1e-10
#: Prescribed travel on the rigid truss: s on its reference and F = m a_ref to rounding.
PRESCRIBED_ABS = 1e-12
#: Energy balance of the prescribed move on the flexible, damped truss (4 modes, 5 % damping, its
#: start: ramp to top speed; W up to 1.1 J), J: measured 7.6e-11 J (the controlled drive's same move:
#: 4.1e-11 J), the 4-node quadrature on pieces of pi rad and the integrator at tol 1e-9.
TRUSS_BALANCE = 1e-9


def _grav_paper(**over):
    """The paper's plate with a light cart (10 g, legs 1 cm) under a small gravity g (m/s^2)."""
    base = {"plate.modes": 98, "cart.mass": 0.01, "cart.inertia": [0.01, 0.01, 0.01],
            "cart.leg_a": [-2.0, -2.0, -0.01], "cart.leg_b": [2.0, -2.0, -0.01], "cart.leg_c": [0.0, 2.0, -0.01],
            "initial.eta1": 0.0, "initial.static": True, "load.gravity": [0.0, 0.0, -0.01]}
    return load_scene("paper", {**base, **over})


# ---- the plate's self-weight -------------------------------------------------------------------

def test_self_weight_closed_form_matches_quadrature():
    model = build_model(_grav_paper())
    g = np.array([0.3, -0.2, -9.81])                    # in-plane parts do no work on transverse modes
    closed = simply_supported_self_weight(model.basis, g)
    mu_h = 2770.0 * 0.01
    edges = np.linspace(0.0, 25.0, 33)
    quad = quadrature_self_weight(model.basis, mu_h, g, edges, edges, nodes=8)
    assert np.max(np.abs(quad - closed)) < SELF_WEIGHT_REL * np.max(np.abs(closed))
    ik = np.array(model.basis.modes)
    even = (ik[:, 0] % 2 == 0) | (ik[:, 1] % 2 == 0)
    assert np.all(closed[even] == 0.0) and np.all(closed[~even] < 0.0)   # only odd-odd modes weigh, downward


def test_fe_self_weight_quadrature_is_exact_and_near_the_analytic():
    fe = FEPlate(25.0, 25.0, 0.01, 2770.0, 6.9e10, 0.3, 4, elements=(8, 8))
    g = np.array([0.0, 0.0, -9.81])
    q4 = quadrature_self_weight(fe, 27.7, g, fe.xs, fe.ys, nodes=4)
    q2 = quadrature_self_weight(fe, 27.7, g, fe.xs, fe.ys, nodes=2)
    assert np.max(np.abs(q4 - q2)) < FE_EXACT_REL * np.max(np.abs(q4))
    model = build_model(_grav_paper(**{"plate.basis": "fe", "plate.modes": 4, "plate.fe_elements": 8}))
    assert np.allclose(model.load.modal, q4 * 0.01 / 9.81, rtol=0, atol=FE_EXACT_REL * np.max(np.abs(q4)))
    analytic = simply_supported_self_weight(build_model(_grav_paper(**{"plate.modes": 4})).basis, g)
    assert q4[0] == pytest.approx(analytic[0], rel=1e-3)      # mode (1,1): the 8 x 8 mesh's error


def test_static_start_under_self_weight_is_navier():
    """The plate at rest under its own weight and the cart's: eta_k = Q_k / Omega_k^2 per mode, so the
    midpoint deflection is Navier's double series on the same modes (16 q / (pi^6 D) sum over odd i, k
    of sin sin / (i k ((i/a)^2 + (k/b)^2)^2)) plus the cart's weight on its feet; the converged series
    is Timoshenko's 0.00406 q a^4 / D."""
    sc = _grav_paper()
    model = build_model(sc)
    y0, _ = assemble(model)
    rest = y0.copy()
    rest[model.layout.v] = 0.0
    assert np.max(np.abs(y0[model.layout.v][6:])) == 0.0                         # the modes at rest
    a, h, g = 25.0, 0.01, 0.01
    q = 2770.0 * h * g
    D = 6.9e10 * h**3 / (12.0 * (1.0 - 0.3**2))

    def navier(modes):
        total = 0.0
        for i, k in modes:
            if i % 2 and k % 2:
                total += np.sin(i * np.pi / 2) * np.sin(k * np.pi / 2) / (i * k * ((i / a) ** 2 + (k / a) ** 2) ** 2)
        return -16.0 * q / (np.pi**6 * D) * total

    legs = np.array([sc.cart.leg_a, sc.cart.leg_b, sc.cart.leg_c])
    xi = y0[model.layout.xi]
    feet_x, feet_y = np.array([xi[0], xi[1], xi[2]]), np.array([15.0, 15.0, xi[3]])
    shares = mf.static_foot_loads(legs[:, :2], sc.cart.mass * g)
    cart = -sum(f * (model.basis.evaluate(x, y).u[0, 2] / model.omega2) @ model.mid_row
                for f, x, y in zip(shares, feet_x, feet_y))
    w_mid = model.mid_row @ y0[6:6 + model.n_modes]
    expected = navier(model.basis.modes) + cart
    assert abs(w_mid - expected) < STATIC_REL * abs(expected), f"{w_mid!r} vs {expected!r}"
    assert abs(cart) > 1e3 * STATIC_REL * abs(expected)                          # the cart's part is seen
    converged = navier([(i, k) for i in range(1, 400, 2) for k in range(1, 400, 2)])
    assert abs(-converged * D / (q * a**4) - TIMOSHENKO_ALPHA) < TIMOSHENKO_DIGITS
    # in equilibrium: the modal accelerations with every rate zero and A1 held
    assert np.max(np.abs(evaluate_staged(model, rest, 0.0, hold=True).nu_ddot[6:])) < 1e-12 * np.max(
        np.abs(model.load.modal))


@pytest.mark.parametrize("mass, jacobians", [(0.01, 0), (1000.0, 1)], ids=["light cart", "heavy cart"])
def test_the_static_start_settles_by_broyden_or_by_its_fallback(monkeypatch, mass, jacobians):
    """moving-load's static start (its 100 modes): with the light cart, Broyden's updates from -Omega^2 alone; with a
    1000 kg cart, whose inertia couples the modes strongly through the contacts, Broyden's first steps fail to
    cut the residual and the finite-difference Jacobian takes over. Both end at rest in equilibrium (the
    modal accelerations with every rate zero and A1 held)."""
    from tricontact.sim.dynamics import assembly
    built = []
    real = assembly._static_jacobian
    monkeypatch.setattr(assembly, "_static_jacobian", lambda *a: built.append(1) or real(*a))
    with pytest.warns(UserWarning, match="plate.modes = 100"):        # the scene's split pair, noted
        model = build_model(load_scene("moving-load", {"cart.mass": mass, "cart.inertia": [mass, mass, mass]}))
    y0, _ = assemble(model)
    assert len(built) == jacobians
    rest = y0.copy()
    rest[model.layout.v] = 0.0
    forces = np.max(np.abs(model.omega2 * y0[model.layout.q][6:]))
    assert np.max(np.abs(evaluate_staged(model, rest, 0.0, hold=True).nu_ddot[6:])) < 1e-12 * forces


# ---- gravity on the cart -------------------------------------------------------------------------

def _flat(**over):
    """The paper's cart on a frozen, flat plate (eta = 0)."""
    return load_scene("paper", {"plate.frozen": True, "initial.eta1": 0.0, "output.t_end": 4.0, "output.dt_out": 0.5,
                                **over})


def test_weight_on_a_flat_plate_is_carried_in_the_static_shares():
    traj = run(build_model(_flat(**{"load.gravity": [0.0, 0.0, -9.81]})))
    assert traj.finished, traj.status
    mg = 100.0 * 9.81
    for col, share in zip(("fA_n", "fB_n", "fC_n"), (0.25, 0.25, 0.5)):
        assert np.max(np.abs(traj[col] / (share * mg) - 1.0)) < EXACT_REL
    assert np.max(np.abs(traj["X"] - traj["X"][0])) < SLIDE_TOL and np.max(np.abs(traj["external_work"])) < 1e-12


def test_gravity_along_the_rail_slides_the_cart_freely():
    """Frictionless rails: the along-rail part of gravity accelerates the cart at g_x exactly, and its
    work is the kinetic energy gained."""
    traj = run(build_model(_flat(**{"load.gravity": [0.05, 0.0, -9.81]})))
    assert traj.finished, traj.status
    t = traj.t
    assert np.max(np.abs(traj["X"] - traj["X"][0] - 0.5 * 0.05 * t**2)) < SLIDE_TOL
    kinetic = 0.5 * 100.0 * (0.05 * t) ** 2
    assert np.max(np.abs(traj["energy"] - kinetic)) < WORK_REL * kinetic[-1]
    assert np.max(np.abs(traj["external_work"] - kinetic)) < WORK_REL * kinetic[-1]


def test_load_work_is_its_potential_difference():
    """A force on the cart and gravity on cart and plate on the paper scene's swinging plate: the loads
    are constant in the inertial frame, so their work is minus the change of their potential,
    W = (F + m g) . (r_cm(t) - r_cm(0)) + Q_plate . (eta(t) - eta(0)), an identity of the motion that
    the quadrature of their power (external_work) must meet, and E - E0 = W."""
    sc = load_scene("paper", {"load.force": [0.5, 0.2, -3.0], "load.gravity": [0.0, 0.0, -0.002],
                              "output.t_end": 20.0, "output.dt_out": 0.5})
    model = build_model(sc)
    traj = run(model)
    assert traj.finished, traj.status
    eta = np.column_stack([traj[f"eta{k}"] for k in range(1, model.n_modes + 1)])
    r = np.column_stack([traj["X"], traj["Y"], traj["Z"]])
    total = np.array(sc.load.force) + sc.cart.mass * np.array(sc.load.gravity)
    potential_drop = (r - r[0]) @ total + (eta - eta[0]) @ model.load.modal
    e, work = traj["energy"], traj["external_work"]
    scale = np.max(np.abs(e))
    assert np.max(np.abs(work - potential_drop)) < WORK_REL * scale
    assert np.max(np.abs(e - e[0] - work)) < WORK_REL * scale
    assert np.max(np.abs(work)) > 1e-3 * scale                        # the loads do work


def test_flexible_cart_under_gravity_balances_its_energy():
    """Gravity on each lumped mass of the flexible cart and on the plate, from a static start of every
    mode (plate and legs): at t = 0 the contacts carry the whole weight, then E - E0 = W."""
    sc = load_scene("paper-flexible-cart", {"cart.frame": "deck", "solver.formulation": "eliminated",
                                            "load.gravity": [0.0, 0.0, -0.01], "initial.static": True,
                                            "initial.eta1": 0.0, "output.t_end": 3.0, "output.dt_out": 0.5})
    model = build_model(sc)
    traj = run(model)
    assert traj.finished, traj.status
    y0, _ = assemble(model)
    rest = y0.copy()
    rest[model.layout.v] = 0.0
    ev = evaluate_staged(model, rest, 0.0, hold=True)            # the static start's equilibrium
    t_hat = ev.surf.tx[0] / np.linalg.norm(ev.surf.tx[0])
    total = ev.forces.sum(axis=0) + ev.loads.force * t_hat      # contacts and the hold at A1
    weight = sc.cart.mass * np.array(sc.load.gravity)
    assert np.max(np.abs(total + weight)) < EXACT_REL * 1e3 * np.linalg.norm(weight)   # ~1e3 terms
    assert np.max(np.abs(ev.nu_ddot)) < 1e-11                                      # at rest: no acceleration
    eta = np.column_stack([traj[f"eta{k}"] for k in range(1, model.n_plate_modes + 1)])
    r = np.column_stack([traj["X"], traj["Y"], traj["Z"]])           # the deforming cart's mass centre
    potential_drop = (r - r[0]) @ weight + (eta - eta[0]) @ model.load.modal[:model.n_plate_modes]
    e, work = traj["energy"], traj["external_work"]
    assert np.max(np.abs(work - potential_drop)) < WORK_REL * np.max(np.abs(e))
    assert np.max(np.abs(e - e[0] - work)) < WORK_REL * np.max(np.abs(e))


# ---- prescribed travel -----------------------------------------------------------------------------

def test_prescribed_travel_on_a_rigid_truss_is_m_s_ddot():
    """Frozen truss, prescribed trapezoid: s = s_ref(t) exactly and the drive force is m a_ref(t), the
    only force along the frictionless rail (steps at the profile's corners, where the steps end)."""
    sc = load_scene("mt-truss", {"plate.frozen": True, "drive.mode": "prescribed", "drive.target": 21.0,
                                 "output.t_end": 60.0, "output.dt_out": 0.5})     # the move ends at 55 s
    model = build_model(sc)
    traj = run(model)
    assert traj.finished, traj.status
    a_ref = np.array([model.controller.profile.at(t)[2] for t in traj.t])
    assert np.max(np.abs(traj["tracking_error"])) < PRESCRIBED_ABS
    assert np.max(np.abs(traj["drive_force"] - model.mass * a_ref)) < PRESCRIBED_ABS * model.mass
    assert np.max(np.abs(a_ref)) > 0 and traj["s"][-1] == pytest.approx(21.0, abs=PRESCRIBED_ABS)
    e, work = traj["energy"], traj["external_work"]
    assert np.max(np.abs(e - e[0] - work)) < WORK_REL * np.max(e)


def test_prescribed_travel_on_the_flexible_truss_balances():
    sc = load_scene("mt-truss", {"drive.mode": "prescribed", "drive.target": 21.0, "drive.acceleration": 0.05,
                                 "drive.top_speed": 0.05, "drive.t_start": 1.0, "output.t_end": 6.0,
                                 "output.dt_out": 0.5, "plate.modes": 4, "truss.damping_ratio": 0.05})
    traj = run(build_model(sc))
    assert traj.finished, traj.status
    e, work = traj["energy"], traj["external_work"]
    assert np.max(np.abs(e - e[0] - work)) < TRUSS_BALANCE
    assert np.max(np.abs(traj["tracking_error"])) < PRESCRIBED_ABS
    assert np.max(np.abs(traj["drive_force"])) > 1.0 and np.max(np.abs(work)) > 1e3 * TRUSS_BALANCE


# ---- the paper's scenes unchanged; the shipped scene; the command ----------------------------------

def test_paper_scene_has_no_load_and_keeps_its_fast_path():
    sc = load_scene("paper")
    model = build_model(sc)
    assert model.fused_path and model.load is None and not has_loads(sc) and not sc.initial.static
    assert "[load]" not in sc.to_toml()


def test_moving_load_scene_round_trips(tmp_path):
    sc = load_scene("moving-load")
    assert sc.drive.mode == "prescribed" and sc.initial.static and sc.load.force == (0.0, 0.0, -10.0)
    path = tmp_path / "ml.toml"
    path.write_text(sc.to_toml())
    assert load_scene(path) == sc


def test_headless_moving_load(tmp_path):
    out = tmp_path / "ml.csv"
    proc = subprocess.run([sys.executable, "-m", "tricontact", "--headless", "--scene", "moving-load", "--set",
                           "plate.modes=15", "--t-end", "0.5", "--out", str(out), "--no-plot"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    traj = read_csv(out)
    for col in ("drive_force", "external_work", "fA_n", "s"):
        assert col in traj.names and np.all(np.isfinite(traj[col]))
    assert traj["s"][-1] == pytest.approx(1.5, abs=1e-12) and "constant speed 2 m/s" in proc.stdout


# ---- bad input --------------------------------------------------------------------------------------

@pytest.mark.parametrize("scene, key, value", [
    ("paper", "load.force", [float("nan"), 0.0, 0.0]),
    ("paper", "load.gravity", [0.0, 0.0, float("inf")]),
    ("paper", "load.force", [1.0, 2.0]),
    ("mt-truss", "load.gravity", [0.0, 0.0, -9.81]),               # the truss has no mass per area
    ("paper-rotating-base", "load.force", [0.0, 0.0, -1.0]),       # a moving base
    ("moving-load", "drive.mode", "pushed"),
    ("moving-load", "drive.profile", "sine"),
    ("moving-load", "drive.speed", float("nan")),
    ("moving-load", "drive.end_station", 24.0),                     # B1 would stop beyond the plate
    ("moving-load", "drive.end_station", 0.25),                     # ... or the station lies behind the start
    ("moving-load", "solver.method", "nullspace"),
    ("moving-load", "solver.formulation", "augmented"),
    ("moving-load", "solver.stabilization", "energy"),
    ("moving-load", "initial.cart_speed", 1.0),
    ("moving-load", "initial.static", "yes"),
    ("moving-load", "initial.eta_dot1", 0.1),
    ("mt-truss", "drive.target", 49.0),
])
def test_bad_input_names_its_key(scene, key, value):
    with pytest.raises(SceneError) as info:
        load_scene(scene, {key: value})
    assert info.value.parameter == key, info.value


@pytest.mark.parametrize("over", [{"plate.frozen": True}, {"rails.mode": "planar"},
                                  {"solver.formulation": "inertial", "hinge.p_frame": "exp"}, {"base.motion": "rotation"}])
def test_static_start_refuses_what_it_cannot_settle(over):
    with pytest.raises(SceneError) as info:
        load_scene("paper", {"initial.static": True, **over})
    assert info.value.parameter == "initial.static", info.value


def test_static_start_that_does_not_converge_names_its_key():
    """A free plate has rigid-body modes (zero frequency): no static equilibrium under a net load."""
    sc = load_scene("paper", {"plate.basis": "fe", "plate.edges": "free", "plate.fe_elements": 4, "plate.modes": 6,
                              "initial.static": True, "load.force": [0.0, 0.0, -1.0], "initial.eta1": 0.0})
    with pytest.raises(AssemblyError) as info:
        assemble(build_model(sc))
    assert info.value.parameter == "initial.static"
