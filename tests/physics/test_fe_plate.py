"""BFS finite-element plate modes (sim/bodies/fe_plate.py)."""
import warnings

import numpy as np
import pytest

from tricontact.sim.bodies.basis import SimplySupportedPlate, select_plate_modes
from tricontact.sim.core.errors import InputError
from tricontact.sim.bodies.fe_plate import FEPlate, NodalPlateModes, load_modes_npz, save_modes_npz

PAPER = (25.0, 25.0, 0.01, 2770.0, 6.9e10, 0.3)  # a, b, h, mu, E, nu (paper Sec. V)


@pytest.fixture(scope="module")
def fe16():
    return FEPlate(*PAPER, 4, elements=(16, 16))


def analytic(n, a=25.0, b=25.0):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return SimplySupportedPlate(a, b, *PAPER[2:], select_plate_modes(n, a, b))


def gauss_grid(a, b, n=40):
    """Gauss points and weights (per-cell 4 x 4) over an n x n grid of cells of the plate."""
    g, w = np.polynomial.legendre.leggauss(4)
    xs = ((np.arange(n)[:, None] + 0.5 * (g + 1)) * a / n).ravel()
    ys = ((np.arange(n)[:, None] + 0.5 * (g + 1)) * b / n).ravel()
    wx = np.tile(w * 0.5 * a / n, n)
    wy = np.tile(w * 0.5 * b / n, n)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return X.ravel(), Y.ravel(), np.outer(wx, wy).ravel()


def test_frequencies_converge_to_eq28(fe16):
    ref = analytic(4).frequencies
    err = []
    for n in (4, 8, 16):
        fe = fe16 if n == 16 else FEPlate(*PAPER, 4, elements=(n, n))
        err.append(abs(fe.frequencies[0] / ref[0] - 1.0))
    orders = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    print(f"\nOmega_11 Eq. 28 = {ref[0]:.8f} rad/s; relative errors at 4, 8, 16 elements: "
          + ", ".join(f"{e:.3e}" for e in err) + f"; observed orders {orders.round(3).tolist()}")
    assert err[2] < 1e-3
    assert np.all(orders >= 2.0)
    np.testing.assert_allclose(fe16.frequencies, ref, rtol=1e-4)


def test_mass_orthonormal_by_quadrature(fe16):
    X, Y, W = gauss_grid(25.0, 25.0, 32)
    w = fe16.evaluate(X, Y).u[:, 2, :]
    gram = 2770.0 * 0.01 * np.einsum("p,pi,pk->ik", W, w, w)
    np.testing.assert_allclose(gram, np.eye(4), atol=1e-10)


def test_matches_analytic_shapes_with_canonical_signs(fe16):
    X, Y, W = gauss_grid(25.0, 25.0, 32)
    fe = fe16.evaluate(X, Y).u[:, 2, :]
    an = analytic(4).evaluate(X, Y).u[:, 2, :]
    corr = 2770.0 * 0.01 * np.einsum("p,pi,pk->ik", W, fe, an)
    assert np.all(np.diag(corr) > 0.999), np.diag(corr)
    # eta1 = -20 means the same deflection: the mid-plate value agrees.
    mid_fe = fe16.evaluate(12.5, 12.5).u[0, 2]
    mid_an = analytic(4).evaluate(12.5, 12.5).u[0, 2]
    np.testing.assert_allclose(mid_fe, mid_an, rtol=1e-3, atol=1e-9)


def test_rectangle_and_other_boundaries():
    a, b = 20.0, 10.0
    fe = FEPlate(a, b, *PAPER[2:], 3, elements=(16, 8))
    np.testing.assert_allclose(fe.frequencies, analytic(3, a, b).frequencies, rtol=1e-4)
    clamped = FEPlate(*PAPER, 2, elements=(12, 12), boundary="clamped")
    ss1 = analytic(1).frequencies[0]
    # Leissa: square plate, Omega a^2 sqrt(mu h / D) = 35.99 clamped, 19.74 (2 pi^2) simply supported.
    assert clamped.frequencies[0] / ss1 == pytest.approx(35.985 / (2 * np.pi**2), rel=2e-3)
    free = FEPlate(*PAPER, 4, elements=(8, 8), boundary="free")
    assert np.all(free.frequencies[:3] < 1e-4 * ss1)  # three rigid modes
    assert free.frequencies[3] / ss1 == pytest.approx(13.47 / (2 * np.pi**2), rel=5e-3)
    c = clamped.evaluate([0.0, 12.5], [12.5, 0.0])
    assert np.allclose(c.u[:, 2], 0) and np.allclose(c.ux[:, 2], 0) and np.allclose(c.uy[:, 2], 0)


