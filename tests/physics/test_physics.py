"""Physics of the paper scene: assembly, conservation, convergence, Newton's laws, limits.

Figures asked for by the core issue; each tolerance is a named constant with its reason.
"""
import numpy as np
import pytest

from tricontact.sim import build_model, run
from tricontact.sim.dynamics.eliminated import energy, evaluate
from tricontact.sim.contact.kinematics import cart_kinematics

#: Energy of the paper's initial condition, 1/2 Omega_11^2 eta1^2 (J), printed to 4 decimals.
E0_PAPER, E0_PRINTED_TOL = 45.5068, 5e-5
#: w_mid(0) printed to 7 decimals (m).
WMID0_PAPER, WMID0_PRINTED_TOL = -0.3040046, 5e-8
#: Required by the core issue: residual of the nine constraints at every sample (m).
RESIDUAL_BOUND = 1e-12
#: Required: total energy constant to this relative amount over 100 s.
ENERGY_REL_BOUND = 1e-10
#: Required: trajectory accuracy over 100 s, shown by tightening the tolerance 1000x.
POSITION_ACCURACY, ANGLE_ACCURACY = 1e-7, 1e-8
#: Newton's laws hold to rounding: forces ~2 N, accelerations ~0.05 m/s^2 -> 1e-10 absolute.
NEWTON_TOL = 1e-10
#: Reversibility at tol 1e-12: the global error of a 20 s run there is ~1e-13 m (README table).
REVERSAL_TOL = 1e-9
#: p-frame independence: two parametrisations agree to the integration error (~1e-12 m).
PFRAME_TOL_M, PFRAME_TOL_RAD = 1e-9, 1e-10


@pytest.fixture(scope="module")
def paper_run(paper_model):
    return run(paper_model, t_end=100.0)


def test_assembly(paper_model, paper_y0):
    from tricontact.sim.dynamics.eliminated import constraint_residual

    assert np.max(np.abs(constraint_residual(paper_model, paper_y0))) <= RESIDUAL_BOUND
    assert abs(paper_model.mid_row @ paper_y0[6:10] - WMID0_PAPER) < WMID0_PRINTED_TOL
    assert abs(energy(paper_model, paper_y0) - E0_PAPER) < E0_PRINTED_TOL
    e_closed = 0.5 * paper_model.basis.frequencies[0] ** 2 * 20.0**2
    assert energy(paper_model, paper_y0) == pytest.approx(e_closed, rel=1e-15)
    assert paper_y0[paper_model.layout.xi][0] == 10.0


def test_energy_and_residual_over_100s(paper_run):
    assert paper_run.finished, paper_run.status
    e = paper_run["energy"]
    drift = np.max(np.abs(e - e[0])) / e[0]
    assert drift <= ENERGY_REL_BOUND, f"energy drift {drift:.3g}"
    assert np.max(paper_run["residual"]) <= RESIDUAL_BOUND
    assert paper_run.t[-1] == 100.0 and len(paper_run.t) == 1001


def test_converged_at_the_default_tolerance(paper_model, paper_run):
    tight = run(paper_model, t_end=100.0, tol=paper_model.scene.solver.tol / 1000)
    for name, bound in (("X", POSITION_ACCURACY), ("w_mid", POSITION_ACCURACY),
                        ("roll", ANGLE_ACCURACY), ("pitch", ANGLE_ACCURACY)):
        err = np.max(np.abs(paper_run[name] - tight[name]))
        assert err < bound, f"{name}: {err:.3g} >= {bound:g}"


def test_the_response_looks_like_the_papers_fig4(paper_run):
    """Fig. 4: w_mid harmonic at Omega_11, downhill drift of X, roll and pitch oscillating."""
    t, w = paper_run.t, paper_run["w_mid"]
    period = 2 * np.pi / 0.477005
    # The plate midpoint swings between about -0.304 m and +0.304 m at the first mode's period.
    assert w[0] == pytest.approx(-0.304, abs=1e-3) and np.max(w) > 0.29
    crossings = t[1:][np.diff(np.sign(w)) > 0]
    assert np.diff(crossings).mean() == pytest.approx(period, rel=0.01)
    X = paper_run["X"]
    assert X[-1] - X[0] > 0.1                      # the cart moves towards the plate centre
    assert paper_run["roll"][0] > 0 and paper_run["pitch"][0] > 0   # sign: see README


