"""The trigonometric methods with a prescribed drive and the ``[load]``, held to the general path.

``trig4`` and ``trig6`` with the prescribed travel as a sixth, rheonomic row of the step
(:data:`tricontact.sim.integrators.trig_core.DRIVE_ROW`) and the load's constant force among the applied forces,
against DOP853 on the eliminated formulation, where the travel is the row of
:func:`tricontact.sim.bodies.drive.prescribed_row` in the saddle-point solve and the loads the generalised
force of :func:`tricontact.sim.bodies.load.generalised_load`: two formulations of the same constrained
system agreeing, at order 4 in the step; the drive's force (its multiplier in both) agreeing; the balance
``E(t) - E(0) = W_external(t)`` closing with the work the steps integrate.
"""
import numpy as np
import pytest

from tricontact.sim import build_model, load_scene, run

#: The fast path against the general path, m, on X, Y, Z and w_mid over :data:`T_END` (the issue's bound;
#: trig4 at dt 0.05 s measured 4.5e-11 m on the loaded paper scene).
FAST_PATH_TOL = 1e-9
#: Simulated time of the loaded paper scene, s (the move runs from 2 s to 14 s), and the output step, s.
T_END, DT_OUT = 20.0, 0.1
#: trig4's step, s; trig6's; the reference's tolerance (DOP853 on the eliminated formulation).
DT, DT_6 = 0.05, 0.1
REFERENCE_TOL = 1e-12
#: Halving the step shrinks trig4's error by 2^4 = 16; at least this much shows order 4 and not 3 (8)
#: (measured 18.1 on the loaded paper scene, 16.0 on moving-load).
ORDER_4_RATIO = 11.0
#: The prescribed drive's force (N; its multiplier, conjugate to s, in both formulations) against the
#: reference's, relative to its peak (10.8 N): trig4 at dt 0.05 s measured 5.5e-10 N, 5e-11 of the peak.
DRIVE_FORCE_REL = 1e-9
#: The same on the truss (mt-truss, its move prescribed), relative to the peak (2.25 N, the MT's 900 kg at the
#: profile's 0.0025 m/s^2): an acceleration-level channel that the truss's stiff modes amplify from the states'
#: 1.5e-10 m; measured 7.6e-7 at trig4 dt 0.05 s over 8 s.
TRUSS_DRIVE_FORCE_REL = 1e-5
#: |E - E0 - W_external| / max |E| of trig6 at dt 0.1 s (its Newton stop VELOCITY_TOL_LONG): measured
#: 5.7e-15 where the loads and the drive do work of 37 J, 1.7x max |E|; the bound is 100x that (rounding).
BALANCE_REL = 1e-12
CHANNELS = ("X", "Y", "Z", "w_mid")
TRIG = dict(formulation="inertial", stabilization="none")
#: The paper scene with a prescribed trapezoidal move of A1 from x = 10 m to 12 m (2 s to 14 s, 0.2 m/s top
#: speed), a force on the cart and a weak gravity on cart and plate (its self-weight deflects it ~3.5 cm).
LOADED = {"drive.enabled": True, "drive.mode": "prescribed", "drive.target": 12.0, "drive.t_start": 2.0,
          "drive.top_speed": 0.2, "drive.acceleration": 0.1, "load.force": [1.0, 0.5, -20.0],
          "load.gravity": [0.0, 0.0, -0.01], "output.dt_out": DT_OUT}
#: moving-load (the static start under the load, the constant-speed travel) with its 24 lowest modes over
#: its whole travel (10 s): the general path's DOP853 costs ~1 s per simulated second at 100 modes.
MOVING_LOAD = {"plate.modes": 24}


def worst(a, b) -> float:
    return max(float(np.abs(a[c] - b[c]).max()) for c in CHANNELS)


@pytest.fixture(scope="module")
def loaded():
    return build_model(load_scene("paper", LOADED))


@pytest.fixture(scope="module")
def loaded_reference(loaded):
    return run(loaded, t_end=T_END, method="dop853", tol=REFERENCE_TOL)


@pytest.fixture(scope="module")
def loaded_trig4(loaded):
    return run(loaded, t_end=T_END, dt=DT, method="trig4", **TRIG)


