"""The charts' axes in a real browser (Debian's chromium through playwright) after a long session, compressed:
many preset switches, scrubs, resumes and mode animations, as half an hour in front of a class.  Each chart's
x axis spans its data (no curve squeezed into the left edge), and each axis has several ticks, each its own
value (a curve that varies little against its level is drawn less a round offset).

State read back from the page's uPlot instances (viser's ``__viserTestpoints.uplots``), not pixels.
"""
from __future__ import annotations

import pytest

from .browser import launch, open_page, require_browser
from .conftest import scrub, wait_until

pytestmark = pytest.mark.browser

#: Plate grid of this test (vertices per side): small, the charts are what is read.
GRID = 15
#: Rounds of the session (each: a preset, a scrub, a resume or a mode animation, back to live).
ROUNDS = 12
#: Presets the session cycles through (the paper's, the truss's, the failing method's).
CYCLE = ("paper", "mt-truss", "paper-unstabilised", "paper")
#: Seconds a browser step may take on a loaded 2-core machine (software rendering); no pace is read.
BROWSER_WAIT = 90.0
#: The x axis may stick out past the data by this fraction of the data's span on each side (uPlot's
#: own x range is the data's first and last time exactly; the slack covers one chart update in flight).
X_SLACK = 0.15

#: Fewest tick labels on each axis of a chart (x and y): a chart that reads "0" alone says nothing.
MIN_TICKS = 3

AXES = """(ids) => { const u = (window.__viserTestpoints || {}).uplots || {}; const out = {};
  for (const [k, id] of Object.entries(ids)) { const v = u[id]; if (!v) return null; const c = v.chart;
    const x = c.data[0]; if (!x || x.length < 2) return null;
    const ticks = c.axes.map(a => (a._values || []).map(String));    // uPlot's tick labels as drawn
    out[k] = {n: x.length, first: x[0], last: x[x.length - 1], xmin: c.scales.x.min, xmax: c.scales.x.max,
              ticks: ticks, legend: c.root.querySelector('.u-legend') ? c.root.querySelector('.u-legend').innerText : ''}; }
  return out; }"""


def _held(charts) -> bool:
    """Every chart's x range within :data:`X_SLACK` of its data's first and last time."""
    for c in charts.values():
        span = max(c["last"] - c["first"], 1e-9)
        if not (abs(c["xmin"] - c["first"]) <= X_SLACK * span and abs(c["xmax"] - c["last"]) <= X_SLACK * span):
            return False
    return True


def test_the_chart_axes_hold_to_the_data_after_a_long_session(paper_scene):
    require_browser()
    from playwright.sync_api import sync_playwright

    from tricontact.app.cli import web_ui_scene
    from tricontact.app.server import create_app

    app = create_app(web_ui_scene(paper_scene), port=0, grid=GRID, time_scale=20.0)
    g = app.gui
    try:
        ids = {k: h._impl.uuid for k, h in g.charts.items()}
        ids["energy"] = g.energy.chart._impl.uuid
        with sync_playwright() as p:
            browser = launch(p)
            ctx, page, errors = open_page(browser, app.url)
            try:
                page.wait_for_function(f"() => ({AXES})({ids!r}) !== null")
                for k in range(ROUNDS):
                    label = CYCLE[k % len(CYCLE)]
                    if g.preset.value != label:
                        g.preset.value = label
                    wait_until(lambda: (s := app.runner.latest()).spec is not None and s.spec.label == label
                               and s.t > 3.0, timeout=BROWSER_WAIT, what=f"{label} past 3 s")
                    scrub(g, 1.0 + 0.1 * k)
                    wait_until(lambda: app.runner.latest().viewing, what="the instant shown")
                    if k % 2 == 0 and label == "paper":
                        g.resume.value = True                       # a what-if from the instant shown
                    else:
                        g.mode_panel.animate.value = True           # a mode animation, then back
                        wait_until(lambda: "alone" in g.mode_panel.note.content, what="the animation")
                        g.mode_panel.back.value = True
                    g.live.value = True
                    wait_until(lambda: app.runner.latest().playing, what="live again")
                g.reset.value = True
                wait_until(lambda: app.runner.latest().t > 4.0, timeout=BROWSER_WAIT, what="the last run past 4 s")
                seen = []

                def held():
                    seen[:] = [page.evaluate(AXES, ids)]
                    return seen[0] and _held(seen[0]) and seen[0]
                try:
                    charts = wait_until(held, timeout=BROWSER_WAIT, interval=0.5,
                                        what="every chart's x axis on its data")
                except AssertionError:
                    raise AssertionError({k: {f: c[f] for f in ("n", "first", "last", "xmin", "xmax")}
                                          for k, c in (seen[0] or {}).items()}) from None
                for key, c in charts.items():
                    if key == "energy":                             # its folder closed here: not drawn
                        continue
                    for axis in c["ticks"]:                         # enough ticks to read, each its own value
                        assert len(axis) >= MIN_TICKS and len(set(axis)) == len(axis), (key, axis)
                        for tick in axis:                           # no thousands separator
                            assert tick.strip() and "," not in tick, (key, axis)
                    assert "--" not in c["legend"], (key, c["legend"])
                assert not errors, errors
            finally:
                ctx.close()
                browser.close()
    finally:
        app.close()
