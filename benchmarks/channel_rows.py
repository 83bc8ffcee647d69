"""CPU per sample of the inertial formulation's block evaluation: a run's output channels, and one state's rhs.

    python -m benchmarks.channel_rows [--scenes paper-fast,paper-fe-mesh,paper-flexible-cart,mt-truss]
                                      [--modes 4,64,256,1024] [--states 2000] [--repeats 5]

For each scene (and, on ``paper-fast``, each plate mode count of ``--modes``) a trig4 run (:data:`TRIG`)
gives ``--states`` states 0.1 s apart; the rows of them all, in the runner's blocks
(:func:`tricontact.sim.observables.channel_blocks.channel_rows`), are timed ``--repeats`` times and the least is
printed as us per sample; and the same functions at K = 1, the inertial formulation's right-hand side of one
state (:func:`tricontact.sim.dynamics.inertial.rhs_inertial`, what DOP853 calls on the general path), as us per
call (the least of ``--repeats`` loops of :data:`RHS_CALLS`).  The states are computed once, outside the timing.

``--compare-points``: the rows of the same states through the body's numpy point evaluation (the general runs',
:func:`tricontact.sim.bodies.surface_points.body_points`) and through the compiled step's (a trig run's,
:meth:`tricontact.sim.integrators.trig.TrigInertial.points`), alternated ``--repeats`` times in one process, the
least of each and their ratio.
"""
from __future__ import annotations

import os

from benchmarks.common import BLAS_THREAD_VARS

for _var in BLAS_THREAD_VARS:          # single-threaded BLAS, before numpy loads
    os.environ.setdefault(_var, "1")

import argparse
import time
import warnings

import numpy as np

from tricontact.sim import build_model, load_scene
from tricontact.sim.dynamics.inertial import rhs_inertial
from tricontact.sim.observables.channel_blocks import channel_rows
from tricontact.sim.runner import Simulation

#: Sample interval of the timed states, s.
DT_SAMPLE = 0.1
#: Calls of the right-hand side per timed loop.
RHS_CALLS = 500
#: The run giving the states: trig4 at 0.05 s on the inertial formulation.
TRIG = dict(method="trig4", dt=0.05, formulation="inertial", stabilization="none")


def trig_states(scene: str, overrides: dict, states: int):
    """The model, the trig run's formulation, ``times`` (K,) s and its states ``Y`` (K, n) (:data:`TRIG`)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")               # a mode count that splits a frequency pair
        model = build_model(load_scene(scene, overrides))
    sim = Simulation(model, **TRIG)
    times = DT_SAMPLE * np.arange(1, states + 1)
    Y = np.array([y for _, y in sim.states_at(times)])
    return model, sim.formulation, times[:len(Y)], Y


def per_sample(scene: str, overrides: dict, states: int, repeats: int) -> tuple[int, float, float]:
    """(states computed, least CPU per sample in us of the output rows of ``states`` states of a run, least CPU per
    call in us of the right-hand side at the last of them)."""
    model, formulation, times, Y = trig_states(scene, overrides, states)
    rows = formulation.output_rows                # a trig run's: TrigInertial's, channel_rows
    rows(model, times, Y)                             # the first call's imports and caches
    best = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        rows(model, times, Y)
        best = min(best, time.process_time() - t0)
    rhs = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        for _ in range(RHS_CALLS):
            rhs_inertial(model, float(times[-1]), Y[-1])
        rhs = min(rhs, (time.process_time() - t0) / RHS_CALLS)
    return len(Y), best / len(Y) * 1e6, rhs * 1e6


def points_ratio(scene: str, overrides: dict, states: int, repeats: int) -> tuple[int, float, float]:
    """(states, least CPU per sample in us of their rows through the numpy point evaluation, through the
    kernel's), alternated in this process."""
    model, formulation, times, Y = trig_states(scene, overrides, states)
    best = {None: np.inf, formulation.points: np.inf}
    for points in best:
        channel_rows(model, times, Y, points)         # the first call's imports and caches
    for _ in range(repeats):
        for points in best:
            t0 = time.process_time()
            channel_rows(model, times, Y, points)
            best[points] = min(best[points], time.process_time() - t0)
    numpy_us, kernel_us = (b / len(Y) * 1e6 for b in best.values())
    return len(Y), numpy_us, kernel_us


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.channel_rows", description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", default="paper-fast,paper-fe-mesh,paper-flexible-cart,mt-truss")
    ap.add_argument("--modes", default="4,64,256,1024", help="plate modes of the paper-fast rows")
    ap.add_argument("--states", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--compare-points", action="store_true",
                    help="time the rows through the numpy and the kernel's point evaluation (module docstring)")
    a = ap.parse_args(argv)
    if a.compare_points:
        print("| scene | modes | states | rows, numpy points, us | kernel points, us | ratio |\n"
              "|---|---|---|---|---|---|")
    else:
        print("| scene | modes | states | rows, us per sample | rhs, us per call |\n|---|---|---|---|---|")
    for scene in a.scenes.split(","):
        counts = [int(m) for m in a.modes.split(",")] if scene == "paper-fast" else [None]
        for nm in counts:
            keys, label = ({} if nm is None else {"plate.modes": nm}), ("scene" if nm is None else nm)
            if a.compare_points:
                n, numpy_us, kernel_us = points_ratio(scene, keys, a.states, a.repeats)
                print(f"| {scene} | {label} | {n} | {numpy_us:.1f} | {kernel_us:.1f} | {kernel_us / numpy_us:.2f} |",
                      flush=True)
                continue
            n, us, rhs = per_sample(scene, keys, a.states, a.repeats)
            print(f"| {scene} | {label} | {n} | {us:.1f} | {rhs:.0f} |", flush=True)


if __name__ == "__main__":
    main()
