"""The Energy and Modes panels and the mass slider per preset: GUI logic without a browser (handle values
set from Python, buttons pressed by setting them), state read back from the snapshots, the panels' texts and
the scene writer's nodes.

Each tolerance is a named constant with its reason.
"""
import math
import re

import numpy as np
import pytest

from tricontact.app.energy_panel import energy_chart, energy_markdown
from tricontact.app.mode_panel import MODE_DRAWN_PEAK, MODE_ROWS, mode_markdown, mode_names, mode_table
from tricontact.app.sim_thread import Snapshot, energy_balance
from tricontact.sim import net_of_terms
from tricontact.app.timeline import ENERGY_CHANNELS
from tricontact.app.units import si
from tricontact.sim import build_model, energy_parts, load_scene

from .browser import app_and_browser, open_page
from .conftest import scrub, wait_until
from .test_presets import BALANCE_REL

pytestmark = pytest.mark.filterwarnings("ignore:plate.modes = .* of the same frequency")

#: The parts of the readout's instant against its ``energy`` channel: the same state, the same terms
#: regrouped (rounding only; tests/physics/test_energy_parts.py holds them to 1e-14).
PARTS_RTOL = 1e-13
#: A frame of an animated mode against that mode's shape on the drawn grid, relative to the frame's
#: largest displacement: the drawn vertices are k a(t) times the shape's column, rounded to float32.
MODE_SHAPE_RTOL = 1e-5
#: The largest drawn displacement of an animated mode reaches this fraction of MODE_DRAWN_PEAK over a
#: cycle (frames at 30 Hz sample the sine's crest within 1 - cos(pi / 90): far above this).
CREST_FRACTION = 0.9


#: Distinct instants the page's Energy panel must show in turn while the run plays (it moves on, not stalled).
MOVES = 3
#: Seconds a browser step may take: generous for a loaded machine under software rendering (as test_charts).
BROWSER_WAIT = 90.0
#: The Energy panel's instant in the page's text.
ENERGY_T = re.compile(r"Energy at t = ([0-9.]+) s")
#: The energy chart's last sample and whether its data are finite, read from viser's uPlot instance.
ENERGY_CHART = """(id) => { const v = ((window.__viserTestpoints || {}).uplots || {})[id]; if (!v) return null;
  const d = v.chart.data; return {last: d[0][d[0].length - 1], finite: d.every(s => Array.from(s).every(Number.isFinite))}; }"""


def run_with(app, predicate, what, timeout=20.0):
    return wait_until(lambda: (s := app.runner.latest()).model is not None and predicate(s) and s, what=what,
                      timeout=timeout)


@pytest.fixture
def app(make_app):
    a = make_app(grid=21, time_scale=10.0)
    run_with(a, lambda s: s.readout_state is not None and s.t > 1.0, "first readouts")
    return a


def _sum(parts):
    return parts["plate_kinetic"] + parts["plate_strain"] + parts["cart_kinetic"] + parts["cart_strain"]


def test_the_energy_panel_splits_the_energy_of_the_readouts_instant(app):
    snap = app.runner.latest()
    parts = energy_parts(snap.model, snap.readout_state)
    assert _sum(parts) == pytest.approx(snap.readout["energy"], rel=PARTS_RTOL)
    text = energy_markdown(snap)
    for key in ("plate_kinetic", "plate_strain", "cart_kinetic"):
        assert si(parts[key], "J") in text, key
    assert f"t = {snap.readout['t']:.3f} s" in text and "drift E − E0" in text and "work" not in text
    wait_until(lambda: "Energy at t =" in app.gui.energy.table.content and "Plate modes at t =" in
               app.gui.mode_panel.table.content, what="the panels written by the render loop")


def test_a_scrubbed_instant_shows_its_own_energy_and_modes(app):
    g = app.gui
    run_with(app, lambda s: s.t > 3.0, "t > 3 s")
    g.play.value = True
    run_with(app, lambda s: not s.playing, "paused")
    scrub(g, 2.0)
    snap = run_with(app, lambda s: s.viewing and s.t == pytest.approx(2.0), "the instant 2.0 s shown")
    sample = app.runner.timeline.nearest(2.0)
    np.testing.assert_array_equal(snap.readout_state, sample.state)        # the instant drawn, not the live one
    parts = energy_parts(sample.model, sample.state)
    np.testing.assert_array_equal(sample.energies, [parts[k] for k in ENERGY_CHANNELS])
    assert "t = 2.000 s" in energy_markdown(snap) and "t = 2.000 s" in mode_markdown(snap)
    wait_until(lambda: "Energy at t = 2.000 s" in g.energy.table.content, what="the panel at the instant")


