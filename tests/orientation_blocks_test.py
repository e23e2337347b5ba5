"""The orientation path made in blocks (issue 21) gives the whole-array path's angles bit
for bit, and holds less.

Reference: the whole-array code of the orientation path as it was before the blocks
(commit 82c191e, copied below: one Fusion loop into an (N, 4) array, whole `Rotation`
objects, the (N, 3) step-rate spline), run on the same recording.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import rig.orientation as orientation
from rig.bundled import DATA_DIR
from rig.imu import STANDARD_GRAVITY, ImuRecording, default_axis_mapping, load_recording
from rig.imu_model import SensorErrors, simulate_imu
from rig.orientation import OrientationSettings, orientation_wrist_motion
from rig.signals import TremorSettings, WristMotion, synthetic_tremor

PARADIGMA = DATA_DIR / "paradigma_ppp" / "ppp_wrist_imu_300-360s.csv"


def _whole_step_rates(rates: np.ndarray, dt: float) -> np.ndarray:
    from scipy.interpolate import make_interp_spline

    t = np.arange(rates.shape[0]) * dt
    integral = make_interp_spline(t, rates, k=5, axis=0).antiderivative()(t)
    steps = np.empty_like(rates)
    steps[1:] = np.diff(integral, axis=0) / dt
    steps[0] = steps[1]
    return steps


def _whole_array_angles(recording: ImuRecording, neutral_s=None) -> np.ndarray:
    """The orientation path before the blocks (82c191e), imufusion, default gain."""
    import imufusion

    first = recording.acc[: max(1, round(recording.rate_hz))].mean(axis=0)
    start, _ = Rotation.align_vectors([[0.0, 0.0, 1.0]], [first / np.linalg.norm(first)])
    acc_g = recording.acc / STANDARD_GRAVITY
    gyro_degps = np.degrees(_whole_step_rates(recording.gyro, recording.dt))
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(imufusion.AhrsSettings(
        sample_rate=recording.rate_hz, convention=imufusion.CONVENTION_NWU, gain=0.1,
        gyroscope_range=4000.0, acceleration_rejection=90.0, magnetic_rejection=90.0,
        rejection_timeout=0))
    ahrs.set_sample_period(recording.dt)
    x, y, z, w = start.as_quat()
    ahrs.set_quaternion(np.array([w, x, y, z]))
    ahrs.skip_startup()
    quaternions = np.empty((recording.n_samples, 4))
    for k in range(recording.n_samples):
        ahrs.update_no_magnetometer(gyro_degps[k], acc_g[k])
        quaternions[k] = ahrs.get_quaternion()
    sensor = Rotation.from_quat(quaternions[:, [1, 2, 3, 0]])
    mapping = default_axis_mapping(recording.format)
    hand = sensor * Rotation.from_matrix(mapping.matrix().T)
    sample = hand
    if neutral_s is not None:
        sample = hand[round(neutral_s[0] * recording.rate_hz):
                      round(neutral_s[1] * recording.rate_hz)]
    estimate = sample.mean()
    for _ in range(30):
        distance = (estimate.inv() * sample).magnitude()
        estimate = sample.mean(weights=1.0 / np.maximum(distance, 1e-4))
    angles = (estimate.inv() * hand).as_euler("ZYX")[:, ::-1].copy()
    angles[:, 0] = np.unwrap(angles[:, 0])
    angles[:, 2] = np.unwrap(angles[:, 2])
    return angles


@pytest.mark.parametrize("block", [65_536, 1000, 7])
@pytest.mark.parametrize("neutral_s", [None, (5.0, 15.0)])
def test_bundled_gyroscope_recording_bit_for_bit(monkeypatch, block, neutral_s) -> None:
    recording = load_recording(PARADIGMA, "paradigma")
    monkeypatch.setattr(orientation, "_BLOCK", block)
    motion, _ = orientation_wrist_motion(recording,
                                         settings=OrientationSettings(neutral_s=neutral_s))
    np.testing.assert_array_equal(motion.as_array(),
                                  _whole_array_angles(recording, neutral_s))


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), seconds=st.floats(3.0, 12.0),
       rate_hz=st.sampled_from([50.0, 100.0, 200.0]), block=st.integers(1, 3000),
       turn_deg=st.floats(0.0, 150.0))
def test_generated_recordings_bit_for_bit(seed, seconds, rate_hz, block, turn_deg) -> None:
    tremor = synthetic_tremor(TremorSettings(frequency_hz=5.0, duration_s=seconds,
                                             rate_hz=rate_hz, amplitude_deg=[1.0, 2.0, 1.5]),
                              seed=seed)
    turn = np.radians(turn_deg) * 0.5 * (1 - np.cos(2 * np.pi * 0.1 * tremor.t))
    motion = WristMotion(tremor.t, tremor.abad, tremor.exfl + 0.5 * turn, tremor.supr + turn)
    recording = simulate_imu(motion, errors=SensorErrors.typical(), seed=seed)
    original = orientation._BLOCK
    orientation._BLOCK = block
    try:
        fused, _ = orientation_wrist_motion(recording)
    finally:
        orientation._BLOCK = original
    np.testing.assert_array_equal(fused.as_array(), _whole_array_angles(recording))


def _synthetic(n: int, rate_hz: float = 200.0) -> ImuRecording:
    t = np.arange(n) / rate_hz
    rng = np.random.default_rng(0)
    tilt = 0.05 * np.sin(2 * np.pi * 5 * t)
    acc = np.column_stack([9.81 * np.sin(tilt), np.zeros(n), 9.81 * np.cos(tilt)])
    acc += 0.05 * rng.standard_normal((n, 3))
    gyro = np.column_stack([np.zeros(n), 0.05 * 2 * np.pi * 5 * np.cos(2 * np.pi * 5 * t),
                            np.zeros(n)]) + 0.01 * rng.standard_normal((n, 3))
    return ImuRecording(t=t, acc=acc, gyro=gyro, rate_hz=rate_hz, source="<synthetic>",
                        format="csv")


ORIENTATION_BYTES_PER_SAMPLE = 225.0
"""Bound of the orientation path's traced peak over its start: measured 200 B a sample
at 120 000 samples (the step rates' quintic spline, its (16, N) banded system 128 of
them); the whole-array path measured 244 B there."""


def test_orientation_path_peak_per_sample() -> None:
    orientation_wrist_motion(_synthetic(2000))  # imports and first calls
    recording = _synthetic(120_000)
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        orientation_wrist_motion(recording)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    per_sample = (peak - start) / recording.n_samples
    assert per_sample < ORIENTATION_BYTES_PER_SAMPLE, per_sample
