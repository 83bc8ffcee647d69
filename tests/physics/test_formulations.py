"""Three formulations of the same physics must agree.

* approach 1 (``tricontact.sim.run``): hinge coordinates, xi_dot eliminated, five constraints;
* approach 2 (:mod:`tricontact.sim.dynamics.augmented`): hinge coordinates plus massless xi, nine constraints;
* inertial (:mod:`tricontact.sim.dynamics.inertial`): the cart as a free body (x, quaternion), nine
  constraints, sharing nothing with the hinge chain but the modal basis.

All start from the same assembled state and are integrated by DOP853 at rtol 1e-12.
The 100 s comparisons are marked ``slow``; run them with
``pytest -m slow tests/physics/test_formulations.py -s`` (``-s`` prints the measured errors).
"""
import warnings

import numpy as np
import pytest

import tricontact.sim
from tricontact.sim.dynamics import augmented as aug
from tricontact.sim.dynamics import inertial as ine
from tricontact.sim.dynamics.assembly import assemble
from tricontact.sim.dynamics.eliminated import evaluate
from tricontact.sim.observables.channels import FORCE_COLUMNS

#: Cart and plate positions (m): the agreement target.
POS_TOL = 1e-9
#: Angles (rad): the agreement target.
ANGLE_TOL = 1e-10
#: Contact forces, relative to the largest force component of the run: the brief's target.
FORCE_RTOL = 1e-6
#: Modal amplitudes (sqrt(kg) m): POS_TOL over the largest mode value on the plate (~0.015 /sqrt(kg)) is ~7e-8; stricter.
ETA_TOL = 1e-8
#: Energy drift relative to the energy: local error 1e-12 over ~1e3-1e4 steps stays far below.
ENERGY_RTOL = 1e-11
#: Position residual without projection (m): rtol 1e-12 drift on 25 m is ~1e-13;
#: a missing quadratic-velocity term of gamma gives > 1e-8 within 20 s.
RESIDUAL_TOL = 1e-11
#: Relative step of the central differences in the derivative checks, and their tolerance
#: (truncation ~h^2 = 1e-10, rounding ~eps/h = 1e-11, relative to the checked quantity).
FD_STEP, FD_RTOL = 1e-5, 1e-7
#: Integration tolerances of the comparison (the brief's).
RTOL, ATOL = 1e-12, 1e-14
#: Output interval of tricontact.sim.run (s).
DT_OUT = 0.1

LENGTH_CHANNELS = ("X", "Y", "Z", "w_mid")
ANGLE_CHANNELS = ("roll", "pitch", "yaw")


def _model(**overrides):
    scene = tricontact.sim.load_scene("paper")
    if overrides:
        scene = scene.replace(**overrides)
    with warnings.catch_warnings():
        # 9 modes keeps (4,1) and drops (1,4): the split-pair variant, on purpose.
        warnings.simplefilter("ignore", UserWarning)
        return tricontact.sim.build_model(scene)


def _run_formulation(model, name, t_end, projection):
    """The runner's own path: each formulation assembles itself (the inertial one without the hinge chain)."""
    return tricontact.sim.run(model, t_end=t_end, dt_out=DT_OUT, tol=RTOL, formulation=name,
                   stabilization="projection" if projection else "none")


def _compare(model, traj, other):
    """Max errors of one formulation's trajectory against the approach-1 trajectory, per channel."""
    err = {}
    for k in LENGTH_CHANNELS + ANGLE_CHANNELS:
        err[k] = float(np.max(np.abs(other[k] - traj[k])))
    err["xi"] = float(max(np.max(np.abs(other[f"xi{j}"] - traj[f"xi{j}"])) for j in range(1, 5)))
    err["eta"] = float(max(np.max(np.abs(other[f"eta{j}"] - traj[f"eta{j}"])) for j in range(1, model.n_modes + 1)))
    F = np.column_stack([other[c] for c in FORCE_COLUMNS])
    F1 = np.column_stack([traj[c] for c in FORCE_COLUMNS])
    err["force_rel"] = float(np.max(np.abs(F - F1)) / np.max(np.abs(F1)))
    e = other["energy"]
    err["energy_vs_a1_rel"] = float(np.max(np.abs(e - traj["energy"])) / abs(e[0]))
    err["energy_drift_rel"] = float(np.max(np.abs(e - e[0])) / abs(e[0]))
    err["residual"] = float(other["residual"].max())
    return err


