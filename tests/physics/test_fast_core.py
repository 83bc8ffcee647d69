"""The fast core on bodies other than the analytic plate: each body's trig path held to its general path.

The trigonometric step (:mod:`tricontact.sim.integrators.trig_core`) needs of a body only its point
evaluation at the feet: the analytic plate's from sine tables, any other transverse basis (the FE
plate, an imported mode file) from its own ``evaluate``; the compiled kernel evaluates the nodal
BFS modes of both (:func:`tricontact.sim.kernel.points._nodal_points`).  References are
DOP853 runs of the eliminated formulation (the hinge chain, staged): two independent formulations
agreeing.
"""
import numpy as np
import pytest

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.runner import Simulation

#: Each body's fast path against its general path, m, on X, Y, Z and w_mid over :data:`T_END`
#: (the issue's bound; trig4 at dt 0.05 s measured 5.0e-11 m on the FE plate).
FAST_PATH_TOL = 1e-9
#: Simulated time of the comparison, s, and the output step, s (a multiple of the trig step).
T_END, DT_OUT = 20.0, 0.5
#: trig4's step, s.
DT = 0.05
#: Reference tolerance (DOP853); its own error is ~1e-12 m.
REFERENCE_TOL = 1e-12
CHANNELS = ("X", "Y", "Z", "w_mid")
TRIG = dict(method="trig4", dt=DT, formulation="inertial", stabilization="none")


@pytest.fixture(scope="module")
def fe_model():
    return build_model(load_scene("paper", {"plate.basis": "fe", "output.dt_out": DT_OUT}))


@pytest.fixture(scope="module")
def fe_reference(fe_model):
    return run(fe_model, t_end=T_END, tol=REFERENCE_TOL)


def worst(a, b) -> float:
    return max(float(np.abs(a[c] - b[c]).max()) for c in CHANNELS)


def test_the_fe_plates_fast_path_holds_to_its_general_path(fe_model, fe_reference):
    tr = run(fe_model, t_end=T_END, **TRIG)
    assert tr.finished, tr.status
    assert worst(tr, fe_reference) <= FAST_PATH_TOL


def test_a_mode_file_runs_the_fast_path_as_the_fe_plate_it_came_from(fe_model, tmp_path):
    """plate.basis = "file": the FE plate's modes written and read back take the same path (nodal modes)."""
    from tricontact.sim.bodies.fe_plate import save_modes_npz

    path = tmp_path / "fe16.npz"
    save_modes_npz(path, fe_model.basis)
    file_model = build_model(load_scene("paper", {"plate.basis": "file", "plate.mode_file": str(path),
                                                  "output.dt_out": DT_OUT}))
    a = run(fe_model, t_end=5.0, **TRIG)
    b = run(file_model, t_end=5.0, **TRIG)
    assert worst(a, b) <= FAST_PATH_TOL


#: The truss: its modes move the rail face in its plane (bending's axial shortening, torsion's
#: sideways shift), so the feet's material points differ from their x, y and are solved for
#: (TrigCore.material).  Its comparison step, s: over 20 s of the free truss below, trig4's largest error
#: (in Y, the lateral mode's) measured 2.7e-8 m at 0.05 s, 1.8e-9 m at 0.025 s and 1.1e-10 m at 0.0125 s
#: against DOP853 at tol 1e-13 (which tol 1e-12 matches to 4e-15 m): order 4, a ratio of 15-16.
TRUSS_DT = 0.0125
#: Halving the step shrinks trig4's error by 2^4 = 16; at least this much shows order 4 and not 3 (8).
ORDER_4_RATIO = 11.0
#: The free truss: the MT coasting at 2 cm/s, the first bending (z1), lateral (y1) and torsion (t1)
#: modes ringing; no drive and no damping (what the trigonometric methods model today).
FREE_TRUSS = {"drive.enabled": False, "truss.damping_ratio": 0.0, "initial.eta1": 0.05, "initial.eta_dot2": 0.02,
              "initial.eta3": 0.01, "initial.cart_speed": 0.02, "output.dt_out": DT_OUT}


@pytest.fixture(scope="module")
def truss_model():
    return build_model(load_scene("mt-truss", FREE_TRUSS))