def test_continuity_across_element_edges(fe16):
    h = 25.0 / 16
    eps = 1e-9
    y = np.array([3.3, 7.1, 20.2])
    for xe in (3 * h, 8 * h):
        left, right = fe16.evaluate(xe - eps + 0 * y, y), fe16.evaluate(xe + eps + 0 * y, y)
        for name in ("u", "ux", "uy"):
            np.testing.assert_allclose(getattr(left, name), getattr(right, name), atol=1e-8)
        ye = 5 * h
        lo, hi = fe16.evaluate(y, ye - eps + 0 * y), fe16.evaluate(y, ye + eps + 0 * y)
        for name in ("u", "ux", "uy"):
            np.testing.assert_allclose(getattr(lo, name), getattr(hi, name), atol=1e-8)
    # second derivatives do jump (C1 elements), but only by the interpolation error
    left, right = fe16.evaluate([3 * h - eps], [7.1]), fe16.evaluate([3 * h + eps], [7.1])
    jump = np.abs(left.uxx - right.uxx).max()
    assert 0 < jump < 0.05 * np.abs(left.uxx).max()


def test_derivatives_against_finite_differences(fe16):
    x0, y0, d = np.array([5.2, 13.0]), np.array([7.7, 21.4]), 1e-4
    s = fe16.evaluate(x0, y0)
    f = lambda dx, dy: fe16.evaluate(x0 + dx, y0 + dy)  # noqa: E731
    px, mx, py, my = f(d, 0), f(-d, 0), f(0, d), f(0, -d)
    scale = np.abs(s.u).max()
    np.testing.assert_allclose((px.u - mx.u) / (2 * d), s.ux, atol=1e-6 * scale)
    np.testing.assert_allclose((py.u - my.u) / (2 * d), s.uy, atol=1e-6 * scale)
    np.testing.assert_allclose((px.ux - mx.ux) / (2 * d), s.uxx, atol=1e-6 * scale)
    np.testing.assert_allclose((py.ux - my.ux) / (2 * d), s.uxy, atol=1e-6 * scale)
    np.testing.assert_allclose((py.uy - my.uy) / (2 * d), s.uyy, atol=1e-6 * scale)
    rot = fe16.rotation(s)
    np.testing.assert_array_equal(rot[:, 0], s.uy[:, 2])
    np.testing.assert_array_equal(rot[:, 1], -s.ux[:, 2])
    assert fe16.labels == ("fe1", "fe2", "fe3", "fe4")


def test_contact_point_outside_mesh(fe16):
    with pytest.raises(InputError, match="outside the FE mesh"):
        fe16.evaluate([12.0, 25.5], [3.0, 3.0])
    fe16.evaluate([0.0, 25.0], [25.0, 0.0])  # the edges themselves are on the mesh