def newton_euler_residuals(model, flat):
    """Residuals of sum f = m a_cm, sum r x f = dH/dt, and the plate's modal equations."""
    ev = evaluate(model, flat)
    lay = model.layout
    q, v = flat[lay.q], flat[lay.v]
    kin = cart_kinematics(model, q, v)
    a_cm = kin.J[3] @ ev.nu_ddot + kin.bias[3]
    alpha = kin.Jw @ ev.nu_ddot + kin.alpha_bias
    I_s = kin.R @ model.inertia @ kin.R.T
    f = ev.forces                                     # (3, 3) on the cart at A, B, C
    r = kin.points[:3] - kin.points[3]
    force = f.sum(axis=0) - model.mass * a_cm
    moment = np.cross(r, f).sum(axis=0) - (I_s @ alpha + np.cross(kin.omega, I_s @ kin.omega))
    # The plate carries -f at the contact material points: eta'' + Omega^2 eta = -sum U_k^T f_k.
    modal = ev.nu_ddot[6:] + model.omega2 * q[6:] + np.einsum("kin,ki->n", ev.surf.U, f)
    return force, moment, modal


def test_contact_forces_obey_newtons_laws(paper_model, paper_run):
    from tricontact.sim.runner import Simulation

    sim = Simulation(paper_model, t_end=30.0)
    for t, state in sim.states_at(np.array([0.0, 7.3, 15.1, 29.9])):
        for res in newton_euler_residuals(paper_model, state):
            np.testing.assert_allclose(res, 0.0, atol=NEWTON_TOL)
    # Frictionless: A and B push normal to the rail tangent, C along the surface normal.
    ev = evaluate(paper_model, state)
    assert abs(ev.forces[0] @ ev.surf.tx[0]) < NEWTON_TOL
    assert abs(ev.forces[1] @ ev.surf.tx[1]) < NEWTON_TOL
    assert abs(ev.forces[2] @ ev.surf.tx[2]) < NEWTON_TOL and abs(ev.forces[2] @ ev.surf.ty[2]) < NEWTON_TOL


def test_time_reversibility(paper_model):
    """20 s forward, velocities reversed, 20 s back recovers the start (no dissipative terms).

    DOP853 is not itself a symmetric method; at tol 1e-12 its global error is far below
    REVERSAL_TOL, so the test checks the equations' reversibility.
    """
    from tricontact.sim.runner import Simulation
    from tricontact.sim.integrators.stepper import Stepper

    sim = Simulation(paper_model, t_end=20.0, tol=1e-12)
    end = sim.advance_to(20.0)
    lay = paper_model.layout
    back = end.copy()
    back[lay.v] *= -1
    st = Stepper(paper_model, back, 0.0, 20.0, tol=1e-12)
    while st.status == "running":
        st.step()
    final = np.array(st.y)
    final[lay.v] *= -1
    np.testing.assert_allclose(final, sim.y0, atol=REVERSAL_TOL)


def test_vanishing_cart_leaves_the_free_vibration(paper_scene):
    """Cart mass and inertias scaled by eps: eta1 -> -20 cos(Omega_11 t), with error O(eps)."""
    errs = []
    for eps in (1e-4, 1e-6):
        model = build_model(paper_scene.replace(**{"cart.mass": 100 * eps, "cart.inertia": [100 * eps] * 3}))
        tr = run(model, t_end=30.0)
        assert tr.finished, tr.status
        errs.append(np.max(np.abs(tr["eta1"] + 20 * np.cos(model.basis.frequencies[0] * tr.t))))
    ratio = errs[0] / errs[1]
    assert 50 < ratio < 200, f"error ratio {ratio:.3g} for eps ratio 100: not O(eps)"
    assert errs[1] < 1e-4


#: Samples come from dense output, not projected: on the frozen plate the steps are ~5 s long
#: and DOP853's 7th-order interpolant is off the constraints by up to ~1e-11 m between steps.
FROZEN_INTERPOLANT_RESIDUAL = 1e-10


def test_frozen_plate_conserves_cart_kinetic_energy(paper_scene):
    model = build_model(paper_scene.replace(**{"plate.frozen": True, "initial.cart_speed": 0.2}))
    tr = run(model, t_end=20.0)
    assert tr.finished, tr.status
    assert np.ptp(tr["energy"]) / (tr["energy"][0] - 45.5068) < 1e-10
    assert tr["X"][-1] - tr["X"][0] > 3.0               # it really travels along the rails
    assert np.max(tr["residual"]) <= FROZEN_INTERPOLANT_RESIDUAL
    np.testing.assert_allclose(tr["eta1"], -20.0, atol=0)


def test_p_frame_is_only_a_parametrisation(paper_scene, paper_run):
    other = build_model(paper_scene.replace(**{"hinge.p_frame": "exp", "hinge.p_node": [12.0, 6.0, 0.0]}))
    tr = run(other, t_end=100.0)
    for name in ("X", "Y", "Z", "w_mid", "xi1", "xi3", "xi4"):
        assert np.max(np.abs(tr[name] - paper_run[name])) < PFRAME_TOL_M, name
    for name in ("roll", "pitch", "yaw"):
        assert np.max(np.abs(tr[name] - paper_run[name])) < PFRAME_TOL_RAD, name


