"""A plate whose modes come from a finite-element tool is drawn as that tool's own mesh, and moves with its modes.

The example's CalculiX model (``examples/fe_plate_calculix/plate.frd``: 16 x 16 S8R shells) is the body:

* without a browser: the drawn surface has the file's nodes and its elements split into linear triangles
  (six per S8R, through its mid-side nodes), which tile the plate exactly once; the drawn nodes are deflected
  by the modes the simulation evaluates there; its lines are the elements' edges;
* in a real browser (Debian's chromium): the three.js scene holds a mesh with the file's node count and
  triangle count, and its vertex heights change as the run plays, each frame a combination of the modes
  at the nodes (what the server's mesh handle holds).
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from tricontact.sim import build_model, load_scene
from tricontact.sim.bodies.mesh_files import LINEAR_SPLIT, read_shell_modes, run_calculix

from ..ccx import require_ccx
from .conftest import wait_until

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "fe_plate_calculix"
#: Plate grid of the app here (vertices per side): the grid only carries lines and rails; the mesh is the file's.
GRID = 15
#: Seconds a step in the page may take on a loaded 2-core machine (software rendering); no pace is read.
BROWSER_WAIT = 90.0
#: Relative residual of a drawn frame against the span of the modes at the nodes: float32 vertices (6e-8)
#: on heights of up to a few tenths of a metre, and the painter's rounding of what it sends.
SPAN_RESIDUAL = 1e-4

#: Error of a segment's length from the .frd's coordinates, m: 6 significant digits of up to 25 m (5e-5 m
#: each) at both ends, in x and in y.
FRD_LENGTH = 2e-4

MESH_Z = """([nv, ni]) => { const m = window.__viserMutable; if (!m || !m.scene) return null; let g = null;
  m.scene.traverse(o => { if (!g && o.isMesh && o.geometry?.attributes?.position?.count === nv
                               && o.geometry.index && o.geometry.index.count === ni) g = o.geometry; });
  if (!g) return null; const p = g.attributes.position, z = new Array(p.count);
  for (let i = 0; i < p.count; i++) z[i] = p.getZ(i);
  return {z: z, version: p.version}; }"""


@pytest.fixture
def fe_scene(tmp_path, monkeypatch):
    """The example's scene on the modes CalculiX computes from its deck, in a folder of this test's own (the
    example's plate.frd is made by examples/08_fe_plate_calculix.py, not kept in the repository)."""
    require_ccx()
    for name in ("plate.inp", "scene.toml"):
        shutil.copy(EXAMPLE / name, tmp_path / name)
    run_calculix(tmp_path / "plate.inp")
    monkeypatch.setenv("TRICONTACT_CACHE_DIR", str(tmp_path / "cache"))
    return load_scene(tmp_path / "scene.toml")       # its plate.frd found beside it


def _expected(frd: Path) -> tuple[int, int]:
    """(nodes, linear triangles) of the file, counted from its elements."""
    shell = read_shell_modes(frd)
    return len(shell.nodes), sum(len(conn) * len(LINEAR_SPLIT[kind]) for kind, conn in shell.blocks)


def test_the_drawn_surface_is_the_files_mesh(fe_scene):
    from tricontact.app.plate_view import MeshGrid, body_grid

    model = build_model(fe_scene)
    grid = body_grid(model.basis, GRID, (fe_scene.rails.rail1_y, fe_scene.rails.rail2_y))
    assert isinstance(grid, MeshGrid)
    n_nodes, n_tri = _expected(Path(fe_scene.plate.mode_file))
    assert (n_nodes, n_tri) == (833, 256 * 6)
    assert grid.surface_faces.shape == (n_tri, 3)
    eta = np.zeros(model.n_modes)
    V0 = grid.surface_vertices(eta)
    assert V0.shape == (n_nodes, 3) and not V0[:, 2].any()
    # the triangles tile the plate once: counter-clockwise, their areas sum to a b
    p = V0[grid.surface_faces]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert area.min() > 0
    assert area.sum() == pytest.approx(fe_scene.plate.length_x * fe_scene.plate.length_y, rel=1e-12)
    # each node deflected by the modes the simulation evaluates there, scaled by the exaggeration
    eta = np.arange(1.0, model.n_modes + 1.0) * -5.0
    V = grid.surface_vertices(eta, 10.0)
    w = model.basis.evaluate(V0[:, 0], V0[:, 1]).u[:, 2, :] @ eta
    np.testing.assert_allclose(V[:, 2], 10.0 * w, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(V[:, :2], V0[:, :2])
    # its lines are the elements' edges, each once, through the mid-side nodes: 2 x 16 x 17 edges of two segments
    lines = grid.grid_lines(eta, 10.0, vertices=V)
    assert lines.shape == (2 * 2 * 16 * 17, 2, 3)
    length = np.linalg.norm(lines[:, 1, :2] - lines[:, 0, :2], axis=1)
    np.testing.assert_allclose(length, fe_scene.plate.length_x / 32, rtol=0, atol=FRD_LENGTH)


#: The stiffness slider's value in the slider test, log10(E / E0): the file's frequencies times 10^0.3.
STIFFNESS_LOG = 0.6


def test_the_stiffness_slider_rescales_the_files_modes(fe_scene, make_app):
    """The slider scales plate.youngs_modulus from the preset's and pins the E the file's modes belong to at
    the preset's, so the run's modes are the file's with every frequency times sqrt(E / E0)."""
    from tricontact.app.cli import web_ui_scene

    plain = build_model(fe_scene).basis.frequencies
    app = make_app(web_ui_scene(fe_scene), grid=GRID)
    g, c = app.gui, app.controls
    wait_until(lambda: app.runner.latest().model is not None, what="first run")
    g.stiffness.value = STIFFNESS_LOG
    over = dict(c.current_spec().overrides)
    E0 = fe_scene.plate.youngs_modulus
    assert over["plate.youngs_modulus"] == pytest.approx(E0 * 10**STIFFNESS_LOG, rel=1e-12)
    assert over["plate.mode_file_youngs_modulus"] == E0
    snap = wait_until(lambda: (s := app.runner.latest()).model is not None
                      and s.model.scene.plate.youngs_modulus != E0 and s, what="the run at the new stiffness")
    assert snap.error is None
    np.testing.assert_allclose(snap.model.basis.frequencies, plain * 10 ** (STIFFNESS_LOG / 2), rtol=1e-12)


@pytest.mark.browser
def test_the_browser_draws_the_files_mesh_moving_with_its_modes(fe_scene):
    from tricontact.app.cli import web_ui_scene

    from .browser import app_and_browser, open_page

    n_nodes, n_tri = _expected(Path(fe_scene.plate.mode_file))
    with app_and_browser(web_ui_scene(fe_scene), grid=GRID, time_scale=10.0) as (app, browser):
        ctx, page, errors = open_page(browser, app.url)
        page.set_default_timeout(BROWSER_WAIT * 1000)
        try:
            page.wait_for_function(f"() => ({MESH_Z})([{n_nodes}, {3 * n_tri}]) !== null")
            first = page.evaluate(MESH_Z, [n_nodes, 3 * n_tri])
            wait_until(lambda: page.evaluate(MESH_Z, [n_nodes, 3 * n_tri])["version"] > first["version"] + 1,
                       timeout=BROWSER_WAIT, what="the mesh's vertices streamed again")
            later = page.evaluate(MESH_Z, [n_nodes, 3 * n_tri])
            assert not errors
        finally:
            ctx.close()
        grid = app.scene_writer.painter.grid
        handle = app.scene_writer.painter.nodes["plate"]
        assert len(handle.vertices) == n_nodes and len(handle.faces) == n_tri
        np.testing.assert_array_equal(np.sort(handle.faces, axis=1), np.sort(grid.surface_faces, axis=1))
    z0, z1 = np.asarray(first["z"]), np.asarray(later["z"])
    assert np.abs(z1 - z0).max() > 1e-3 * np.abs(z0).max() > 0      # the run deflects the mesh, and it moves
    table = grid.mesh_table                                           # (nodes, modes): z of each mode
    for z in (z0, z1):
        eta, *_ = np.linalg.lstsq(table, z, rcond=None)
        assert np.abs(table @ eta - z).max() <= SPAN_RESIDUAL * np.abs(z).max()
