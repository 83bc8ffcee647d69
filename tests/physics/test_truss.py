"""The cantilevered truss basis (tricontact.sim.bodies.truss): closed-form frequencies, mass normalisation by
quadrature, Rayleigh quotients, boundary conditions, rigid cross-sections, derivatives by
finite differences.  Each tolerance is a named constant with its reason."""
import numpy as np
import pytest
from scipy.integrate import simpson

from tricontact.sim.scenes.scene import load_scene
from tricontact.sim.bodies.truss import CantileverTruss, cantilever_roots, cantilever_shape, truss_from_scene

#: b_n L of the clamped-free beam to the 6 printed digits (Blevins, Table 8-1).
PRINTED_ROOTS = (1.875104, 4.694091, 7.854757, 10.995541, 14.137168)
#: Half a unit in the last printed digit.
PRINTED_TOL = 5e-7
#: Composite Simpson on 20001 points of L = 50 m: error ~ h^4 f'''' ~ (2.5e-3)^4 (b^4 ~ 1) << 1e-10;
#: 1e-9 leaves the rounding of the exp/trig sums (~1e-13 relative) far behind.
QUADRATURE_TOL = 1e-9
#: Central differences with step h: truncation ~ h^2 u''' / 6 ~ 1e-6 m^-2 (h = 1e-3, curvatures ~1)
#: relative to the derivative's scale; cancellation ~ eps |u| / h ~ 1e-13: 1e-6 relative.
FD_STEP, FD_REL_TOL = 1e-3, 1e-6
#: Identities that hold term by term (a rigid section, exact zeros): rounding of ~1 values.
EXACT_TOL = 1e-12


@pytest.fixture(scope="module")
def truss():
    """The shipped scene's truss with 12 modes: four of each family, several of them high."""
    return truss_from_scene(load_scene("mt-truss", {"plate.modes": 12}))


def _grid(truss, n=20001):
    return np.linspace(0.0, truss.length_x, n)


def test_roots_and_frequencies_closed_form(truss):
    roots = cantilever_roots(5)
    assert np.max(np.abs(roots - PRINTED_ROOTS)) < PRINTED_TOL
    assert np.max(np.abs(1.0 + np.cos(roots) * np.cosh(roots)) / np.cosh(roots)) < EXACT_TOL
    sc = load_scene("mt-truss").truss
    L = truss.length_x
    for m, om in zip(truss.modes, truss.frequencies):
        if m.family == "t":
            closed = (2 * m.number - 1) * np.pi / (2 * L) * np.sqrt(sc.torsional_stiffness
                                                                   / sc.polar_inertia_per_length)
            rel = EXACT_TOL                                           # the same formula: rounding only
        else:
            ei = sc.bending_stiffness_z if m.family == "z" else sc.bending_stiffness_y
            closed = (PRINTED_ROOTS[m.number - 1] / L) ** 2 * np.sqrt(ei / sc.mass_per_length)
            rel = 2 * PRINTED_TOL / PRINTED_ROOTS[m.number - 1]      # Omega ~ (bL)^2
        assert om == pytest.approx(closed, rel=rel), m
    assert list(truss.frequencies) == sorted(truss.frequencies)
    assert truss.labels[:6] == ("z1", "y1", "t1", "z2", "y2", "t2")


def test_mass_normalisation_by_quadrature(truss):
    """integral mu W_i W_k dx = delta (each bending family), integral J_p T_i T_k dx = delta (torsion)."""
    x = _grid(truss)
    f = truss.axial_functions(x)[0]                       # (P, NM)
    fam = np.array([m.family for m in truss.modes])
    for family, density in (("z", truss.mass_per_length), ("y", truss.mass_per_length),
                            ("t", truss.polar_inertia_per_length)):
        cols = f[:, fam == family]
        gram = simpson(density * cols[:, :, None] * cols[:, None, :], x=x, axis=0)
        assert np.max(np.abs(gram - np.eye(cols.shape[1]))) < QUADRATURE_TOL, family


def test_axial_functions_are_the_modes_seen_on_the_face(truss):
    """On the face's centre line (Y = 0): u_z = W for bending z, u_y = W for bending y and
    d u_z / d y = T for torsion, the functions the normalisation was checked on."""
    x = _grid(truss, 101)
    f = truss.axial_functions(x)[0]
    s = truss.evaluate(x, np.full_like(x, truss.length_y / 2))
    fam = np.array([m.family for m in truss.modes])
    assert np.array_equal(s.u[:, 2, fam == "z"], f[:, fam == "z"])
    assert np.array_equal(s.u[:, 1, fam == "y"], f[:, fam == "y"])
    assert np.array_equal(s.uy[:, 2, fam == "t"], f[:, fam == "t"])


