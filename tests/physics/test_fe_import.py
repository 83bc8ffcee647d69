"""Modal models from finite-element tools: CalculiX .frd and the neutral meshio format on the nodal grid.

The models are made here by CalculiX (``ccx``), from decks that
:func:`tricontact.sim.bodies.mesh_files.write_plate_deck` writes; without ``ccx`` these tests skip,
unless ``TRICONTACT_REQUIRE_CCX`` is set (CI sets it and installs CalculiX), when they fail.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from tricontact.sim import SceneError, build_model, load_scene, run
from tricontact.sim.bodies.basis import SimplySupportedPlate, select_plate_modes
from tricontact.sim.bodies.fe_plate import canonical_modes
from tricontact.sim.bodies.mesh_files import (ShellModes, read_frd, read_shell_modes, run_calculix, write_neutral,
                                             write_plate_deck)
from tricontact.sim.bodies.mesh_modes import CANONICAL_RTOL, MeshField, load_mesh_modes, shell_shape

from ..ccx import ccx_folder, require_ccx, requires_ccx

#: The paper's plate: a, b, h, mu, E, nu (sim/scenes/paper.toml).
PAPER = (25.0, 25.0, 0.01, 2770.0, 6.9e10, 0.3)
#: The issue's bound on X and w_mid over 20 s, the paper scene on 16 x 16 S8R shells against the analytic plate
#: with E scaled to the file's Omega_11, m.
S8R_AGREEMENT = 1e-3
#: The same on a mesh of S6 triangles with moved inner nodes, m.
S6_AGREEMENT = 5e-3
#: The same run from the neutral format and from the .frd it was written from, m (the same numbers).
SAME_RUN = 1e-12
#: Largest L2 error (sqrt(int mu h (w_grid - w_FE)^2), a normalised mode has 1) of the four lowest resampled
#: modes against the element interpolation on the 16 x 16 S8R mesh.
RESAMPLE_VALUE_ERROR = 1e-3
#: Largest L2 error of those modes against the analytic shapes (the FE model's own error included).
ANALYTIC_SHAPE_ERROR = 1e-2
#: Relative agreement of the frequencies read with the .dat's 7-digit eigenvalue table.
DAT_DIGITS = 1e-6

def _ccx(folder: Path, name: str, elements, n_modes, kind="S8R", jitter=0.0) -> Path:
    require_ccx()
    write_plate_deck(folder / f"{name}.inp", PAPER, elements, n_modes, kind=kind, jitter=jitter)
    return run_calculix(folder / f"{name}.inp")


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """The .frd files made once: small (4 x 4 S8R), paper (16 x 16 S8R), triangles (S6, inner nodes moved)."""
    with ccx_folder(tmp_path_factory, "ccx") as folder:
        yield {"small": _ccx(folder, "small", (4, 4), 6), "paper": _ccx(folder, "paper", (16, 16), 8),
               "s6": _ccx(folder, "s6", (16, 16), 8, kind="S6", jitter=0.15), "folder": folder}


def _scene(path, **extra):
    return load_scene("paper", {"plate.basis": "file", "plate.mode_file": str(path), **extra})


def _against_analytic(model, t_end=20.0):
    """Max |dX|, |dw_mid| of the model's paper run against the analytic plate with E scaled to its Omega_11."""
    a, b = PAPER[0], PAPER[1]
    omega11 = SimplySupportedPlate(*PAPER, [(1, 1)]).frequencies[0]
    E = PAPER[4] * (model.basis.frequencies[0] / omega11) ** 2
    ref = run(build_model(load_scene("paper", {"plate.youngs_modulus": E})), t_end=t_end, dt_out=0.5)
    got = run(model, t_end=t_end, dt_out=0.5)
    assert got.finished, got.status
    assert (a, b) == (25.0, 25.0)
    return np.abs(got["X"] - ref["X"]).max(), np.abs(got["w_mid"] - ref["w_mid"]).max()


