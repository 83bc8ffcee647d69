"""The constrained trigonometric integrator (tricontact.sim.integrators.trig): exactness, order, symmetry, energy, stability.

Accuracy only (speed lives in benchmarks/speed.py).  References are tight DOP853
runs of the *eliminated* formulation (the hinge chain), so every comparison is also two
independent formulations agreeing.  Runs are sampled at the method's own step ends
(``dt_out`` a multiple of ``dt``).
"""
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tricontact.sim import SceneError, build_model, load_scene, run
from tricontact.sim.core.errors import InputError
from tricontact.sim.runner import Simulation
from tricontact.sim.integrators.trig_core import SERIES_H_OMEGA, _linear_force_flow, phi_functions

#: Tolerance of the reference runs (DOP853 on the eliminated formulation); their error
#: (~1e-12 m) is far below the smallest error measured here (~1e-9 m).
REFERENCE_TOL = 1e-12
#: Observed order log2(e(2h) / e(h)) must lie within this of the nominal order: the
#: asymptotic constant still moves a little between the two steps measured (measured
#: 2.00 for trig at 4 and 16 modes, 3.98 and 3.83 for trig4).
ORDER_SLACK = 0.25
#: Series and direct forms of the phi-functions agree to this at the switch (the direct
#: form's cancellation costs ~2 log10(1/xi) digits there: ~1e-14).
PHI_SWITCH_TOL = 1e-13
#: The modal update against a tight numerical solution of the forced oscillator,
#: relative to the amplitude (DOP853 at rtol 1e-13 over ~5 periods).
FORCED_OSC_TOL = 1e-10
#: Step forward then back by the same h returns to the start to this (Newton stops at
#: 1e-12 m / 1e-12 m/s per step; the reverse step re-solves the same equations).
REVERSAL_TOL = 1e-10
#: Step-end constraint residual, m: Newton's stopping tolerance plus rounding.
RESIDUAL_TOL = 2e-12
#: Energy bounded: the largest |E - E0| in the second half of a long run is at most this
#: multiple of the first half's (a drift linear in t would double it).
ENERGY_HALVES_RATIO = 1.5
#: "Bounded": the energy stays within this relative error (with the top mode excited the
#: step-end sampling of its motion under the feet costs up to 3e-2 at 64 modes, dt 0.5 s:
#: bounded, not accurate; RK4 beyond its limit grows without bound, tests/unit/test_methods.py).
BOUNDED_ENERGY = 0.1
#: Time at which a contact leaves the plate, against the default path's, s (at dt 0.2 s the
#: 2nd-order method is ~1e-5 m off the tight trajectory after 11 s; at 1 m/s that is ~1e-5 s;
#: measured 8e-6 s).
LEAVING_TIME_TOL = 5e-5
#: The same accuracy as a tight run at many modes, dt far beyond the top mode's
#: explicit limit: errors in X and w_mid below this, m.
TARGET_ERROR = 1e-6


def model(**overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)            # 16 and 64 modes split a pair
        return build_model(load_scene("paper").replace(**overrides))


_REFS = {}


def reference(n_modes, t_end, dt_out):
    key = (n_modes, t_end, dt_out)
    if key not in _REFS:
        _REFS[key] = run(model(**{"plate.modes": n_modes}), t_end=t_end, dt_out=dt_out, tol=REFERENCE_TOL)
    return _REFS[key]


def trig_run(n_modes, method, dt, t_end, dt_out, **overrides):
    m = model(**{"plate.modes": n_modes, **overrides})
    return run(m, t_end=t_end, dt_out=dt_out, method=method, dt=dt, formulation="inertial", stabilization="none")


def error(tr, ref):
    assert tr.finished, tr.status
    return max(np.abs(tr["X"] - ref["X"]).max(), np.abs(tr["w_mid"] - ref["w_mid"]).max())


