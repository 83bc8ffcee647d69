"""A prescribed motion of the plate's base (tricontact.sim.bodies.base_motion, tricontact.sim.observables.base_energy).

Layers: the motion law and the frame's acceleration terms against finite differences;
the plate's modal invariants against the sine modes' closed forms and the modal
inertial force against direct quadrature of the inertial acceleration field; closed-form
cart motions on a frozen flat plate (spin: cosh/sinh; spin-up: the rail ODE; constant
acceleration: a parabola); the energy balance E(t) - E(0) = W_base(t) on the flexible
plate; zero motion reproducing the fixed base; bad input.
"""
import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tricontact.sim import build_model, load_scene
from tricontact.sim.dynamics.assembly import assemble
from tricontact.sim.observables.base_energy import base_power, inertial_energy
from tricontact.sim.dynamics.eliminated import energy, evaluate_staged
from tricontact.sim.core.errors import SceneError
from tricontact.sim.contact.kinematics import cart_kinematics, cart_points_exact, cart_rotation
from tricontact.sim.runner import Simulation, run, sample_times
from tricontact.sim.observables.energy_balance import WorkSampler

from ..conftest import random_state

#: Central differences of the base law (quantities ~10 m, h = 1e-5 s / 1e-3 s for the
#: second derivative): truncation ~1e-10 and ~1e-8, rounding ~1e-10 and ~1e-8.
FD1_TOL = 1e-8
FD2_TOL = 5e-6
#: Products of sines integrated by the composite Gauss-Legendre rule: exact to rounding
#: (invariants of size up to 1e7 kg m^2, so relative).
QUAD_REL_TOL = 1e-12
#: Integrator tolerance of the closed-form runs; with DOP853 the global error of X over
#: 20-40 s stays within a few hundred times tol (README accuracy table: 5e-14 m at 1e-9
#: over 100 s, i.e. well below), so ...
RUN_TOL = 1e-10
#: ... the closed forms must hold to this, m (1e3 x tol, the scaled error bound we accept).
CLOSED_FORM_TOL = 1e3 * RUN_TOL
#: Energy balance: the gap |E(t) - E(0) - W_base(t)| is the integrator's error, so it must
#: scale with tol: over 30 s of the GENERAL motion it measured 0.0089 and 0.0099 x tol x max|E|
#: at tol 1e-9 and 1e-11 (a missing Coriolis term gives 6 J, 1e-3 relative); we accept 0.05
#: (5x the measured ratio) at both tolerances.
BALANCE_GAP_PER_TOL = 0.05
#: The same on the FE plate basis: measured 0.15 (tol 1e-9) and 0.41 (tol 1e-11); its
#: piecewise-polynomial curvatures make the right-hand side less smooth where a foot crosses
#: an element edge, so the ratio is larger than on the sine modes.  We accept 2.
FE_BALANCE_GAP_PER_TOL = 2.0
#: The work quadrature's share of that bound (4 against 8 Gauss-Legendre nodes per interval).
QUADRATURE_SHARE = 0.1

SPIN = {"base.motion": "rotation", "base.rotation_rate": 0.05, "base.rotation_centre": [10.0, 12.5, 0.0]}
FLAT_FROZEN = {"plate.frozen": True, "initial.eta1": 0.0}
GENERAL = {"base.motion": "rotation+translation", "base.rotation_rate": 0.03,
           "base.rotation_axis": [0.3, 0.2, 1.0], "base.rotation_acceleration": 0.001,
           "base.rotation_centre": [10.0, 14.0, 0.5], "base.translation_law": "sinusoid",
           "base.translation_amplitude": 0.5, "base.translation_frequency": 0.1,
           "base.translation_direction": [1.0, 1.0, 0.5]}


def model_of(**overrides):
    return build_model(load_scene("paper", overrides))


@pytest.fixture(scope="module")
def general():
    return model_of(**GENERAL)


# --- the motion law and the frame's inertial terms -------------------------------------------

