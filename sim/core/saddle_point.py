"""The saddle-point system of Eq. 25 solved through the structure of its mass matrix.

The mass matrix of approach 1 is the identity on the modal block plus the rigid
cart's low-rank part (paper Eq. 14, 28; :func:`tricontact.sim.dynamics.eliminated.mass_and_forces`)::

    M = Jcart^T Mc Jcart + diag(0_6, I_NM),   Jcart = [Jc; Jw] = [A | B]   (6, 6 + NM)

with ``Mc = diag(m I3, I_s)`` (6, 6) the cart's spatial inertia.  In the velocity
variables ``x = (V, eta_dot)`` with ``V = Jcart nu_dot`` (the cart's spatial velocity:
mass-centre velocity and angular velocity) the map is ``nu_dot = P x`` with

    P = [[A^-1, -A^-1 B], [0, I]],   P^T M P = diag(Mc, I_NM)

block diagonal.  The saddle-point system ``M a = Q + J^T lam``, ``J a = c`` becomes
(:func:`solve_cart_space`)::

    Mc x_c = -f + Kc^T lam,   x_e = -k + Ke^T lam,   Kc x_c + Ke x_e = c

with ``[Kc | Ke] = J P`` and ``[-f; -k] = P^T Q``, and the multipliers follow from the
small (m, m) Schur complement ``S = Kc Mc^-1 Kc^T + Ke Ke^T``: O(m^2 NM) work for m
constraints, never a dense (6 + NM)-square factorisation.  The dense null-space
solve :func:`tricontact.sim.dynamics.eliminated.solve_saddle` stays as the reference (a test compares them).

In practice the metric is factored out first (:func:`solve_whitened`):
with ``L L^T = Mc^-1`` the rows ``[Kc L | Ke]`` act on variables with an identity
metric, and ``S`` is one (m, N) @ (N, m) product.

Rank check: ``S = (K W^-1/2)(K W^-1/2)^T`` with the block-diagonal metric
``W = diag(Mc, I)``; the Cholesky factor of the unit-diagonal scaling of S is the
R^T of a QR factorisation of the row-scaled ``(K W^-1/2)^T``, so its smallest
diagonal entry is the analogue, in the kinetic-energy metric, of the dense
solve's |R_ii| check; below :data:`~tricontact.sim.core.tolerances.RANK_TOL` (or S not positive
definite) :class:`~tricontact.sim.core.errors.SingularConstraints` is raised.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dposv

from .errors import SingularConstraints
from .tolerances import RANK_TOL



def solve_whitened(K: np.ndarray, g: np.ndarray, c: np.ndarray, t: float = np.nan):
    """Solve ``x = K^T lam - g``, ``K x = c``: the saddle-point system with an identity metric.

    The cart-space system with its metric factored out (``x_c = L y``, ``L L^T = Mc^-1``):
    ``K = [Kc L | Ke]``, ``g = [L^T f; k]``.  The multipliers solve ``(K K^T) lam = c + K g``
    by Cholesky of the unit-diagonal form, whose diagonal is the rank check (module docstring).

    Parameters
    ----------
    K : (m, N) whitened constraint rows
    g : (N,) whitened bias
    c : (m,) right-hand side of the constraints
    t : float
        Simulated time, only for the error message.

    Returns ``x`` (N,) and ``lam`` (m,).
    """
    S = K @ K.T
    d = 1.0 / np.sqrt(S.diagonal())
    chol, y, info = dposv(S * np.multiply.outer(d, d), (c + K @ g) * d)
    if info:
        raise SingularConstraints(t, "constraint Jacobian is singular (Schur complement of the "
                                     "constraints not positive definite)")
    low = chol.diagonal().min()
    if not low > RANK_TOL:
        raise SingularConstraints(t, f"constraint Jacobian is singular (Cholesky diagonal min {low:.3g} "
                                     f"< {RANK_TOL:g} after scaling)")
    lam = y * d
    return K.T @ lam - g, lam


def solve_cart_space(Minv_c: np.ndarray, f: np.ndarray, Kc: np.ndarray, Ke: np.ndarray | None,
                     k: np.ndarray | None, c: np.ndarray, t: float = np.nan):
    """Solve the saddle-point system in cart-space variables (module docstring).

    Parameters
    ----------
    Minv_c : (6, 6) inverse of the cart's spatial inertia Mc (1/kg, 1/(kg m^2) blocks)
    f : (6,) cart-space bias: ``Mc x_c = -f + Kc^T lam`` (N, N m)
    Kc : (m, 6) constraint rows on the cart's spatial velocity
    Ke : (m, NM) constraint rows on the modal rates, or None for a frozen plate
        (``x_e = 0``)
    k : (NM,) modal bias, ``x_e = -k + Ke^T lam`` (Omega^2 eta for the plate), or None
    c : (m,) right-hand side of the acceleration constraints
    t : float
        Simulated time, only for the error message.

    Returns ``x_c`` (6,), ``x_e`` (NM,) or None, ``lam`` (m,).
    """
    L = np.linalg.cholesky(Minv_c)
    if Ke is None:
        y, lam = solve_whitened(Kc @ L, L.T @ f, c, t)
        return L @ y, None, lam
    y, lam = solve_whitened(np.hstack([Kc @ L, Ke]), np.concatenate([L.T @ f, k]), c, t)
    return L @ y[:6], y[6:], lam


def solve_saddle_structured(Mc: np.ndarray, Jcart: np.ndarray, Q: np.ndarray, J: np.ndarray,
                            c: np.ndarray, t: float = np.nan):
    """Solve ``M a = Q + J^T lam``, ``J a = c`` for ``M = Jcart^T Mc Jcart + diag(0_6, I)``.

    The general form of the structured solve, in O(m^2 NM + 36 NM) (module docstring);
    same results as :func:`tricontact.sim.dynamics.eliminated.solve_saddle` on the assembled M.

    Parameters
    ----------
    Mc : (6, 6) cart spatial inertia, symmetric positive definite
    Jcart : (6, n) cart spatial-velocity Jacobian ``[Jc; Jw]``, its first 6 x 6 block invertible
    Q : (n,) generalised forces
    J : (m, n) constraint Jacobian, full row rank
    c : (m,)
    t : float
        Simulated time, only for the error message.

    Returns ``a`` (n,) and ``lam`` (m,).
    """
    A, B = Jcart[:, :6], Jcart[:, 6:]
    Kc = np.linalg.solve(A.T, J[:, :6].T).T            # J_c A^-1, (m, 6)
    Ke = J[:, 6:] - Kc @ B
    f = -np.linalg.solve(A.T, Q[:6])                   # P^T Q = [-f; -k]
    k = -(Q[6:] + B.T @ f)
    x_c, x_e, lam = solve_cart_space(np.linalg.inv(Mc), f, Kc, Ke, k, c, t)
    a = np.empty(Jcart.shape[1])
    a[6:] = x_e
    a[:6] = np.linalg.solve(A, x_c - B @ x_e)
    return a, lam


def solve_massless(A: np.ndarray, G2: np.ndarray, r: np.ndarray, t: float = np.nan, what: str = "saddle-point",
                   fixed: tuple[int, np.ndarray] | None = None):
    """Multipliers and massless-coordinate accelerations of a partitioned saddle-point system, of one state or a
    stack of K (a leading axis on every argument and result).

    With the invertible mass block already eliminated, solve
    ``[[A, G2], [G2^T, 0]] [lam; s] = [r; 0]`` for ``lam`` (m,) and ``s`` (k,), where
    ``A = G1 M1^-1 G1^T`` (m, m), ``G2`` (m, k) the columns of the massless coordinates
    (the contact coordinates xi: their force ``G2^T lam`` vanishes, frictionless) and ``r`` (m,).  ``fixed = (j,
    value)`` replaces the massless coordinate j's equation ``G2[:, j]^T lam = 0`` by ``s_j = value`` (a prescribed
    drive's rheonomic row).  Used by approach 2 (:mod:`tricontact.sim.dynamics.augmented`) and the inertial
    formulation; raises :class:`~tricontact.sim.core.errors.SingularConstraints` naming ``what`` when the matrix is
    singular.
    """
    m, k = G2.shape[-2:]
    K = np.zeros(A.shape[:-2] + (m + k, m + k))
    K[..., :m, :m] = A
    K[..., :m, m:] = G2
    K[..., m:, :m] = np.swapaxes(G2, -1, -2)
    b = np.zeros(A.shape[:-2] + (m + k,))
    b[..., :m] = r
    if fixed is not None:
        j, value = fixed
        K[..., m + j, :] = 0.0
        K[..., m + j, m + j] = 1.0
        b[..., m + j] = value
    try:
        sol = np.linalg.solve(K, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        raise SingularConstraints(t, f"{what} matrix is singular") from None
    return sol[..., :m], sol[..., m:]