def test_phi_functions_series_meets_direct_form():
    xi = np.array([SERIES_H_OMEGA * (1 - 1e-12), SERIES_H_OMEGA * (1 + 1e-12)])
    below, above = phi_functions(xi[:1]), phi_functions(xi[1:])
    for b, a in zip(below, above):
        assert abs(b[0] - a[0]) <= PHI_SWITCH_TOL * abs(a[0])
    c1, c2, c3 = phi_functions(np.array([0.0, 1e-9]))
    np.testing.assert_allclose([c1[0], c2[0], c3[0]], [1.0, 0.5, 1.0 / 6.0], rtol=1e-15)


@pytest.mark.parametrize("h_omega", [0.05, 3.0, 30.0])
def test_modal_update_is_exact_for_a_linear_force(h_omega):
    """The modal update solves eta'' + Omega^2 eta = fa + (fb - fa) t/h exactly, at any h Omega."""
    Omega, h = np.array([2.0]), h_omega / 2.0
    e0, d0, fa, fb = np.array([0.3]), np.array([-0.7]), np.array([1.1]), np.array([-0.4])
    sol = solve_ivp(lambda t, y: [y[1], -Omega[0] ** 2 * y[0] + fa[0] + (fb[0] - fa[0]) * t / h],
                    (0, h), [e0[0], d0[0]], method="DOP853", rtol=1e-13, atol=1e-15)
    e, d = _linear_force_flow(h, h, e0, d0, fa, fb, Omega)
    scale = np.abs(sol.y).max()
    assert abs(e[0] - sol.y[0, -1]) <= FORCED_OSC_TOL * scale
    assert abs(d[0] - sol.y[1, -1]) <= FORCED_OSC_TOL * scale


@pytest.mark.parametrize("n_modes", [4, 16])
@pytest.mark.parametrize("method, order, dt", [("trig", 2.0, 0.1), ("trig4", 4.0, 0.2)])
def test_convergence_order(n_modes, method, order, dt):
    """Halving dt divides the 20 s error by 2^order (trig: symmetric, 2; trig4: the triple jump, 4)."""
    ref = reference(n_modes, 20.0, 0.2)
    e1 = error(trig_run(n_modes, method, dt, 20.0, 0.2), ref)
    e2 = error(trig_run(n_modes, method, dt / 2, 20.0, 0.2), ref)
    assert abs(np.log2(e1 / e2) - order) <= ORDER_SLACK, (e1, e2)


#: trig6's order: Kahan and Li's composition of order 6, over 100 s of the paper scene at dt 0.5 and 0.25 s
#: (samples on step ends; measured 5.54e-10 m and 8.58e-12 m, log2 of the ratio 6.01).  At the trig4 velocity
#: stop (VELOCITY_TOL) the smaller step's error was 1.12e-9 m, the Newton residuals' bias (a ratio of 0.5).
ORDER_6_DT = 0.5
ORDER_6_T = 100.0


def test_trig6_is_of_order_6_down_to_its_newton_stop():
    ref = reference(4, ORDER_6_T, ORDER_6_DT)
    e1 = error(trig_run(4, "trig6", ORDER_6_DT, ORDER_6_T, ORDER_6_DT), ref)
    e2 = error(trig_run(4, "trig6", ORDER_6_DT / 2, ORDER_6_T, ORDER_6_DT), ref)
    assert abs(np.log2(e1 / e2) - 6.0) <= ORDER_SLACK, (e1, e2)