def test_base_state_is_the_derivative_of_the_law(general):
    motion = general.base.motion
    r = np.array([3.0, -2.0, 0.7])
    for t in (0.0, 1.3, 7.9):
        bs = motion.at(t)

        def x(s):
            b = motion.at(s)
            return b.position + b.rotation @ r

        h, h2 = 1e-5, 1e-3
        C = bs.rotation
        np.testing.assert_allclose(C.T @ C, np.eye(3), atol=1e-15)
        Cdot = (motion.at(t + h).rotation - motion.at(t - h).rotation) / (2 * h)
        W = C.T @ Cdot
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], bs.omega, atol=FD1_TOL)
        np.testing.assert_allclose(C.T @ (x(t + h) - x(t - h)) / (2 * h), bs.velocity_of(r), atol=FD1_TOL)
        acc = C.T @ (x(t + h2) - 2 * x(t) + x(t - h2)) / h2**2
        np.testing.assert_allclose(acc, bs.acceleration_of(r, np.zeros(3), np.zeros(3)), atol=FD2_TOL)
        np.testing.assert_allclose((motion.at(t + h).omega - motion.at(t - h).omega) / (2 * h), bs.alpha,
                                   atol=FD1_TOL)


def test_cart_inertial_acceleration_and_angular_rates_against_finite_differences(general):
    """The terms base_forces and base_power use: along the path q(s) = q + s v + s^2/2 a."""
    model = general
    lay = model.layout
    rng = np.random.default_rng(5)
    motion = model.base.motion
    for _ in range(3):
        y = random_state(model, rng)
        q, v = y[lay.q], y[lay.v]
        a = rng.normal(0, 0.1, model.n_coords)
        t = float(rng.uniform(0, 10))
        kin = cart_kinematics(model, q, v)
        bs = motion.at(t)

        def cm_in_N(s):
            b = motion.at(t + s)
            return b.position + b.rotation @ cart_points_exact(model, q + s * v + 0.5 * s * s * a)[3]

        def rot_in_N(s):
            return motion.at(t + s).rotation @ cart_rotation(model, q + s * v + 0.5 * s * s * a)

        h = 1e-3
        acc = bs.rotation.T @ (cm_in_N(h) - 2 * cm_in_N(0) + cm_in_N(-h)) / h**2
        expected = bs.acceleration_of(kin.points[3], kin.J[3] @ v, kin.J[3] @ a + kin.bias[3])
        np.testing.assert_allclose(acc, expected, atol=FD2_TOL)

        def W_in_N(s):
            hh = 1e-6
            Rdot = (rot_in_N(s + hh) - rot_in_N(s - hh)) / (2 * hh)
            S = Rdot @ rot_in_N(s).T
            return np.array([S[2, 1], S[0, 2], S[1, 0]])

        W = bs.rotation @ (bs.omega + kin.omega)
        np.testing.assert_allclose(W_in_N(0.0), W, atol=FD1_TOL)
        W_dot = bs.alpha + kin.Jw @ a + kin.alpha_bias + np.cross(bs.omega, kin.omega)   # b1 components
        np.testing.assert_allclose(bs.rotation.T @ (W_in_N(h) - W_in_N(-h)) / (2 * h), W_dot, atol=1e-6)


# --- the plate's modal invariants ------------------------------------------------------------

@pytest.mark.parametrize("modes", [4, 30])
def test_plate_invariants_match_the_sine_modes_closed_forms(modes):
    general = model_of(**GENERAL, **{"plate.modes": modes})
    pl, basis, sc = general.base.plate, general.basis, general.scene.plate
    a, b, mu = sc.length_x, sc.length_y, sc.density * sc.thickness
    i, k, c = basis.kx * a / np.pi, basis.ky * b / np.pi, basis.amplitude
    one = lambda n, L: L / (n * np.pi) * (1 - np.cos(n * np.pi))           # int_0^L sin(n pi x/L) dx
    lin = lambda n, L: L**2 / (n * np.pi) * (-np.cos(n * np.pi))           # int_0^L x sin(n pi x/L) dx
    mass = mu * a * b

    def close(x, y):
        np.testing.assert_allclose(x, y, rtol=QUAD_REL_TOL, atol=QUAD_REL_TOL * np.max(np.abs(y)))

    close(pl.mass, mass)
    close(pl.first, [mass * a / 2, mass * b / 2, 0.0])
    close(pl.second, [[mass * a * a / 3, mass * a * b / 4, 0], [mass * a * b / 4, mass * b * b / 3, 0], [0, 0, 0]])
    close(pl.A[2], mu * c * one(i, a) * one(k, b))
    close(pl.E[2, 0], mu * c * lin(i, a) * one(k, b))
    close(pl.E[2, 1], mu * c * one(i, a) * lin(k, b))
    close(pl.K[2, 2], np.eye(general.n_modes))                   # mass normalisation
    for arr in (pl.A[:2], pl.E[:2], pl.E[:, 2], pl.K[:2], pl.K[:, :2]):
        assert np.all(arr == 0.0)                                # transverse modes


