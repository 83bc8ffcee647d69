"""Where a method fails: the shipped ``paper-unstabilised`` preset (RK45, tol 1e-2, no stabilisation).

Asserts both the failure and what projection does and does not remedy, as the paper's
Sec. V reports: geometric constraint control holds the constraints, but not the energy.
"""
import numpy as np
import pytest

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.dynamics.eliminated import constraint_residual

#: Window over which the residual's envelope is taken, s.
ENVELOPE_WINDOW = 30.0
#: The envelope grows exponentially: log-linear fit over 300 s (measured rate 0.038 /s, R^2 0.88).
MIN_GROWTH_RATE, MIN_FIT_R2 = 0.01, 0.8
#: The committed (projected) states sit on the constraints to the projection tolerance.
PROJECTED_RESIDUAL = 1e-12
#: Energy error at this tolerance, either way (measured ~100 J of 45.5 J at 300 s).
MIN_ENERGY_ERROR = 1.0


@pytest.fixture(scope="module")
def scene():
    return load_scene("paper-unstabilised")


def test_unstabilised_residual_grows_exponentially(scene):
    tr = run(build_model(scene))
    assert tr.finished, tr.status
    starts = np.arange(0.0, tr.t[-1], ENVELOPE_WINDOW)
    centres = starts + ENVELOPE_WINDOW / 2
    envelope = np.array([tr["residual"][(tr.t >= a) & (tr.t < a + ENVELOPE_WINDOW)].max() for a in starts])
    A = np.vstack([centres, np.ones_like(centres)]).T
    coef = np.linalg.lstsq(A, np.log(envelope), rcond=None)[0]
    rate, fit = coef[0], A @ coef
    r2 = 1 - np.sum((np.log(envelope) - fit) ** 2) / np.sum((np.log(envelope) - np.log(envelope).mean()) ** 2)
    assert rate > MIN_GROWTH_RATE and r2 > MIN_FIT_R2, f"rate {rate:.3g} /s, R^2 {r2:.2f}"
    assert np.max(np.abs(tr["energy"] - tr["energy"][0])) > MIN_ENERGY_ERROR


def test_projection_holds_the_constraints_but_not_the_energy(scene):
    model = build_model(scene.replace(**{"solver.stabilization": "projection"}))
    tr = run(model)
    st = tr.stepper
    assert st.nprojections > 0.9 * st.nsteps
    assert np.max(np.abs(constraint_residual(model, np.array(st.y)))) <= PROJECTED_RESIDUAL
    assert np.max(np.abs(tr["energy"] - tr["energy"][0])) > MIN_ENERGY_ERROR