def test_the_energy_chart_draws_the_parts_their_total_and_e0_without_nan(app):
    history = app.runner.history()
    snap = app.runner.latest()
    data, series, title, bands = energy_chart(history, snap.model.scene, cursor=len(history["t"]) - 1)
    assert len(data) == len(series) == 8 and all(np.all(np.isfinite(d)) for d in data)   # a nan stalls uPlot
    t, kinetic, strain, cart, total, reference, top, bottom = data
    assert title == "Energy (J)" and series[5]["label"] == "E0 (J)"
    np.testing.assert_allclose(total, kinetic + strain + cart, rtol=PARTS_RTOL)
    np.testing.assert_array_equal(reference, history["energy0"])          # conservative: the flat E0
    assert top[-1] == np.max(data[1:6]) and bottom[-1] == np.min(data[1:6])   # the bar of the instant spans them


def test_a_driven_run_shows_each_sources_work_and_its_balance(make_app):
    app = make_app(load_scene("mt-truss"), grid=15, time_scale=20.0)
    snap = run_with(app, lambda s: s.readout_state is not None and s.readout.get("work_drive", 0.0) > 0.0,
                    "the drive at work")
    r = snap.readout
    assert r["work_drive"] > 0 and r["damping_loss"] >= 0 and r["work_base"] == 0 and r["work_load"] == 0
    assert net_of_terms([r[k] for k in ("work_base", "work_drive", "damping_loss", "work_load")]) == r["work"]
    scale = max(abs(snap.energy0), abs(r["energy"]), abs(r["work"]))
    assert abs(energy_balance(snap)) < BALANCE_REL * scale
    text = energy_markdown(snap)
    assert "truss kinetic" in text and "work of the drive" in text and "lost to modal damping" in text
    assert "work of the load" not in text and "balance E − E0 − W" in text
    data, series, _, _ = energy_chart(app.runner.history(), snap.model.scene)
    assert series[5]["label"].startswith("E0 + W") and all(np.all(np.isfinite(d)) for d in data)


def test_the_mode_table_lists_the_most_energetic_modes_first_and_bounded():
    model = build_model(load_scene("paper", {"plate.modes": 100}))
    rng = np.random.default_rng(16)
    state = np.zeros(model.layout.size)
    q, v = model.layout.q, model.layout.v
    state[q.start + 6:q.stop] = rng.normal(size=model.n_modes)
    state[v.start + 6:v.stop] = rng.normal(size=model.n_modes)
    rows = mode_table(model, state)
    assert len(rows) == MODE_ROWS
    energies = [e for *_, e in rows]
    assert energies == sorted(energies, reverse=True)
    eta, eta_dot = state[q][6:], state[v][6:]
    for k, omega, amplitude, e in rows:
        assert omega == math.sqrt(model.omega2[k]) and amplitude == eta[k]
        assert e == pytest.approx(0.5 * eta_dot[k] ** 2 + 0.5 * model.omega2[k] * eta[k] ** 2, rel=PARTS_RTOL)
    everything = 0.5 * eta_dot @ eta_dot + 0.5 * (model.omega2 * eta) @ eta
    assert min(energies) >= max(np.delete(0.5 * eta_dot**2 + 0.5 * model.omega2 * eta**2, [r[0] for r in rows]))
    text = mode_markdown(Snapshot(model=model, readout_state=state, readout={"t": 0.0}))
    assert f"the {MODE_ROWS} most energetic of 100" in text and "the other 88" in text
    top_name = mode_names(model.scene, 100)[rows[0][0]]
    assert si(everything, "J") in text and f"| {top_name} |" in text


