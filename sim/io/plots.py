"""Pictures of a run: the paper's Fig. 4 panels (matplotlib, imported only when a picture is drawn).

A :class:`~tricontact.sim.io.trajectory.Trajectory` is read by its channel names only, so this module imports
nothing of it (the trajectory imports this one to show itself in a notebook).
"""
from __future__ import annotations

import textwrap
from pathlib import Path
from typing import BinaryIO

import numpy as np


#: The figure's margins (fractions of its 10 x 6.5 in): fixed, so the picture takes one draw and no
#: layout pass (``tight_layout`` drew it twice).  ``top`` leaves room for a two-line title.
FIG4_MARGINS = dict(left=0.07, right=0.985, bottom=0.085, top=0.87, wspace=0.2, hspace=0.28)
#: Height of each panel's title, in axes fractions: the top of the panel, where matplotlib's automatic placement
#: puts it too (nothing is drawn above a panel), given so that drawing needs no placement pass per panel.
TITLE_Y = 1.0
#: Characters per line of the title (a scene's description is wrapped, not clipped, at 11 pt on 10 in).
TITLE_WIDTH = 120


def plot_fig4(traj: "Trajectory", path: str | Path | BinaryIO, title: str = "") -> None:
    """The paper's Fig. 4 panels (Sec. V): a) X, b) roll, c) pitch, d) plate midpoint deflection, as a PNG.

    Drawn on a :class:`matplotlib.figure.Figure` of its own (no pyplot: no global figure state, so the web
    app's export thread and a headless run can draw at once).

    Parameters
    ----------
    traj : tricontact.sim.Trajectory
        A run with the channels ``t`` (s), ``X`` (m), ``roll``, ``pitch`` (rad, drawn in degrees) and ``w_mid`` (m).
    path : str, Path or binary file
        Where the PNG goes (a file object, e.g. :class:`io.BytesIO`, takes the bytes).
    title : str
        The figure's title (wrapped at :data:`TITLE_WIDTH` characters); empty: the default one.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t = traj.t
    panels = (("X", "a) cart mass centre X (m)", 1.0), ("roll", "b) roll (deg)", 180 / np.pi),
              ("pitch", "c) pitch (deg)", 180 / np.pi), ("w_mid", "d) plate midpoint deflection (m)", 1.0))
    fig = Figure(figsize=(10, 6.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2, sharex=True)
    fig.subplots_adjust(**FIG4_MARGINS)
    for ax, (name, label, scale) in zip(axes.flat, panels):
        ax.plot(t, traj[name] * scale, lw=1.2)
        ax.set_title(label, fontsize=10, loc="left", y=TITLE_Y)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(textwrap.fill(title or "tricontact: cart on flexible plate (paper Fig. 4)", TITLE_WIDTH), fontsize=11)
    fig.savefig(path, dpi=110, format="png")
