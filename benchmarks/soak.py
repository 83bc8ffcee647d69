"""Soak: one simulated hour through the web app's simulation thread with the render loop publishing.

Starts the app in-process (:func:`tricontact.app.server.create_app`) on an ephemeral
127.0.0.1 port with the paper scene, one protocol-level websocket client draining
every frame (so viser serialises and sends as for a browser; no browser renders),
and runs until the simulation thread reaches ``--sim-seconds`` of simulated time
at ``--time-scale``.  Reports:

* memory: the process RSS at the start (after a warm-up) and end, and its slope
  (least squares over the samples after the warm-up), MB per wall minute and per
  simulated hour;
* energy drift: (E - E0) / |E0| of the app's readouts, largest |.| and final;
* frame publishing: frames/s mean, the minimum over 10 s windows, the longest gap
  between two published frames;
* the real-time factor achieved (simulated s per wall s) against the one asked;
* errors: the simulation thread's and the render loop's error slots at the end.

Not a test (a full run takes 3600 / time-scale wall seconds: 3 minutes at 20x):

    python -m benchmarks.soak                                  # 3600 s at 20x
    python -m benchmarks.soak --sim-seconds 120 --time-scale 20   # a short check
"""
from __future__ import annotations

import argparse
import math
import threading
import time

import numpy as np
import psutil

#: Wall-clock seconds of warm-up before the memory baseline (imports, first frames, viser buffers fill).
WARMUP = 10.0
#: Interval between two samples of memory, simulated time and energy, s of wall clock.
SAMPLE_PERIOD = 1.0
#: Window over which the minimum frame rate is taken, s of wall clock.
FPS_WINDOW = 10.0
#: Margin of wall clock beyond sim-seconds / time-scale before the soak gives up, factor
#: (a run that falls this far behind is reported as it stands).
WALL_MARGIN = 3.0
#: Plate grid of the soak, vertices per side (the app's default).
DEFAULT_GRID = 61


def _windowed_min_fps(frame_times: np.ndarray, t0: float, t1: float, window: float) -> float:
    """Smallest frames/s over consecutive ``window``-second windows of [t0, t1]."""
    edges = np.arange(t0, t1 - window + 1e-9, window)
    if len(edges) == 0:
        return math.nan
    counts = [np.count_nonzero((frame_times >= a) & (frame_times < a + window)) for a in edges]
    return min(counts) / window


