"""Output channels of a state, trajectory files and the paper's Fig. 4 panels.

Channel meanings (all in the plate frame b1 = inertial frame):

* ``X, Y, Z`` -- cart mass centre, m;
* ``roll, pitch, yaw`` -- body-fixed 1-2-3 angles of b2 in b1, rad
  (``R = Rx(roll) Ry(pitch) Rz(yaw)``), never the hinge angles theta;
* ``w_mid`` -- deflection of the plate midpoint (a/2, b/2), m;
* ``xi1..xi4`` -- contact coordinates, m (planar mode: ``xi1..xi6``, x, y of A1, B1, C1);
  ``eta1..etaN`` -- modal amplitudes, sqrt(kg) m; a flexible cart's modes follow as
  ``zeta1..zetaK`` (same units), and ``X, Y, Z`` is then its current mass centre;
* ``energy`` -- total energy, J (with a moving base: relative to the base frame b1);
* ``energy_inertial, base_power, base_work`` -- scenes with a moving base only
  (:mod:`sim.base_energy`): energy in the inertial frame (J), power of the base's
  reactions (W) and its integral since t = 0 (J); ``energy_inertial(t) - energy_inertial(0)
  = base_work(t)``;
* ``external_work`` -- scenes with a drive or modal damping only (:mod:`sim.work`): the work
  done on the system since t = 0 by all its sources, J: the drive's work less the damping's
  dissipation, plus the base's work with a moving base, by Gauss-Legendre quadrature of the
  power on the dense output; ``E(t) - E(0) = external_work(t)``, E the ``energy`` (with a
  moving base, ``energy_inertial``).  A moving base alone has no such column: its
  ``base_work`` is that work;
* ``residual`` -- largest |component| of the nine position constraints Eq. 15-17
  at the state with its stored xi, evaluated with the exact kinematics, m;
* ``fA_x .. fC_z`` -- force of the plate on the cart at A, B, C, N;
* ``fA_n, fB_n, fC_n`` -- its component along the deformed plate's normal (toward
  the cart), N: positive pushes the foot away from the plate (compression),
  negative holds it on (tension, which a real roller unit needs preload for).
"""
from __future__ import annotations

import dataclasses
import fnmatch
import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .base_energy import BASE_COLUMNS, base_outputs
from .contact import plate_surface
from .drive import has_loads
from .dynamics import constraint_residual, energy, evaluate
from .errors import InputError
from .kinematics import cart_rotation, mass_centre
from .lean import contact_slopes
from .model import Model
from .rotations import cross, euler123_angles
from .work import WORK_COLUMNS

#: Number format of the CSV rows: 16 significant digits (within one unit in the last place of a double).
CSV_FORMAT = "%.16g"
#: Rows formatted per string operation (a third faster than np.savetxt's row at a time).
CSV_BLOCK_ROWS = 1000
FORCE_COLUMNS = tuple(f"f{p}_{c}" for p in "ABC" for c in "xyz")
NORMAL_COLUMNS = ("fA_n", "fB_n", "fC_n")
#: The MT's translation controller (scenes with ``drive.enabled`` only, :mod:`sim.drive`):
#: reference s_ref(t) (m), s = xi1 (m), its rate (m/s), s - s_ref (m), drive force along the
#: rail at the LDU (N), its power on both bodies and the modal damping's dissipation (W).
DRIVE_COLUMNS = ("s_target", "s", "s_dot", "tracking_error", "drive_force", "drive_power", "damping_power")


def channel_names(model: Model) -> tuple[str, ...]:
    """Column names of a trajectory, in order."""
    etas = tuple(f"eta{k}" for k in range(1, model.n_plate_modes + 1))
    etas += tuple(f"zeta{k}" for k in range(1, model.n_modes - model.n_plate_modes + 1))   # cart modes
    xis = tuple(f"xi{k}" for k in range(1, model.layout.n_xi + 1))
    return ("t", "X", "Y", "Z", "roll", "pitch", "yaw", "w_mid", *xis,
            *etas, "energy", "residual", *FORCE_COLUMNS, *NORMAL_COLUMNS,
            *(DRIVE_COLUMNS if model.controller is not None else ()),
            *(BASE_COLUMNS if model.base is not None else ()),
            *(WORK_COLUMNS if has_loads(model.scene) else ()))


