"""The trig / trig4 kernel's batches (tricontact.sim.kernel) against its single steps.

``ConstrainedTrig.advance_many`` must leave a solver where that many ``_step_impl`` calls would, write the right
rows, stop at ``t_bound``, and stop *before* a step that would fail so that the next ``step()`` fails as it always
does; the web UI's steps run the kernel's plain source until the compiled one is loaded.  The step's physics is
checked against the general path in tests/physics/test_fast_core.py and test_trig*.py.  The first test in a
process compiles the kernel when its cache (``sim/kernel/__pycache__``) is cold.
"""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tricontact.sim.core.errors import ContactLeftPlate, InputError
from tricontact.sim import build_model, load_scene
from tricontact.sim.runner import Simulation
from tricontact.sim.integrators.stepper import METHOD_CLASSES
from tricontact.sim.integrators.trig import ConstrainedTrig
from tricontact.sim.integrators.trig_core import N_WORKS
from tests.physics.test_trig import model

#: A batch's states against single steps', and the plain source's against the compiled one's, per column relative
#: to 1 + the column's largest |value|: the same operations (LLVM may contract or reorder a sum; the step map
#: amplifies a one-ulp change).  The bound the numpy mirror was held to, kept.
KERNEL_MATCH = 1e-11
#: The multipliers (N) of the last step, relative to their largest |value|: Newton stops at
#: 1e-12 m / 1e-10 m/s, which fixes lambda only to ~1e-10 relative, while the states stay within KERNEL_MATCH.
LAM_MATCH = 3e-9
#: Newton iterations, batch against single steps, over a whole test run: the stopping and Jacobian-refresh tests
#: compare rounding-level residuals with thresholds, which may tip one borderline iteration.
NEWTON_SLACK = 2

TRIG = {"formulation": "inertial", "stabilization": "none"}
ROOT = Path(__file__).resolve().parents[2]


def needs_numba(kernel: str) -> None:
    if kernel in ("numba", "auto"):
        pytest.importorskip("numba")


def solvers(n_modes, method, dt, t_bound, kernels=("numba", "numba"), scene=None, track_work=False, **overrides):
    """Solvers of the same assembled start (inertial state), one per kernel: the paper scene with
    ``n_modes`` modes, or the shipped ``scene``; ``track_work``: the steps integrate the work."""
    for k in kernels:
        needs_numba(k)
    if scene is None:
        m = model(**{"plate.modes": n_modes, **overrides})
    else:
        m = build_model(load_scene(scene).replace(**overrides))
    y0 = np.array(Simulation(m, t_bound, method=method, dt=dt, **TRIG).stepper.y)
    cls = METHOD_CLASSES[method]
    return [cls(None, 0.0, y0, t_bound, dt=dt, model=m, kernel=k, track_work=track_work) for k in kernels]


def step_impl_loop(solver, n_steps: int) -> np.ndarray:
    """The reference: ``n_steps`` calls of ``_step_impl`` (``t_old`` as ``OdeSolver.step`` sets it)."""
    states = []
    for _ in range(n_steps):
        t = solver.t
        assert solver._step_impl()[0]
        solver.t_old = t
        states.append(solver.y.copy())
    return np.array(states)


def mismatch(a, b) -> float:
    """Largest |a - b| per column relative to 1 + that column's largest |b|."""
    b = np.atleast_2d(b)
    return float((np.abs(np.atleast_2d(a) - b) / (1.0 + np.abs(b).max(axis=0))).max())


@pytest.mark.parametrize("n_modes, method, dt, n_steps", [(4, "trig4", 0.1, 200), (100, "trig", 0.05, 100),
                                                        (4, "trig6", 0.5, 100)])
def test_a_batch_takes_the_single_steps(n_modes, method, dt, n_steps):
    """Every state, the Newton count and what the next step starts from (t, rows, multipliers)."""
    fast, ref = solvers(n_modes, method, dt, 100.0)
    out = np.empty((n_steps, fast.y.size))
    assert fast.advance_many(n_steps, 1, out) == (n_steps, n_steps, "")
    states = step_impl_loop(ref, n_steps)
    assert mismatch(out, states) <= KERNEL_MATCH
    assert abs(fast.nnewton - ref.nnewton) <= NEWTON_SLACK, (fast.nnewton, ref.nnewton)
    assert (fast.t, fast.t_old, fast._n, fast.carry.h_prev) == (ref.t, ref.t_old, ref._n, ref.carry.h_prev)
    assert fast.status == "running"
    assert mismatch(fast.dense_output()(fast.t - dt / 2), ref.dense_output()(ref.t - dt / 2)) <= KERNEL_MATCH
    assert np.array_equal(fast.y, out[-1]) and fast.carry.rows[0] is fast.y
    assert mismatch(fast.carry.rows[1], ref.carry.rows[1]) <= KERNEL_MATCH
    assert mismatch(fast.carry.G_prev, ref.carry.G_prev) <= KERNEL_MATCH
    assert np.abs(fast.carry.lam - ref.carry.lam).max() <= LAM_MATCH * np.abs(ref.carry.lam).max()
    # The next ordinary step continues from there (and has its dense output).
    fast.step()
    ref.step()
    assert mismatch(fast.y, ref.y) <= KERNEL_MATCH
    assert mismatch(fast.dense_output()(fast.t - dt / 2), ref.dense_output()(ref.t - dt / 2)) <= KERNEL_MATCH


