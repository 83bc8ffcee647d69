"""Pictures of a run: the paper's Fig. 4 panels (matplotlib, imported only when a picture is drawn)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .trajectory import Trajectory


def plot_fig4(traj: Trajectory, path: str | Path, title: str = "") -> None:
    """The paper's Fig. 4 panels: a) X, b) roll, c) pitch, d) plate midpoint deflection."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = traj.t
    panels = (("X", "a) cart mass centre X (m)", 1.0), ("roll", "b) roll (deg)", 180 / np.pi),
              ("pitch", "c) pitch (deg)", 180 / np.pi), ("w_mid", "d) plate midpoint deflection (m)", 1.0))
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    for ax, (name, label, scale) in zip(axes.flat, panels):
        ax.plot(t, traj[name] * scale, lw=1.2)
        ax.set_title(label, fontsize=10, loc="left")
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(title or "tricontact: cart on flexible plate (paper Fig. 4)", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
