"""The compiled step's point evaluation (:func:`tricontact.sim.kernel.points.points_at`, one function per body kind,
which the trig runs' steps, dense output and output channels share) against each body's own numpy evaluation
(``basis.evaluate``, the hinge chain's): shapes, slopes and curvatures, every component, at random material points.

The two are written apart (loops over the modes in the kernel, array expressions in the bodies' modules), so their
agreement checks both; the curvatures feed the acceleration rows of the channels' contact forces (gamma).
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from tricontact.sim import build_model, kernel, load_scene
from tricontact.sim.bodies.fe_plate import FEPlate, NodalPlateModes
from tricontact.sim.bodies.surface_points import DERIVATIVES, EvaluatedPoints, kernel_points
from tricontact.sim.integrators.trig import TrigInertial, compile_kernel

#: Agreement per derivative, relative to its largest |value| over the points: the same closed forms summed in
#: another order (rounding, a few ulp; 3e-16 measured).
POINTS_MATCH = 1e-13
#: States (K) and modal amplitudes per body: enough points to land in many elements and in every truss family's
#: nonzero components.
K_STATES = 7


def _model(scene: str, **keys):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")         # a split equal-frequency pair
        return build_model(load_scene(scene, keys))


def _in_plane_plate() -> NodalPlateModes:
    """Nodal modes with all three components: an FE plate's w, and u_x, u_y made of its slopes (a face at a depth
    from the bending surface, as in tests/physics/test_fe_in_plane.py), unnormalised (the points' test only)."""
    fe = FEPlate(25.0, 25.0, 0.01, 2770.0, 6.9e10, 0.3, 4, elements=(6, 6))
    w = fe.mode_dofs                                        # (N, 4, NM): w, w_x, w_y, w_xy
    dofs = np.stack([-0.5 * w[:, [1, 0, 3, 2]], -0.3 * w[:, [2, 3, 0, 1]], w], axis=1)
    return NodalPlateModes(fe.nodes, fe.elements, dofs, fe.frequencies, 0.01, 2770.0, tolerance=np.inf)


BODIES = {
    "analytic plate": lambda: _model("paper", **{"plate.modes": 9}).basis,
    "FE plate": lambda: _model("paper", **{"plate.basis": "fe", "plate.modes": 6}).basis,
    "mode file (CalculiX mesh)": lambda: _model("paper-fe-mesh").basis,
    "in-plane nodal modes": _in_plane_plate,
    "truss": lambda: _model("mt-truss").basis,
    "plate with a flexible cart's modes": lambda: _model("paper-flexible-cart").basis,
}


@pytest.mark.parametrize("body", BODIES)
def test_the_kernels_point_evaluation_is_the_bodys_own(body):
    basis = BODIES[body]()
    amp = getattr(getattr(basis, "plate", basis), "amplitude", 1.0)      # the sine tables are per unit amplitude
    nm = len(basis.frequencies)
    amp = np.where(np.arange(nm) < getattr(basis, "n_plate", nm), amp, 0.0)
    rng = np.random.default_rng(23)
    P = np.stack([rng.uniform(0.0, basis.length_x, (K_STATES, 3)), rng.uniform(0.0, basis.length_y, (K_STATES, 3))],
                 axis=-1)
    e = rng.normal(size=(K_STATES, nm))
    got = kernel_points(kernel.points_at, kernel.surface_of(basis.kernel_table()), amp, P,
                        getattr(basis, "in_plane", None) is False)
    want = EvaluatedPoints.of_basis(basis, P)
    for d in DERIVATIVES:
        a, b = got.at(d, e), want.at(d, e)
        scale = np.abs(b).max()
        assert scale > 0.0 or d in ("xy", "yy"), f"{body}: {d} is zero everywhere"
        assert np.abs(a - b).max() <= POINTS_MATCH * max(scale, np.finfo(float).tiny), f"{body}: {d}"
    assert np.abs(got.U - want.U).max() <= POINTS_MATCH * np.abs(want.U).max()


def test_a_trig_runs_channels_take_the_kernels_points():
    """The trig formulation's outputs come through :meth:`TrigInertial.points`, and equal the numpy evaluation's
    to rounding (the regression files hold the whole channels to their stored values)."""
    model = _model("paper")
    trig = TrigInertial(model)
    y = trig.assemble(model)
    called = []
    points = trig.points
    trig.points = lambda P: called.append(P.shape) or points(P)
    out = trig.outputs(model, y, 0.0)
    assert called == [(1, 3, 2)]
    ref = super(TrigInertial, trig).outputs(model, y, 0.0)
    assert np.abs(out["forces"] - ref["forces"]).max() <= POINTS_MATCH * np.abs(ref["forces"]).max()


def test_every_body_shares_one_compiled_signature():
    """The arrays :func:`kernel_points` passes are strided for every body (a transverse body's components share one
    plane), so numba compiles ``points_at`` once, and the install-time compile (``compile_kernel``) is that one."""
    if not hasattr(kernel.points_at, "signatures"):
        pytest.skip("the kernel runs uncompiled (NUMBA_DISABLE_JIT=1)")
    compile_kernel()
    for make in BODIES.values():
        basis = make()
        nm = len(basis.frequencies)
        kernel_points(kernel.points_at, kernel.surface_of(basis.kernel_table()), np.ones(nm), np.ones((2, 3, 2)),
                      getattr(basis, "in_plane", None) is False)
    assert len(kernel.points_at.signatures) == 1