@pytest.mark.parametrize("overrides", [{}, {"drive.enabled": False, "truss.damping_ratio": 0.0,
                                            "initial.eta_dot2": 0.05}])
def test_a_batch_takes_the_single_truss_steps(overrides):
    """mt-truss (the truss's in-plane mode components: material points, a modal part on every row; its
    damping; the MT's PD drive through its acceleration, cruise and first braking) and the free truss
    ringing without either: every state, the work the steps integrate, the Newton count, the dense
    output; and ``step()`` after the batch as after single steps."""
    fast, ref = solvers(None, "trig4", 0.05, 300.0, scene="mt-truss", track_work=True, **overrides)
    n = 300                                            # 15 s
    out, works = np.empty((n, fast.y.size)), np.empty((n, N_WORKS))
    assert fast.advance_many(n, 1, out, works) == (n, n, "")
    states, ref_works = [], []
    for _ in range(n):
        states.append(step_impl_loop(ref, 1)[0])
        ref_works.append(ref.works)
    assert mismatch(out, np.array(states)) <= KERNEL_MATCH
    assert mismatch(works, np.array(ref_works)) <= KERNEL_MATCH
    assert np.array_equal(fast.works, works[-1]) and mismatch(fast.works_old, ref.works_old) <= KERNEL_MATCH
    if overrides == {}:
        assert works[-1, 0] > 0.1 and works[-1, 1] > 0                   # the drive worked, the damping dissipated
    assert abs(fast.nnewton - ref.nnewton) <= NEWTON_SLACK, (fast.nnewton, ref.nnewton)
    assert mismatch(fast.dense_output()(fast.t - 0.02), ref.dense_output()(ref.t - 0.02)) <= KERNEL_MATCH
    for _ in range(3):
        fast.step()
        ref.step()
    assert mismatch(fast.y, ref.y) <= KERNEL_MATCH
    assert mismatch(fast.dense_output()(fast.t - 0.03), ref.dense_output()(ref.t - 0.03)) <= KERNEL_MATCH


@pytest.mark.parametrize("t_bound, n_expected", [(2.03, 21),          # a last step of 0.03 s
                                                 (2.0 + 1e-11, 20)])  # shorter than DT_SNAP dt: merged
