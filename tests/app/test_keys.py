"""The keyboard and the slow-motion presets, in a real browser (Debian's chromium through playwright): Space plays
and pauses, the arrow keys (taken from viser's camera) and "," and "." step through the history one sample, a
slow-motion button sets the time scale; the panel lists the keys."""
from __future__ import annotations

import pytest

from tricontact.app.gui import HISTORY_BACK, PAUSE_TEXT, PLAY_TEXT, SLOW_MOTION_LABEL, time_scale_text
from tricontact.app.timeline import SAMPLE_DT

from .browser import app_and_browser, open_page
from .conftest import wait_until

pytestmark = pytest.mark.browser

#: Plate grid of this test (vertices per side): small, the panel and the run's state are what is read.
GRID = 15
#: Seconds a step in the page may take on a loaded 2-core machine (software rendering); no pace is read.
BROWSER_WAIT = 90.0
#: How far a history step may land from one sample off the instant shown: the view snaps to the history's
#: nearest sample, which are SAMPLE_DT apart, so a step lands on a neighbour to rounding.
STEP_TOL = 1e-6
#: How long a Space typed into a field is given to (wrongly) pause the run, ms: the key's round trip to the
#: server takes well under this.
FIELD_WAIT_MS = 1500
#: The client's camera pose: position and orientation.
CAMERA = """() => { const c = window.__viserMutable.camera; return [c.position.x, c.position.y, c.position.z,
  c.quaternion.x, c.quaternion.y, c.quaternion.z, c.quaternion.w]; }"""
#: The slow motion pressed here (one of the panel's presets), s per s.
SLOW = 0.2


def test_space_pauses_the_keys_step_and_slow_motion_sets_the_scale(paper_scene):
    from tricontact.app.cli import web_ui_scene

    with app_and_browser(web_ui_scene(paper_scene), grid=GRID, time_scale=10.0) as (app, browser):
        ctx, page, errors = open_page(browser, app.url)
        page.set_default_timeout(BROWSER_WAIT * 1000)
        try:
            page.wait_for_function("() => document.body.innerText.includes('Keys: Space')")
            wait_until(lambda: app.runner.latest().playing and app.runner.latest().t > 1.0,
                       timeout=BROWSER_WAIT, what="the run plays past 1 s")
            for button, playing in ((PLAY_TEXT, False), (PAUSE_TEXT, True)):        # Space pauses, then plays
                page.keyboard.press("Space")
                page.get_by_role("button", name=button, exact=True).wait_for()
                wait_until(lambda: app.runner.latest().playing == playing, timeout=BROWSER_WAIT, what="Space")
            page.keyboard.press(",")                                 # pauses on the history one sample back
            back = wait_until(lambda: (s := app.runner.latest()).viewing and s, timeout=BROWSER_WAIT,
                              what="',' shows the history")
            camera = page.evaluate(CAMERA)
            for back_key, on_key in ((",", "."), ("ArrowLeft", "ArrowRight")):     # one sample back, one on
                for key, t in ((back_key, back.t - SAMPLE_DT), (on_key, back.t)):
                    page.keyboard.press(key)
                    wait_until(lambda: abs(app.runner.latest().t - t) <= STEP_TOL, timeout=BROWSER_WAIT,
                               what=f"{key!r} to t = {t:g} s")
            page.wait_for_timeout(FIELD_WAIT_MS)
            assert page.evaluate(CAMERA) == camera              # viser's camera, listening for arrows too, stays
            assert app.runner.latest().viewing and not app.runner.latest().playing
            assert page.get_by_role("button", name=HISTORY_BACK, exact=True).count() == 1
            # a slow-motion preset sets the time-scale dropdown, and the run takes it
            assert SLOW_MOTION_LABEL in page.evaluate("() => document.body.innerText")
            page.get_by_role("button", name=time_scale_text(SLOW), exact=True).click()
            wait_until(lambda: app.gui.time_scale.value == time_scale_text(SLOW)
                       and app.runner.latest().time_scale == pytest.approx(SLOW),
                       timeout=BROWSER_WAIT, what="the slow motion taken")
            # live again; a key typed into a text field is the field's, not a shortcut
            page.get_by_role("button", name=PLAY_TEXT, exact=True).click()
            wait_until(lambda: app.runner.latest().playing, timeout=BROWSER_WAIT, what="live again")
            page.locator("input[type=text]:visible, input:not([type]):visible").first.focus()
            assert page.evaluate("() => document.activeElement.tagName") == "INPUT"
            page.keyboard.press("Space")
            page.wait_for_timeout(FIELD_WAIT_MS)
            assert app.runner.latest().playing and app.gui.play.label == PAUSE_TEXT
            assert not errors, errors
        finally:
            ctx.close()