def _check_agreement(model, t_end, projection, label):
    traj = tricontact.sim.run(model, t_end=t_end, tol=RTOL)
    assert traj.finished, traj.status
    report = {}
    for name in ("inertial", "augmented"):
        other = _run_formulation(model, name, t_end, projection)
        assert other.finished, other.status
        err = _compare(model, traj, other)
        err["nprojections"] = other.stepper.nprojections
        report[name] = err
    e1 = traj["energy"]
    a1 = {"energy_drift_rel": float(np.max(np.abs(e1 - e1[0])) / abs(e1[0])),
          "residual": float(traj["residual"].max())}
    text = f"{label}, {t_end:g} s, approach 1: {a1}\n" + "\n".join(
        f"  {name}: " + ", ".join(f"{k} {v:.2e}" for k, v in err.items()) for name, err in report.items())
    print(text)
    failures = []
    for name, err in report.items():
        for k in LENGTH_CHANNELS + ("xi",):
            if not err[k] <= POS_TOL:
                failures.append(f"{name}.{k} {err[k]:.3g} m > {POS_TOL:g}")
        if not err["eta"] <= ETA_TOL:
            failures.append(f"{name}.eta {err['eta']:.3g} sqrt(kg) m > {ETA_TOL:g}")
        for k in ANGLE_CHANNELS:
            if not err[k] <= ANGLE_TOL:
                failures.append(f"{name}.{k} {err[k]:.3g} rad > {ANGLE_TOL:g}")
        if not err["force_rel"] <= FORCE_RTOL:
            failures.append(f"{name}.forces rel {err['force_rel']:.3g} > {FORCE_RTOL:g}")
        if not err["energy_drift_rel"] <= ENERGY_RTOL:
            failures.append(f"{name} energy drift rel {err['energy_drift_rel']:.3g} > {ENERGY_RTOL:g}")
        if not err["residual"] <= RESIDUAL_TOL:
            failures.append(f"{name} residual {err['residual']:.3g} m > {RESIDUAL_TOL:g}")
    if not a1["energy_drift_rel"] <= ENERGY_RTOL:
        failures.append(f"approach 1 energy drift rel {a1['energy_drift_rel']:.3g} > {ENERGY_RTOL:g}")
    assert not failures, "\n".join(failures) + "\n" + text


# ------------------------------------------------------------------ pointwise checks
@pytest.fixture(scope="module")
def paper():
    return _model()


def _generic_inertial_state(model, rng):
    """An off-manifold inertial state with every rate nonzero (for derivative checks)."""
    y = ine.assemble_inertial(model).copy()
    s = ine.layout_of(model).slices()
    nm = model.n_modes
    y[s["x"]] += rng.normal(0, 0.3, 3)
    q = y[s["quat"]] + rng.normal(0, 0.05, 4)
    y[s["quat"]] = q / np.linalg.norm(q)
    y[s["eta"]] += rng.normal(0, 3.0, nm)
    y[s["v"]] = rng.normal(0, 0.2, 3)
    y[s["omega"]] = rng.normal(0, 0.05, 3)
    y[s["eta_dot"]] = rng.normal(0, 2.0, nm)
    y[s["xi"]] += rng.normal(0, 0.3, 4)
    y[s["xi_dot"]] = rng.normal(0, 0.5, 4)
    return y


