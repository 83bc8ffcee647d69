"""Rotation maps: proper rotations, angular-velocity maps against finite differences."""
import numpy as np
import pytest

from tricontact.sim.core.rotations import Euler123, ExpMap, euler123_angles, skew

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
