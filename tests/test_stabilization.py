"""Where a method fails: the shipped ``paper-unstabilised`` preset (RK45, tol 1e-2, no stabilisation).

Asserts both the failure and what projection does and does not remedy, as the paper's
Sec. V reports: geometric constraint control holds the constraints, but not the energy.
"""
import numpy as np
import pytest

from sim import build_model, load_scene, run
from sim.dynamics import constraint_residual

#: Growth of the unstabilised residual from the first to the last third of 300 s (measured ~8000x).
MIN_RESIDUAL_GROWTH = 100.0
#: The committed (projected) states sit on the constraints to the projection tolerance.
PROJECTED_RESIDUAL = 1e-12
#: Energy error at this tolerance, either way (measured ~100 J of 45.5 J at 300 s).
MIN_ENERGY_ERROR = 1.0


@pytest.fixture(scope="module")
def scene():
    return load_scene("paper-unstabilised")


def test_unstabilised_residual_grows(scene):
    tr = run(build_model(scene))
    assert tr.finished, tr.status
    third = len(tr.t) // 3
    early, late = tr["residual"][:third].max(), tr["residual"][-third:].max()
    assert late > MIN_RESIDUAL_GROWTH * early, f"residual {early:.3g} -> {late:.3g}"
    assert np.max(np.abs(tr["energy"] - tr["energy"][0])) > MIN_ENERGY_ERROR


def test_projection_holds_the_constraints_but_not_the_energy(scene):
    model = build_model(scene.replace(**{"solver.stabilization": "projection"}))
    tr = run(model)
    st = tr.stepper
    assert st.nprojections > 0.9 * st.nsteps
    assert np.max(np.abs(constraint_residual(model, np.array(st.y)))) <= PROJECTED_RESIDUAL
    assert np.max(np.abs(tr["energy"] - tr["energy"][0])) > MIN_ENERGY_ERROR
