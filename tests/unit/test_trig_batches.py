"""Batched runs of the trigonometric methods: the same trajectories and stops as one step at a time.

``tricontact.sim.run`` advances ``trig``/``trig4`` in batches of steps (:meth:`tricontact.sim.runner.Simulation.sample_blocks`,
:meth:`tricontact.sim.integrators.stepper.Stepper.advance_many`) and computes the output channels of a whole block at
once (:func:`tricontact.sim.observables.channel_blocks.channel_rows`).  Neither may change a number beyond rounding, nor
how or when a run stops: each test runs the same scene with batching switched off (the
stepper reporting no step grid, so every sample comes from :meth:`Simulation.states_at`) and
compares.
"""
import warnings

import numpy as np
import pytest

from tricontact.sim import build_model, load_scene, run
from tricontact.sim import runner as runner_module
from tricontact.sim.observables import channel_blocks as trig_output
from tricontact.sim.observables.channels import row
from tricontact.sim.runner import Simulation
from tricontact.sim.integrators.stepper import Stepper
from tricontact.sim.observables.channel_blocks import channel_outputs, channel_rows

#: Batched against single-step runs, relative to 1 + |value| per column: the same steps, and
#: channels that differ only in the summation order of a block's einsums (measured 2e-15).
SAME_RUN = 1e-12
#: A block's channel rows against the same states one at a time (K = 1), relative to
#: 1 + |value|: the same arithmetic up to summation order (measured 4e-16).
SAME_ROWS = 1e-13

TRIG = dict(formulation="inertial", stabilization="none")


def model(**overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)            # 16 and 64 modes split a pair
        return build_model(load_scene("paper").replace(**overrides))


@pytest.fixture
def unbatched(monkeypatch):
    """Run with batching off: the stepper offers no step grid, so every sample is states_at's."""
    def off():
        monkeypatch.setattr(Stepper, "step_grid", lambda self: None)
    return off


def assert_same(a, b, tol=SAME_RUN):
    assert a.names == b.names
    assert a.status.split(" (")[0] == b.status.split(" (")[0], (a.status, b.status)
    assert a.data.shape == b.data.shape, (a.data.shape, b.data.shape)
    scale = 1.0 + np.abs(b.data).max(axis=0)
    worst = (np.abs(a.data - b.data) / scale).max(axis=0)
    assert worst.max() <= tol, (a.names[int(worst.argmax())], worst.max())


@pytest.mark.parametrize("n_modes, method, dt, dt_out, t_end", [
    (4, "trig4", 0.1, 0.1, 50.0),         # every step a sample
    (64, "trig", 0.05, 0.1, 10.0),        # every second step
    (4, "trig", 0.1, 0.25, 20.0),         # samples off the step grid: dense output, one at a time
    (4, "trig", 0.1, 0.1, 10.05),         # a last step shorter than dt, and a last sample off the grid
    (4, "trig6", 0.5, 0.1, 10.0),         # steps longer than dt_out: samples inside every step, the last's too
])
def test_batched_run_is_the_single_step_run(unbatched, n_modes, method, dt, dt_out, t_end):
    m = model(**{"plate.modes": n_modes, "initial.cart_speed": 0.05, "initial.eta_dot2": 1.0})
    batched = run(m, t_end=t_end, dt_out=dt_out, method=method, dt=dt, **TRIG)
    unbatched()
    single = run(m, t_end=t_end, dt_out=dt_out, method=method, dt=dt, **TRIG)
    assert batched.finished
    assert batched.stepper.nsteps == single.stepper.nsteps
    assert_same(batched, single)


def test_a_step_that_does_not_divide_dt_out_keeps_the_batched_path(unbatched, monkeypatch):
    """dt 0.03 s, samples every 0.1 s: every step runs in a batch, the samples between step ends from the
    dense output of the steps holding them (Stepper.advance_sampling); the run is the single-step run."""
    m = model(**{"initial.cart_speed": 0.05, "initial.eta_dot2": 1.0})
    batched_steps = []
    advance = Stepper.advance_many

    def counted(self, n_steps, out, *records):
        done = advance(self, n_steps, out, *records)
        batched_steps.append(done)
        return done

    monkeypatch.setattr(Stepper, "advance_many", counted)
    batched = run(m, t_end=10.0, dt_out=0.1, method="trig4", dt=0.03, **TRIG)
    assert sum(batched_steps) == batched.stepper.nsteps                  # every step batched
    assert len(batched_steps) < 0.1 * len(batched.t)                     # a batch holds many samples
    unbatched()
    single = run(m, t_end=10.0, dt_out=0.1, method="trig4", dt=0.03, **TRIG)
    assert batched.stepper.nsteps == single.stepper.nsteps
    assert_same(batched, single)