def test_step_is_symmetric():
    """A step, the velocities reversed, the same step again, the velocities reversed: back at the start (the
    method is time-reversible on a reversible model)."""
    from tricontact.sim.integrators.trig import ConstrainedTrig
    from tricontact.sim.dynamics.inertial import layout_of

    m = model(**{"plate.modes": 16})
    sim = Simulation(m, 10.0, method="trig", dt=0.2, formulation="inertial", stabilization="none")
    for _ in range(5):
        sim.stepper.step()
    y0 = np.array(sim.stepper.y)
    sl = layout_of(m).slices()
    flip = np.ones_like(y0)
    for key in ("v", "omega", "eta_dot", "xi_dot"):
        flip[sl[key]] = -1.0

    def step(y):
        solver = ConstrainedTrig(None, 0.0, y, 1.0, dt=0.2, model=m)
        assert solver.step() is None
        return solver.y

    back = flip * step(flip * step(y0))
    assert np.max(np.abs(back - y0)) <= REVERSAL_TOL * (1.0 + np.max(np.abs(y0)))


def test_constraints_hold_at_step_ends():
    tr = trig_run(16, "trig", 0.5, 50.0, 0.5)
    assert tr.finished, tr.status
    assert tr["residual"].max() <= RESIDUAL_TOL


def test_energy_bounded_over_a_long_run():
    """Symmetric method: the energy error oscillates without drift (paper scene, 2000 steps)."""
    tr = trig_run(4, "trig", 0.25, 500.0, 2.5)
    assert tr.finished, tr.status
    err = np.abs(tr["energy"] - tr["energy"][0])
    half = len(err) // 2
    assert err[half:].max() <= ENERGY_HALVES_RATIO * err[:half].max(), (err[:half].max(), err[half:].max())


@pytest.mark.parametrize("n_modes", [16, 64])
def test_bounded_with_the_top_mode_excited_far_beyond_rk4s_limit(n_modes):
    """Top mode excited (eta_NM = 0.5, as the RK4 tests), dt = 1 s: h Omega_max = 6.2 and 21.5,
    2.2 and 7.6 times RK4's bound: bounded (energy error 1e-2 and 2e-3) and on the constraints."""
    tr = trig_run(n_modes, "trig", 1.0, 30.0, 1.0, **{f"initial.eta{n_modes}": 0.5})
    assert tr.finished, tr.status
    assert np.abs(tr["energy"] / tr["energy"][0] - 1).max() <= BOUNDED_ENERGY
    assert tr["residual"].max() <= RESIDUAL_TOL


def test_fails_cleanly_when_the_excited_top_mode_shakes_the_feet_within_a_step():
    """1024 modes with the top mode (322 rad/s) excited to eta = 0.5 (13 kJ; the plate under a foot
    moves at ~2 m/s, 51 Hz): at dt = 0.5 s (h Omega = 161) the contact normals turn so far within a
    step that Newton's iteration stops converging even with its Jacobian rebuilt: a clean stop."""
    tr = trig_run(1024, "trig", 0.5, 2.0, 0.5, **{"initial.eta1024": 0.5})
    assert not tr.finished and "Newton" in tr.status, tr.status


#: Numerical resonance: the energy grows to at least this multiple of its start (measured: x2500
#: by t = 39.8 s, where Newton's iteration then fails, at 1024 modes and dt 0.05 s).
RESONANCE_GROWTH = 10.0
#: With h Omega_max < pi (no mode near h Omega_k = k pi) the energy error stays below this over
#: the same 60 s (measured 2.4e-10 over 300 s at dt 0.009 s).
NON_RESONANT_ENERGY = 1e-8


def test_numerical_resonance_at_many_modes_and_the_step_that_avoids_it():
    """1024 modes, high modes unexcited: at dt = 0.05 s (h Omega_max = 16) modes with h Omega_k
    near 2 pi and 4 pi (e.g. (11,19) at 1.83 pi, (1,24) at 2.19 pi) gain energy through the
    feet and the run blows up (trigonometric methods' resonances: Hairer, Lubich and Wanner,
    Sec. XIII.4); at dt = 0.1/11 s (h Omega_max = 0.93 pi) no mode is near a resonance and the
    energy holds."""
    bad = trig_run(1024, "trig", 0.05, 60.0, 1.0)
    e = bad["energy"]
    assert e.max() >= RESONANCE_GROWTH * e[0], (e.max() / e[0], bad.status)
    good = trig_run(1024, "trig", 0.1 / 11, 60.0, 1.0)
    assert good.finished, good.status
    assert np.abs(good["energy"] / good["energy"][0] - 1).max() <= NON_RESONANT_ENERGY


