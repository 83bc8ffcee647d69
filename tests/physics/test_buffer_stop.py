"""The buffer stop: a prescribed constant-speed travel that ends at its end station (``drive.end_station``) stops
the cart there at once, a perfectly plastic impact (:func:`tricontact.sim.dynamics.inertial.stop_impulse`).

* The impact is the mass-weighted projection of the velocities onto the constraints after it (A1's rate zero,
  the feet on the surface): it keeps the positions, meets the constraints, and takes exactly the kinetic energy
  of the velocity change (Carnot's theorem), which no other projection does.
* A heavy cart (1000 kg, 6 % of the plate's mass) stops on the fast core and on DOP853 alike: the two agree over
  the crossing and the free vibration after it, and each one's balance E - E0 - W closes with the stop's impulse
  entered as the drive's work (the 2000 J it takes).
"""
import numpy as np
import pytest

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.dynamics.inertial import energy_inertial, layout_of, stop_impulse, velocity_residual
from tricontact.sim.runner import Simulation

#: The heavy cart's crossing, shortened to the 15 lowest modes (the moving-load check's set): 1000 kg at 2 m/s,
#: 2 s of free vibration after its arrival at t = 10 s.
HEAVY = {"plate.modes": 15, "cart.mass": 1000.0, "drive.speed": 2.0, "output.after_arrival": 2.0}
#: Arrival of that crossing, s (20 m at 2 m/s).
ARRIVAL = 10.0
#: A1's rate after the impact and after the arrival, m/s: the drive's identity row of the impact's system, and
#: the steps' own constraint (measured 6e-14 m/s on trig6).
VELOCITY_TOL = 1e-12
#: The nine velocity constraints after the impact, m/s: rounding of its 13 x 13 solve, cond(A) eps |v| with the
#: system's condition 3.9e6 here (the cart's 0.01 kg m^2 inertia beside its 1000 kg) and |v| = 2 m/s: 1.7e-9
#: (measured 1.6e-10; the state before it meets them to 1.9e-11).
IMPACT_RESIDUAL_TOL = 2e-9
#: Carnot's theorem: the energy lost against (1/2) dnu^T M dnu, relative to it (about 2000 J).  The identity
#: rests on nu+ meeting the constraints, so its rounding is theirs (IMPACT_RESIDUAL_TOL) times the impulse
#: (about m v = 2000 N s) against the 2000 J: 2e-9 (measured 2.6e-11).  A projection not weighted by the mass
#: matrix (the minimum-norm one) misses it by 4e-6 here.
CARNOT_REL = 2e-9
#: Energy balance |E - E0 - W| relative to the largest E (2000 J), over the crossing and after the stop: the
#: moving-load check's bound (measured 6e-15 on trig6, 8e-14 on DOP853 at tol 1e-9).
BALANCE_REL = 1e-9
#: The fast core against DOP853 (its reference at solver.tol 1e-9), on X and w_mid over the whole run, m: the
#: accuracy the default asks of the fast core (1e-9 m; measured 3e-13 m).
AGREE_TOL = 1e-9


def test_the_stop_is_a_plastic_impact():
    model = build_model(load_scene("moving-load", HEAVY))
    sim = Simulation(model, ARRIVAL, method="trig4", dt=0.025, stabilization="none", formulation="inertial")
    y = next(state for _, state in sim.states_at(np.array([0.5 * ARRIVAL])))   # mid-crossing, the plate ringing
    after = stop_impulse(model, y, 0.0)
    lay = layout_of(model)
    a, b = lay.unpack(y), lay.unpack(after)
    assert b.xi_dot[0] == pytest.approx(0.0, abs=VELOCITY_TOL) and a.xi_dot[0] == pytest.approx(2.0)
    assert np.abs(velocity_residual(model, after)).max() <= IMPACT_RESIDUAL_TOL
    assert all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("x", "quat", "eta", "xi"))
    dv, dw, de = b.v - a.v, b.omega - a.omega, b.eta_dot - a.eta_dot
    carnot = 0.5 * (model.mass * dv @ dv + dw @ model.inertia @ dw + de @ de)
    lost = energy_inertial(model, y) - energy_inertial(model, after)
    assert lost == pytest.approx(carnot, rel=CARNOT_REL)
    assert carnot > 0.9 * 0.5 * model.mass * 2.0 ** 2      # nearly all the cart's kinetic energy


def test_a_heavy_cart_stops_on_the_fast_core_as_on_dop853_and_the_balance_closes():
    model = build_model(load_scene("moving-load", HEAVY))
    fast, ref = run(model), run(model, accuracy=None)
    assert fast.method.startswith("trig") and ref.method == "dop853"
    for tr in (fast, ref):
        assert tr.ended == "arrival" and tr.arrival_time == pytest.approx(ARRIVAL), tr.status
        after = tr.t > ARRIVAL
        assert np.abs(tr["s_dot"][after]).max() <= VELOCITY_TOL               # parked
        E, W = tr["energy"], tr["external_work"]
        assert np.abs(E - E[0] - W).max() <= BALANCE_REL * E.max(), tr.method
        assert W[-1] == pytest.approx(-0.5 * model.mass * 2.0 ** 2, rel=0.05)  # the stop took the cart's energy
    for ch in ("X", "w_mid"):
        assert np.abs(fast[ch] - ref[ch]).max() <= AGREE_TOL, ch
