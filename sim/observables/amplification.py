"""Dynamic amplification and envelopes of a loaded crossing (docs/moving-load.md).

The dynamic amplification at a point of the plate is the largest dynamic deflection there over the
run against the largest static deflection there under the same load path,

    DAF = max_t |w(t)| / max_s |w_static(s)|,                                                   (A1)

s the stations the cart's contact A1 passed (material x along rail 1, m).  The static deflection
with the cart at station s solves the modal statics of Eq. (25) at rest under the load carried by the
feet: with mass-normalised modes psi_k (a transverse basis) and the feet's static shares F_f
(:func:`tricontact.sim.observables.moving_force.static_foot_loads` of the cart's vertical load,
``-(load.force_z + cart.mass load.gravity_z)``, positive toward -z),

    Omega_k^2 eta_k(s) = - sum_f F_f psi_k(x_f(s), y_f),   w_static(s) = psi(point) . eta(s)     (A2)

the feet at ``x_f(s) = s + leg_f.x - leg_a.x`` on their rails (y of A and B on rail 1, C on rail 2):
the linear statics of the cart's plan, as the closed form's quasi-static part
(:func:`tricontact.sim.observables.moving_force.quasi_static_response`), for any cart mass (without
gravity the static load does not depend on the mass).  The plate's own weight is not part of (A2).

The envelope of a channel against the cart's position is its largest and smallest value over the
samples at which A1 lay in each bin of stations along the rail (:func:`envelope`).
"""
from __future__ import annotations

import numpy as np

from .moving_force import static_foot_loads

#: The channel of the plate's midpoint deflection (m), the point (A1)'s amplification is taken at.
MIDPOINT_CHANNEL = "w_mid"
#: The channel of the station along the rail: xi1, contact A1's material x (m).
STATION_CHANNEL = "xi1"


def vertical_load(scene) -> float:
    """The cart's load pressing on the plate, N (positive toward -z): its force's and weight's z parts."""
    return -(float(scene.load.force[2]) + float(scene.cart.mass) * float(scene.load.gravity[2]))


def foot_plan(scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The feet relative to A1: x offsets (3,) m, y on their rails (3,) m, and their static shares (3,) N."""
    c, r = scene.cart, scene.rails
    legs = np.array([c.leg_a, c.leg_b, c.leg_c])
    dx = legs[:, 0] - legs[0, 0]
    y = np.array([r.rail1_y, r.rail1_y, r.rail2_y])
    return dx, y, static_foot_loads(legs[:, :2], vertical_load(scene))


def point_row(model, channel: str = MIDPOINT_CHANNEL) -> np.ndarray:
    """The modal row (NM,) m per sqrt(kg) m of the point a deflection channel reads: ``w = row . eta``."""
    if channel != MIDPOINT_CHANNEL:
        raise ValueError(f"no point for channel {channel!r}: the amplification is taken at {MIDPOINT_CHANNEL}")
    return np.asarray(model.mid_row, dtype=float)


def static_deflection(model, stations: np.ndarray, row: np.ndarray | None = None) -> np.ndarray:
    """w_static of (A2), (K,) m, at the point of ``row`` (default the midpoint) with A1 at ``stations`` (K,) m."""
    dx, y, forces = foot_plan(model.scene)
    s = np.atleast_1d(np.asarray(stations, dtype=float))
    x = (s[:, None] + dx[None, :]).reshape(-1)
    psi = model.basis.evaluate(x, np.tile(y, len(s))).u[:, 2, :].reshape(len(s), 3, -1)     # (K, 3, NM)
    eta = -np.einsum("f,kfn->kn", forces, psi) / np.asarray(model.omega2, dtype=float)
    return eta @ (point_row(model) if row is None else row)


def amplification(w: np.ndarray, w_static: np.ndarray) -> float:
    """(A1): max |w| over max |w_static| (nan without samples or with no static deflection)."""
    peak = float(np.max(np.abs(w_static))) if len(w_static) else 0.0
    return float(np.max(np.abs(w)) / peak) if len(w) and peak > 0 else float("nan")


def dynamic_amplification(traj, channel: str = MIDPOINT_CHANNEL) -> float:
    """(A1) of a run of :func:`tricontact.sim.runner.run` at the point of ``channel`` over its samples."""
    model = traj.model
    if not len(traj.t):
        return float("nan")
    return amplification(traj[channel], static_deflection(model, traj[STATION_CHANNEL], point_row(model, channel)))


def envelope(stations: np.ndarray, values: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest and smallest of ``values`` (K,) over the samples whose ``stations`` (K,) m fall in each bin of
    ``edges`` (B + 1,) m: two (B,) arrays, nan where no sample fell."""
    b = np.searchsorted(edges, stations, side="right") - 1
    inside = (b >= 0) & (b < len(edges) - 1)
    hi = np.full(len(edges) - 1, -np.inf)
    lo = np.full(len(edges) - 1, np.inf)
    np.maximum.at(hi, b[inside], values[inside])
    np.minimum.at(lo, b[inside], values[inside])
    hi[~np.isfinite(hi)] = np.nan
    lo[~np.isfinite(lo)] = np.nan
    return hi, lo
