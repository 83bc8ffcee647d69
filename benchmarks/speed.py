"""Speed: the right-hand side against the dense solve, cost against the number of modes, real-time factor.

``python -m benchmarks.speed [--modes 1,4,16,64,256,1024] [--out DIR]`` prints, in one process:

1. **Scaling**: per right-hand-side evaluation, the fast path
   (:func:`tricontact.sim.dynamics.eliminated.rhs`: :mod:`tricontact.sim.dynamics.fused` with the structured solve of
   :mod:`tricontact.sim.core.saddle_point`) beside the staged path with the dense (6 + NM)-square
   null-space solve (:func:`tricontact.sim.dynamics.eliminated.evaluate_staged`), and their ratio; and per
   simulated second, default runs of ``--t-scale`` s minus ``SHORT_FRACTION`` of it
   (CPU difference over the simulated-time difference; the dense path's figure measured up to ``--dense-run-max`` modes and
   estimated above it from its evaluation count, marked ``~``).  Draws both against NM,
   log-log, to ``DIR/speed_scaling.png``.
2. **Real-time factor** of the paper scene at default settings
   (``tricontact.sim.run``: projected DOP853 at the scene's tol, output channels every dt_out,
   the CSV written) against a plain baseline in the same command: the same model
   with scipy ``solve_ivp`` DOP853 on the staged right-hand side with the dense
   saddle-point solve, no projection, at :data:`BASELINE_TOL` (the tolerance that
   gives it the default path's error, found once with ``--calibrate``), channels X and
   w_mid every dt_out, a CSV written.  Protocol: CPU of a ``--t-long`` run minus a
   ``--t-short`` run (start-up cancels); errors in X and w_mid against a tol
   :data:`REFERENCE_TOL` run of the fast path over ``--t-long``.
3. **The trigonometric method** (an integrator whose step is not bound by the top
   mode, :mod:`tricontact.sim.integrators.trig`; ``--trig paper,100,1024``) at each of the issue's three
   settings (:data:`TRIG_SETTINGS`): real-time factor by the same protocol (whole
   ``tricontact.sim.run`` with every channel every dt_out and the CSV, long minus short run), its
   errors in X and w_mid against a tol :data:`REFERENCE_TOL` run of the same length, its
   energy drift and largest residual; beside it, in the same command, the default path
   (projected DOP853, fast right-hand side) at the loosest of :data:`TRIG_BASELINE_TOLS`
   whose error is at most the trig run's, and for the paper scene also the plain baseline
   (dense solve) matched the same way.  The first ``trig`` run of each setting loads the
   compiled kernel and is not timed.  ``--trig paper`` is the default, so that ``python -m
   benchmarks.speed`` prints the paper scene's fastest accurate setting beside the plain
   baseline (``--trig ''`` skips it).  ``--trig-scaling`` adds CPU per step of ``trig`` at
   :data:`TRIG_SCALING_DT` for each ``--modes``, stepping only, per kernel, and draws it against
   NM (log-log) to ``DIR/trig_scaling.png``.

BLAS is pinned to one thread before numpy is imported.  Figures only; nothing is asserted.
"""
from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