#: Fields over the plate integrated point by point with one global 60 x 60 Gauss-Legendre rule
#: (exact for the 4 sine modes' products and the quadratic rigid-body terms, to rounding):
#: agreement with the invariants' algebra to this relative size.
FIELD_REL_TOL = 1e-12


def plate_points(model, n=60):
    """Material points X, Y (P,) and masses dm (P,) of a global n x n Gauss-Legendre rule."""
    g, w = np.polynomial.legendre.leggauss(n)
    sc = model.scene.plate
    x, y = 0.5 * sc.length_x * (g + 1), 0.5 * sc.length_y * (g + 1)
    X, Y = (m.ravel() for m in np.meshgrid(x, y, indexing="ij"))
    dm = sc.density * sc.thickness * 0.25 * sc.length_x * sc.length_y * np.outer(w, w).ravel()
    return X, Y, dm


def test_modal_inertial_force_equals_the_integral_of_the_acceleration_field(general):
    """f = int Phi^T a dm (a without Phi eta_ddot), point by point instead of by the invariants."""
    model = general
    rng = np.random.default_rng(1)
    eta, eta_dot = rng.normal(0, 5, model.n_modes), rng.normal(0, 2, model.n_modes)
    bs = model.base.motion.at(3.7)
    X, Y, dm = plate_points(model)
    u = model.basis.evaluate(X, Y).u                                        # (P, 3, NM)
    r = np.stack([X, Y, 0 * X], axis=1) + u @ eta
    acc = bs.acceleration_of(r, u @ eta_dot, np.zeros_like(r))
    direct = np.einsum("p,pik,pi->k", dm, u, acc)
    np.testing.assert_allclose(model.base.plate.modal_inertial_force(bs, eta, eta_dot), direct,
                               rtol=0, atol=FIELD_REL_TOL * np.max(np.abs(direct)))


def test_inertial_energy_and_base_power_equal_their_integrals(general):
    """The plate's kinetic energy and base power from the invariants against the integrals of
    the velocity and acceleration fields point by point; the cart's from its absolute velocities.  Independent of
    the equations of motion: any nu_ddot will do."""
    model = general
    lay = model.layout
    rng = np.random.default_rng(8)
    y = random_state(model, rng)
    q, v = y[lay.q], y[lay.v]
    a = rng.normal(0, 0.1, model.n_coords)
    t = 4.2
    bs = model.base.motion.at(t)
    eta, eta_dot, eta_ddot = q[6:], v[6:], a[6:]
    X, Y, dm = plate_points(model)
    u = model.basis.evaluate(X, Y).u
    r = np.stack([X, Y, 0 * X], axis=1) + u @ eta
    vel = bs.velocity_of(r) + u @ eta_dot
    acc = bs.acceleration_of(r, u @ eta_dot, u @ eta_ddot)
    kin = cart_kinematics(model, q, v)
    V = bs.velocity_of(kin.points[3]) + kin.J[3] @ v
    W = bs.omega + kin.omega
    I_s = kin.R @ model.inertia @ kin.R.T
    cart = 0.5 * model.mass * V @ V + 0.5 * W @ I_s @ W
    strain = 0.5 * (model.omega2 * eta) @ eta
    direct_E = 0.5 * dm @ np.sum(vel * vel, axis=1) + strain + cart
    # cart power: its momentum rates against the transport velocity field
    a_cm = bs.acceleration_of(kin.points[3], kin.J[3] @ v, kin.J[3] @ a + kin.bias[3])
    W_dot = bs.alpha + kin.Jw @ a + kin.alpha_bias + np.cross(bs.omega, kin.omega)
    G_cm = I_s @ W_dot + np.cross(W, I_s @ W)
    p_cart = model.mass * a_cm @ bs.velocity_of(kin.points[3]) + bs.omega @ G_cm
    direct_P = dm @ np.sum(acc * bs.velocity_of(r), axis=1) + p_cart
    assert inertial_energy(model, y, t) == pytest.approx(direct_E, rel=FIELD_REL_TOL)
    assert base_power(model, y, t, a, kin) == pytest.approx(direct_P, rel=FIELD_REL_TOL)


