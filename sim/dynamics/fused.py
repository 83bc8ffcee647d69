"""The approach-1 right-hand side in O(NM) work and a few dozen numpy calls.

The same equations as the stages of :func:`tricontact.sim.dynamics.eliminated.evaluate` -- hinge
kinematics (Eq. 2-10), the moving contacts (Eq. 15-24), approach 1's elimination
of xi_dot (Sec. IV) and Eq. 25 -- fused for the analytic plate with transverse
modes (``model.fused_path``) and solved through the structure of the mass matrix
(:mod:`tricontact.sim.core.saddle_point`).  Nothing of size (n, n) or (9, n) is ever formed:

1. node p: ``[u_p, beta]`` and their rates from one (6, NM) @ (NM, 2) product;
2. the cart: p frame, hinge rotation, angular velocity, the velocity-quadratic
   accelerations of the three feet and the mass centre, in 3-vectors and 3 x 3s;
3. the plate at A1, B1, C1 (:func:`plate_at_contacts`): sin/cos tables of the
   three contact points (the rail's sin(k pi y_r / b) precomputed), one batched
   product for w, its slopes, curvatures and rates;
4. elimination: for transverse modes the tangents are (1, 0, w_x), (0, 1, w_y), so
   ``S = -I`` and the five kept constraints are the y rows of A, B and the
   *normal* rows ``n = (-w_x, -w_y, 1)`` of A, B, C; the kept Jacobian in cart-space
   variables is ``[n, r x n | -n_z psi]`` per row (r: the foot from the mass centre);
5. the saddle-point system in cart-space variables whitened by ``Mc^-1/2``, a 5 x 5
   Schur complement (:func:`tricontact.sim.core.saddle_point.solve_whitened`), mapped back to nu_ddot with
   one 6 x 6 solve.

A test checks every output against the staged path with the dense solve at 4, 16
and 64 modes (``tests/unit/test_saddle.py``).
"""
from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgesv

from ..core.errors import SingularConstraints
from ..model import Model
from ..core.rotations import Euler123, accel_matrix, cross, cross3, skew3
from ..core.saddle_point import solve_whitened

#: Foot (0 = A, 1 = B, 2 = C) of each of the five kept constraint rows (A.y, A.z, B.y, B.z, C.z).
KEPT_POINT = np.array([0, 0, 1, 1, 2])
#: (3, 5) sums the five kept rows' forces into the three feet.
ROW_TO_FOOT = np.array([[1.0, 1, 0, 0, 0], [0, 0, 1, 1, 0], [0, 0, 0, 0, 1]])
#: Minus the z component of each kept row's direction: the rail-y rows do not touch the plate.
_MINUS_NZ = np.array([[0.0], [-1.0], [0.0], [-1.0], [-1.0]])
_EY = (0.0, 1.0, 0.0)


def plate_at_contacts(model: Model, xi: np.ndarray, E: np.ndarray):
    """The transverse plate at A1, B1, C1 (Eq. 11, 26-27).

    Parameters
    ----------
    xi : (4,) contact coordinates, m
    E : (2, NM) ``[eta, eta_dot]``

    Returns ``psi`` (3, NM), the mode values at the three points (1/sqrt(kg)), and
    ``vals`` (4, 3, 4): per trig product (sx sy, sx cy, cx sy, cx cy) and point the
    columns of :func:`tricontact.sim.model._contact_weights`: ``vals[0]`` = (w, w_xx, w_yy, w_dot),
    ``vals[1]`` = (w_y, w_y_dot, ., .), ``vals[2]`` = (w_x, w_x_dot, ., .),
    ``vals[3]`` = (w_xy, ., ., .).
    """
    basis = model.basis
    kxx = np.multiply.outer(xi[:3], basis.kx)            # (3, NM)
    trig = np.empty((2, 1, 3, kxx.shape[1]))
    np.sin(kxx, out=trig[0, 0])
    np.cos(kxx, out=trig[1, 0])
    ytrig = np.empty((1, 2, 3, kxx.shape[1]))
    ytrig[0, :, :2] = model.rail_trig[:, None]
    kyy = basis.ky * xi[3]
    np.sin(kyy, out=ytrig[0, 0, 2])
    np.cos(kyy, out=ytrig[0, 1, 2])
    prod = (trig * ytrig).reshape(4, 3, -1)            # sx sy, sx cy, cx sy, cx cy
    w = model.contact_weights
    vals = prod @ (w[0] * E[0][:, None] + w[1] * E[1][:, None])
    psi = basis.amplitude * prod[0]
    return psi, vals


