"""Per-frame paint cost of a scene: CPU time of one :meth:`ScenePainter.paint` call, no client connected.

    python -m benchmarks.paint_cost [--scene mt-truss] [--grid 61] [--frames 300]

Builds the scene's model and assembled initial state, gives every mode an amplitude (so that every
drawn node moves from frame to frame and viser sends every update), sets a painter up on an
in-process viser server (127.0.0.1, ephemeral port, no browser) and times ``paint`` inside
``server.atomic()`` as the scene writer calls it, with the view the app opens with (the body's
registry exaggeration, deflection colours, forces and trace on).  Timed as the painting thread's
CPU time (``time.thread_time``: on a shared machine wall time also counts other processes' turns;
viser's event loop sends the messages in its own thread, not counted).  Prints the median and the
90th percentile per frame in ms, and the share of the 30 frames/s budget (33.3 ms) the median takes.
"""
from __future__ import annotations

import os

from benchmarks.common import BLAS_THREAD_VARS

for _var in BLAS_THREAD_VARS:
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

#: Frames painted before timing (first sends, caches), and the frame rate whose budget is reported, Hz.
WARMUP_FRAMES = 20
FRAME_RATE = 30.0
#: Amplitude of every mode in the painted frames, modal units (sqrt(kg) m, sqrt(kg m^2) rad): drawn
#: at the body's exaggeration it moves the picture by centimetres to decimetres, as a run does.
AMPLITUDE = 1.0


def measure(scene_name: str, grid: int, frames: int) -> dict[str, float]:
    """Paint ``frames`` frames of ``scene_name`` and return the median and p90 paint time (thread CPU), s."""
    import viser

    from tricontact.app.painter import Frame, ScenePainter, ViewSettings
    from tricontact.sim import body_of, build_model, cart_points_exact, cart_rotation, load_scene
    from tricontact.sim.dynamics.assembly import assemble

    scene = load_scene(scene_name)
    model = build_model(scene)
    y0, _ = assemble(model)
    q0, xi = y0[model.layout.q].copy(), y0[model.layout.xi].copy()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        painter = ScenePainter(server.scene, grid)
        with server.atomic():
            painter.setup(model)
        view = ViewSettings(exaggeration=body_of(scene).exaggeration[0], colour_limit=1e-6)
        trace = np.column_stack([np.linspace(20.0, 21.0, 200), np.full(200, 2.3)])
        rng = np.random.default_rng(0)
        times = []
        for k in range(WARMUP_FRAMES + frames):
            q = q0.copy()
            q[6:] = AMPLITUDE * np.sin(0.1 * k + np.arange(model.n_modes)) * 1e-3
            frame = Frame(model, q, xi, cart_points_exact(model, q), cart_rotation(model, q),
                          rng.normal(0.0, 10.0, (3, 3)), trace)
            t0 = time.thread_time()
            with server.atomic():
                painter.paint(frame, view)
            if k >= WARMUP_FRAMES:
                times.append(time.thread_time() - t0)
    finally:
        server.stop()
    return {"median": float(np.median(times)), "p90": float(np.percentile(times, 90))}


def main(argv: list[str] | None = None) -> int:
    """Print the paint cost of one scene."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default="mt-truss", help="shipped scene or TOML path (default: mt-truss)")
    p.add_argument("--grid", type=int, default=61, help="grid vertices along the body's longer side (default 61)")
    p.add_argument("--frames", type=int, default=300, help="frames timed (default 300)")
    args = p.parse_args(argv)
    r = measure(args.scene, args.grid, args.frames)
    print(f"{args.scene}, grid {args.grid}: paint {1e3 * r['median']:.3f} ms CPU median, {1e3 * r['p90']:.3f} ms p90 "
          f"per frame ({r['median'] * FRAME_RATE:.1%} of the {1e3 / FRAME_RATE:.1f} ms budget at "
          f"{FRAME_RATE:g} frames/s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
