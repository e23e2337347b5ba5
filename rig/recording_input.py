"""A recording as it comes -> the wrist motion a scenario replays, and what was done to it.

1. Load (rig.imu) under the scenario's policy: window, units, glitches, gaps
   (rig.recording_quality); every finding is reported.
2. Wrist angles. With a gyroscope and ``kalman: default``: the quaternion orientation
   relative to the neutral orientation (rig.orientation), valid in any posture. With
   ``kalman: paper`` (paper eqs 20-24) or ``tuned``: the per-axis Kalman filters of
   rig.fusion, which assume small rotations about the mean posture: refused when the
   quaternion orientation turns more than `PER_AXIS_LIMIT_DEG` from neutral, so that no
   per-axis or Euler-rate integration runs through a singularity. Without a gyroscope:
   tilt from gravity (rig.fusion), the axis about gravity reported as unobservable.
3. ``motion: tremor`` keeps the tremor band (rig.transforms.tremor_band: zero-phase
   Butterworth band-pass 3-12 Hz, 4th order each way); ``full`` keeps everything.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rig.bundled import resolve_data_path
from rig.errors import RecordingError
from rig.fusion import KalmanSettings, fuse_with_report
from rig.imu import AxisMapping, ImuRecording, default_axis_mapping, load_recording_with_report
from rig.metrics import TREMOR_BAND_HZ
from rig.orientation import OrientationSettings, orientation_wrist_motion
from rig.recording_quality import RecordingPolicy
from rig.signals import WristMotion
from rig.transforms import tremor_band

__all__ = ["PER_AXIS_LIMIT_DEG", "WINDOW_MARGIN_S", "recording_motion", "used_window"]

PER_AXIS_LIMIT_DEG = 45.0
"""Largest turn from neutral the per-axis filters (``kalman: paper`` / ``tuned``) take."""

WINDOW_MARGIN_S = 5.0
"""Kept beyond ``duration_s`` when only the start of a recording is used, so the filters'
edges and the smoother's end fall outside what is replayed."""

_TIME_TRANSFORMS = ("crop_s", "shift_s", "resample_hz", "frequency_shift_hz")


def used_window(window_s: Any, duration_s: float | None,
                transforms: Sequence[Mapping[str, Any]]) -> tuple[float, float] | None:
    """The part of a recording a scenario uses: ``window_s`` when given; else, with a
    ``duration_s`` and no transform that moves the motion in time, the first
    duration_s + `WINDOW_MARGIN_S`; else all of it (None)."""
    if window_s is not None:
        return (float(window_s[0]), float(window_s[1]))
    moved = any(name in _TIME_TRANSFORMS for spec in transforms for name in spec)
    if duration_s is None or moved:
        return None
    return (0.0, float(duration_s) + WINDOW_MARGIN_S)


def _kalman(name: str, recording: ImuRecording) -> KalmanSettings | None:
    return {"default": None, "paper": KalmanSettings.paper(),
            "tuned": KalmanSettings.tuned()}[name]


def recording_motion(
    spec: Any, folder: Path, source: str, duration_s: float | None = None,
    transforms: Sequence[Mapping[str, Any]] = (),
) -> tuple[WristMotion, dict[str, Any]]:
    """The wrist motion of a scenario's ``input.recording`` block, and its report. Only
    `used_window` of the recording is read, checked and fused.

    Raises
    ------
    RecordingError
        One line naming the file, what is wrong and the key that would let it through.
    """
    where = f"{source}: input.recording"
    try:
        policy = RecordingPolicy(
            gaps=spec.gaps, max_gap_s=spec.max_gap_s, glitches=spec.glitches,
            units=dict(spec.units) if spec.units else None,
            window_s=used_window(spec.window_s, duration_s, transforms),
        )
    except RecordingError as error:
        raise RecordingError(f"{where}.{error}") from None
    recording, report = load_recording_with_report(resolve_data_path(spec.path, folder),
                                                   spec.format, policy)
    mapping = (AxisMapping.from_dict(spec.axes, f"{where}.axes") if spec.axes
               else default_axis_mapping(spec.format))
    report = {"path": str(spec.path), "format": spec.format, **report}
    orientation_settings = OrientationSettings(
        filter=spec.orientation.filter, gain=spec.orientation.gain,
        neutral_s=tuple(spec.neutral_s) if spec.neutral_s is not None else None)
    if recording.gyro is not None:
        motion, orientation = orientation_wrist_motion(recording, mapping, orientation_settings)
        if spec.kalman == "default":
            report["orientation"] = orientation.to_dict()
        else:
            if orientation.largest_rotation_deg > PER_AXIS_LIMIT_DEG:
                raise RecordingError(
                    f"{where}: the hand turns {orientation.largest_rotation_deg:.0f} deg from "
                    f"its neutral orientation; kalman: {spec.kalman} filters each axis about "
                    f"the mean posture and holds only within {PER_AXIS_LIMIT_DEG:g} deg: use "
                    "input.recording.kalman: default (quaternion orientation)"
                )
            motion, fusion = fuse_with_report(recording, mapping,
                                              _kalman(spec.kalman, recording))
            report["orientation"] = {"method": f"per-axis Kalman ({spec.kalman})",
                                     "largest_rotation_from_neutral_deg":
                                     orientation.largest_rotation_deg,
                                     "unobservable_axis": None}
    else:
        if spec.neutral_s is not None:
            raise RecordingError(
                f"{where}.neutral_s: an accelerometer-only recording has no orientation to "
                "calibrate (the angles are tilts from the mean gravity): remove the key"
            )
        kalman = None if spec.kalman == "default" else _kalman(spec.kalman, recording)
        motion, fusion = fuse_with_report(recording, mapping, kalman)
        report["orientation"] = {
            "method": "tilt from gravity (no gyroscope)",
            "unobservable_axis": fusion.vertical_axis,
            "posture_tilt_deg": fusion.posture_tilt_deg,
        }
    del recording  # the motion keeps the time grid it needs; the samples go now
    report["motion"] = spec.motion
    if spec.motion == "tremor":
        motion = tremor_band(motion)
        report["tremor_filter"] = {
            "band_hz": [TREMOR_BAND_HZ[0], min(TREMOR_BAND_HZ[1], 0.45 * motion.rate_hz)],
            "filter": "zero-phase Butterworth band-pass, order 4 each way (sosfiltfilt)",
        }
    report["largest_angle_deg"] = {name: math.degrees(float(abs(motion.axis(name)).max()))
                                   for name in ("abad", "exfl", "supr")
                                   if name in motion.available_axes}
    return motion, report
