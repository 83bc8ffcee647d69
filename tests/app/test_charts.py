"""The charts in a real browser (Debian's chromium through playwright): they keep up with the run and mark
the instant shown.  State read back from the page's uPlot instances (viser's ``__viserTestpoints.uplots``),
not pixels.

A nan in a chart's data (uPlot's gap) or a y range set from the server stalled viser 1.1.1's charts after a
while (the x scale went nan); this test holds the charts to the run over tens of seconds of it.  The x range
is the app's (tricontact.app.scene_writer.x_range): tests/app/test_chart_axes.py holds it to the data over a
long session.
"""
from __future__ import annotations

import numpy as np
import pytest

from .browser import launch, open_page, require_browser
from .conftest import scrub, wait_until

pytestmark = pytest.mark.browser

#: Plate grid of this test (vertices per side): small, the charts are what is read.
GRID = 21
#: Distinct last samples every chart must reach in turn while the run plays: moving on, not stalled
#: (the defect this test guards stalled the charts after a while).
MOVES = 4
#: Seconds a browser step (charts moving on, catching up) may take: generous for a loaded CI machine,
#: where a page evaluation under software rendering has taken seconds; the test reads no pace.
BROWSER_WAIT = 90.0
#: The newest sample may lie past the chart's x range by this much, s: the range and the data are two
#: messages, read between them (the app rounds the range out, tricontact.app.scene_writer.x_range).
X_LAG = 20.0

CHARTS = """(ids) => { const u = (window.__viserTestpoints || {}).uplots || {}; const out = {};
  for (const [k, id] of Object.entries(ids)) { const v = u[id]; if (!v) return null; const c = v.chart; const x = c.data[0];
    out[k] = {n: x.length, first: x[0], last: x[x.length - 1], xmin: c.scales.x.min, xmax: c.scales.x.max, created: v.createCount,
              top: Array.from(c.data[2]), curve: Array.from(c.data[1])}; }
  return out; }"""


def test_the_charts_keep_up_with_the_run_and_mark_the_instant_shown(paper_scene):
    """The charts move on while the run plays, fill and slide their window, and once the run pauses
    they catch up with its last sample exactly: no stall, and no pace read from the wall clock."""
    require_browser()
    from playwright.sync_api import sync_playwright

    from tricontact.app.server import create_app

    app = create_app(paper_scene, port=0, grid=GRID, time_scale=20.0)
    try:
        ids = {k: h._impl.uuid for k, h in app.gui.charts.items()}
        with sync_playwright() as p:
            browser = launch(p)
            ctx, page, errors = open_page(browser, app.url)
            try:
                page.wait_for_function(f"() => ({CHARTS})({ids!r}) !== null")
                lasts = []

                def read():
                    charts = page.evaluate(CHARTS, ids)
                    for key, c in charts.items():      # (rebuilt when the x range moves on: it is set from the app)
                        assert np.isfinite(c["xmin"]) and np.isfinite(c["xmax"]), (key, c["xmin"], c["xmax"])
                        assert c["xmin"] <= c["first"] + 1e-9 and c["last"] <= c["xmax"] + X_LAG, (key, c)
                    return charts

                def moved_on():
                    last = min(c["last"] for c in read().values())
                    if not lasts or last > lasts[-1]:
                        lasts.append(last)
                    return len(lasts) >= MOVES
                wait_until(moved_on, timeout=BROWSER_WAIT, interval=0.5, what=f"every chart moving on {MOVES} times")
                wait_until(lambda: app.runner.latest().t > 100.0 and read()["X"]["n"] == 1001,
                           timeout=BROWSER_WAIT, interval=0.5, what="the window filling and sliding")
                app.runner.post_playing(False)

                def caught_up():
                    t_run = float(app.runner.history()["t"][-1])
                    charts = read()
                    return all(c["last"] == pytest.approx(t_run, abs=1e-9) for c in charts.values()) and charts
                charts = wait_until(caught_up, timeout=BROWSER_WAIT, interval=0.5,
                                    what="the charts catching up with the paused run's last sample")
                scrub(app.gui, 60.0 + charts["X"]["xmin"])
                shown = wait_until(lambda: app.runner.latest().viewing and app.runner.latest().t, what="the instant")

                def bar_at_the_instant():
                    c = page.evaluate(CHARTS, ids)["w_mid"]
                    xs = np.asarray(app.runner.history()["t"])
                    marked = np.flatnonzero(np.asarray(c["top"]) != np.asarray(c["curve"]))
                    return len(marked) and xs[marked.min()] - 0.5 <= shown <= xs[marked.max()] + 0.5
                wait_until(bar_at_the_instant, timeout=30, what="the chart's bar at the instant shown")
                assert not errors, errors
            finally:
                ctx.close()
                browser.close()
    finally:
        app.close()