def test_npz_round_trip(fe16, tmp_path):
    path = tmp_path / "modes.npz"
    save_modes_npz(path, fe16)
    back = load_modes_npz(path)
    assert back.labels == fe16.labels
    np.testing.assert_array_equal(back.frequencies, fe16.frequencies)
    x, y = np.array([1.0, 12.5, 24.0]), np.array([3.0, 12.5, 20.0])
    a, b = fe16.evaluate(x, y), back.evaluate(x, y)
    for name in ("u", "ux", "uy", "uxx", "uxy", "uyy"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def _write(path, fe, **override):
    data = dict(nodes=fe.nodes, elements=fe.elements, mode_dofs=fe.mode_dofs,
                frequencies=np.asarray(fe.frequencies), thickness=fe.thickness, density=fe.density)
    data.update(override)
    np.savez(path, **{k: v for k, v in data.items() if v is not None})
    return path


@pytest.mark.parametrize("override, message", [
    (dict(mode_dofs=None), "lacks mode_dofs"),
    (dict(density=None), "lacks density"),
    ("w_only", "missing slopes"),
    ("three_dofs", "missing slopes"),
    ("scaled", "not mass-normalised"),
    ("nan", "non-finite"),
    ("freq_shape", "frequencies"),
    ("nodes_shape", "must have shape"),
    ("bad_element", "corners of one grid cell"),
])
def test_bad_files(fe16, tmp_path, override, message):
    dofs = fe16.mode_dofs
    if override == "w_only":
        override = dict(mode_dofs=dofs[:, 0, :])
    elif override == "three_dofs":
        override = dict(mode_dofs=dofs[:, :3, :])
    elif override == "scaled":
        override = dict(mode_dofs=1.01 * dofs)
    elif override == "nan":
        bad = dofs.copy()
        bad[7, 1, 2] = np.nan
        override = dict(mode_dofs=bad)
    elif override == "freq_shape":
        override = dict(frequencies=np.asarray(fe16.frequencies)[:3])
    elif override == "nodes_shape":
        override = dict(nodes=np.column_stack([fe16.nodes, fe16.nodes[:, 0]]))
    elif override == "bad_element":
        el = fe16.elements.copy()
        el[5] = el[5][[1, 0, 2, 3]]
        override = dict(elements=el)
    path = _write(tmp_path / "bad.npz", fe16, **override)
    with pytest.raises(InputError, match=message):
        load_modes_npz(path)


def test_bad_constructor_arguments():
    with pytest.raises(InputError, match="boundary"):
        FEPlate(*PAPER, 4, elements=(4, 4), boundary="hinged")
    with pytest.raises(InputError, match="elements"):
        FEPlate(*PAPER, 4, elements=(0, 4))
    assert isinstance(FEPlate(*PAPER, 1, elements=(2, 2)), NodalPlateModes)


def test_paper_scene_on_fe_modes_tracks_analytic():
    """plate.basis = "fe" (16 x 16, staged path) against the analytic fast path, 20 s."""
    from tricontact.sim import build_model, load_scene, run

    fe_model = build_model(load_scene("paper", {"plate.basis": "fe", "plate.fe_elements": 16}))
    assert isinstance(fe_model.basis, FEPlate) and not fe_model.fused_path
    assert fe_model.basis.labels == ("fe1", "fe2", "fe3", "fe4")
    ref = run(build_model(load_scene("paper")), t_end=20.0, dt_out=0.5)
    fe = run(fe_model, t_end=20.0, dt_out=0.5)
    assert fe.finished, fe.status
    dx = np.abs(fe["X"] - ref["X"]).max()
    dw = np.abs(fe["w_mid"] - ref["w_mid"]).max()
    print(f"\nFE vs analytic over 20 s: max |dX| = {dx:.3g} m, max |dw_mid| = {dw:.3g} m")
    assert dx < 1e-4 and dw < 2e-3


@pytest.mark.parametrize("key, value", [("plate.basis", "spline"), ("plate.fe_elements", 1),
                                        ("plate.fe_elements", 1000), ("plate.fe_elements", 4.5)])
def test_scene_basis_keys_rejected_by_name(key, value):
    from tricontact.sim import SceneError, load_scene

    with pytest.raises(SceneError, match=key.replace(".", r"\.")):
        load_scene("paper", {key: value})


def test_margin_extends_edge_element(fe16):
    wide = FEPlate(*PAPER, 4, elements=(16, 16), margin=1.0)
    out = wide.evaluate([-0.5, 25.5], [12.5, 12.5])
    assert np.all(np.isfinite(out.u))
    with pytest.raises(InputError, match="outside the FE mesh"):
        wide.evaluate([26.5], [12.5])


def test_imported_modes_are_made_canonical(fe16, tmp_path):
    """A file whose modes carry random signs and a rotated equal-frequency pair runs the paper
    scene exactly as the FE basis it came from: plate.basis = "file" canonicalises them."""
    from tricontact.sim import build_model, load_scene, run

    dofs = fe16.mode_dofs.copy()
    dofs[:, :, 0] *= -1.0                                # sign of the fundamental flipped
    c, s = np.cos(0.7), np.sin(0.7)                      # the (2,1)/(1,2) pair rotated
    pair = dofs[:, :, 1:3].copy()
    dofs[:, :, 1], dofs[:, :, 2] = c * pair[..., 0] - s * pair[..., 1], s * pair[..., 0] + c * pair[..., 1]
    dofs[:, :, 3] *= -1.0
    path = _write(tmp_path / "scrambled.npz", fe16, mode_dofs=dofs)
    file_model = build_model(load_scene("paper", {"plate.basis": "file", "plate.mode_file": str(path)}))
    x, y = np.array([3.0, 12.5, 20.0]), np.array([4.0, 12.5, 17.0])
    for name in ("u", "ux", "uxy"):
        np.testing.assert_allclose(getattr(file_model.basis.evaluate(x, y), name),
                                   getattr(fe16.evaluate(x, y), name), atol=1e-12)
    fe_model = build_model(load_scene("paper", {"plate.basis": "fe", "plate.fe_elements": 16}))
    a, b = run(file_model, t_end=5.0, dt_out=0.5), run(fe_model, t_end=5.0, dt_out=0.5)
    assert a.finished and b.finished
    np.testing.assert_allclose(a["X"], b["X"], atol=1e-10)
    np.testing.assert_allclose(a["w_mid"], b["w_mid"], atol=1e-10)


@pytest.mark.parametrize("overrides, key", [
    ({"plate.basis": "file"}, "plate.mode_file"),
    ({"plate.mode_file": "x.npz"}, "plate.mode_file"),
    ({"plate.basis": "file", "plate.mode_file": "/no/such/file.npz"}, "plate.mode_file"),
    ({"plate.edges": "clamped"}, "plate.edges"),
    ({"plate.basis": "fe", "plate.edges": "hinged"}, "plate.edges"),
])
def test_file_and_edge_keys_rejected_by_name(overrides, key):
    from tricontact.sim import SceneError, build_model, load_scene

    with pytest.raises(SceneError, match=key.replace(".", r"\.")):
        build_model(load_scene("paper", overrides))


def test_clamped_plate_scene_runs_and_conserves_energy():
    """plate.edges = "clamped" (FE, 8 x 8): the paper's cart on a clamped plate keeps its energy."""
    from tricontact.sim import build_model, load_scene, run

    model = build_model(load_scene("paper", {"plate.basis": "fe", "plate.fe_elements": 8,
                                             "plate.edges": "clamped"}))
    assert model.basis.boundary == "clamped"
    tr = run(model, t_end=10.0, dt_out=0.5, accuracy=None)     # DOP853 projected: energy to its tol
    assert tr.finished, tr.status
    assert np.ptp(tr["energy"]) / tr["energy"][0] < 1e-10