@pytest.fixture(scope="module")
def truss_reference(truss_model):
    return run(truss_model, t_end=T_END, method="dop853", tol=REFERENCE_TOL)


def test_the_truss_fast_path_holds_to_its_general_path_at_order_4(truss_model, truss_reference):
    """trig4 on the truss (numpy step) against DOP853 on the hinge chain: X, Y, Z, w_mid and the contact
    coordinates (the material points) within the issue's bound, and the error of order 4 in the step."""
    fine = run(truss_model, t_end=T_END, **{**TRIG, "dt": TRUSS_DT})
    coarse = run(truss_model, t_end=T_END, **{**TRIG, "dt": 2 * TRUSS_DT})
    assert fine.finished and coarse.finished, (fine.status, coarse.status)
    assert worst(fine, truss_reference) <= FAST_PATH_TOL
    for xi in ("xi1", "xi2", "xi3", "xi4"):
        assert np.abs(fine[xi] - truss_reference[xi]).max() <= FAST_PATH_TOL, xi
    assert worst(coarse, truss_reference) / worst(fine, truss_reference) >= ORDER_4_RATIO


def test_the_truss_material_points_solve_the_face_map(truss_model):
    """The kernel's contact coordinates of a state on a deformed truss (``at_states``, what the samples
    between step ends get): xi are the feet's material points, P + u_xy(P) eta = F_xy to MATERIAL_TOL by the
    truss's own point evaluation, and xi_dot their rates A^-1 (F_dot_xy - u_xy(P) eta_dot) with the in-plane
    tangents A = I + [u_x eta, u_y eta] there."""
    from tricontact.sim.core.rotations import cross, quat_matrices
    from tricontact.sim.dynamics.inertial import feet_b2, layout_of
    from tricontact.sim.integrators.formulations import Inertial
    from tricontact.sim.integrators.trig import ConstrainedTrig
    from tricontact.sim.integrators.trig_core import MATERIAL_MAX_ITER, MATERIAL_TOL

    sl = layout_of(truss_model).slices()
    y = Inertial().assemble(truss_model)
    y[sl["eta"]] = [0.3, -0.2, 0.1, 0.05, 0.02, -0.01]     # sqrt(kg) m / sqrt(kg m^2) rad: mm-scale face motion
    y[sl["eta_dot"]] = [0.01, 0.02, -0.03, 0.01, 0.0, 0.02]
    y[sl["v"]], y[sl["omega"]] = [0.1, 0.02, 0.0], [0.001, -0.002, 0.003]
    Y = y[None].copy()
    ConstrainedTrig(None, 0.0, y, 1.0, dt=DT, model=truss_model)._refresh_xi(Y)
    xi, xi_dot = Y[0, sl["xi"]], Y[0, sl["xi_dot"]]
    R = quat_matrices(y[None, sl["quat"]])[0]
    r = feet_b2(truss_model) @ R.T
    F, Fdot = y[sl["x"]] + r, y[sl["v"]] + cross(R @ y[sl["omega"]], r)
    eta, eta_dot = y[sl["eta"]], y[sl["eta_dot"]]
    P = F[:, :2].copy()                                     # the face map solved here, by the truss's evaluate
    for _ in range(MATERIAL_MAX_ITER):
        smp = truss_model.basis.evaluate(P[:, 0], P[:, 1])
        A = np.eye(2) + np.stack([smp.ux[:, :2] @ eta, smp.uy[:, :2] @ eta], axis=-1)
        P = P - np.linalg.solve(A, (P + smp.u[:, :2] @ eta - F[:, :2])[..., None])[..., 0]
    smp = truss_model.basis.evaluate(P[:, 0], P[:, 1])
    A = np.eye(2) + np.stack([smp.ux[:, :2] @ eta, smp.uy[:, :2] @ eta], axis=-1)
    assert np.abs(P + smp.u[:, :2] @ eta - F[:, :2]).max() <= MATERIAL_TOL
    assert np.abs(P - F[:, :2]).max() > 1e3 * MATERIAL_TOL          # the face did move in its plane
    np.testing.assert_allclose(xi, [P[0, 0], P[1, 0], P[2, 0], P[2, 1]], rtol=0, atol=BLOCK_MATCH)
    rates = np.linalg.solve(A, (Fdot[:, :2] - smp.u[:, :2] @ eta_dot)[..., None])[..., 0]
    np.testing.assert_allclose(xi_dot, [rates[0, 0], rates[1, 0], rates[2, 0], rates[2, 1]], rtol=0, atol=BLOCK_MATCH)


