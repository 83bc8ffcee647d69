"""``auto`` with an accuracy target: the method and step it plans meet the target, and the check says so.

``solver.accuracy`` (``--accuracy``) is a global error bound on X, Y, Z and w_mid over the run;
:func:`tricontact.sim.scenes.methods.plan_auto` picks from calibrated error constants
(``sim/scenes/calibration.toml``) the cheapest method and step that meet it, and
:func:`tricontact.sim.estimate_error` estimates the error actually made by a second, finer run.
"""
import math

import numpy as np
import pytest

from tricontact.sim import SceneError, build_model, estimate_error, load_scene, run
from tricontact.sim.scenes.methods import SCIPY_SAFETY, TRIG_SAFE_FRACTION, error_constant, plan_auto

#: The issue's default target for headless runs, m.
TARGET = 1e-9
#: Reference of the true error: DOP853 at this tol (error ~1e-13 m, README accuracy table).
REFERENCE_TOL = 1e-13
#: The accuracy check's estimate against the true error: within this factor either way (the issue's).
ESTIMATE_FACTOR = 10.0
CHANNELS = ("X", "Y", "Z", "w_mid")


def true_error(traj, ref) -> float:
    return max(float(np.abs(traj[c] - ref[c]).max()) for c in CHANNELS)


@pytest.fixture(scope="module")
def paper_runs():
    model = build_model(load_scene("paper", {"solver.accuracy": TARGET}))
    traj = run(model, t_end=100.0)
    ref = run(build_model(load_scene("paper")), t_end=100.0, tol=REFERENCE_TOL)
    return traj, ref


def test_auto_meets_the_target_on_the_paper_scene_with_the_trig_method(paper_runs):
    traj, ref = paper_runs
    assert traj.method == "trig4" and traj.finished, traj.header["method"]
    assert traj.predicted_error <= TARGET
    assert true_error(traj, ref) <= TARGET                        # measured 2.0e-10 m (predicted 6.8e-10)


def test_the_accuracy_check_estimates_the_true_error(paper_runs):
    traj, ref = paper_runs
    estimate, how = estimate_error(traj)
    err = true_error(traj, ref)
    assert err / ESTIMATE_FACTOR <= estimate <= err * ESTIMATE_FACTOR, (estimate, err, how)


def test_without_a_target_auto_keeps_dop853_at_the_scenes_tol():
    scene = load_scene("paper")
    assert scene.solver.accuracy == 0.0
    plan = plan_auto(scene, 0.48, 100.0)
    assert plan.method == "dop853" and not plan.overrides and math.isnan(plan.predicted)


def test_where_trig_does_not_apply_auto_picks_dop853_at_the_tol_the_target_needs():
    scene = load_scene("paper-flexible-cart", {"solver.accuracy": 1e-9, "cart.frame": "deck",
                                               "solver.formulation": "eliminated"})
    plan = plan_auto(scene, 0.48, 100.0)
    assert plan.method == "dop853" and plan.predicted <= 1e-9
    per_tol, _ = error_constant("dop853", scene)
    assert plan.overrides == {"solver.tol": pytest.approx(plan.predicted / (per_tol * SCIPY_SAFETY))}
    assert "do not model this scene" in plan.reason


@pytest.mark.parametrize("top", [0.48, 34.6, 311.0, 1400.0])
def test_the_planned_step_meets_the_target_clear_of_the_resonances_on_the_output_grid(top):
    scene = load_scene("paper", {"solver.accuracy": 1e-6})
    plan = plan_auto(scene, top, 300.0)
    h = plan.overrides["solver.dt"]
    assert plan.method in ("trig", "trig4") and plan.predicted <= 1e-6
    assert h * top < TRIG_SAFE_FRACTION * math.pi
    assert abs(scene.output.dt_out / h - round(scene.output.dt_out / h)) < 1e-9      # batched: samples on step ends


def test_auto_plans_the_fe_plate_on_the_fast_core():
    plan = plan_auto(load_scene("paper", {"plate.basis": "fe", "solver.accuracy": TARGET}), 0.5, 100.0)
    assert plan.method == "trig4" and plan.overrides["solver.formulation"] == "inertial"


def test_auto_plans_planar_contact_on_the_fast_core():
    plan = plan_auto(load_scene("paper-planar", {"solver.accuracy": TARGET}), 1.91, 100.0)
    assert plan.method in ("trig4", "trig6") and plan.overrides["solver.formulation"] == "inertial"
    assert "analytic-4-modes-planar" in plan.reason and plan.predicted <= TARGET


def test_a_bad_accuracy_is_refused_by_name():
    with pytest.raises(SceneError, match="solver.accuracy"):
        load_scene("paper", {"solver.accuracy": -1e-9})


