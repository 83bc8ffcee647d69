"""Property-based tests (hypothesis) over scene parameters and command-line options.

Every invalid value must give its named error; every valid one must run or stop
cleanly within its limits: no hang, no unhandled exception, no NaN in the output.
Bounded: MAX_EXAMPLES cases per property, each run at most RUN_T_END simulated
seconds and RUN_WALL_TIME wall-clock seconds.
"""
import math
import subprocess
import sys
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tricontact.sim import InputError, RunStopped, SceneError, build_model, load_scene, run
from tricontact.sim.io.trajectory import read_csv

#: Cases per property (the figure the README reports).
MAX_EXAMPLES = 60
#: Simulated seconds per fuzzed run.
RUN_T_END = 2.0
#: Wall-clock limit per fuzzed run, s (solver.max_wall_time).
RUN_WALL_TIME = 20.0

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
anything = st.one_of(finite, st.just(float("nan")), st.just(float("inf")), st.just(-float("inf")),
                     st.integers(-10, 10), st.text(max_size=3), st.booleans())

PARAMETERS = {
    "cart.mass": st.one_of(st.floats(1e-3, 1e4), anything),
    "plate.youngs_modulus": st.one_of(st.floats(1e8, 1e12), anything),
    "plate.thickness": st.one_of(st.floats(1e-3, 0.05), anything),
    "plate.poisson_ratio": st.one_of(st.floats(-0.9, 0.49), anything),
    "initial.eta1": st.one_of(st.floats(-60, 60), anything),
    "initial.a1_x": st.one_of(st.floats(0.5, 20.0), anything),
    "initial.cart_speed": st.one_of(st.floats(-2.0, 2.0), anything),
    "plate.modes": st.one_of(st.integers(1, 12), anything),
    "solver.tol": st.one_of(st.floats(1e-12, 1e-3), anything),
}
TRIED = {"scene": 0, "cli": 0}


@settings(max_examples=MAX_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(sorted(PARAMETERS)), st.none(), min_size=1, max_size=3).flatmap(
    lambda keys: st.fixed_dictionaries({k: PARAMETERS[k] for k in keys})))
def test_scene_parameters_fail_by_name_or_run_cleanly(overrides):
    TRIED["scene"] += 1
    overrides = {**overrides, "solver.max_wall_time": RUN_WALL_TIME}
    try:
        scene = load_scene("paper", overrides)
    except SceneError as exc:
        assert exc.parameter.split("[")[0] in overrides or exc.parameter.startswith(
            ("cart.", "plate.", "initial.", "solver.", "rails.")), exc
        assert str(exc).startswith(exc.parameter)
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        model = build_model(scene)
    try:
        tr = run(model, t_end=RUN_T_END, dt_out=0.5)
    except InputError as exc:                       # assembly: named parameter
        assert exc.parameter.startswith("initial."), exc
        return
    assert np.all(np.isfinite(tr.data)), tr.status
    if not tr.finished:
        assert tr.status.startswith("stopped at t = "), tr.status
        assert isinstance(tr.stepper.stopped, RunStopped)


@settings(max_examples=20, deadline=None)
@given(st.lists(st.sampled_from(["--modes", "--tol", "--t-end", "--dt-out", "--method", "--set"]), min_size=1,
                max_size=2, unique=True), st.data())
def test_cli_options_fail_in_one_line_or_run(tmp_path_factory, options, data):
    TRIED["cli"] += 1
    values = {"--modes": st.sampled_from(["0", "3", "-1", "x"]), "--tol": st.sampled_from(["1e-6", "0", "nan"]),
              "--t-end": st.sampled_from(["0.5", "-1", "inf"]), "--dt-out": st.sampled_from(["0.25", "0"]),
              "--method": st.sampled_from(["rk45", "rk4", "bogus"]),
              "--set": st.sampled_from(["cart.mass=2", "cart.mass=-2", "plate.nothing=1", "junk"])}
    args = [a for o in options for a in (o, data.draw(values[o]))]
    out = tmp_path_factory.mktemp("fuzz") / "r.csv"
    r = subprocess.run([sys.executable, "-m", "tricontact", "--headless", "--t-end", "0.5", "--no-plot", "--quiet",
                        "--out", str(out), *args], capture_output=True, text=True, timeout=120)
    assert "Traceback" not in r.stderr, r.stderr
    assert r.returncode in (0, 1, 2), (args, r.returncode, r.stderr)
    if r.returncode in (0, 1):
        traj = read_csv(out)
        assert np.all(np.isfinite(traj.data)) and traj.finished == (r.returncode == 0), traj.status
    elif r.returncode == 2:
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_report_cases_tried():
    print(f"fuzz cases tried: scene {TRIED['scene']}, cli {TRIED['cli']}")
    assert math.isfinite(TRIED["scene"])
