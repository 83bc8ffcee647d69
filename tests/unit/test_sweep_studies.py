"""Studies: one default method everywhere, runs that end with the travel, a grid refused before it starts,
amplification and envelope metrics of a sweep."""
import math
import subprocess
import sys

import numpy as np
import pytest

from tricontact.sim import (DEFAULT_ACCURACY, HEADLESS_ACCURACY, InputError, SceneError, arrival_time, build_model,
                            default_accuracy, load_scene, planned_end, run)
from tricontact.sim.io.trajectory import read_csv
from tricontact.sim.sweep import ENVELOPE_BINS, ENVELOPE_KEY, InlineExecutor, check_points, parse_metric, run_point, sweep

#: A cheap moving-load: 15 modes (the physics test's set), the light cart over its whole 20 m crossing.
CHEAP = {"plate.modes": 15}


def test_a_prescribed_travel_arrives_at_its_end_station():
    sc = load_scene("moving-load", {"drive.speed": 4.0})
    assert arrival_time(sc) == pytest.approx(20.0 / 4.0, rel=1e-15)
    end = planned_end(sc)
    assert (end.kind, end.t, end.arrival, end.after) == ("arrival", 5.0, 5.0, 0.0)
    sc2 = sc.replace(**{"output.after_arrival": 2.0})
    assert planned_end(sc2).t == 7.0
    assert planned_end(sc2, t_end=3.0) == planned_end(sc2.replace(**{"output.end": "t_end", "output.t_end": 3.0}))
    assert math.isnan(arrival_time(load_scene("paper")))
    mt = load_scene("mt-truss")
    assert arrival_time(mt.replace(**{"drive.mode": "prescribed"})) > mt.drive.t_start   # the trapezoid's rest
    assert planned_end(mt.replace(**{"output.end": "arrival"})).kind == "settle"         # a PD drive: found in the run


@pytest.mark.parametrize("key,value,words", [
    ("output.end", "never", "must be one of t_end, arrival"),
    ("output.after_arrival", -1.0, "must be finite and >= 0"),
    ("drive.end_station", 24.0, "off the rails"),
    ("drive.end_station", 0.25, "lies behind the start"),
])
def test_bad_end_keys_are_refused_by_name(key, value, words):
    with pytest.raises(SceneError) as err:
        load_scene("moving-load", {key: value})
    assert err.value.parameter == key and err.value.value == value and words in str(err.value)


def test_an_arrival_needs_a_travel_that_ends():
    with pytest.raises(SceneError, match="output.end = 'arrival': needs a drive"):
        load_scene("paper", {"output.end": "arrival"})
    with pytest.raises(SceneError, match="drive.end_station"):
        load_scene("moving-load", {"drive.end_station": 0.0})


def test_the_run_ends_clean_on_arrival_and_says_why():
    sc = load_scene("moving-load", {**CHEAP, "drive.speed": 5.0, "output.after_arrival": 1.0})
    traj = run(build_model(sc))
    assert traj.finished and traj.ended == "arrival" and traj.arrival_time == pytest.approx(4.0)
    assert traj.t[-1] == pytest.approx(5.0) and "crossing done" in traj.status
    assert traj.header["end"].startswith("arrival at t = 4 s (crossing done)")
    after = traj.t >= 4.0
    assert np.all(traj["s"][after] == pytest.approx(20.5, abs=1e-12))          # at rest at the end station
    given = run(build_model(sc), t_end=2.0)                                        # a time given wins
    assert given.ended == "t_end" and given.t[-1] == pytest.approx(2.0)


def test_default_accuracy_and_its_opt_outs():
    sc = load_scene("paper")
    assert DEFAULT_ACCURACY == "default"
    assert default_accuracy(sc) == HEADLESS_ACCURACY
    assert default_accuracy(sc, None) == 0.0 and default_accuracy(sc, 1e-6) == 1e-6
    assert default_accuracy(sc, given=("tol",)) == 0.0          # a tol asked for: DOP853 at it
    assert default_accuracy(sc.replace(**{"solver.accuracy": 1e-7})) == 1e-7
    with pytest.raises(InputError, match="accuracy"):
        default_accuracy(sc, "fast")
    m = build_model(sc)
    assert run(m, t_end=1.0).method == "trig4"                   # the fast core, as tricontact --headless
    assert run(m, t_end=1.0, accuracy=None).method == "dop853"   # the scene as written: a reference run
    assert run(m, t_end=1.0, tol=1e-10).method == "dop853"


