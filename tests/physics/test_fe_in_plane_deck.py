"""A CalculiX plate whose low modes move its reference surface in-plane: membrane modes among the bending modes.

The deck (:func:`tricontact.sim.bodies.mesh_files.write_plate_deck` with ``edges="sliding"`` and
``in_plane_shear_modulus``) is the paper's material, 0.25 m thick, orthotropic in its plane with a soft
in-plane shear modulus G12, on edges that hold ``w`` and the in-plane displacement along the edge.  Its
modes have closed forms (Navier): the bending modes of a specially orthotropic Kirchhoff plate

    w = sin(i pi x/a) sin(k pi y/b),
    rho h Omega^2 = pi^4 [D (i/a)^4 + 2 (nu D + 2 D66) (i/a)^2 (k/b)^2 + D (k/b)^4],  D66 = G12 h^3 / 12,

and the membrane (plane-stress) modes

    u = A cos(alpha x) sin(beta y),  v = B sin(alpha x) cos(beta y),  alpha = i pi/a, beta = k pi/b,
    rho Omega^2 [A, B] = [[Q alpha^2 + G12 beta^2, (nu Q + G12) alpha beta],
                          [(nu Q + G12) alpha beta, Q beta^2 + G12 alpha^2]] [A, B],  Q = E / (1 - nu^2).

The in-plane share of a mode's modal mass at a reference surface a distance d from the mid-surface is
1 for a membrane mode and ``d^2 |k|^2 / (1 + d^2 |k|^2)`` for a bending mode (``u_xy = -d grad w``).
CalculiX writes a shell node's displacement (``*NODE FILE, OUTPUT=2D``) as the mean of its expanded
nodes, i.e. at the mid-surface (d = 0) whatever ``*SHELL SECTION, OFFSET``; the last test holds it to that.
Without ``ccx`` these tests skip, unless ``TRICONTACT_REQUIRE_CCX`` is set, when they fail.
"""
from __future__ import annotations


import numpy as np
import pytest

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.bodies.mesh_files import read_shell_modes, run_calculix, write_plate_deck
from tricontact.sim.bodies.mesh_modes import check_shell
from tricontact.sim.core.errors import InputError

from ..ccx import ccx_folder, require_ccx, requires_ccx

#: The plate: a, b, h (m), rho (kg/m^3), E (Pa), nu -- the paper's material, 25 times its thickness.
PLATE = (25.0, 25.0, 0.25, 2770.0, 6.9e10, 0.3)
#: In-plane shear modulus G12, Pa: puts the membrane shear modes (0, 1), (1, 0) at sqrt(G12 / rho) pi / b
#: = 25.0 rad/s, between the bending modes (1, 1) and (1, 2).
SHEAR_MODULUS = 1.1e8
#: The mesh, S8R elements per side, and the modes kept (four bending, four membrane; no pair split).
ELEMENTS, N_MODES = (12, 12), 8
#: Relative agreement of the bending frequencies with the thin (Kirchhoff) plate: the shell's transverse
#: shear and rotary inertia at h / a = 1 / 100 and the mesh's error, both a few 1e-4.
BENDING_RTOL = 2e-3
#: Relative agreement of the membrane frequencies with plane stress (the mesh's error alone).
MEMBRANE_RTOL = 5e-4
#: Largest |share - closed form| of a mode's in-plane share: its numerator is the consistent mass, its
#: denominator the mass rule check_shell found closest (they differ by the gram errors, below 1e-3 here).
IN_PLANE_SHARE_TOLERANCE = 1e-3
#: Largest |C C^T - I| of the modes' projections C on the closed-form shapes (mass-orthonormal both): the
#: mesh's shape error and the rotary inertia the closed-form bending shapes leave out.
SHAPE_TOLERANCE = 5e-3
#: Relative agreement of the frequencies of one deck with and without OFFSET (the .frd's 6 digits of U
#: and 7 of the eigenvalue).
SAME_MODES = 1e-5


def _closed_form(n_extra=1, orders=6):
    """The plate's lowest ``N_MODES + n_extra`` modes: sorted list of (Omega rad/s, "bending" | "membrane",
    i, k, (A, B)) -- (A, B) the membrane mode's amplitudes (unit vector), None for a bending mode."""
    a, b, h, rho, E, nu = PLATE
    D, Q = E * h**3 / (12.0 * (1.0 - nu**2)), E / (1.0 - nu**2)
    D66 = SHEAR_MODULUS * h**3 / 12.0
    out = []
    for i in range(orders):
        for k in range(orders):
            al, be = i * np.pi / a, k * np.pi / b
            if i and k:
                out.append((np.sqrt((D * al**4 + 2.0 * (nu * D + 2.0 * D66) * al**2 * be**2 + D * be**4) / (rho * h)),
                            "bending", i, k, None))
            if i or k:
                K = np.array([[Q * al**2 + SHEAR_MODULUS * be**2, (nu * Q + SHEAR_MODULUS) * al * be],
                              [(nu * Q + SHEAR_MODULUS) * al * be, Q * be**2 + SHEAR_MODULUS * al**2]]) / rho
                lam, vec = np.linalg.eigh(K)
                for m in range(2):
                    amp = vec[:, m]
                    if (i == 0 and abs(amp[1]) > 0.5) or (k == 0 and abs(amp[0]) > 0.5):
                        continue                     # zero field (v = 0 at i = 0, u = 0 at k = 0)
                    out.append((np.sqrt(lam[m]), "membrane", i, k, amp))
    out.sort(key=lambda m: m[0])
    return out[:N_MODES + n_extra]


