"""Clean stops, trajectory kept: a collapsing step size and the wall-time limit.

Each run must stop with its own ``RunStopped`` subclass, status ``"failed"``, a
message that says why and at what simulated time, and ``tricontact.sim.run`` must keep every
sample up to the stop (finite, on the regular grid).
"""
import re
import time

import numpy as np
import pytest

from tricontact.sim import LimitReached, StepSizeCollapse, build_model, run
from tricontact.sim.integrators.formulations import Formulation

#: Simulated time at which the contrived right-hand side jumps, s (off the 0.1 s output grid).
T_JUMP = 1.2345
#: Size of the jump in every derivative component: at the smallest step floating point
#: allows near T_JUMP (~1e-15 s) it still leaves a local error ~1e-7, far above atol 1e-11,
#: so DOP853 rejects down to its floor; it does not read the (contaminated) stage states.
JUMP = 1e8
#: Wall-time limit of the limited run, s (the paper scene needs far longer for t_end below).
WALL_LIMIT = 0.3
#: Allowance beyond the limit for the step in progress plus sampling and output, s.
WALL_SLACK = 2.0
#: Simulated end time of the limited run, s (a paper-scene run that long takes minutes).
LONG_T_END = 1e5

#: Relative precision of the time in a status line (printed with 6 significant digits).
STATUS_REL = 1e-5

_STOP_T = re.compile(r"stopped at t = ([0-9.eE+-]+) s: ")


def _stop_time(status: str) -> float:
    m = _STOP_T.search(status)
    assert m, status
    return float(m.group(1))


def _kept_up_to(tr, t_stop: float, dt_out: float) -> None:
    """Every sample of the regular grid up to the stop is there, and nothing after it: samples
    end within one output interval (plus the last step, which a limit discards) of ``t_stop``."""
    st = tr.stepper
    assert len(tr.t) >= 2 and tr.t[0] == 0.0
    assert np.allclose(np.diff(tr.t), dt_out)
    assert tr.t[-1] <= t_stop * (1 + STATUS_REL) < tr.t[-1] + dt_out + (st.t - st.t_old) + 1e-9
    assert np.all(np.isfinite(tr.data))


def test_a_collapsing_step_size_stops_cleanly(paper_scene, monkeypatch):
    original = Formulation.rhs

    def jumping_rhs(self, model, t, y):
        return np.full(len(y), JUMP) if t > T_JUMP else original(self, model, t, y)

    monkeypatch.setattr(Formulation, "rhs", jumping_rhs)
    model = build_model(paper_scene)
    tr = run(model, t_end=5.0, accuracy=None)        # DOP853's adaptive step, which collapses
    st = tr.stepper
    assert not tr.finished and st.status == "failed"
    assert isinstance(st.stopped, StepSizeCollapse), st.stopped
    assert "step size collapsed" in tr.status
    t_stop = _stop_time(tr.status)
    assert t_stop == pytest.approx(T_JUMP, abs=1e-5) and st.stopped.t == pytest.approx(T_JUMP, abs=1e-9)
    assert st.step_size < 1e-12                  # it really went down to the floor
    _kept_up_to(tr, t_stop, paper_scene.output.dt_out)
    with pytest.raises(RuntimeError):
        st.step()


@pytest.mark.timing
def test_the_wall_time_limit_stops_cleanly(paper_scene):
    model = build_model(paper_scene.replace(**{"solver.max_wall_time": WALL_LIMIT}))
    t0 = time.perf_counter()
    tr = run(model, t_end=LONG_T_END, accuracy=None)
    wall = time.perf_counter() - t0
    st = tr.stepper
    assert not tr.finished and st.status == "failed"
    assert isinstance(st.stopped, LimitReached), st.stopped
    assert f"reached solver.max_wall_time = {WALL_LIMIT:g} s" in tr.status
    t_stop = _stop_time(tr.status)
    assert 0.0 < t_stop < LONG_T_END and t_stop == pytest.approx(st.t, rel=STATUS_REL)
    assert WALL_LIMIT <= wall < WALL_LIMIT + WALL_SLACK
    _kept_up_to(tr, t_stop, paper_scene.output.dt_out)
    # The limit stops after a good step, so its samples are kept: the last is within one dt_out.
    assert t_stop - tr.t[-1] < paper_scene.output.dt_out + 1e-9
