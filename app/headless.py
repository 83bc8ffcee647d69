"""Headless mode: the runner without a server, writing the CSV and the Fig. 4 PNG."""
from __future__ import annotations

import argparse
import math
import signal
import sys
import warnings
from pathlib import Path

import numpy as np

from tricontact.sim import (estimate_error, build_model, run, drive_summary_lines as summary_lines, base_summary_lines,
                            channel_names, normal_force_events, column_selection, select_columns, write_csv,
                            plot_fig4, TRIG_METHODS, Scene, resonance_note, planned_end)

#: Exit status of a run stopped before t_end.
EXIT_STOPPED = 1



def run_headless(scene: Scene, args: argparse.Namespace) -> int:
    """Run ``scene`` to its ``output.t_end`` (or its drive's arrival); return the process exit status."""
    from tricontact.app.outputs import check_writable

    out = Path(args.out)                                      # unwritable outputs fail before the run
    check_writable("--out", out)
    if not args.no_plot:
        check_writable("--out", out.with_suffix(".png"))
    if getattr(args, "html", None):
        check_writable("--html", args.html)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = build_model(scene)
    for w in caught:
        print(f"tricontact: warning: {w.message}", file=sys.stderr)
    if scene.solver.method in TRIG_METHODS and (note := resonance_note(model, scene.solver.dt,
                                                                       scene.solver.trig_filter)):
        print(f"tricontact: note: {note}", file=sys.stderr)
    column_selection(channel_names(model), args.columns)     # a bad --columns fails before the run
    if getattr(args, "html", None):                           # a replay over its size cap fails before the run
        from tricontact.app.export import check_replay_options

        check_replay_options(scene, args.html_fps, args.html_grid, args.html_max_mb)
    t_end = planned_end(scene).t        # output.t_end, or the drive's arrival (the cap of a PD drive's)

    def progress(t: float, t_end: float) -> None:
        if not args.quiet:
            print(f"  t = {t:9.3f} s of {t_end:g} s ({100 * t / t_end:5.1f} %)", file=sys.stderr, flush=True)

    received: list[int] = []

    def on_signal(signum, _frame):
        received.append(signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        traj = run(model, progress=progress,
                   should_stop=lambda: received and f"{signal.Signals(received[0]).name} received")
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if scene.solver.method == "auto":
        print(f"method auto picked {traj.header['method']}")
    if getattr(args, "check_accuracy", False) and traj.finished and len(traj.t) > 1:
        estimate, how = estimate_error(traj)
        predicted = "" if math.isnan(traj.predicted_error) else f", predicted {traj.predicted_error:.2g} m"
        print(f"accuracy check: estimated error {estimate:.2g} m{predicted} (a second run: {how})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for path in ([out] if args.no_plot else [out, out.with_suffix(".png")]):
        verb = "replaced" if path.exists() else "wrote"
        if path.suffix == ".png":
            if len(traj.data):
                plot_fig4(traj, path, f"{scene.name}: {scene.description}")
        else:
            write_csv(path, select_columns(traj, args.columns))
        print(f"{verb} {path}")
    if getattr(args, "html", None) and not received:
        from tricontact.app.export import write_replay

        html_path = Path(args.html)
        verb = "replaced" if html_path.exists() else "wrote"
        size, frames, _ = write_replay(scene, html_path, args.html_fps, args.html_grid, args.html_max_mb,
                                       progress=progress)
        print(f"{verb} {html_path} ({size / 1e6:.1f} MB, {frames} frames, {args.html_fps:g} per simulated second, "
              f"a {args.html_grid}-vertex grid; opens offline)")
    e = traj["energy"]
    drift = float(np.max(np.abs(e - e[0])) / abs(e[0])) if len(e) and e[0] != 0 else float("nan")
    res = float(np.max(traj["residual"])) if len(e) else float("nan")
    t_final = float(traj.t[-1]) if len(e) else 0.0
    if traj.ended == "arrival":
        print(f"crossing done: arrived at t = {traj.arrival_time:g} s, ran {t_final - traj.arrival_time:g} s after")
    print(f"t = {t_final:g} s of {t_end:g} s, energy drift {drift:.2e} (relative), "
          f"largest residual {res:.2e} m, cpu {traj.cpu_seconds:.2f} s")
    for ev in normal_force_events(traj) if len(e) > 1 else []:
        times = ev["sign_changes"]
        first = ", ".join(f"{x:.2f}" for x in times[:3]) + (" ..." if len(times) > 3 else "")
        print(f"foot {ev['foot']}: normal force changed sign {len(times)} times" + (f" (t = {first} s)" if len(times) else "")
              + f"; peak compression {ev['peak_compression']:.3g} N, peak tension {ev['peak_tension']:.3g} N")
    if "drive_force" in traj.names and len(e) > 1:     # the Mobile Transporter's move (tricontact.sim.bodies.drive)
        for line in summary_lines(traj, scene):
            print(line)
    if "base_work" in traj.names and len(e) > 1:       # a moving plate base (tricontact.sim.observables.base_energy)
        for line in base_summary_lines(traj):
            print(line)
    if not traj.finished:
        print(f"tricontact: run {traj.status}", file=sys.stderr)
        return 128 + received[0] if received else EXIT_STOPPED
    return 0
