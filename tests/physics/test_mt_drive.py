"""The Mobile Transporter on the truss (tricontact.sim.bodies.drive, scene mt-truss): the trapezoidal reference,
the rigid-truss closed form, the default move settling, the energy balance with drive work and
modal damping, the drive's generalised force and power, outputs, and bad controller input.
Each tolerance is a named constant with its reason."""
import subprocess
import sys

import numpy as np
import pytest

from tricontact.sim.dynamics.assembly import assemble
from tricontact.sim.bodies.drive import Controller, Profile, make_profile, move_metrics, reference, settling_time
from tricontact.sim.dynamics.eliminated import evaluate
from tricontact.sim.core.errors import SceneError
from tricontact.sim.model import build_model
from tricontact.sim.observables.channels import DRIVE_COLUMNS, channel_names
from tricontact.sim.io.trajectory import read_csv
from tricontact.sim.runner import run
from tricontact.sim.scenes.scene import load_scene
from tricontact.sim.observables.energy_balance import gauss_legendre

#: The reference's velocity against the finite-difference rate of its position (1e-3 s steps):
#: v is linear in t on each piece, so the central difference is exact to rounding; 1e-9 m/s^2 x 10.
PROFILE_TOL = 1e-9
#: The reference's position against the integral of its velocity (tricontact.sim.observables.energy_balance.gauss_legendre between
#: the corners, exact for the linear pieces): rounding of sums of ~10 terms of <= 25 m; 1e-12 m.
PROFILE_INTEGRAL_TOL = 1e-12
#: Rigid-truss closed forms: the global error on s scales with the solver's tol (measured 3.7e-10 m
#: at tol 1e-9, 4.7e-12 m at 1e-11 over 60 s); at tol 1e-11, 1e-10 m leaves a factor 20.
CLOSED_FORM_TOL = 1e-10
CLOSED_FORM_SOLVER_TOL = 1e-11
#: Required by the issue: the default move settles within 2.5 mm of its target.
SETTLE_BOUND = 2.5e-3
#: Energy balance |E - E0 - external_work| of the brisk move below (E_peak 1.1 J, tol 1e-9, dt_out
#: 0.5 s): the work is the 4-node Gauss-Legendre rule on pieces of pi rad of the top mode
#: (tricontact.sim.observables.energy_balance.PIECE_PHASE), and its error sets the gap: measured 4.7e-11 J at tol 1e-9 and 1e-10
#: alike (8 nodes: 2e-13 J, the integrator's part); 1e-9 J leaves a factor 20.
BALANCE_TOL = 1e-9
#: The truss and the drive must take part: the damping's dissipation and the drive's peak work
#: each this large (J; measured 2.5e-4 J and 1.1 J), 1e5 x the bound, or the balance would not
#: see either term dropped.
TRUSS_ENERGY_FLOOR = 1e-4
#: Power identity Q . v = P_drive - P_damping at one state: rounding of sums of ~1e3 terms.
POWER_REL_TOL = 1e-12


def _scene(**overrides):
    return load_scene("mt-truss", {k.replace("__", "."): v for k, v in overrides.items()})


# ---- the reference profile ----------------------------------------------------------------

@pytest.mark.parametrize("s0, target, v, a", [(20.0, 25.0, 0.025, 0.0025),     # trapezoid
                                              (25.0, 24.9, 0.025, 0.0025),     # short move back: triangle
                                              (3.0, 9.0, 0.05, 0.01)])
def test_profile_is_a_consistent_trapezoid(s0, target, v, a):
    prof = make_profile(s0, target, 2.0, v, a)
    t = np.arange(0.0, prof.t_end + 5.0, 1e-3)
    pos, vel, acc = reference(prof, t)
    assert pos[0] == s0 and pos[-1] == pytest.approx(target, abs=1e-12) and vel[-1] == 0.0
    assert prof.v_peak == pytest.approx(min(v, np.sqrt(abs(target - s0) * a)), rel=1e-12)
    assert np.max(np.abs(vel)) <= prof.v_peak
    assert abs(reference(prof, prof.corners[1])[1]) == pytest.approx(prof.v_peak, rel=1e-12)
    assert np.max(np.abs(acc)) == pytest.approx(a, rel=1e-12)
    ends = (t[0], *(c for c in prof.corners if t[0] < c < t[-1]), t[-1])
    every = t[::97]                                 # v is linear between corners: the rule is exact there
    integral = [sum(gauss_legendre(lambda x: reference(prof, x)[1], a, min(b, x))
                    for a, b in zip(ends[:-1], ends[1:]) if a < x) for x in every]
    assert np.max(np.abs(np.array(integral) - (pos[::97] - s0))) < PROFILE_INTEGRAL_TOL
    away = np.min(np.abs(t[:, None] - np.array(prof.corners)[None, :]), axis=1) > 2e-3   # acc jumps there
    assert np.max(np.abs(np.gradient(vel, t) - acc)[away]) < PROFILE_TOL * 10       # v linear: exact to rounding
    assert np.all(np.sign(vel) * np.sign(target - s0) >= 0)


