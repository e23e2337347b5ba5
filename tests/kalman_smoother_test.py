"""rig.kalman_smoother (the fusion's compiled tilt filter) against filterpy's
``KalmanFilter.batch_filter`` and the NumPy RTS smoother it replaced, on the bundled
recordings and on hypothesis-drawn inputs, to 1e-12 of the signal's size."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from hypothesis import given
from hypothesis import strategies as st

from rig.bundled import DATA_DIR
from rig.fusion import KalmanSettings, _step_rates, kalman_tilt, tilt_angles
from rig.imu import default_axis_mapping, load_recording
from rig.kalman_smoother import filter_and_smooth, settling_step

RECORDINGS = {
    "paradigma": DATA_DIR / "paradigma_ppp" / "ppp_wrist_imu_300-360s.csv",
    "pdkit": DATA_DIR / "pdkit_cloudupdrs" / "subject2458_rest_left_hand.csv",
}
SETTINGS = {
    "paper": KalmanSettings.paper(),
    "paper-smoothed": KalmanSettings(smooth=True),
    "tuned": KalmanSettings.tuned(),
    "accelerometer-only": KalmanSettings.accelerometer_only(),
}
RTOL = 1e-12


def reference_rts(means, covariances, means_prior, covariances_prior, transition):
    """The smoother of rig.fusion before it was compiled (gains with an inverse)."""
    gains = covariances[:-1] @ transition.T @ np.linalg.inv(covariances_prior[1:])
    smoothed = means.copy()
    for k in range(means.shape[0] - 2, -1, -1):
        smoothed[k] = means[k] + gains[k] @ (smoothed[k + 1] - means_prior[k + 1])
    return smoothed


def reference_states(z, u, x0, p0, transition, control, process, r, smooth):
    kf = KalmanFilter(dim_x=2, dim_z=1, dim_u=1)
    kf.F, kf.B, kf.H = transition, control.reshape(2, 1), np.array([[1.0, 0.0]])
    kf.Q, kf.R = process, np.array([[r]])
    kf.x, kf.P = x0.reshape(2, 1).copy(), p0.copy()
    n = z.size
    means, covariances, means_prior, covariances_prior = kf.batch_filter(
        z.reshape(n, 1, 1), us=u.reshape(n, 1, 1)
    )
    states = means[:, :, 0]
    if smooth:
        states = reference_rts(states, covariances, means_prior[:, :, 0], covariances_prior,
                               transition)
    return states


def reference_kalman_tilt(tilt, rate, dt, settings):
    """rig.fusion.kalman_tilt as it was, through filterpy."""
    scale = dt / settings.reference_dt_s
    inputs = np.zeros(tilt.size) if rate is None else _step_rates(rate[:, None], dt)[:, 0]
    bias = 0.0 if rate is None else float(np.mean(rate))
    return reference_states(
        tilt, inputs, np.array([float(np.median(tilt)), bias]),
        np.diag([float(np.var(tilt)) + settings.r_angle, 0.05**2]),
        np.array([[1.0, -dt], [0.0, 1.0]]), np.array([dt, 0.0]),
        np.diag([settings.q_angle, settings.q_bias]) * scale, settings.r_angle / scale,
        settings.smooth,
    )[:, 0]


def assert_close(actual, expected, dt=None):
    """Within RTOL of each column's largest value; the bias (second column) of a state
    within RTOL of the angle's scale over dt too (its rounding comes from the angle's)."""
    scale = np.max(np.abs(expected), axis=0)
    if dt is not None:
        scale[1] = max(scale[1], scale[0] / dt)
    assert np.all(np.abs(actual - expected) <= RTOL * scale), (
        np.max(np.abs(actual - expected) / scale))


@pytest.mark.parametrize("setting", list(SETTINGS))
@pytest.mark.parametrize("name", list(RECORDINGS))
def test_kalman_tilt_equals_filterpy_on_the_bundled_recordings(name, setting):
    recording = load_recording(RECORDINGS[name], name)
    mapping = default_axis_mapping(recording.format)
    settings = SETTINGS[setting]
    tilts = tilt_angles(recording, mapping)
    assert len(tilts) == 2
    for axis, tilt in tilts.items():
        rate = None if recording.gyro is None else recording.gyro @ mapping.axis_vector(axis)
        expected = reference_kalman_tilt(tilt, rate, recording.dt, settings)
        assert_close(kalman_tilt(tilt, rate, recording.dt, settings), expected)


def test_the_settled_gain_stands_for_the_rest():
    """The paper's covariance settles within the recording (step 994 at 100 Hz), so the
    bundled watch recording's smoothed run above goes through the single kept gain; here
    the same through a recording ten times the settling time, and the gain count."""
    dt, n = 0.01, 10_000
    transition, process = np.array([[1.0, -dt], [0.0, 1.0]]), np.diag([0.001, 0.003])
    p0 = np.diag([0.031, 0.05**2])
    settled = settling_step(p0, transition, process, 0.03, n)
    assert 10 < settled < n // 10
    rng = np.random.default_rng(3)
    z, u = rng.standard_normal(n), rng.standard_normal(n)
    for smooth in (False, True):
        args = (z, u, np.array([0.1, 0.0]), p0, transition, np.array([dt, 0.0]), process,
                0.03, smooth)
        assert_close(filter_and_smooth(*args), reference_states(*args), dt)


finite = st.floats(-10.0, 10.0, allow_nan=False)


@given(
    n=st.integers(1, 300),
    seed=st.integers(0, 2**32 - 1),
    dt=st.floats(1e-3, 0.1),
    log_q=st.tuples(st.floats(-10.0, 0.0), st.floats(-12.0, 0.0)),
    log_r=st.floats(-4.0, 0.0),
    x0=st.tuples(finite, finite),
    smooth=st.booleans(),
)
def test_filter_and_smooth_equals_filterpy(n, seed, dt, log_q, log_r, x0, smooth):
    rng = np.random.default_rng(seed)
    z = rng.standard_normal(n) * rng.uniform(0.01, 3.0)
    u = rng.standard_normal(n) * rng.uniform(0.0, 10.0)
    process = np.diag([10.0 ** log_q[0], 10.0 ** log_q[1]])
    p0 = np.diag(rng.uniform(1e-4, 1.0, 2))
    args = (z, u, np.array(x0), p0, np.array([[1.0, -dt], [0.0, 1.0]]),
            np.array([dt, 0.0]), process, 10.0**log_r, smooth)
    assert_close(filter_and_smooth(*args), reference_states(*args), dt)
