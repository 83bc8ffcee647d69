"""The classical moving-load check: the scene moving-load against its closed form, light and heavy carts.

    python -m benchmarks.moving_load [--out DIR] [--speeds 0.5 2 5] [--masses 100 1000] [--modes 100]

Runs the shipped scene ``moving-load`` (the paper's plate, a cart carrying P = 10 N crossing 20 m
at a prescribed constant speed from a static start, no gravity) at each speed: with its light
cart (10 g), whose feet carry the load statically, so that the plate answers as to three point
forces P/4, P/4, P/2 moving at that speed, whose modal response has a closed form
(:mod:`tricontact.sim.observables.moving_force`, docs/moving-load.md); and with heavy carts (a moving
mass, ``--masses``, inertias mass x 1 m^2 as the paper's 100 kg cart), for which none exists.
Prints a table -- per speed the largest |w_mid - closed form| of the light cart, the dynamic
amplification (largest |w_mid| over the largest static midpoint deflection along the travel) of
the closed form, the light cart and each heavy cart, and the CPU -- and draws
``DIR/moving_load.png``: the midpoint deflection against the load's position (simulated and
closed form), the light cart's error, and the amplification against speed (the closed form on a
fine grid of speeds beside the simulated points).
"""
from __future__ import annotations

import os

from benchmarks.common import BLAS_THREAD_VARS

for _var in BLAS_THREAD_VARS:
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.common import markdown_table  # noqa: E402
from tricontact.sim.model import build_model  # noqa: E402
from tricontact.sim.observables import moving_force as mf  # noqa: E402
from tricontact.sim.runner import run  # noqa: E402
from tricontact.sim.scenes.scene import load_scene  # noqa: E402

#: Length of the crossing, m: A1 from initial.a1_x (0.5 m) to 20.5 m, B1 then at 24.5 m.
TRAVEL = 20.0
#: Speeds of the closed form's amplification curve, m/s (cheap: no simulation).
CURVE_SPEEDS = np.linspace(0.25, 10.0, 118)
#: Output samples per metre of travel (the amplification is a maximum over the samples).
SAMPLES_PER_METRE = 20


def scene_at(speed: float, mass: float | None = None, modes: int | None = None):
    """The moving-load scene at ``speed`` (m/s) over the whole travel; a heavy cart of ``mass`` kg."""
    over = {"drive.speed": speed, "output.t_end": TRAVEL / speed, "output.dt_out": 1.0 / (SAMPLES_PER_METRE * speed)}
    if mass is not None:
        over.update({"cart.mass": mass, "cart.inertia": [mass * 1.0] * 3})
    if modes is not None:
        over["plate.modes"] = modes
    return load_scene("moving-load", over)


def point_forces(scene):
    """Feet at t = 0 (x0 (3,), y (3,) m) and the static shares (3,) N of the load on them."""
    legs = np.array([scene.cart.leg_a, scene.cart.leg_b, scene.cart.leg_c])
    x0 = scene.initial.a1_x + legs[:, 0] - legs[0, 0]
    y = scene.rails.rail1_y + legs[:, 1] - legs[0, 1]
    return x0, y, mf.static_foot_loads(legs[:, :2], -scene.load.force[2])


