"""Web-app throughput: frames published per second, Python CPU share, restart latency.

Runs the app in-process on a free 127.0.0.1 port with a 101 x 101 plate and the
simulation at 1x, at 4 and at 256 modes, with one protocol-level websocket client
connected (it registers like a browser and drains every message, so viser's
serialise-and-send cost is included; no browser renders).  Prints, per mode count:

* frames published per second by the render loop (atomic blocks with a new snapshot);
* the achieved real-time factor of the simulation;
* Python CPU as a share of one core: the whole process, the simulation thread, the
  render loop, and the rest (viser's event loop and pool);
* restart latency, measured on the server: the cart-mass change arriving in the GUI
  callback to the first frame of the new run published (median and worst of a few);
* scrub latency, measured on the server: a timeline-slider move arriving in the GUI callback
  to the first frame that draws that instant of the history (median and worst of a few).

Targets: >= 30 frames/s at <= 25 % of one core; restart latency <= 0.5 s.

    python -m benchmarks.app_frames [--modes 4 256] [--grid 101] [--seconds 8] [--trig DT | --general] [--plain]

``--plain``: the steps run the kernel's plain Python source throughout, as the web UI steps them on a cold
cache until its background compile is done (``tricontact.sim.integrators.trig.load_kernel_in_background``).
"""
from __future__ import annotations

import argparse
import statistics
import threading
import time
import warnings

import psutil

#: Wall-clock seconds to let a run settle before measuring.
WARMUP = 2.0
#: Number of restarts timed per mode count, and the pause between them, s.
RESTARTS = 6
RESTART_GAP = 0.8
#: Timeline scrubs timed per mode count (target: the view within 0.2 s at 256 modes).
SCRUBS = 8


def _drain_client(port: int, stop: threading.Event) -> None:
    """A minimal viser client: register with a camera message, then read and drop every frame."""
    import msgspec
    import viser
    from websockets.sync.client import connect

    camera = {"type": "ViewerCameraMessage", "wxyz": [1, 0, 0, 0], "position": [0, -30, 20], "fov": 1.0,
              "near": 0.01, "far": 1000.0, "image_height": 480, "image_width": 640, "look_at": [12.5, 12.5, 0],
              "up_direction": [0, 0, 1]}
    with connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None) as ws:
        ws.send(msgspec.msgpack.encode(camera))
        while not stop.is_set():
            try:
                ws.recv(timeout=0.2)
            except TimeoutError:
                continue


def _thread_cpu(proc: psutil.Process) -> dict[int, float]:
    return {t.id: t.user_time + t.system_time for t in proc.threads()}


def measure(modes: int, grid: int, seconds: float, trig_dt: float | None = None,
            general: bool = False, plain: bool = False) -> dict[str, float]:
    """Run the app at ``modes`` and return the figures (see the module docstring): what ``python -m
    tricontact`` serves (``auto`` at the web UI's accuracy), or with ``trig_dt`` ``trig`` at that step (s)
    on the inertial formulation, or with ``general`` DOP853 at the web UI's tol (the UI before its accuracy);
    ``plain``: the kernel's plain source (the module docstring)."""
    from tricontact.app.run_request import VIEW_ACCURACY, VIEW_TOL
    from tricontact.app.server import create_app
    from tricontact.sim import load_scene
    from tricontact.sim.kernel import loading

    if plain:       # as while a background load is under way: the steps take the plain source, none is loaded
        if loading.ready:
            raise SystemExit("--plain: this process has the compiled kernel already")
        loading.background = "app_frames --plain"

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        keys = {"plate.modes": modes, "solver.tol": VIEW_TOL,             # what `python -m tricontact` serves
                "solver.accuracy": 0.0 if general else VIEW_ACCURACY}
        if trig_dt:
            keys.update({"solver.method": "trig", "solver.dt": trig_dt, "solver.formulation": "inertial",
                         "solver.stabilization": "none"})
        scene = load_scene("paper", keys)
    app = create_app(scene, port=0, grid=grid, time_scale=1.0)
    stop = threading.Event()
    client = threading.Thread(target=_drain_client, args=(app.port, stop), daemon=True)
    client.start()
    proc = psutil.Process()
    try:
        time.sleep(WARMUP)
        sim_id, render_id = app.runner._thread.native_id, app.scene_writer._thread.native_id
        cpu0, thr0, wall0 = proc.cpu_times(), _thread_cpu(proc), time.perf_counter()
        frames0, t_sim0 = app.scene_writer.stats.frames, app.runner.latest().t
        time.sleep(seconds)
        cpu1, thr1, wall1 = proc.cpu_times(), _thread_cpu(proc), time.perf_counter()
        frames1, t_sim1 = app.scene_writer.stats.frames, app.runner.latest().t
        dt = wall1 - wall0
        total = (cpu1.user + cpu1.system - cpu0.user - cpu0.system) / dt
        sim_cpu = (thr1.get(sim_id, 0) - thr0.get(sim_id, 0)) / dt
        render_cpu = (thr1.get(render_id, 0) - thr0.get(render_id, 0)) / dt
        n0 = len(app.scene_writer.stats.restart_latencies)
        for k in range(RESTARTS):
            app.gui.mass.value = 100.0 + k + 1          # as the GUI callback receives it
            time.sleep(RESTART_GAP)
        lat = app.scene_writer.stats.restart_latencies[n0:]
        time.sleep(RESTART_GAP)
        scrubs = _scrub(app)
    finally:
        stop.set()
        client.join(2.0)
        app.close()
    return {"modes": modes, "fps": (frames1 - frames0) / dt, "rtf": (t_sim1 - t_sim0) / dt,
            "cpu": 100 * total, "cpu_sim": 100 * sim_cpu, "cpu_render": 100 * render_cpu,
            "cpu_rest": 100 * (total - sim_cpu - render_cpu),
            "restart_median": statistics.median(lat) if lat else float("nan"),
            "restart_max": max(lat) if lat else float("nan"), "restarts": len(lat),
            "scrub_median": statistics.median(scrubs) if scrubs else float("nan"),
            "scrub_max": max(scrubs) if scrubs else float("nan")}


