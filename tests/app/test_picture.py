"""One instant per drawn frame: the cart's feet sit on the drawn plate in every frame of a playing run.

Real browser (Debian's chromium through playwright), state read back from the client, not pixels.
A recorder hooked into three.js's render of the scene (``Scene.onBeforeRender``) copies, in every
drawn frame, the plate's drawn z and the cart's pad vertices as the client holds them, each through its
object's world matrix (so a cart posed by a pose message, as it once was, is measured the same way
as one whose vertices are written).  Python then puts each recorded foot on the drawn triangle mesh
of the same frame: the gap must stay within :data:`FOOT_GAP_FRACTION` of the drawn deflection range.

Before the fix (cart posed by pose messages, plate by vertex updates) the client applied the two a
frame apart and this test measured gaps of several per cent of the range at 10x exaggeration.

The truss (scene ``mt-truss``) is drawn as a truss with open faces, its rails on the rail face: there
the recorder reads the drawn rails (line segments) instead of a surface mesh, and each foot of the
Mobile Transporter must sit on its rail (A and B on rail 1, C on rail 2) less the rails' lift.
"""
from __future__ import annotations

import numpy as np
import pytest

from .browser import app_and_browser
from .browser import open_page as browser_page

pytestmark = pytest.mark.browser

#: Plate grid of the test (vertices per side).
GRID = 41
#: A foot's vertices as the cart mesh holds them against its leg coordinates, m: the packaged GLB
#: stores float32 (the transporter's -0.45 m is 1e-8 m off in float32).
MESH_TOL = 1e-6
#: The truss case: time scale of the run (the drive starts the transporter at t = 5 s), and the
#: smallest drawn rail height range it must reach (the drive bends the truss by ~1.5 um, drawn
#: ~0.15 m at the truss's 1e5 exaggeration).
TRUSS_TIME_SCALE = 10.0
TRUSS_MIN_SPAN = 0.02
#: Largest gap between a drawn foot and the drawn plate under it, as a fraction of the drawn
#: deflection range over the recording (the issue's target: 1 %).  A drawn foot is placed on the
#: exaggerated smooth surface, the plate is drawn as flat triangles between grid vertices: at
#: 41 x 41 on the paper plate that interpolation differs by < 0.1 % of the range, so any larger gap
#: is the cart and the plate drawn at different instants.
FOOT_GAP_FRACTION = 0.01
#: Animation frames to record in which anything drawn of the plate or the cart changed (the run
#: plays at the default time scale and exaggeration; headless chromium draws a few frames a second).
FRAMES = 40
#: Longest recording, ms.
RECORD_MS = 90_000

#: The feet in the drawn body's frame (the pad's vertices through the matrix ``e`` into that frame, each foot the
#: mean of its vertices ``feetIdx``): one JavaScript fragment of both recorders.
FEET_JS = """        const pv = pad.geometry.attributes.position;
        const feet = feetIdx.map(idx => { let s = [0, 0, 0];
          for (const i of idx) { const x = pv.getX(i), y = pv.getY(i), z = pv.getZ(i);
            s[0] += e[0] * x + e[4] * y + e[8] * z + e[12]; s[1] += e[1] * x + e[5] * y + e[9] * z + e[13];
            s[2] += e[2] * x + e[6] * y + e[10] * z + e[14]; }
          return s.map(v => v / idx.length); });
"""


RECORDER = """([nPlate, nPad, feetIdx, frames, timeoutMs]) => new Promise((resolve) => {
  const m = window.__viserMutable; const scene = m.scene; const out = []; const t0 = performance.now();
  let last = ""; let done = false; const previous = scene.onBeforeRender;
  function find(n) { let o = null; scene.traverse(c => { if (!o && c.isMesh && c.geometry?.attributes?.position?.count === n) o = c; }); return o; }
  function finish() { if (!done) { done = true; scene.onBeforeRender = previous; resolve(out); } }
  // three.js calls this at the start of every render of the scene: the state read here is the drawn state.
  scene.onBeforeRender = function () {
    if (done) return;
    const plate = find(nPlate), pad = find(nPad);
    if (plate && pad) {
      const pp = plate.geometry.attributes.position;
      plate.updateWorldMatrix(true, false); pad.updateWorldMatrix(true, false);
      const toPlate = plate.matrixWorld.clone().invert().multiply(pad.matrixWorld);
      const key = pp.version + ":" + pad.geometry.attributes.position.version + ":" + toPlate.elements.join(",");
      if (key !== last) {           // a frame in which anything drawn of the plate or the cart changed
        last = key;
        const e = toPlate.elements;
/*FEET*/        const z = new Array(nPlate); for (let i = 0; i < nPlate; i++) z[i] = pp.getZ(i);
        out.push({feet, z});
      }
    }
    if (out.length >= frames || performance.now() - t0 > timeoutMs) finish();
  };
  setTimeout(finish, timeoutMs + 1000);
})""".replace("/*FEET*/", FEET_JS)


