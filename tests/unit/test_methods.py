"""Integrators and stabilisation: where each method fails, and what remedies it.

Each test asserts the failure and the remedy.  Step-end states are
read from the stepper where the dense output between long steps would blur them.
"""
import warnings

import numpy as np
import pytest

from tricontact.sim import SceneError, build_model, load_scene, run
from tricontact.sim.runner import Simulation

#: RK4's stability limit for an undamped oscillator: h Omega < 2 sqrt(2).
RK4_LIMIT = 2 * np.sqrt(2)
#: "Bounded": the energy never exceeds this multiple of its initial value.
BOUNDED_ENERGY_FACTOR = 2.0
#: "Blown up": the run stopped, or the energy grew past this multiple.
BLOWN_UP_ENERGY_FACTOR = 10.0
#: Implicit midpoint far beyond RK4's limit: step-end energy held to this (measured 4e-5..1.2e-4).
MIDPOINT_ENERGY_DRIFT = 1e-3
#: Reversibility of the symmetric midpoint rule: its Newton tolerance is 1e-13 per step.
MIDPOINT_REVERSAL_TOL = 1e-9
#: Constraint-exact: every stage rebuilt by Newton to 1e-13 m.
NULLSPACE_RESIDUAL = 1e-12


def model(scene_name="paper", **overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)            # 16 and 64 modes split a pair
        return build_model(load_scene(scene_name).replace(**overrides))


def step_end_energies(sim):
    st = sim.stepper
    energies = [st.formulation.energy(sim.model, st.y)]
    while st.status == "running":
        st.step()
        if st.status != "failed":
            energies.append(st.formulation.energy(sim.model, st.y))
    return np.array(energies)


def top_mode_scene(n_modes, method, factor, **more):
    """The paper scene with its top mode excited, stepped at ``factor`` x RK4's limit."""
    probe = model(**{"plate.modes": n_modes})
    dt = factor * RK4_LIMIT / probe.basis.frequencies.max()
    return model(**{"plate.modes": n_modes, f"initial.eta{n_modes}": 0.5, "solver.method": method,
                    "solver.dt": dt, "solver.stabilization": "none", "solver.max_wall_time": 60.0, **more})


@pytest.mark.parametrize("n_modes", [4, 16, 64])
def test_rk4_stability_limit(n_modes):
    below = run(top_mode_scene(n_modes, "rk4", 0.9), t_end=30.0, dt_out=1.0)
    assert below.finished, below.status
    assert below["energy"].max() < BOUNDED_ENERGY_FACTOR * below["energy"][0]
    above = run(top_mode_scene(n_modes, "rk4", 1.1), t_end=30.0, dt_out=1.0)
    assert (not above.finished) or above["energy"].max() > BLOWN_UP_ENERGY_FACTOR * above["energy"][0]


@pytest.mark.parametrize("n_modes,factor", [(4, 10.0), (16, 10.0), (64, 5.0)])
def test_implicit_midpoint_stays_bounded_far_beyond(n_modes, factor):
    """A-stable: bounded at 10x RK4's limit (5x at 64 modes, where its Newton stage
    solve stops converging at 10x: README, "Where methods fail")."""
    sim = Simulation(top_mode_scene(n_modes, "midpoint", factor), t_end=60.0)
    e = step_end_energies(sim)
    assert sim.stopped is None, sim.stopped
    assert np.ptp(e) / e[0] < MIDPOINT_ENERGY_DRIFT


def test_implicit_midpoint_is_time_reversible():
    m = model(**{"solver.method": "midpoint", "solver.dt": 0.2, "solver.stabilization": "none"})
    sim = Simulation(m, t_end=20.0)
    step_end_energies(sim)
    end = np.array(sim.stepper.y)
    lay = m.layout
    end[lay.v] *= -1
    from tricontact.sim.integrators.stepper import Stepper

    back = Stepper(m, end, 0.0, 20.0, method="midpoint", dt=0.2, stabilization="none")
    while back.status == "running":
        back.step()
    final = np.array(back.y)
    final[lay.v] *= -1
    np.testing.assert_allclose(final, sim.y0, atol=MIDPOINT_REVERSAL_TOL)