def _free_path(model, y, h):
    """Positions after time h along the zero-acceleration path of state y (constant v, body omega, rates)."""
    st = ine.layout_of(model).unpack(y)
    quat = ine.quat_multiply(st.quat, ine.quat_from_rotvec(h * st.omega))
    return st.x + h * st.v, quat, st.eta + h * st.eta_dot, st.xi + h * st.xi_dot


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_inertial_jacobian_and_gamma_against_finite_differences(paper, seed):
    """G w = d Phi/dt and gamma = d(G w)/dt along a zero-acceleration path (every moving-point term)."""
    m = paper
    y = _generic_inertial_state(m, np.random.default_rng(seed))
    st = ine.layout_of(m).unpack(y)
    w = np.concatenate([st.v, st.omega, st.eta_dot, st.xi_dot])
    h = FD_STEP
    cp, cm = (ine.contacts(m, *_free_path(m, y, s)) for s in (h, -h))
    c0 = ine.contacts(m, st.x, st.quat, st.eta, st.xi)
    phi_dot_fd = (ine.residual(cp) - ine.residual(cm)) / (2 * h)
    phi_dot = c0.G[0] @ w
    assert np.allclose(phi_dot, phi_dot_fd, rtol=0, atol=FD_RTOL * np.abs(phi_dot).max()), \
        f"G w {phi_dot} vs FD {phi_dot_fd}"
    g_fd = (cp.G[0] @ w - cm.G[0] @ w) / (2 * h)
    g = ine.gamma(m, c0, *(a[None] for a in (st.omega, st.eta, st.eta_dot, st.xi_dot)))[0]
    assert np.allclose(g, g_fd, rtol=0, atol=FD_RTOL * np.abs(g).max()), f"gamma {g} vs FD {g_fd}"


def test_inertial_rhs_satisfies_its_equations(paper):
    """At a generic state: constraint accelerations vanish, forces are frictionless, Newton holds."""
    m = paper
    y = _generic_inertial_state(m, np.random.default_rng(5))
    ev = ine.evaluate_inertial(m, y)
    s = ine.layout_of(m).slices()
    st = ine.layout_of(m).unpack(y)
    d = ev.derivative
    z = np.concatenate([d[s["v"]], d[s["omega"]], d[s["eta_dot"]], d[s["xi_dot"]]])
    g = ine.gamma(m, ev.contacts, *(a[None] for a in (st.omega, st.eta, st.eta_dot, st.xi_dot)))[0]
    assert np.abs(ev.contacts.G[0] @ z + g).max() < 1e-12 * max(1.0, np.abs(g).max())
    (tx,), (ty,), f = ev.contacts.tx, ev.contacts.ty, ev.forces
    tangential = [tx[0] @ f[0], tx[1] @ f[1], tx[2] @ f[2], ty[2] @ f[2]]
    assert np.abs(tangential).max() < 1e-12 * np.abs(f).max(), tangential
    assert np.allclose(m.mass * d[s["v"]], f.sum(axis=0), rtol=0, atol=1e-12 * np.abs(f).max())


def test_inertial_assembly_matches_conversion_of_approach_1(paper):
    """Own Newton assembly (no hinge chain) and the converted approach-1 state are the same point."""
    m = paper
    y1, _ = assemble(m)
    y_conv = ine.from_hinge_state(m, y1)
    y_own = ine.assemble_inertial(m)
    assert np.abs(y_conv - y_own).max() < 1e-12, np.abs(y_conv - y_own)
    assert np.abs(ine.velocity_residual(m, y_conv)).max() < 1e-13
    f1 = evaluate(m, y1).forces
    for f in (ine.evaluate_inertial(m, y_conv).forces, aug.evaluate_augmented(m, aug.from_hinge_state(m, y1)).forces):
        assert np.abs(f - f1).max() < 1e-12 * np.abs(f1).max(), (f, f1)


def test_augmented_multipliers_frictionless_and_consistent(paper):
    """Approach 2 at the initial state: Phi_xi^T lambda = 0 and the nine acceleration constraints hold."""
    from tricontact.sim.contact.constraints import gamma, jacobians, plate_surface
    from tricontact.sim.contact.kinematics import cart_kinematics

    m = paper
    lay = aug.layout_of(m)
    y = aug.assemble_augmented(m)
    ev = aug.evaluate_augmented(m, y)
    q, xi, v, xid = y[lay.q], y[lay.xi], y[lay.v], y[lay.xi_dot]
    kin = cart_kinematics(m, q, v)
    surf = plate_surface(m, xi, q[6:])
    Pq, Px = jacobians(m, kin, surf)
    g = gamma(kin, surf, xid, q[6:], v[6:])
    lam = ev.forces.reshape(9)
    assert np.abs(Px.T @ lam).max() < 1e-13 * np.abs(lam).max()
    assert np.abs(Pq @ ev.nu_ddot + Px @ ev.xi_ddot + g).max() < 1e-13


