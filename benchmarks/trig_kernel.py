"""CPU per step of trig / trig4 through the compiled kernel (tricontact.sim.kernel), and its start-up.

    python -m benchmarks.trig_kernel [--settings paper,100,1024,mt-truss] [--budget 1.0] [--no-compile]

For each benchmark setting (:data:`benchmarks.speed.TRIG_SETTINGS`: the paper scene with
4 modes, trig4 at dt 0.1 s over 1000 s; 100 modes, trig at 0.05 s over 20 s; 1024 modes, trig
at 0.05 s over 5 s) and the shipped mt-truss (:data:`SCENE_SETTINGS`: the truss's material points,
its damping and the MT's drive; trig4 at 0.05 s over 20 s, through the drive's start) a solver runs the setting's whole span from the assembled
state in one ``ConstrainedTrig.advance_many(n, 1, out)`` batch (every state recorded, as
``tricontact.sim.run`` batches); CPU per step, the smallest of up to :data:`REPEATS` runs (fewer once
``--budget`` s are spent), the kernel compiled or loaded before.  Stepping only: no output
channels, no CSV.  Also Newton iterations per step and the real-time factor of the stepping
alone (dt over CPU per step).

Then, unless ``--no-compile``, the kernel's start-up in fresh processes sharing a new,
empty ``NUMBA_CACHE_DIR``: the first compiles (cold cache), the second loads the cache;
each prints numba's import and its first batch of one step; a third compiles at numba's default
optimisation level (3) on a cache of its own, the baseline of the kernel's level
(``trig_kernel.common.KERNEL_OPT``), and the ratio of the two compiles is printed.
"""
from __future__ import annotations

import os

from benchmarks.common import BLAS_THREAD_VARS

for _var in BLAS_THREAD_VARS:          # single-threaded BLAS, before numpy loads
    os.environ.setdefault(_var, "1")

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.speed import TRIG_SETTINGS, build

#: Settings on a shipped scene as it is: (scene, t_end s, method, dt s).
SCENE_SETTINGS = {"mt-truss": ("mt-truss", 20.0, "trig4", 0.05)}
#: Timed runs per kernel and setting (fewer when one run exceeds the budget); the smallest is kept.
REPEATS = 3
#: The start-up measurement, run in a fresh process: numba's import, then one step.
STARTUP = """
import time
import numpy as np
t0 = time.perf_counter()
import numba  # noqa: F401
t1 = time.perf_counter()
from benchmarks.trig_kernel import solver
s = solver(4, "trig4", 0.1, "numba", 1.0)
t2 = time.perf_counter()
s.advance_many(1, 1, np.empty((1, s.y.size)))
print(t1 - t0, time.perf_counter() - t2)
"""


def solver(n_modes: int, method: str, dt: float, kernel: str, t_end: float, scene: str | None = None):
    """A ``ConstrainedTrig`` (or ``ConstrainedTrig4``) of the paper scene with ``n_modes`` (or of the
    shipped ``scene``) at its assembled inertial start, bound at ``t_end`` (s)."""
    from tricontact.sim import build_model, load_scene
    from tricontact.sim.runner import Simulation
    from tricontact.sim.integrators.trig import ConstrainedTrig, ConstrainedTrig4
    model = build(n_modes) if scene is None else build_model(load_scene(scene))
    y0 = np.array(Simulation(model, t_end, method=method, dt=dt, formulation="inertial",
                             stabilization="none").stepper.y)
    cls = ConstrainedTrig4 if method == "trig4" else ConstrainedTrig
    return cls(None, 0.0, y0, t_end, dt=dt, model=model, kernel=kernel)


def cpu_per_step(n_modes: int, method: str, dt: float, t_end: float, kernel: str,
                 budget: float, scene: str | None = None) -> tuple[float, float]:
    """Smallest CPU time per step (s) of the run from 0 to ``t_end`` in one ``advance_many``
    batch (a fresh solver each time, built outside the timing), and Newton iterations per step."""
    best, total = np.inf, 0.0
    for _ in range(REPEATS):
        s = solver(n_modes, method, dt, kernel, t_end, scene)
        n = round(t_end / dt)
        out = np.empty((n, s.y.size))
        t0 = time.process_time()
        done, _, reason = s.advance_many(n, 1, out)
        cpu = time.process_time() - t0
        assert done == n and s.status == "finished", (reason, s.t)
        best, total = min(best, cpu / n), total + cpu
        if total > budget:
            break
    return best, s.nnewton / n