# --- closed-form cart motions on a frozen flat plate -----------------------------------------

def frozen_flat_run(t_end, **base):
    model = model_of(**FLAT_FROZEN, **base, **{"initial.cart_speed": 0.02, "solver.tol": RUN_TOL,
                                               "output.t_end": t_end, "output.dt_out": 0.5})
    traj = run(model, accuracy=None)
    assert traj.finished, traj.status
    return model, traj


def test_spinning_base_cart_follows_cosh_along_the_rail():
    """Base spinning at Omega about the plate normal through c; flat frozen plate.

    The cart's attitude is locked to the plate (five constraints), its one DOF the rail
    coordinate x of the mass centre.  Kane's equation along the rail e1: the contact
    forces have no e1 component (frictionless rails, C free in the plane), the Coriolis
    force 2 Omega e3 x x' e1 is along e2, and the partial angular velocity is zero, so
    e1 . a = x'' - Omega^2 (x - c_x) = 0: x - c_x = (x0 - c_x) cosh(Omega t) + (v0/Omega) sinh(Omega t),
    whatever the cart's inertia and the feet's geometry.
    """
    om, cx = SPIN["base.rotation_rate"], SPIN["base.rotation_centre"][0]
    model, traj = frozen_flat_run(30.0, **SPIN)
    t, X = traj.t, traj["X"]
    v0 = model.scene.initial.cart_speed
    expected = cx + (X[0] - cx) * np.cosh(om * t) + v0 / om * np.sinh(om * t)
    assert np.max(np.abs(X - expected)) <= CLOSED_FORM_TOL
    for ch in ("Y", "Z", "roll", "pitch", "yaw"):
        assert np.ptp(traj[ch]) <= CLOSED_FORM_TOL, ch
    assert np.max(np.abs(X - expected[0])) > 1.0       # the cart did slide (not a test that cannot fail)


def test_spin_up_exercises_the_angular_acceleration_terms():
    """Spin-up at alpha about the normal: e1 . a = x'' - Omega(t)^2 (x - c_x) - alpha (y - c_y) = 0."""
    base = dict(SPIN, **{"base.rotation_rate": 0.02, "base.rotation_acceleration": 0.002,
                         "base.rotation_centre": [12.0, 10.0, 0.0]})
    model, traj = frozen_flat_run(25.0, **base)
    om0, al = 0.02, 0.002
    cx, cy = 12.0, 10.0
    yc = traj["Y"][0]

    def f(t, s):
        return [s[1], (om0 + al * t) ** 2 * (s[0] - cx) + al * (yc - cy)]

    ref = solve_ivp(f, (0, traj.t[-1]), [traj["X"][0], model.scene.initial.cart_speed], rtol=1e-13,
                    atol=1e-14, dense_output=True, method="DOP853")
    assert np.max(np.abs(traj["X"] - ref.sol(traj.t)[0])) <= CLOSED_FORM_TOL
    assert np.max(np.abs(traj["X"] - traj["X"][0])) > 1.0


def test_base_accelerating_along_the_rail_leaves_the_cart_behind():
    """Base accelerating at a along e1: x_rel = x0 + v0 t - a t^2 / 2 (b1 components)."""
    a = 0.01
    model, traj = frozen_flat_run(30.0, **{"base.motion": "translation", "base.translation_acceleration": a,
                                           "base.translation_velocity": 0.3})
    t = traj.t
    expected = traj["X"][0] + model.scene.initial.cart_speed * t - 0.5 * a * t * t
    assert np.max(np.abs(traj["X"] - expected)) <= CLOSED_FORM_TOL


# --- energy balance ---------------------------------------------------------------------------

def general_run(general, tol, t_end=30.0):
    model = build_model(general.scene.replace(**{"solver.tol": tol, "output.t_end": t_end, "output.dt_out": 0.25}))
    return model, run(model, accuracy=None)


@pytest.mark.parametrize("tol", [1e-9, 1e-11])
def test_energy_balance_closes_on_the_flexible_plate(general, tol):
    """Spin-up about a tilted axis plus a sinusoidal translation: E(t) - E(0) = W_base(t), to O(tol)."""
    model, traj = general_run(general, tol)
    assert traj.finished, traj.status
    E, W = traj["energy_inertial"], traj["base_work"]
    gap = np.max(np.abs(E - E[0] - W))
    assert gap <= BALANCE_GAP_PER_TOL * tol * np.max(np.abs(E)), gap / (tol * np.max(np.abs(E)))
    assert np.ptp(W) > 1e3                      # J: the base does work, the balance is not 0 = 0
    assert np.ptp(traj["eta1"]) > 1.0           # on a vibrating plate