def _scrub(app) -> list[float]:
    """Scrub the timeline to :data:`SCRUBS` instants of the history, as the GUI callback receives a
    slider move; returns each request-to-frame-drawn time, s (the render loop's own measure)."""
    stats = app.scene_writer.stats
    span = app.runner.timeline.span()
    if span is None:
        return []
    n0 = len(stats.view_latencies)
    for k in range(SCRUBS):
        n = len(stats.view_latencies)
        app.gui.view_t.value = span[0] + (k + 0.5) / SCRUBS * (span[1] - span[0])
        deadline = time.perf_counter() + 2.0
        while len(stats.view_latencies) == n and time.perf_counter() < deadline:
            time.sleep(0.005)
    app.gui.live.value = True
    return stats.view_latencies[n0:]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Frames per second, CPU share and restart latency of the web app.")
    p.add_argument("--modes", type=int, nargs="+", default=[4, 256], help="plate mode counts (default: 4 256)")
    p.add_argument("--grid", type=int, default=101, help="plate grid vertices per side (default: 101)")
    p.add_argument("--seconds", type=float, default=8.0, help="measuring window per mode count, s (default: 8)")
    p.add_argument("--trig", type=float, metavar="DT",
                   help="run the trig method at this step (s) on the inertial formulation instead of DOP853")
    p.add_argument("--general", action="store_true",
                   help="DOP853 at the web UI's tol (the general path) instead of auto at its accuracy")
    p.add_argument("--plain", action="store_true",
                   help="the kernel's plain Python source, as the web UI steps before its compiled kernel is ready")
    args = p.parse_args(argv)
    print(f"app_frames: {args.grid} x {args.grid} plate, time scale 1x, one draining websocket client, "
          f"{args.seconds:g} s window; CPU in % of one core ({psutil.cpu_count()} cores); "
          + (f"trig at dt {args.trig:g} s" if args.trig else "DOP853 at the app's tol" if args.general
             else "auto at the app's accuracy") + ("; the kernel's plain source" if args.plain else ""))
    print(f"{'modes':>5} {'frames/s':>9} {'rtf':>6} {'CPU':>6} {'sim':>6} {'render':>7} {'viser+':>7} "
          f"{'restart median / max (s)':>26} {'scrub median / max (ms)':>24}")
    for modes in args.modes:
        r = measure(modes, args.grid, args.seconds, args.trig, args.general, args.plain)
        print(f"{r['modes']:>5} {r['fps']:>9.1f} {r['rtf']:>6.2f} {r['cpu']:>5.1f}% {r['cpu_sim']:>5.1f}% "
              f"{r['cpu_render']:>6.1f}% {r['cpu_rest']:>6.1f}%   {r['restart_median']:>8.3f} / "
              f"{r['restart_max']:.3f} (n={r['restarts']})   {1e3 * r['scrub_median']:>8.1f} / "
              f"{1e3 * r['scrub_max']:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
