"""Bad input: every scene parameter checked at load, with a message naming key and value;
runs that must stop stop cleanly, say why and when, and keep the trajectory so far."""
import numpy as np
import pytest

from tricontact.sim import (AssemblyError, ContactLeftPlate, LimitReached, NonFiniteState, SceneError,
                 SingularConstraints, build_model, load_scene, run)
from tricontact.sim.dynamics.eliminated import solve_saddle
from tricontact.sim.runner import Simulation
from tricontact.sim.scenes.scene import parse_override
from tricontact.sim.integrators.stepper import Stepper

BAD = [
    ("cart.mass", 0.0), ("cart.mass", -5.0), ("cart.mass", float("nan")), ("cart.mass", "heavy"),
    ("cart.inertia", [100.0, 100.0, -1.0]), ("cart.inertia", [1.0, 1.0, 5.0]), ("cart.inertia", [1.0, 2.0]),
    ("plate.youngs_modulus", 0.0), ("plate.youngs_modulus", float("inf")), ("plate.thickness", -0.01),
    ("plate.density", 0.0), ("plate.poisson_ratio", 0.5), ("plate.poisson_ratio", -1.0),
    ("plate.length_x", 0.0), ("plate.modes", 0), ("plate.modes", 2.5),
    ("plate.modes", 25369619094175396),                      # found by fuzzing: the mode tables filled memory
    ("cart.leg_b", [-2.0, -2.0, -1.0]),                      # coincident with A2
    ("cart.leg_c", [6.0, -2.0, -1.0]),                       # collinear with A2, B2
    ("cart.leg_b", [2.0, -1.0, -1.0]),                       # A2, B2 not along the rail
    ("rails.rail1_y", 30.0), ("rails.rail2_y", -1.0),
    ("initial.a1_x", -1.0), ("initial.a1_x", 23.0),          # A1 outside, B1 outside
    ("cart.leg_c", [0.0, 12.0, -1.0]),                       # C1 outside the plate
    ("initial.eta7", 1.0),                                   # mode not in the basis
    ("initial.cart_speed", 1.9e153), ("initial.eta_dot2", 1e9),   # found by fuzzing: energies overflow
    ("hinge.p_node", [30.0, 8.0, 0.0]), ("hinge.p_frame", "quaternion"),
    ("solver.method", "euler"), ("solver.tol", 0.0), ("output.dt_out", 0.0), ("solver.kernel", "fortran"),
    ("solver.trig_filter", "gauss"),
    ("plate.colour", "red"), ("colour", 1),
]


@pytest.mark.parametrize("key,value", BAD)
def test_bad_scene_values_name_the_parameter(key, value):
    with pytest.raises(SceneError) as info:
        load_scene("paper", {key: value})
    msg = str(info.value)
    assert msg.startswith(key.split(".")[0])
    shown = [repr(v) for v in (value if isinstance(value, list) else [value])]
    assert any(s in msg for s in shown), msg


def test_the_numba_kernel_without_numba_is_refused_by_name(monkeypatch):
    """solver.kernel = "numba" where numba is not installed: named at load, with the remedy."""
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "numba" else real(name, *a))
    with pytest.raises(SceneError, match=r"solver\.kernel = 'numba'.*not installed"):
        load_scene("paper", {"solver.kernel": "numba"})


def test_a_trig_filter_on_another_method_is_refused_by_name():
    from tricontact.sim import InputError
    with pytest.raises(InputError, match=r"solver\.trig_filter = 'average'.*not of dop853"):
        Simulation(build_model(load_scene("paper", {"solver.trig_filter": "average"})), 1.0, method="dop853")


def test_absurd_amplitude_fails_assembly_with_its_name():
    model = build_model(load_scene("paper", {"initial.eta1": 1e6}))
    with pytest.raises(AssemblyError, match=r"initial\.eta1 = 1000000\.0: .*did not converge"):
        Simulation(model)


