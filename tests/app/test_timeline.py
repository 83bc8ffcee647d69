"""The timeline: the run's bounded history, scrubbing to an earlier instant, and resuming from it (a what-if).

GUI logic without a browser (handle values set from Python), state read back from the
snapshots, the timeline and the scene writer's nodes.  Each tolerance is a named constant with
its reason.
"""
import math
import threading
import time

import numpy as np
import pytest

from tricontact.app.gui import rail_speed
from tricontact.app.run_request import RunRequest
from tricontact.app.sim_thread import record_history
from tricontact.app.timeline import Timeline, make_sample, summary
from tricontact.sim import build_model, load_scene, run

from .conftest import WAIT_TIMEOUT, scrub, wait_until

pytestmark = pytest.mark.filterwarnings("ignore:plate.modes = .* of the same frequency")

#: A run resumed from a history instant with the same sliders against the original run after it, on
#: the whole approach-1 state: both integrate the same trajectory at tol 1e-9 from states equal to
#: the reassembly's Newton tolerance and the rate's central difference (measured 8e-11 over 4 s).
RESUME_STATE_TOL = 1e-8
#: The history's chart channels against the headless runner's samples of the same scene: the same
#: stepper's steps read on the same dense output (rounding only).
SAME_RUN_TOL = 1e-12
#: The scrub target: the view of a buffered instant within 0.2 s, server-side, at 256 modes.
SCRUB_BUDGET = 0.2


def run_with(app, predicate, what, timeout=20.0):
    return wait_until(lambda: (s := app.runner.latest()).model is not None and predicate(s) and s, what=what,
                      timeout=timeout)


def test_the_buffer_is_bounded_by_its_window_and_its_memory():
    model = build_model(load_scene("paper"))
    state = np.zeros(model.layout.size)
    tl = Timeline(window=1.0, sample_dt=0.1)
    for k in range(30):
        tl.append(make_sample(0.1 * k, 0.1 * k, 1, model, state + k, np.zeros(5)))
    assert len(tl) == 11 and tl.span() == pytest.approx((1.9, 2.9))
    assert tl.nearest(2.34).t == pytest.approx(2.3) and tl.nearest(-5).t == pytest.approx(1.9)
    assert not tl.nearest(2.0).state.flags.writeable                     # immutable samples
    small = Timeline(window=100.0, sample_dt=0.1, max_bytes=5 * state.nbytes)
    for k in range(30):
        small.append(make_sample(0.1 * k, 0.1 * k, 1, model, state, np.zeros(5)))
    assert len(small) == 5
    tl.restart(keep_until=2.35)                 # a run resumed at 2.35 s keeps what came before
    assert tl.span()[1] == pytest.approx(2.3)
    tl.restart(keep_until=2.3)                  # ... and records its own first instant
    assert tl.span()[1] == pytest.approx(2.2)
    text = summary(tl)
    assert text.startswith("history 1.9-2.2 s, 4 states every 0.1 s") and "MB" in text
    tl.restart()
    assert len(tl) == 0 and summary(tl) == "history: empty"


def test_the_history_records_states_and_charts_of_the_run():
    tl, stopped = record_history(RunRequest(load_scene("paper"), label="paper"), 3.0)
    assert stopped is None
    samples = tl.samples()
    assert len(samples) == 31 and samples[-1].t == pytest.approx(3.0)
    ts = np.array([s.t for s in samples])
    np.testing.assert_allclose(np.diff(ts), 0.1, atol=1e-12)
    xi1 = np.array([s.xi[0] for s in samples])
    speed = np.array([rail_speed(s) for s in samples])
    # A's speed from each state against the samples' own central differences (0.1 s apart: O(h^2))
    np.testing.assert_allclose((xi1[2:] - xi1[:-2]) / 0.2, speed[1:-1], atol=1e-5)
    traj = run(build_model(load_scene("paper")), t_end=3.0, dt_out=0.1, accuracy=None)    # the headless runner, same steps
    np.testing.assert_allclose([s.chart[0] for s in samples], traj["X"], atol=SAME_RUN_TOL)
    np.testing.assert_allclose([s.chart[4] for s in samples], traj["w_mid"], atol=SAME_RUN_TOL)