def test_rayleigh_quotient_gives_the_frequencies(truss):
    """Omega^2 = integral EI W''^2 / integral mu W^2 (= integral EI W''^2 for unit modal mass), and
    GJ integral T'^2 for torsion: the shapes' curvatures carry the stiffness the frequencies claim."""
    sc = load_scene("mt-truss").truss
    x = _grid(truss)
    f = truss.axial_functions(x)
    stiff = {"z": sc.bending_stiffness_z, "y": sc.bending_stiffness_y, "t": sc.torsional_stiffness}
    for j, m in enumerate(truss.modes):
        strain = f[2, :, j] ** 2 if m.family != "t" else f[1, :, j] ** 2
        omega2 = stiff[m.family] * simpson(strain, x=x)
        assert omega2 == pytest.approx(truss.frequencies[j] ** 2, rel=QUADRATURE_TOL), m


def test_boundary_conditions(truss):
    """Clamped at x = 0 (no displacement, no section rotation), free at x = L (no bending moment
    or shear: W'' = W''' = 0; no torque: T' = 0)."""
    ys = np.linspace(0.0, truss.length_y, 5)
    root = truss.evaluate(np.zeros(5), ys)
    assert np.max(np.abs(root.u)) < EXACT_TOL
    assert np.max(np.abs(truss.rotation(root))) < EXACT_TOL
    f = truss.axial_functions([truss.length_x])[:, 0]      # (4, NM)
    scale = np.abs(truss.axial_functions(_grid(truss, 2001))).max(axis=1)   # (4, NM) magnitudes
    bend = np.array([m.family != "t" for m in truss.modes])
    assert np.max(np.abs(f[2:, bend]) / scale[2:, bend]) < EXACT_TOL * 10
    assert np.max(np.abs(f[1, ~bend]) / scale[1, ~bend]) < EXACT_TOL * 10


def test_cross_sections_stay_rigid(truss):
    """Two face points of one section move as one rigid body: u(x, y1) - u(x, y2) = psi x (0, y1 - y2, 0),
    psi the section rotation ``rotation`` returns; and the face points carry the axis offset d."""
    x = np.linspace(0.0, truss.length_x, 7)
    y1, y2 = np.full(7, 0.3), np.full(7, 4.1)
    s1, s2 = truss.evaluate(x, y1), truss.evaluate(x, y2)
    psi = truss.rotation(s1)
    assert np.max(np.abs(truss.rotation(s2) - psi)) < EXACT_TOL
    arm = np.array([0.0, y1[0] - y2[0], 0.0])
    rigid = np.cross(psi, arm[None, :, None], axis=1)
    assert np.max(np.abs((s1.u - s2.u) - rigid)) < EXACT_TOL
    # The axis displacement: the face point's minus psi x (0, Y, d) is the same for any y (the axis moves).
    Y1 = y1[0] - truss.length_y / 2
    axis = s1.u - np.cross(psi, np.array([0.0, Y1, truss.axis_depth])[None, :, None], axis=1)
    assert np.max(np.abs(axis[:, 0, :])) < EXACT_TOL        # no axial motion of the axis (no axial modes)


def test_derivatives_by_finite_differences(truss):
    rng = np.random.default_rng(7)
    x = rng.uniform(1.0, truss.length_x - 1.0, 6)
    y = rng.uniform(0.2, truss.length_y - 0.2, 6)
    h = FD_STEP
    s = truss.evaluate(x, y)
    px, mx = truss.evaluate(x + h, y), truss.evaluate(x - h, y)
    py, my = truss.evaluate(x, y + h), truss.evaluate(x, y - h)
    pairs = (("ux", (px.u - mx.u) / (2 * h)), ("uy", (py.u - my.u) / (2 * h)),
             ("uxx", (px.ux - mx.ux) / (2 * h)), ("uxy", (py.ux - my.ux) / (2 * h)),
             ("uyy", (py.uy - my.uy) / (2 * h)))
    for name, fd in pairs:
        exact = getattr(s, name)
        scale = np.abs(exact).max() + np.abs(s.u).max()
        assert np.max(np.abs(exact - fd)) < FD_REL_TOL * scale, name
    # the third derivative feeding uxx's axial part, by differencing the second
    f = truss.axial_functions(x)
    fd3 = (truss.axial_functions(x + h)[2] - truss.axial_functions(x - h)[2]) / (2 * h)
    assert np.max(np.abs(f[3] - fd3)) < FD_REL_TOL * np.abs(f[3]).max()


def test_high_modes_do_not_lose_accuracy():
    """The cancellation-free form: mode 20 (bL = 62.8) still has W(0) = 0 and W(L) = +-2."""
    bl = cantilever_roots(20)[-1]
    w = cantilever_shape(bl, 50.0, np.array([0.0, 50.0]))
    assert abs(w[0, 0]) < EXACT_TOL and abs(abs(w[0, 1]) - 2.0) < EXACT_TOL * 10


def test_bad_mode_count():
    from tricontact.sim.core.errors import SceneError

    with pytest.raises(SceneError, match="plate.modes"):
        CantileverTruss(50, 4.6, 2.3, 1000, 4000, 3e9, 4e9, 1.5e8, 0)
