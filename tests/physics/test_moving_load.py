"""The classical moving-load check (scene moving-load, docs/moving-load.md): a light cart carrying
P = 10 N at a prescribed constant speed over the paper's plate from a static start, against the
closed-form modal response to three point forces P/4, P/4, P/2 moving at that speed
(tricontact.sim.observables.moving_force), at 0.5, 2 and 5 m/s.

The runs are shortened so that the file takes seconds: the 15 lowest modes (every mode through
(4,3)/(3,4), no equal-frequency pair split) instead of 100, and 4 m of travel whose middle puts the
cart's mass centre over the plate's midpoint (A1 from 8.5 m; the shipped scene crosses 20 m).  It
is still the check: the closed form is that of the same mode set, so the comparison holds mode
set to mode set whatever the count (the truncation is the benchmark's subject, not this test's),
the static start is taken with the load near the midpoint where the deflection is largest, and
the 4 m cover a quarter to a full period of the first mode at the three speeds, so the dynamic
part of the response (the difference from the quasi-static deflection) is large against the
tolerance (test_the_response_is_dynamic).  Each tolerance is a named constant with its reason.
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.observables import moving_force as mf

#: Modes of the shortened runs (module docstring): 15 closes the (4,3)/(3,4) pair.
MODES = 15
#: Start of A1 and length of the travel, m: the mass centre (A1 + 2 m) passes x = 12.5 m mid-travel.
A1_START, TRAVEL = 8.5, 4.0
#: w_mid against the closed form, m.  The issue asks for 1e-6 m on the ~1 cm response; measured
#: 3.3e-9 (0.5 m/s), 3.9e-9 (2 m/s), 5.5e-9 m (5 m/s): the model's own departures from three given
#: point forces (the 10 g cart's inertia, the drive force's 1 cm lever on the feet, the feet's
#: normal forces tilting with the plate's slope, all ~1e-6 of P).  1e-7 m leaves a factor 18.
W_MID_TOL = 1e-7
#: The feet's normal forces against the static shares P/4, P/4, P/2, relative (the issue's
#: bound; measured 1.6e-6 to 7.6e-6, the same departures).
FOOT_FORCE_REL = 1e-3
#: Energy balance |E - E0 - external_work| relative to the largest |E| (the issue's bound;
#: measured 8e-12 to 4e-11 at tol 1e-9: the integrator's error, the quadrature's far below).
BALANCE_REL = 1e-9
#: The closed form against a direct integration of one modal equation (solve_ivp DOP853 at
#: rtol 1e-12, atol 1e-15 of a unit-size amplitude): the integrator's error, ~1e-12.
KERNEL_TOL = 1e-10


def _run(speed: float):
    sc = load_scene("moving-load", {"plate.modes": MODES, "initial.a1_x": A1_START, "drive.speed": speed,
                                    "output.t_end": TRAVEL / speed, "output.dt_out": 0.05,
                                    "output.end": "t_end"})     # a shortened run, not the crossing
    model = build_model(sc)
    traj = run(model)
    assert traj.finished, traj.status
    legs = np.array([sc.cart.leg_a, sc.cart.leg_b, sc.cart.leg_c])
    forces = mf.static_foot_loads(legs[:, :2], -sc.load.force[2])      # legs relative to the mass centre (b2)
    x0 = sc.initial.a1_x + legs[:, 0] - legs[0, 0]
    y = sc.rails.rail1_y + legs[:, 1] - legs[0, 1]
    eta = mf.modal_response(model.basis, x0, y, forces, speed, traj.t)
    quasi = mf.quasi_static_response(model.basis, x0, y, forces, speed, traj.t)
    return model, traj, forces, eta @ model.mid_row, quasi @ model.mid_row


@pytest.fixture(scope="module", params=[0.5, 2.0, 5.0], ids=lambda v: f"{v:g}m/s")
def crossing(request):
    return request.param, *_run(request.param)


def test_midpoint_deflection_follows_the_closed_form(crossing):
    speed, model, traj, forces, w_exact, _ = crossing
    err = np.max(np.abs(traj["w_mid"] - w_exact))
    assert err < W_MID_TOL, f"{speed} m/s: max |w_mid - closed form| = {err:.3g} m"
    assert np.max(np.abs(w_exact)) > 5e-3              # the ~1 cm response


def test_the_response_is_dynamic(crossing):
    """The check sees the dynamics: the closed form departs from the quasi-static deflection by far
    more than the tolerance, and a start at rest undeflected (no static start) would miss it by
    the static deflection itself."""
    speed, model, traj, forces, w_exact, w_quasi = crossing
    assert np.max(np.abs(w_exact - w_quasi)) > 1e3 * W_MID_TOL
    assert abs(traj["w_mid"][0] - w_quasi[0]) < W_MID_TOL and abs(w_quasi[0]) > 1e4 * W_MID_TOL


def test_feet_carry_the_static_shares(crossing):
    speed, model, traj, forces, *_ = crossing
    assert forces == pytest.approx([2.5, 2.5, 5.0], rel=1e-14)
    for col, f in zip(("fA_n", "fB_n", "fC_n"), forces):
        rel = np.max(np.abs(traj[col] / f - 1.0))
        assert rel < FOOT_FORCE_REL, f"{speed} m/s {col}: {rel:.3g}"


def test_energy_balances_with_load_and_prescribed_drive(crossing):
    speed, model, traj, *_ = crossing
    e, work = traj["energy"], traj["external_work"]
    gap = np.max(np.abs(e - e[0] - work)) / np.max(np.abs(e))
    assert gap < BALANCE_REL, f"{speed} m/s: {gap:.3g}"
    assert np.max(np.abs(work)) > 1e-3 * np.max(np.abs(e))     # the load and the drive do work
    assert np.max(np.abs(traj["tracking_error"])) < 1e-12       # s follows s0 + v t (m)
    assert traj["s"][-1] == pytest.approx(A1_START + TRAVEL, abs=1e-12)


@pytest.mark.parametrize("ratio", [0.3, 1.0, 1.0 + 1e-9, 2.7])
def test_closed_form_solves_the_modal_equation(ratio):
    """Eq. (2) of tricontact.sim.observables.moving_force against a direct integration of
    eta'' + Omega^2 eta = A cos w t + B sin w t from eta = A/Omega^2, eta' = 0, through and beside
    the resonance w = Omega (where its first forms divide 0 by 0)."""
    omega, A, B = 0.8, 0.7, -0.4
    w = ratio * omega
    t = np.linspace(0.0, 40.0, 81)
    C, S = mf._kernels(np.array([omega]), np.array([w]), t)
    exact = A * np.cos(omega * t) / omega**2 + A * C[:, 0] + B * S[:, 0]
    sol = solve_ivp(lambda s, y: [y[1], A * np.cos(w * s) + B * np.sin(w * s) - omega**2 * y[0]],
                    (0.0, 40.0), [A / omega**2, 0.0], method="DOP853", rtol=1e-12, atol=1e-15, t_eval=t)
    assert np.max(np.abs(sol.y[0] - exact)) < KERNEL_TOL * max(1.0, np.max(np.abs(exact)))


def test_static_foot_loads_of_the_paper_plan():
    """Statics of the rigid cart: the shares sum to P and have no moment about the mass centre."""
    legs = np.array([[-2.0, -2.0], [2.0, -2.0], [0.0, 2.0]])
    f = mf.static_foot_loads(legs, 10.0)
    assert f == pytest.approx([2.5, 2.5, 5.0], rel=1e-14)
    f = mf.static_foot_loads(legs + [0.3, -0.1], 10.0)            # a mass centre off the legs' centroid
    assert f.sum() == pytest.approx(10.0) and f @ (legs + [0.3, -0.1]) == pytest.approx([0.0, 0.0], abs=1e-12)