def test_settling_definition():
    t = np.arange(0.0, 30.0, 1.0)
    s = np.where(t < 12, 1.0, 0.0) + 0.001 * (t == 20)
    v = np.zeros_like(t)
    assert settling_time(t, s, v, 0.0, 0.0005, 0.01, 5.0) == 21.0       # the blip at 20 s resets it
    assert np.isnan(settling_time(t, s, v, 0.0, 0.0005, 0.01, 9.0))    # held 8 s only
    assert settling_time(t, s, v, 0.0, 0.002, 0.01, 5.0) == 12.0


# ---- the rigid-truss limit: a closed form --------------------------------------------------

def _pd_closed_form(t, prof: Profile, m: float, ctrl: Controller):
    """s(t) of m s'' = m_ff a_ref + kp (s_ref - s) + kd (v_ref - s') from rest on the reference:
    e = s - s_ref obeys m e'' + kd e' + kp e = (m_ff - m) a_ref, a sum of step responses at the
    profile's corners (underdamped gains)."""
    w = np.sqrt(ctrl.kp / m)
    zeta = ctrl.kd / (2.0 * np.sqrt(ctrl.kp * m))
    assert zeta < 1.0
    wd = w * np.sqrt(1.0 - zeta**2)
    sign = np.sign(prof.distance)
    e = np.zeros_like(t)
    for tc, jump in zip(prof.corners, (1.0, -1.0, -1.0, 1.0)):
        tau = np.clip(t - tc, 0.0, None)
        step = 1.0 - np.exp(-zeta * w * tau) * (np.cos(wd * tau) + zeta * w / wd * np.sin(wd * tau))
        e += jump * sign * prof.a * (ctrl.feedforward_mass - m) / ctrl.kp * step
    return reference(prof, t)[0] + e


def test_rigid_truss_follows_the_closed_form():
    """Frozen truss (plate.frozen = true, eta = 0: a flat, rigid rail face): the MT's travel obeys
    m s'' = F exactly (the frictionless contacts have no force along the rail), so with a
    mismatched feed-forward (600 kg for a 900 kg MT) its tracking error is the PD loop's
    closed-form response to the reference's acceleration steps."""
    sc = _scene(plate__frozen=True, drive__target=21.0, drive__feedforward_mass=600.0, output__t_end=60.0,
                output__dt_out=0.25, solver__tol=CLOSED_FORM_SOLVER_TOL)
    model = build_model(sc)
    traj = run(model)
    assert traj.finished, traj.status
    exact = _pd_closed_form(traj.t, model.controller.profile, model.mass, model.controller)
    err = np.max(np.abs(traj["s"] - exact))
    assert err < CLOSED_FORM_TOL, f"{err:.3g} m"
    assert np.max(np.abs(traj["tracking_error"])) > 1e4 * CLOSED_FORM_TOL    # the error is not trivial
    assert np.max(np.abs(traj["X"] - traj["s"] - (traj["X"][0] - traj["s"][0]))) < CLOSED_FORM_TOL


def test_saturated_drive_gives_constant_acceleration():
    """Rigid truss, actuator limit 1 N below the 2.25 N the feed-forward asks for: while the
    command exceeds the limit the MT accelerates at exactly F_max / m from rest,
    s = s0 + F_max (t - t0)^2 / (2 m)."""
    sc = _scene(plate__frozen=True, drive__max_force=1.0, output__t_end=15.0, output__dt_out=0.25,
                solver__tol=CLOSED_FORM_SOLVER_TOL)
    model = build_model(sc)
    traj = run(model)
    assert traj.finished, traj.status
    t0 = sc.drive.t_start
    on = (traj.t > t0) & (traj.t < model.controller.profile.corners[1])
    assert np.all(traj["drive_force"][on] == sc.drive.max_force)       # saturated throughout the ramp
    parabola = sc.initial.a1_x + sc.drive.max_force * (traj.t - t0) ** 2 / (2.0 * model.mass)
    assert np.max(np.abs(traj["s"][on] - parabola[on])) < CLOSED_FORM_TOL
    assert np.all(np.abs(traj["drive_force"]) <= sc.drive.max_force)