#: Tolerance of the plain baseline (solve_ivp DOP853, dense solve) that matches the
#: default path's error over 1000 s of the paper scene; from ``--calibrate`` (README).
BASELINE_TOL = 1e-9
#: Baseline tolerances ``--calibrate`` tries, loosest first.
CALIBRATION_TOLS = (1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
#: Tolerance of the tight reference run the errors are measured against.
REFERENCE_TOL = 1e-13
#: Absolute tolerance per unit of relative tolerance in the baseline (as ``tricontact.sim.integrators.stepper``).
BASELINE_ATOL_PER_RTOL = 1e-2
#: CPU seconds each per-evaluation timing aims to take (repeats adapt to it).
TIMING_BUDGET = 0.3
#: The short run of a scaling figure, as a fraction of the long one.
SHORT_FRACTION = 0.2
#: Output samples of a scaling run (a few: the figure is about the stepping).
SAMPLES_PER_RUN = 20
#: Repeats of each timing; the smallest is kept (the least disturbed by other processes).
TIMING_REPEATS = 5
#: The trigonometric method at its three benchmark settings: key -> (modes, t_long, t_short,
#: method, dt in s).  dt: the largest tried whose errors in X and w_mid stay below 1e-6 m over
#: t_long (docs/speed.md has the sweeps: 4 modes over 1000 s, trig4 at 0.2 s gives 6.8e-6 m,
#: at 0.1 s 4e-7 m; 100 modes, trig at 0.1 s 1.9e-6 m, 0.05 s 4.9e-7 m; 1024 modes, trig at
#: 0.1 s 1.3e-6 m, 0.05 s 8.6e-7 m).
TRIG_SETTINGS = {"paper": (4, 1000.0, 100.0, "trig4", 0.1),
                 "100": (100, 20.0, 4.0, "trig", 0.05),
                 "1024": (1024, 5.0, 1.0, "trig", 0.05),
                 # h Omega_max below pi: no step near a numerical resonance h Omega_k = k pi of any mode,
                 # the step for long runs (docs/speed.md: at dt 0.05 s the energy grows from ~20 s on)
                 "1024-long": (1024, 5.0, 1.0, "trig", 0.1 / 11)}
#: Tolerances tried for the DOP853 baselines of the trig figures, loosest first.
TRIG_BASELINE_TOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
#: Step of the trig scaling table, s (h Omega_max = 16 at 1024 modes).
TRIG_SCALING_DT = 0.05


def _blas_single_thread():
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return None
    return threadpool_limits(1)


def build(modes: int, **overrides):
    from tricontact.sim import build_model, load_scene
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # equal-frequency pairs cut at some NM
        return build_model(load_scene("paper").replace(**{"plate.modes": modes, **overrides}))


def dense_model(model):
    """The same model routed through the staged path and the dense solve everywhere."""
    return dataclasses.replace(model, fused_path=False)


def cpu_per_call(fn, budget: float = TIMING_BUDGET) -> float:
    """Smallest CPU time of one call of ``fn()`` over :data:`TIMING_REPEATS` batches, s."""
    t0 = time.process_time()
    fn()
    one = max(time.process_time() - t0, 1e-6)
    number = max(1, int(budget / TIMING_REPEATS / one))
    best = np.inf
    for _ in range(TIMING_REPEATS):
        t0 = time.process_time()
        for _ in range(number):
            fn()
        best = min(best, (time.process_time() - t0) / number)
    return best


def scaling(modes_list, t_scale: float, dense_run_max: int):
    """Rows of the scaling table: per evaluation and per simulated second, fast and dense."""
    from tricontact.sim.dynamics.assembly import assemble
    from tricontact.sim.dynamics.eliminated import evaluate_staged, rhs
    rows = []
    for nm in modes_list:
        model = build(nm)
        y0, _ = assemble(model)
        fast = cpu_per_call(lambda: rhs(model, 0.0, y0))
        dense = cpu_per_call(lambda: evaluate_staged(model, y0, 0.0), budget=TIMING_BUDGET if nm < 512 else 1.0)
        tr, per_s = per_simulated_second(model, t_scale)
        nfev = tr.stepper.nfev
        if nm <= dense_run_max:
            per_s_dense, measured = per_simulated_second(dense_model(model), t_scale)[1], True
        else:   # the fast run's evaluations at the dense path's price
            per_s_dense, measured = per_s + nfev * (dense - fast) / t_scale, False
        rows.append(dict(modes=nm, fast_us=fast * 1e6, dense_us=dense * 1e6, ratio=dense / fast,
                         fast_cpu_per_s=per_s, dense_cpu_per_s=per_s_dense, dense_measured=measured,
                         steps=tr.stepper.nsteps, nfev=nfev, status=tr.status, ms_per_step=tr.cpu_per_step * 1e3))
        d = "" if measured else "~"
        print(f"{nm:5d} {fast * 1e6:10.1f} {dense * 1e6:12.1f} {dense / fast:8.1f}x "
              f"{per_s:12.4f} {d:>3}{per_s_dense:10.4f} {per_s_dense / per_s:8.1f}x "
              f"{tr.stepper.nsteps:7d} {tr.cpu_per_step * 1e3:9.2f} {1.0 / per_s:9.1f}x", flush=True)
    return rows


def per_simulated_second(model, t_end: float):
    """CPU s per simulated s: a ``t_end`` run minus a ``SHORT_FRACTION * t_end`` run (start-up cancels).

    Returns the long run's trajectory and the figure.
    """
    from tricontact.sim import run
    long_tr = run(model, t_end, dt_out=t_end / SAMPLES_PER_RUN)
    short_tr = run(model, SHORT_FRACTION * t_end, dt_out=t_end / SAMPLES_PER_RUN)
    cpu = long_tr.cpu_seconds - short_tr.cpu_seconds
    steps = max(long_tr.stepper.nsteps - short_tr.stepper.nsteps, 1)
    long_tr.cpu_per_step = cpu / steps
    return long_tr, cpu / ((1.0 - SHORT_FRACTION) * t_end)


def _save(fig, path: Path) -> Path:
    """Lay out, write (110 dpi) and close a chart; its path."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_scaling(rows, out: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    nm = np.array([r["modes"] for r in rows])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    a1.loglog(nm, [r["fast_us"] for r in rows], "o-", label="fast path (structured solve)")
    a1.loglog(nm, [r["dense_us"] for r in rows], "s--", label="staged path, dense solve")
    a1.loglog(nm, rows[-1]["fast_us"] * nm / nm[-1], ":", color="gray", label="slope 1 (~ NM)")
    a1.loglog(nm, rows[-1]["dense_us"] * (nm / nm[-1]) ** 3, "-.", color="silver", label="slope 3 (~ NM^3)")
    a1.set_xlabel("modes NM")
    a1.set_ylabel("CPU per evaluation (us)")
    a1.set_title("right-hand side")
    a1.legend()
    a2.loglog(nm, [r["fast_cpu_per_s"] for r in rows], "o-", label="fast path")
    a2.loglog(nm, [r["dense_cpu_per_s"] for r in rows], "s--", label="dense solve (open: estimated)")
    est = [r for r in rows if not r["dense_measured"]]
    if est:
        a2.loglog([r["modes"] for r in est], [r["dense_cpu_per_s"] for r in est], "s", mfc="white", color="C1")
    a2.set_xlabel("modes NM")
    a2.set_ylabel("CPU s per simulated s")
    a2.set_title("paper scene, default DOP853 + projection")
    a2.legend()
    return _save(fig, out / "speed_scaling.png")


def default_run(model, t_end: float, tol, out_dir: Path, columns: str | None = None):
    """``tricontact.sim.run`` at the given tol (None: the scene's), CSV (``columns``: as ``--columns``) written;
    returns (traj, CPU s)."""
    from tricontact.sim import run
    from tricontact.sim.io.trajectory import select_columns, write_csv
    t0 = time.process_time()
    traj = run(model, t_end, tol=tol)
    write_csv(out_dir / f"default_{t_end:g}.csv", select_columns(traj, columns))
    return traj, time.process_time() - t0


def baseline_run(model, t_end: float, tol: float, out_dir: Path):
    """The plain baseline: solve_ivp DOP853 on the staged RHS with the dense solve, no projection.

    The same output as the default path: every channel (:func:`tricontact.sim.observables.channels.channels`,
    through the staged functions) every dt_out, and the CSV.  Returns the trajectory,
    the CPU seconds of the whole run (assembly, integration, channels, CSV) and the
    number of right-hand-side evaluations.
    """
    from scipy.integrate import solve_ivp

    from tricontact.sim.dynamics.assembly import assemble
    from tricontact.sim.dynamics.eliminated import evaluate_staged
    from tricontact.sim.io.trajectory import Trajectory, write_csv
    from tricontact.sim.observables.channels import channel_names, channels
    from tricontact.sim.runner import sample_times
    t0 = time.process_time()
    dm = dense_model(model)
    y0, _ = assemble(dm)
    times = sample_times(t_end, model.scene.output.dt_out)
    sol = solve_ivp(lambda t, y: evaluate_staged(dm, y, t).derivative, (0.0, t_end), y0, method="DOP853",
                    t_eval=times, rtol=tol, atol=tol * BASELINE_ATOL_PER_RTOL)
    rows = np.array([channels(dm, t, y) for t, y in zip(sol.t, sol.y.T)])
    traj = Trajectory(channel_names(dm), rows, sol.message, sol.success, {"baseline": f"solve_ivp DOP853 tol {tol:g}"})
    write_csv(out_dir / f"baseline_{t_end:g}.csv", traj)
    return traj, time.process_time() - t0, sol.nfev


def realtime(t_long: float, t_short: float, tol, calibrate: bool, fast_tols=()):
    """Real-time factors of the default path and of the baseline, their errors and ratio."""
    from tricontact.sim import run
    model = build(4)
    print(f"\nreal-time factor, paper scene (4 modes), CPU({t_long:g} s run) - CPU({t_short:g} s run); "
          f"errors over {t_long:g} s against a tol {REFERENCE_TOL:g} run", flush=True)
    ref = run(model, t_long, tol=REFERENCE_TOL)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        long_tr, cpu_long = default_run(model, t_long, tol, tmp)
        _, cpu_short = default_run(model, t_short, tol, tmp)
        err_fast = max(np.abs(long_tr["X"] - ref["X"]).max(), np.abs(long_tr["w_mid"] - ref["w_mid"]).max())
        rt_fast = (t_long - t_short) / (cpu_long - cpu_short)
        print(f"  default path (tol {tol if tol is not None else model.scene.solver.tol:g}): "
              f"real-time factor {rt_fast:8.1f}x  error {err_fast:.2e} m  "
              f"({long_tr.stepper.nsteps} steps, {long_tr.stepper.nfev} evaluations)", flush=True)
        tols = CALIBRATION_TOLS if calibrate else (BASELINE_TOL,)
        for btol in tols:
            base, cpu_bl, nfev = baseline_run(model, t_long, btol, tmp)
            err_b = max(np.abs(base["X"] - ref["X"]).max(), np.abs(base["w_mid"] - ref["w_mid"]).max())
            if calibrate:
                print(f"  calibration: baseline tol {btol:g}: error {err_b:.2e} m, CPU {cpu_bl:.2f} s", flush=True)
                if err_b <= err_fast:
                    break
        _, cpu_bs, _ = baseline_run(model, t_short, btol, tmp)
        rt_base = (t_long - t_short) / (cpu_bl - cpu_bs)
        print(f"  plain baseline (solve_ivp DOP853, dense solve, tol {btol:g}): real-time factor "
              f"{rt_base:8.1f}x  error {err_b:.2e} m  ({nfev} evaluations)")
        print(f"  ratio default / baseline: {rt_fast / rt_base:.2f}x")
        for ftol in fast_tols:          # looser settings of the default path, for the error budget
            tr_l, cpu_l = default_run(model, t_long, ftol, tmp)
            _, cpu_s = default_run(model, t_short, ftol, tmp)
            err = max(np.abs(tr_l["X"] - ref["X"]).max(), np.abs(tr_l["w_mid"] - ref["w_mid"]).max())
            rt = (t_long - t_short) / (cpu_l - cpu_s)
            print(f"  default path at --tol {ftol:g}: real-time factor {rt:8.1f}x  error {err:.2e} m  "
                  f"({tr_l.stepper.nsteps} steps; {rt / rt_base:.2f}x the baseline)", flush=True)
    return dict(rt_fast=rt_fast, err_fast=err_fast, rt_base=rt_base, err_base=err_b, baseline_tol=btol)


def trig_run(model, t_end: float, method: str, dt: float, out_dir: Path, columns: str | None = None,
             kernel: str = "auto"):
    """``tricontact.sim.run`` with the trigonometric method (inertial formulation, inner loop ``kernel``),
    CSV (``columns``) written; (traj, CPU s)."""
    from tricontact.sim import run
    from tricontact.sim.io.trajectory import select_columns, write_csv
    t0 = time.process_time()
    traj = run(model, t_end, method=method, dt=dt, formulation="inertial", stabilization="none", kernel=kernel)
    write_csv(out_dir / f"trig_{t_end:g}.csv", select_columns(traj, columns))
    return traj, time.process_time() - t0


def _err(traj, ref) -> float:
    n = min(len(traj["X"]), len(ref["X"]))
    return max(np.abs(traj["X"][:n] - ref["X"][:n]).max(), np.abs(traj["w_mid"][:n] - ref["w_mid"][:n]).max())


def _matched(runner, model, t_long, t_short, target, tmp):
    """The loosest of TRIG_BASELINE_TOLS whose error is <= target: (tol, error, real-time factor)."""
    for btol in TRIG_BASELINE_TOLS:
        tr, cpu_l = runner(model, t_long, btol, tmp)[:2]
        if tr["X"].size and _err(tr, target[0]) <= target[1]:
            break
    cpu_s = runner(model, t_short, btol, tmp)[1]
    return btol, _err(tr, target[0]), (t_long - t_short) / (cpu_l - cpu_s)


def trig_figures(keys, out_dir: Path, columns: str | None = None):
    """The three benchmark settings with the trigonometric method, each beside a matched DOP853 baseline
    (both writing the CSV columns ``columns``, every channel by default)."""
    from tricontact.sim import run
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for key in keys:
            nm, t_long, t_short, method, dt = TRIG_SETTINGS[key]
            model = build(nm)
            print(f"\n{method} --dt {dt:g}, {nm} modes (top {model.basis.frequencies.max():.1f} rad/s, "
                  f"h Omega_max {dt * model.basis.frequencies.max():.1f}): CPU({t_long:g} s) - CPU({t_short:g} s), "
                  f"every channel every {model.scene.output.dt_out:g} s, CSV written"
                  + (f" (columns {columns})" if columns else ""), flush=True)
            t0 = time.process_time()
            ref = run(model, t_long, tol=REFERENCE_TOL)
            print(f"  reference: DOP853 tol {REFERENCE_TOL:g}, {ref.stepper.nsteps} steps, "
                  f"CPU {time.process_time() - t0:.1f} s", flush=True)
            # The compiled kernel loads once per process (numba's cache; compiled on a cold cache):
            # a start-up cost paid before both timed runs, printed, so that long minus short cancels it.
            kernel = "numba"
            warm = trig_run(model, 2 * dt, method, dt, tmp, columns, kernel)[1]
            print(f"  first run in this process ({2 * dt:g} s simulated, the {kernel} kernel's load included): "
                  f"CPU {warm:.2f} s", flush=True)
            long_tr, cpu_l = trig_run(model, t_long, method, dt, tmp, columns, kernel)
            _, cpu_s = trig_run(model, t_short, method, dt, tmp, columns, kernel)
            err = _err(long_tr, ref)
            rt = (t_long - t_short) / (cpu_l - cpu_s)
            e = long_tr["energy"]
            print(f"  {method} ({kernel} kernel): real-time factor {rt:8.1f}x  error {err:.2e} m  energy drift "
                  f"{np.abs(e - e[0]).max() / e[0]:.1e} (relative)  residual {long_tr['residual'].max():.1e} m  "
                  f"({long_tr.stepper.nsteps} steps, {long_tr.stepper.nnewton} Newton iterations; {long_tr.status[:8]})",
                  flush=True)
            row = dict(key=key, modes=nm, method=method, dt=dt, rt=rt, err=err)
            btol, err_b, rt_b = _matched(lambda m, t, tol, d: default_run(m, t, tol, d, columns), model, t_long, t_short,
                                         (ref, err), tmp)
            print(f"  default path (projected DOP853, fast RHS) at tol {btol:g}: real-time factor {rt_b:8.1f}x  "
                  f"error {err_b:.2e} m;  {method} / default: {rt / rt_b:.2f}x", flush=True)
            row.update(default_tol=btol, default_rt=rt_b, default_err=err_b)
            if nm <= 16:        # the plain baseline (dense solve)
                ptol, err_p, rt_p = _matched(lambda m, t, tol, d: baseline_run(m, t, tol, d), model, t_long,
                                             t_short, (ref, err), tmp)
                print(f"  plain baseline (solve_ivp DOP853, dense solve) at tol {ptol:g}: real-time factor "
                      f"{rt_p:8.1f}x  error {err_p:.2e} m;  {method} / plain: {rt / rt_p:.2f}x", flush=True)
                row.update(plain_tol=ptol, plain_rt=rt_p, plain_err=err_p)
            rows.append(row)
    return rows


def trig_scaling(modes_list, dt: float = TRIG_SCALING_DT, t_end: float = 10.0):
    """CPU per step and per simulated second of ``trig`` (stepping only: batches of steps, no
    output) against NM, for the compiled kernel; rows for :func:`plot_trig_scaling`."""
    from tricontact.sim.runner import Simulation
    kernels = ("numba",)
    print(f"\ntrig at dt {dt:g} s: CPU per step (stepping only, {t_end:g} s simulated), against NM")
    print(f"{'NM':>5} {'h Omega_max':>12} {'Newton/step':>12}"
          + "".join(f" {k + ' us/step':>16} {k + ' real-time':>16}" for k in kernels))
    rows = []
    for nm in modes_list:
        model = build(nm)
        row = dict(modes=nm)
        for kernel in kernels:
            best = np.inf
            for _ in range(TIMING_REPEATS):
                sim = Simulation(model, t_end, method="trig", dt=dt, formulation="inertial",
                                 stabilization="none", kernel=kernel)
                st = sim.stepper
                buf = np.empty((1000, len(st.y)))
                st.advance_many(1, buf)                 # the kernel's load, outside the timing
                t0 = time.process_time()
                while st.status == "running":
                    if st.advance_many(len(buf), buf) == 0:
                        st.step()
                best = min(best, time.process_time() - t0)
            row[kernel] = best / (st.nsteps - 1)
            row["newton"] = st.nnewton / st.nsteps
        rows.append(row)
        print(f"{nm:5d} {dt * model.basis.frequencies.max():12.1f} {row['newton']:12.2f}"
              + "".join(f" {row[k] * 1e6:16.1f} {dt / row[k]:15.0f}x" for k in kernels), flush=True)
    return rows


def plot_trig_scaling(rows, dt: float, out: Path) -> Path:
    """CPU per step of ``trig`` against NM, log-log, with a slope-1 guide."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    nm = np.array([r["modes"] for r in rows])
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.loglog(nm, [r["numba"] * 1e6 for r in rows], "o-", label="trig, compiled kernel")
    top = rows[-1]["numba"] * 1e6
    ax.loglog(nm, top * nm / nm[-1], ":", color="gray", label="slope 1 (~ NM)")
    ax.set_xlabel("modes NM")
    ax.set_ylabel("CPU per step (us)")
    ax.set_title(f"trig at dt {dt:g} s, stepping only")
    ax.legend()
    return _save(fig, out / "trig_scaling.png")


#: The scenes table (--scenes): simulated time of the short and long runs per scene, s (the long one the
#: scene's own t_end where it is short enough to run twice), and the reference tol.
SCENES_T = {"mt-truss": (30.0, 130.0), "paper-flexible-cart": (10.0, 40.0), "paper-rotating-base": (10.0, 60.0)}
SCENES_T_DEFAULT = (20.0, 100.0)
SCENES_REFERENCE_TOL = 1e-12
#: Rows of the scenes table that are a shipped scene with other keys (the issue's FE-plate variant, and the
#: paper scene at 100 modes): name -> (scene, overrides).
SCENE_VARIANTS = {"paper (FE plate)": ("paper", {"plate.basis": "fe"}),
                  "paper (100 modes)": ("paper", {"plate.modes": 100})}
#: Runs of each length whose least CPU time is taken (a shared machine's noise only adds time: the paper
#: scene's 100 s take ~0.08 s, where one disturbance of 10 ms moved a single run's factor by 30 %).
SCENES_REPEATS = 3


def _marginal(model, t_short: float, t_long: float, repeats: int = SCENES_REPEATS, **options):
    """(long run, marginal real-time factor: (t_long - t_short) / (CPU long - CPU short), each CPU time the least
    of ``repeats`` runs)."""
    from tricontact.sim import run
    run(model, t_end=t_long, **options)            # warm-up: the compiled kernel's load (a long run's), caches
    short = min((run(model, t_end=t_short, **options) for _ in range(repeats)), key=lambda r: r.cpu_seconds)
    long = min((run(model, t_end=t_long, **options) for _ in range(repeats)), key=lambda r: r.cpu_seconds)
    cpu = long.cpu_seconds - short.cpu_seconds
    return long, (t_long - t_short) / cpu if cpu > 0 else float("inf")


def scenes_table(accuracy: float, names=None, repeats: int = SCENES_REPEATS) -> list[dict]:
    """Per shipped scene: the method ``auto`` picks for ``accuracy`` (m), its step, its error against a
    DOP853 tol 1e-12 run of the same scene (X, Y, Z, w_mid; eliminated formulation, projected), its
    marginal real-time factor, and the marginal real-time factor of the general path (``auto`` without
    a target: DOP853 at the scene's tol, projected; eliminated, or inertial where the scene's model has only that
    one, :func:`tricontact.sim.scenes.methods.general_formulation`)."""
    from tricontact.sim import FIXED_STEP, available_scenes, build_model, load_scene, run
    from tricontact.sim.scenes.methods import general_formulation
    rows = []
    for name in names or [*available_scenes(), *SCENE_VARIANTS]:
        shipped, overrides = SCENE_VARIANTS.get(name, (name, {}))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            # the general path: auto without a target (DOP853 at the scene's tol), eliminated, projected
            base = load_scene(shipped, overrides)
            scene = base.replace(**{"solver.method": "auto", "solver.formulation": general_formulation(base),
                                    "solver.stabilization": "projection"})
            t_short, t_long = SCENES_T.get(shipped, SCENES_T_DEFAULT)
            if 0 < scene.output.t_end <= t_long:         # a scene that ends (moving-load: its travel)
                t_short, t_long = scene.output.t_end / 5.0, scene.output.t_end
            fast_model = build_model(scene.replace(**{"solver.accuracy": accuracy}))
            general_model = build_model(scene)
            fast, rtf = _marginal(fast_model, t_short, t_long, repeats)
            general, rtf0 = _marginal(general_model, t_short, t_long, repeats)
            ref = run(general_model, t_end=t_long, tol=SCENES_REFERENCE_TOL)
        n = min(len(ref.t), len(fast.t))
        err = max(float(np.abs(fast[c][:n] - ref[c][:n]).max()) for c in ("X", "Y", "Z", "w_mid"))
        sv = fast.model.scene.solver
        step = f"dt {sv.dt:.4g} s" if sv.method in FIXED_STEP else f"tol {sv.tol:.2g}"
        rows.append(dict(scene=name, method=fast.method, step=step, error=err, rtf=rtf, rtf_general=rtf0,
                         finished=fast.finished))
        print(f"| {name} | {fast.method} | {step} | {err:.2g} | {rtf:.0f} | {rtf0:.0f} | {rtf / rtf0:.0f}x |",
              flush=True)
    return rows


#: The off-grid table (--off-grid): per mode count, the trig step that divides dt_out 0.1 s, the one that does not,
#: and the simulated time, s (1024 modes: the resonances' bound 0.1/11 s against 0.009 s).
OFF_GRID_SETTINGS = (("paper, 4 modes", "paper", {"plate.modes": 4}, 0.01, 0.009, 100.0),
                     ("paper, 100 modes", "paper", {"plate.modes": 100}, 0.01, 0.009, 100.0),
                     ("paper, 1024 modes", "paper", {"plate.modes": 1024}, 0.1 / 11, 0.009, 20.0),
                     # the MT's drive and damping: their work integrated between the samples (every 0.5 s)
                     ("mt-truss", "mt-truss", {}, 0.05, 0.045, 60.0),
                     ("paper-flexible-cart", "paper-flexible-cart", {}, 0.01, 0.009, 100.0))


def off_grid_table() -> list[dict]:
    """CPU of a whole run (steps, samples every 0.1 s, channels; the kernel loaded, least of
    :data:`SCENES_REPEATS`) with a ``trig`` step that divides dt_out against one that does not, whose samples
    fall between step ends (their dense output, from the batches since this stop)."""
    from tricontact.sim import build_model, load_scene, run
    rows = []
    for label, scene, overrides, dt_on, dt_off, t_end in OFF_GRID_SETTINGS:
        cpu = {}
        for dt in (dt_on, dt_off):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")          # equal-frequency pairs cut at some NM
                model = build_model(load_scene(scene, {**overrides, "solver.method": "trig", "solver.dt": dt,
                                                       "solver.formulation": "inertial", "solver.stabilization": "none",
                                                       "solver.kernel": "numba"}))
            run(model, t_end=min(t_end, 5.0))
            cpu[dt] = min(run(model, t_end=t_end).cpu_seconds for _ in range(SCENES_REPEATS))
        rows.append(dict(case=label, dt_on=dt_on, dt_off=dt_off, cpu_on=cpu[dt_on], cpu_off=cpu[dt_off]))
        print(f"| {label} | {t_end:g} s | {dt_on:.4g} s: {cpu[dt_on]:.3f} s | {dt_off:.4g} s: {cpu[dt_off]:.3f} s "
              f"| {cpu[dt_off] / cpu[dt_on]:.2f} | {t_end / cpu[dt_off]:.0f} |", flush=True)
    return rows


def main(argv=None) -> None:
    """Print the scaling table and the real-time factors; draw the scaling chart."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.speed", description=__doc__.split("\n")[0])
    ap.add_argument("--modes", default="1,4,16,64,256,1024",
                    help="comma-separated mode counts for the scaling table (default: %(default)s)")
    ap.add_argument("--t-scale", type=float, default=10.0,
                    help="simulated seconds of each scaling run, s (default: %(default)s)")
    ap.add_argument("--dense-run-max", type=int, default=16,
                    help="largest NM whose dense run is measured rather than estimated (default: %(default)s)")
    ap.add_argument("--t-long", type=float, default=1000.0, help="long run, s (default: %(default)s)")
    ap.add_argument("--t-short", type=float, default=100.0, help="short run, s (default: %(default)s)")
    ap.add_argument("--tol", type=float, default=None, help="tol of the default path (default: the scene's)")
    ap.add_argument("--fast-tols", default="1e-6,1e-4",
                    help="further tols of the default path to report (errors against the same reference; "
                         "default: %(default)s; '' for none)")
    ap.add_argument("--calibrate", action="store_true",
                    help="search the baseline tolerance that matches the default path's error")
    ap.add_argument("--skip-realtime", action="store_true", help="only the scaling table")
    ap.add_argument("--skip-scaling", action="store_true", help="only the real-time factors")
    ap.add_argument("--trig", default="paper",
                    help=f"trigonometric-method settings to run: comma-separated of {', '.join(TRIG_SETTINGS)} "
                         "(default: %(default)s, the fastest accurate setting of the paper scene beside the plain "
                         "baseline; '' for none)")
    ap.add_argument("--trig-scaling", action="store_true", help="CPU per step of trig against --modes")
    ap.add_argument("--columns", default=None,
                    help="CSV columns the --trig runs and their baselines write, as the CLI's --columns "
                         "(default: every channel)")
    ap.add_argument("--out", type=Path, default=Path("."), help="directory of the PNG (default: .)")
    ap.add_argument("--scenes", nargs="?", const="", default=None, metavar="NAMES",
                    help="only the table of every shipped scene and SCENE_VARIANTS (or the comma-separated NAMES) "
                         "at --accuracy: "
                         "method auto picks, step, error against DOP853 tol 1e-12, marginal real-time factor, "
                         "and the general path's")
    ap.add_argument("--accuracy", type=float, default=1e-9, help="accuracy target of --scenes, m (default 1e-9)")
    ap.add_argument("--repeats", type=int, default=SCENES_REPEATS,
                    help="--scenes: runs of each length whose least CPU time is taken (default: %(default)s; more on a "
                         "busy machine, where an A/B of a few per cent needs them)")
    ap.add_argument("--off-grid", action="store_true",
                    help="only the table of trig steps that divide dt_out against steps that do not")
    args = ap.parse_args(argv)
    limits = _blas_single_thread()
    if args.off_grid:
        print("| case | run | dividing step: CPU | non-dividing step: CPU | ratio | RTF of the latter |\n"
              "|---|---|---|---|---|---|")
        off_grid_table()
        return
    if args.scenes is not None:
        print(f"accuracy {args.accuracy:g} m; real-time factors marginal (long run minus short run, CPU)")
        print("| scene | method auto picked | step | error (m) | RTF | RTF general path | speed-up |\n|---|---|---|---|---|---|---|")
        scenes_table(args.accuracy, [n for n in args.scenes.split(",") if n] or None, args.repeats)
        return
    if not args.skip_scaling:
        modes = [int(m) for m in args.modes.split(",")]
        print("cost against NM (CPU, BLAS single-threaded); per evaluation in us, per simulated second in CPU s")
        print(f"{'NM':>5} {'fast us':>10} {'dense us':>12} {'ratio':>9} {'fast s/s':>12} {'dense s/s':>13} "
              f"{'ratio':>9} {'steps':>7} {'ms/step':>9} {'real-time':>10}")
        rows = scaling(modes, args.t_scale, args.dense_run_max)
        args.out.mkdir(parents=True, exist_ok=True)
        print(f"chart: {plot_scaling(rows, args.out)}")
    if not args.skip_realtime:
        realtime(args.t_long, args.t_short, args.tol, args.calibrate,
                 [float(x) for x in args.fast_tols.split(",")] if args.fast_tols else [])
    if args.trig_scaling:
        args.out.mkdir(parents=True, exist_ok=True)
        trig_rows = trig_scaling([int(m) for m in args.modes.split(",")])
        print(f"chart: {plot_trig_scaling(trig_rows, TRIG_SCALING_DT, args.out)}")
    if args.trig:
        trig_figures([k for k in args.trig.split(",") if k], args.out, args.columns)
    del limits


if __name__ == "__main__":
    main()