def test_samples_between_step_ends_on_the_truss_are_the_single_step_runs(unbatched, monkeypatch):
    """The truss, whose xi each sample recomputes from its configuration (the material points), undamped and
    without the MT's drive (work sources sample one at a time, by quadrature): dt 0.045 s against samples
    every 0.5 s, every step batched."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        m = build_model(load_scene("mt-truss", {"truss.damping_ratio": 0.0, "drive.enabled": False}))
    sampled = []
    advance_sampling = Stepper.advance_sampling

    def counted(self, times, n_steps, out):
        done, states = advance_sampling(self, times, n_steps, out)
        sampled.append(len(states))
        return done, states

    monkeypatch.setattr(Stepper, "advance_sampling", counted)
    opts = dict(t_end=3.0, method="trig", dt=0.045, **TRIG)
    batched = run(m, **opts)
    assert sum(sampled) == len(batched.t) - 1                            # all but t = 0 from the batches
    unbatched()
    single = run(m, **opts)
    assert batched.finished and batched.stepper.nsteps == single.stepper.nsteps
    assert_same(batched, single)


@pytest.mark.parametrize("batch_steps, dt_out", [(7, 0.3), (7, 2.0), (1, 0.2)])
def test_batches_of_any_length_give_the_same_run(unbatched, monkeypatch, batch_steps, dt_out):
    """Short batches, samples several batches apart (steps without a sample), batches of one."""
    m = model(**{"initial.cart_speed": 0.05})
    monkeypatch.setattr(runner_module, "BATCH_STEPS", batch_steps)
    batched = run(m, t_end=12.0, dt_out=dt_out, method="trig", dt=0.1, **TRIG)
    unbatched()
    single = run(m, t_end=12.0, dt_out=dt_out, method="trig", dt=0.1, **TRIG)
    assert_same(batched, single)


@pytest.mark.parametrize("kernel", ["auto"])
def test_a_foot_leaving_the_plate_stops_a_batched_run_as_a_single_step_run(unbatched, kernel):
    """The batch stops before the failing step; the stepper's own step finds the crossing."""
    m = model(**{"initial.cart_speed": 1.0})
    batched = run(m, t_end=30.0, dt_out=0.2, method="trig", dt=0.2, kernel=kernel, **TRIG)
    unbatched()
    single = run(m, t_end=30.0, dt_out=0.2, method="trig", dt=0.2, **TRIG)
    assert not batched.finished and "left the plate" in batched.status
    assert batched.stepper.valid_until == pytest.approx(single.stepper.valid_until, abs=1e-9)
    assert_same(batched, single, tol=SAME_RUN if kernel == "numpy" else 1e-9)


def test_newton_failure_and_step_limit_stop_a_batched_run_as_a_single_step_run(unbatched):
    m = model()
    bad = run(m, t_end=60.0, dt_out=12.0, method="trig", dt=12.0, **TRIG)
    m_lim = model(**{"solver.max_steps": 123})
    lim = run(m_lim, t_end=60.0, dt_out=0.1, method="trig", dt=0.1, **TRIG)
    unbatched()
    bad1 = run(m, t_end=60.0, dt_out=12.0, method="trig", dt=12.0, **TRIG)
    lim1 = run(m_lim, t_end=60.0, dt_out=0.1, method="trig", dt=0.1, **TRIG)
    assert "Newton" in bad.status and not bad.finished
    assert_same(bad, bad1)
    assert "max_steps = 123" in lim.status and lim.stepper.nsteps == 123
    assert_same(lim, lim1)


def test_a_stop_request_ends_a_batched_run_with_its_samples_kept():
    m = model()
    calls = []

    def should_stop():
        calls.append(1)
        return "test stop" if len(calls) > 3 else None
    tr = run(m, t_end=1000.0, dt_out=0.1, method="trig", dt=0.1, should_stop=should_stop, **TRIG)
    assert not tr.finished and "test stop" in tr.status
    assert len(tr.t) > 1 and np.all(np.diff(tr.t) > 0) and tr.t[-1] < 1000.0


@pytest.mark.parametrize("n_modes", [4, 64])
def test_block_channel_rows_are_the_rows_one_state_at_a_time(monkeypatch, n_modes):
    """channel_rows of K states (split into several blocks) against K calls of channel_outputs + row."""
    m = model(**{"plate.modes": n_modes, "initial.cart_speed": 0.3, "initial.eta_dot2": 3.0})
    sim = Simulation(m, 20.0, method="trig", dt=0.2, **TRIG)
    times, states = [], []
    for t, y in sim.states_at(np.arange(0.0, 20.0, 0.4)):
        times.append(t)
        states.append(y)
    monkeypatch.setattr(trig_output, "BLOCK_ELEMENTS", 9 * m.n_modes * 7)   # blocks of 7 states
    block = channel_rows(m, np.array(times), np.array(states))
    single = np.array([row(m, t, channel_outputs(m, y)) for t, y in zip(times, states)])
    scale = 1.0 + np.abs(single).max(axis=0)
    assert (np.abs(block - single) / scale).max() <= SAME_ROWS


def test_the_wall_clock_limit_stops_a_batched_run_after_its_good_steps():
    m = model(**{"solver.max_wall_time": 1e-9})
    tr = run(m, t_end=1000.0, dt_out=0.1, method="trig", dt=0.1, **TRIG)
    assert not tr.finished and "max_wall_time" in tr.status
    assert tr.t[-1] == pytest.approx(tr.stepper.t, abs=1e-9) and tr.t[-1] < 1000.0   # every step's sample kept
    assert np.all(np.diff(tr.t) == pytest.approx(0.1))