def test_a_prescribed_move_under_loads_on_trig4_holds_to_its_general_path_at_order_4(loaded, loaded_reference,
                                                                                   loaded_trig4):
    """The loaded paper scene: A1 moves 2 m as prescribed while the loads press the cart and weigh the plate;
    trig4 follows DOP853 on the hinge chain within the bound, at order 4, and so does the drive's force."""
    coarse = run(loaded, t_end=T_END, dt=2 * DT, method="trig4", **TRIG)
    assert loaded_trig4.finished and coarse.finished, (loaded_trig4.status, coarse.status)
    ref = loaded_reference
    assert abs(ref["X"][-1] - ref["X"][0] - 2.0) < 0.01                   # the drive moved it
    fine_error = worst(loaded_trig4, ref)
    assert fine_error <= FAST_PATH_TOL
    assert worst(coarse, ref) / fine_error >= ORDER_4_RATIO
    force = ref["drive_force"]
    assert np.abs(loaded_trig4["drive_force"] - force).max() <= DRIVE_FORCE_REL * np.abs(force).max()


def test_the_moving_load_scene_on_trig4_holds_to_its_general_path_at_order_4():
    """moving-load: the plate starts at rest in its static deflection (the hinge chain's static settle,
    converted), the cart travels at the prescribed constant speed, the 10 N load on it; trig4 against DOP853."""
    model = build_model(load_scene("moving-load", MOVING_LOAD))
    ref = run(model, method="dop853", tol=REFERENCE_TOL)
    fine = run(model, dt=DT / 2, method="trig4", **TRIG)
    coarse = run(model, dt=DT, method="trig4", **TRIG)
    assert fine.finished and coarse.finished, (fine.status, coarse.status)
    assert np.abs(ref["w_mid"]).max() > 1e-4                               # the load does deflect it
    fine_error = worst(fine, ref)
    assert fine_error <= FAST_PATH_TOL
    assert worst(coarse, ref) / fine_error >= ORDER_4_RATIO


def test_the_energy_balance_closes_with_the_work_the_steps_integrate(loaded):
    """E(t) - E(0) = W_external(t) on a trig6 run: the drive's work (its row's force along the step's motion)
    and the loads' (their force on the step's displacement), integrated in the steps, against the energy of
    the states; the external work is far beyond the gap."""
    traj = run(loaded, t_end=T_END, dt=DT_6, method="trig6", **TRIG)
    assert traj.finished, traj.status
    E, W = traj["energy"], traj["external_work"]
    assert np.abs(W).max() > 1e6 * BALANCE_REL * np.abs(E).max()
    assert np.abs(E - E[0] - W).max() <= BALANCE_REL * np.abs(E).max()


def test_the_truss_takes_the_prescribed_row_with_its_modal_part():
    """mt-truss with its move prescribed: on the truss the row's direction is ``(A^-T e_x, 0)`` at A's
    material point and it has a modal part (bending's axial shortening moves the material point): trig4
    against DOP853 over the move's first 8 s, and the drive's force (measured 1.5e-10 m, and 1.7e-6 N of 2.25 N)."""
    model = build_model(load_scene("mt-truss", {"drive.mode": "prescribed", "drive.t_start": 1.0}))
    ref = run(model, t_end=8.0, method="dop853", tol=REFERENCE_TOL)
    fast = run(model, t_end=8.0, dt=DT, method="trig4", **TRIG)
    assert fast.finished, fast.status
    assert worst(fast, ref) <= FAST_PATH_TOL
    force = ref["drive_force"]
    assert np.abs(fast["drive_force"] - force).max() <= TRUSS_DRIVE_FORCE_REL * np.abs(force).max()


#: The PD drive on the analytic plate (A1 on the rail at (xi1, y_r), the plate's shapes there from the body's point
#: evaluation, kernel.points._shapes_at): its force against DOP853's, relative to its largest |value| (measured
#: 3.2e-8 of 0.32 N at trig4 dt 0.05 s over 6 s; X, Y, Z, w_mid within 9e-11 m).
PLATE_DRIVE_FORCE_REL = 1e-6


def test_the_pd_drive_on_the_analytic_plate_holds_to_its_general_path():
    """paper with the MT's PD drive: trig4 against DOP853 on the hinge chain over the start of the move (the
    controller's force along the deformed rail's tangent, the plate's reaction at A1)."""
    model = build_model(load_scene("paper", {"drive.enabled": True, "drive.kp": 50.0, "drive.kd": 100.0,
                                             "drive.target": 15.0, "drive.t_start": 0.5}))
    ref = run(model, t_end=6.0, method="dop853", tol=REFERENCE_TOL)
    fast = run(model, t_end=6.0, dt=DT, method="trig4", **TRIG)
    assert fast.finished, fast.status
    assert worst(fast, ref) <= FAST_PATH_TOL
    force = ref["drive_force"]
    assert np.abs(force).max() > 0.0
    assert np.abs(fast["drive_force"] - force).max() <= PLATE_DRIVE_FORCE_REL * np.abs(force).max()
