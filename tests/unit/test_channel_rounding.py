"""The contact forces of the output channels are accurate to rounding: the block evaluation
(:mod:`tricontact.sim.observables.channel_blocks` over :mod:`tricontact.sim.dynamics.inertial`) in float64 against
the same equations in extended precision (``np.longdouble``, 64-bit mantissa on x86: the sine tables, gamma and the
13 x 13 saddle-point solve by Gaussian elimination), at states of a long paper-fast run."""
import numpy as np
import pytest

from tricontact.sim import build_model, load_scene
from tricontact.sim.core.rotations import quat_matrices
from tricontact.sim.dynamics import inertial
from tricontact.sim.integrators.trig import TrigInertial
from tricontact.sim.observables.channel_blocks import channel_rows
from tricontact.sim.observables.channels import FORCE_COLUMNS, channel_names
from tricontact.sim.runner import Simulation

#: The float64 forces against the extended-precision ones, N: rounding of forces up to 2.5 N (measured 4.4e-16 N; at
#: t = 175 s the five-row solve of the channels before this test was 2.6e-12 N off).
ROUNDING = 1e-14
#: Sample times, s: the slow rocking's large excursions.
TIMES = np.array([60.0, 175.0, 240.0])
L = np.longdouble


class _LongSines:
    """The analytic plate at the points P (1, 3, 2) in extended precision: ``U`` and ``at`` as
    :class:`tricontact.sim.bodies.surface_points.SinePoints`."""

    def __init__(self, basis, P):
        kx, ky = basis.kx.astype(L), basis.ky.astype(L)
        amp = L(basis.amplitude)                                 # the model's constants, in float64
        x, y = P[..., 0][..., None].astype(L), P[..., 1][..., None].astype(L)
        sx, cx, sy, cy = np.sin(kx * x), np.cos(kx * x), np.sin(ky * y), np.cos(ky * y)
        self.z = dict(u=amp * sx * sy, x=amp * kx * cx * sy, y=amp * ky * sx * cy, xx=-amp * kx * kx * sx * sy,
                      xy=amp * kx * ky * cx * cy, yy=-amp * ky * ky * sx * sy)
        self.U = np.zeros(P.shape[:2] + (3,) + kx.shape, dtype=L)
        self.U[:, :, 2] = self.z["u"]

    def at(self, d, e):
        out = np.zeros(e.shape[:1] + (3, 3), dtype=L)
        out[:, :, 2] = (self.z[d] * e[:, None, :]).sum(axis=-1)
        return out


def _gauss(K: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``K^-1 b`` by Gaussian elimination with partial pivoting, in K's precision."""
    M = np.concatenate([K, b[:, None]], axis=1)
    n = len(b)
    for col in range(n):
        piv = col + int(np.argmax(np.abs(M[col:, col])))
        M[[col, piv]] = M[[piv, col]]
        M[col + 1:] -= np.outer(M[col + 1:, col] / M[col, col], M[col])
    x = np.zeros(n, dtype=M.dtype)
    for row in range(n - 1, -1, -1):
        x[row] = (M[row, n] - M[row, row + 1:n] @ x[row + 1:]) / M[row, row]
    return x


def _long_forces(model, y, monkeypatch) -> np.ndarray:
    """The nine contact forces (9,) N of one inertial state ``y`` in extended precision."""
    monkeypatch.setattr(inertial, "body_points", _LongSines)
    st = inertial.layout_of(model).unpack(y.astype(L)[None])
    x, eta, om, eta_d, xi, xi_d = st.x, st.eta, st.omega, st.eta_dot, st.xi, st.xi_dot
    R = quat_matrices(st.quat)
    assert R.dtype == L
    blk = inertial.contact_block(model, x, R, eta, xi)
    g = inertial.gamma(model, blk, om, eta, eta_d, xi_d)[0]
    Ib, Ib_inv = model.inertia.astype(L), np.linalg.inv(model.inertia).astype(L)
    J, Gm, G2 = blk.J[0], blk.Gm[0], blk.G2[0]
    Minv_Q1 = np.concatenate([np.zeros(3, dtype=L), Ib_inv @ -np.cross(om[0], Ib @ om[0]),
                              -model.omega2.astype(L) * eta[0]])
    K = np.zeros((13, 13), dtype=L)
    K[:9, :9] = np.tile(np.eye(3, dtype=L), (3, 3)) / L(model.mass) + J @ Ib_inv @ J.T + Gm @ Gm.T
    K[:9, 9:], K[9:, :9] = G2, G2.T
    rhs = np.zeros(13, dtype=L)
    rhs[:9] = -g - (J @ Minv_Q1[3:6] + Gm @ Minv_Q1[6:])
    return _gauss(K, rhs)[:9]


@pytest.mark.skipif(np.finfo(np.longdouble).eps >= np.finfo(float).eps, reason="no extended precision here")
@pytest.mark.parametrize("evaluation", ["numpy", "kernel"])
def test_the_channel_forces_are_the_equations_to_rounding(monkeypatch, evaluation):
    """Through the body's numpy point evaluation (the general runs') and the compiled step's (the trig runs')."""
    model = build_model(load_scene("paper-fast"))
    sim = Simulation(model, float(TIMES[-1]))
    ts, ys = map(np.array, zip(*sim.states_at(TIMES)))
    rows = channel_rows(model, ts, ys, TrigInertial(model).points if evaluation == "kernel" else None)
    forces = rows[:, [channel_names(model).index(n) for n in FORCE_COLUMNS]]
    for got, y in zip(forces, ys):
        want = _long_forces(model, y, monkeypatch)
        assert np.abs(want).max() > 0.1                          # the feet carry force
        assert np.abs(got - want.astype(float)).max() <= ROUNDING
