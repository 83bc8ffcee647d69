"""The three moving contacts (paper Sec. III, Eq. 15-24).

Contact points on the plate are *material* points that move over it:
A1 = (xi1, y_r), B1 = (xi2, y_r) on rail 1 (the material line y = y_r, direction
n1 = b11) and C1 = (xi3, xi4) free in the plate plane.  A material point r sits at
``S(r) = r + U(r) eta`` (Eq. 11).  The nine scalar position constraints are

    Phi = [P_A2 - S_A1, P_B2 - S_B1, P_C2 - S_C1] = 0               (Eq. 15-17)

Differentiating (Eq. 18-24) gives ``Phi_q nu_dot + Phi_xi xi_dot = 0`` where
``Phi_xi`` holds minus the surface tangents ``t_x = n1 + U_x eta``,
``t_y = n2 + U_y eta`` (the moving-point terms, Eq. 19-20, 23-24).  Once more:

    Phi_q nu_ddot + Phi_xi xi_ddot + gamma = 0

with the complete quadratic-velocity term ``gamma = b_cart - b_plate``; for the
point C, ``b_plate = (xi3'^2 U_xx + 2 xi3' xi4' U_xy + xi4'^2 U_yy) eta
+ 2 (xi3' U_x + xi4' U_y) eta_dot`` (for A and B only the x terms).

Approach 1 (Sec. IV): the four rows ``ELIMINATING_ROWS`` (the n1 components at A
and B, the n1 and n2 components at C) give xi_dot as a function of nu_dot; the
other five rows, with xi_dot substituted, are the constraints kept: ``J5 = L Phi_q``
with ``L = P - Phi_xi[P] Phi_xi[S]^-1 S`` (5, 9).  Since ``L Phi_xi = 0``, the
contact forces ``L^T lambda5`` do no work along the tangents: frictionless.

Planar mode (``rails.mode = "planar"``, the three-DOF extension at the end of the
paper's Sec. VI; six contact coordinates, ``Layout.n_xi = 6``): A1 = (xi1, xi2),
B1 = (xi3, xi4), C1 = (xi5, xi6) are all free in the plate plane.  The six in-plane
rows ``PLANAR_ELIMINATING_ROWS`` give xi_dot, the three normal rows are kept, so the
six hinge DOFs less three constraints leave x, y and yaw (plus the modes).  Every
function below takes its branch from the number of contact coordinates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import CartKinematics
from ..model import Model

#: Rows of the nine constraints used to eliminate xi_dot (A.x, B.x, C.x, C.y).
ELIMINATING_ROWS = np.array([0, 3, 6, 7])
#: The five rows kept as constraints on nu (A.y, A.z, B.y, B.z, C.z).
KEPT_ROWS = np.array([1, 2, 4, 5, 8])
#: Planar mode: the six in-plane rows eliminate xi_dot (A.x, A.y, B.x, B.y, C.x, C.y) ...
PLANAR_ELIMINATING_ROWS = np.array([0, 1, 3, 4, 6, 7])
#: ... and the three normal rows are kept (A.z, B.z, C.z).
PLANAR_KEPT_ROWS = np.array([2, 5, 8])


def contact_rows(n_xi: int) -> tuple[np.ndarray, np.ndarray]:
    """Eliminating and kept rows of the nine constraints for ``n_xi`` = 4 (rails) or 6 (planar)."""
    if n_xi == 6:
        return PLANAR_ELIMINATING_ROWS, PLANAR_KEPT_ROWS
    return ELIMINATING_ROWS, KEPT_ROWS


@dataclass(frozen=True)
class Surface:
    """The plate at the three contact points. Arrays per point k = A, B, C.

    S : (3, 3) positions S_k in b1, m
    U, Ux, Uy, Uxx, Uxy, Uyy : (3, 3, NM) modes and derivatives at the points
    tx, ty : (3, 3) deformed surface tangents d S / d x, d S / d y
    """

    S: np.ndarray
    U: np.ndarray
    Ux: np.ndarray
    Uy: np.ndarray
    Uxx: np.ndarray
    Uxy: np.ndarray
    Uyy: np.ndarray
    tx: np.ndarray
    ty: np.ndarray


def material_points(model: Model, xi: np.ndarray) -> np.ndarray:
    """Material coordinates (x, y) of A1, B1, C1, (3, 2) m, from ``xi`` (4,) or, planar, (6,)."""
    if len(xi) == 6:
        return np.array(xi).reshape(3, 2)
    yr = model.rail1_y
    return np.array([[xi[0], yr], [xi[1], yr], [xi[2], xi[3]]])


def plate_surface(model: Model, xi: np.ndarray, eta: np.ndarray) -> Surface:
    """Evaluate the deformed plate at the contact points (Eq. 11 at A1, B1, C1)."""
    r = material_points(model, xi)
    s = model.basis.evaluate(r[:, 0], r[:, 1])
    r3 = np.zeros((3, 3))
    r3[:, :2] = r
    S = r3 + s.u @ eta
    tx = s.ux @ eta
    tx[:, 0] += 1.0
    ty = s.uy @ eta
    ty[:, 1] += 1.0
    return Surface(S, s.u, s.ux, s.uy, s.uxx, s.uxy, s.uyy, tx, ty)


def residual(kin_points: np.ndarray, surf: Surface) -> np.ndarray:
    """Nine position constraints Phi (Eq. 15-17), (9,) m."""
    return (kin_points[:3] - surf.S).reshape(9)


def jacobians(model: Model, kin: CartKinematics, surf: Surface) -> tuple[np.ndarray, np.ndarray]:
    """``Phi_q`` (9, n) and ``Phi_xi`` (9, n_xi) of the position constraints (n_xi = 4, planar 6)."""
    Phi_q = kin.J[:3].copy()
    Phi_q[:, :, 6:] -= surf.U
    if model.layout.n_xi == 6:        # planar: column 2k is x, 2k + 1 is y of point k
        Phi_xi = np.zeros((3, 3, 6))
        for k in range(3):
            Phi_xi[k, :, 2 * k] = -surf.tx[k]
            Phi_xi[k, :, 2 * k + 1] = -surf.ty[k]
        return Phi_q.reshape(9, -1), Phi_xi.reshape(9, 6)
    Phi_xi = np.zeros((3, 3, 4))
    Phi_xi[0, :, 0] = -surf.tx[0]
    Phi_xi[1, :, 1] = -surf.tx[1]
    Phi_xi[2, :, 2] = -surf.tx[2]
    Phi_xi[2, :, 3] = -surf.ty[2]
    return Phi_q.reshape(9, -1), Phi_xi.reshape(9, 4)


@dataclass(frozen=True)
class Elimination:
    """Approach 1: xi_dot eliminated with four rows, five constraints kept.

    Shapes on the rails (planar mode: six rows eliminate, three are kept, k = 3):

    xi_of_v : (4, n) with ``xi_dot = xi_of_v @ nu_dot`` (Eq. 18 dotted with n1, the remark after Eq. 34;
        the paper's printed Eq. 31 is its small-angle form at eta = 0)
    L : (5, 9) map from the nine constraint rows to the five kept
    J5 : (5, n) Jacobian of the kept constraints, ``J5 = L Phi_q``
    S_inv : (4, 4) inverse of the eliminating rows of ``Phi_xi``
    rows : (4,) the eliminating rows (:data:`ELIMINATING_ROWS` or :data:`PLANAR_ELIMINATING_ROWS`)
    """

    xi_of_v: np.ndarray
    L: np.ndarray
    J5: np.ndarray
    S_inv: np.ndarray
    rows: np.ndarray


def eliminate(Phi_q: np.ndarray, Phi_xi: np.ndarray) -> Elimination:
    """Split the nine velocity constraints into xi_dot equations and five constraints
    (planar, ``Phi_xi`` (9, 6): six xi_dot equations and three constraints)."""
    rows, kept = contact_rows(Phi_xi.shape[1])
    S_inv = np.linalg.inv(Phi_xi[rows])       # (4, 4) or (6, 6); -I on a transverse-mode plate
    xi_of_v = -S_inv @ Phi_q[rows]
    L = np.zeros((len(kept), 9))
    L[np.arange(len(kept)), kept] = 1.0
    L[:, rows] -= Phi_xi[kept] @ S_inv
    return Elimination(xi_of_v, L, L @ Phi_q, S_inv, rows)


def gamma(kin: CartKinematics, surf: Surface, xi_dot: np.ndarray, eta: np.ndarray,
          eta_dot: np.ndarray) -> np.ndarray:
    """Quadratic-velocity term of the nine acceleration constraints, (9,) m/s^2.

    ``d2/dt2 Phi = Phi_q nu_ddot + Phi_xi xi_ddot + gamma``; the plate part holds
    every term of a point sliding over a moving surface.  ``xi_dot`` (4,) or, planar,
    (6,): then A1 and B1 have y-rates too, and their w_xy, w_yy and U_y terms.
    """
    if len(xi_dot) == 6:
        sx, sy = xi_dot[0::2], xi_dot[1::2]             # x- and y-rates of A1, B1, C1
    else:
        sx = np.array([xi_dot[0], xi_dot[1], xi_dot[2]])   # x-rate of A1, B1, C1
        sy = np.array([0.0, 0.0, xi_dot[3]])               # y-rate
    curv = (sx[:, None, None] ** 2 * surf.Uxx + 2.0 * (sx * sy)[:, None, None] * surf.Uxy
            + sy[:, None, None] ** 2 * surf.Uyy) @ eta
    conv = 2.0 * (sx[:, None, None] * surf.Ux + sy[:, None, None] * surf.Uy) @ eta_dot
    return (kin.bias[:3] - curv - conv).reshape(9)