def test_shape_functions_are_a_partition_of_unity_with_the_right_gradients():
    rng = np.random.default_rng(1)
    for kind, k in (("tri3", 3), ("tri6", 6), ("quad4", 4), ("quad8", 8)):
        r = rng.uniform(0.05, 0.4, (7, 2)) if kind.startswith("tri") else rng.uniform(-0.9, 0.9, (7, 2))
        N, dN = shell_shape(kind, r)
        assert N.shape == (7, k) and dN.shape == (7, 2, k)
        np.testing.assert_allclose(N.sum(axis=1), 1.0, atol=1e-14)
        for a in range(2):
            e = np.zeros(2)
            e[a] = 1e-6
            fd = (shell_shape(kind, r + e)[0] - shell_shape(kind, r - e)[0]) / 2e-6
            np.testing.assert_allclose(dN[:, a], fd, atol=1e-8)


@requires_ccx
def test_the_frd_reader_takes_what_ccx_wrote(models):
    shell = read_frd(models["small"])
    assert shell.nodes.shape == (65, 3) and [(k, c.shape) for k, c in shell.blocks] == [("quad8", (16, 8))]
    assert shell.modes.shape == (65, 3, 6)
    dat = (models["small"].with_suffix(".dat")).read_text().splitlines()
    at = next(i for i, s in enumerate(dat) if "E I G E N V A L U E" in s) + 6
    omega = np.array([float(s.split()[2]) for s in dat[at:at + 6]])
    np.testing.assert_allclose(shell.frequencies, omega, rtol=DAT_DIGITS)
    edge = np.isclose(shell.nodes[:, 0], 0.0) | np.isclose(shell.nodes[:, 1], 25.0)
    assert np.all(shell.modes[edge] == 0.0)                  # the deck's supports


@requires_ccx
def test_paper_scene_on_16x16_s8r_tracks_the_analytic_plate(models):
    model = build_model(_scene(models["paper"]))
    shell = read_frd(models["paper"])
    np.testing.assert_array_equal(model.basis.frequencies, shell.frequencies[:4])   # the file's frequencies
    dx, dw = _against_analytic(model)
    print(f"\n16x16 S8R .frd vs analytic (E scaled), 20 s: max |dX| = {dx:.3g} m, max |dw_mid| = {dw:.3g} m")
    assert dx < S8R_AGREEMENT and dw < S8R_AGREEMENT


@requires_ccx
def test_paper_scene_on_moved_s6_triangles_tracks_the_analytic_plate(models):
    shell = read_frd(models["s6"])
    assert shell.blocks[0][0] == "tri6"
    corners = shell.nodes[np.unique(shell.blocks[0][1][:, :3])]
    inner = corners[(corners[:, :2] > 0.1).all(axis=1) & (corners[:, :2] < 24.9).all(axis=1)]
    off = np.abs(inner[:, :2] / (25.0 / 16) - np.round(inner[:, :2] / (25.0 / 16))).max()
    assert off > 0.05                                        # the inner nodes are off the lattice
    dx, dw = _against_analytic(build_model(_scene(models["s6"])))
    print(f"\n16x16 S6 (moved) .frd vs analytic (E scaled), 20 s: max |dX| = {dx:.3g} m, max |dw_mid| = {dw:.3g} m")
    assert dx < S6_AGREEMENT and dw < S6_AGREEMENT


@requires_ccx
@pytest.mark.parametrize("suffix", [".vtu", ".xdmf"])
def test_the_neutral_format_runs_as_the_frd_it_came_from(models, tmp_path, suffix):
    shell = read_frd(models["paper"])
    path = tmp_path / f"paper{suffix}"
    write_neutral(path, shell)
    back = read_shell_modes(path)
    np.testing.assert_array_equal(back.modes, shell.modes)
    np.testing.assert_array_equal(back.frequencies, shell.frequencies)
    a = run(build_model(_scene(models["paper"])), t_end=5.0, dt_out=0.5)
    b = run(build_model(_scene(path)), t_end=5.0, dt_out=0.5)
    assert np.abs(a.data - b.data).max() <= SAME_RUN


