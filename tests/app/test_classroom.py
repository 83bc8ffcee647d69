"""Classroom mode (``--presenter``): browsers watch, a presenter (who typed the key) runs the simulation.

GUI logic without a browser first (a viewer's change is put back, the server keeps serving), then
two real pages (Debian's chromium through playwright): the presenter's change is taken, the
viewer's is refused with a message, the viewer moves its own camera, shows an instant of the
history in its own view only, and downloads an export.  State is read back from the pages and the
server, not pixels.
"""
from __future__ import annotations

import numpy as np
import pytest

from tricontact.app.gui import MASS_LABEL
from tricontact.app.server import OWN_VIEW_LABEL, PRESENTER_KEY_LABEL

from .browser import launch, open_page, require_browser
from .conftest import wait_until

#: Plate grid of these tests (vertices per side): two pages render in software on two cores.
GRID = 21
#: The viewer's drawn plate against the instant it asked for: float32 vertices.
FLOAT32_TOL = 1e-5

PLATE_Z = """(nv) => { const m = window.__viserMutable; if (!m || !m.scene) return null; let g = null;
  m.scene.traverse(o => { if (!g && o.isMesh && o.geometry?.attributes?.position?.count === nv) g = o.geometry; });
  if (!g) return null; const p = g.attributes.position; const k = Math.floor(nv / 2);
  return {z: p.getZ(k), version: p.version}; }"""
CAMERA = "() => { const c = window.__viserMutable.camera; return [c.position.x, c.position.y, c.position.z]; }"


class Event:
    """A GUI event as viser makes it for a browser's change."""

    def __init__(self, target, client_id):
        self.target, self.client_id, self.client = target, client_id, None


def test_a_viewers_change_is_put_back_and_a_presenters_taken(make_app):
    app = make_app(grid=11, presenter=True, presenter_key="k-test")
    c, g = app.controls, app.gui
    wait_until(lambda: app.runner.latest().run_id >= 1, what="first run")
    assert c.presenter_mode and not c.may_change(7) and c.may_change(None)
    first = app.runner.latest().run_id
    from_browser(g.mass, 50.0, 7)
    assert g.mass.value == 100.0              # put back
    assert app.runner.latest().run_id == first
    c.admit(3)
    from_browser(g.mass, 60.0, 3)
    snap = wait_until(lambda: (s := app.runner.latest()).model.mass == 60.0 and s, what="the presenter's change")
    assert snap.run_id > first and app.runner.alive
    c.forget(3)
    assert not c.may_change(3)


def from_browser(handle, value, client_id):
    """What viser does with a browser's change: the handle's state takes the value, then the callbacks run
    with that browser's event (``_gui_api.GuiApi._handle_gui_updates``)."""
    handle._impl.value = value
    for cb in handle._impl.update_cb:
        cb(Event(handle, client_id))


def _field(page, label):
    """The text input of a labelled text field (viser's TextInput has no id: label, text, box, row)."""
    return page.locator("label", has_text=label).first.locator("xpath=../../..").locator("input").first


def _number(page, label):
    uuid = page.locator("label", has_text=label).first.get_attribute("for")
    return page.locator(f'[id="{uuid}"]').locator("xpath=..").locator("input.mantine-NumberInput-input")