#: The "average" filter at the resonant step (1024 modes, dt 0.05 s, 60 s): energy error (measured
#: 5.3e-9; a decade above), and the filtered model's distance from the plate's own: the feet off
#: the plate by the filtered modes' share (residual, measured 4.0e-7 m) and X, w_mid against the
#: non-resonant step's run (measured 5.9e-6 and 3.7e-6 m: O((h Omega)^2) filtering of the unresolved
#: modes, not convergence; each bound twice the measurement).
FILTERED_ENERGY = 5e-8
FILTERED_RESIDUAL = 1e-6
FILTERED_MODEL_ERROR = 1.2e-5


def test_the_average_filter_removes_the_resonance_and_is_the_identity_where_none_can_occur():
    """solver.trig_filter = "average": the modes a step cannot resolve (h Omega >= pi) seen by their
    step mean. At the resonant step the energy now holds; where every h Omega < pi nothing changes."""
    good = trig_run(1024, "trig", 0.1 / 11, 60.0, 1.0)
    filt = trig_run(1024, "trig", 0.05, 60.0, 1.0, **{"solver.trig_filter": "average"})
    assert filt.finished, filt.status
    assert np.abs(filt["energy"] / filt["energy"][0] - 1).max() <= FILTERED_ENERGY
    assert filt["residual"].max() <= FILTERED_RESIDUAL
    assert error(filt, good) <= FILTERED_MODEL_ERROR
    plain = trig_run(4, "trig4", 0.1, 20.0, 0.1)
    same = trig_run(4, "trig4", 0.1, 20.0, 0.1, **{"solver.trig_filter": "average"})
    assert np.array_equal(plain.data, same.data)


def test_the_average_filter_is_the_step_mean_of_the_free_oscillation():
    """sinc(xi/2) = (1/h) int_{-h/2}^{h/2} cos(Omega t) dt from xi = h Omega = pi on; 1 below."""
    from tricontact.sim.integrators.trig import mode_filter
    xi = np.array([0.5, 3.0, np.pi, 5.0, 2 * np.pi, 20.0])
    t = np.linspace(-0.5, 0.5, 20001)                               # h = 1: Omega = xi
    mean = np.trapezoid(np.cos(np.outer(xi, t)), t, axis=1)
    w = mode_filter("average", xi)
    assert np.all(w[:2] == 1.0)
    assert np.allclose(w[2:], mean[2:], rtol=0, atol=1e-8)         # trapezoid error ~ (xi/20000)^2 / 12
    assert abs(w[4]) < 1e-15
    assert np.all(mode_filter("none", xi) == 1.0)


def test_many_modes_accurate_beyond_the_explicit_limit():
    """256 modes (top 83 rad/s) at dt = 0.05 s, h Omega_max = 4.2 (RK4's bound is 2.83): the
    issue's 1e-6 m holds in X and w_mid over 10 s (measured 1.1e-7 m and 1.6e-7 m)."""
    ref = reference(256, 10.0, 0.1)
    tr = trig_run(256, "trig", 0.05, 10.0, 0.1)
    assert error(tr, ref) <= TARGET_ERROR