def test_energy_balance_closes_on_the_fe_plate():
    tol = 1e-9
    model = model_of(**GENERAL, **{"plate.basis": "fe", "plate.fe_elements": 8, "solver.tol": tol,
                                   "output.t_end": 10.0, "output.dt_out": 0.25})
    K = model.base.plate.K
    np.testing.assert_allclose(np.trace(K, axis1=0, axis2=1), np.eye(model.n_modes), atol=1e-13)   # FE modes
    traj = run(model, accuracy=None)
    assert traj.finished, traj.status
    E, W = traj["energy_inertial"], traj["base_work"]
    gap = np.max(np.abs(E - E[0] - W))
    assert gap <= FE_BALANCE_GAP_PER_TOL * tol * np.max(np.abs(E)), gap / (tol * np.max(np.abs(E)))
    assert np.ptp(W) > 1e3


#: The null-space method (independent coordinates, Newton-rebuilt dependent ones) against
#: DOP853 on the eliminated form, both at tol 1e-9 over 10 s: measured 1.3e-11 m; accepted 1e-9 m.
METHODS_AGREE_TOL = 1e-9


def test_nullspace_method_agrees_and_balances(general):
    """The moving base through another reduction (tricontact.sim.integrators.formulations.NullSpace): same motion, same balance."""
    tol = 1e-9
    a = general_run(general, tol, 10.0)[1]
    model = build_model(general.scene.replace(**{"solver.method": "nullspace", "solver.stabilization": "none",
                                                 "solver.tol": tol, "output.t_end": 10.0, "output.dt_out": 0.25}))
    b = run(model, accuracy=None)
    assert b.finished, b.status
    for ch in ("X", "w_mid", "roll", "pitch"):
        assert np.max(np.abs(a[ch] - b[ch])) <= METHODS_AGREE_TOL, ch
    E, W = b["energy_inertial"], b["base_work"]
    assert np.max(np.abs(E - E[0] - W)) <= BALANCE_GAP_PER_TOL * tol * np.max(np.abs(E))


def test_work_quadrature_is_converged(general):
    """Twice the Gauss-Legendre nodes change W_base by a small share of the balance's bound."""
    tol, t_end = 1e-9, 10.0
    model, traj = general_run(general, tol, t_end)
    times = sample_times(t_end, 0.25)
    sampler = WorkSampler(model, Simulation(model, t_end), times, nodes=8)
    w8 = np.concatenate([works[:, 0] for _, _, works in sampler])      # W_base at each output time
    bound = QUADRATURE_SHARE * BALANCE_GAP_PER_TOL * tol * np.max(np.abs(traj["energy_inertial"]))
    assert np.max(np.abs(w8 - traj["base_work"])) <= bound


def test_spin_work_equals_omega_times_angular_momentum_change():
    """Constant spin about a fixed axis through c: P = omega . dH_c/dt, so W = omega . (H_c(t) - H_c(0)).

    H_c of the cart only on a frozen flat plate (the plate's rigid spin keeps its own H_c).
    """
    om, c = SPIN["base.rotation_rate"], np.array(SPIN["base.rotation_centre"])
    model, traj = frozen_flat_run(20.0, **SPIN)
    lay = model.layout
    Hz = []
    for t, state in Simulation(model, 20.0).states_at(traj.t):
        q, v = state[lay.q], state[lay.v]
        d = cart_points_exact(model, q)[3] - c
        v_abs = cart_kinematics(model, q, v).J[3] @ v + np.cross([0.0, 0.0, om], d)
        Hz.append(model.mass * np.cross(d, v_abs)[2] + model.inertia[2, 2] * om)   # attitude locked: W = Omega e3
    W = om * (np.array(Hz) - Hz[0])
    assert np.max(np.abs(W - traj["base_work"])) <= (BALANCE_GAP_PER_TOL * RUN_TOL
                                                     * np.max(np.abs(traj["energy_inertial"])))
    assert np.ptp(W) > 0.5                      # J: the cart gains and loses angular momentum


# --- zero motion is the fixed base ------------------------------------------------------------

