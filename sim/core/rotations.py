"""Rotation parametrisations with their angular-velocity maps.

Every parametrisation ``phi -> R`` (3,) -> (3, 3) used by the hinge chain comes with

* ``H(phi)`` (3, 3): the *parent-frame* angular velocity is ``omega = H(phi) @ phi_dot``;
* ``Hdot(phi, phi_dot)`` (3,): the velocity-quadratic part of ``d/dt (H phi_dot)``,
  i.e. ``d/dt(H(phi)) @ phi_dot``, so that ``alpha = H phi_ddot + Hdot``.

Two maps are provided:

* :class:`Euler123` -- body-fixed 1-2-3 angles, ``R = Rx(phi1) Ry(phi2) Rz(phi3)``
  (the paper's Euler sequence, Eq. 6, for the hinge angles theta);
* :class:`ExpMap` -- the exponential map ``R = exp(skew(phi))`` (Rodrigues), with
  ``H`` the left Jacobian of SO(3).

Both are proper rotations for every ``phi``; the choice for the p frame is only a
parametrisation (the outputs must not depend on it, and a test checks that).
The small-angle model does not use these classes (see ``tricontact.sim.contact.kinematics``).
"""
from __future__ import annotations

import math

import numpy as np

#: Below this rotation angle (rad) the exponential map's coefficients use their
#: Taylor series; the truncation error there is below 1e-17 relative.
EXP_SERIES_ANGLE = 1e-3


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` for (..., 3) arrays, without its axis handling (ten times cheaper on small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def accel_matrix(alpha, omega) -> np.ndarray:
    """``K`` (3, 3) with ``K d = alpha x d + omega x (omega x d)``; sequences of floats in.

    The velocity-quadratic acceleration of a point at offset d on a body turning at
    omega (rad/s) with angular acceleration alpha (rad/s^2), as one matrix for many d.
    """
    a1, a2, a3 = alpha
    w1, w2, w3 = omega
    ww = w1 * w1 + w2 * w2 + w3 * w3
    return np.array([[w1 * w1 - ww, w1 * w2 - a3, w1 * w3 + a2],
                     [w2 * w1 + a3, w2 * w2 - ww, w2 * w3 - a1],
                     [w3 * w1 - a2, w3 * w2 + a1, w3 * w3 - ww]])


def cross3(a, b) -> tuple[float, float, float]:
    """Cross product of two sequences of three Python floats (no numpy call)."""
    a1, a2, a3 = a
    b1, b2, b3 = b
    return (a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1)


def skew3(v) -> np.ndarray:
    """:func:`skew` of a sequence of three Python floats."""
    v1, v2, v3 = v
    return np.array([[0.0, -v3, v2], [v3, 0.0, -v1], [-v2, v1, 0.0]])


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix: ``skew(v) @ x == np.cross(v, x)``. (..., 3) -> (..., 3, 3)."""
    v = np.asarray(v)
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def euler123_angles(R: np.ndarray) -> np.ndarray:
    """Body-fixed 1-2-3 angles (roll, pitch, yaw) of ``R = Rx(roll) Ry(pitch) Rz(yaw)``.

    roll = atan2(-R23, R33), pitch = asin(R13), yaw = atan2(-R12, R11) (the CSV's attitude channels).

    Parameters
    ----------
    R : ndarray, (3, 3) or (..., 3, 3)
        Rotation matrices (of b2 in b1 for the cart).

    Returns
    -------
    ndarray, (..., 3)
        Roll, pitch, yaw, rad; pitch in [-pi/2, pi/2].
    """
    R = np.asarray(R)
    roll = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
    pitch = np.arcsin(np.clip(R[..., 0, 2], -1.0, 1.0))
    yaw = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


class Euler123:
    """Body-fixed 1-2-3 Euler angles, ``R = Rx(phi1) Ry(phi2) Rz(phi3)``.

    The parent-frame angular velocity is
    ``omega = e1 phi1' + Rx e2 phi2' + Rx Ry e3 phi3'`` (paper Eq. 6 with the unit
    vectors l_i of the 1-2-3 sequence).  Singular at ``phi2 = +-pi/2``.
    """

    name = "euler123"

    @staticmethod
    def matrix(phi: np.ndarray) -> np.ndarray:
        c1, c2, c3 = np.cos(phi)
        s1, s2, s3 = np.sin(phi)
        return np.array([
            [c2 * c3, -c2 * s3, s2],
            [c1 * s3 + s1 * s2 * c3, c1 * c3 - s1 * s2 * s3, -s1 * c2],
            [s1 * s3 - c1 * s2 * c3, s1 * c3 + c1 * s2 * s3, c1 * c2],
        ])

    @staticmethod
    def H(phi: np.ndarray) -> np.ndarray:
        c1, c2 = np.cos(phi[0]), np.cos(phi[1])
        s1, s2 = np.sin(phi[0]), np.sin(phi[1])
        return np.array([[1.0, 0.0, s2], [0.0, c1, -s1 * c2], [0.0, s1, c1 * c2]])

    @staticmethod
    def frame(phi, phi_dot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(matrix(phi), H(phi), Hdot(phi, phi_dot))`` in one pass on Python floats.

        ``phi``, ``phi_dot``: sequences of three floats (rad, rad/s).  The hot path's
        form: the same values as the three methods for about a tenth of the calls.
        """
        p1, p2, p3 = phi
        d1, d2, d3 = phi_dot
        c1, c2, c3 = math.cos(p1), math.cos(p2), math.cos(p3)
        s1, s2, s3 = math.sin(p1), math.sin(p2), math.sin(p3)
        R = np.array([
            [c2 * c3, -c2 * s3, s2],
            [c1 * s3 + s1 * s2 * c3, c1 * c3 - s1 * s2 * s3, -s1 * c2],
            [s1 * s3 - c1 * s2 * c3, s1 * c3 + c1 * s2 * s3, c1 * c2],
        ])
        H = np.array([[1.0, 0.0, s2], [0.0, c1, -s1 * c2], [0.0, s1, c1 * c2]])
        Hd = np.array([
            c2 * d2 * d3,
            -s1 * d1 * d2 + (s1 * s2 * d2 - c1 * c2 * d1) * d3,
            c1 * d1 * d2 + (-s1 * c2 * d1 - c1 * s2 * d2) * d3,
        ])
        return R, H, Hd

    @staticmethod
    def Hdot(phi: np.ndarray, phi_dot: np.ndarray) -> np.ndarray:
        c1, c2 = np.cos(phi[0]), np.cos(phi[1])
        s1, s2 = np.sin(phi[0]), np.sin(phi[1])
        d1, d2, d3 = phi_dot
        return np.array([
            c2 * d2 * d3,
            -s1 * d1 * d2 + (s1 * s2 * d2 - c1 * c2 * d1) * d3,
            c1 * d1 * d2 + (-s1 * c2 * d1 - c1 * s2 * d2) * d3,
        ])


def _exp_coefficients(th2: float) -> tuple[float, float, float, float]:
    """a = (1-cos)/th^2, b = (th-sin)/th^3 and their th-derivatives divided by th."""
    if th2 < EXP_SERIES_ANGLE**2:
        a = 0.5 - th2 / 24.0 + th2 * th2 / 720.0
        b = 1.0 / 6.0 - th2 / 120.0 + th2 * th2 / 5040.0
        da = -1.0 / 12.0 + th2 / 180.0 - th2 * th2 / 6720.0
        db = -1.0 / 60.0 + th2 / 1260.0 - th2 * th2 / 60480.0
        return a, b, da, db
    th = np.sqrt(th2)
    s, c = np.sin(th), np.cos(th)
    a = (1.0 - c) / th2
    b = (th - s) / (th2 * th)
    da = (th * s - 2.0 * (1.0 - c)) / (th2 * th2)
    db = ((1.0 - c) * th - 3.0 * (th - s)) / (th2 * th2 * th)
    return a, b, da, db


class ExpMap:
    """Exponential map ``R = exp(skew(phi))`` (rotation vector, Rodrigues' formula).

    ``H`` is the left Jacobian ``I + a K + b K^2`` with ``K = skew(phi)``,
    ``a = (1 - cos t)/t^2``, ``b = (t - sin t)/t^3``, ``t = |phi|``.
    """

    name = "exp"

    @staticmethod
    def matrix(phi: np.ndarray) -> np.ndarray:
        th2 = float(phi @ phi)
        if th2 < EXP_SERIES_ANGLE**2:
            s_over = 1.0 - th2 / 6.0 + th2 * th2 / 120.0
            a = 0.5 - th2 / 24.0 + th2 * th2 / 720.0
        else:
            th = np.sqrt(th2)
            s_over = np.sin(th) / th
            a = (1.0 - np.cos(th)) / th2
        K = skew(phi)
        return np.eye(3) + s_over * K + a * (K @ K)

    @staticmethod
    def H(phi: np.ndarray) -> np.ndarray:
        a, b, _, _ = _exp_coefficients(float(phi @ phi))
        K = skew(phi)
        return np.eye(3) + a * K + b * (K @ K)

    @classmethod
    def frame(cls, phi, phi_dot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(matrix(phi), H(phi), Hdot(phi, phi_dot))`` (see :meth:`Euler123.frame`)."""
        phi, phi_dot = np.asarray(phi, dtype=float), np.asarray(phi_dot, dtype=float)
        return cls.matrix(phi), cls.H(phi), cls.Hdot(phi, phi_dot)

    @staticmethod
    def Hdot(phi: np.ndarray, phi_dot: np.ndarray) -> np.ndarray:
        a, b, da, db = _exp_coefficients(float(phi @ phi))
        pd = float(phi @ phi_dot)  # t * t_dot
        c = cross(phi, phi_dot)
        return da * pd * c + db * pd * cross(phi, c) + b * cross(phi_dot, c)


ROTATION_MAPS = {m.name: m for m in (Euler123, ExpMap)}

# --------------------------------------------------------------------------- quaternions
# Unit quaternions ``[w, x, y, z]`` (scalar first) of the inertial formulation and the
# trigonometric methods (the cart a free rigid body): one definition of each map.

def quat_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion ``[w, x, y, z]`` (normalised here)."""
    w, x, y, z = quat / np.linalg.norm(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_matrices(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (K, 3, 3) of quaternions (K, 4), normalised here (:func:`quat_matrix`, stacked), in the
    quaternions' floating type."""
    q = quat / np.linalg.norm(quat, axis=1)[:, None]
    w, x, y, z = q.T
    R = np.empty((len(q), 3, 3), dtype=q.dtype)
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quat_rate(quat: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``quat_dot = 1/2 quat (x) [0, omega]`` (..., 4) for the body angular velocity omega (..., 3) rad/s (one
    quaternion (4,) or a stack (K, 4))."""
    w, qv = quat[..., :1], quat[..., 1:]
    return 0.5 * np.concatenate([-np.sum(qv * omega, axis=-1, keepdims=True), w * omega + cross(qv, omega)], axis=-1)


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p (x) q`` (4,) of quaternions ``[w, x, y, z]``."""
    pw, px, py, pz = p.tolist()
    qw, qx, qy, qz = q.tolist()
    return np.array([pw * qw - px * qx - py * qy - pz * qz, pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx, pw * qz + px * qy - py * qx + pz * qw])


def quat_from_rotvec(phi: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) of the rotation vector phi (3,) rad (series below 1e-8 rad)."""
    th = math.sqrt(float(phi @ phi))
    if th < 1e-8:
        return np.concatenate([[1.0 - th * th / 8.0], (0.5 - th * th / 48.0) * phi])
    return np.concatenate([[math.cos(th / 2)], math.sin(th / 2) / th * phi])


def rotvec_matrix(phi: np.ndarray) -> np.ndarray:
    """``exp([phi])`` (3, 3) of the rotation vector phi (3,) rad by Rodrigues' formula,
    ``I + a K + b (phi phi^T - |phi|^2 I)`` (series below |phi|^2 = 1e-8)."""
    p0, p1, p2 = phi.tolist()
    th2 = p0 * p0 + p1 * p1 + p2 * p2
    if th2 < 1e-8:
        a, b = 1.0 - th2 / 6.0 + th2 * th2 / 120.0, 0.5 - th2 / 24.0 + th2 * th2 / 720.0
    else:
        th = math.sqrt(th2)
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    c = 1.0 - b * th2
    return np.array([[c + b * p0 * p0, b * p0 * p1 - a * p2, b * p0 * p2 + a * p1],
                     [b * p0 * p1 + a * p2, c + b * p1 * p1, b * p1 * p2 - a * p0],
                     [b * p0 * p2 - a * p1, b * p1 * p2 + a * p0, c + b * p2 * p2]])


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` (w >= 0) of a proper rotation matrix (Shepperd's method)."""
    tr = np.trace(R)
    cands = np.array([tr, R[0, 0], R[1, 1], R[2, 2]])
    i = int(np.argmax(cands))
    if i == 0:
        w = 0.5 * np.sqrt(1.0 + tr)
        q = np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)])
    else:
        j, k = (i % 3) + 1, ((i + 1) % 3) + 1
        ii, jj, kk = i - 1, j - 1, k - 1
        s = 0.5 * np.sqrt(1.0 + R[ii, ii] - R[jj, jj] - R[kk, kk])
        q = np.empty(4)
        q[i] = s
        q[0] = (R[kk, jj] - R[jj, kk]) / (4 * s)
        q[j] = (R[jj, ii] + R[ii, jj]) / (4 * s)
        q[k] = (R[kk, ii] + R[ii, kk]) / (4 * s)
    return q if q[0] >= 0 else -q