# ---- the default move ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def default_run():
    sc = load_scene("mt-truss")
    return sc, run(build_model(sc))


@pytest.mark.slow
def test_default_move_settles_at_the_target(default_run):
    sc, traj = default_run
    assert traj.finished, traj.status
    m = move_metrics(traj, sc)
    assert abs(m["final_error"]) <= SETTLE_BOUND
    assert np.all(np.abs(traj["s"][traj.t >= m["settling_time"]] - sc.drive.target) <= SETTLE_BOUND)
    assert m["settling_time"] + sc.drive.settle_hold <= traj.t[-1]
    assert traj["s"][-1] - traj["s"][0] == pytest.approx(5.0, abs=SETTLE_BOUND)   # "several metres"


@pytest.mark.slow
def test_default_move_contact_forces_finite_and_reported(default_run):
    sc, traj = default_run
    names = set(traj.names)
    assert set(DRIVE_COLUMNS) <= names
    for f in ("fA_x", "fA_y", "fA_z", "fB_z", "fC_z", "fA_n", "fB_n", "fC_n"):
        assert np.all(np.isfinite(traj[f]))
    assert np.max(np.abs(traj["fA_n"])) > 0.0          # the truss does push back
    assert np.max(np.abs(traj["drive_force"])) <= sc.drive.max_force
    assert np.max(traj["residual"]) < 1e-12


# ---- energy balance --------------------------------------------------------------------------

def test_energy_balance_closes():
    """E(t) - E(0) = W(t) at every sample, on a flexible, damped truss under a brisk 1 m move
    (a = 0.05 m/s^2: 45 N of drive), feed-forward on (the power jumps at the corners 5, 6, 25,
    26 s: the quadrature's pieces end there).  W is the runner's ``external_work`` (tricontact.sim.observables.energy_balance), the
    figure the headless summary prints (move_metrics); dropping the drive's power or the damping's
    dissipation from tricontact.sim.observables.energy_balance.external_power would miss by 1e4 x the bound."""
    sc = _scene(drive__target=21.0, drive__acceleration=0.05, drive__top_speed=0.05, truss__damping_ratio=0.05,
                plate__modes=4, output__t_end=30.0)
    traj = run(build_model(sc))
    assert traj.finished, traj.status
    t, e = traj.t, traj["energy"]
    gap = move_metrics(traj, sc)["energy_balance_error"]
    assert gap == np.max(np.abs(e - e[0] - traj["external_work"])) and gap < BALANCE_TOL, f"{gap:.3g} J"
    dissipated = np.trapezoid(traj["damping_power"], t)        # magnitudes only: the trapezoid will do
    drive_work = np.max(np.abs([np.trapezoid(traj["drive_power"][:k + 1], t[:k + 1]) for k in range(len(t))]))
    assert dissipated > TRUSS_ENERGY_FLOOR and drive_work > TRUSS_ENERGY_FLOOR


def test_generalised_loads_have_the_stated_power():
    """Q . nu_dot of the drive and damping equals F |t_x| s_dot - sum 2 zeta Omega eta_dot^2: the
    drive acts on the MT at A2 and on the truss at A1, its net power through the contact's
    sliding rate alone (the constraint Jacobian's rows of A carry both bodies)."""
    model = build_model(_scene(truss__damping_ratio=0.02))
    y0, _ = assemble(model)
    rng = np.random.default_rng(3)
    lay = model.layout
    y = y0.copy()
    y[lay.q][6:] = 0.0                                  # undeformed truss: any modal rates are consistent
    v = y[lay.v]
    v[6:] = rng.normal(scale=0.01, size=model.n_modes)
    # cart rates on the five kept velocity constraints: minimum-norm correction
    from tricontact.sim.contact.constraints import eliminate, jacobians, plate_surface
    from tricontact.sim.contact.kinematics import cart_kinematics
    kin = cart_kinematics(model, y[lay.q], v)
    elim = eliminate(*jacobians(model, kin, plate_surface(model, y[lay.xi], y[lay.q][6:])))
    v[:6] = 0.01
    J = elim.J5
    v[:6] -= np.linalg.lstsq(J[:, :6], J @ v, rcond=None)[0]
    y[lay.v] = v
    ev = evaluate(model, y, 10.0)
    ld = ev.loads
    assert ld.force != 0.0 and ld.damping_power > 0.0
    lhs = ld.Q @ v
    assert lhs == pytest.approx(ld.drive_power - ld.damping_power, rel=POWER_REL_TOL, abs=1e-15)


