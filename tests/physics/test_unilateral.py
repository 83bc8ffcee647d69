"""Unilateral contacts (``rails.unilateral = true``): a foot whose normal force would turn tensile
lifts off and the run stops cleanly there, its trajectory kept.  The paper scene's feet swing
between compression and tension (no gravity, bilateral contacts), so its unilateral run stops at
the first zero of a normal force of the bilateral run.  Each tolerance is a named constant with its
reason."""
import numpy as np

from tricontact.sim import Simulation, build_model, load_scene, run
from tricontact.sim.core.errors import FootLiftsOff
from tricontact.sim.observables.channels import normal_forces

#: The stop time is the root of the least normal force on the step's dense output, found to 1e-12 s
#: (tricontact.sim.integrators.stepper.LIFT_OFF_XTOL); the force changes at ~1.5 N/s there, so the
#: bilateral run's force at the stop is zero to ~1e-12 N: 1e-9 N leaves rounding room.
ZERO_FORCE = 1e-9
#: paper-fast's trig4 (dt 0.1 s) against DOP853 at tol 1e-12: the stop times agree to 8.3e-9 s (the force from
#: the trig step's dense output, cubic in the cart, crossing zero at ~1.5 N/s); 12x that.
TRIG_STOP_TOL = 1e-7


def test_paper_scene_stops_where_the_bilateral_force_crosses_zero():
    traj = run(build_model(load_scene("paper", {"rails.unilateral": True, "output.t_end": 20.0})))
    assert not traj.finished and "foot B lifts off" in traj.status
    stop = traj.stepper.stopped
    assert isinstance(stop, FootLiftsOff) and 3.3 < stop.t < 3.4          # the first sign change (3.331 s)
    bilateral = build_model(load_scene("paper", {"output.t_end": 20.0}))
    sim = Simulation(bilateral, 20.0)
    y = sim.advance_to(stop.t)
    f = normal_forces(bilateral, sim.outputs(y, stop.t))
    assert abs(f[1]) < ZERO_FORCE and f[0] > 0 and f[2] > 0, f          # B at zero, A and C still pushing
    ref = run(bilateral)                                                  # the same steps up to the stop
    n = len(traj.t)
    assert np.array_equal(ref.t[:n], traj.t) and ref.t[n] > stop.t        # kept up to the stop ...
    assert np.array_equal(ref.data[:n], traj.data)                        # ... and the same motion
    assert np.all(np.stack([traj["fA_n"], traj["fB_n"], traj["fC_n"]]) > 0)


def test_a_foot_pulling_at_the_start_stops_the_run_at_t0():
    traj = run(build_model(load_scene("paper", {"rails.unilateral": True, "load.force": [0.0, 0.0, 1e4]})))
    assert not traj.finished and traj.stepper.stopped.t == 0.0
    assert "feet A, B and C lift off" in traj.status and len(traj.t) == 1


def test_moving_load_keeps_its_feet_down():
    """The moving load presses every foot (P/4, P/4, P/2): unilateral contacts change nothing."""
    over = {"plate.modes": 15, "initial.a1_x": 8.5, "output.t_end": 1.0, "output.end": "t_end"}
    a = run(build_model(load_scene("moving-load", {**over, "rails.unilateral": True})), accuracy=None)   # one path:
    b = run(build_model(load_scene("moving-load", over)), accuracy=None)       # DOP853, the same steps
    assert a.finished and np.array_equal(a.data, b.data)


def test_a_trig_run_stops_where_the_general_path_stops():
    """paper-fast (trig4, batched otherwise) with unilateral contacts steps one step at a time, each step end's
    normal forces checked, and stops at the root of the least force on the step's dense output: where DOP853
    stops, to the trig4 run's error in the force over 3 s (its states within ~1e-10 m)."""
    trig = run(build_model(load_scene("paper-fast", {"rails.unilateral": True, "output.t_end": 20.0})))
    ref = run(build_model(load_scene("paper", {"rails.unilateral": True, "output.t_end": 20.0,
                                                "solver.tol": 1e-12})))
    assert "foot B lifts off" in trig.status and "foot B lifts off" in ref.status
    assert abs(trig.stepper.stopped.t - ref.stepper.stopped.t) <= TRIG_STOP_TOL
