"""One real browser (Debian's chromium through playwright): the page loads and draws, the plate
moves, the cart-mass slider restarts the simulation, two pages see the same run.

Skipped with a printed reason where chromium or playwright is missing, unless
TRICONTACT_REQUIRE_BROWSER=1 (``.ci/run`` sets it), which makes that a failure.
Headless chromium renders in software at a few frames per second: the tests
assert state (values, vertex versions), never a frame rate.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tricontact.app.gui import ADVANCED_FOLDER

from .browser import STATUS_SHOWS_TIME, app_and_browser
from .browser import open_page as browser_page
from .conftest import wait_until

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "test-artifacts"
#: Plate grid of the browser tests (vertices per side).
GRID = 41

PLATE_Z = """(nv) => { const m = window.__viserMutable; if (!m || !m.scene) return null; let g = null;
  m.scene.traverse(o => { if (!g && o.isMesh && o.geometry?.attributes?.position?.count === nv) g = o.geometry; });
  if (!g) return null; const p = g.attributes.position; const k = Math.floor(nv / 2);
  return {z: p.getZ(k), zq: p.getZ(Math.floor(nv / 4)), version: p.version}; }"""
T_RE = re.compile(r"t = ([0-9.]+) s")
#: The truss's chords as the client draws them (viser's line-segments node: a group over a LineSegments2
#: whose geometry is made anew for each update): segment count, geometry id, the tip's drawn z, and
#: whether the node is the one first seen (stored in window.__chordsNode).
TRUSS_CHORDS = """() => { const m = window.__viserMutable; const node = m?.nodeRefFromName?.["/truss/chords"];
  if (!node) return null; let g = null; node.traverse(c => { if (!g && c.geometry?.attributes?.instanceStart) g = c.geometry; });
  if (!g) return null; if (!window.__chordsNode) window.__chordsNode = node; const a = g.attributes.instanceEnd;
  return {count: a.count, uuid: g.uuid, z: a.getZ(a.count - 1), same: window.__chordsNode === node}; }"""


@pytest.fixture(scope="module")
def browser_app(paper_scene):
    with app_and_browser(paper_scene, grid=GRID) as (app, browser):
        yield app, browser


def open_page(browser, app):
    """A page on the app, waited until the plate mesh is in the scene."""
    return browser_page(browser, app.url, ready=f"() => ({PLATE_Z})({GRID * GRID}) !== null")


def page_time(page) -> float | None:
    m = T_RE.search(page.evaluate("() => document.body.innerText"))
    return float(m.group(1)) if m else None


def slider_number_input(page, label: str):
    uuid = page.locator("label", has_text=label).first.get_attribute("for")
    root = page.locator(f'[id="{uuid}"]')
    return root.locator("xpath=..").locator("input.mantine-NumberInput-input")


def test_page_draws_the_scene_and_the_plate_moves(browser_app):
    app, browser = browser_app
    ctx, page, errors = open_page(browser, app)
    try:
        f0 = page.evaluate("() => window.__viserTestpoints.rendererInfo.render.frame")
        page.wait_for_function(f"() => window.__viserTestpoints.rendererInfo.render.frame > {f0}")
        a = page.evaluate(PLATE_Z, GRID * GRID)
        page.wait_for_function(f"() => {{ const s = ({PLATE_Z})({GRID * GRID}); "
                               f"return s && s.version > {a['version']} && s.z !== {a['z']}; }}")
        b = page.evaluate(PLATE_Z, GRID * GRID)
        assert b["z"] != a["z"]                                    # the plate's vertices changed
        page.wait_for_function("() => /t = [0-9.]+ s/.test(document.body.innerText)")
        assert page.get_by_role("button", name="Share").count() == 0
        ARTIFACTS.mkdir(exist_ok=True)
        shot = ARTIFACTS / "app-browser.png"
        page.locator("canvas").first.screenshot(path=str(shot))
        from PIL import Image

        img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
        colours = len(np.unique(img.reshape(-1, 3), axis=0))
        blue = np.mean((img[:, :, 2] > img[:, :, 0] + 40) & (img[:, :, 2] > 90))
        assert colours > 50 and blue > 0.02, (colours, blue)       # not blank: the plate is drawn
        assert not errors, errors
    finally:
        ctx.close()


def test_cart_mass_slider_restarts_the_simulation(browser_app):
    app, browser = browser_app
    ctx, page, errors = open_page(browser, app)
    try:
        wait_until(lambda: (page_time(page) or 0) > 3.0, timeout=60, what="t > 3 s in the page")
        t_before = page_time(page)
        runs = app.runner.latest().run_id
        num = slider_number_input(page, "Cart mass (kg)")
        num.fill("50")
        num.press("Enter")
        wait_until(lambda: app.runner.latest().run_id > runs and app.runner.latest().model.mass == 50.0,
                   timeout=30, what="restart with mass 50")
        wait_until(lambda: (t := page_time(page)) is not None and t < t_before
                   and "cart mass 50 kg" in page.evaluate("() => document.body.innerText"),
                   timeout=60, what="t in the page's status line to drop back, with mass 50")
        assert app.gui.mass.value == 50.0
        assert not errors, errors
    finally:
        ctx.close()


def test_two_pages_see_the_same_simulation(browser_app):
    app, browser = browser_app
    ctx1, page1, errors1 = open_page(browser, app)
    ctx2, page2, errors2 = open_page(browser, app)              # joins late: gets the current state
    try:
        for page in (page1, page2):
            page.wait_for_function(STATUS_SHOWS_TIME)
            assert slider_number_input(page, "Cart mass (kg)").input_value() == "50"
        t1, t2 = page_time(page1), page_time(page2)
        assert abs(t1 - t2) < 10.0 * app.runner.latest().time_scale, (t1, t2)   # one run, not two
        page2.get_by_text(ADVANCED_FOLDER, exact=True).first.click()   # eta1 sits behind the Advanced fold
        num = slider_number_input(page2, "eta1 (sqrt(kg) m)")
        num.fill("-10")
        num.press("Enter")
        wait_until(lambda: app.runner.latest().model.scene.initial.eta[1] == -10.0, timeout=30,
                   what="eta1 from the second page")
        wait_until(lambda: slider_number_input(page1, "eta1 (sqrt(kg) m)").input_value() == "-10", timeout=60,
                   what="the first page to see the second page's change")
        page1.screenshot(path=str(ARTIFACTS / "app-browser-page1.png"))
        assert not errors1 and not errors2, (errors1, errors2)
    finally:
        ctx1.close()
        ctx2.close()


def test_the_truss_preset_draws_in_the_page(browser_app):
    """A new preset reaches the page: the truss drawn as a truss (its chords, no plate mesh), its chords
    updated in place once the drive bends it, and the Drive folder, shown only for it."""
    app, browser = browser_app
    ctx, page, errors = open_page(browser, app)
    try:
        assert "Target station (m)" not in page.evaluate("() => document.body.innerText")   # paper: hidden
        app.gui.preset.value = "mt-truss"
        page.wait_for_function(f"() => ({TRUSS_CHORDS})() !== null")
        bays = app.scene_writer.painter.figure.bays
        first = page.evaluate(TRUSS_CHORDS)
        assert first["count"] == 4 * bays                                      # four chords, one segment a bay
        page.wait_for_function(f"() => ({PLATE_Z})({GRID * GRID}) === null")   # the paper's plate is gone
        page.wait_for_function("() => document.body.innerText.includes('Target station (m)')"
                               " && /drive: s = [0-9.]+ m/.test(document.body.innerText)")
        # the drive starts at t = 5 s and bends the truss: the chords' drawn tip moves, in the same node
        page.wait_for_function(f"() => {{ const c = ({TRUSS_CHORDS})(); "
                               f"return c && c.uuid !== '{first['uuid']}' && c.z !== {first['z']}; }}")
        assert page.evaluate(TRUSS_CHORDS)["same"]
        page.screenshot(path=str(ARTIFACTS / "app-browser-truss.png"))
        assert not errors, errors
    finally:
        app.gui.preset.value = "paper"
        ctx.close()