def test_the_api_the_sweep_and_the_command_line_agree(tmp_path):
    """One scene, three ways in, each on its defaults (no method, step or end given): the same method, step and
    numbers over the same whole crossing."""
    over = {**CHEAP, "drive.speed": 5.0}
    traj = run(build_model(load_scene("moving-load", over)))
    row = run_point({"drive.speed": 5.0}, scene=load_scene("moving-load", CHEAP), metrics=("final:X", "max:w_mid"))
    out = tmp_path / "ml.csv"
    r = subprocess.run([sys.executable, "-m", "tricontact", "--headless", "--scene", "moving-load", "--set",
                        "plate.modes=15", "--set", "drive.speed=5", "--out", str(out), "--no-plot", "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    cli = read_csv(out)
    assert traj.method.startswith("trig") and cli.header["method"] == traj.header["method"]
    assert row["steps"] == traj.stepper.nsteps and row["t_reached"] == traj.t[-1] == cli.t[-1]
    assert row["final:X"] == traj["X"][-1] and row["max:w_mid"] == np.max(traj["w_mid"])
    np.testing.assert_allclose(cli["w_mid"], traj["w_mid"], rtol=0, atol=1e-12)     # the CSV's 17 digits


def test_a_grid_of_refused_points_stops_before_it_starts():
    with pytest.raises(InputError) as err:
        check_points("moving-load", [{"drive.speed": -1.0}, {"drive.speed": -2.0}])
    assert err.value.parameter == "drive.end_station" and "every point of the grid (drive.speed)" in str(err.value)
    check_points("moving-load", [{"drive.speed": -1.0}, {"drive.speed": 2.0}])     # one good point: it runs
    with pytest.raises(InputError, match="every point"):
        sweep({"drive.speed": [-1.0]}, executor=InlineExecutor(), scene="moving-load", t_end=None)


def test_a_speed_sweep_covers_every_crossing_with_amplification_and_envelope():
    rows = sweep({"drive.speed": [2.0, 5.0]}, executor=InlineExecutor(), scene=load_scene("moving-load", CHEAP),
                 metrics=["amplification:w_mid", "maxabs:w_mid"])      # each point its own crossing by default
    for r, v in zip(rows, (2.0, 5.0)):
        assert r["finished"] and r["t_reached"] == pytest.approx(20.0 / v)
        assert 0.5 < r["amplification:w_mid"] < 2.0       # against the closed form: tests/physics/test_moving_load.py
    row = run_point({"drive.speed": 5.0}, scene=load_scene("moving-load", CHEAP), t_end=None, envelope="w_mid",
                    metrics=("maxabs:w_mid",))
    hi, lo = map(np.array, row[ENVELOPE_KEY])
    assert hi.shape == lo.shape == (ENVELOPE_BINS,)
    assert np.nanmax(np.abs(np.r_[hi, lo])) == pytest.approx(row["maxabs:w_mid"], rel=1e-15)
    assert np.all(np.isnan(hi[:2]))                     # A1 never stood in the first half metre
    with pytest.raises(InputError, match="amplification is taken at w_mid"):
        parse_metric("amplification:X")


def test_a_pd_drive_arrives_when_it_has_settled():
    """mt-truss's PD move ends on its arrival: settled at the target (drive.settle_*), the hold kept after it."""
    sc = load_scene("mt-truss", {"output.end": "arrival", "output.after_arrival": 1.0})
    traj = run(build_model(sc))
    assert traj.finished and traj.ended == "arrival", traj.status
    from tricontact.sim.bodies.drive import move_metrics
    assert traj.arrival_time == move_metrics(traj, sc)["settling_time"]          # the same settled test
    assert traj.t[-1] == pytest.approx(traj.arrival_time + sc.drive.settle_hold)  # max(after, hold) after it
    assert "settled" in traj.status and traj.t[-1] < sc.output.t_end