def test_nullspace_is_exact_on_the_constraints_at_any_tolerance():
    loose = {"solver.tol": 1e-4, "solver.stabilization": "none"}
    plain = run(model(**loose), t_end=100.0)
    exact = run(model(**{**loose, "solver.method": "nullspace"}), t_end=100.0)
    assert exact.finished, exact.status
    assert np.max(exact["residual"]) <= NULLSPACE_RESIDUAL
    assert np.max(plain["residual"]) > 1000 * NULLSPACE_RESIDUAL     # the index-1 form drifts
    assert np.max(np.abs(exact["X"] - plain["X"])) < 1e-6              # same motion, to the tolerance


def test_energy_control_holds_what_projection_does_not():
    """The failing preset (RK45, tol 1e-2): projection keeps the constraints but loses ~100 J;
    energy constraint control (Yoon et al.) restores the energy at every step end."""
    sim = Simulation(model("paper-unstabilised", **{"solver.stabilization": "energy"}), t_end=300.0)
    e = step_end_energies(sim)
    st = sim.stepper
    assert sim.stopped is None, sim.stopped
    restored = np.abs(e - e[0]) <= 1e-12 * e[0]
    # Exact wherever the rates can carry the difference; the rest are steps whose strain
    # energy alone exceeded E0 (counted by the stepper), and they stay within 3 % of E0.
    assert np.count_nonzero(~restored) <= st.nenergy_skipped < 0.1 * st.nsteps
    assert np.max(np.abs(e - e[0])) < 0.03 * e[0]
    sampled = run(model("paper-unstabilised", **{"solver.stabilization": "energy"}))
    assert np.max(np.abs(sampled["energy"] - sampled["energy"][0])) < 5.0      # interpolants between steps
    projected = run(model("paper-unstabilised", **{"solver.stabilization": "projection"}))
    assert np.max(np.abs(projected["energy"] - projected["energy"][0])) > 50.0


def test_baumgarte_a_setting_that_works_and_one_that_fails():
    works = run(model("paper-unstabilised", **{"solver.stabilization": "baumgarte",
                                                "solver.baumgarte_alpha": 5.0, "solver.baumgarte_beta": 5.0}))
    third = len(works.t) // 3
    assert works.finished, works.status
    assert works["residual"][-third:].max() < 2 * works["residual"][:third].max()     # held, not growing
    assert np.max(np.abs(works["energy"] - works["energy"][0])) < 0.1                # vs ~100 J unstabilised
    fails = run(model(**{"solver.method": "rk4", "solver.dt": 0.05, "solver.stabilization": "baumgarte",
                         "solver.baumgarte_alpha": 60.0, "solver.baumgarte_beta": 60.0}), t_end=20.0)
    # alpha dt = 3 lies outside RK4's real stability interval (-2.785, 0): the feedback itself blows up.
    assert not fails.finished


@pytest.mark.parametrize("overrides,needle", [
    ({"solver.method": "lsoda", "solver.stabilization": "projection"}, "multistep"),
    ({"solver.method": "bdf", "solver.stabilization": "energy"}, "multistep"),
    ({"solver.method": "rk4"}, "solver.dt"),
    ({"solver.method": "nullspace"}, "stabilization = none"),
    ({"solver.formulation": "inertial", "solver.stabilization": "baumgarte"}, "Baumgarte"),
    ({"solver.method": "euler"}, "solver.method"),
])
def test_meaningless_combinations_are_refused(overrides, needle):
    with pytest.raises(SceneError, match=needle):
        load_scene("paper", overrides)


@pytest.mark.parametrize("method", ["rk45", "radau", "bdf", "lsoda"])
def test_scipy_methods_run_the_paper_scene(method):
    stab = "none" if method in ("bdf", "lsoda") else "projection"
    tr = run(model(**{"solver.method": method, "solver.stabilization": stab, "solver.tol": 1e-8}), t_end=20.0)
    ref = run(model(), t_end=20.0)
    assert tr.finished, tr.status
    assert np.max(np.abs(tr["X"] - ref["X"])) < 1e-5
    assert np.max(np.abs(tr["w_mid"] - ref["w_mid"])) < 1e-5


@pytest.mark.slow
def test_long_run_keeps_energy():
    """1000 s of the paper scene with the default method (README: the cart's slow motion)."""
    tr = run(model(), t_end=1000.0, dt_out=1.0)
    assert tr.finished, tr.status
    e = tr["energy"]
    assert np.max(np.abs(e - e[0])) / e[0] < 1e-9
    print(f"X over 1000 s: min {tr['X'].min():.4f} m, max {tr['X'].max():.4f} m")
