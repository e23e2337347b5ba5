"""Wrist angles from any posture: a quaternion orientation filter, a neutral orientation,
and the rotation relative to it decomposed as paper eq. 1.

With a gyroscope, the sensor's orientation comes from x-io Technologies' Fusion AHRS
(PyPI ``imufusion``; Madgwick's revised complementary filter on the quaternion, no
magnetometer): the gyroscope is integrated on the quaternion (no Euler angles anywhere,
so nothing passes through a singularity) and the accelerometer pulls the tilt back
towards gravity with the filter's ``gain``. ``ahrs`` (the ``ahrs`` package's Madgwick
filter, pure Python) can be chosen instead; docs/recordings.md compares the two
(``python benchmarks/orientation_filters.py``).

Then, for the hand frame H(t) = S(t) M^T (S: sensor to earth, M: the `AxisMapping`):

1. Neutral orientation N: a robust average of H over the recording (default; the
   geodesic median by Weiszfeld's iteration on scipy's chordal quaternion mean, so
   voluntary excursions pull it less than a plain mean would) or over a calibration
   window ``neutral_s = (start, stop)``.
2. Relative rotation R(t) = N^T H(t): the hand's turn away from neutral, in the neutral
   hand frame.
3. R = Rz(supr) Ry(exfl) Rx(abad) (paper eq. 1): intrinsic z-y'-x'' Euler angles of each
   sample on its own, unwrapped in time. The decomposition is singular only at
   exfl = +-90 deg (gimbal lock), where abad and supr share one rotation; the report
   gives the closest approach. A sample's angles never depend on a previous sample's,
   so an error there does not accumulate.

The filter starts from the tilt of the first second's mean specific force (heading 0)
with its start-up phase skipped, so the first samples are not a convergence transient.
Without a magnetometer the heading (rotation about gravity) is gyro-only and drifts with
the gyroscope's bias; slow drift lands in the voluntary band, not in the tremor band.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from rig.errors import RecordingError
from rig.fusion import _step_rates  # the exact mean rate over each sample step
from rig.imu import STANDARD_GRAVITY, AxisMapping, ImuRecording, default_axis_mapping
from rig.signals import AXES, WristMotion

__all__ = [
    "ORIENTATION_FILTERS",
    "OrientationReport",
    "OrientationSettings",
    "decompose",
    "hand_orientation",
    "neutral_orientation",
    "orientation_wrist_motion",
    "sensor_orientation",
]

ORIENTATION_FILTERS: tuple[str, ...] = ("imufusion", "ahrs")

_GIMBAL_WARNING_DEG = 80.0
_WEISZFELD_ITERATIONS = 30
_WEISZFELD_FLOOR_RAD = 1e-4
_BLOCK = 65_536
"""Samples a block of the filter and of the per-sample rotations (a few MB each)."""


@dataclass(frozen=True)
class OrientationSettings:
    """How the sensor's orientation is estimated and what counts as neutral.

    Attributes
    ----------
    filter : {"imufusion", "ahrs"}
        x-io's Fusion AHRS (default) or the ``ahrs`` package's Madgwick filter.
    gain : float or None
        The accelerometer's weight: Fusion's ``gain`` (default 0.1; the library's own
        default, 0.5, lets the lever-arm acceleration of a sensor 6 cm from the wrist
        into the tremor band: r 0.9915 against 0.9997 in the round trip of
        benchmarks/orientation_filters.py) or Madgwick's beta (default 0.01 rad/s, for the
        same reason, against the package's 0.033). Lower trusts the gyroscope longer.
    neutral_s : (start, stop) or None
        Calibration window for the neutral orientation, s from the first sample; None:
        the robust average of the whole recording.
    """

    filter: Literal["imufusion", "ahrs"] = "imufusion"
    gain: float | None = None
    neutral_s: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.filter not in ORIENTATION_FILTERS:
            raise ValueError(
                f"orientation filter must be one of {', '.join(ORIENTATION_FILTERS)}, "
                f"got {self.filter!r}"
            )
        if self.gain is not None and not (math.isfinite(self.gain) and self.gain >= 0):
            raise ValueError(f"orientation gain must be >= 0, got {self.gain!r}")

    @property
    def resolved_gain(self) -> float:
        if self.gain is not None:
            return float(self.gain)
        return 0.1 if self.filter == "imufusion" else 0.01


@dataclass(frozen=True)
class OrientationReport:
    """What the orientation path did, for metrics.json (`to_dict`)."""

    filter: str
    gain: float
    neutral: str
    neutral_window_s: tuple[float, float] | None
    largest_rotation_deg: float
    closest_to_gimbal_lock_deg: float

    def to_dict(self) -> dict[str, object]:
        return {
            "method": "quaternion",
            "filter": self.filter,
            "gain": self.gain,
            "neutral": self.neutral,
            "neutral_window_s": None if self.neutral_window_s is None
            else list(self.neutral_window_s),
            "largest_rotation_from_neutral_deg": self.largest_rotation_deg,
            "closest_to_gimbal_lock_deg": self.closest_to_gimbal_lock_deg,
            "unobservable_axis": None,
        }


def _initial_tilt(acc: np.ndarray, rate_hz: float) -> Rotation:
    """Sensor-to-earth rotation (heading 0) that turns the first second's mean specific
    force onto earth +z (up)."""
    first = acc[: max(1, round(rate_hz))].mean(axis=0)
    up = first / np.linalg.norm(first)
    rotation, _ = Rotation.align_vectors([[0.0, 0.0, 1.0]], [up])
    return rotation


def _require_gyro(recording: ImuRecording) -> None:
    if recording.gyro is None:
        raise RecordingError(
            f"{recording.source}: the orientation filter needs a gyroscope; "
            "an accelerometer-only recording gives tilt from gravity"
        )


def _filter_blocks(recording: ImuRecording, settings: OrientationSettings
                   ) -> Iterator[tuple[int, np.ndarray]]:
    """The filter's sensor-to-earth quaternions (w, x, y, z), as (first sample, (B, 4)
    block) pairs in order: Fusion's a `_BLOCK` samples at a time (its inputs converted a
    block at a time too), Madgwick's in one block."""
    _require_gyro(recording)
    start = _initial_tilt(recording.acc, recording.rate_hz)
    # Both filters integrate the rate given at step k over (t_{k-1}, t_k]: give them that
    # step's mean rate (a sample's rate there would put the orientation half a sample
    # late, 9 deg of phase at 5 Hz and 100 Hz). Made first, while nothing else is held:
    # its quintic spline is the path's largest temporary.
    step_rates = _step_rates(recording.gyro, recording.dt)
    gain = settings.resolved_gain
    x, y, z, w = start.as_quat()
    if settings.filter == "imufusion":
        import imufusion

        ahrs = imufusion.Ahrs()
        ahrs.set_settings(imufusion.AhrsSettings(
            sample_rate=recording.rate_hz, convention=imufusion.CONVENTION_NWU, gain=gain,
            gyroscope_range=4000.0, acceleration_rejection=90.0, magnetic_rejection=90.0,
            rejection_timeout=0))
        ahrs.set_sample_period(recording.dt)
        ahrs.set_quaternion(np.array([w, x, y, z]))
        ahrs.skip_startup()
        for first in range(0, recording.n_samples, _BLOCK):
            last = min(first + _BLOCK, recording.n_samples)
            gyro_degps = np.degrees(step_rates[first:last])
            acc_g = recording.acc[first:last] / STANDARD_GRAVITY
            quaternions = np.empty((last - first, 4))
            for k in range(last - first):
                ahrs.update_no_magnetometer(gyro_degps[k], acc_g[k])
                quaternions[k] = ahrs.get_quaternion()
            yield first, quaternions
    else:
        from ahrs.filters import Madgwick

        yield 0, Madgwick(gyr=step_rates, acc=recording.acc, frequency=recording.rate_hz,
                          gain=gain, q0=np.array([w, x, y, z])).Q