@requires_ccx
def test_resampling_error_and_the_cache(models, tmp_path, monkeypatch):
    kw = dict(cache=True)
    monkeypatch.setenv("TRICONTACT_CACHE_DIR", str(tmp_path / "cache"))
    first = load_mesh_modes(models["paper"], *PAPER, **kw)
    again = load_mesh_modes(models["paper"], *PAPER, **kw)
    assert not first.import_report["cached"] and again.import_report["cached"]
    np.testing.assert_array_equal(first.mode_dofs, again.mode_dofs)
    rep = first.import_report
    assert rep["value_error"][:4].max() < RESAMPLE_VALUE_ERROR
    # against the analytic shapes, after the canonical signs and pair rotation
    canon = canonical_modes(first, 4, rtol=CANONICAL_RTOL)
    ref = SimplySupportedPlate(*PAPER, select_plate_modes(4, 25.0, 25.0))
    g = np.linspace(0.0, 25.0, 41)
    x, y = (v.ravel() for v in np.meshgrid(g, g))
    dw = canon.evaluate(x, y).u[:, 2] - ref.evaluate(x, y).u[:, 2]
    err = np.sqrt((dw**2).mean(axis=0) * 25.0 * 25.0 * PAPER[2] * PAPER[3])
    assert err.max() < ANALYTIC_SHAPE_ERROR, err


def _edit(src: Path, dst: Path, old: str, new: str, count=1) -> Path:
    text = src.read_text()
    assert old in text
    dst.write_text(text.replace(old, new, count))
    return dst


def _neutral(tmp_path, shell, name="m.vtu", **changes):
    fields = dict(nodes=shell.nodes.copy(), blocks=shell.blocks, modes=shell.modes.copy(),
                  frequencies=shell.frequencies.copy(), source="x")
    fields.update(changes)
    path = tmp_path / name
    write_neutral(path, ShellModes(**fields))
    return path


