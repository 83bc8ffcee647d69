"""Mode files whose modes move the face in its plane: all three displacement components through the import,
the resampling and the compiled trigonometric step.

The body: the paper's plate seen on a face at a depth ``d`` from its bending surface (a deck whose rails sit
above its neutral surface, as the truss's face sits above its axis): Kirchhoff kinematics move that face by
``u = (-d w_x, -d w_y, w)`` with ``w`` the simply supported modes (paper Eq. 27), each scaled to unit modal mass
over its three components, ``1 / sqrt(1 + d^2 (kx^2 + ky^2))``.  The file is written in the neutral format on
the shipped 16 x 16 S8R preset's mesh (no CalculiX needed), so its in-plane share is known in closed form,
``d^2 k^2 / (1 + d^2 k^2)``.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from tricontact.sim import build_model, load_scene, run
from tricontact.sim.bodies.basis import SimplySupportedPlate, select_plate_modes
from tricontact.sim.bodies.fe_plate import NodalPlateModes
from tricontact.sim.bodies.mesh_files import ShellModes, read_shell_modes, write_neutral
from tricontact.sim.bodies.mesh_modes import IN_PLANE_NEGLIGIBLE, load_mesh_modes
from tricontact.sim import scenes

#: The paper's plate: a, b, h, mu, E, nu (sim/scenes/paper.toml).
PAPER = (25.0, 25.0, 0.01, 2770.0, 6.9e10, 0.3)
#: The face's depth d: the rails' height above the deck's bending surface, m.
DEPTH = 0.5
#: The shipped preset's CalculiX mesh (16 x 16 S8R), whose nodes and elements the file takes.
PRESET_MESH = Path(scenes.__file__).parent / "paper-fe-mesh.frd"
#: Modes in the file.
N_MODES = 6
#: Relative agreement of the in-plane shares the import measures with the closed form: the S8R mesh's
#: quadratic interpolation of the sines integrates their squares to ~1e-4 on 16 x 16 elements.
SHARE_RTOL = 1e-3
#: L2 error of the four lowest resampled modes (all three components) against the closed-form field, a
#: normalised mode having norm 1: the S8R interpolation of the file plus the Hermite projection (the transverse
#: import's bound on the same mesh; the (3, 1) pair is resolved less well by 16 x 16 elements).
FIELD_ERROR = 1e-3
#: Largest |X| and |w_mid| difference (m) of the trigonometric step at dt = 0.05 s against DOP853 at 1e-11 over
#: 5 s on this body: the step's own O(dt^2) error (2e-8 m measured) with a margin of 5.
TRIG_AGREEMENT = 1e-7
#: The order the trigonometric step must show on this body between dt = 0.1 and 0.05 s (2 in theory; the
#: ratio of the errors must exceed 2^ORDER_LOW).
ORDER_LOW = 1.8
#: Relative energy drift of the trigonometric run at dt = 0.05 s over 20 s (1.3e-9 measured; bounded, not
#: growing: the step is symmetric).
ENERGY_DRIFT = 1e-8
#: The in-plane effect is not a rounding: the cart's X on this body differs from the transverse plate's by
#: at least this, m (d |grad w| eta ~ 5 mm).
IN_PLANE_EFFECT = 1e-3


def _reference():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return SimplySupportedPlate(*PAPER, select_plate_modes(N_MODES, PAPER[0], PAPER[1]))


def _offset_field(ref, x, y, depth):
    """The closed-form face displacement (P, 3, NM) and its scale per mode."""
    smp = ref.evaluate(x, y)
    scale = 1.0 / np.sqrt(1.0 + depth**2 * (ref.kx**2 + ref.ky**2))
    return np.stack([-depth * smp.ux[:, 2], -depth * smp.uy[:, 2], smp.u[:, 2]], axis=1) * scale, scale


@pytest.fixture(scope="module")
def offset_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("inplane")
    env = pytest.MonkeyPatch()
    env.setenv("TRICONTACT_CACHE_DIR", str(folder / "cache"))
    shell = read_shell_modes(PRESET_MESH)
    ref = _reference()
    u, _ = _offset_field(ref, shell.nodes[:, 0], shell.nodes[:, 1], DEPTH)
    path = folder / "offset.vtu"
    write_neutral(path, ShellModes(shell.nodes.copy(), shell.blocks, u, ref.frequencies.copy(), "offset"))
    yield path
    env.undo()


def _scene(path, **extra):
    return load_scene("paper", {"plate.basis": "file", "plate.mode_file": str(path), **extra})


def _trig(path, dt, **extra):
    return _scene(path, **{"solver.method": "trig", "solver.dt": dt, "solver.formulation": "inertial",
                           "solver.stabilization": "none", **extra})


def test_the_import_keeps_three_components_where_the_modes_move_the_face_in_plane(offset_file):
    basis = load_mesh_modes(offset_file, *PAPER)
    k2 = _reference().kx**2 + _reference().ky**2
    share = DEPTH**2 * k2 / (1.0 + DEPTH**2 * k2)
    assert basis.in_plane and basis.in_plane_dofs.shape == (basis.nodes.shape[0], 2, 4, N_MODES)
    np.testing.assert_allclose(basis.import_report["in_plane"], share, rtol=SHARE_RTOL)
    assert basis.import_report["value_error"][:4].max() <= FIELD_ERROR
    # Against the closed form at points off the grid's nodes, under the consistent mass's norm (3 components).
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 25, 4000), rng.uniform(0, 25, 4000)
    want, _ = _offset_field(_reference(), x, y, DEPTH)
    got = basis.evaluate(x, y).u
    mu_h = PAPER[2] * PAPER[3]
    rms = np.sqrt(mu_h * 625.0 * np.mean(np.sum((got - want) ** 2, axis=1), axis=0))
    assert rms[:4].max() <= FIELD_ERROR, rms
    # Mass-orthonormal over all three components (the constructor checks it; the transverse part alone is not).
    phi = [c.reshape(-1, N_MODES) for c in basis.components()]
    M = basis.mass_matrix()
    assert abs(phi[2].T @ (M @ phi[2]) - np.eye(N_MODES)).max() > 10 * IN_PLANE_NEGLIGIBLE
    np.testing.assert_allclose(sum(p.T @ (M @ p) for p in phi), np.eye(N_MODES), atol=1e-9)


def test_a_flat_plates_bending_modes_stay_transverse():
    basis = load_mesh_modes(PRESET_MESH, *PAPER, n_modes=4)
    assert not basis.in_plane and basis.import_report["in_plane"].max() <= IN_PLANE_NEGLIGIBLE


def test_the_npz_format_carries_the_in_plane_components(offset_file, tmp_path):
    from tricontact.sim.bodies.fe_plate import load_modes_npz, save_modes_npz
    basis = load_mesh_modes(offset_file, *PAPER)
    save_modes_npz(tmp_path / "m.npz", basis)
    back = load_modes_npz(tmp_path / "m.npz")
    assert isinstance(back, NodalPlateModes) and back.in_plane
    np.testing.assert_array_equal(back.all_dofs(), basis.all_dofs())


def test_the_compiled_step_on_in_plane_modes_converges_to_the_hinge_chain(offset_file):
    """The fast core (material points on the moving face, every row with a modal part) against the general
    path's staged hinge chain (paper Eq. 11-17 with the basis's three components), order 2."""
    ref = run(build_model(_scene(offset_file, **{"solver.method": "dop853", "solver.tol": 1e-11})),
              t_end=5.0, dt_out=0.5)
    errors = []
    for dt in (0.1, 0.05):
        model = build_model(_trig(offset_file, dt))
        assert model.basis.in_plane
        tr = run(model, t_end=5.0, dt_out=0.5)
        assert tr.finished, tr.status
        errors.append(max(np.abs(tr["X"] - ref["X"]).max(), np.abs(tr["w_mid"] - ref["w_mid"]).max()))
    assert errors[1] <= TRIG_AGREEMENT, errors
    assert errors[0] / errors[1] >= 2.0**ORDER_LOW, errors
    transverse = run(build_model(load_scene("paper", {"solver.tol": 1e-11})), t_end=5.0, dt_out=0.5)
    assert np.abs(transverse["X"] - ref["X"]).max() >= IN_PLANE_EFFECT


def test_energy_is_conserved_on_in_plane_modes(offset_file):
    tr = run(build_model(_trig(offset_file, 0.05)), t_end=20.0, dt_out=0.5)
    assert tr.finished, tr.status
    assert np.abs(tr["energy"] / tr["energy"][0] - 1.0).max() <= ENERGY_DRIFT


#: The accuracy asked of ``auto`` (m, global over the run), as the FE import's other auto tests ask.
AUTO_ACCURACY = 1e-6


def test_auto_plans_the_compiled_step_on_in_plane_modes_and_meets_its_target(offset_file):
    ref = run(build_model(_scene(offset_file, **{"solver.method": "dop853", "solver.tol": 1e-12})),
              t_end=20.0, dt_out=0.5)
    model = build_model(_scene(offset_file, **{"solver.accuracy": AUTO_ACCURACY}))
    got = run(model, t_end=20.0, dt_out=0.5)
    assert got.finished and got.method.startswith("trig"), got.header["method"]
    assert got.predicted_error <= AUTO_ACCURACY
    assert max(np.abs(got["X"] - ref["X"]).max(), np.abs(got["w_mid"] - ref["w_mid"]).max()) <= AUTO_ACCURACY


def test_the_flexible_cart_in_its_mean_axes_refuses_in_plane_modes_by_name(offset_file):
    from tricontact.sim import SceneError
    with pytest.raises(SceneError) as info:
        build_model(load_scene("paper-flexible-cart", {"plate.basis": "file", "plate.mode_file": str(offset_file)}))
    assert info.value.parameter == "plate.mode_file" and 'cart.frame = "deck"' in str(info.value)


def test_nodal_modes_with_zero_in_plane_components_are_the_transverse_ones_and_bad_ones_are_named():
    from tricontact.sim.bodies.fe_plate import FEPlate
    from tricontact.sim.core.errors import InputError
    plate = FEPlate(*PAPER, 4, elements=(4, 4))
    dofs = np.stack([np.zeros_like(plate.mode_dofs), np.zeros_like(plate.mode_dofs), plate.mode_dofs], axis=1)
    three = NodalPlateModes(plate.nodes, plate.elements, dofs, plate.frequencies, PAPER[2], PAPER[3])
    x, y = np.array([3.0, 12.5, 24.0]), np.array([4.0, 15.0, 0.5])
    assert three.in_plane
    for a, b in zip(vars(three.evaluate(x, y)).values(), vars(plate.evaluate(x, y)).values()):
        np.testing.assert_array_equal(a, b)
    for value, words in ((np.nan, "non-finite"), (1.0, "not mass-normalised")):
        bad = dofs.copy()
        bad[0, 0, 0, 0] = value
        with pytest.raises(InputError, match=words) as info:
            NodalPlateModes(plate.nodes, plate.elements, bad, plate.frequencies, PAPER[2], PAPER[3])
        assert info.value.parameter == "modes.mode_dofs"