def _shapes(modes, pts):
    """The closed-form displacement fields (P, 3, M) of ``modes`` at points ``pts`` (P, 2), m (unnormalised)."""
    a, b = PLATE[0], PLATE[1]
    x, y = pts[:, 0], pts[:, 1]
    out = np.zeros((pts.shape[0], 3, len(modes)))
    for m, (_, kind, i, k, amp) in enumerate(modes):
        al, be = i * np.pi / a, k * np.pi / b
        if kind == "bending":
            out[:, 2, m] = np.sin(al * x) * np.sin(be * y)
        else:
            out[:, 0, m] = amp[0] * np.cos(al * x) * np.sin(be * y)
            out[:, 1, m] = amp[1] * np.sin(al * x) * np.cos(be * y)
    return out


def _deck(folder, name, elements=ELEMENTS, offset=None):
    return read_shell_modes(_frd(folder, name, elements, offset))


def _frd(folder, name, elements=ELEMENTS, offset=None):
    require_ccx()
    deck = folder / f"{name}.inp"
    write_plate_deck(deck, PLATE, elements, N_MODES, edges="sliding", in_plane_shear_modulus=SHEAR_MODULUS)
    if offset is not None:
        text = deck.read_text().replace("*SHELL SECTION, ELSET=PLATE, MATERIAL=PLATE",
                                        f"*SHELL SECTION, ELSET=PLATE, MATERIAL=PLATE, OFFSET={offset}")
        assert "OFFSET" in text
        deck.write_text(text)
    return run_calculix(deck)


@pytest.fixture(scope="module")
def deck_file(tmp_path_factory):
    """The model's .frd, made once (the resampled tables cached in the test's folder only)."""
    with ccx_folder(tmp_path_factory, "ccx_in_plane") as folder:
        yield _frd(folder, "in_plane")


@pytest.fixture(scope="module")
def deck(deck_file):
    """The model's modes as read and checked: (ShellModes, check_shell's dict)."""
    shell = read_shell_modes(deck_file)
    return shell, check_shell(shell, *PLATE[:3], *PLATE[3:])


@requires_ccx
def test_membrane_and_bending_frequencies_match_their_closed_forms(deck):
    shell, _ = deck
    modes = _closed_form()
    assert modes[N_MODES][0] > modes[N_MODES - 1][0] * (1.0 + 10 * BENDING_RTOL)    # no pair split at the cut
    assert [m[1] for m in modes[:N_MODES]].count("membrane") == 4
    for got, (omega, kind, i, k, _) in zip(shell.frequencies, modes):
        rtol = BENDING_RTOL if kind == "bending" else MEMBRANE_RTOL
        assert got == pytest.approx(omega, rel=rtol), (kind, i, k)


@requires_ccx
def test_in_plane_shares_are_one_for_membrane_modes_and_zero_for_bending_at_the_mid_surface(deck):
    shell, info = deck
    a, b = PLATE[0], PLATE[1]
    d = 0.0                                              # OUTPUT=2D: the mid-surface
    want = []
    for _, kind, i, k, _ in _closed_form()[:N_MODES]:
        k2 = (i * np.pi / a) ** 2 + (k * np.pi / b) ** 2
        want.append(1.0 if kind == "membrane" else d**2 * k2 / (1.0 + d**2 * k2))
    np.testing.assert_allclose(info["in_plane"], want, atol=IN_PLANE_SHARE_TOLERANCE)
    assert np.abs(info["gram"] - np.eye(N_MODES)).max() < IN_PLANE_SHARE_TOLERANCE


@requires_ccx
def test_modes_span_the_closed_form_shapes_the_sliding_edges_allow(deck):
    shell, info = deck
    rho_h = PLATE[3] * PLATE[2]
    C, norms = np.zeros((N_MODES, N_MODES)), np.zeros(N_MODES)
    for kind, conn, N, pts, w in info["field"].gauss_points():
        U = np.einsum("qk,ekcm->eqcm", N, shell.modes[conn]).reshape(-1, 3, N_MODES)
        phi = _shapes(_closed_form()[:N_MODES], pts)
        C += np.einsum("q,qcj,qcm->jm", rho_h * w, phi, U)
        norms += np.einsum("q,qcj->j", rho_h * w, phi**2)
    C /= np.sqrt(norms)[:, None]
    assert np.abs(C @ C.T - np.eye(N_MODES)).max() < SHAPE_TOLERANCE
    edge_x = np.isclose(shell.nodes[:, 0], 0.0) | np.isclose(shell.nodes[:, 0], PLATE[0])
    edge_y = np.isclose(shell.nodes[:, 1], 0.0) | np.isclose(shell.nodes[:, 1], PLATE[1])
    assert np.all(shell.modes[edge_x | edge_y, 2] == 0.0)                    # w held
    assert np.all(shell.modes[edge_x, 1] == 0.0) and np.all(shell.modes[edge_y, 0] == 0.0)  # along the edge
    assert np.abs(shell.modes[edge_x, 0]).max() > 0.1 * np.abs(shell.modes[:, 0]).max()     # across it free