def test_refused_combinations():
    with pytest.raises(SceneError, match="solver.formulation"):
        load_scene("paper").replace(**{"solver.method": "trig", "solver.dt": 0.1})
    with pytest.raises(SceneError, match="solver.stabilization"):
        load_scene("paper").replace(**{"solver.method": "trig", "solver.dt": 0.1, "solver.formulation": "inertial"})
    trig = {"solver.method": "trig", "solver.dt": 0.1, "solver.formulation": "inertial", "solver.stabilization": "none"}
    load_scene("paper-rotating-base").replace(**trig)          # a moving base: trig's (tests/physics/test_trig_base.py)
    with pytest.raises(SceneError, match="solver.formulation"):   # ... but not the inertial formulation's rhs
        load_scene("paper-rotating-base").replace(**{"solver.method": "dop853", "solver.formulation": "inertial"})
    load_scene("moving-load").replace(**trig)          # a prescribed drive and loads: trig's (test_trig_loads.py)
    load_scene("paper-flexible-cart").replace(**trig)  # the cart in its mean axes: trig's (test_mean_axes.py)
    with pytest.raises(SceneError, match="flexible cart in the deck's frame"):
        load_scene("paper-flexible-cart", {"cart.frame": "deck", "solver.formulation": "eliminated"}).replace(**trig)
    with pytest.raises(InputError, match="solver.formulation"):
        run(model(), t_end=1.0, method="trig", dt=0.1, stabilization="none")


@pytest.mark.parametrize("n_modes", [4, 64])
def test_stability_limit_is_set_by_the_cart_not_the_top_mode(n_modes):
    """Bounded at dt = 4 s whatever the top mode (4 modes: 1.9 rad/s, 64: 21.5 rad/s, h Omega 86);
    at dt = 12 s the step's Newton iteration stops converging, for both (at t = 24 s): the limit is
    the coupled cart-plate motion's (periods of a few seconds), not the plate's top mode."""
    ok = trig_run(n_modes, "trig", 4.0, 60.0, 4.0)
    assert ok.finished, ok.status
    assert np.abs(ok["energy"] / ok["energy"][0] - 1).max() <= BOUNDED_ENERGY
    bad = trig_run(n_modes, "trig", 12.0, 60.0, 12.0)
    assert not bad.finished and "Newton" in bad.status, bad.status


def test_a_contact_leaving_the_plate_stops_the_run_when_the_default_path_does():
    """Clean stop through the stepper's machinery (dense output, root on the plate margin)."""
    m = model(**{"initial.cart_speed": 1.0})
    tr = run(m, t_end=30.0, dt_out=0.5, method="trig", dt=0.2, formulation="inertial", stabilization="none")
    ref = run(m, t_end=30.0, dt_out=0.5)
    assert not tr.finished and "left the plate" in tr.status
    assert tr.stepper.valid_until == pytest.approx(ref.stepper.valid_until, abs=LEAVING_TIME_TOL)


@pytest.mark.parametrize("top", [61.0, 83.2, 322.5, 1000.0])
def test_autos_advice_for_stiff_scenes_is_a_non_resonant_trig_step_on_the_output_grid(top):
    """resolve_auto's advice: dt with h Omega_max < pi (no mode near h Omega_k = k pi) dividing 0.1 s."""
    import math
    import re

    from tricontact.sim.scenes.methods import resolve_auto
    method, why = resolve_auto(top)
    dt = float(re.search(r"--method trig --dt ([0-9.e-]+)", why).group(1))
    assert method == "dop853" and dt * top < math.pi
    steps = 0.1 / dt
    assert abs(steps - round(steps)) < 1e-2 * steps          # the advice prints 3 significant digits


def test_a_trig_method_without_a_step_plans_one_that_meets_the_target():
    """solver.dt = 0 with trig: the runner plans the step (tricontact.sim.scenes.methods.plan_trig) for the
    scene's accuracy target, or 1e-9 m without one, and says so in the header."""
    tr = run(model(**{"solver.method": "trig4", "solver.formulation": "inertial", "solver.stabilization": "none"}),
             t_end=20.0)
    h = tr.model.scene.solver.dt
    assert tr.finished and h > 0 and "predicted error" in tr.header["method"]
    assert abs(0.1 / h - round(0.1 / h)) < 1e-9