@pytest.mark.parametrize("name", ["inertial", "augmented"])
def test_projection_returns_to_the_manifold(paper, name):
    """A perturbed state is brought back to |Phi| <= 1e-13 m and |Phi_dot| <= 1e-14 m/s; eta untouched."""
    m = paper
    rng = np.random.default_rng(3)
    y1, _ = assemble(m)
    if name == "inertial":
        y = ine.from_hinge_state(m, y1)
        y = y + 1e-6 * rng.normal(size=y.size)
        p = ine.project_inertial(m, y)
        st = ine.layout_of(m).unpack(p)
        pos = np.abs(ine.residual(ine.contacts(m, st.x, st.quat, st.eta, st.xi))).max()
        vel = np.abs(ine.velocity_residual(m, p)).max()
        s = ine.layout_of(m).slices()
        fixed = np.r_[s["eta"], s["eta_dot"]]
        assert abs(np.linalg.norm(p[s["quat"]]) - 1.0) < 1e-15
    else:
        y = aug.from_hinge_state(m, y1)
        y = y + 1e-6 * rng.normal(size=y.size)
        p = aug.project_augmented(m, y)
        pos = aug.outputs_augmented(m, p)["residual"]
        vel = np.abs(aug.velocity_residual(m, p)).max()
        lay = aug.layout_of(m)
        fixed = np.r_[np.arange(6, lay.n), lay.n + 4 + np.arange(6, lay.n)]
    assert pos <= 1e-13 and vel <= 1e-14, (pos, vel)
    assert np.array_equal(p[fixed], y[fixed])
    # an already consistent state is returned untouched
    again = (ine.project_inertial if name == "inertial" else aug.project_augmented)(m, p)
    assert again is p


# ------------------------------------------------------------------ trajectory agreement
def test_three_formulations_agree_paper_scene_20s(paper):
    """20 s of the paper scene, no projection: the formulations agree and each holds energy and constraints."""
    _check_agreement(paper, 20.0, projection=False, label="paper")


def test_three_formulations_agree_moving_cart_20s():
    """A driven start (rail speed 0.3 m/s, modal rates on modes 2-4) exercises every moving-point term."""
    m = _model(**{"initial.cart_speed": 0.3, "initial.eta_dot2": 3.0, "initial.eta_dot3": -2.0,
                  "initial.eta_dot4": 1.5})
    _check_agreement(m, 20.0, projection=False, label="moving cart")


def test_three_formulations_agree_general_cart_20s():
    """The paper's isotropic inertia hides the gyroscopic term and R I R^T: an anisotropic,
    asymmetric cart on offset hinge nodes, 9 modes with higher modes excited."""
    m = _model(**{"cart.inertia": [60.0, 100.0, 140.0], "cart.leg_a": [-2.0, -2.5, -1.2],
                  "cart.leg_b": [2.5, -2.5, -1.2], "cart.leg_c": [0.3, 2.0, -0.9],
                  "hinge.q_node": [1.0, 0.5, -0.3], "hinge.p_node": [12.0, 5.0, 0.0], "plate.modes": 9,
                  "initial.eta5": 5.0, "initial.eta_dot6": 4.0, "initial.cart_speed": 0.2})
    _check_agreement(m, 20.0, projection=False, label="general cart")


def test_unsupported_options_are_refused_with_the_scene():
    """What a check formulation does not model is refused when the scene is loaded, naming the key."""
    from tricontact.sim.core.errors import SceneError

    for formulation in ("augmented", "inertial"):
        with pytest.raises(SceneError, match=f"plate.frozen.*the {formulation} formulation has no frozen-plate"):
            tricontact.sim.load_scene("paper", {"plate.frozen": True, "solver.formulation": formulation})
    with pytest.raises(SceneError, match="solver.small_angle.*the inertial formulation is exact only"):
        tricontact.sim.load_scene("paper", {"solver.small_angle": True, "solver.formulation": "inertial"})


@pytest.mark.slow
def test_three_formulations_agree_paper_scene_100s(paper):
    _check_agreement(paper, 100.0, projection=True, label="paper")


@pytest.mark.slow
def test_three_formulations_agree_nine_modes_100s():
    _check_agreement(_model(**{"plate.modes": 9}), 100.0, projection=True, label="9 modes")