def outputs(model: Model, flat: np.ndarray, t: float = np.nan) -> dict:
    """Channel values of an approach-1 state at time t (s) as a dict (keys as :func:`row`).

    ``t`` matters only for a scene with a drive (its controller's reference depends on it).
    """
    lay = model.layout
    q = flat[lay.q]
    roll, pitch, yaw = euler123_angles(cart_rotation(model, q))
    cm = mass_centre(model, q)
    ev = evaluate(model, flat, t)
    out = dict(X=cm[0], Y=cm[1], Z=cm[2], roll=roll, pitch=pitch, yaw=yaw,
               w_mid=float(model.mid_row @ q[6:]), xi=flat[lay.xi], eta=q[6:], energy=energy(model, flat),
               residual=float(np.max(np.abs(constraint_residual(model, flat)))),
               forces=ev.forces)
    if model.controller is not None:
        ld, s, s_dot = ev.loads, float(flat[lay.xi][0]), float(ev.xi_dot[0])
        out["drive"] = (ld.s_ref, s, s_dot, s - ld.s_ref, ld.force, ld.drive_power, ld.damping_power)
    if model.base is not None:        # a moving base (sim.base_energy); the runner fills in base_work
        out["base"] = base_outputs(model, flat, t, ev)
    if has_loads(model.scene):        # a drive or damping: the runner fills in external_work (sim.work)
        out["work"] = (np.nan,)
    return out


def surface_normals(model: Model, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Unit normals (3, 3) of the deformed plate at A1, B1, C1, pointing toward the cart (+z side)."""
    if model.transverse:                   # tangents (1, 0, w_x), (0, 1, w_y): n ~ (-w_x, -w_y, 1)
        n = np.ones((3, 3))
        n[:, :2] = -contact_slopes(model, xi, eta)
        return n / np.sqrt((n * n).sum(axis=1))[:, None]
    s = plate_surface(model, xi, eta)
    n = cross(s.tx, s.ty)
    return n / np.linalg.norm(n, axis=1)[:, None]


def row(model: Model, t: float, out: dict) -> np.ndarray:
    """One row in :func:`channel_names` order from an ``outputs`` dict of any formulation."""
    forces = np.asarray(out["forces"]).reshape(3, 3)
    normal = np.einsum("kj,kj->k", forces, surface_normals(model, np.asarray(out["xi"]), np.asarray(out["eta"])))
    return np.concatenate([[t, out["X"], out["Y"], out["Z"], out["roll"], out["pitch"], out["yaw"],
                            out["w_mid"]], out["xi"], out["eta"], [out["energy"], out["residual"]],
                           forces.reshape(9), normal, out.get("drive", ()), out.get("base", ()),
                           out.get("work", ())])


def normal_force_events(traj: "Trajectory") -> list[dict]:
    """Per foot: sign changes of the normal force (times, s, by linear interpolation) and the
    peak compressive and tensile forces, N.  Information, not errors: with bilateral contacts
    and no gravity they happen routinely in the paper scene."""
    events = []
    t = traj.t
    for foot, col in zip("ABC", NORMAL_COLUMNS):
        f = traj[col]
        k = np.nonzero(np.sign(f[1:]) * np.sign(f[:-1]) < 0)[0]
        crossings = t[k] - f[k] * (t[k + 1] - t[k]) / (f[k + 1] - f[k])
        events.append(dict(foot=foot, sign_changes=crossings, peak_compression=float(max(f.max(), 0.0)),
                           peak_tension=float(max(-f.min(), 0.0))))
    return events


def channels(model: Model, t: float, flat: np.ndarray) -> np.ndarray:
    """One row of channel values at an approach-1 state, in :func:`channel_names` order."""
    return row(model, t, outputs(model, flat))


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
    raises :class:`~sim.errors.InputError` naming it and listing the columns.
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