#: K states' material points, contact coordinates and drive and damping powers at once against one state at a
#: time and against the steps' ends: the same Newton to MATERIAL_TOL (1e-13 m) from other starts, so the points
#: and rates agree to a few times it and the powers (~0.1 W) to rounding of that.
BLOCK_MATCH = 1e-12


def test_k_states_at_once_are_each_states_own():
    """The kernel's at_states and TrigInertial.power_rows over K states (the samples between step ends
    and the work's Gauss nodes of a batch) against the steps' own ends and power_terms of each state."""
    from tricontact.sim.integrators.trig import ConstrainedTrig, TrigInertial

    model = build_model(load_scene("mt-truss", {"output.t_end": 60.0, "solver.method": "trig4", "solver.dt": DT,
                                                "solver.formulation": "inertial", "solver.stabilization": "none"}))
    times = np.linspace(0.0, 60.0, 13)                     # the move starts, runs and settles
    states = np.array([y for _, y in Simulation(model).states_at(times)])
    form = TrigInertial(model)
    powers = form.power_rows(model, times, states)
    assert np.abs(powers[:, 1]).max() > 0.0 and np.abs(powers[:, 2]).max() > 0.0      # the drive and the damping
    for t, y, p in zip(times, states, powers):
        np.testing.assert_allclose(p, form.power_terms(model, y, t), rtol=BLOCK_MATCH, atol=BLOCK_MATCH)
    solver = ConstrainedTrig(None, 0.0, states[0], 60.0, dt=DT, model=model)
    refreshed = states.copy()
    refreshed[:, solver.sl["xi"]] = refreshed[:, solver.sl["xi_dot"]] = 0.0
    solver._refresh_xi(refreshed)
    for got, y in zip(refreshed, states):
        np.testing.assert_allclose(got, y, rtol=0, atol=BLOCK_MATCH)


#: The shipped mt-truss (the MT's PD drive, 0.5 % modal damping) on trig4 at this step, s, against
#: DOP853 on the hinge chain over T_END: measured 1.9e-10 m (Y) at 0.05 s, 2.3e-9 m at 0.1 s.
DRIVEN_DT = 0.05
#: The drive force against the reference's, N (measured 1.2e-7 N at 0.05 s on a force of ~2 N).
DRIVE_FORCE_MATCH = 1e-6
#: E(t) - E(0) = W(t) (the drive's work less the damping's dissipation) closes to this fraction of the
#: largest energy (the issue's target; measured 5e-10 at 0.05 s).
BALANCE_REL = 1e-9


def test_the_driven_damped_truss_fast_path_holds_to_its_general_path():
    """trig4 with the MT's PD drive (its force at the step ends, the profile's corners step ends) and the
    truss's damping (an exact damped propagator) against DOP853 on the hinge chain, which applies both as
    generalised forces in its right-hand side: two formulations agreeing, and the energy balance closed."""
    model = build_model(load_scene("mt-truss", {"output.t_end": T_END}))
    ref = run(model, method="dop853", tol=REFERENCE_TOL)
    tr = run(model, **{**TRIG, "dt": DRIVEN_DT})
    assert tr.finished, tr.status
    assert worst(tr, ref) <= FAST_PATH_TOL
    assert np.abs(tr["drive_force"] - ref["drive_force"]).max() <= DRIVE_FORCE_MATCH
    assert np.abs(tr["drive_force"]).max() > 0.1                    # the drive did act (t_start = 5 s)
    balance = tr["energy"] - tr["energy"][0] - tr["external_work"]
    assert np.abs(balance).max() <= BALANCE_REL * np.abs(tr["energy"]).max()


#: The trigonometric formulation's drive and damping power against the hinge chain's at the same states,
#: W, relative to the largest drive power of the run (both evaluate the same force at the same material
#: point, found to MATERIAL_TOL = 1e-13 m by each: measured 2.5e-14 W on 0.04 W).
POWER_MATCH = 1e-10


