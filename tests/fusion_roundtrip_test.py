"""Fusion round trips against an IMU written here from scipy rotations, not rig.imu_model.

The hand turns as R(t) = Rz(supr) Ry(exfl) Rx(abad) (paper eq. 1) about a mean posture
tilted 20-30 deg off the nearest wrist axis; the sensor sits off the pivot and is turned
on the hand (a non-identity axis mapping). Its readings come from central differences of
the rotations and of the sensor's world position, each wrist angle an explicit sum of
sines, so nothing here shares code with the forward model or the filter. Tolerances are
about 1.5 times what the estimator achieves on these cases (measured: RMS error at most
0.08 deg on the tilt axes and 0.2 deg on the gyro-only vertical axis, against 1.4-3 deg
RMS of motion; gain 0.9994-1.0000; lever arm within 0.003 mm of the truth).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rig.fusion import fuse_with_report
from rig.imu import AxisMapping, ImuRecording
from rig.signals import AXES

RATE_HZ = 200.0
DURATION_S = 12.0
GRAVITY_MPS2 = 9.80665
#: Sensor offset from the pivot in the hand frame, m.
OFFSET_HAND_M = np.array([0.015, -0.02, 0.065])
#: Per wrist axis: (amplitude rad, frequency Hz, phase rad) of two lines each.
LINES = {
    "abad": [(0.030, 4.7, 0.3), (0.008, 9.1, 1.9)],
    "exfl": [(0.045, 5.3, -0.8), (0.010, 3.2, 2.4)],
    "supr": [(0.025, 6.1, 1.1), (0.012, 8.3, -2.0)],
}
#: Sensor axes on the hand: each wrist axis's direction in the sensor frame.
MAPPINGS = {
    "zxy": AxisMapping(abad="+z", exfl="+x", supr="+y"),
    "y-xz": AxisMapping(abad="+y", exfl="-x", supr="+z"),
    "-x-zy": AxisMapping(abad="-x", exfl="-z", supr="-y"),
}


def wrist_angles(t: np.ndarray, lines=LINES) -> np.ndarray:
    """(N, 3) abad, exfl, supr, rad: sums of the given lines, exact at any time."""
    return np.column_stack([
        sum(a * np.sin(2 * np.pi * f * t + p) for a, f, p in lines[name]) for name in AXES
    ])


def hand_to_world(t: np.ndarray, lines=LINES) -> Rotation:
    angles = wrist_angles(t, lines)
    # extrinsic x, then y, then z: R = Rz(supr) Ry(exfl) Rx(abad)
    return Rotation.from_euler("xyz", angles)


def gravity_tilted(vertical: str, tilt_deg: float, toward: str) -> np.ndarray:
    """World gravity, unit: minus the ``vertical`` hand axis turned by ``tilt_deg``
    toward the ``toward`` axis (so the mean posture is tilted off every axis)."""
    axis = np.eye(3)[AXES.index(vertical)]
    other = np.eye(3)[AXES.index(toward)]
    tilt = np.radians(tilt_deg)
    return -(np.cos(tilt) * axis + np.sin(tilt) * other)


def sensor_recording(mapping: AxisMapping, gravity_direction: np.ndarray,
                     lines=LINES) -> ImuRecording:
    """What the sensor reads: specific force and body rate in the sensor frame."""
    t = np.arange(round(DURATION_S * RATE_HZ)) / RATE_HZ
    h = 1e-4
    before, now, after = (hand_to_world(t + shift, lines) for shift in (-h, 0.0, h))
    omega_hand = (before.inv() * after).as_rotvec() / (2 * h)  # body rate, hand frame
    position = [r.apply(OFFSET_HAND_M) for r in (before, now, after)]
    acceleration = (position[0] - 2 * position[1] + position[2]) / h**2
    force_world = acceleration - GRAVITY_MPS2 * gravity_direction
    force_hand = now.inv().apply(force_world)
    # column i: hand axis i written in the sensor frame
    to_sensor = np.column_stack([mapping.axis_vector(name) for name in AXES])
    return ImuRecording(t=t, acc=force_hand @ to_sensor.T, gyro=omega_hand @ to_sensor.T,
                        rate_hz=RATE_HZ, source="<scipy imu>", format="csv")


def test_the_handwritten_imu_reads_gravity_along_the_mapped_axis_at_rest():
    """The reference itself: a still hand reads +g up, on the sensor axis the mapping names."""
    still = {name: [(0.0, 1.0, 0.0)] for name in AXES}
    recording = sensor_recording(MAPPINGS["zxy"], np.array([-1.0, 0.0, 0.0]), still)
    # gravity along -abad: the specific force is +g along abad, i.e. along sensor +z
    np.testing.assert_allclose(recording.acc, [[0.0, 0.0, GRAVITY_MPS2]] * len(recording.t),
                               atol=1e-6)
    np.testing.assert_allclose(recording.gyro, 0.0, atol=1e-9)


CASES = [
    # (vertical axis, tilt deg, tilted toward, mapping)
    ("abad", 25.0, "exfl", "zxy"),
    ("abad", 22.0, "supr", "-x-zy"),
    ("exfl", 28.0, "supr", "y-xz"),
    ("exfl", 20.0, "abad", "zxy"),
    ("supr", 24.0, "abad", "-x-zy"),
    ("supr", 30.0, "exfl", "y-xz"),
]


@pytest.mark.parametrize(("vertical", "tilt_deg", "toward", "mapping"), CASES,
                         ids=[f"{v}-{t:g}deg-to-{w}-{m}" for v, t, w, m in CASES])
def test_tilted_posture_and_turned_sensor_recover_every_wrist_angle(vertical, tilt_deg, toward,
                                                                    mapping):
    gravity = gravity_tilted(vertical, tilt_deg, toward)
    recording = sensor_recording(MAPPINGS[mapping], gravity)
    motion, report = fuse_with_report(recording, MAPPINGS[mapping])
    assert report.vertical_axis == vertical
    assert report.posture_tilt_deg == pytest.approx(tilt_deg, abs=0.2)
    truth = wrist_angles(recording.t)
    inner = slice(round(RATE_HZ), -round(RATE_HZ))  # the smoother's and high-pass's ends
    for index, name in enumerate(AXES):
        expected = truth[:, index] - truth[:, index].mean()
        estimate = motion.axis(name)
        error_deg = np.degrees(np.sqrt(np.mean((estimate - expected)[inner] ** 2)))
        amplitude = np.sqrt(np.mean(expected[inner] ** 2))
        gain = np.dot(estimate[inner], expected[inner]) / np.dot(expected[inner], expected[inner])
        assert error_deg < (0.3 if name == vertical else 0.12), (name, error_deg)
        assert gain == pytest.approx(1.0, abs=0.002), (name, gain)
        assert np.degrees(amplitude) > 1.0  # every axis moves: the error is relative to that
    # the lever arm, in the sensor frame, is the hand offset turned into the sensor
    to_sensor = np.column_stack([MAPPINGS[mapping].axis_vector(name) for name in AXES])
    np.testing.assert_allclose(report.lever_arm_m, to_sensor @ OFFSET_HAND_M, atol=1e-5)


def test_the_filter_removes_a_constant_gyro_bias_from_the_first_sample():
    """An exact tilt and a gyro 0.1 rad/s off: the bias state starts at the mean rate and
    eq. 22's -dt takes it off the integrated rate. Measured: 0.0012 deg at most with the
    tuned filter, 0.16 deg with the paper's values; with +dt in F (the bias added instead)
    0.08 and 0.53 deg, which the smoother and a long record otherwise hide."""
    from rig.fusion import KalmanSettings, kalman_tilt

    t = np.arange(1000) / 100.0
    angle = 0.1 * np.sin(2 * np.pi * t)
    rate = 0.1 * 2 * np.pi * np.cos(2 * np.pi * t) + 0.1
    for settings, limit_deg in ((KalmanSettings.tuned(), 0.005), (KalmanSettings(), 0.25)):
        error = np.degrees(np.abs(kalman_tilt(angle, rate, 0.01, settings) - angle))
        assert error.max() < limit_deg, (settings, error.max())


def test_fuse_returns_the_motion_and_raw_tilt_follows_a_slow_motion():
    """`fuse` is `fuse_with_report`'s motion; `tilt_angles` (the accelerometer's tilt,
    nothing removed) follows a slow 0.3 Hz motion, whose lever-arm acceleration is about
    0.1 % of g, within 1 % of its amplitude on the two tilt axes."""
    from rig.fusion import fuse, tilt_angles

    slow = {"abad": [(0.0, 1.0, 0.0)], "exfl": [(0.05, 0.3, 0.4)], "supr": [(0.04, 0.3, 1.7)]}
    mapping = MAPPINGS["zxy"]
    recording = sensor_recording(mapping, np.array([-1.0, 0.0, 0.0]), slow)
    motion = fuse(recording, mapping)
    np.testing.assert_array_equal(motion.as_array(),
                                  fuse_with_report(recording, mapping)[0].as_array())
    truth = wrist_angles(recording.t, slow)
    tilts = tilt_angles(recording, mapping)
    assert set(tilts) == {"exfl", "supr"}
    for name in ("exfl", "supr"):
        expected = truth[:, AXES.index(name)] - truth[:, AXES.index(name)].mean()
        assert np.abs(tilts[name] - expected).max() < 0.01 * np.abs(expected).max(), name


def test_the_bias_prior_lets_a_wrong_first_guess_go_and_no_gyro_starts_still():
    """A wrist that ends 0.2 rad from where it started: the mean rate (the bias's first
    guess) is 0.02 rad/s off the bias, and the prior's spread (0.05 rad/s) must let the
    filter correct it (measured 0.028 deg at most; a prior of 0.011 rad/s leaves
    0.18 deg). Without a gyroscope the filter starts at rest: a constant tilt comes out
    exactly."""
    from rig.fusion import KalmanSettings, kalman_tilt

    t = np.arange(1000) / 100.0
    angle = 0.1 * np.sin(2 * np.pi * t) + 0.2 * t / t[-1]
    rate = 0.1 * 2 * np.pi * np.cos(2 * np.pi * t) + 0.2 / t[-1] + 0.1
    error = np.degrees(np.abs(kalman_tilt(angle, rate, 0.01, KalmanSettings.tuned()) - angle))
    assert error.max() < 0.06
    still = kalman_tilt(np.full(500, 0.1), None, 0.01, KalmanSettings.accelerometer_only())
    np.testing.assert_allclose(still, 0.1, atol=1e-9)
