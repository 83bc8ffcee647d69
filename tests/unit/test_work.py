"""The work of non-conservative sources (tricontact.sim.observables.energy_balance): the quadrature, the external power of a state,
the runner's pieces, a moving base with a drive, and a stopped run.

Each tolerance is a named constant with its reason."""
import numpy as np
import pytest

from tricontact.sim import Simulation, build_model, load_scene, run, sample_times
from tricontact.sim.observables.base_energy import base_power
from tricontact.sim.bodies.drive import rhs_breakpoints
from tricontact.sim.dynamics.eliminated import evaluate
from tricontact.sim.observables.energy_balance import (PIECE_PHASE, WORK_NODES, WorkSampler, external_power, fastest_frequency, gauss_legendre,
                      gauss_nodes, power_terms, work_sources)

#: The 4-node rule on a degree-7 polynomial of size ~1 on [0.3, 2.1]: exact up to rounding.
EXACT_TOL = 1e-13
#: Inertial energy balance of a moving base with a drive (paper-rotating-base with a 2 m move,
#: tol 1e-9, E_peak 136 J): the paper scene's relative energy bound 1e-10 of E_peak (measured 4.0e-11 J).
BASE_DRIVE_BALANCE = 1e-10 * 136.0


def _brisk(**over):
    """mt-truss with a brisk 1 m move and 5 % damping: the drive's and the damping's powers both sizeable."""
    return load_scene("mt-truss", {"drive.target": 21.0, "drive.acceleration": 0.05, "drive.top_speed": 0.05,
                                   "truss.damping_ratio": 0.05, "plate.modes": 4, **over})


def test_gauss_legendre_is_exact_to_degree_seven_and_calls_the_nodes_in_order():
    coeffs = np.random.default_rng(1).normal(size=8)
    calls = []

    def p(t):
        calls.append(t)
        return np.polyval(coeffs, t)

    a, b = 0.3, 2.1
    exact = np.polyval(np.polyint(coeffs), b) - np.polyval(np.polyint(coeffs), a)
    assert gauss_legendre(p, a, b) == pytest.approx(exact, abs=EXACT_TOL)
    assert calls == sorted(calls) and len(calls) == WORK_NODES and a < calls[0] and calls[-1] < b
    t, w = gauss_nodes(a, b)
    assert np.allclose(t, calls, rtol=0, atol=0) and w.sum() == pytest.approx(b - a, rel=1e-15)
    assert gauss_legendre(p, b, a) == 0.0 and len(calls) == WORK_NODES     # an empty piece: no call
    vector = gauss_legendre(lambda t: np.array([1.0, t]), a, b)            # arrays of powers too
    assert vector == pytest.approx([b - a, 0.5 * (b * b - a * a)], rel=1e-14)


def test_external_power_is_the_drive_less_the_damping():
    """At a state of the brisk move (ramp, truss ringing): P_ext = P_drive - P_damping, each term non-zero
    (1.6 W and 2e-5 W), so dropping either would change it; the base term is 0 on the fixed truss."""
    model = build_model(_brisk())
    t = 5.7
    y = Simulation(model, 10.0).advance_to(t)
    ld = evaluate(model, y, t).loads
    assert abs(ld.drive_power) > 1e-3 and ld.damping_power > 1e-9
    assert external_power(model, y, t) == ld.drive_power - ld.damping_power
    assert np.array_equal(power_terms(model, y, t), [0.0, ld.drive_power, ld.damping_power, 0.0])   # no [load]
    assert work_sources(model) == ("drive",)


def test_external_power_of_a_base_and_of_a_conservative_scene():
    model = build_model(load_scene("paper-rotating-base"))
    y = Simulation(model, 5.0).advance_to(3.0)
    assert work_sources(model) == ("base",)
    assert external_power(model, y, 3.0) == base_power(model, y, 3.0) != 0.0
    paper = build_model(load_scene("paper"))
    assert work_sources(paper) == () and external_power(paper, Simulation(paper).y0, 0.0) == 0.0


def test_runner_pieces_end_on_the_jumps_and_resolve_the_top_mode():
    model = build_model(load_scene("mt-truss"))
    sampler = WorkSampler(model, None, np.array([0.0]))
    omega = fastest_frequency(model)
    assert omega == pytest.approx(np.sqrt(model.omega2.max()))
    for a, b in [(14.7, 15.2), (204.5, 205.0), (100.0, 100.5)]:
        pieces = sampler._pieces(a, b)
        ends = [p[0] for p in pieces] + [pieces[-1][1]]
        assert ends[0] == a and ends[-1] == b and all(x < y for x, y in zip(ends[:-1], ends[1:]))
        assert all((y - x) * omega <= PIECE_PHASE * (1 + 1e-12) for x, y in pieces)
        assert all(c in ends for c in rhs_breakpoints(model) if a < c < b)
    # the rotating base's slow modes: one piece per output interval, as before
    base = build_model(load_scene("paper-rotating-base"))
    assert WorkSampler(base, None, np.array([0.0]))._pieces(0.1, 0.2) == [(0.1, 0.2)]
    assert fastest_frequency(build_model(load_scene("mt-truss", {"plate.frozen": True}))) == 0.0


def test_moving_base_with_a_drive_keeps_base_work_and_balances_the_total():
    """Both sources: base_work stays the integral of the base's power, external_work is all the work,
    and the inertial energy balances against the latter (not the former: the drive does 0.12 J)."""
    sc = load_scene("paper-rotating-base", {"drive.enabled": True, "drive.target": 12.0, "drive.t_start": 0.5,
                                            "drive.top_speed": 0.05, "drive.acceleration": 0.01, "drive.kp": 10.0,
                                            "drive.kd": 20.0, "drive.feedforward_mass": 100.0,
                                            "drive.max_force": 100.0, "output.t_end": 8.0, "output.dt_out": 0.5})
    model = build_model(sc)
    assert work_sources(model) == ("base", "drive")
    traj = run(model, accuracy=None)
    assert traj.finished, traj.status
    E, W, W_base = traj["energy_inertial"], traj["external_work"], traj["base_work"]
    assert np.max(np.abs(E - E[0] - W)) < BASE_DRIVE_BALANCE
    assert np.max(np.abs(W - W_base)) > 1e6 * BASE_DRIVE_BALANCE       # the drive's share is seen
    times = sample_times(2.0, 0.5)
    sampler = WorkSampler(model, Simulation(model, sc.output.t_end), times)     # the run's steps
    w_base = np.concatenate([works[:, 0] for _, _, works in sampler])
    assert np.array_equal(w_base, W_base[:len(times)])                  # the runner's column is this sampler's


def test_a_stopped_run_keeps_its_work_up_to_the_stop():
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 40 and "enough"

    model = build_model(_brisk(**{"output.t_end": 30.0}))
    traj = run(model, should_stop=stop, accuracy=None)
    assert not traj.finished and "enough" in traj.status
    assert 0 < len(traj.t) < 61 and np.all(np.isfinite(traj["external_work"]))
    assert traj.names[-1] == "external_work"
