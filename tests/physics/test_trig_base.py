"""The trigonometric methods on a moving base, held to the general path.

``trig4``'s step with the base's fictitious forces as applied forces of the state
(:func:`tricontact.sim.kernel.forces._base_force`) against DOP853 on the eliminated
formulation, whose base terms enter through :func:`tricontact.sim.bodies.base_motion.base_forces`: two
formulations of the moving frame (the inertial one with ``dL/dt`` of the relative angular momentum, the
hinge chain's with Kane's partial velocities) agreeing, at order 4 in the step; and the balance
``E_inertial(t) - E(0) = W_base(t)`` of :mod:`tricontact.sim.observables.base_energy` closing on the trig runs.
"""
import numpy as np
import pytest

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.integrators.trig import TrigInertial
from tricontact.sim.observables.channels import channel_names, outputs as outputs_eliminated, row
from tricontact.sim.runner import Simulation

#: The fast path against the general path, m, on X, Y, Z and w_mid over :data:`T_END` (the issue's bound;
#: trig4 at dt 0.05 s measured 1.19e-10 m on paper-rotating-base and 1.33e-10 m on the translating base).
FAST_PATH_TOL = 1e-9
#: Simulated time of the comparison, s, and the output step, s (a multiple of the trig step).
T_END, DT_OUT = 20.0, 0.1
#: trig4's step, s, and the reference's tolerance (DOP853 on the eliminated formulation).
DT = 0.05
REFERENCE_TOL = 1e-12
#: Halving the step shrinks trig4's error by 2^4 = 16; at least this much shows order 4 and not 3 (8)
#: (measured 16.7 on paper-rotating-base, 31.8 on the translating base, 16.0 on the general motion).
ORDER_4_RATIO = 11.0
#: The general motion (a spin-up about a tilted axis through a raised centre, a sinusoidal translation;
#: tests/physics/test_base_motion.py's GENERAL) is ~10x faster than the shipped scene's: there trig4 at
#: dt 0.05 s measured 2.23e-8 m over 20 s (order 4: 3.57e-7 m at 0.1 s); the bound is 4.5x that.
GENERAL_TOL = 1e-7
#: The balance |E_inertial - E0 - W_base| / max |E_inertial| of the trig4 run at dt 0.05 s on
#: paper-rotating-base: the integrator's error (measured 1.28e-11, where the base's work over the run is
#: 6.3e-5 of max |E|); 8x the measured value.
BALANCE_REL = 1e-10
#: The output rows of trig runs in the inertial coordinates (channel_rows: the contact forces with the base's
#: forces among the applied ones, energy_inertial, base_power) against the hinge chain's channels of the same
#: states, relative to 1 + |value| (measured 4.6e-15 on the general motion).
ROWS_MATCH = 1e-12
CHANNELS = ("X", "Y", "Z", "w_mid")
TRIG = dict(method="trig4", formulation="inertial", stabilization="none")

TRANSLATION = {"base.motion": "translation", "base.translation_acceleration": 0.02,
               "base.translation_velocity": 0.3, "base.translation_direction": [1.0, 0.3, 0.2]}
GENERAL = {"base.motion": "rotation+translation", "base.rotation_rate": 0.03,
           "base.rotation_axis": [0.3, 0.2, 1.0], "base.rotation_acceleration": 0.001,
           "base.rotation_centre": [10.0, 14.0, 0.5], "base.translation_law": "sinusoid",
           "base.translation_amplitude": 0.5, "base.translation_frequency": 0.1,
           "base.translation_direction": [1.0, 1.0, 0.5]}


def worst(a, b) -> float:
    return max(float(np.abs(a[c] - b[c]).max()) for c in CHANNELS)


def balance_gap(traj) -> float:
    E = traj["energy_inertial"]
    return float(np.abs(E - E[0] - traj["base_work"]).max() / np.abs(E).max())


@pytest.fixture(scope="module")
def rotating():
    return build_model(load_scene("paper-rotating-base", {"output.dt_out": DT_OUT}))