def test_the_inertial_power_of_the_drive_and_damping_is_the_hinge_chains():
    """The work's quadrature on trig runs evaluates the power in the inertial coordinates (the drive's
    generalised force on [v, omega, eta_dot], ``sum c eta_dot^2``): the same power as the hinge chain's
    applied loads at the same states (two formulations), before, during and after the move."""
    from tricontact.sim.observables.energy_balance import power_terms
    model = build_model(load_scene("mt-truss"))
    sim = Simulation(model, 60.0, **{**TRIG, "dt": DRIVEN_DT})
    f = sim.formulation
    times = np.array([3.0, 6.1, 7.33, 12.0, 25.0, 40.0, 55.0])         # the drive starts at 5 s
    fast, chain = np.array([(f.power_terms(model, y, t), power_terms(model, f.to_eliminated(model, y), t))
                            for t, y in sim.states_at(times)]).transpose(1, 0, 2)
    scale = np.abs(chain[:, 1]).max()
    assert scale > 1e-3 and np.abs(chain[:, 2]).max() > 0               # the drive works, the damping dissipates
    assert np.abs(fast - chain).max() <= POWER_MATCH * scale


#: The energy balance's error with the work the steps integrate, at dt 0.1 s over that at 0.05 s: above 8
#: (order > 3; the step with its work is symmetric, so trig4's composition is order 4: measured 15.8).
BALANCE_ORDER_RATIO = 8.0


def test_the_work_the_steps_integrate_closes_the_balance_at_order_4():
    """A batched trig run integrates the drive's work and the damping's dissipation in its own steps (the
    power along each substep's motion: the kernel's ``_substep_work``): the balance
    E - E0 - W closes at order 4, and that work agrees with the runner's quadrature on the dense output
    of the same run (``WorkSampler``) to within the two quadratures' bounds."""
    from tricontact.sim.observables.energy_balance import WorkSampler, net_of_terms
    from tricontact.sim.runner import sample_times
    model = build_model(load_scene("mt-truss", {"output.t_end": T_END}))
    errors = []
    for dt in (2 * DRIVEN_DT, DRIVEN_DT):
        tr = run(model, **{**TRIG, "dt": dt})
        assert tr.finished, tr.status
        errors.append(np.abs(tr["energy"] - tr["energy"][0] - tr["external_work"]).max())
    assert errors[0] / errors[1] >= BALANCE_ORDER_RATIO, errors
    scale = BALANCE_REL * np.abs(tr["energy"]).max()
    assert errors[1] <= scale
    sampler = WorkSampler(model, Simulation(model, T_END, **{**TRIG, "dt": DRIVEN_DT}), sample_times(T_END, 0.5))
    sampled = np.concatenate([net_of_terms(works.T) for _, _, works in sampler])
    # two quadratures of the same work, each within the balance's bound of the run's energy change
    # (the steps' 1.8e-10 J, the dense output's 5e-10 J here): apart by at most twice it (measured 3.0e-10 J)
    assert np.abs(tr["external_work"] - sampled).max() <= 2 * scale