def test_two_browsers_in_class(paper_scene, tmp_path):
    require_browser()
    from playwright.sync_api import sync_playwright

    from tricontact.app.server import create_app

    # 2x: the history (100 s) outlasts the test by far, so the instant the student picks stays in it
    app = create_app(paper_scene, port=0, grid=GRID, time_scale=2.0, presenter=True, presenter_key="k-test")
    try:
        with sync_playwright() as p:
            browser = launch(p)
            ready = f"() => ({PLATE_Z})({GRID * GRID}) !== null"
            ctx_a, teacher, errors_a = open_page(browser, app.url, ready=ready)
            ctx_b, student, errors_b = open_page(browser, app.url, ready=ready)
            try:
                # the key field masks what is typed; a viewer's own timeline starts inside the history
                masked = "(el) => getComputedStyle(el).webkitTextSecurity"
                assert _field(student, PRESENTER_KEY_LABEL).evaluate(masked) == "disc"
                lo, hi = app.runner.timeline.span()
                assert lo - 1e-6 <= float(_number(student, OWN_VIEW_LABEL).input_value()) <= hi + 1e-6 + 5.0
                student.wait_for_function("() => document.body.innerText.includes('your view: live')")
                # the teacher types the key and presents
                key = _field(teacher, PRESENTER_KEY_LABEL)
                key.fill("k-test")                       # sent as typed: the field goes once it matches
                wait_until(lambda: len(app.controls._presenters) == 1, timeout=30, what="one presenter")
                teacher.wait_for_function("() => document.body.innerText.includes('You are presenting')")
                assert "You are watching" in student.evaluate("() => document.body.innerText")
                # the student's change is refused with a message, the run keeps going
                run_id = app.runner.latest().run_id
                num = _number(student, MASS_LABEL)
                num.fill("50")
                num.press("Enter")
                student.wait_for_function("() => document.body.textContent.includes('This browser is a viewer')")
                wait_until(lambda: _number(student, MASS_LABEL).input_value() == "100", timeout=30,
                           what="the student's slider put back")
                assert app.runner.latest().run_id == run_id and app.runner.latest().model.mass == 100.0
                t0 = app.runner.latest().t
                wait_until(lambda: app.runner.latest().t > t0 + 1.0, timeout=30, what="the run goes on")
                # the teacher's change is taken
                num = _number(teacher, MASS_LABEL)
                num.fill("70")
                num.press("Enter")
                wait_until(lambda: app.runner.latest().model.mass == 70.0, timeout=30, what="the teacher's change")
                # the student moves its own camera: the teacher's stays
                cam_a, cam_b = teacher.evaluate(CAMERA), student.evaluate(CAMERA)
                student.get_by_role("button", name="Along the rail").click()
                student.wait_for_function(f"() => {{ const c = ({CAMERA})(); "
                                          f"return Math.abs(c[0] - {cam_b[0]}) + Math.abs(c[1] - {cam_b[1]}) "
                                          f"+ Math.abs(c[2] - {cam_b[2]}) > 1.0; }}")
                assert np.allclose(teacher.evaluate(CAMERA), cam_a, atol=1e-6)
                # the student shows an earlier instant in its own view only
                wait_until(lambda: app.runner.latest().t > 3.0, timeout=30, what="a history to look at")
                lo, hi = app.runner.timeline.span()
                own = _number(student, OWN_VIEW_LABEL)
                own.fill(f"{0.5 * (lo + hi):.1f}")          # mid-history: it stays in the window meanwhile
                own.press("Enter")
                wait_until(lambda: app.scene_writer.browser_views(), timeout=30, what="the student's own view")
                shown = next(iter(app.scene_writer.browser_views().values()))
                sample = app.runner.timeline.nearest(shown)
                assert sample.t == shown
                k = float(app.gui.exaggeration.value)
                expect = app.scene_writer._grid.vertices(sample.q[6:], k)[(GRID * GRID) // 2, 2]
                student.wait_for_function(f"() => {{ const s = ({PLATE_Z})({GRID * GRID}); "
                                          f"return s && Math.abs(s.z - ({expect})) < {FLOAT32_TOL}; }}")
                assert app.runner.latest().playing and not app.runner.latest().viewing   # the class plays on
                student.wait_for_function(f"() => document.body.innerText.includes("
                                          f"'your view: paused at t = {shown:.2f} s')")   # its own line says so
                teacher.wait_for_function(f"() => {{ const s = ({PLATE_Z})({GRID * GRID}); "
                                          f"return s && Math.abs(s.z - ({expect})) > 1e-3; }}")
                student.get_by_role("button", name="My view: live").click()
                wait_until(lambda: not app.scene_writer.browser_views(), timeout=30, what="back to the shared view")
                student.wait_for_function("() => document.body.innerText.includes('your view: live')")
                # the student exports the history: a download in its browser
                with student.expect_download(timeout=120_000) as download:
                    student.get_by_role("button", name="Export history (CSV)").click()
                saved = tmp_path / "history.csv"
                download.value.save_as(saved)
                lines = saved.read_text().splitlines()
                assert lines[0].startswith("# ") and any(line.startswith("t,X,Y,Z") for line in lines)
                assert not errors_a and not errors_b, (errors_a, errors_b)
            finally:
                ctx_a.close()
                ctx_b.close()
                browser.close()
        assert app.runner.alive and app.scene_writer.alive
    finally:
        app.close()