@requires_ccx
def test_calculix_writes_the_mid_surface_whatever_the_shell_offset(tmp_path):
    """``OFFSET=0.5`` expands the shell below its nodes (they are its top face), yet OUTPUT=2D averages
    the expanded nodes: the modes written are those of the deck without offset, bending with u_xy = 0."""
    plain = _deck(tmp_path, "plain", elements=(8, 8))
    top = _deck(tmp_path, "top", elements=(8, 8), offset=0.5)
    np.testing.assert_allclose(top.frequencies, plain.frequencies, rtol=SAME_MODES)
    info = check_shell(top, *PLATE[:3], *PLATE[3:])
    bending = [m[1] == "bending" for m in _closed_form()[:N_MODES]]
    assert np.all(info["in_plane"][bending] < IN_PLANE_SHARE_TOLERANCE)


@pytest.mark.parametrize("kw, name", [({"edges": "free"}, "edges"), ({"in_plane_shear_modulus": 0.0},
                                                                      "in_plane_shear_modulus")])
def test_the_deck_writer_names_a_bad_option(tmp_path, kw, name):
    with pytest.raises(InputError) as err:
        write_plate_deck(tmp_path / "plate.inp", PLATE, ELEMENTS, N_MODES, **kw)
    assert name in str(err.value)


# ---------------------------------------------------------------------------- the paper's cart on this deck
#: The paper scene's horizon on the deck, s, and the reference: DOP853 at this tol on the hinge chain.
DECK_T_END, DECK_REFERENCE_TOL = 5.0, 1e-11
#: Largest |X|, |Y|, |Z|, |w_mid| difference (m) of the compiled trig step at dt = 0.01 s from the reference:
#: the step's O(dt^2) error on X (8.3e-6 m measured; the membrane modes' 25-50 rad/s make it 400 times the
#: paper plate's at the same step) with a margin of 2.5.
DECK_TRIG_AGREEMENT = 2e-5
#: The order the step must show between dt = 0.02 and 0.01 s (2 in theory): the errors' ratio >= 2^ORDER_LOW.
ORDER_LOW = 1.8
#: The membrane modes are driven (the rails' lateral reactions on the moving face): their amplitude
#: exceeds this, sqrt(kg) m (1.8e-4 measured over 5 s; 0 on a transverse import).
MEMBRANE_DRIVEN = 1e-5
#: Relative energy drift of the trig run at dt = 0.01 s (5.5e-10 measured; bounded: the step is symmetric).
DECK_ENERGY_DRIFT = 1e-8
#: auto's target on the deck, m: planned by the paper plate's calibration scaled to the deck's fundamental.
DECK_ACCURACY = 1e-6


def _deck_scene(path, **extra):
    return load_scene("paper", {"plate.basis": "file", "plate.mode_file": str(path), "plate.thickness": PLATE[2],
                                "plate.modes": N_MODES, **extra})


def _worst(traj, ref):
    return max(float(np.abs(traj[c] - ref[c]).max()) for c in ("X", "Y", "Z", "w_mid"))


@requires_ccx
def test_the_paper_cart_on_the_membrane_deck_runs_the_compiled_step_to_the_hinge_chain(deck_file):
    """All three components through the import (the membrane modes kept), the feet's material points on the
    moving face in the compiled step, against the general path's hinge chain; energy; auto's target."""
    model = build_model(_deck_scene(deck_file))
    assert model.basis.in_plane
    ref = run(model, t_end=DECK_T_END, method="dop853", tol=DECK_REFERENCE_TOL)
    errors = []
    for dt in (0.02, 0.01):
        tr = run(model, t_end=DECK_T_END, method="trig", dt=dt, formulation="inertial", stabilization="none")
        assert tr.finished, tr.status
        errors.append(_worst(tr, ref))
    assert errors[1] <= DECK_TRIG_AGREEMENT and errors[0] / errors[1] >= 2.0**ORDER_LOW, errors
    membrane = [n for n, (_, kind, *_) in enumerate(_closed_form()[:N_MODES]) if kind == "membrane"]
    assert max(np.abs(tr[f"eta{n + 1}"]).max() for n in membrane) >= MEMBRANE_DRIVEN
    assert np.abs(tr["energy"] / tr["energy"][0] - 1.0).max() <= DECK_ENERGY_DRIFT
    planned = run(build_model(_deck_scene(deck_file, **{"solver.accuracy": DECK_ACCURACY})), t_end=DECK_T_END)
    assert planned.method.startswith("trig") and "the body's lowest mode" in planned.header["method"]
    assert _worst(planned, ref) <= DECK_ACCURACY
