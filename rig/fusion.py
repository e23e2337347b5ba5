"""Kalman fusion of accelerometer and gyroscope into wrist angles. Paper section 2.4.

Per tilt axis, a two-state Kalman filter (`rig.kalman_smoother`, compiled with numba; the
steps of filterpy's ``KalmanFilter``) with state x = [angle, gyro bias]:

    x_k = F x_{k-1} + B u_k,   F = [[1, -dt], [0, 1]] (eq. 22),  B = [dt, 0]^T (eq. 23)
    z_k = H x_k + v,           H = [1, 0],  Q = diag(Qa, Qbias) (eq. 24),  R

The input u is the gyroscope rate about the axis (eq. 21: omega + bias + noise) and the
measurement z is the accelerometer tilt angle (eq. 20: the accelerometer measures the
external acceleration minus gravity; the direction of gravity gives the tilt).

How the three wrist angles are obtained
---------------------------------------
1. Mean posture. The mean specific force gives "up" in the sensor frame. The wrist axis
   closest to it is the vertical one: gravity cannot observe a rotation about it. The
   data are turned by the smallest rotation that brings up onto that axis (levelling),
   so that at the mean posture the two other wrist axes are horizontal. All angles are
   relative to this mean posture (the rig reproduces tremor about home) and have zero
   mean. A mean gravity more than 45 deg from every wrist axis is refused. With a
   gyroscope, the levelled angles are turned back into the hand frame at the end (as
   small-angle rotation vectors), so that a tilted posture does not mix the axes.
2. Tilt axes (the two horizontal ones). For axis e, the measurement is
   z = atan2(f . (up x e), f . up), the rotation about e that turns up into the measured
   direction of the specific force f; the input is the gyro rate about e. The filter
   runs forward (the paper); with ``smooth`` an RTS smoother then runs backward (offline,
   zero phase).
3. Vertical axis. From the gyroscope alone: minus the mean rate (the bias, if the wrist
   ends where it started; a median is biased by the skew of a tremor's rate waveform),
   integrated, then a zero-phase 2nd-order Butterworth high-pass at
   ``drift_cutoff_hz`` (default 0.2 Hz) removes the drift of the integral. Motion slower
   than the cut-off is lost on this axis.
4. Without a gyroscope (pdkit) the tilt axes run the same filter with u = 0, so the
   "bias" state stands for minus an angular rate. `KalmanSettings.accelerometer_only`
   (the default then) makes it a random-walk angle (Qbias ~ 0, Qa / R = 33 per step),
   smoothed: gain 0.997 at 5 Hz and 0.984 at 12 Hz, zero phase; it only averages white
   noise. The paper's values there act as a low-pass (gain 0.55 and -51 deg of phase
   at 5 Hz) and shrink the tremor. The vertical axis is None, never zeros, and the
   angles stay in the levelled frame (nothing tells the rotation about the true
   vertical apart, so a tilted posture leaks some of it into them). Alone, the
   accelerometer cannot tell tilt from linear acceleration: the result is the
   tilt-equivalent angle of the specific force.

Gyro integration: the input of step k-1 -> k is the exact mean, over the step, of a
quintic spline through the gyro samples (the rectangle rule of a literal reading of
eq. 23 is half a sample off, 22 deg of phase at 12 Hz and 100 Hz; the trapezoid rule
still loses 5 % of amplitude there).

Why the paper's values fail at tremor frequencies, and `KalmanSettings.tuned`
-----------------------------------------------------------------------------
A sensor at distance r from the wrist pivot also measures the acceleration of its own
circular motion, alpha x p + omega x (omega x p) (part of eq. 20's external
acceleration). Relative to gravity's tilt signal this is r (2 pi f)^2 / g: 2.2 at 3 Hz
and 35 at 12 Hz for r = 6 cm, so at tremor frequencies the accelerometer tilt is mostly
not tilt. With the paper's Q and R (steady-state gain 0.18 per step) the accelerometer
reaches the angle with a gain of 0.75 at 3 Hz, 0.55 at 5 Hz and 0.26 at 12 Hz, so the
filter follows this error. ``tuned()``:

- trusts the gyroscope above ~0.01 Hz (Qa = 1e-8, Qbias = 1e-12: a constant bias);
- estimates the lever arm p by least squares above 1 Hz (linear in p given the gyro)
  and removes alpha x p + omega x (omega x p) from the specific force; without this
  the centripetal part, which has a slowly varying mean, biases the tilt;
- low-passes the specific force at 1 Hz before the tilt is taken;
- converts the body rates of the gyroscope into rates of the angles of
  R = Rz(supr) Ry(exfl) Rx(abad) (paper eq. 1) with the angles of a previous pass
  (coning makes the mean body rate non-zero although the angles do not drift);
- smooths (RTS) over the whole recording.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rig.imu import AxisMapping, ImuRecording, default_axis_mapping
from rig.signals import AXES, WristMotion

__all__ = [
    "MAX_VERTICAL_ANGLE_DEG",
    "FusionReport",
    "KalmanSettings",
    "fuse",
    "fuse_with_report",
    "kalman_tilt",
    "tilt_angles",
]

MAX_VERTICAL_ANGLE_DEG = 45.0
_BIAS_PRIOR_RADPS = 0.05
_LEVER_ARM_BAND_HZ = 1.0
_CONVERGED_RAD = 1e-5


@dataclass(frozen=True)
class KalmanSettings:
    """Noise variances of the tilt filter, and what is done around it.

    Attributes
    ----------
    q_angle : float
        Qa of paper eq. 24: process variance of the angle per step, rad^2.
    q_bias : float
        Qbias of paper eq. 24: process variance of the gyro bias per step, (rad/s)^2.
    r_angle : float
        R (paper section 2.4): variance of the accelerometer tilt angle, rad^2.
    reference_dt_s : float
        The sample period at which the variances above are per-step values (paper:
        dt = 0.01 s). At another period dt, Q is scaled by dt / reference_dt_s and R by
        reference_dt_s / dt (the same continuous-time noise densities), so the filter's
        bandwidth in Hz does not depend on the sample rate. At 100 Hz they are used as
        given.
    smooth : bool
        Run an RTS smoother after the forward filter (offline, zero phase).
    lever_arm : bool
        Estimate the sensor's offset from the pivot and remove the acceleration of its
        rotation from the specific force (needs a gyroscope).
    force_lowpass_hz : float or None
        Zero-phase 4th-order low-pass of the specific force before the tilt is taken
        (only with a gyroscope, which then carries everything faster).
    refinement_passes : int
        At most this many extra passes, each converting the gyro's body rates to rates
        of the angles of paper eq. 1 with the previous pass's angles and refitting the
        lever arm; they stop once the angles change by less than 1e-5 rad RMS.
    drift_cutoff_hz : float
        High-pass cut-off of the gyro-only (vertical) axis.

    Notes
    -----
    ``KalmanSettings()`` holds the paper's values: dt = 0.01 s, Qa = 0.001,
    Qbias = 0.003, R = 0.03 (eqs. 22-24), with the paper's forward filter only.
    """

    q_angle: float = 0.001
    q_bias: float = 0.003
    r_angle: float = 0.03
    reference_dt_s: float = 0.01
    smooth: bool = False
    lever_arm: bool = False
    force_lowpass_hz: float | None = None
    refinement_passes: int = 0
    drift_cutoff_hz: float = 0.2

    def __post_init__(self) -> None:
        for name in ("q_angle", "q_bias", "r_angle", "reference_dt_s", "drift_cutoff_hz"):
            if not getattr(self, name) > 0:
                raise ValueError(f"KalmanSettings.{name} must be > 0, got {getattr(self, name)}")
        if self.force_lowpass_hz is not None and not self.force_lowpass_hz > 0:
            raise ValueError(
                f"KalmanSettings.force_lowpass_hz must be > 0 or None, got {self.force_lowpass_hz}"
            )
        if not (isinstance(self.refinement_passes, int) and self.refinement_passes >= 0):
            raise ValueError(
                "KalmanSettings.refinement_passes must be an integer >= 0, "
                f"got {self.refinement_passes}"
            )

    @classmethod
    def paper(cls) -> KalmanSettings:
        """The paper's values, the same as ``KalmanSettings()``. Paper eqs. 22-24."""
        return cls()

    @classmethod
    def accelerometer_only(cls) -> KalmanSettings:
        """For recordings without a gyroscope: a smoothed random-walk angle that passes
        the tremor band (gain >= 0.98 up to 12 Hz at 100 Hz, zero phase)."""
        return cls(q_angle=1.0, q_bias=1e-12, r_angle=0.03, smooth=True)

    @classmethod
    def tuned(cls) -> KalmanSettings:
        """For recordings with a gyroscope: tremor up to 12 Hz from a sensor away from the
        wrist pivot (see the module notes for each choice)."""
        return cls(
            q_angle=1e-8,
            q_bias=1e-12,
            r_angle=0.03,
            smooth=True,
            lever_arm=True,
            force_lowpass_hz=1.0,
            refinement_passes=6,
        )