def table(keys, budget: float):
    """Print CPU per step for each setting; returns the rows."""
    print(f"{'setting':>8} {'method':>6} {'dt':>5} {'NM':>5} {'t_end':>6} {'Newton/step':>11} {'us/step':>9} "
          f"{'real-time':>10}")
    rows = []
    warm = solver(4, "trig", 0.1, "numba", 1.0)          # compile or load the kernel: not timed
    warm.advance_many(1, 1, np.empty((1, warm.y.size)))
    for key in keys:
        if key in SCENE_SETTINGS:
            scene, t_end, method, dt = SCENE_SETTINGS[key]
            nm = solver(None, method, dt, "numba", t_end, scene).core.nm
        else:
            (nm, t_end, _, method, dt), scene = TRIG_SETTINGS[key], None
        fast, newton = cpu_per_step(nm, method, dt, t_end, "numba", budget, scene)
        print(f"{key:>8} {method:>6} {dt:5g} {nm:5d} {t_end:6g} {newton:11.2f} {fast * 1e6:9.1f} {dt / fast:9.0f}x",
              flush=True)
        rows.append({"setting": key, "modes": nm, "method": method, "dt": dt, "newton": newton, "numba": fast})
    return rows


def startup():
    """Compile (cold cache) and cache-load times of the kernel, each in a fresh process; then, as the baseline in
    the same command, a cold compile at numba's default optimisation level 3 (``TRICONTACT_KERNEL_OPT``), and the
    ratio of the two compiles."""
    from tricontact.sim.kernel.common import KERNEL_OPT
    root = Path(__file__).resolve().parents[1]
    runs = (("cold cache (compiles)", KERNEL_OPT), ("cached", KERNEL_OPT), ("cold cache, level 3", 3))
    firsts = {}
    with tempfile.TemporaryDirectory() as cache:
        for label, level in runs:
            env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(cache) / f"opt{level}"),
                       TRICONTACT_KERNEL_OPT=str(level))
            done = subprocess.run([sys.executable, "-c", STARTUP], cwd=root, env=env, capture_output=True,
                                  text=True, check=True)
            imp, firsts[label] = (float(v) for v in done.stdout.split())
            print(f"  {label:22s}: LLVM level {level}, import numba {imp:.2f} s, first batch (1 step) "
                  f"{firsts[label]:.2f} s", flush=True)
    print(f"  cold compile at level {KERNEL_OPT} / at level 3: "
          f"{firsts[runs[0][0]] / firsts[runs[2][0]]:.2f}", flush=True)


def main(argv=None) -> None:
    """Print the table of CPU per step and the kernel's start-up times."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.trig_kernel", description=__doc__.split("\n")[0])
    settings = [*TRIG_SETTINGS, *SCENE_SETTINGS]
    ap.add_argument("--settings", default=",".join(settings),
                    help=f"comma-separated of {', '.join(settings)} (default: %(default)s)")
    ap.add_argument("--budget", type=float, default=2.0,
                    help="CPU seconds after which the repeats stop, per setting (default: %(default)s)")
    ap.add_argument("--no-compile", action="store_true", help="skip the start-up (compile / cache load) times")
    args = ap.parse_args(argv)
    from tricontact.sim import kernel
    if not kernel.AVAILABLE:
        sys.exit(f"numba is not available ({kernel.IMPORT_ERROR}): pip install numba")
    print("trig / trig4 stepping only (advance_many, every state recorded): CPU per step of the compiled kernel")
    table([k for k in args.settings.split(",") if k], args.budget)
    if not args.no_compile:
        print("kernel start-up, fresh processes on a new NUMBA_CACHE_DIR:")
        startup()


if __name__ == "__main__":
    main()
