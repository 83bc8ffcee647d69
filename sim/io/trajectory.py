"""A sampled run as data and as a file: :class:`Trajectory`, CSV writing and reading.

The CSV: ``#`` provenance lines (version, scene name, options, mode order, the whole scene
as TOML), one header of channel names (:func:`tricontact.sim.observables.channels.channel_names`),
numeric rows, a last ``# status:`` line.
"""
from __future__ import annotations

import dataclasses
import fnmatch
import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.errors import InputError

#: Number format of the CSV rows: 16 significant digits (within one unit in the last place of a double).
CSV_FORMAT = "%.16g"
#: Channels the Fig. 4 panels draw (:func:`tricontact.sim.io.plots.plot_fig4`).
FIG4_CHANNELS = ("t", "X", "roll", "pitch", "w_mid")
#: Rows formatted per string operation (a third faster than np.savetxt's row at a time).
CSV_BLOCK_ROWS = 1000


@dataclass
class Trajectory:
    """A sampled run: K samples of C channels.

    ``traj["X"]`` is one channel's column, (K,).  In Jupyter a trajectory shows a summary table and its
    Fig. 4 panels (:meth:`_repr_html_`).

    Attributes
    ----------
    names : tuple of str, (C,)
        Channel names, ``"t"`` first (:func:`tricontact.sim.observables.channels.channel_names`).
    data : ndarray, (K, C)
        One row per sample, SI units (the channel reference on the command-line page gives each unit).
    status : str
        How the run ended: ``"finished at t = ... s (...)"``, or why and when it stopped.
    finished : bool
        True when the run reached its end time.
    header : dict of str to str
        Provenance: version, scene name, options, the method and why, mode order, the scene as TOML
        (the CSV's ``#`` lines).
    """

    names: tuple[str, ...]
    data: np.ndarray
    status: str = "finished"
    finished: bool = True
    header: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        """The column of channel ``name``, (K,)."""
        return self.data[:, self.names.index(name)]

    @property
    def t(self) -> np.ndarray:
        """Sample times, (K,) s."""
        return self["t"]

    def summary(self) -> dict[str, str]:
        """The figures a reader checks first, as text: scene, status, samples, span, energy drift, residual."""
        out = {"scene": self.header.get("scene", "(unnamed)"), "status": self.status,
               "samples": f"{len(self.data)} x {len(self.names)} channels"}
        if len(self.data):
            out["time span"] = f"{self.t[0]:g} .. {self.t[-1]:g} s"
            if "energy" in self.names:
                energy = self["energy"]
                scale = max(float(np.max(np.abs(energy))), np.finfo(float).tiny)
                out["energy drift"] = f"{float(np.max(np.abs(energy - energy[0]))) / scale:.3g} (relative to max |E|)"
            if "residual" in self.names:
                out["largest residual"] = f"{float(np.max(self['residual'])):.3g} m"
            for name, unit in (("X", "m"), ("w_mid", "m")):
                if name in self.names:
                    col = self[name]
                    out[f"{name} range"] = f"{float(col.min()):.6g} .. {float(col.max()):.6g} {unit}"
        if "method" in self.header:
            out["method"] = self.header["method"]
        return out

    def _repr_html_(self) -> str:
        """Jupyter's view: the :meth:`summary` table and, when the run has the channels, its Fig. 4 as a PNG."""
        import base64
        import html

        rows = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th><td style='text-align:left'>"
                       f"{html.escape(v)}</td></tr>" for k, v in self.summary().items())
        out = f"<table>{rows}</table>"
        if len(self.data) > 1 and all(n in self.names for n in FIG4_CHANNELS):
            from .plots import plot_fig4

            buf = io.BytesIO()
            plot_fig4(self, buf, title=self.header.get("scene", ""))
            png = base64.b64encode(buf.getvalue()).decode("ascii")
            out += f"<img alt='Fig. 4 panels' src='data:image/png;base64,{png}' style='max-width:100%'/>"
        return out


def column_selection(names: tuple[str, ...], spec: str | None) -> list[int]:
    """Indices of the columns ``spec`` keeps, in the trajectory's order (``t`` always first).

    Parameters
    ----------
    names : tuple of str, (C,)
        The trajectory's channel names.
    spec : str or None
        Comma-separated names or shell-style patterns (``"X,w_mid,eta1,f?_n"``, ``"eta*"``), as ``--columns``
        takes them; None or empty keeps every column.

    Returns
    -------
    list of int
        Column indices, increasing.

    Raises
    ------
    InputError
        A pattern that matches no column, named, with the columns listed.
    """
    if not spec:
        return list(range(len(names)))
    patterns = [p.strip() for p in spec.split(",") if p.strip()]
    for pat in patterns:
        if not fnmatch.filter(names, pat):
            raise InputError("--columns", pat, f"matches no column; the columns are {','.join(names)}")
    return [k for k, n in enumerate(names) if n == "t" or any(fnmatch.fnmatchcase(n, p) for p in patterns)]


def select_columns(traj: Trajectory, spec: str | None) -> Trajectory:
    """The trajectory with only the columns of ``spec`` (:func:`column_selection`); ``traj`` itself when
    ``spec`` keeps them all."""
    keep = column_selection(traj.names, spec)
    if len(keep) == len(traj.names):
        return traj
    return dataclasses.replace(traj, names=tuple(traj.names[k] for k in keep), data=traj.data[:, keep])


def write_csv(path: str | Path, traj: Trajectory) -> None:
    """Write a trajectory as CSV: ``#`` provenance lines, one header, numeric rows, a last ``# status:`` line.

    Parameters
    ----------
    path : str or Path
        The file. Written to a temporary file beside it and renamed over it, so that a file at ``path`` is
        always whole: an old one, or the new one with its status line.
    traj : Trajectory
        Its ``header`` becomes the ``# key: value`` lines, ``names`` the header row, ``data`` the rows
        (:data:`CSV_FORMAT`: 16 significant digits), ``status`` the last line.
    """
    buf = io.StringIO()
    for key, value in traj.header.items():
        for line in str(value).splitlines() or [""]:
            buf.write(f"# {key}: {line}\n")
    buf.write(",".join(traj.names) + "\n")
    line = ",".join([CSV_FORMAT] * len(traj.names)) + "\n"     # np.savetxt's rows, formatted a block at a time
    for a in range(0, len(traj.data), CSV_BLOCK_ROWS):
        block = traj.data[a:a + CSV_BLOCK_ROWS]
        buf.write((line * len(block)) % tuple(block.ravel().tolist()))
    buf.write(f"# status: {traj.status}\n")
    path = Path(path)
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text(buf.getvalue())
    os.replace(tmp, path)


def read_csv(path: str | Path) -> Trajectory:
    """Read a file written by :func:`write_csv` (or by ``python -m tricontact --headless``).

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    Trajectory
        Its channels, provenance header and status; ``finished`` is True when the status line says the run
        finished, and a file without a status line (cut short) reads with the status saying so.
    """
    header: dict[str, str] = {}
    names: tuple[str, ...] = ()
    rows = []
    status = "no status line (the file is incomplete)"
    for line in Path(path).read_text().splitlines():
        if line.startswith("# status: "):
            status = line[len("# status: "):]
        elif line.startswith("# "):
            key, _, value = line[2:].partition(": ")
            header[key] = header[key] + "\n" + value if key in header else value
        elif not names:
            names = tuple(line.split(","))
        elif line:
            rows.append([float(x) for x in line.split(",")])
    data = np.array(rows) if rows else np.zeros((0, len(names)))
    return Trajectory(names, data, status, status.startswith("finished"), header)