def contact_positions(model: Model, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Positions S of A1, B1, C1 on the deformed transverse plate (Eq. 11), (3, 3) m in b1."""
    basis = model.basis
    sy = np.empty((3, len(eta)))
    sy[:2] = model.rail_trig[0]
    np.sin(basis.ky * xi[3], out=sy[2])
    S = np.empty((3, 3))
    S[:, 0] = xi[:3]
    S[:2, 1] = model.rail1_y
    S[2, 1] = xi[3]
    S[:, 2] = (np.sin(np.multiply.outer(xi[:3], basis.kx)) * sy) @ (basis.amplitude * eta)
    return S


def contact_slopes(model: Model, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Slopes ``(w_x, w_y)`` of the transverse plate at A1, B1, C1, (3, 2) (Eq. 11)."""
    basis = model.basis
    kxx = np.multiply.outer(xi[:3], basis.kx)
    sy = np.empty((2, 3, len(eta)))
    sy[:, :2] = model.rail_trig[:, None]
    np.sin(basis.ky * xi[3], out=sy[0, 2])
    np.cos(basis.ky * xi[3], out=sy[1, 2])
    ce = basis.amplitude * eta
    return np.column_stack([(np.cos(kxx) * sy[0]) @ (basis.kx * ce), (np.sin(kxx) * sy[1]) @ (basis.ky * ce)])


def _cart(model: Model, X: np.ndarray, P6: np.ndarray):
    """Stage 2: cart kinematics from ``X`` = (2, n) [q; v] and ``P6`` = W_p [eta, eta_dot].

    Returns a dict of the pieces the later stages need (b1 components):
    ``Cy`` (3, 3) map of y_dot into velocity, ``G`` (3, 3) of theta_dot into omega,
    ``Hb`` (3, 3) of beta_dot into omega_p, ``omega`` (3,) rad/s, ``v_feet`` (3, 3)
    velocities of A2, B2, C2 (m/s), ``bias`` (4, 3) bias accelerations of the feet and
    the mass centre (m/s^2), ``alpha_bias`` (3,) rad/s^2, ``lever`` (3, 3) feet from
    the mass centre, ``arm`` (3,) mass centre from q, ``rho_c`` (3,) mass centre from
    p (m), ``I_s``, ``I_isqrt`` (3, 3) spatial inertia and its inverse square root, ``gyro``
    (whether the gyroscopic term applies), ``feet`` (3, 3) positions of A2, B2, C2, m.
    """
    u = P6.T.tolist()                       # [[u_p, beta], [u_p_dot, beta_dot]]
    beta, beta_d = u[0][3:], u[1][3:]
    ud_p = P6[:3, 1]
    yq = X[:, 0:3]                          # (2, 3): y, y_dot
    if model.small_angle:
        th = X[0, 3:6]
        Bs = skew3(beta)
        Cy = np.eye(3) + Bs
        omega = P6[3:, 1] + X[1, 3:6]
        d = model.d_points                  # (4, 3) in b2 = b1 to first order
        vy = Cy @ yq[1] + cross(P6[3:, 1], yq[0])
        v_pts = ud_p + vy + cross(omega, d)
        bias = np.broadcast_to(2.0 * cross(P6[3:, 1], yq[1]), (4, 3))
        phi = P6[3:, 0] + th
        feet = model.r_p + P6[:3, 0] + yq[0] + cross(P6[3:, 0], yq[0]) + d[:3] + cross(phi, d[:3])
        return dict(Cy=Cy, G=np.eye(3), Hb=np.eye(3), omega=omega, v_feet=v_pts[:3], bias=bias,
                    alpha_bias=np.zeros(3), lever=model.d_lever, arm=d[3], rho_c=yq[0] + d[3],
                    I_isqrt=model.inertia_inv_sqrt, I_s=model.inertia, gyro=False, feet=feet)
    Cp, Hb, Hbd = model.p_rotation.frame(beta, beta_d)
    Rh, Ht, Htd = Euler123.frame(X[0, 3:6].tolist(), X[1, 3:6].tolist())
    R = Cp @ Rh
    G = Cp @ Ht
    omega_p = Hb @ P6[3:, 1]
    rr = Cp @ np.column_stack([yq[0], yq[1], Htd])    # rho, rho_d_rel, Cp Htd
    rho, rho_d = rr[:, 0], rr[:, 1]
    w_rel = G @ X[1, 3:6]
    omega = omega_p + w_rel
    wp, wr = omega_p.tolist(), w_rel.tolist()
    alpha = Hbd + rr[:, 2] + np.array([wp[1] * wr[2] - wp[2] * wr[1], wp[2] * wr[0] - wp[0] * wr[2],
                                       wp[0] * wr[1] - wp[1] * wr[0]])
    D = model.d_points @ R.T                          # (4, 3) q -> points
    Kp = accel_matrix(Hbd.tolist(), wp)
    Wp = skew3(wp)
    common = Kp @ rho + 2.0 * (Wp @ rho_d)
    K = accel_matrix(alpha.tolist(), omega.tolist())
    bias = common + D @ K.T
    v_pts = ud_p + Wp @ rho + rho_d + D @ skew3(omega.tolist()).T
    I_s = R @ model.inertia @ R.T
    return dict(Cy=Cp, G=G, Hb=Hb, omega=omega, v_feet=v_pts[:3], bias=bias,
                alpha_bias=alpha, lever=D[:3] - D[3], arm=D[3], rho_c=rho + D[3],
                I_isqrt=R @ model.inertia_inv_sqrt @ R.T, I_s=I_s, gyro=True,
                feet=(model.r_p + P6[:3, 0] + rho) + D[:3])


def evaluate_fused(model: Model, flat: np.ndarray, t: float = np.nan,
                  baumgarte: tuple[float, float] | None = None):
    """Right-hand side of approach 1 for a transverse-mode plate (module docstring).

    The fused rewrite of the staged stages, numbered 1-6 in the module docstring and marked in the body; its
    intermediates stay local arrays (one call per right-hand side evaluation is what makes it O(NM) in few numpy
    calls), the last stage in :func:`_hinge_accelerations`.

    Parameters
    ----------
    flat : (2n + 4,) state (:mod:`tricontact.sim.core.state` layout)
    t : float, s (for error messages)
    baumgarte : (alpha, beta) in 1/s, optional
        Baumgarte's feedback as in :func:`tricontact.sim.dynamics.eliminated.evaluate`.

    Returns ``derivative`` (2n + 4,), ``nu_ddot`` (n,), ``xi_dot`` (4,) m/s and
    ``forces`` (3, 3) N, the force of the plate on the cart at A, B, C in b1.
    """
    n = model.n_coords
    X = flat[:2 * n].reshape(2, n)
    E = X[:, 6:]
    xi = flat[2 * n:]
    P6 = model.W_p @ E.T                            # (6, 2)
    k = _cart(model, X, P6)
    psi, vals = plate_at_contacts(model, xi, E)
    (_, wxx_, wyy_, wd_), (wy_, wyd_, _, _), (wx_, wxd_, _, _), (wxy_, _, _, _) = vals.transpose(0, 2, 1).tolist()
    # Elimination (transverse modes, S = -I): xi_dot from the x rows of A, B, C and the y row of C.
    vf = k["v_feet"].tolist()
    sx = (vf[0][0], vf[1][0], vf[2][0])
    sy = vf[2][1]
    xi_dot = np.array([sx[0], sx[1], sx[2], sy])
    # Plate side of the quadratic-velocity term at each foot (z only, Eq. 19-20, 23-24).
    pz = [sx[i] * sx[i] * wxx_[i] + 2.0 * sx[i] * wxd_[i] for i in range(3)]
    pz[2] += 2.0 * sx[2] * sy * wxy_[2] + sy * sy * wyy_[2] + 2.0 * sy * wyd_[2]
    g = k["bias"].tolist()                          # feet then mass centre
    # The five kept rows: n . (gamma_foot), n = (0, 1, 0) or the normal (-w_x, -w_y, 1).
    nA, nB, nC = (-wx_[0], 0.0, 1.0), (-wx_[1], 0.0, 1.0), (-wx_[2], -wy_[2], 1.0)
    c = [-g[0][1], -(nA[0] * g[0][0] + g[0][2] - pz[0]), -g[1][1],
         -(nB[0] * g[1][0] + g[1][2] - pz[1]), -(nC[0] * g[2][0] + nC[1] * g[2][1] + g[2][2] - pz[2])]
    lv = k["lever"].tolist()
    rows = []
    for nrm, (r1, r2, r3) in ((_EY, lv[0]), (nA, lv[0]), (_EY, lv[1]), (nB, lv[1]), (nC, lv[2])):
        n1, n2, n3 = nrm
        rows.append((n1, n2, n3, r2 * n3 - r3 * n2, r3 * n1 - r1 * n3, r1 * n2 - r2 * n1))
    Kc = np.array(rows)                             # (5, 6) on V = [v_cm, omega]
    if baumgarte is not None:
        alpha_b, beta_b = baumgarte
        Phi = _residual(model, k, psi, E[0], xi)
        xi_dot = xi_dot + beta_b * np.array([Phi[0, 0], Phi[1, 0], Phi[2, 0], Phi[2, 1]])
        vrel = k["v_feet"].copy()                   # J5 nu_dot = n . (v_foot - v_plate)
        vrel[:, 2] -= wd_
        N = Kc[:, :3]
        c = (np.array(c) - 2.0 * alpha_b * (N * vrel[KEPT_POINT]).sum(1)
             - beta_b**2 * (N * Phi[KEPT_POINT]).sum(1))
    else:
        c = np.array(c)
    # Cart-space inertia and bias (Newton-Euler of the rigid cart), whitened by L = Mc^-1/2.
    m = model.mass
    I_s = k["I_s"]
    w = k["omega"]
    Lr = k["I_isqrt"]                               # rotational block of L (3, 3)
    ls = 1.0 / np.sqrt(m)
    f_rot = I_s @ k["alpha_bias"]
    if k["gyro"]:
        f_rot = f_rot + cross3(w.tolist(), (I_s @ w).tolist())
    nm = n - 6
    frozen = model.scene.plate.frozen
    N = 6 if frozen else n
    K = np.empty((5, N))
    K[:, :3] = Kc[:, :3] * ls
    K[:, 3:6] = Kc[:, 3:] @ Lr
    g = np.empty(N)
    g[:3] = (m * ls) * k["bias"][3]
    g[3:6] = Lr @ f_rot
    if not frozen:
        np.multiply(psi[KEPT_POINT], _MINUS_NZ, out=K[:, 6:])    # -n_z psi: the plate under the foot
        np.multiply(model.omega2, E[0], out=g[6:])
    y, lam = solve_whitened(K, g, c, t)
    x_c = np.empty(6)
    x_c[:3] = ls * y[:3]
    x_c[3:] = Lr @ y[3:6]
    x_e = np.zeros(nm) if frozen else y[6:]
    a_c = _hinge_accelerations(model, k, x_c, x_e, t)
    deriv = np.empty(2 * n + 4)
    deriv[:n] = X[1]
    deriv[n:n + 6] = a_c
    deriv[n + 6:2 * n] = x_e
    deriv[2 * n:] = xi_dot
    forces = ROW_TO_FOOT @ (lam[:, None] * Kc[:, :3])
    return deriv, deriv[n:2 * n], xi_dot, forces


def _hinge_accelerations(model: Model, k: dict, x_c: np.ndarray, x_e: np.ndarray, t: float) -> np.ndarray:
    """Stage 6 back to nu_ddot: the hinge chain's accelerations ``[y_dd; th_dd]`` (6,) (m/s^2, rad/s^2) solving
    ``A [y_dd; th_dd] = x_c - B eta_dd`` (:mod:`tricontact.sim.core.saddle_point`; A, B of the cart Jacobian) from
    the cart-space accelerations ``x_c`` (6,) and the modes' ``x_e`` (NM,); ``k`` :func:`_cart`'s."""
    e6 = model.W_p @ x_e                            # [U_p eta_dd, B_p eta_dd]
    o1, o2, o3 = (k["Hb"] @ e6[3:]).tolist()
    p1, p2, p3 = k["rho_c"].tolist()
    rhs6 = x_c - e6
    rhs6[3:] = x_c[3:] - (o1, o2, o3)
    rhs6[0] += p2 * o3 - p3 * o2
    rhs6[1] += p3 * o1 - p1 * o3
    rhs6[2] += p1 * o2 - p2 * o1
    A6 = np.zeros((6, 6))
    A6[:3, :3] = k["Cy"]
    A6[:3, 3:] = skew3((-k["arm"]).tolist()) @ k["G"]
    A6[3:, 3:] = k["G"]
    _, _, a_c, info = dgesv(A6, rhs6)
    if info:
        raise SingularConstraints(t, "the hinge angles are singular (Euler 1-2-3 at pitch +-pi/2)")
    return a_c


def _residual(model: Model, k: dict, psi: np.ndarray, eta: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """The nine position constraints Eq. 15-17 with the model's kinematics, (3, 3) m."""
    S = np.zeros((3, 3))
    S[:, 0] = xi[:3]
    S[:2, 1] = model.rail1_y
    S[2, 1] = xi[3]
    S[:, 2] = psi @ eta
    return k["feet"] - S
