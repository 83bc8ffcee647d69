"""The simulation thread's lifecycle: start, pacing, restart and coalescing, stop, exceptions."""
import time

import pytest

from tricontact.app.run_request import RunRequest
from tricontact.app.sim_thread import SimThread
from tricontact.sim import Simulation

from .conftest import app_threads, wait_until


@pytest.fixture
def spec(paper_scene):
    return RunRequest(paper_scene, label="paper")


@pytest.fixture
def threads():
    made = []

    def make(*args, **kwargs):
        th = SimThread(*args, **kwargs)
        made.append(th)
        return th

    yield make
    for th in made:
        assert th.stop(), "simulation thread did not stop within its join timeout"
    assert not app_threads()


@pytest.mark.timing
def test_start_paces_to_the_wall_clock_and_stops(spec, threads):
    th = threads(spec, time_scale=5.0)
    th.start()
    assert th.alive
    wait_until(lambda: th.latest().run_id == 1, what="first run")
    t0, s0 = time.perf_counter(), th.latest().t
    time.sleep(1.5)
    snap = th.latest()
    rate = (snap.t - s0) / (snap.published_at - t0)
    assert 3.5 < rate < 6.5, rate                      # about 5 simulated s per wall s
    assert snap.readout["energy"] == pytest.approx(snap.energy0, rel=1e-7)
    assert snap.points.shape == (4, 3) and not snap.points.flags.writeable
    hist = th.history()
    assert len(hist["t"]) > 10 and (abs(hist["t"][1] - hist["t"][0] - 0.1) < 1e-9)
    t_stop = time.perf_counter()
    assert th.stop()
    assert time.perf_counter() - t_stop < 1.0
    assert not th.alive


def test_restarts_coalesce_to_the_newest_spec(spec, threads):
    th = threads(spec, time_scale=5.0)
    for mass in (20.0, 30.0, 40.0):              # posted before the thread applies any
        th.post_restart(spec.with_overrides({"cart.mass": mass}))
    th.start()
    snap = wait_until(lambda: th.latest().run_id >= 1 and th.latest(), what="first run")
    assert snap.run_id == 1 and snap.model.mass == 40.0
    wait_until(lambda: th.latest().t > 2.0, what="t > 2 s")
    th.post_restart(spec.with_overrides({"cart.mass": 55.0}), received_at=time.perf_counter())
    snap = wait_until(lambda: th.latest().run_id == 2 and th.latest(), what="restart")
    assert snap.model.mass == 55.0 and snap.t < 1.0 and snap.restart_requested_at is not None


def test_invalid_parameters_show_the_message_and_keep_the_run(spec, threads):
    th = threads(spec)
    th.start()
    wait_until(lambda: th.latest().run_id == 1, what="first run")
    th.post_restart(spec.with_overrides({"cart.mass": -5.0}))
    snap = wait_until(lambda: th.latest().error and th.latest(), what="error message")
    assert "cart.mass" in snap.error and "-5.0" in snap.error
    assert snap.run_id == 1 and th.alive
    th.post_restart(spec)                         # a valid change clears it
    snap = wait_until(lambda: th.latest().run_id == 2 and th.latest(), what="recovery")
    assert snap.error is None


def test_a_stopped_run_is_shown_and_reset_recovers(spec, threads):
    th = threads(spec.with_overrides({"initial.cart_speed": 4.0}), time_scale=20.0)
    th.start()
    snap = wait_until(lambda: th.latest().stopped and th.latest(), what="run to stop")
    assert "left the plate" in snap.stopped and th.alive
    t_stop = snap.t
    time.sleep(0.2)
    assert th.latest().t == t_stop                # halted, still publishing
    th.post_restart(spec)
    snap = wait_until(lambda: th.latest().run_id == 2 and th.latest().t > 0.5 and th.latest(), what="reset")
    assert snap.stopped is None


def test_an_exception_in_the_simulation_is_caught_and_shown(spec, threads):
    calls = {"n": 0}

    def factory(model, stabilization):
        sim_ = Simulation(model, stabilization=stabilization)
        if model.mass == 13.0:
            def broken_step():
                calls["n"] += 1
                raise RuntimeError("boom in step")
            sim_.stepper.step = broken_step
        return sim_

    th = threads(spec.with_overrides({"cart.mass": 13.0}), simulation_factory=factory)
    th.start()
    snap = wait_until(lambda: th.latest().error and th.latest(), what="exception to show")
    assert "RuntimeError: boom in step" in snap.error and th.alive
    n = calls["n"]
    time.sleep(0.2)
    assert calls["n"] == n                         # the broken run is halted, not retried
    th.post_restart(spec)
    snap = wait_until(lambda: th.latest().run_id == 2 and th.latest().t > 0.2 and th.latest(), what="recovery")
    assert snap.error is None


def test_pause_step_and_time_scale(spec, threads):
    th = threads(spec, time_scale=5.0, playing=False)
    th.start()
    wait_until(lambda: th.latest().run_id == 1, what="first run")
    time.sleep(0.3)
    assert th.latest().t == 0.0 and not th.latest().playing
    th.post_step()
    wait_until(lambda: th.latest().t > 0, what="single step")
    assert th.latest().t == pytest.approx(spec.base.output.dt_out)
    th.post_time_scale(1000.0)                   # clamped to the range
    th.post_playing(True)
    wait_until(lambda: th.latest().playing, what="play")
    assert th.latest().time_scale == 100.0


def test_a_slow_simulation_says_it_cannot_keep_up(spec, threads):
    def slow(model, stabilization):
        sim_ = Simulation(model, stabilization=stabilization)
        step = sim_.stepper.step

        def slow_step():
            time.sleep(0.05)
            step()
        sim_.stepper.step = slow_step
        return sim_

    th = threads(spec, time_scale=50.0, simulation_factory=slow)
    th.start()
    snap = wait_until(lambda: th.latest().lagging and th.latest(), what="lagging flag")
    assert snap.rtf is None or snap.rtf < 50.0
    assert th.latest().published_at > 0