@dataclass(frozen=True)
class FusionReport:
    """What `fuse_with_report` found out about a recording.

    Attributes
    ----------
    vertical_axis : str
        The wrist axis closest to vertical at the mean posture (gyro-only, or None in
        the motion when there is no gyroscope).
    posture_tilt_deg : float
        Angle between the mean gravity direction and that wrist axis.
    lever_arm_m : (3,) array or None
        Estimated sensor offset from the pivot in the sensor frame, m (None when not
        estimated).
    settings : KalmanSettings
        The settings used.
    """

    vertical_axis: str
    posture_tilt_deg: float
    lever_arm_m: np.ndarray | None
    settings: KalmanSettings


@dataclass(frozen=True)
class _Level:
    vertical: str
    up: np.ndarray
    rotation: np.ndarray
    tilt_deg: float


def _level(force: np.ndarray, mapping: AxisMapping, source: str) -> _Level:
    """Find the vertical wrist axis and the smallest rotation that levels the mean force."""
    mean_force = force.mean(axis=0)
    up = mean_force / np.linalg.norm(mean_force)
    axes = mapping.matrix()
    alignment = axes @ up
    index = int(np.argmax(np.abs(alignment)))
    tilt_deg = float(np.degrees(np.arccos(min(1.0, abs(alignment[index])))))
    if tilt_deg > MAX_VERTICAL_ANGLE_DEG:
        raise ValueError(
            f"{source}: mean gravity is {tilt_deg:.0f} deg from every wrist axis (limit "
            f"{MAX_VERTICAL_ANGLE_DEG:g}); the per-axis filter needs one wrist axis near "
            "vertical: check the axis mapping"
        )
    target = np.sign(alignment[index]) * axes[index]
    return _Level(AXES[index], target, _rotation_between(up, target), tilt_deg)