def sensor_orientation(recording: ImuRecording, settings: OrientationSettings) -> Rotation:
    """Sensor-to-earth orientation at every sample (earth z up, heading from 0).

    Raises
    ------
    RecordingError
        If the recording has no gyroscope.
    """
    quaternions = None
    for first, block in _filter_blocks(recording, settings):
        if quaternions is None:
            quaternions = np.empty((recording.n_samples, 4))
        quaternions[first:first + len(block)] = block[:, [1, 2, 3, 0]]  # (w, x, y, z)
    return Rotation.from_quat(quaternions)


def _hand_quaternions(recording: ImuRecording, mapping: AxisMapping,
                      settings: OrientationSettings) -> np.ndarray:
    """(N, 4) scipy quaternions (x, y, z, w) of `hand_orientation` (`sensor_orientation`,
    mapped), made a filter block at a time: each sample's value is the whole path's,
    without the whole sensor `Rotation` and its reordered copy."""
    to_hand = Rotation.from_matrix(mapping.matrix().T)
    hand = None  # made once the filter's step rates, and their spline, are done
    for first, block in _filter_blocks(recording, settings):
        if hand is None:
            hand = np.empty((recording.n_samples, 4))
        for a in range(0, len(block), _BLOCK):
            part = block[a:a + _BLOCK]
            sensor = Rotation.from_quat(part[:, [1, 2, 3, 0]])  # (w, x, y, z) -> scipy
            hand[first + a:first + a + len(part)] = (sensor * to_hand).as_quat()
    assert hand is not None  # the filter gives at least one block
    return hand