def test_scrubbing_pauses_and_shows_the_instant_with_its_readouts_and_chart_dot(make_app):
    app = make_app(grid=15, time_scale=20.0)
    g = app.gui
    run_with(app, lambda s: s.t > 6.0, "t > 6 s")
    scrub(g, 2.0)
    snap = run_with(app, lambda s: s.viewing, "the instant shown")
    sample = app.runner.timeline.nearest(2.0)
    assert snap.t == sample.t and not snap.playing and snap.live_t > 6.0
    np.testing.assert_array_equal(snap.q, sample.q)
    assert snap.readout["t"] == sample.t and "fA_z" in snap.readout and snap.readout["X"] == pytest.approx(
        sample.chart[0], abs=1e-12)
    wait_until(lambda: g.status.content.startswith("**paused**") and "t = 2.000 s" in g.status.content,
               what="the status of the instant")
    k = int(np.argmin(np.abs(app.runner.history()["t"] - sample.t)))

    def dot_at_sample():
        curve, top = g.charts["X"].data[1], g.charts["X"].data[2]
        marked = np.flatnonzero(top != curve)
        return len(marked) and marked.min() <= k <= marked.max() and marked.max() - marked.min() < 10
    wait_until(dot_at_sample, what="the chart's bar at the instant")
    writer = app.scene_writer
    wait_until(lambda: writer.stats.last_frame_seq >= snap.seq, what="the instant drawn")
    k_view = float(g.exaggeration.value)
    np.testing.assert_allclose(writer.painter.last_vertices, writer._grid.vertices(sample.q[6:], k_view), atol=1e-12)
    t_live = snap.live_t
    time.sleep(0.4)
    assert app.runner.latest().live_t == t_live                      # the live run waits
    g.live.value = True                                              # back to live: plays on from there
    snap = run_with(app, lambda s: not s.viewing and s.playing and s.t > t_live + 0.5, "live again")
    assert app.scene_writer.stats.view_latencies                     # measured for the benchmark


def test_resume_from_here_continues_the_same_trajectory_and_keeps_the_history(make_app):
    app = make_app(load_scene("paper"), grid=11, time_scale=20.0)      # the scene's tol 1e-9
    g = app.gui
    run_with(app, lambda s: s.t > 9.0, "t > 9 s")
    scrub(g, 4.0)
    run_with(app, lambda s: s.viewing, "the instant shown")
    original = app.runner.timeline.samples()
    first = app.runner.latest().run_id
    g.resume.value = True
    snap = run_with(app, lambda s: s.run_id > first and not s.viewing and s.t > 8.5, "the resumed run past 8.5 s")
    assert snap.spec.clock_start == pytest.approx(4.0) and snap.playing
    resumed = app.runner.timeline.samples()
    assert resumed[0].t == pytest.approx(original[0].t) and resumed[0].run_id == first   # the history kept
    before = [s for s in resumed if s.run_id == first]
    assert before[-1].t == pytest.approx(3.9)
    for t in (4.0, 5.0, 8.0):
        a = min(original, key=lambda s: abs(s.t - t))
        b = min((s for s in resumed if s.run_id == snap.run_id), key=lambda s: abs(s.t - t))
        assert abs(a.t - b.t) < 1e-9
        assert np.max(np.abs(a.state - b.state)) < RESUME_STATE_TOL, t
    # a what-if: values changed while the history is shown wait, and apply from the instant on
    scrub(g, 6.0)
    run_with(app, lambda s: s.viewing and s.t == pytest.approx(6.0), "the instant shown")
    sample = app.runner.timeline.nearest(6.0)
    now = app.runner.latest().run_id
    g.mass.value = 200.0
    wait_until(lambda: "changed values wait" in g.timeline_info.content, what="the held change said")
    time.sleep(0.3)
    assert app.runner.latest().run_id == now and app.runner.latest().viewing     # nothing restarted
    g.resume.value = True
    snap = run_with(app, lambda s: s.run_id > now, "the what-if")
    assert snap.model.mass == 200.0 and snap.spec.clock_start == pytest.approx(sample.t)
    assert snap.model.scene.initial.eta[1] == pytest.approx(float(sample.q[6]))
    assert snap.model.scene.initial.a1_x == pytest.approx(float(sample.xi[0]))
    # held changes and Back to live: a restart from t = 0 with them
    run_with(app, lambda s: s.t > 7.0, "past 7 s")
    scrub(g, 6.5)
    run_with(app, lambda s: s.viewing, "the instant shown")
    g.mass.value = 300.0
    g.live.value = True
    snap = run_with(app, lambda s: s.model.mass == 300.0 and not s.viewing, "mass 300 from t = 0")
    assert snap.spec.clock_start == 0.0 and snap.t < 2.0


def test_resume_is_refused_where_the_clock_matters(make_app):
    app = make_app(load_scene("mt-truss"), grid=11, time_scale=20.0)
    g = app.gui
    run_with(app, lambda s: s.t > 2.0, "t > 2 s")
    scrub(g, 1.0)
    snap = run_with(app, lambda s: s.viewing, "the instant shown")
    assert np.isfinite(snap.readout["s_target"]) and np.isfinite(snap.readout["drive_force"])   # t reaches the drive
    first = app.runner.latest().run_id
    g.resume.value = True
    wait_until(lambda: "drive" in g.timeline_info.content and "Reset" in g.timeline_info.content,
               what="the reason in the Timeline folder")
    assert app.runner.latest().run_id == first


def test_resume_is_refused_where_the_legs_would_restart_bent(make_app):
    # (its own test: two apps at once, each running faster than real time, share two cores on CI)
    flexible = make_app(load_scene("paper-flexible-cart"), grid=11, time_scale=5.0)
    run_with(flexible, lambda s: s.t > 1.0, "t > 1 s")
    scrub(flexible.gui, 0.5)
    run_with(flexible, lambda s: s.viewing, "the instant shown")
    flexible.gui.resume.value = True
    wait_until(lambda: "legs" in flexible.gui.timeline_info.content, what="the legs' reason")


