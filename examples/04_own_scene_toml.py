"""A scene of your own: a TOML file beside this script, overridden from the command line, run beside the paper.

The file (``04_my_scene.toml``) holds only what differs from the defaults; ``--set KEY=VALUE`` overrides any key
(as ``python -m tricontact --set`` does), and a bad value is refused before anything runs, naming the key. The
script prints the keys that differ from the paper's scene and draws X and w_mid of both runs.

    python examples/04_own_scene_toml.py [--quick] [--set cart.mass=80]
"""
from __future__ import annotations

import argparse
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tricontact.sim import SceneError, build_model, load_scene, parse_override, run

SCENE_FILE = Path(__file__).with_name("04_my_scene.toml")
#: Simulated time of the quick run, s (the full runs take the file's output.t_end).
T_QUICK = 5.0


def flat(scene) -> dict[str, str]:
    """``section.key = value`` lines of a scene's TOML, keyed by the dotted key."""
    out, section = {}, ""
    for line in scene.to_toml().splitlines():
        if line.startswith("["):
            section = line.strip("[]") + "."
        elif " = " in line:
            key, value = line.split(" = ", 1)
            out[section + key] = value
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"run {T_QUICK:g} s")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scene key (repeatable)")
    parser.add_argument("--out", default="04_own_scene_toml.png", help="the figure (default: %(default)s)")
    args = parser.parse_args(argv)

    try:
        mine = load_scene(SCENE_FILE, dict(parse_override(item) for item in args.overrides))
    except SceneError as exc:                       # e.g. --set cart.mass=-1: "cart.mass = -1.0: must be ..."
        print(f"refused: {exc}")
        return 2
    paper = load_scene("paper")
    base = flat(paper)
    for key, value in flat(mine).items():
        if base.get(key) != value:
            print(f"{key} = {value}   (paper: {base.get(key, '-')})")

    t_end = T_QUICK if args.quick else mine.output.t_end
    runs = {s.name: run(build_model(s), t_end=t_end) for s in (paper, mine)}
    fig = Figure(figsize=(9, 3.5))
    FigureCanvasAgg(fig)
    ax_x, ax_w = fig.subplots(1, 2)
    for name, traj in runs.items():
        print(f"{name}: {traj.status}")
        ax_x.plot(traj.t, traj["X"], label=name)
        ax_w.plot(traj.t, traj["w_mid"], label=name)
    ax_x.set_title("cart mass centre X (m)", loc="left", fontsize=10)
    ax_w.set_title("plate midpoint deflection w_mid (m)", loc="left", fontsize=10)
    for ax in (ax_x, ax_w):
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    ax_w.legend(fontsize=8)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.15, wspace=0.25)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