def hand_orientation(sensor: Rotation, mapping: AxisMapping) -> Rotation:
    """Hand-to-earth orientation H = S M^T (M: hand = M @ sensor)."""
    return sensor * Rotation.from_matrix(mapping.matrix().T)


def neutral_orientation(hand: Rotation, rows: slice | None = None) -> Rotation:
    """Robust average orientation: the geodesic median (Weiszfeld's iteration, each
    orientation weighted by 1 / its angle from the current estimate) of ``hand[rows]``."""
    sample = hand if rows is None else hand[rows]
    estimate = sample.mean()
    distance = np.empty(len(sample))
    for _ in range(_WEISZFELD_ITERATIONS):
        inverse = estimate.inv()
        for a in range(0, len(sample), _BLOCK):  # each sample's angle, a block at a time
            distance[a:a + _BLOCK] = (inverse * sample[a:a + _BLOCK]).magnitude()
        weights = 1.0 / np.maximum(distance, _WEISZFELD_FLOOR_RAD)
        estimate = sample.mean(weights=weights)
    return estimate


_UNWRAPPED = (0, 2)
"""The columns of `_eq1_angles` unwrapped in time: abad and supr (exfl stays in +-90 deg)."""


def _eq1_angles(relative: Rotation) -> np.ndarray:
    """(N, 3) angles [abad, exfl, supr] of R = Rz(supr) Ry(exfl) Rx(abad) (paper eq. 1),
    rad, each sample on its own (not unwrapped)."""
    return relative.as_euler("ZYX")[:, ::-1]


def decompose(relative: Rotation) -> np.ndarray:
    """(N, 3) angles [abad, exfl, supr] of R = Rz(supr) Ry(exfl) Rx(abad) (paper eq. 1),
    rad, abad and supr unwrapped in time."""
    angles = _eq1_angles(relative).copy()
    for axis in _UNWRAPPED:
        angles[:, axis] = np.unwrap(angles[:, axis])
    return angles


def orientation_wrist_motion(
    recording: ImuRecording,
    mapping: AxisMapping | None = None,
    settings: OrientationSettings | None = None,
) -> tuple[WristMotion, OrientationReport]:
    """Wrist angles relative to the neutral orientation (module docstring).

    Raises
    ------
    RecordingError
        Without a gyroscope, or for a ``neutral_s`` window outside the recording.
    """
    mapping = mapping or default_axis_mapping(recording.format)
    settings = settings or OrientationSettings()
    rows = None
    if settings.neutral_s is not None:
        start, stop = settings.neutral_s
        first, last = round(start * recording.rate_hz), round(stop * recording.rate_hz)
        if not (0 <= first < last <= recording.n_samples):
            raise RecordingError(
                f"{recording.source}: input.recording.neutral_s [{start:g}, {stop:g}] s must "
                f"lie within the recording's 0-{recording.duration:g} s, start < stop"
            )
        rows = slice(first, last)
    _require_gyro(recording)
    # the hand's quaternions are held once (32 B a sample); the Rotations over them share
    # their memory, and everything per sample is made a block at a time
    quaternions = _hand_quaternions(recording, mapping, settings)
    hand = Rotation(quaternions, normalize=False, copy=False)
    inverse = neutral_orientation(hand, rows).inv()
    columns = [np.empty(recording.n_samples) for _ in AXES]
    largest = 0.0
    for a in range(0, recording.n_samples, _BLOCK):
        relative = inverse * hand[a:a + _BLOCK]
        for column, angle in zip(columns, _eq1_angles(relative).T, strict=True):
            column[a:a + _BLOCK] = angle
        largest = max(largest, float(relative.magnitude().max()))
    del hand, quaternions, relative
    for axis in _UNWRAPPED:
        columns[axis] = np.unwrap(columns[axis])
    report = OrientationReport(
        filter=settings.filter,
        gain=settings.resolved_gain,
        neutral="window" if rows is not None else "robust average",
        neutral_window_s=settings.neutral_s,
        largest_rotation_deg=float(np.degrees(largest)),
        closest_to_gimbal_lock_deg=float(90.0 - np.degrees(np.abs(columns[1]).max())),
    )
    return WristMotion(recording.t, *columns), report