def test_auto_picks_trig_on_the_truss_and_for_a_pd_drive_on_the_plate():
    """mt-truss (the MT's drive, damping): the compiled kernel runs it (the truss's material points, its
    damping, the drive), so auto picks a trigonometric method that meets the target by the calibrated
    growth of the truss's error (not the 1e-4 s a T^2 growth over 300 s would ask); a PD drive on the
    analytic plate runs compiled too (the drive's point evaluation is the body's), so auto weighs trig there."""
    from tricontact.sim.scenes.methods import plan_trig, trig_applies, trig_compiled

    scene = load_scene("mt-truss", {"solver.accuracy": TARGET})
    assert trig_applies(scene) and trig_compiled(scene)
    plan = plan_auto(scene, 18.3, 300.0)
    assert plan.method in ("trig", "trig4") and plan.predicted <= TARGET
    assert plan.overrides["solver.dt"] >= MIN_NAMED_TRUSS_STEP
    trig4 = plan_trig(scene, "trig4", 18.3, 300.0, TARGET)
    assert trig4.predicted <= TARGET and trig4.overrides["solver.dt"] >= MIN_NAMED_TRUSS_STEP
    driven_plate = load_scene("paper", {"drive.enabled": True, "drive.kp": 50.0, "drive.kd": 100.0,
                                        "drive.target": 15.0, "solver.accuracy": TARGET})
    assert trig_applies(driven_plate) and trig_compiled(driven_plate)
    plan = plan_auto(driven_plate, 10.0, 100.0)
    assert plan.method in ("trig", "trig4", "trig6") and plan.predicted <= TARGET


#: The shortest step auto or trig4 named alone may plan for mt-truss over its 300 s at 1e-9 m, s: its error grows
#: at most linearly in T (benchmarks.calibrate --case truss-6-modes-driven; flat over 25-50 s, the model's
#: floor is linear), which gives ~0.04 s; a T^2 growth would give 6e-4 s (half a million numpy steps).
MIN_NAMED_TRUSS_STEP = 0.01


def test_a_case_calibrated_on_a_shorter_scene_is_planned_at_its_own_horizons():
    """moving-load ends at 10 s (its travel), so its case was calibrated over 2.5-10 s (benchmarks.calibrate's
    HORIZONS_SHORT) and a 10 s run is planned as 10 s long; the paper scene's case (25-100 s) plans a 10 s run
    as 25 s long. Both plans meet the target, on the fast core (the load, the prescribed drive: trig's)."""
    from tricontact.sim.scenes.methods import MODEL_MIN_HORIZON, model_min_horizon, trig_error_model

    moving = load_scene("moving-load", {"solver.accuracy": TARGET})
    assert model_min_horizon(moving) < 10.0 and model_min_horizon(load_scene("paper")) == MODEL_MIN_HORIZON
    plan = plan_auto(moving, 34.6, 10.0)
    assert plan.method in ("trig4", "trig6") and plan.predicted <= TARGET
    assert "analytic-100-modes-driven" in plan.reason
    C, q, _ = trig_error_model(plan.method, moving)
    p = {"trig4": 4, "trig6": 6}[plan.method]
    assert plan.predicted == pytest.approx(C * plan.overrides["solver.dt"] ** p * 10.0 ** q)
    paper = load_scene("paper", {"solver.accuracy": TARGET})
    assert plan_auto(paper, 0.48, 10.0).predicted == pytest.approx(plan_auto(paper, 0.48, MODEL_MIN_HORIZON).predicted)


#: Stiffness factors of the plate (E over the paper's) at which auto must still meet its target: the paper's
#: plate is its calibrated case, so these run the same constants scaled to the fundamental (Omega_1 ~ sqrt(E)).
STIFFER = (4.0, 100.0)
#: The target of those runs, m, over their horizon, s.
STIFF_TARGET, STIFF_T_END = 1e-6, 20.0


@pytest.mark.parametrize("factor", STIFFER)
def test_auto_meets_its_target_on_a_stiffer_plate_than_its_calibration(factor):
    """The calibrated constants belong to the paper's plate (Omega_1 0.477 rad/s); a plate ``factor`` times as
    stiff is planned with C times (Omega_1 / 0.477)^(p + q) (its own time), and the run stays within the
    target of DOP853 (without the factor, trig at 0.05 s missed 1e-6 m by 7x at 4 E and 2000x at 100 E)."""
    over = {"plate.youngs_modulus": 6.9e10 * factor}
    model = build_model(load_scene("paper", {**over, "solver.accuracy": STIFF_TARGET}))
    traj = run(model, t_end=STIFF_T_END)
    assert traj.finished and "the body's lowest mode" in traj.header["method"], traj.header["method"]
    ref = run(build_model(load_scene("paper", over)), t_end=STIFF_T_END, tol=REFERENCE_TOL)
    assert traj.predicted_error <= STIFF_TARGET and true_error(traj, ref) <= STIFF_TARGET


def test_a_softer_plate_keeps_the_calibrated_constant():
    from tricontact.sim.scenes.methods import stiffness_factor
    assert stiffness_factor(("analytic-4-modes",), 0.2, 3.9) == (1.0, "")
    assert stiffness_factor(("analytic-4-modes",), None, 3.9) == (1.0, "")
    factor, words = stiffness_factor(("analytic-4-modes",), 2 * 0.477, 4.0)
    assert factor == pytest.approx(16.0) and "0.954 rad/s" in words
