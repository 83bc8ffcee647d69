"""The classical moving-force problem in plate form: a closed-form reference (docs/moving-load.md).

Point forces F_f (N, f = A, B, C) cross the simply supported plate
(:class:`~tricontact.sim.bodies.basis.SimplySupportedPlate`, mass-normalised modes
``psi_k = c sin(alpha_i x) sin(beta_j y)``, alpha_i = i pi / a, beta_j = j pi / b) at a constant
speed v along x, the force f at ``(x_f0 + v t, y_f)``, pressing on the plate (toward -z).
Each modal amplitude obeys (paper Eq. 25 with the contact forces as given loads)

    eta_k'' + Omega_k^2 eta_k = - sum_f F_f psi_k(x_f0 + v t, y_f)
                              = A_k cos(w_i t) + B_k sin(w_i t),   w_i = alpha_i v,          (1)

    A_k = -c sum_f F_f sin(beta_j y_f) sin(alpha_i x_f0),
    B_k = -c sum_f F_f sin(beta_j y_f) cos(alpha_i x_f0),

and from the static start (``eta_k(0) = A_k / Omega_k^2``, ``eta_k'(0) = 0``: the plate at rest
in its static deflection under the forces at t = 0)

    eta_k(t) = A_k cos(Omega t) / Omega^2 + A_k C(t) + B_k S(t),                              (2)

    C = (cos w t - cos Omega t) / (Omega^2 - w^2) = t sin(sigma t) sinc(delta t) / (2 sigma),
    S = (sin w t - (w/Omega) sin Omega t) / (Omega^2 - w^2)
      = (sin(Omega t) - Omega t cos(sigma t) sinc(delta t)) / (2 Omega sigma),

with sigma = (Omega + w)/2, delta = (Omega - w)/2 and sinc(x) = sin(x)/x: the second forms hold
through the resonance w = Omega (L. Fryba, *Vibration of solids and structures under moving
loads*, 1972, Ch. 1 for the beam; here per plate mode).  The quasi-static deflection is
``eta_k = (A_k cos w t + B_k sin w t) / Omega_k^2``.
"""
from __future__ import annotations

import numpy as np

from ..bodies.basis import SimplySupportedPlate


def static_foot_loads(legs: np.ndarray, total: float) -> np.ndarray:
    """The shares (3,) N of a vertical load ``total`` (N) at the cart's mass centre carried by three
    feet at plan positions ``legs`` (3, 2) m relative to it (b2), from the statics of a rigid cart
    with no lever arms: the forces sum to ``total`` and their moments about the mass centre vanish.
    The paper's leg plan (-2, -2), (2, -2), (0, 2) gives P/4, P/4, P/2."""
    A = np.vstack([np.ones(3), legs[:, 0], legs[:, 1]])
    return np.linalg.solve(A, np.array([total, 0.0, 0.0]))