# ---- outputs, scene, CLI ---------------------------------------------------------------------

def test_paper_scene_keeps_its_columns_and_fast_path():
    model = build_model(load_scene("paper"))
    assert model.fused_path and model.controller is None
    assert not set(DRIVE_COLUMNS) & set(channel_names(model))


def test_scene_round_trips_through_toml(tmp_path):
    sc = load_scene("mt-truss")
    path = tmp_path / "mt.toml"
    path.write_text(sc.to_toml())
    assert load_scene(path) == sc


def test_headless_cli_writes_the_drive_columns(tmp_path):
    out = tmp_path / "mt.csv"
    proc = subprocess.run([sys.executable, "-m", "tricontact", "--headless", "--scene", "mt-truss", "--t-end", "8",
                           "--dt-out", "1", "--out", str(out), "--no-plot"], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    traj = read_csv(out)
    for col in ("s_target", "s", "tracking_error", "drive_force", "fA_n", "fB_n", "fC_n", "fA_x"):
        assert col in traj.names and np.all(np.isfinite(traj[col]))
    assert traj["s_target"][-1] > traj["s_target"][0] == 20.0
    assert "drive: s = " in proc.stdout


# ---- bad input -------------------------------------------------------------------------------

@pytest.mark.parametrize("key, value", [
    ("drive.kp", -1.0), ("drive.kd", -5.0), ("drive.feedforward_mass", -900.0), ("drive.top_speed", 0.0),
    ("drive.top_speed", -0.01), ("drive.acceleration", 0.0), ("drive.max_force", 0.0),
    ("drive.settle_tolerance", 0.0), ("drive.t_start", -1.0), ("drive.target", 49.0), ("drive.target", 0.0),
    ("truss.damping_ratio", -0.1), ("truss.damping_ratio", 1.0), ("truss.mass_per_length", 0.0),
    ("truss.torsional_stiffness", -1.0), ("truss.axis_depth", -1.0), ("truss.boundary", "free-free"),
    ("solver.formulation", "augmented"), ("solver.formulation", "inertial"), ("solver.stabilization", "energy"),
    ("initial.cart_speed", 0.01), ("drive.top_speed", float("nan")),
])
def test_bad_controller_and_truss_input(key, value):
    with pytest.raises(SceneError) as info:
        load_scene("mt-truss", {key: value})
    assert info.value.parameter == key


def test_damping_without_the_truss_is_refused():
    with pytest.raises(SceneError, match="truss.damping_ratio"):
        load_scene("paper", {"truss.damping_ratio": 0.01})


def test_no_gain_at_all_is_refused():
    with pytest.raises(SceneError, match="drive.kp"):
        load_scene("mt-truss", {"drive.kp": 0.0, "drive.kd": 0.0, "drive.feedforward_mass": 0.0})


def test_the_reference_continued_from_its_piece_is_the_piece_itself():
    """reference_on_piece: inside a piece it is the profile; across a corner it continues the piece it was
    asked for (a trig step ending on a corner sees its own piece's feed-forward there)."""
    from tricontact.sim.bodies.drive import make_profile, reference_on_piece

    prof = make_profile(20.0, 25.0, 5.0, 0.025, 0.0025)
    t1 = prof.corners[1]                                   # acceleration ends: a_ref jumps from a to 0
    for t in (6.0, 9.0, t1 - 1e-3):
        assert np.allclose(reference_on_piece(prof, t, 7.0), prof.at(t), rtol=0, atol=1e-14)
    s, v, a = reference_on_piece(prof, t1, 7.0)            # the accelerating piece, at its end
    assert a == prof.a and v == pytest.approx(prof.v_peak, abs=1e-15)
    assert reference_on_piece(prof, t1, t1 + 1.0)[2] == 0.0