def test_unknown_scene_and_override_syntax():
    with pytest.raises(SceneError, match="unknown scene"):
        load_scene("no-such-scene")
    with pytest.raises(SceneError, match="KEY=VALUE"):
        parse_override("cart.mass")
    assert parse_override("cart.inertia=[1, 2, 2]") == ("cart.inertia", [1, 2, 2])
    assert parse_override("solver.small_angle=true") == ("solver.small_angle", True)


def test_scene_round_trips_through_toml(paper_scene, tmp_path):
    path = tmp_path / "s.toml"
    changed = paper_scene.replace(**{"cart.mass": 42.0, "initial.eta3": 1.5})
    path.write_text(changed.to_toml())
    assert load_scene(path) == changed


def test_leg_leaving_the_plate_stops_cleanly(paper_scene):
    tr = run(build_model(paper_scene.replace(**{"initial.cart_speed": 1.0})), t_end=20.0)
    assert not tr.finished
    assert "B1" in tr.status and "left the plate" in tr.status
    t_stop = float(tr.status.split("t = ")[1].split(" s")[0])
    assert 10.5 < t_stop < 11.5                                   # B1 reaches x = 25 m
    assert tr.t[-1] <= t_stop < tr.t[-1] + 0.1 + 1e-9             # every sample up to the stop kept
    assert np.all(np.isfinite(tr.data))
    assert tr["xi2"][-1] <= 25.0


def test_step_limit_stops_cleanly(paper_scene):
    tr = run(build_model(paper_scene.replace(**{"solver.max_steps": 5})), t_end=100.0)
    assert not tr.finished and "solver.max_steps = 5" in tr.status
    assert 0 < tr.t[-1] < 100.0


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning", "ignore:overflow:RuntimeWarning")
def test_non_finite_state_stops_cleanly(paper_model, paper_y0):
    y = paper_y0.copy()
    y[paper_model.layout.v][6] = np.inf
    st = Stepper(paper_model, y, 0.0, 10.0)
    assert st.status == "failed" and isinstance(st.stopped, NonFiniteState)
    assert "non-finite" in str(st.stopped) and "t = 0" in str(st.stopped)
    # A state that turns non-finite in the right-hand side stops the same way.
    y = paper_y0.copy()
    y[paper_model.layout.v][6] = 1e200
    st = Stepper(paper_model, y, 0.0, 10.0)
    assert st.status == "failed" and isinstance(st.stopped, NonFiniteState), st.stopped
    assert "right-hand side" in str(st.stopped)
    with pytest.raises(RuntimeError):
        st.step()


def test_singular_constraint_jacobian_is_detected():
    M = np.eye(4)
    J = np.array([[1.0, 0, 0, 0], [2.0, 0, 0, 0]])
    with pytest.raises(SingularConstraints, match="singular") as info:
        solve_saddle(M, np.zeros(4), J, np.zeros(2), t=3.5)
    assert info.value.t == 3.5


def test_stop_reasons_are_run_stopped_subclasses():
    for cls in (ContactLeftPlate, LimitReached, NonFiniteState, SingularConstraints):
        exc = cls(1.25, "why")
        assert str(exc) == "stopped at t = 1.25 s: why"


def test_non_finite_output_stops_instead_of_being_written(paper_scene, monkeypatch):
    """A state whose channels overflow (found by fuzzing: a 1e153 m/s cart) stops the run cleanly."""
    import tricontact.sim.runner as runner

    real = runner.row
    monkeypatch.setattr(runner, "row", lambda model, t, out: real(model, t, out) * (np.inf if t >= 1.0 else 1.0))
    tr = run(build_model(paper_scene), t_end=3.0, accuracy=None)      # the single rows of DOP853's path
    assert not tr.finished and "output channel became non-finite" in tr.status
    assert np.all(np.isfinite(tr.data)) and tr.t[-1] == pytest.approx(0.9)
