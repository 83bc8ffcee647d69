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
#: Rows formatted per string operation (a third faster than np.savetxt's row at a time).
CSV_BLOCK_ROWS = 1000


@dataclass
class Trajectory:
    """Sampled run: ``data`` (K, C) with columns ``names``; ``status`` says how it ended."""

    names: tuple[str, ...]
    data: np.ndarray
    status: str = "finished"
    finished: bool = True
    header: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.names.index(name)]

    @property
    def t(self) -> np.ndarray:
        return self["t"]


def column_selection(names: tuple[str, ...], spec: str | None) -> list[int]:
    """Indices of the columns ``spec`` keeps, in the trajectory's order (``t`` always first).

    ``spec``: comma-separated names or shell-style patterns (``"X,w_mid,eta1,f?_n"``,
    ``"eta*"``); None or empty keeps every column.  A pattern that matches no column
    raises :class:`~tricontact.sim.core.errors.InputError` naming it and listing the columns.
    """
    if not spec:
        return list(range(len(names)))
    patterns = [p.strip() for p in spec.split(",") if p.strip()]
    for pat in patterns:
        if not fnmatch.filter(names, pat):
            raise InputError("--columns", pat, f"matches no column; the columns are {','.join(names)}")
    return [k for k, n in enumerate(names) if n == "t" or any(fnmatch.fnmatchcase(n, p) for p in patterns)]


def select_columns(traj: Trajectory, spec: str | None) -> Trajectory:
    """The trajectory with only the columns of ``spec`` (:func:`column_selection`)."""
    keep = column_selection(traj.names, spec)
    if len(keep) == len(traj.names):
        return traj
    return dataclasses.replace(traj, names=tuple(traj.names[k] for k in keep), data=traj.data[:, keep])


def write_csv(path: str | Path, traj: Trajectory) -> None:
    """CSV: ``#`` provenance lines, one header, numeric rows, a last ``# status:`` line.

    Written to a temporary file beside ``path`` and renamed over it, so that a file
    at ``path`` is always whole: an old one, or the new one with its status line.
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
    """Read a file written by :func:`write_csv`."""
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