def test_the_damped_step_is_the_damped_oscillators_closed_form():
    """TrigCore's weights with damping c = 2 zeta Omega against the underdamped oscillator's solution:
    the free flow e^(-sigma h) (cos wd h + sigma/wd sin wd h) etc., the constant force's response
    (1 - E11)/Omega^2, and at c = 0 the phi-function weights of the undamped modes."""
    from tricontact.sim.integrators.trig_core import _Weights, damped_weights

    h, Omega, zeta = 0.05, np.array([0.5, 2.4, 6.1, 18.3, 80.0]), 0.005
    c = 2 * zeta * Omega
    W = _Weights(h, Omega, c)
    sigma, wd = zeta * Omega, Omega * np.sqrt(1 - zeta * zeta)
    decay, cs, sn = np.exp(-sigma * h), np.cos(wd * h), np.sin(wd * h)
    E11, E12 = decay * (cs + sigma / wd * sn), decay * sn / wd
    E22 = decay * (cs - sigma / wd * sn)
    for got, want in ((W.cos, E11), (W.sin_over, E12), (W.msin, -Omega ** 2 * E12), (W.cos_d, E22),
                      (W.qa + W.qb, (1 - E11) / Omega ** 2), (W.pa + W.pb, E12)):
        assert np.allclose(got, want, rtol=WEIGHT_MATCH, atol=0), (got, want)
    undamped = _Weights(h, Omega)
    rows = damped_weights(h, Omega, np.zeros_like(Omega))
    for got, name in zip(rows, ("cos", "msin", "sin_over", "cos_d", "qa", "qb", "pa", "pb")):
        assert np.allclose(got, getattr(undamped, name), rtol=WEIGHT_MATCH, atol=0), name
    # K step lengths at once (the dense output's part steps): each the single length's, to the bit
    lengths = np.array([h, 0.3 * h, 0.0, 2.7 * h])
    many = damped_weights(lengths, Omega, c)
    assert many.shape == (8, lengths.size, Omega.size)
    for j, hj in enumerate(lengths):
        assert np.array_equal(many[:, j], damped_weights(hj, Omega, c))


#: The damped weights (a 4 x 4 matrix exponential by scaling and squaring) against closed forms, relative:
#: measured 3e-14 (the squarings' rounding; the constant force's response loses ~3 digits to 1 - E11
#: at h Omega = 0.025 in the closed form itself).
WEIGHT_MATCH = 1e-11


#: Planar contact (paper-planar: A, B, C free over the plate, the cart in x, y and yaw): trig4's comparison
#: step, s.  Over 20 s trig4's largest error (X, Y, Z, w_mid) against DOP853 at tol 1e-12 measured 2.35e-8 m
#: at 0.1 s and 1.47e-9 m at 0.05 s (a ratio of 16: order 4), so 0.025 s is inside FAST_PATH_TOL.
PLANAR_DT = 0.025
#: The inertial formulation in planar mode against the eliminated one, both DOP853 at tol 1e-12, m, on
#: every position channel over T_END (measured 1.8e-14 m: two formulations, one motion).
FORMULATION_MATCH = 1e-11


@pytest.fixture(scope="module")
def planar_model():
    return build_model(load_scene("paper-planar", {"output.dt_out": DT_OUT}))


@pytest.fixture(scope="module")
def planar_reference(planar_model):
    return run(planar_model, t_end=T_END, method="dop853", tol=REFERENCE_TOL)


def test_the_inertial_formulation_in_planar_contact_is_the_hinge_chains(planar_model, planar_reference):
    """The six-xi layout of the inertial formulation (no rail rows, every foot's tangents carrying a contact
    coordinate, the launch rows v_x, v_y and the yaw rate) against the eliminated formulation's planar model."""
    tr = run(planar_model, t_end=T_END, method="dop853", tol=REFERENCE_TOL, formulation="inertial")
    assert tr.finished, tr.status
    assert abs(planar_reference["yaw"][-1] - planar_reference["yaw"][0]) > 0.3     # the cart did turn
    for c in ("X", "Y", "Z", "roll", "pitch", "yaw", "w_mid", *(f"xi{k}" for k in range(1, 7))):
        assert np.abs(tr[c] - planar_reference[c]).max() <= FORMULATION_MATCH, c


def test_the_planar_fast_path_holds_to_its_general_path_at_order_4(planar_model, planar_reference):
    """trig4 with the cart free in x, y and yaw: X, Y, Z, w_mid and the six contact coordinates within the
    issue's bound of DOP853 on the hinge chain, and the error of order 4 in the step."""
    fine = run(planar_model, t_end=T_END, **{**TRIG, "dt": PLANAR_DT})
    coarse = run(planar_model, t_end=T_END, **{**TRIG, "dt": 2 * PLANAR_DT})
    assert fine.finished and coarse.finished, (fine.status, coarse.status)
    assert worst(fine, planar_reference) <= FAST_PATH_TOL
    for xi in (f"xi{k}" for k in range(1, 7)):
        assert np.abs(fine[xi] - planar_reference[xi]).max() <= FAST_PATH_TOL, xi
    assert worst(coarse, planar_reference) / worst(fine, planar_reference) >= ORDER_4_RATIO