def _kernels(omega: np.ndarray, w: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """C(t) and S(t) of Eq. (2), (T, NM), in the forms that hold through resonance."""
    t = t[:, None]
    sigma, delta = 0.5 * (omega + w), 0.5 * (omega - w)
    sinc = np.sinc(delta * t / np.pi)                     # numpy's sinc is sin(pi x)/(pi x)
    C = t * np.sin(sigma * t) * sinc / (2.0 * sigma)
    S = (np.sin(omega * t) - omega * t * np.cos(sigma * t) * sinc) / (2.0 * omega * sigma)
    return C, S


def forcing_coefficients(basis: SimplySupportedPlate, x0: np.ndarray, y: np.ndarray,
                         forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A_k, B_k of Eq. (1), (NM,) N/sqrt(kg), for forces ``forces`` (F,) N at ``(x0[f], y[f])`` (m) at t = 0."""
    ik = np.array(basis.modes, dtype=float)
    alpha, beta = ik[:, 0] * np.pi / basis.length_x, ik[:, 1] * np.pi / basis.length_y
    weight = forces[:, None] * np.sin(beta[None, :] * y[:, None])            # (F, NM)
    A = -basis.amplitude * np.sum(weight * np.sin(alpha[None, :] * x0[:, None]), axis=0)
    B = -basis.amplitude * np.sum(weight * np.cos(alpha[None, :] * x0[:, None]), axis=0)
    return A, B


def _passage(basis: SimplySupportedPlate, x0: np.ndarray, y: np.ndarray, forces: np.ndarray, speed: float):
    """Omega (NM,) rad/s, the passage frequencies w = i pi speed / a (NM,) rad/s and the forcing
    coefficients A, B (NM,) of forces moving at ``speed`` m/s."""
    omega = np.asarray(basis.frequencies, dtype=float)
    w = np.array(basis.modes, dtype=float)[:, 0] * np.pi / basis.length_x * speed
    return (omega, w, *forcing_coefficients(basis, x0, y, forces))


def modal_response(basis: SimplySupportedPlate, x0: np.ndarray, y: np.ndarray, forces: np.ndarray,
                   speed: float, t: np.ndarray) -> np.ndarray:
    """eta_k(t) of Eq. (2) from the static start, (T, NM) sqrt(kg) m, at times ``t`` (T,) s."""
    omega, w, A, B = _passage(basis, x0, y, forces, speed)
    t = np.asarray(t, dtype=float)
    C, S = _kernels(omega, w, t)
    return A * np.cos(omega * t[:, None]) / omega**2 + A * C + B * S


def quasi_static_response(basis: SimplySupportedPlate, x0: np.ndarray, y: np.ndarray, forces: np.ndarray,
                          speed: float, t: np.ndarray) -> np.ndarray:
    """The static deflection under the forces where they are at times ``t``: eta (T, NM) sqrt(kg) m."""
    ik = np.array(basis.modes, dtype=float)
    w = ik[:, 0] * np.pi / basis.length_x * speed
    A, B = forcing_coefficients(basis, x0, y, forces)
    wt = w * np.asarray(t, dtype=float)[:, None]
    return (A * np.cos(wt) + B * np.sin(wt)) / np.asarray(basis.frequencies) ** 2


def point_row(basis: SimplySupportedPlate, x: float, y: float) -> np.ndarray:
    """psi_k at the material point (x, y), (NM,) m per sqrt(kg) m: ``w(x, y) = row @ eta``."""
    return basis.evaluate(x, y).u[0, 2]


def modal_rates(basis: SimplySupportedPlate, x0: np.ndarray, y: np.ndarray, forces: np.ndarray,
                speed: float, t: np.ndarray) -> np.ndarray:
    """eta_k'(t) of Eq. (2), (T, NM) sqrt(kg) m/s: ``-A sin(Omega t)/Omega + A C' + B w C`` with
    ``C' = (Omega sin Omega t - w sin w t) / (Omega^2 - w^2) = sin(Omega t)/(2 sigma) + w t cos(sigma t)
    sinc(delta t)/(2 sigma)`` (through resonance) and ``S' = w C``."""
    omega, w, A, B = _passage(basis, x0, y, forces, speed)
    t = np.asarray(t, dtype=float)
    C, _ = _kernels(omega, w, t)
    tt = t[:, None]
    sigma, delta = 0.5 * (omega + w), 0.5 * (omega - w)
    dC = (np.sin(omega * tt) + w * tt * np.cos(sigma * tt) * np.sinc(delta * tt / np.pi)) / (2.0 * sigma)
    return -A * np.sin(omega * tt) / omega + A * dC + B * w * C


def crossing_response(basis: SimplySupportedPlate, x0: np.ndarray, y: np.ndarray, forces: np.ndarray,
                      speed: float, t_arrival: float, t: np.ndarray) -> np.ndarray:
    """eta_k(t), (T, NM) sqrt(kg) m, of a crossing that stops at ``t_arrival`` s: Eq. (2) up to it, then the
    free vibration about the static deflection under the forces parked where they arrived,

        eta(t) = eta_p + (eta(t_a) - eta_p) cos(Omega tau) + eta'(t_a) / Omega sin(Omega tau),  tau = t - t_a,   (3)

    ``eta_p`` the quasi-static deflection at t_a (the stop's own impulse is not modelled: a light cart's)."""
    t = np.asarray(t, dtype=float)
    out = modal_response(basis, x0, y, forces, speed, np.minimum(t, t_arrival))
    after = t > t_arrival
    if after.any():
        ta = np.array([float(t_arrival)])
        e_a = modal_response(basis, x0, y, forces, speed, ta)[0]
        v_a = modal_rates(basis, x0, y, forces, speed, ta)[0]
        e_p = quasi_static_response(basis, x0, y, forces, speed, ta)[0]
        omega = np.asarray(basis.frequencies, dtype=float)
        tau = (t[after] - t_arrival)[:, None]
        out[after] = e_p + (e_a - e_p) * np.cos(omega * tau) + v_a / omega * np.sin(omega * tau)
    return out