#: Small-angle against exact over 100 s (README table): stated bounds, 2-3x the measured
#: differences (X 3.9e-4 m, w_mid 1.8e-5 m, roll 1.5e-6 rad, pitch 1.1e-5 rad, residual 4.1e-3 m).
SMALL_ANGLE_BOUNDS = {"X": 1e-3, "w_mid": 5e-5, "roll": 5e-6, "pitch": 3e-5}
SMALL_ANGLE_RESIDUAL_BOUND = 1e-2


def test_small_angle_against_exact(paper_scene, paper_run):
    sa = run(build_model(paper_scene.replace(**{"solver.small_angle": True})), t_end=100.0, accuracy=None)
    assert sa.finished, sa.status
    for name, bound in SMALL_ANGLE_BOUNDS.items():
        diff = np.max(np.abs(sa[name] - paper_run[name]))
        assert bound / 100 < diff < bound, f"{name}: {diff:.3g}"
    # Its own energy is conserved; the exact constraints it violates at second order.
    assert np.ptp(sa["energy"]) / sa["energy"][0] < ENERGY_REL_BOUND
    assert 1e-4 < np.max(sa["residual"]) < SMALL_ANGLE_RESIDUAL_BOUND


#: Central differences of the dense output with h = 1e-3 s: truncation h^2/6 x (third
#: derivative ~1e-3) ~ 2e-10, interpolation error ~1e-13 / h ~ 1e-10.
TRAJECTORY_FD_TOL = 1e-8


def test_kinematics_consistent_along_a_trajectory(paper_model):
    """omega = vee(R_dot R^T) and v_cm = dX/dt by differences of the integrated motion."""
    from tricontact.sim.contact.kinematics import cart_points_exact, cart_rotation
    from tricontact.sim.runner import Simulation

    lay = paper_model.layout
    sim = Simulation(paper_model, t_end=12.0, tol=1e-12)
    h = 1e-3
    for t0 in (1.0, 4.3, 9.7):
        times = np.array([t0 - h, t0, t0 + h])
        states = dict(sim.states_at(times))
        ym, y0, yp = (states[float(t)] for t in times)
        q0, v0 = y0[lay.q], y0[lay.v]
        kin = cart_kinematics(paper_model, q0, v0)
        R = cart_rotation(paper_model, q0)
        W = (cart_rotation(paper_model, yp[lay.q]) - cart_rotation(paper_model, ym[lay.q])) / (2 * h) @ R.T
        np.testing.assert_allclose(kin.omega, [W[2, 1], W[0, 2], W[1, 0]], atol=TRAJECTORY_FD_TOL)
        dX = (cart_points_exact(paper_model, yp[lay.q])[3] - cart_points_exact(paper_model, ym[lay.q])[3]) / (2 * h)
        np.testing.assert_allclose(kin.J[3] @ v0, dX, atol=TRAJECTORY_FD_TOL)
        # The integrated xi follow the contact points: xi_dot from the elimination = d xi / dt.
        dxi = (ym[lay.xi] - yp[lay.xi]) / (-2 * h)
        np.testing.assert_allclose(evaluate(paper_model, y0).xi_dot, dxi, atol=TRAJECTORY_FD_TOL)


def test_normal_forces_change_sign_twice_a_period(paper_model, paper_run):
    """The cart rides the plate's vibration: the normal forces swing through zero twice per
    first-mode period (bilateral contacts hold the feet on), and they are the forces' components
    along the deformed surface normal."""
    from tricontact.sim.observables.channels import normal_force_events, surface_normals

    period = 2 * np.pi / paper_model.basis.frequencies[0]
    for ev in normal_force_events(paper_run):
        assert abs(len(ev["sign_changes"]) - 2 * 100.0 / period) <= 1.0, ev
        assert ev["peak_tension"] == pytest.approx(ev["peak_compression"], rel=0.1)
    k = 500
    xi = np.array([paper_run[f"xi{j}"][k] for j in range(1, 5)])
    eta = np.array([paper_run[f"eta{j}"][k] for j in range(1, 5)])
    f = np.array([[paper_run[f"f{p}_{c}"][k] for c in "xyz"] for p in "ABC"])
    n = surface_normals(paper_model, xi, eta)
    np.testing.assert_allclose([paper_run[c][k] for c in ("fA_n", "fB_n", "fC_n")],
                               np.einsum("kj,kj->k", f, n), atol=1e-12)
    assert np.all(n[:, 2] > 0.99)