def _rotation_between(start: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Smallest rotation matrix taking unit vector ``start`` onto unit vector ``target``."""
    axis = np.cross(start, target)
    sine = float(np.linalg.norm(axis))
    cosine = float(np.dot(start, target))
    if sine < 1e-12:
        return np.eye(3)
    k = axis / sine
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + sine * cross + (1.0 - cosine) * cross @ cross


def _tilt(force: np.ndarray, up: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Accelerometer tilt about a horizontal axis: atan2(f . (up x e), f . up). Eq. 20."""
    return np.arctan2(force @ np.cross(up, axis), force @ up)


def tilt_angles(
    recording: ImuRecording, mapping: AxisMapping | None = None
) -> dict[str, np.ndarray]:
    """Raw accelerometer tilt angles (rad) about the two horizontal wrist axes.

    The filter's measurement (paper eq. 20) with nothing removed, relative to the mean
    posture; for diagnosis.
    """
    mapping = mapping or default_axis_mapping(recording.format)
    level = _level(recording.acc, mapping, recording.source)
    force = recording.acc @ level.rotation.T
    out = {}
    for name in AXES:
        if name != level.vertical:
            angle = _tilt(force, level.up, mapping.axis_vector(name))
            out[name] = angle - angle.mean()
    return out


def kalman_tilt(
    tilt: np.ndarray,
    rate: np.ndarray | None,
    dt: float,
    settings: KalmanSettings | None = None,
) -> np.ndarray:
    """Fuse one tilt angle with the rate about the same axis. Paper eqs. 20-24.

    Parameters
    ----------
    tilt : (N,) array
        Accelerometer tilt angle z_k, rad.
    rate : (N,) array or None
        Gyroscope rate about the axis, rad/s; None runs the filter with u = 0.
    dt : float
        Sample period, s.
    settings : KalmanSettings, optional
        Defaults to the paper's values.

    Returns
    -------
    (N,) array
        Filtered (or smoothed) angle, rad.
    """
    from rig.kalman_smoother import filter_and_smooth

    settings = settings or KalmanSettings()
    scale = dt / settings.reference_dt_s
    transition = np.array([[1.0, -dt], [0.0, 1.0]])  # Paper eq. 22.
    control = np.array([dt, 0.0])  # Paper eq. 23.
    process = np.diag([settings.q_angle, settings.q_bias]) * scale  # Paper eq. 24.
    if rate is None:
        inputs = np.zeros(tilt.size)
        bias = 0.0
    else:
        inputs = _step_rates(rate[:, None], dt)[:, 0]
        bias = float(np.mean(rate))
    x0 = np.array([float(np.median(tilt)), bias])
    p0 = np.diag([float(np.var(tilt)) + settings.r_angle, _BIAS_PRIOR_RADPS**2])
    states = filter_and_smooth(
        tilt, inputs, x0, p0, transition, control, process,
        settings.r_angle / scale, settings.smooth,
    )
    return states[:, 0].copy()


def _spline(values: np.ndarray, dt: float):
    from scipy.interpolate import make_interp_spline

    t = np.arange(values.shape[0]) * dt
    return t, make_interp_spline(t, values, k=5, axis=0)


def _step_rates(rates: np.ndarray, dt: float) -> np.ndarray:
    """Mean rate over each step k-1 -> k, (N, M): the exact integral of a quintic spline
    through the samples, divided by dt (the first step repeats the second).

    One column at a time: each column's spline is the one the (N, M) spline holds for it
    (the same banded factorisation, solved for that right-hand side alone; bit for bit,
    tests/orientation_blocks_test.py), and only one column's right-hand side and
    coefficients sit beside the (16, N) banded system, which LAPACK's solver would
    otherwise take as a Fortran-ordered copy of all M."""
    columns = []
    for column in range(rates.shape[1]):
        t, spline = _spline(rates[:, column], dt)
        integral = spline.antiderivative()(t)
        del spline
        columns.append(np.diff(integral) / dt)
        del integral
    steps = np.empty_like(rates)
    for column, values in enumerate(columns):
        steps[1:, column] = values
    steps[0] = steps[1]
    return steps


def _integrated_rate(rate: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """Gyro-only angle: minus the mean rate, integrated, zero-phase high-pass."""
    from scipy import signal as sps

    centred = rate - np.mean(rate)
    increments = _step_rates(centred[:, None], dt)[1:, 0] * dt
    angle = np.concatenate([[0.0], np.cumsum(increments)])
    sos = sps.butter(2, cutoff_hz, btype="highpass", fs=1.0 / dt, output="sos")
    angle = sps.sosfiltfilt(sos, angle, padtype="even")
    return angle - angle.mean()


def _euler_rates(angles: np.ndarray, body: np.ndarray) -> np.ndarray:
    """Rates of the angles of R = Rz(supr) Ry(exfl) Rx(abad) from body rates, (N, 3).

    Inverse of omega = E(q) q' for paper eq. 1's sequence; singular at exfl = 90 deg.
    """
    phi, theta = angles[:, 0], angles[:, 1]
    cf, sf = np.cos(phi), np.sin(phi)
    wx, wy, wz = body[:, 0], body[:, 1], body[:, 2]
    lateral = wy * sf + wz * cf
    return np.column_stack(
        [wx + lateral * np.tan(theta), wy * cf - wz * sf, lateral / np.cos(theta)]
    )


#: Rows of a block of the lever arm's least squares reduced (QR) at a time.
_QR_ROWS = 65_536


def _angular_acceleration(rates: np.ndarray, dt: float) -> np.ndarray:
    """(N, 3) derivative of the quintic spline through the gyro samples."""
    t, spline = _spline(rates, dt)
    return spline.derivative(1)(t)


def _lever_row(row: int, rates: np.ndarray, accelerations: np.ndarray) -> np.ndarray:
    """(N, 3) row ``row`` of the matrices A with A p = alpha x p + omega x (omega x p).

    A = [alpha]_x + [omega]_x [omega]_x: off the diagonal alpha's cross-product entry plus
    omega_i omega_j, on it minus the squares of the two other components.
    """
    w, a = rates, accelerations
    out = np.empty_like(w)
    others = [j for j in range(3) if j != row]
    for j in range(3):
        if j == row:
            out[:, j] = -(w[:, others[1]] * w[:, others[1]]) - w[:, others[0]] * w[:, others[0]]
        else:
            # [alpha]_x[i, j] = -alpha_m for (i, j, m) an even permutation, +alpha_m else.
            m = 3 - row - j
            sign = -1.0 if (j - row) % 3 == 1 else 1.0
            out[:, j] = sign * a[:, m] + w[:, row] * w[:, j]
    return out


def _lever_acceleration(
    rates: np.ndarray, accelerations: np.ndarray, lever: np.ndarray
) -> np.ndarray:
    """(N, 3) alpha x p + omega x (omega x p), row by row of A p."""
    out = np.empty_like(rates)
    for row in range(3):
        out[:, row] = _lever_row(row, rates, accelerations) @ lever
    return out


def _fit_lever_arm(
    force: np.ndarray,
    rates: np.ndarray,
    accelerations: np.ndarray,
    up: np.ndarray,
    gravity: float,
    rotation_vectors: np.ndarray,
    dt: float,
) -> np.ndarray:
    """Least-squares lever arm p (same frame as the inputs) above 1 Hz.

    There f - g (up + up x theta) = alpha x p + omega x (omega x p): the gravity part
    comes from the angles theta (rotation vectors) of the previous pass, the rest is
    linear in p. Directions the motion does not excite are left at zero.

    The 3 N equations are taken one force component at a time (N rows of A p = f_i, each
    column high-passed on its own, as the whole design matrix's columns would be) and
    reduced to the triangular factor of their QR decomposition in blocks of rows; the
    least squares of the stacked factor (``lstsq``, rcond 1e-3) is that of every row.
    """
    from scipy import signal as sps

    sos = sps.butter(4, _LEVER_ARM_BAND_HZ, btype="highpass", fs=1.0 / dt, output="sos")
    factor = np.zeros((0, 4))
    block = np.empty((force.shape[0], 4))
    for row in range(3):
        residual = force[:, row] - gravity * (
            up[(row + 1) % 3] * rotation_vectors[:, (row + 2) % 3]
            - up[(row + 2) % 3] * rotation_vectors[:, (row + 1) % 3]
        )
        block[:, 3] = sps.sosfiltfilt(sos, residual, padtype="even")
        del residual
        design = _lever_row(row, rates, accelerations)
        for j in range(3):
            block[:, j] = sps.sosfiltfilt(sos, design[:, j], padtype="even")
        del design
        for first in range(0, block.shape[0], _QR_ROWS):
            stacked = np.vstack([factor, block[first:first + _QR_ROWS]])
            factor = np.linalg.qr(stacked, mode="r")
    lever, *_ = np.linalg.lstsq(factor[:3, :3], factor[:3, 3], rcond=1e-3)
    return lever


def fuse(
    recording: ImuRecording,
    mapping: AxisMapping | None = None,
    settings: KalmanSettings | None = None,
) -> WristMotion:
    """Wrist angles from an IMU recording. Paper section 2.4, eqs. 20-24.

    Parameters
    ----------
    recording : ImuRecording
        The sensor data (gyroscope optional).
    mapping : AxisMapping, optional
        Sensor-to-wrist axes; defaults to ``default_axis_mapping(recording.format)``.
    settings : KalmanSettings, optional
        Defaults to ``KalmanSettings.tuned()`` for a recording with a gyroscope and to
        ``KalmanSettings.accelerometer_only()`` without one. Pass
        ``KalmanSettings()`` for the paper's filter as published.

    Returns
    -------
    WristMotion
        Angles in rad relative to the recording's mean posture (zero mean), on the
        recording's time grid. The axis gravity cannot observe is gyro-only, or None
        without a gyroscope.
    """
    return fuse_with_report(recording, mapping, settings)[0]


def fuse_with_report(
    recording: ImuRecording,
    mapping: AxisMapping | None = None,
    settings: KalmanSettings | None = None,
) -> tuple[WristMotion, FusionReport]:
    """`fuse`, also returning a `FusionReport` (vertical axis, posture, lever arm)."""
    from scipy import signal as sps

    mapping = mapping or default_axis_mapping(recording.format)
    if settings is None:
        settings = (
            KalmanSettings.accelerometer_only()
            if recording.gyro is None
            else KalmanSettings.tuned()
        )
    dt = recording.dt
    axes = mapping.matrix()
    if recording.gyro is None:
        level = _level(recording.acc, mapping, recording.source)
        force = recording.acc @ level.rotation.T
        columns: dict[str, np.ndarray | None] = {level.vertical: None}
        for index, name in enumerate(AXES):
            if name != level.vertical:
                angle = kalman_tilt(_tilt(force, level.up, axes[index]), None, dt, settings)
                columns[name] = angle - angle.mean()
        report = FusionReport(level.vertical, level.tilt_deg, None, settings)
        return WristMotion(t=recording.t, **columns), report

    lever = np.zeros(3)
    accelerations = (
        _angular_acceleration(recording.gyro, dt) if settings.lever_arm else None
    )
    angles: np.ndarray | None = None
    for _ in range(1 + settings.refinement_passes):
        previous = angles
        force = recording.acc
        if accelerations is not None:
            force = force - _lever_acceleration(recording.gyro, accelerations, lever)
        level = _level(force, mapping, recording.source)
        leveled_force = force @ level.rotation.T
        del force
        gravity = float(np.linalg.norm(leveled_force.mean(axis=0)))
        tilt_force = leveled_force
        if settings.force_lowpass_hz is not None:
            sos = sps.butter(4, settings.force_lowpass_hz, fs=recording.rate_hz, output="sos")
            tilt_force = sps.sosfiltfilt(sos, leveled_force, axis=0, padtype="even")
        del leveled_force
        leveled_rates = recording.gyro @ level.rotation.T
        body = leveled_rates @ axes.T  # hand-frame body rates, columns in AXES order
        rates = body if angles is None else _euler_rates(angles, body)
        del body
        angles = np.empty_like(rates)
        for index, name in enumerate(AXES):
            if name == level.vertical:
                angle = _integrated_rate(rates[:, index], dt, settings.drift_cutoff_hz)
            else:
                tilt = _tilt(tilt_force, level.up, axes[index])
                angle = kalman_tilt(tilt, rates[:, index], dt, settings)
                del tilt
            angles[:, index] = angle - angle.mean()
            del angle
        del tilt_force, rates
        if accelerations is not None:
            raw_force = recording.acc @ level.rotation.T
            lever_leveled = _fit_lever_arm(
                raw_force, leveled_rates, accelerations @ level.rotation.T, level.up,
                gravity, angles @ axes, dt,
            )
            del raw_force
            lever = level.rotation.T @ lever_leveled
        del leveled_rates
        if previous is not None and np.sqrt(np.mean((angles - previous) ** 2)) < _CONVERGED_RAD:
            break
        del previous
    report = FusionReport(
        level.vertical, level.tilt_deg, lever if settings.lever_arm else None, settings
    )
    # Back from the levelled frame to the hand frame (small-angle rotation vectors), so a
    # tilted mean posture does not mix the axes; the vertical axis's share is gyro-only.
    unlevel = axes @ level.rotation @ axes.T
    return WristMotion.from_array(recording.t, angles @ unlevel), report
