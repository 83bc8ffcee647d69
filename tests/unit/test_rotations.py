"""Rotation maps: proper rotations, angular-velocity maps against finite differences."""
import numpy as np
import pytest

from tricontact.sim.core.rotations import (Euler123, ExpMap, euler123_angles, quat_from_matrix, quat_from_rotvec,
                                            quat_matrices, quat_matrix, quat_multiply, quat_rate, rotvec_matrix, skew)

#: Central differences with h = 1e-6 on O(1) trigonometric functions: error ~1e-12.
FD_TOL = 1e-8


def vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


@pytest.mark.parametrize("rot", [Euler123, ExpMap])
@pytest.mark.parametrize("seed", range(4))
def test_H_and_Hdot_against_finite_differences(rot, seed):
    rng = np.random.default_rng(seed)
    phi = rng.normal(0, 0.6, 3) * (1e-4 if seed == 3 else 1.0)   # seed 3: the series branch
    phid = rng.normal(0, 1.0, 3)
    R = rot.matrix(phi)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    h = 1e-6
    Rdot = (rot.matrix(phi + h * phid) - rot.matrix(phi - h * phid)) / (2 * h)
    np.testing.assert_allclose(rot.H(phi) @ phid, vee(Rdot @ R.T), atol=FD_TOL)
    Hdot_fd = (rot.H(phi + h * phid) - rot.H(phi - h * phid)) / (2 * h) @ phid
    np.testing.assert_allclose(rot.Hdot(phi, phid), Hdot_fd, atol=FD_TOL)


def test_euler123_is_rx_ry_rz_and_round_trips():
    rng = np.random.default_rng(5)
    for _ in range(20):
        a = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        c, s = np.cos(a), np.sin(a)
        Rx = np.array([[1, 0, 0], [0, c[0], -s[0]], [0, s[0], c[0]]])
        Ry = np.array([[c[1], 0, s[1]], [0, 1, 0], [-s[1], 0, c[1]]])
        Rz = np.array([[c[2], -s[2], 0], [s[2], c[2], 0], [0, 0, 1]])
        np.testing.assert_allclose(Euler123.matrix(a), Rx @ Ry @ Rz, atol=1e-15)
        np.testing.assert_allclose(euler123_angles(Euler123.matrix(a)), a, atol=1e-12)


def test_exp_map_is_rodrigues():
    from scipy.spatial.transform import Rotation

    phi = np.array([0.3, -0.2, 0.5])
    np.testing.assert_allclose(ExpMap.matrix(phi), Rotation.from_rotvec(phi).as_matrix(), atol=1e-15)
    np.testing.assert_allclose(skew(phi) @ np.ones(3), np.cross(phi, np.ones(3)))

#: Agreement of the quaternion maps with scipy's Rotation (rounding of a few operations on unit-size numbers).
QUAT_TOL = 1e-12


def test_the_quaternion_maps_agree_with_scipy():
    """One definition each (sim.core.rotations): matrix, product, rotation vector, Rodrigues, Shepperd."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(11)
    rots = Rotation.random(20, random_state=3)
    for R, phi in zip(rots, rng.normal(size=(20, 3)) * np.logspace(-10, 0, 20)[:, None]):
        x, y, z, w = R.as_quat()
        q = np.array([w, x, y, z]) * (1 if w >= 0 else -1)
        np.testing.assert_allclose(quat_from_matrix(R.as_matrix()), q, atol=QUAT_TOL)
        np.testing.assert_allclose(quat_matrix(q), R.as_matrix(), atol=QUAT_TOL)
        P = Rotation.from_rotvec(phi)
        np.testing.assert_allclose(rotvec_matrix(phi), P.as_matrix(), atol=QUAT_TOL)
        np.testing.assert_allclose(quat_matrix(quat_from_rotvec(phi)), P.as_matrix(), atol=QUAT_TOL)
        np.testing.assert_allclose(quat_matrix(quat_multiply(q, quat_from_rotvec(phi))), (R * P).as_matrix(),
                                   atol=QUAT_TOL)
    qs = np.array([quat_from_matrix(R.as_matrix()) for R in rots])
    np.testing.assert_allclose(quat_matrices(qs), rots.as_matrix(), atol=QUAT_TOL)


def test_quat_rate_is_the_body_angular_velocity():
    """d/dt R(q(t)) = R [omega] for quat_dot = quat_rate(q, omega), omega in the body frame (central difference)."""
    q = quat_from_rotvec(np.array([0.4, -0.1, 0.7]))
    omega = np.array([0.3, -0.5, 0.2])
    h = 1e-6
    dR = (quat_matrix(q + h * quat_rate(q, omega)) - quat_matrix(q - h * quat_rate(q, omega))) / (2 * h)
    np.testing.assert_allclose(dR, quat_matrix(q) @ skew(omega), atol=FD_TOL)

