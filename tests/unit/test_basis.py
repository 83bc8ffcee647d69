"""The analytic simply supported plate basis (paper Eq. 26-28)."""
import warnings

import numpy as np
import pytest

from tricontact.sim.bodies.basis import SimplySupportedPlate, select_plate_modes

#: Printed digits of Omega_11 in the issue (0.477005 rad/s): half a unit in the last place.
OMEGA11_PRINTED_TOL = 5e-7
#: Gauss-Legendre with 40 points per axis integrates sin products up to i, k = 7 to rounding.
QUADRATURE_TOL = 1e-12
#: Central differences with h = 1e-5 m on modes of wavelength >= 8 m: truncation ~1e-10 relative.
FD_TOL = 1e-7


def paper_plate(modes):
    return SimplySupportedPlate(25.0, 25.0, 0.01, 2770.0, 6.9e10, 0.3, modes)


def test_frequencies_match_eq28():
    plate = paper_plate(select_plate_modes(4, 25.0, 25.0))
    assert abs(plate.frequencies[0] - 0.477005) < OMEGA11_PRINTED_TOL
    D_over_mh = 6.9e10 * 0.01**2 / (12 * 2770.0 * (1 - 0.3**2))
    for (i, k), om in zip(plate.modes, plate.frequencies):
        expected = (np.pi / 25.0) ** 2 * np.sqrt(D_over_mh) * (i * i + k * k)
        assert om == pytest.approx(expected, rel=1e-14)


def test_mode_order_is_the_papers():
    assert select_plate_modes(4, 25.0, 25.0) == [(1, 1), (2, 1), (1, 2), (2, 2)]
    assert select_plate_modes(9, 25.0, 25.0)[4:6] == [(3, 1), (1, 3)]


def test_splitting_an_equal_frequency_pair_warns():
    with pytest.warns(UserWarning, match=r"drops mode \(1, 2\)"):
        select_plate_modes(2, 25.0, 25.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        select_plate_modes(3, 25.0, 25.0)
        select_plate_modes(4, 25.0, 25.0)


def test_orthonormal_by_quadrature():
    plate = paper_plate(select_plate_modes(16, 25.0, 25.0))
    g, w = np.polynomial.legendre.leggauss(40)
    x = 12.5 * (g + 1.0)
    X, Y = np.meshgrid(x, x, indexing="ij")
    W = np.outer(w, w).ravel() * 12.5**2
    u = plate.evaluate(X.ravel(), Y.ravel()).u[:, 2, :]          # (P, NM)
    mass = np.einsum("p,pi,pk->ik", W * 2770.0 * 0.01, u, u)
    np.testing.assert_allclose(mass, np.eye(16), atol=QUADRATURE_TOL)


def test_derivatives_against_finite_differences():
    plate = paper_plate(select_plate_modes(9, 25.0, 25.0))
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 25, 5), rng.uniform(0, 25, 5)
    h = 1e-5
    s = plate.evaluate(x, y)
    px, mx = plate.evaluate(x + h, y), plate.evaluate(x - h, y)
    py, my = plate.evaluate(x, y + h), plate.evaluate(x, y - h)
    scale = np.abs(s.u).max()
    for got, want in ((s.ux, (px.u - mx.u) / (2 * h)), (s.uy, (py.u - my.u) / (2 * h)),
                      (s.uxx, (px.ux - mx.ux) / (2 * h)), (s.uxy, (py.ux - my.ux) / (2 * h)),
                      (s.uyy, (py.uy - my.uy) / (2 * h))):
        np.testing.assert_allclose(got, want, atol=FD_TOL * scale)


def test_sine_tables_reproduce_the_field():
    plate = paper_plate(select_plate_modes(9, 25.0, 25.0))
    eta = np.arange(1.0, 10.0)
    xs, ys = np.linspace(0, 25, 7), np.linspace(0, 25, 5)
    Sx, Sy, idx = plate.sine_tables(xs, ys)
    E = np.zeros((Sx.shape[1], Sy.shape[1]))
    E[idx[:, 0], idx[:, 1]] = eta
    w = plate.amplitude * Sx @ E @ Sy.T
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    direct = (plate.evaluate(X.ravel(), Y.ravel()).u[:, 2, :] @ eta).reshape(X.shape)
    np.testing.assert_allclose(w, direct, atol=1e-15)