def test_every_kth_state_is_recorded_and_the_batch_ends_on_t_bound(t_bound, n_expected):
    fast, ref = solvers(4, "trig", 0.1, t_bound)
    out = np.full((50 // 4, fast.y.size), np.nan)
    done, rows, reason = fast.advance_many(50, 4, out)
    assert (done, rows, reason) == (n_expected, n_expected // 4, "t_bound")
    assert fast.status == "finished" and fast.t == t_bound
    states = step_impl_loop(ref, n_expected)
    assert ref.t == t_bound and fast.t_old == ref.t_old
    assert mismatch(out[:rows], states[3::4]) <= KERNEL_MATCH
    assert np.isnan(out[rows:]).all()
    with pytest.raises(RuntimeError, match="finished"):
        fast.advance_many(1, 1, out)
    # Exactly the steps left: all done, no reason.
    again, = solvers(4, "trig", 0.1, t_bound, kernels=("numba",))
    assert again.advance_many(n_expected, 1, np.empty((n_expected, again.y.size))) == (n_expected, n_expected, "")
    assert again.status == "finished"


def test_a_batch_stops_before_a_step_whose_newton_iteration_fails():
    """docs/speed.md: at dt = 12 s the step's Newton iteration fails at t = 24 s (the third step)."""
    fast, ref = solvers(4, "trig", 12.0, 60.0)
    out = np.empty((10, fast.y.size))
    assert fast.advance_many(10, 1, out) == (2, 2, "newton")
    assert (fast.t, fast.t_old, fast.status) == (24.0, 12.0, "running")
    ref.step()
    ref.step()
    assert mismatch(fast.y, ref.y) <= KERNEL_MATCH
    assert abs(fast.nnewton - ref.nnewton) <= NEWTON_SLACK
    # The ordinary step redoes the failing step and fails as before.
    message, expected = fast.step(), ref.step()
    assert fast.status == ref.status == "failed" and message == expected and "Newton" in message
    assert fast.t == ref.t == 24.0


def test_a_batch_stops_before_a_foot_leaves_the_plate():
    """The stepper's next step then finds the crossing in that step's dense output, as without batches."""
    m = model(**{"initial.cart_speed": 1.0})
    batched = Simulation(m, 30.0, method="trig", dt=0.2, **TRIG).stepper
    single = Simulation(m, 30.0, method="trig", dt=0.2, **TRIG).stepper
    solver = batched._solver
    done, rows, reason = solver.advance_many(150, 1, np.empty((150, solver.y.size)))
    assert reason == "left plate" and 0 < done == rows < 150
    for _ in range(done):
        single.step()
    assert single.status == "running" and single.t == batched.t
    assert mismatch(batched.y, single.y) <= KERNEL_MATCH
    batched.step()
    single.step()
    assert batched.status == single.status == "failed"
    assert isinstance(batched.stopped, ContactLeftPlate) and "left the plate" in batched.stopped.reason
    assert batched.valid_until == pytest.approx(single.valid_until, abs=1e-9)


def test_a_batch_records_every_second_state_of_the_single_steps():
    batch, ref = solvers(16, "trig4", 0.2, 10.0, **{"initial.eta_dot2": 1.0})
    out = np.empty((25, batch.y.size))
    assert batch.advance_many(50, 2, out) == (50, 25, "")
    states = step_impl_loop(ref, 50)
    assert mismatch(out, states[1::2]) <= KERNEL_MATCH
    assert (batch.t, batch.t_old) == (ref.t, ref.t_old) and abs(batch.nnewton - ref.nnewton) <= NEWTON_SLACK


def test_a_batch_keeps_the_dense_output_of_its_last_step():
    """After a batch, the dense output of its last step is the one ``step()`` would have left (the
    samples between step ends of a batched run: ``Simulation.sample_blocks``, the work's quadrature)."""
    solver, ref = solvers(4, "trig4", 0.1, 10.0)
    solver.advance_many(3, 1, np.empty((3, solver.y.size)))
    step_impl_loop(ref, 3)
    for t in (solver.t - 0.07, solver.t - 0.05, solver.t):
        assert mismatch(solver.dense_output()(t), ref.dense_output()(t)) <= KERNEL_MATCH


def test_bad_arguments_are_refused():
    solver, = solvers(4, "trig", 0.1, 10.0, kernels=("numba",))
    with pytest.raises(ValueError, match="record_every"):
        solver.advance_many(10, 0, np.empty((10, solver.y.size)))
    with pytest.raises(ValueError, match="out"):
        solver.advance_many(10, 2, np.empty((4, solver.y.size)))
    with pytest.raises(InputError, match="solver.kernel"):
        ConstrainedTrig(None, 0.0, solver.y, 1.0, dt=0.1, model=solver.core.model, kernel="fortran")
    with pytest.raises(InputError, match="solver.kernel"):
        ConstrainedTrig(None, 0.0, solver.y, 1.0, dt=0.1, model=solver.core.model, kernel="numpy")


def run_python(code: str) -> None:
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          check=False)
    assert done.returncode == 0, done.stderr


def test_numba_is_imported_only_by_a_trig_run():
    """Other runs never pay numba's import: not importing sim, not a run of the scene's own solver (DOP853)."""
    run_python("""
import sys
from tricontact.sim import build_model, load_scene, run
m = build_model(load_scene("paper"))
run(m, t_end=0.5, accuracy=None)
assert "numba" not in sys.modules, "numba imported without a trig run"
""")


def test_the_web_uis_steps_run_the_plain_source_until_the_compiled_kernel_is_ready():
    """While a background load is under way (``load_kernel_in_background``, the web app's start: the caller does
    not wait, once per process) a solver's single steps run the kernel's plain Python source, and the compiled
    kernel once it is ready: the same steps to rounding as a solver that waited for it."""
    run_python(f"""
import numpy as np
from tricontact.sim import build_model, load_scene, load_kernel_in_background
from tricontact.sim.runner import Simulation
from tricontact.sim.integrators import trig
from tricontact.sim.kernel import loading
m = build_model(load_scene("paper"))
opts = dict(method="trig4", dt=0.1, formulation="inertial", stabilization="none")
used = []
run = trig.ConstrainedTrig._run_kernel
trig.ConstrainedTrig._run_kernel = lambda self, kernel, *a: used.append(kernel.__name__) or run(self, kernel, *a)
loading.background = "a load under way"
fast = Simulation(m, float("inf"), **opts).stepper
fast.step()
fast.step()
assert used == [loading.plain_copy().__name__] * 2 and used[0].endswith("_plain") and not loading.ready
loading.background = None
assert load_kernel_in_background(lambda text: None) and not load_kernel_in_background(lambda text: None)
loading.background.join(600)
assert loading.ready
for _ in range(5):
    fast.step()
assert used[-5:] == ["tricontact.sim.kernel"] * 5      # five single compiled steps
ref = Simulation(m, float("inf"), **opts).stepper
for _ in range(7):
    ref.step()
assert np.abs(fast.y - ref.y).max() <= {KERNEL_MATCH} * (1 + np.abs(ref.y).max())
""")


def test_without_numba_the_kernel_runs_as_plain_python():
    run_python("""
import sys
sys.modules["numba"] = None                      # numba's import now fails
import numpy as np
from tricontact.sim import kernel as trig_kernel
assert not trig_kernel.AVAILABLE and trig_kernel.IMPORT_ERROR
from tricontact.sim import build_model, load_scene
from tricontact.sim.runner import Simulation
from tricontact.sim.integrators.trig import ConstrainedTrig
m = build_model(load_scene("paper"))
y0 = Simulation(m, 1.0, method="trig", dt=0.1, formulation="inertial", stabilization="none").y0
s = ConstrainedTrig(None, 0.0, y0, 1.0, dt=0.1, model=m)
assert s.advance_many(20, 5, np.empty((4, y0.size))) == (10, 2, "t_bound")
""")


def test_the_kernel_cache_is_stamped_with_every_module_of_the_package(tmp_path):
    """A cached function holds the compiled code of what it calls in the package's other modules, so its cache's
    freshness is the whole package's: a copy of the package with one module edited no longer matches."""
    from tricontact.sim.kernel import common, step
    if not common.AVAILABLE:
        pytest.skip("numba is not installed")
    assert step._advance._cache._impl.locator.get_source_stamp() == common._package_stamp()
    run_python(f"""
import shutil, sys
from pathlib import Path
from tricontact.sim.kernel import common
copy = Path({str(tmp_path)!r}) / "kernel_copy"
shutil.copytree(Path(common.__file__).parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
sys.path.insert(0, str(copy.parent))
import kernel_copy.common as same
assert same._package_stamp() == common._package_stamp()
(copy / "points.py").write_text((copy / "points.py").read_text() + "\\n# edited\\n")
assert same._package_stamp() != common._package_stamp()
""")


def test_the_kernel_compiles_at_its_level_and_leaves_numba_s_own():
    """An entry's compile runs at ``KERNEL_OPT`` and puts numba's optimisation level back afterwards, also when the
    compile raises (a user's own numba code compiles at the level it chose)."""
    numba = pytest.importorskip("numba")
    from tricontact.sim.kernel import common

    before = numba.config.OPT
    seen = []

    def compile_signature(sig):
        seen.append(int(numba.config.OPT))
        if sig == "bad":
            raise ValueError(sig)
        return sig

    at_opt = common._at_kernel_opt(compile_signature)
    assert at_opt("ok") == "ok"
    with pytest.raises(ValueError):
        at_opt("bad")
    assert seen == [common.KERNEL_OPT] * 2 and numba.config.OPT == before and type(numba.config.OPT) is type(before)


@pytest.mark.parametrize("text", ["0", "4", "max", ""])
def test_a_kernel_level_out_of_range_is_refused_by_name(monkeypatch, text):
    """``TRICONTACT_KERNEL_OPT`` other than 1, 2, 3 is refused with the variable's name and value (level 0 leaves
    code numba cannot cache)."""
    from tricontact.sim.kernel import common

    monkeypatch.setenv("TRICONTACT_KERNEL_OPT", text)
    with pytest.raises(ValueError, match=f"TRICONTACT_KERNEL_OPT = {text!r}"):
        common._kernel_opt()
    monkeypatch.setenv("TRICONTACT_KERNEL_OPT", "2")
    assert common._kernel_opt() == 2


def test_the_kernel_level_is_part_of_the_cache_stamp():
    """A cache compiled at one level is not loaded at another: ``TRICONTACT_KERNEL_OPT`` enters the stamp."""
    import os

    from tricontact.sim.kernel import common

    code = "from tricontact.sim.kernel import common; print(common._package_stamp())"
    stamps = {level: subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                                    env=dict(os.environ, TRICONTACT_KERNEL_OPT=level)).stdout.strip()
              for level in {"1", "2", str(common.KERNEL_OPT)}}
    assert stamps["1"] != stamps["2"] and stamps[str(common.KERNEL_OPT)] == common._package_stamp()
