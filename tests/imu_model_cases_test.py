"""rig.imu_model's body rates against finite differences of scipy rotations, at angles
large enough that every cos/sin factor of the closed form matters."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from rig.imu_model import body_rates


def _angles(t: np.ndarray) -> np.ndarray:
    return np.column_stack([0.6 * np.sin(1.3 * t + 0.2), -0.7 * np.cos(0.9 * t) + 0.2,
                            0.8 * np.sin(2.1 * t - 0.5)])


def _rates(t, h=1e-5):
    return (_angles(t + h) - _angles(t - h)) / (2 * h)


def _accelerations(t, h=1e-4):
    return (_angles(t + h) - 2 * _angles(t) + _angles(t - h)) / h**2


def _omega(t, h=1e-5):
    """Body rate from R(t-h)^T R(t+h) (scipy, extrinsic xyz = Rz Ry Rx)."""
    before, after = Rotation.from_euler("xyz", _angles(t - h)), Rotation.from_euler(
        "xyz", _angles(t + h))
    return (before.inv() * after).as_rotvec() / (2 * h)


def test_body_rate_and_acceleration_match_differenced_rotations():
    t = np.linspace(0.0, 6.0, 61)
    omega, alpha = body_rates(_angles(t), _rates(t), _accelerations(t))
    np.testing.assert_allclose(omega, _omega(t), atol=1e-7)
    h = 1e-4
    np.testing.assert_allclose(alpha, (_omega(t + h) - _omega(t - h)) / (2 * h), atol=1e-4)
    assert np.abs(alpha).max() > 1.0  # the check has something to see