RAIL_RECORDER = """([padName, nPad, feetIdx, frames, timeoutMs]) => new Promise((resolve) => {
  const m = window.__viserMutable; const scene = m.scene; const out = []; const t0 = performance.now();
  let last = ""; let done = false; const previous = scene.onBeforeRender;
  // The pad mesh by its node's name (other meshes may have its vertex count: the transporter's shoes have 24).
  function find(n) { const node = m.nodeRefFromName[padName]; let o = null;
    if (node) node.traverse(c => { if (!o && c.isMesh && c.geometry?.attributes?.position?.count === n) o = c; }); return o; }
  function finish() { if (!done) { done = true; scene.onBeforeRender = previous; resolve(out); } }
  // As RECORDER, with the drawn rails in place of the plate: viser's line segments node is a group over a
  // LineSegments2 whose geometry is made anew for each update, its segment ends in instanceStart / instanceEnd.
  scene.onBeforeRender = function () {
    if (done) return;
    const node = m.nodeRefFromName["/rails"]; let rails = null; const pad = find(nPad);
    if (node) node.traverse(c => { if (!rails && c.geometry?.attributes?.instanceStart) rails = c; });
    if (rails && rails.geometry?.attributes?.instanceStart && pad) {
      const a = rails.geometry.attributes.instanceStart, b = rails.geometry.attributes.instanceEnd;
      rails.updateWorldMatrix(true, false); pad.updateWorldMatrix(true, false);
      const toRails = rails.matrixWorld.clone().invert().multiply(pad.matrixWorld);
      const key = rails.geometry.uuid + ":" + pad.geometry.attributes.position.version + ":" + toRails.elements.join(",");
      if (key !== last) {           // a frame in which anything drawn of the rails or the cart changed
        last = key;
        const e = toRails.elements;
/*FEET*/        const segs = []; for (let i = 0; i < a.count; i++)
          segs.push([[a.getX(i), a.getY(i), a.getZ(i)], [b.getX(i), b.getY(i), b.getZ(i)]]);
        out.push({feet, rails: segs});
      }
    }
    if (out.length >= frames || performance.now() - t0 > timeoutMs) finish();
  };
  setTimeout(finish, timeoutMs + 1000);
})""".replace("/*FEET*/", FEET_JS)


def pad_feet(app) -> tuple[int, list[list[int]]]:
    """The pad mesh's vertex count and, per foot A, B, C, its underside vertices (their mean is the foot).

    The paper cart's pads and the transporter's contact shoes share the pad colour."""
    from tricontact.assets.make_cart import PAD_COLOUR

    writer = app.scene_writer
    pad = next(p for p in writer._cart if p.colour == tuple(PAD_COLOUR[:3]))
    cart = app.runner.latest().model.scene.cart
    idx = []
    for foot in (cart.leg_a, cart.leg_b, cart.leg_c):
        d = pad.vertices - np.asarray(foot)
        near = np.flatnonzero((np.abs(d[:, 2]) < MESH_TOL) & (np.hypot(d[:, 0], d[:, 1]) < 1.0))
        assert near.size >= 3 and np.allclose(pad.vertices[near].mean(axis=0), foot, atol=MESH_TOL)
        idx.append(near.tolist())
    return len(pad.vertices), idx


def pad_node_name(app) -> str:
    """The scene node name of the pad mesh (``/cart/part<k>``, :class:`tricontact.app.painter.ScenePainter`)."""
    from tricontact.assets.make_cart import PAD_COLOUR

    k = next(k for k, p in enumerate(app.scene_writer._cart) if p.colour == tuple(PAD_COLOUR[:3]))
    return f"/cart/part{k}"