def closed_form(model, scene, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """w_mid (T,) m of the closed form and of the quasi-static deflection at times t (s)."""
    x0, y, forces = point_forces(scene)
    v = scene.drive.speed
    eta = mf.modal_response(model.basis, x0, y, forces, v, t)
    quasi = mf.quasi_static_response(model.basis, x0, y, forces, v, t)
    return eta @ model.mid_row, quasi @ model.mid_row


def amplification(w: np.ndarray, static_peak: float) -> float:
    return float(np.max(np.abs(w)) / static_peak)


def run_all(speeds, masses, modes):
    """{speed: {"light": (traj, cpu), mass: (traj, cpu), "exact": w, "quasi": w, "model", "scene"}}."""
    out = {}
    for v in speeds:
        entry = {}
        for mass in (None, *masses):
            sc = scene_at(v, mass, modes)
            model = build_model(sc)
            t0 = time.process_time()
            traj = run(model)
            cpu = time.process_time() - t0
            if not traj.finished:
                print(f"{v:g} m/s, {mass or 'light'}: {traj.status}")
            entry["light" if mass is None else mass] = (traj, cpu)
            if mass is None:
                entry["model"], entry["scene"] = model, sc
                entry["exact"], entry["quasi"] = closed_form(model, sc, traj.t)
        out[v] = entry
    return out


def table(results, masses) -> tuple[list[str], list[list]]:
    head = ["speed (m/s)", "max abs(w_mid - closed form) (m)", "amplification: closed form", "light (10 g)",
            *(f"{m:g} kg" for m in masses), "balance rel (light)", "CPU light (s)"]
    rows = []
    for v, e in results.items():
        traj, cpu = e["light"]
        peak = float(np.max(np.abs(e["quasi"])))
        energy, work = traj["energy"], traj["external_work"]
        rows.append([v, float(np.max(np.abs(traj["w_mid"] - e["exact"]))), amplification(e["exact"], peak),
                     amplification(traj["w_mid"], peak),
                     *(amplification(e[m][0]["w_mid"], peak) for m in masses),
                     float(np.max(np.abs(energy - energy[0] - work)) / np.max(np.abs(energy))), cpu])
    return head, rows


def curve(model, scene) -> tuple[np.ndarray, np.ndarray]:
    """The closed form's amplification at :data:`CURVE_SPEEDS` (same mode set and travel)."""
    amp = []
    for v in CURVE_SPEEDS:
        t = np.linspace(0.0, TRAVEL / v, int(TRAVEL * SAMPLES_PER_METRE * 4) + 1)
        sc = scene.replace(**{"drive.speed": float(v), "output.t_end": float(TRAVEL / v)})
        w, quasi = closed_form(model, sc, t)
        amp.append(amplification(w, float(np.max(np.abs(quasi)))))
    return CURVE_SPEEDS, np.array(amp)


def plot(results, masses, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5))
    ax_w, ax_err, ax_amp, ax_heavy = axes.flat
    first = next(iter(results.values()))
    offset = 2.0                                    # the mass centre is 2 m ahead of A1 (the leg plan)
    for v, e in results.items():
        traj = e["light"][0]
        x = traj["s"] + offset
        line, = ax_w.plot(x, traj["w_mid"] * 1e3, lw=1.2, label=f"{v:g} m/s, simulated (10 g)")
        ax_w.plot(x, e["exact"] * 1e3, "k:", lw=1)
        ax_err.semilogy(x, np.abs(traj["w_mid"] - e["exact"]) + 1e-16, lw=1, color=line.get_color(), label=f"{v:g} m/s")
        for m, ls in zip(masses, ("--", "-.", ":")):
            ht = e[m][0]
            ax_heavy.plot(ht["s"] + offset, ht["w_mid"] * 1e3, ls=ls, lw=1, color=line.get_color(),
                          label=f"{v:g} m/s, {m:g} kg")
    ax_w.plot([], [], "k:", lw=1, label="closed form (same modes)")
    ax_w.plot(first["light"][0]["s"] + offset, first["quasi"] * 1e3, color="0.6", lw=0.8, label="quasi-static")
    ax_w.set_title("a) plate midpoint deflection, light cart (mm)", loc="left", fontsize=10)
    ax_err.set_title("b) |w_mid - closed form| (m)", loc="left", fontsize=10)
    ax_heavy.plot(first["light"][0]["s"] + offset, first["quasi"] * 1e3, color="0.6", lw=0.8, label="quasi-static")
    ax_heavy.set_title("d) midpoint deflection, heavy carts (moving mass) (mm)", loc="left", fontsize=10)
    speeds, amp = curve(first["model"], first["scene"])
    ax_amp.plot(speeds, amp, "k-", lw=1, label="closed form (moving force)")
    head, rows = table(results, masses)
    vs = [r[0] for r in rows]
    ax_amp.plot(vs, [r[3] for r in rows], "o", label="simulated, 10 g")
    for j, m in enumerate(masses):
        ax_amp.plot(vs, [r[4 + j] for r in rows], "s^v"[j % 3], label=f"simulated, {m:g} kg")
    ax_amp.set_title("c) dynamic amplification max|w_mid| / max|w_static,mid|", loc="left", fontsize=10)
    ax_amp.set_xlabel("speed (m/s)")
    for ax in (ax_w, ax_err, ax_heavy):
        ax.set_xlabel("x of the cart's mass centre (m)")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Moving load on the paper's plate ({first['model'].n_modes} modes, P = 10 N, static start)",
                 fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.moving_load", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs", help="directory of the chart moving_load.png (default docs)")
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.5, 2.0, 5.0], help="speeds, m/s")
    parser.add_argument("--masses", type=float, nargs="*", default=[100.0, 1000.0],
                        help="heavy carts' masses, kg (inertias mass x 1 m^2)")
    parser.add_argument("--modes", type=int, default=None, help="plate modes (default: the scene's 100)")
    args = parser.parse_args(argv)
    warnings.filterwarnings("ignore", message="plate.modes = .* of the same frequency")
    results = run_all(args.speeds, args.masses, args.modes)
    head, rows = table(results, args.masses)
    print(markdown_table(head, rows))
    path = Path(args.out) / "moving_load.png"
    plot(results, args.masses, path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
