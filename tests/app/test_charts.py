"""The charts in a real browser (Debian's chromium through playwright): they keep up with the run and mark
the instant shown.  State read back from the page's uPlot instances (viser's ``__viserTestpoints.uplots``),
not pixels.

A nan in a chart's data (uPlot's gap) or a y range set from the server stalled viser 1.1.1's charts after a
while (the x scale went nan); this test holds the charts to the run over tens of seconds of it.
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from .browser import launch, open_page, require_browser
from .conftest import wait_until

pytestmark = pytest.mark.browser

#: Plate grid of this test (vertices per side): small, the charts are what is read.
GRID = 21
#: Wall-clock seconds the charts are watched (at 20x: 100 s of simulated time and more).
WATCH = 8.0
#: Largest lag of the charts' last sample behind the run at the end, simulated s: a few chart
#: updates (4 a second) at 20x and the page's own delay under software rendering (5 s measured).
LAG = 20.0

CHARTS = """(ids) => { const u = (window.__viserTestpoints || {}).uplots || {}; const out = {};
  for (const [k, id] of Object.entries(ids)) { const v = u[id]; if (!v) return null; const c = v.chart; const x = c.data[0];
    out[k] = {n: x.length, last: x[x.length - 1], xmin: c.scales.x.min, xmax: c.scales.x.max, created: v.createCount,
              top: Array.from(c.data[2]), curve: Array.from(c.data[1])}; }
  return out; }"""


@pytest.mark.timing
def test_the_charts_keep_up_with_the_run_and_mark_the_instant_shown(paper_scene):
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
                start, lasts = time.perf_counter(), []
                while time.perf_counter() - start < WATCH:
                    time.sleep(WATCH / 4)
                    charts = page.evaluate(CHARTS, ids)
                    t_live = app.runner.latest().t
                    for key, c in charts.items():
                        assert c["created"] == 1, key                      # updated in place, never rebuilt
                        assert np.isfinite(c["xmin"]) and np.isfinite(c["xmax"]), (key, c["xmin"], c["xmax"])
                    lasts.append((min(c["last"] for c in charts.values()), t_live))
                assert all(b[0] > a[0] for a, b in zip(lasts, lasts[1:])), lasts      # every chart moves on
                assert lasts[-1][1] - lasts[-1][0] < LAG, lasts           # and keeps up with the run
                assert t_live > 100.0 and charts["X"]["n"] == 1001        # the window has filled and slides
                app.gui.view_t.value = 60.0 + charts["X"]["xmin"]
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