def soak(sim_seconds: float, time_scale: float, grid: int, client: bool) -> dict:
    from tricontact.app.server import create_app
    from tricontact.app.sim_thread import energy_drift
    from tricontact.sim import load_scene

    from .app_frames import _drain_client

    app = create_app(load_scene("paper"), port=0, grid=grid, time_scale=time_scale)
    frame_times: list[float] = []
    render_once = app.scene_writer.render_once

    def timed_render_once() -> bool:           # instrumentation: when each new frame was published
        new = render_once()
        if new:
            frame_times.append(time.perf_counter())
        return new

    app.scene_writer.render_once = timed_render_once
    stop = threading.Event()
    drain = threading.Thread(target=_drain_client, args=(app.port, stop), daemon=True) if client else None
    if drain:
        drain.start()
    proc = psutil.Process()
    samples = []          # (wall, simulated t, RSS MB, drift)
    wall_start = time.perf_counter()
    deadline = wall_start + WALL_MARGIN * sim_seconds / time_scale + 2 * WARMUP
    errors = set()
    try:
        while time.perf_counter() < deadline:
            time.sleep(SAMPLE_PERIOD)
            snap = app.runner.latest()
            samples.append((time.perf_counter(), snap.t, proc.memory_info().rss / 2**20, energy_drift(snap)))
            for e in (snap.error, snap.stopped, app.scene_writer._error):
                if e:
                    errors.add(str(e))
            if snap.t >= sim_seconds or snap.stopped:
                break
        scale = app.runner.latest().time_scale
        alive = app.runner.alive and app.scene_writer.alive
    finally:
        stop.set()
        if drain:
            drain.join(2.0)
        app.close()
    s = np.array(samples)
    wall, t_sim, rss, drift = s[:, 0] - wall_start, s[:, 1], s[:, 2], s[:, 3]
    steady = wall >= WARMUP
    if np.count_nonzero(steady) < 3:
        steady = np.ones_like(wall, dtype=bool)
    slope = np.polyfit(wall[steady], rss[steady], 1)[0]          # MB per wall second
    i0 = int(np.argmax(steady))
    rtf = (t_sim[-1] - t_sim[i0]) / (wall[-1] - wall[i0])
    ft = np.array(frame_times) - wall_start
    ft_steady = ft[ft >= wall[i0]]
    gaps = np.diff(ft_steady) if len(ft_steady) > 1 else np.array([math.nan])
    finite = drift[np.isfinite(drift)]
    return {
        "sim_seconds": float(t_sim[-1]), "wall_seconds": float(wall[-1]), "time_scale": scale,
        "rss_start": float(rss[i0]), "rss_end": float(rss[-1]), "rss_max": float(rss.max()),
        "rss_slope_per_min": 60.0 * slope, "rss_slope_per_sim_hour": slope * 3600.0 / max(rtf, 1e-12),
        "drift_max": float(np.max(np.abs(finite))) if len(finite) else math.nan,
        "drift_end": float(finite[-1]) if len(finite) else math.nan,
        "fps_mean": (len(ft_steady) - 1) / (ft_steady[-1] - ft_steady[0]) if len(ft_steady) > 1 else math.nan,
        "fps_min_window": _windowed_min_fps(ft_steady, wall[i0], wall[-1], FPS_WINDOW),
        "gap_max": float(np.max(gaps)), "frames": len(frame_times),
        "rtf": rtf, "errors": sorted(errors), "alive": alive,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Soak the web app: memory, energy drift, frame steadiness, RTF.")
    p.add_argument("--sim-seconds", type=float, default=3600.0, help="simulated seconds to run (default: 3600)")
    p.add_argument("--time-scale", type=float, default=20.0,
                   help="simulated s per wall s, 0.1 to 100 (default: 20)")
    p.add_argument("--grid", type=int, default=DEFAULT_GRID, help=f"plate grid (default: {DEFAULT_GRID})")
    p.add_argument("--no-client", action="store_true", help="no draining websocket client")
    a = p.parse_args(argv)
    if not (a.sim_seconds > 0 and 0.1 <= a.time_scale <= 100):
        p.error("--sim-seconds must be > 0 and --time-scale within 0.1 .. 100")
    print(f"soak: paper scene, {a.sim_seconds:g} s simulated at {a.time_scale:g}x "
          f"(about {a.sim_seconds / a.time_scale:.0f} s wall), grid {a.grid}, "
          f"{'no client' if a.no_client else 'one draining websocket client'}", flush=True)
    r = soak(a.sim_seconds, a.time_scale, a.grid, not a.no_client)
    print(f"simulated {r['sim_seconds']:.0f} s in {r['wall_seconds']:.0f} s wall; "
          f"real-time factor {r['rtf']:.2f} (asked {r['time_scale']:.2f})")
    print(f"memory RSS {r['rss_start']:.1f} MB after {WARMUP:g} s warm-up -> {r['rss_end']:.1f} MB at the end "
          f"(max {r['rss_max']:.1f}); slope {r['rss_slope_per_min']:+.3f} MB/min = "
          f"{r['rss_slope_per_sim_hour']:+.2f} MB per simulated hour")
    print(f"energy drift |(E - E0)/E0| max {r['drift_max']:.2e}, at the end {r['drift_end']:+.2e}")
    print(f"frames published {r['frames']}: {r['fps_mean']:.1f} /s mean, {r['fps_min_window']:.1f} /s lowest "
          f"{FPS_WINDOW:g} s window, longest gap {1000 * r['gap_max']:.0f} ms")
    print(f"errors: {'; '.join(r['errors']) if r['errors'] else 'none'}; threads alive to the end: {r['alive']}")
    return 0 if r["alive"] and not r["errors"] and r["sim_seconds"] >= a.sim_seconds else 1


if __name__ == "__main__":
    raise SystemExit(main())