def test_a_what_if_with_fewer_modes_drops_the_rest(make_app):
    app = make_app(grid=11, time_scale=20.0)
    g = app.gui
    run_with(app, lambda s: s.t > 3.0, "t > 3 s")
    wait_until(lambda: g.timeline_info.content.startswith("history 0.0-") and " MB " in g.timeline_info.content,
               what="the history's span and memory")
    scrub(g, 2.0)
    run_with(app, lambda s: s.viewing, "the instant shown")
    sample = app.runner.timeline.nearest(2.0)
    g.modes.value = 2
    first = app.runner.latest().run_id
    g.resume.value = True
    snap = run_with(app, lambda s: s.run_id > first, "the what-if with 2 modes")
    assert snap.error is None and snap.model.n_modes == 2, (snap.error, snap.model.n_modes)
    assert snap.model.scene.initial.eta[2] == pytest.approx(float(sample.q[7]))


#: Status ticks of the render loop a held scrub waits through: each writes the timeline slider's span
#: and (before the fix) its live thumb; more than the old time hold's 0.5 s at the status rate of 5 Hz.
HELD_TICKS = 5


def status_ticks(app, n):
    """Wait until the render loop has written its readouts ``n`` more times (its next status time moved on)."""
    seen = [app.scene_writer._next_status]

    def ticked():
        if app.scene_writer._next_status != seen[-1]:
            seen.append(app.scene_writer._next_status)
        return len(seen) > n
    wait_until(ticked, what=f"{n} status ticks")


def test_a_scrub_wins_over_the_live_readout_until_its_callbacks_and_the_view_have_run(make_app):
    # A user's value is set before its callbacks run (viser's thread pool runs a browser's; a write from
    # Python runs them in its own thread), and the simulation thread takes the view later still.  The
    # render loop's live readout must not overwrite the value meanwhile: held here, deterministically.
    app = make_app(grid=11, time_scale=5.0)
    g, c, runner = app.gui, app.controls, app.runner
    run_with(app, lambda s: s.t > 3.0, "t > 3 s")
    callbacks, sim = threading.Event(), threading.Event()       # set: go on
    in_callbacks, in_sim = threading.Event(), threading.Event()
    guard, take = c._guard, runner._take_intents

    def held_guard(event):          # the first callback of the user's move (the Controls' guard) waits
        if event.target is g.view_t and not c.programmatic():
            in_callbacks.set()
            callbacks.wait(WAIT_TIMEOUT)
        guard(event)

    def held_take():                # the simulation thread waits before it takes the view
        if runner._intents.view is not None:
            in_sim.set()
            sim.wait(WAIT_TIMEOUT)
        return take()
    c._guard, runner._take_intents = held_guard, held_take
    try:
        wait_until(lambda: g.view_t.value != 1.0, what="the thumb off 1 s")
        mover = threading.Thread(target=setattr, args=(g.view_t, "value", 1.0))
        mover.start()
        wait_until(in_callbacks.is_set, what="the move's callbacks held")
        status_ticks(app, HELD_TICKS)
        assert g.view_t.value == 1.0                       # the value set, its callbacks pending: kept
        callbacks.set()
        mover.join(WAIT_TIMEOUT)
        wait_until(in_sim.is_set, what="the view's taking held")
        status_ticks(app, HELD_TICKS)
        assert g.view_t.value == 1.0 and not runner.latest().viewing   # the view not taken yet: kept
    finally:
        callbacks.set()
        sim.set()
    snap = run_with(app, lambda s: s.viewing, "the instant shown")
    assert snap.t == runner.timeline.nearest(1.0).t
    status_ticks(app, 2)
    assert g.view_t.value == 1.0                           # the thumb where the user put it
    g.live.value = True                                    # back to live: the thumb follows the run again
    wait_until(lambda: not runner.latest().viewing and g.view_t.value > snap.live_t, what="the thumb live again")


def test_scrubbing_at_256_modes_is_drawn_within_the_budget(make_app):
    app = make_app(load_scene("paper", {"plate.modes": 256, "solver.tol": 1e-6}), grid=61, time_scale=1.0)
    g = app.gui
    run_with(app, lambda s: s.t > 1.5, "t > 1.5 s at 256 modes", timeout=60.0)
    for t in (0.3, 1.0, 0.5, 1.2):
        n = len(app.scene_writer.stats.view_latencies)
        scrub(g, t)
        wait_until(lambda: len(app.scene_writer.stats.view_latencies) > n, what=f"view of t = {t} drawn")
    worst = max(app.scene_writer.stats.view_latencies)
    print(f"scrub at 256 modes: request to frame drawn, worst {worst * 1e3:.1f} ms")
    assert worst < SCRUB_BUDGET
    assert math.isfinite(app.runner.latest().readout["energy"])