def test_zero_motion_reproduces_the_fixed_base_exactly(paper_scene):
    fixed = build_model(paper_scene)
    assert fixed.base is None and fixed.fused_path           # the paper scene keeps its fast path
    still = build_model(paper_scene.replace(**{"base.motion": "rotation+translation", "base.rotation_rate": 0.0,
                                               "base.translation_acceleration": 0.0}))
    assert not still.fused_path
    staged_fixed = dataclasses.replace(fixed, fused_path=False)
    rng = np.random.default_rng(4)
    for _ in range(3):
        y = random_state(fixed, rng)
        t = float(rng.uniform(0, 50))
        assert np.array_equal(evaluate_staged(still, y, t).derivative, evaluate_staged(fixed, y, t).derivative)
        assert inertial_energy(still, y, t) == pytest.approx(energy(fixed, y), rel=1e-14)
        assert base_power(still, y, t) == 0.0
    a = run(staged_fixed, t_end=20.0, accuracy=None)
    b = run(still, t_end=20.0, accuracy=None)
    n = len(a.names)
    assert b.names[:n] == a.names and np.array_equal(b.data[:, :n], a.data)
    assert np.all(b["base_work"] == 0.0)
    # and the fixed-base fast path agrees with it to the formulations' level (README: 1e-13 m)
    c = run(fixed, t_end=20.0, accuracy=None)
    assert np.max(np.abs(c["X"] - a["X"])) <= 1e-11


def test_scene_round_trip_and_paper_text_unchanged(paper_scene, tmp_path):
    assert "[base]" not in paper_scene.to_toml()
    sc = load_scene("paper", GENERAL)
    path = tmp_path / "moving.toml"
    path.write_text(sc.to_toml())
    assert load_scene(path) == sc and "[base]" in sc.to_toml()


def test_shipped_rotating_base_scene_loads():
    model = build_model(load_scene("paper-rotating-base"))
    assert model.base is not None and model.base.motion.rotates
    y0, _ = assemble(model)
    assert np.isfinite(inertial_energy(model, y0, 0.0))


# --- bad input --------------------------------------------------------------------------------

@pytest.mark.parametrize("key, value", [
    ("base.motion", "wobble"),
    ("base.rotation_axis", [0.0, 0.0, 0.0]),
    ("base.rotation_axis", [0.0, 1.0]),
    ("base.rotation_centre", [0.0, float("nan"), 0.0]),
    ("base.rotation_rate", float("inf")),
    ("base.translation_law", "jerk"),
    ("base.translation_direction", [0.0, 0.0, 0.0]),
    ("base.translation_frequency", -1.0),
    ("base.translation_amplitude", "big"),
    ("base.spin", 1.0),
])
def test_bad_base_input_names_the_key(key, value):
    with pytest.raises(SceneError) as exc:
        load_scene("paper", {"base.motion": "rotation", key: value})
    assert exc.value.parameter.startswith(key)


@pytest.mark.parametrize("key, value", [
    ("solver.formulation", "augmented"),
    ("solver.formulation", "inertial"),
    ("solver.stabilization", "energy"),
    ("solver.small_angle", True),
    ("rails.mode", "planar"),
])
def test_unsupported_combinations_are_refused(key, value):
    load_scene("paper", {key: value})                   # fine on a fixed base
    with pytest.raises(SceneError) as exc:
        load_scene("paper", {**SPIN, key: value})
    assert exc.value.parameter == key


def test_headless_run_on_a_moving_base(tmp_path):
    import subprocess
    import sys

    from tricontact.sim.observables.base_energy import BASE_COLUMNS
    from tricontact.sim.io.trajectory import read_csv

    out = tmp_path / "rot.csv"
    r = subprocess.run([sys.executable, "-m", "tricontact", "--headless", "--scene", "paper-rotating-base", "--t-end", "2",
                        "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "moving base: inertial energy" in r.stdout and "balance" in r.stdout
    traj = read_csv(out)
    assert traj.names[-3:] == BASE_COLUMNS and "[base]" in traj.header["scene toml"]
    assert traj["base_work"][0] == 0.0 and np.all(np.isfinite(traj.data))
    r = subprocess.run([sys.executable, "-m", "tricontact", "--headless", "--set", "base.motion=wobble", "--t-end", "1",
                        "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "base.motion" in r.stderr and "wobble" in r.stderr