@pytest.fixture(scope="module")
def rotating_reference(rotating):
    return run(rotating, t_end=T_END, method="dop853", tol=REFERENCE_TOL)


@pytest.fixture(scope="module")
def rotating_trig4(rotating):
    return run(rotating, t_end=T_END, dt=DT, **TRIG)


def test_the_rotating_base_on_trig4_holds_to_its_general_path_at_order_4(rotating, rotating_reference,
                                                                         rotating_trig4):
    """paper-rotating-base: the cart drifts outward along the rail under the centrifugal force (7.6 mm in
    20 s); trig4 follows DOP853 on the hinge chain within the bound, at order 4."""
    coarse = run(rotating, t_end=T_END, dt=2 * DT, **TRIG)
    assert rotating_trig4.finished and coarse.finished, (rotating_trig4.status, coarse.status)
    assert rotating_reference["X"][-1] - rotating_reference["X"][0] > 5e-3          # the base does act
    fine_error = worst(rotating_trig4, rotating_reference)
    assert fine_error <= FAST_PATH_TOL
    assert worst(coarse, rotating_reference) / fine_error >= ORDER_4_RATIO


@pytest.mark.parametrize("overrides, bound", [(TRANSLATION, FAST_PATH_TOL), (GENERAL, GENERAL_TOL)],
                         ids=["translation", "rotation+translation"])
def test_translating_and_general_bases_on_trig4_hold_at_order_4(overrides, bound):
    """A base accelerating along a tilted direction (the transport force), and a spin-up about a tilted axis
    with a sinusoidal translation (every term: alpha, the centrifugal and Coriolis forces on the cart and
    the modes, the gyroscopic torque of the cart's absolute rotation)."""
    model = build_model(load_scene("paper", {"output.dt_out": DT_OUT, **overrides}))
    ref = run(model, t_end=T_END, method="dop853", tol=REFERENCE_TOL)
    fine = run(model, t_end=T_END, dt=DT, **TRIG)
    coarse = run(model, t_end=T_END, dt=2 * DT, **TRIG)
    assert fine.finished and coarse.finished, (fine.status, coarse.status)
    fine_error = worst(fine, ref)
    assert fine_error <= bound
    assert worst(coarse, ref) / fine_error >= ORDER_4_RATIO


def test_the_energy_balance_closes_on_a_trig_run(rotating_trig4):
    """E_inertial(t) - E(0) = W_base(t) on the trig4 run: the base's work and the inertial energy agree to
    the integrator's error, and the base does work far beyond it."""
    E = rotating_trig4["energy_inertial"]
    assert np.ptp(rotating_trig4["base_work"]) > 1e4 * BALANCE_REL * np.abs(E).max()
    assert balance_gap(rotating_trig4) <= BALANCE_REL


def test_the_fast_rows_are_the_hinge_chains_channels():
    """channel_rows on a moving base (the general motion, states of a trig4 run between and on step ends)
    gives every channel of the hinge chain's outputs of the same states: the contact forces, the inertial
    energy and the base's power (its plate and cart parts from the accelerations these coordinates give)."""
    m = build_model(load_scene("paper", GENERAL))
    sim = Simulation(m, 10.0, method="trig4", dt=DT, formulation="inertial", stabilization="none")
    times, states = zip(*[(t, np.array(y)) for t, y in sim.states_at(np.array([0.0, 1.3, 4.05, 7.7]))])
    form = TrigInertial(m)
    fast = form.output_rows(m, np.array(times), np.array(states))
    slow = np.array([row(m, t, outputs_eliminated(m, form.to_eliminated(m, y), t)) for t, y in zip(times, states)])
    names = channel_names(sim.model)
    assert np.all(np.isnan(fast[:, names.index("base_work")]))              # the runner fills it
    keep = [i for i, n in enumerate(names) if n != "base_work"]
    assert np.abs(fast[:, keep] - slow[:, keep]).max(axis=0).max() <= ROWS_MATCH * (1 + np.abs(slow[:, keep]).max())
    assert np.abs(slow[:, names.index("base_power")]).max() > 1.0                # the base does work