def test_animating_a_mode_pauses_the_run_draws_that_shape_alone_and_returns(app):
    g, writer = app.gui, app.scene_writer
    mode = 2                                              # eta3, the (1,2) mode
    g.mode_panel.mode.value = g.mode_panel.mode.options[mode]
    assert g.mode_panel.mode.value == "eta3 (1,2)"
    g.mode_panel.animate.value = True                     # a click
    run_with(app, lambda s: not s.playing, "the run paused")
    wait_until(lambda: "showing eta3 (1,2) alone" in g.mode_panel.note.content, what="the animation's note")
    grid = writer.painter.grid
    e = np.zeros(app.runner.latest().model.n_modes)
    e[mode] = 1.0
    shape = (grid.vertices(e, 1.0) - grid.vertices(0 * e, 1.0))[:, 2]
    size, largest = writer.painter.size(), []

    def a_crest_drawn():
        z = np.array(writer._scene.plate.vertices[:, 2], dtype=float)
        c = float(z @ shape / (shape @ shape))
        assert np.max(np.abs(z - c * shape)) <= MODE_SHAPE_RTOL * max(np.max(np.abs(z)), 1e-9)   # mode 3 alone
        largest.append(float(np.max(np.abs(z))))
        return largest[-1] >= CREST_FRACTION * MODE_DRAWN_PEAK * size
    wait_until(a_crest_drawn, what="a crest of the mode drawn")
    assert max(largest) <= MODE_DRAWN_PEAK * size * (1 + MODE_SHAPE_RTOL)
    t_paused = app.runner.latest().t
    g.mode_panel.back.value = True
    snap = run_with(app, lambda s: s.playing and s.t > t_paused, "the run playing on")
    wait_until(lambda: writer.mode_view.showing(app.runner.latest()) is None and g.mode_panel.note.content == "",
               what="the animation ended")


def test_play_ends_a_mode_animation(app):
    g = app.gui
    g.mode_panel.animate.value = True
    wait_until(lambda: "alone" in g.mode_panel.note.content, what="the animation")
    g.play.value = True                                   # paused by the animation: Play plays on
    run_with(app, lambda s: s.playing, "playing")
    wait_until(lambda: g.mode_panel.note.content == "", what="the animation ended by Play")


def test_selecting_the_moving_load_preset_keeps_its_10_g_cart(app):
    g = app.gui
    assert (g.mass.min, g.mass.max, g.mass.step, g.mass.value) == (10.0, 1000.0, 1.0, 100.0)
    g.preset.value = "moving-load"
    assert (g.mass.min, g.mass.max, g.mass.value) == (0.001, 0.1, 0.01) and g.mass.step == pytest.approx(1e-4)
    assert g.mass.precision >= 4                          # 0.0100 reads as such
    snap = run_with(app, lambda s: s.spec.label == "moving-load", "the moving-load run", timeout=60.0)
    assert snap.model.mass == 0.01
    g.mass.value = 0.5                                    # beyond its range: put back
    assert g.mass.value == 0.01
    g.mass.value = 0.02
    run_with(app, lambda s: s.model.mass == 0.02, "a 20 g cart", timeout=60.0)
    g.preset.value = "paper"
    assert (g.mass.min, g.mass.max, g.mass.value) == (10.0, 1000.0, 100.0)
    run_with(app, lambda s: s.spec.label == "paper" and s.model.mass == 100.0, "the paper run again")


@pytest.mark.browser
def test_the_energy_panel_moves_on_in_the_browser_while_the_run_plays(paper_scene):
    """In a real browser (Debian's chromium): the Energy folder opened, its table's instant and its
    chart's last sample move on while the run plays, and the chart's data stay finite."""
    with app_and_browser(paper_scene, grid=15, time_scale=10.0) as (app, browser):
        ctx, page, errors = open_page(browser, app.url)
        try:
            page.get_by_text("Energy", exact=True).first.click()          # the folder opens
            uuid = app.gui.energy.chart._impl.uuid
            instants, lasts = [], []

            def moved_on():
                m = ENERGY_T.search(page.inner_text("body"))
                chart = page.evaluate(ENERGY_CHART, uuid)
                if m and (not instants or float(m.group(1)) > instants[-1]):
                    instants.append(float(m.group(1)))
                if chart is not None:
                    assert chart["finite"], chart
                    if not lasts or chart["last"] > lasts[-1]:
                        lasts.append(chart["last"])
                return len(instants) >= MOVES and len(lasts) >= MOVES
            wait_until(moved_on, timeout=BROWSER_WAIT, interval=0.5,
                       what=f"the Energy panel and its chart moving on {MOVES} times")
            assert not errors, errors
        finally:
            ctx.close()