def plate_z_at(z: np.ndarray, xs: np.ndarray, ys: np.ndarray, x: float, y: float) -> float:
    """z of the drawn triangle mesh (:func:`tricontact.app.plate_view.grid_faces`) at (x, y), m."""
    ny = len(ys)
    i = int(np.clip(np.searchsorted(xs, x) - 1, 0, len(xs) - 2))
    k = int(np.clip(np.searchsorted(ys, y) - 1, 0, ny - 2))
    fx, fy = (x - xs[i]) / (xs[i + 1] - xs[i]), (y - ys[k]) / (ys[k + 1] - ys[k])
    z00, z10, z01, z11 = z[i * ny + k], z[(i + 1) * ny + k], z[i * ny + k + 1], z[(i + 1) * ny + k + 1]
    if fy <= fx:                                  # triangle (v00, v10, v11)
        return z00 + fx * (z10 - z00) + fy * (z11 - z10)
    return z00 + fy * (z01 - z00) + fx * (z11 - z01)   # triangle (v00, v11, v01)


def test_feet_sit_on_the_drawn_plate_in_every_frame_of_a_playing_run(paper_scene):
    with app_and_browser(paper_scene, grid=GRID) as (app, browser):
        ctx, page, errors = browser_page(browser, app.url)
        try:
            n_pad, feet_idx = pad_feet(app)
            grid = app.scene_writer._grid
            frames = page.evaluate(RECORDER, [GRID * GRID, n_pad, feet_idx, FRAMES, RECORD_MS])
            assert not errors, errors
        finally:
            ctx.close()
        assert app.runner.latest().playing and app.runner.latest().t > 1.0
    assert len(frames) >= FRAMES // 2, f"only {len(frames)} frames with a changed plate or cart were drawn"
    zs = np.array([f["z"] for f in frames])
    span = float(zs.max() - zs.min())
    assert span > 0.1, span                         # the plate visibly deflects at 10x (m)
    gaps = np.array([[foot[2] - plate_z_at(np.asarray(f["z"]), grid.xs, grid.ys, foot[0], foot[1])
                      for foot in f["feet"]] for f in frames])
    worst = float(np.abs(gaps).max())
    print(f"{len(frames)} frames, drawn deflection range {span:.3f} m, worst foot gap {worst:.2e} m "
          f"({worst / span:.2%} of the range)")
    assert worst <= FOOT_GAP_FRACTION * span, (worst, span, np.abs(gaps).max(axis=1))


def rail_z_at(rail: np.ndarray, x: float) -> float:
    """z of a drawn rail (its segments (n, 2, 3) in order along x) at drawn x, m: linear along the segment."""
    ends = np.concatenate([rail[:, 0], rail[-1:, 1]])
    return float(np.interp(x, ends[:, 0], ends[:, 2]))


def test_feet_sit_on_the_drawn_rails_of_the_truss_in_every_frame_of_a_playing_run():
    from tricontact.app.plate_view import RAIL_LIFT
    from tricontact.sim import load_scene

    with app_and_browser(load_scene("mt-truss"), grid=GRID, time_scale=TRUSS_TIME_SCALE) as (app, browser):
        ctx, page, errors = browser_page(browser, app.url)
        try:
            n_pad, feet_idx = pad_feet(app)
            nx = len(app.scene_writer._grid.xs)
            frames = page.evaluate(RAIL_RECORDER, [pad_node_name(app), n_pad, feet_idx, FRAMES, RECORD_MS])
            assert not errors, errors
        finally:
            ctx.close()
        assert app.runner.latest().playing and app.runner.latest().t > 5.0     # the drive has started
    assert len(frames) >= FRAMES // 2, f"only {len(frames)} frames with changed rails or cart were drawn"
    rails = [np.asarray(f["rails"]) for f in frames]
    assert all(r.shape == (2 * (nx - 1), 2, 3) for r in rails)
    span = float(max(r[:, :, 2].max() for r in rails) - min(r[:, :, 2].min() for r in rails))
    assert span > TRUSS_MIN_SPAN, span                           # the truss visibly bends at its exaggeration
    gaps = np.array([[foot[2] - (rail_z_at(r[(nx - 1) * rail:(nx - 1) * (rail + 1)], foot[0]) - RAIL_LIFT)
                      for foot, rail in zip(f["feet"], (0, 0, 1))] for f, r in zip(frames, rails)])
    worst = float(np.abs(gaps).max())
    print(f"{len(frames)} frames, drawn rail height range {span:.3f} m, worst foot gap {worst:.2e} m "
          f"({worst / span:.2%} of the range)")
    assert worst <= FOOT_GAP_FRACTION * span, (worst, span, np.abs(gaps).max(axis=1))
