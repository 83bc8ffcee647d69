"""The Mobile Transporter's move on a flexible truss against the same move on a rigid one.

    python -m benchmarks.mt_truss [--out docs/mt_truss.png] [--set KEY=VALUE ...]

Runs the shipped scene ``mt-truss`` (or it with ``--set`` overrides) twice: on the
flexible truss, and on a rigid one (``plate.frozen = true``: the modal amplitudes held at
zero, the rail face flat and fixed).  Prints, for both, the figures of
:func:`tricontact.sim.bodies.drive.move_metrics` -- settling time (the scene's ``drive.settle_*`` bounds),
overshoot, peak tracking error, residual error of s and residual truss deflection after
the reference has stopped, peak drive force, peak normal force per contact, energy balance
closure -- and draws the interaction chart: travel and reference, tracking error, drive
force, the LDU's normal contact force, and the truss's deflection at mid-length.
"""
from __future__ import annotations

import os

from benchmarks.common import BLAS_THREAD_VARS

for _var in BLAS_THREAD_VARS:
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402


from tricontact.sim.bodies.drive import move_metrics  # noqa: E402
from tricontact.sim.model import build_model  # noqa: E402
from tricontact.sim.runner import run  # noqa: E402
from tricontact.sim.scenes.scene import load_scene, parse_override  # noqa: E402


def run_pair(overrides: dict):
    """The flexible and the rigid-truss runs: ``{"flexible": (scene, traj, cpu), "rigid": ...}``."""
    out = {}
    for label, extra in (("flexible", {}), ("rigid", {"plate.frozen": True})):
        scene = load_scene("mt-truss", {**overrides, **extra})
        t0 = time.process_time()
        traj = run(build_model(scene))
        out[label] = (scene, traj, time.process_time() - t0)
    return out


def table(pair) -> list[str]:
    rows = [("settling time (s)", "settling_time", 1.0, ".1f"),
            ("final error s - target (mm)", "final_error", 1e3, ".3e"),
            ("overshoot (mm)", "overshoot", 1e3, ".3e"),
            ("peak tracking error (mm)", "peak_tracking_error", 1e3, ".3e"),
            ("residual |s - target| after the move (mm)", "residual_error", 1e3, ".3e"),
            ("residual truss deflection |w_mid| after the move (um)", "residual_deflection", 1e6, ".3e"),
            ("peak drive force (N)", "peak_drive_force", 1.0, ".4g"),
            ("energy balance closure (J)", "energy_balance_error", 1.0, ".2e")]
    metrics = {k: move_metrics(v[1], v[0]) for k, v in pair.items()}
    lines = ["| quantity | flexible truss | rigid truss |", "|---|---|---|"]
    for label, key, scale, fmt in rows:
        lines.append(f"| {label} | {metrics['flexible'][key] * scale:{fmt}} | {metrics['rigid'][key] * scale:{fmt}} |")
    for foot, unit in zip("ABC", ("LDU", "RSU 1", "RSU 2")):
        f, r = metrics["flexible"]["peak_normal_force"][foot], metrics["rigid"]["peak_normal_force"][foot]
        lines.append(f"| peak normal force at {foot} ({unit}) (N) | {f:.4g} | {r:.4g} |")
    lines.append(f"| CPU (s) | {pair['flexible'][2]:.1f} | {pair['rigid'][2]:.1f} |")
    return lines


def plot(pair, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    flex, rigid = pair["flexible"][1], pair["rigid"][1]
    t = flex.t
    ax = axes[0, 0]
    ax.plot(t, flex["s_target"], "k--", lw=1, label="reference s_target")
    ax.plot(t, flex["s"], lw=1.2, label="s, flexible")
    ax.plot(rigid.t, rigid["s"], lw=1, ls=":", label="s, rigid")
    ax.set_title("a) LDU travel s along rail 1 (m)", loc="left", fontsize=10)
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    ax.plot(t, flex["tracking_error"] * 1e6, lw=1, label="flexible")
    ax.plot(rigid.t, rigid["tracking_error"] * 1e6, lw=1, ls=":", label="rigid")
    ax.set_title("b) tracking error s - s_target (um)", loc="left", fontsize=10)
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    ax.plot(t, flex["drive_force"], lw=1, label="flexible")
    ax.plot(rigid.t, rigid["drive_force"], lw=1, ls=":", label="rigid")
    ax.set_title("c) drive force at the LDU (N)", loc="left", fontsize=10)
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    ax.plot(t, flex["fA_n"], lw=0.8, label="flexible")
    ax.plot(rigid.t, rigid["fA_n"], lw=1, ls=":", label="rigid")
    ax.set_title("d) normal force at the LDU contact A (N)", loc="left", fontsize=10)
    ax.legend(fontsize=8)
    ax = axes[2, 0]
    ax.plot(t, flex["w_mid"] * 1e6, lw=0.8)
    ax.set_title("e) truss face deflection at mid-length, flexible (um)", loc="left", fontsize=10)
    ax = axes[2, 1]
    ax.plot(t, flex["fA_y"], lw=0.8, label="A (LDU), flexible")
    ax.plot(t, flex["fB_y"], lw=0.8, label="B (RSU 1), flexible")
    ax.set_title("f) lateral contact forces on rail 1 (N)", loc="left", fontsize=10)
    ax.legend(fontsize=8)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    for ax in axes[2]:
        ax.set_xlabel("t (s)")
    fig.suptitle("Mobile Transporter move on the flexible vs a rigid truss (scene mt-truss)", fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.mt_truss", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/mt_truss.png", help="chart PNG (default docs/mt_truss.png)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override")
    args = parser.parse_args(argv)
    overrides = dict(parse_override(item) for item in args.set)
    pair = run_pair(overrides)
    for label, (_, traj, _) in pair.items():
        if not traj.finished:
            print(f"{label}: {traj.status}")
    print("\n".join(table(pair)))
    plot(pair, Path(args.out))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
