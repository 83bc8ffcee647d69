"""The web UI in front of a class, in a real browser (Debian's chromium through playwright), read from what the
page shows: the DOM (labels, button texts, dropdown values, the status) and the three.js scene (the ghost cart).

* the Method dropdowns show auto's pick, behind the Advanced fold, which starts closed;
* one play button that says what a press does; a PNG export beside the HTML and CSV ones; a cart close-up;
* the moving-load preset shows its speed and no PD gains, and its crossing ends with "crossing done";
* the failing method's preset draws a translucent reference cart beside the failing one.
"""
from __future__ import annotations

import pytest

from tricontact.app.gui import ADVANCED_FOLDER, METHOD_LABEL, PAUSE_TEXT, PLAY_TEXT, SPEED_LABEL

from .browser import launch, open_page, require_browser
from .conftest import wait_until

pytestmark = pytest.mark.browser

#: Plate grid of this test (vertices per side): small, the panel is what is read.
GRID = 15
#: Seconds a step in the page may take on a loaded 2-core machine (software rendering); no pace is read.
BROWSER_WAIT = 90.0
#: The moving-load crossing's speed here, m/s: its 20 m in 2 s.
FAST_CROSSING = 10.0

GHOST = """() => { const m = window.__viserMutable; if (!m || !m.scene) return null; const out = [];
  m.scene.traverse(o => { if (o.isMesh && o.material && o.material.transparent && o.material.opacity < 0.5
                               && o.visible) { let p = o, shown = true; while (p) { shown = shown && p.visible;
                               p = p.parent; } if (shown) out.push(o.material.opacity); } });
  return out; }"""


#: The drawn plate's corners (its mesh of GRID x GRID vertices, in the world) projected by the client's camera:
#: pixels in the page, [[x, y], ...].
PLATE_CORNERS = """(nv) => { const m = window.__viserMutable; if (!m || !m.scene || !m.camera) return null; let o = null;
  m.scene.traverse(c => { if (!o && c.isMesh && c.geometry?.attributes?.position?.count === nv) o = c; });
  if (!o) return null; o.geometry.computeBoundingBox(); const b = o.geometry.boundingBox;
  const r = document.querySelector('canvas').getBoundingClientRect(); const out = [];
  for (const x of [b.min.x, b.max.x]) for (const y of [b.min.y, b.max.y]) {
    const v = new o.position.constructor(x, y, 0.5 * (b.min.z + b.max.z)).applyMatrix4(o.matrixWorld).project(m.camera);
    out.push([r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height]); }
  return out; }"""
#: Share of the page's width left of the control panel that the overview's plate spans at least: a picture a
#: room can read (the plate used to sit in about a third of the page, partly behind the panel).
OVERVIEW_SHARE = 0.6


def _text(page) -> str:
    return page.evaluate("() => document.body.innerText")


def test_the_room_view(paper_scene, tmp_path):
    require_browser()
    from playwright.sync_api import sync_playwright

    from tricontact.app.cli import web_ui_scene
    from tricontact.app.server import create_app

    app = create_app(web_ui_scene(paper_scene), port=0, grid=GRID, time_scale=10.0)
    g = app.gui
    try:
        with sync_playwright() as p:
            browser = launch(p)
            ctx, page, errors = open_page(browser, app.url)
            page.set_default_timeout(BROWSER_WAIT * 1000)
            try:
                # the overview frames the whole plate, large, left of the control panel
                corners = page.evaluate(PLATE_CORNERS, GRID * GRID)
                panel = page.get_by_role("button", name=PAUSE_TEXT, exact=True).bounding_box()["x"]
                xs, ys = [c[0] for c in corners], [c[1] for c in corners]
                height = page.viewport_size["height"]
                assert 0 < min(xs) and max(xs) < panel and 0 < min(ys) and max(ys) < height, (corners, panel)
                assert max(xs) - min(xs) >= OVERVIEW_SHARE * panel, (corners, panel)
                # the jargon is folded away; opened, the integrator reads auto's pick
                assert page.get_by_role("combobox", name=METHOD_LABEL, exact=True).count() == 0
                page.get_by_text(ADVANCED_FOLDER, exact=True).first.click()
                method = page.get_by_role("combobox", name=METHOD_LABEL, exact=True)
                snap = app.runner.latest()
                wait_until(lambda: method.input_value().startswith(f"auto → {snap.method}, dt "), timeout=BROWSER_WAIT,
                           what="auto's pick in the Integrator dropdown")
                # one play button that says what a press does
                page.get_by_role("button", name=PAUSE_TEXT, exact=True).click()
                page.get_by_role("button", name=PLAY_TEXT, exact=True).wait_for()
                wait_until(lambda: not app.runner.latest().playing, what="paused")
                page.get_by_role("button", name=PLAY_TEXT, exact=True).click()
                page.get_by_role("button", name=PAUSE_TEXT, exact=True).wait_for()
                assert page.get_by_role("radio", name="Cart close-up").count() + \
                    page.get_by_role("button", name="Cart close-up").count() >= 1
                with page.expect_download(timeout=BROWSER_WAIT * 1000) as download:
                    page.get_by_role("button", name="Export plot (PNG)").click()
                saved = tmp_path / "plot.png"
                download.value.save_as(saved)
                assert saved.read_bytes()[:4] == b"\x89PNG"
                # the moving load: its speed, no PD gains; the crossing ends cleanly
                g.preset.value = "moving-load"
                page.wait_for_function(f"() => document.body.innerText.includes({SPEED_LABEL!r})")
                assert "kp (N/m)" not in _text(page) and "Top speed" not in _text(page)
                g.time_scale.value = "10x"
                g.speed.value = FAST_CROSSING
                page.wait_for_function("() => document.body.innerText.includes('crossing done')")
                assert "press Reset" not in _text(page) and "left the plate" not in _text(page)
                # the failing method beside its stabilised reference: a translucent cart in the 3D scene
                g.preset.value = "paper-unstabilised"
                page.wait_for_function(f"() => {{ const o = ({GHOST})(); return o && o.length > 0; }}")
                page.wait_for_function("() => document.body.innerText.includes('translucent cart')")
                assert not errors, errors
            finally:
                ctx.close()
                browser.close()
    finally:
        app.close()