@requires_ccx
def test_bad_files_are_refused_in_one_line_naming_the_file(models, tmp_path):
    small = models["small"]
    shell, paper = read_frd(small), read_frd(models["paper"])
    text = small.read_text()
    rot = np.array([[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    bumpy = shell.nodes.copy()
    bumpy[10, 2] = 0.05
    cases = [
        (_edit(small, tmp_path / "static.frd", "    2    1MODAL", "    0    1STATIC"), "not a modal one"),
        (tmp_path / "nomodes.frd", "holds no modes"),
        (_edit(small, tmp_path / "beam.frd", "   10    0    1", "   12    0    1"), "be3 (B32)"),
        (_edit(small, tmp_path / "nan.frd", " 0.00000E+00 0.00000E+00 0.00000E+00\n -1         2",
               " 0.00000E+00 0.00000E+00         NaN\n -1         2"), "non-finite"),
        (_neutral(tmp_path, shell, "heavy.vtu", modes=shell.modes * 1.1), "modal masses are 1.2"),
        (_neutral(tmp_path, shell, "wrong.vtu", modes=shell.modes * np.linspace(1, 1.2, 6)), "not mass-normalised"),
        (_neutral(tmp_path, paper, "hz.vtu", frequencies=paper.frequencies / (2 * np.pi)), "unit mismatch"),
        (_neutral(tmp_path, paper, "rad.vtu", frequencies=paper.frequencies * (2 * np.pi)), "unit mismatch"),
        (_neutral(tmp_path, shell, "mm.vtu", nodes=shell.nodes * 1000.0), "in mm?"),
        (_neutral(tmp_path, shell, "tilted.vtu", nodes=shell.nodes @ rot.T), "tilted"),
        (_neutral(tmp_path, shell, "bumpy.vtu", nodes=bumpy), "is not plane"),
        (_neutral(tmp_path, shell, "hole.vtu", blocks=(("quad8", shell.blocks[0][1][1:]),)), "not cover the plate"),
    ]
    (tmp_path / "nomodes.frd").write_text(text[:text.index("    1PSTEP")] + "9999\n")
    three_d = tmp_path / "solid.inp"
    write_plate_deck(three_d, PAPER, (2, 2), 2)
    _edit(three_d, three_d, "*NODE FILE, OUTPUT=2D", "*NODE FILE")
    cases.append((run_calculix(three_d), "OUTPUT=2D"))
    cases.append((small, "not the scene's plate"))          # against a wider plate, below
    for path, words in cases:
        over = {"plate.length_x": 30.0} if words == "not the scene's plate" else {}
        with pytest.raises(SceneError) as info, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            build_model(_scene(path, **over))
        msg = str(info.value)
        assert info.value.parameter == "plate.mode_file" and str(path) in msg and "\n" not in msg, msg
        assert words in msg, (path.name, msg)


def test_a_mode_file_of_another_kind_is_refused_by_its_suffix():
    with pytest.raises(SceneError, match=r"plate\.mode_file.*\.npz, \.frd, \.vtu, \.xdmf"):
        load_scene("paper", {"plate.basis": "file", "plate.mode_file": "modes.op2"})


def test_mesh_field_interpolates_a_quadratic_exactly():
    """A quad8 / tri6 mesh reproduces a quadratic w and its gradient at any point (moved nodes included)."""
    for kind, n in (("quad8", 8), ("tri6", 6)):
        xy = np.array([[0, 0], [2, 0], [2.4, 1.8], [0.4, 1.8], [1, 0], [2.2, 0.9], [1.4, 1.8], [0.2, 0.9]], float)
        if kind == "tri6":
            xy = np.array([[0, 0], [2, 0], [0.2, 1.8], [1, 0], [1.1, 0.9], [0.1, 0.9]], float)
        f = 0.3 + xy[:, 0] - 2 * xy[:, 1] + 0.5 * xy[:, 0] ** 2 + 0.25 * xy[:, 0] * xy[:, 1]
        shell = ShellModes(np.column_stack([xy, np.zeros(n)]), ((kind, np.arange(n)[None]),),
                           np.zeros((n, 3, 1)), np.ones(1), "q")
        field = MeshField(shell)
        p = np.array([[0.5, 0.4], [0.3, 0.2]])
        val, grad = field.interpolate(p, f[:, None])
        x, y = p[:, 0], p[:, 1]
        np.testing.assert_allclose(val[:, 0], 0.3 + x - 2 * y + 0.5 * x * x + 0.25 * x * y, atol=1e-12)
        np.testing.assert_allclose(grad[:, 0, 0], 1 + x + 0.25 * y, atol=1e-12)
        np.testing.assert_allclose(grad[:, 1, 0], -2 + 0.25 * x, atol=1e-12)


@requires_ccx
def test_auto_plans_the_compiled_trig_step_on_a_mesh(models):
    """The mesh body is nodal modes: auto at an accuracy target plans a compiled trigonometric step, and one
    such run holds to the general path (DOP853 on the hinge chain) as the FE plate's does."""
    from tricontact.sim.scenes.methods import plan_auto, trig_compiled

    scene = _scene(models["paper"], **{"solver.accuracy": 1e-6})
    model = build_model(scene)
    assert trig_compiled(scene)
    plan = plan_auto(scene, float(model.basis.frequencies.max()), scene.output.t_end)
    assert plan.method.startswith("trig"), plan.reason
    from tests.physics.test_fast_core import FAST_PATH_TOL, REFERENCE_TOL, TRIG, worst

    mesh = build_model(_scene(models["paper"], **{"output.dt_out": 0.5}))
    fast = run(mesh, t_end=5.0, **TRIG)
    assert fast.finished, fast.status
    assert worst(fast, run(mesh, t_end=5.0, tol=REFERENCE_TOL)) <= FAST_PATH_TOL


#: The accuracy target of the calibrated plan's test, m (the example scene's), and its horizon, s.
PLAN_TARGET, PLAN_T_END = 1e-6, 20.0


@requires_ccx
def test_auto_plans_a_mesh_body_by_its_own_calibration_and_meets_the_target(models):
    """The paper scene on 16 x 16 S8R modes at an accuracy target: auto plans by the constants measured on
    such a model (``file-4-modes`` of the calibration file, not its safety fallback), and the run at the step
    it picks stays within the target of DOP853 at tol 1e-13 on the same model."""
    from tests.physics.test_auto import REFERENCE_TOL, true_error

    model = build_model(_scene(models["paper"], **{"solver.accuracy": PLAN_TARGET}))
    traj = run(model, t_end=PLAN_T_END)
    assert traj.finished and traj.method.startswith("trig"), traj.header["method"]
    assert "calibrated on file-4-modes" in traj.header["method"]
    assert traj.predicted_error <= PLAN_TARGET
    ref = run(build_model(_scene(models["paper"])), t_end=PLAN_T_END, tol=REFERENCE_TOL)
    assert true_error(traj, ref) <= PLAN_TARGET


#: E / E_file of the stiffened file's tests: every frequency of the file's modes doubles.
STIFFNESS_FACTOR = 4.0


@requires_ccx
def test_a_files_modes_on_a_stiffer_plate(models):
    """``plate.youngs_modulus = f E_file`` (``plate.mode_file_youngs_modulus = E_file``): the file's modes keep
    their shapes and mass normalisation and every frequency is ``sqrt(f)`` times the file's (``K = E K_1`` at
    fixed mass); the run on them tracks the analytic plate at ``f`` times the E matched to the file's Omega_11
    as the unscaled run does, and the fast path holds to the general path on them."""
    from tests.physics.test_fast_core import FAST_PATH_TOL, REFERENCE_TOL, TRIG, worst

    E = PAPER[4]
    plain = build_model(_scene(models["paper"]))
    stiff_scene = _scene(models["paper"], **{"plate.youngs_modulus": STIFFNESS_FACTOR * E,
                                             "plate.mode_file_youngs_modulus": E, "output.dt_out": 0.5})
    stiff = build_model(stiff_scene)
    np.testing.assert_allclose(stiff.basis.frequencies / plain.basis.frequencies, np.sqrt(STIFFNESS_FACTOR),
                               rtol=1e-15)
    np.testing.assert_array_equal(stiff.basis.mode_dofs, plain.basis.mode_dofs)
    # without the reference the file's modes are taken as the scene's E's: unscaled
    same = build_model(_scene(models["paper"], **{"plate.youngs_modulus": STIFFNESS_FACTOR * E}))
    np.testing.assert_array_equal(same.basis.frequencies, plain.basis.frequencies)
    dx, dw = _against_analytic(stiff)
    print(f"\n16x16 S8R at E = {STIFFNESS_FACTOR:g} E_file vs analytic (E scaled), 20 s: "
          f"max |dX| = {dx:.3g} m, max |dw_mid| = {dw:.3g} m")
    assert dx < S8R_AGREEMENT and dw < S8R_AGREEMENT
    fast = run(stiff, t_end=5.0, **TRIG)
    assert fast.finished, fast.status
    assert worst(fast, run(stiff, t_end=5.0, tol=REFERENCE_TOL)) <= FAST_PATH_TOL


def test_the_mode_files_youngs_modulus_is_checked():
    with pytest.raises(SceneError, match="plate.mode_file_youngs_modulus"):
        load_scene("paper", {"plate.mode_file_youngs_modulus": -1.0})


#: The shipped preset's Omega_11 against the analytic plate's, relative: the 16 x 16 S8R model's own error
#: (1.25e-3: 0.4764103 against 0.4770051 rad/s).
PRESET_OMEGA11 = 2e-3


@requires_ccx
def test_the_shipped_preset_is_what_its_script_makes(tmp_path, monkeypatch):
    """``paper-fe-mesh`` loads by name from anywhere, its mode file found in the package; the file is what
    ``scripts/make_fe_preset.py`` makes now (the same nodes, modes and frequencies), and its modes are the
    paper's plate's: Omega_11 within :data:`PRESET_OMEGA11` of the analytic plate's."""
    import importlib.util

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TRICONTACT_CACHE_DIR", str(tmp_path / "cache"))
    scene = load_scene("paper-fe-mesh")
    shipped = Path(scene.plate.mode_file)
    assert shipped.is_file() and shipped.parent.name == "scenes"
    spec = importlib.util.spec_from_file_location("make_fe_preset", Path(__file__).resolve().parents[2]
                                                  / "scripts" / "make_fe_preset.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.main(["--out", str(tmp_path / "again.frd")]) == 0
    a, b = read_frd(shipped), read_frd(tmp_path / "again.frd")
    for name in ("nodes", "modes", "frequencies"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    model = build_model(scene)
    omega11 = SimplySupportedPlate(*PAPER, [(1, 1)]).frequencies[0]
    assert model.n_modes == 4 and abs(model.basis.frequencies[0] / omega11 - 1.0) < PRESET_OMEGA11


def test_a_mode_count_between_calibrated_ones_is_planned_by_its_neighbours():
    """A count that was not measured is planned by the nearest measured counts of the same case (the larger of
    their constants and growths, so at least either's model from 1 s on); below the smallest or above the
    largest, by the fallback."""
    from tricontact.sim.scenes.methods import calibrated_cases, calibration, trig_error_model

    for n, cases in ((8, ("file-4-modes", "file-100-modes")), (2, ()), (4, ("file-4-modes",)), (150, ())):
        scene = load_scene("paper-fe-mesh", {"plate.modes": min(n, 6)}).replace(**{"plate.modes": n})
        assert calibrated_cases(calibration()["trig4"], scene) == cases, n
    scene = load_scene("paper", {"plate.modes": 8, "plate.basis": "file", "plate.mode_file": "m.frd"})
    for method in ("trig", "trig4", "trig6"):
        C, q, source = trig_error_model(method, scene)
        for case in ("file-4-modes", "file-100-modes"):
            assert C >= calibration()[method][case] and q >= calibration()[f"{method}-growth"][case]
        assert "8 modes planned by file-4-modes and file-100-modes" in source


@requires_ccx
def test_auto_meets_its_target_on_a_mode_count_not_calibrated(models):
    """The paper scene on all 8 modes of the 16 x 16 S8R model (calibrated at 4 and 100 modes only): auto plans
    it by the two neighbouring counts, not the fallback, and the run stays within the target of DOP853 at tol
    1e-13 on the same model."""
    from tests.physics.test_auto import REFERENCE_TOL, true_error

    over = {"plate.modes": 8}
    model = build_model(_scene(models["paper"], **over, **{"solver.accuracy": PLAN_TARGET}))
    traj = run(model, t_end=PLAN_T_END)
    assert traj.finished and traj.method.startswith("trig"), traj.header["method"]
    assert "8 modes planned by file-4-modes and file-100-modes" in traj.header["method"]
    assert traj.predicted_error <= PLAN_TARGET
    ref = run(build_model(_scene(models["paper"], **over)), t_end=PLAN_T_END, tol=REFERENCE_TOL)
    err = true_error(traj, ref)
    print(f"\n8 modes of 16x16 S8R, {traj.header['method'][:20]}: error {err:.3g} m, predicted {traj.predicted_error:.3g} m")
    assert err <= PLAN_TARGET
