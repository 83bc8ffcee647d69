"""Output channels of a state: what a run reports at each sample (the CSV columns).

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
  (:mod:`tricontact.sim.observables.base_energy`): energy in the inertial frame (J), power of the base's
  reactions (W) and its integral since t = 0 (J); ``energy_inertial(t) - energy_inertial(0)
  = base_work(t)``;
* ``external_work`` -- scenes with a drive, modal damping or a ``[load]`` only (:mod:`tricontact.sim.observables.energy_balance`): the work
  done on the system since t = 0 by all its sources, J: the drive's work less the damping's
  dissipation plus the load's work, plus the base's work with a moving base, by Gauss-Legendre quadrature of the
  power on the dense output (:class:`~tricontact.sim.observables.energy_balance.WorkSampler`), or, on a batched
  trig run, along each step's own motion (``kernel.forces._substep_work``); ``E(t) - E(0) = external_work(t)``, E the ``energy`` (with a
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


import numpy as np

from .base_energy import BASE_COLUMNS, base_outputs
from ..contact.constraints import plate_surface
from ..bodies.drive import has_loads
from ..dynamics.eliminated import constraint_residual, energy, evaluate
from ..contact.kinematics import cart_rotation, mass_centre
from ..dynamics.fused import contact_slopes
from ..model import Model
from ..core.rotations import cross, euler123_angles
from .energy_balance import WORK_COLUMNS
from ..core.state import MODAL

FORCE_COLUMNS = tuple(f"f{p}_{c}" for p in "ABC" for c in "xyz")
NORMAL_COLUMNS = ("fA_n", "fB_n", "fC_n")
#: The MT's translation controller (scenes with ``drive.enabled`` only, :mod:`tricontact.sim.bodies.drive`):
#: reference s_ref(t) (m), s = xi1 (m), its rate (m/s), s - s_ref (m), drive force along the
#: rail at the LDU (N), its power on both bodies and the modal damping's dissipation (W).  A prescribed
#: travel (``drive.mode = "prescribed"``) has the same columns: its drive force is the multiplier of
#: the constraint s = s_ref(t), and its tracking error the constraint's residual.
DRIVE_COLUMNS = ("s_target", "s", "s_dot", "tracking_error", "drive_force", "drive_power", "damping_power")


def channel_names(model: Model) -> tuple[str, ...]:
    """Column names of a trajectory of ``model``, in order (the module docstring gives each one's meaning).

    Returns
    -------
    tuple of str
        ``t, X, Y, Z, roll, pitch, yaw, w_mid, xi1.., eta1.., zeta1.., energy, residual, fA_x .. fC_z,
        fA_n, fB_n, fC_n``, then the drive's, the moving base's and the work's columns where the scene has them.
    """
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
               w_mid=float(model.mid_row @ q[MODAL]), xi=flat[lay.xi], eta=q[MODAL], energy=energy(model, flat),
               residual=float(np.max(np.abs(constraint_residual(model, flat)))),
               forces=ev.forces)
    if model.controller is not None:
        ld, s, s_dot = ev.loads, float(flat[lay.xi][0]), float(ev.xi_dot[0])
        out["drive"] = (ld.s_ref, s, s_dot, s - ld.s_ref, ld.force, ld.drive_power, ld.damping_power)
    if model.base is not None:        # a moving base (tricontact.sim.observables.base_energy); the runner fills in base_work
        out["base"] = base_outputs(model, flat, t, ev)
    if has_loads(model.scene):        # a drive or damping: the runner fills in external_work (tricontact.sim.observables.energy_balance)
        out["work"] = (np.nan,)
    return out


def surface_normals(model: Model, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Unit normals (3, 3) of the deformed plate at A1, B1, C1, pointing toward the cart (+z side)."""
    if model.fused_path:                   # tangents (1, 0, w_x), (0, 1, w_y): n ~ (-w_x, -w_y, 1)
        n = np.ones((3, 3))
        n[:, :2] = -contact_slopes(model, xi, eta)
        return n / np.sqrt((n * n).sum(axis=1))[:, None]
    s = plate_surface(model, xi, eta)
    n = cross(s.tx, s.ty)
    return n / np.linalg.norm(n, axis=1)[:, None]


def normal_forces(model: Model, out: dict) -> np.ndarray:
    """``fA_n, fB_n, fC_n`` (3,) N of an ``outputs`` dict: the contact forces along the deformed
    plate's normals (:func:`surface_normals`), > 0 compression, < 0 tension."""
    forces = np.asarray(out["forces"]).reshape(3, 3)
    return np.einsum("kj,kj->k", forces, surface_normals(model, np.asarray(out["xi"]), np.asarray(out["eta"])))


def row(model: Model, t: float, out: dict) -> np.ndarray:
    """One row in :func:`channel_names` order from an ``outputs`` dict of any formulation.

    Parameters
    ----------
    model : Model
    t : float
        Time of the state, s.
    out : dict
        Channel values as :func:`outputs` returns them (``X``, ..., ``xi`` (n_xi,), ``eta`` (NM,), ``forces``
        (9,) N in b1, ...).

    Returns
    -------
    ndarray, (C,)
        SI units; the normal forces are formed here (:func:`normal_forces`).
    """
    forces = np.asarray(out["forces"]).reshape(3, 3)
    normal = normal_forces(model, out)
    return np.concatenate([[t, out["X"], out["Y"], out["Z"], out["roll"], out["pitch"], out["yaw"],
                            out["w_mid"]], out["xi"], out["eta"], [out["energy"], out["residual"]],
                           forces.reshape(9), normal, out.get("drive", ()), out.get("base", ()),
                           out.get("work", ())])


def normal_force_events(traj: "Trajectory") -> list[dict]:
    """Per foot, the sign changes of its normal force and its peaks.

    Information, not errors: with bilateral contacts and no gravity they happen routinely in the paper scene.

    Parameters
    ----------
    traj : Trajectory
        A run with the channels ``fA_n, fB_n, fC_n`` (N).

    Returns
    -------
    list of dict
        One per foot A, B, C: ``foot`` (str), ``sign_changes`` (ndarray, times s, by linear interpolation between
        samples), ``peak_compression`` and ``peak_tension`` (float, N, >= 0).
    """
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
    """One row of channel values of an approach-1 state.

    Parameters
    ----------
    model : Model
    t : float
        Time, s (a drive's reference and a moving base depend on it).
    flat : ndarray, (2 n_coords + n_xi,)
        The state in the eliminated formulation's layout (:mod:`tricontact.sim.core.state`): q, v, xi.

    Returns
    -------
    ndarray, (C,)
        In :func:`channel_names` order, SI units.
    """
    return row(model, t, outputs(model, flat, t))
