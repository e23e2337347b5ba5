"""Tests of rig.fusion: the Kalman fusion of paper eqs. 20-24, by round trips through the
IMU forward model and on the bundled recordings."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal as sps

from rig.bundled import DATA_DIR
from rig.fusion import FusionReport, KalmanSettings, fuse, fuse_with_report, kalman_tilt
from rig.imu import AxisMapping, default_axis_mapping, load_recording
from rig.imu_model import SensorErrors, simulate_imu
from rig.metrics import dominant_frequency, power_spectrum
from rig.signals import AXES, TremorSettings, synthetic_tremor

DATA = DATA_DIR
LEFT = DATA / "pdkit_cloudupdrs" / "subject2458_rest_left_hand.csv"
RIGHT = DATA / "pdkit_cloudupdrs" / "subject2458_rest_right_hand.csv"
WATCH = DATA / "paradigma_ppp" / "ppp_wrist_imu_300-360s.csv"

#: Sensor on the back of the hand, 7 cm distal of the wrist pivot and off the axis.
OFFSET_M = (0.02, 0.01, 0.07)
#: Gravity along abad (the paper's mounting, forearm horizontal) or along supr.
GRAVITY = {"abad-vertical": (-1.0, 0.0, 0.0), "supr-vertical": (0.0, 0.0, -1.0)}


def pearson_and_rms_deg(truth: np.ndarray, estimate: np.ndarray) -> tuple[float, float]:
    truth, estimate = truth - truth.mean(), estimate - estimate.mean()
    rms = float(np.degrees(np.sqrt(np.mean((truth - estimate) ** 2))))
    return float(np.corrcoef(truth, estimate)[0, 1]), rms


def round_trip(frequency_hz, gravity, settings=None, with_gyro=True, offset=OFFSET_M):
    truth = synthetic_tremor(TremorSettings(frequency_hz=frequency_hz, duration_s=20.0), seed=0)
    recording = simulate_imu(truth, offset_m=offset, gravity_direction=gravity,
                             errors=SensorErrors.typical(), seed=0, with_gyro=with_gyro)
    motion, report = fuse_with_report(recording, AxisMapping(), settings)
    return truth, motion, report


@pytest.mark.parametrize("gravity", list(GRAVITY), ids=list(GRAVITY))
@pytest.mark.parametrize("frequency_hz", [3.0, 5.0, 8.0, 12.0])
def test_round_trip_recovers_the_wrist_angles(frequency_hz, gravity):
    truth, motion, report = round_trip(frequency_hz, GRAVITY[gravity])
    vertical = gravity.split("-")[0]
    assert report.vertical_axis == vertical
    assert motion.available_axes == AXES
    for name in AXES:
        if name == vertical:
            continue
        pearson, rms_deg = pearson_and_rms_deg(truth.axis(name), motion.axis(name))
        assert pearson >= 0.99, (name, pearson)
        assert rms_deg < 0.5, (name, rms_deg)
    # the gyro-only axis matches the truth high-passed as documented (0.2 Hz)
    sos = sps.butter(2, 0.2, btype="highpass", fs=truth.rate_hz, output="sos")
    slow_free = sps.sosfiltfilt(sos, truth.axis(vertical), padtype="even")
    pearson, rms_deg = pearson_and_rms_deg(slow_free, motion.axis(vertical))
    assert pearson >= 0.99 and rms_deg < 0.1


@pytest.mark.parametrize("gravity", list(GRAVITY), ids=list(GRAVITY))
def test_round_trip_estimates_the_lever_arm(gravity):
    """Good to 0.11 mm with the typical sensor errors (measured); 0.2 mm allowed, against a
    73 mm offset (a 5 mm tolerance would pass a lever arm off by 7 %)."""
    _, _, report = round_trip(5.0, GRAVITY[gravity])
    np.testing.assert_allclose(report.lever_arm_m, OFFSET_M, atol=2e-4)


def test_paper_values_follow_the_linear_acceleration_at_tremor_frequencies():
    """The finding that motivates KalmanSettings.tuned(): with the paper's Q and R the
    filter trusts the accelerometer into the tremor band, where it mostly measures the
    sensor's own acceleration (about 35 g-equivalents of tilt per rad at 12 Hz, 7 cm)."""
    truth, motion, _ = round_trip(12.0, GRAVITY["abad-vertical"], KalmanSettings())
    worst = min(pearson_and_rms_deg(truth.axis(n), motion.axis(n))[0] for n in ("exfl", "supr"))
    assert worst < 0.9
    # with the sensor at the pivot there is no such acceleration, and they do fine
    truth, motion, _ = round_trip(5.0, GRAVITY["abad-vertical"], KalmanSettings(),
                                  offset=(0.0, 0.0, 0.0))
    for name in ("exfl", "supr"):
        assert pearson_and_rms_deg(truth.axis(name), motion.axis(name))[0] > 0.99


def test_paper_values_are_the_defaults():
    settings = KalmanSettings()
    assert (settings.q_angle, settings.q_bias, settings.r_angle) == (0.001, 0.003, 0.03)
    assert settings.reference_dt_s == 0.01
    assert not (settings.smooth or settings.lever_arm or settings.refinement_passes)
    assert KalmanSettings.paper() == settings


def test_accelerometer_only_reports_the_vertical_axis_as_unavailable():
    # sensor at the pivot: the accelerometer then sees gravity only, and tilt is exact
    truth, motion, report = round_trip(5.0, GRAVITY["abad-vertical"], with_gyro=False,
                                       offset=(0.0, 0.0, 0.0))
    assert motion.abad is None and motion.available_axes == ("exfl", "supr")
    assert report.lever_arm_m is None
    assert report.settings == KalmanSettings.accelerometer_only()
    for name in ("exfl", "supr"):
        pearson, rms_deg = pearson_and_rms_deg(truth.axis(name), motion.axis(name))
        assert pearson >= 0.99 and rms_deg < 0.5


def test_accelerometer_only_filter_passes_the_tremor_band():
    t = np.arange(3000) / 100.0
    for frequency_hz, least_gain in [(5.0, 0.99), (12.0, 0.98)]:
        tilt = np.sin(2 * np.pi * frequency_hz * t)
        angle = kalman_tilt(tilt, None, 0.01, KalmanSettings.accelerometer_only())
        inner = slice(500, -500)
        gain = np.dot(angle[inner], tilt[inner]) / np.dot(tilt[inner], tilt[inner])
        assert least_gain <= gain <= 1.0


def _gain_at_3_hz(rate, settings):
    t = np.arange(round(30 * rate)) / rate
    tilt = np.sin(2 * np.pi * 3.0 * t)
    angle = kalman_tilt(tilt, None, 1.0 / rate, settings)
    inner = slice(len(t) // 5, -len(t) // 5)
    return np.dot(angle[inner], tilt[inner]) / np.dot(tilt[inner], tilt[inner])


def test_variances_are_rescaled_with_the_sample_period():
    """About the same bandwidth in Hz at 100 and 400 Hz (reference_dt_s); the per-step
    values used as they are at 400 Hz would widen it four times."""
    at_100 = _gain_at_3_hz(100.0, KalmanSettings())
    assert _gain_at_3_hz(400.0, KalmanSettings()) == pytest.approx(at_100, abs=0.05)
    unscaled = _gain_at_3_hz(400.0, KalmanSettings(reference_dt_s=1 / 400))
    assert unscaled - at_100 > 0.2


def test_kalman_tilt_integrates_an_exact_gyro_without_lag():
    t = np.arange(2000) / 100.0
    angle = 0.05 * np.sin(2 * np.pi * 12.0 * t)
    rate = 0.05 * 2 * np.pi * 12.0 * np.cos(2 * np.pi * 12.0 * t)
    estimate = kalman_tilt(np.zeros_like(t), rate, 0.01, KalmanSettings.tuned())
    pearson, rms_deg = pearson_and_rms_deg(angle, estimate)
    assert pearson > 0.9999 and rms_deg < 0.01


def test_mean_gravity_far_from_every_wrist_axis_is_refused():
    truth = synthetic_tremor(TremorSettings(duration_s=4.0), seed=0)
    recording = simulate_imu(truth, gravity_direction=(-1.0, -1.0, -1.0))
    with pytest.raises(ValueError, match=r"5\d deg from every wrist axis \(limit 45\)"):
        fuse(recording, AxisMapping())


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"q_angle": 0.0}, "q_angle must be > 0"),
        ({"r_angle": -1.0}, "r_angle must be > 0"),
        ({"force_lowpass_hz": 0.0}, "force_lowpass_hz must be > 0 or None"),
        ({"refinement_passes": -1}, "refinement_passes must be an integer >= 0"),
    ],
)
def test_bad_settings(values, match):
    with pytest.raises(ValueError, match=match):
        KalmanSettings(**values)


# --------------------------------------------------------------------------- bundled data


@pytest.fixture(scope="module")
def fused_bundled():
    out = {}
    for path, format in [(LEFT, "pdkit"), (RIGHT, "pdkit"), (WATCH, "paradigma")]:
        out[path.name] = fuse_with_report(load_recording(path, format))
    return out


def test_left_hand_rest_tremor_is_at_3_to_7_hz(fused_bundled):
    motion, report = fused_bundled[LEFT.name]
    assert report.vertical_axis == "abad" and motion.abad is None
    for name in motion.available_axes:
        assert 3.0 <= dominant_frequency(*power_spectrum(motion.axis(name),
                                                         motion.rate_hz)) <= 7.0


def _raw_tremor_reference(recording, vertical: str, name: str) -> np.ndarray:
    """The tremor-band angle about wrist axis ``name`` straight from the raw data, with
    scipy: the gyro rate about the axis integrated when there is a gyroscope; otherwise
    the rotation about the axis that turns the mean "up" into each sample's specific
    force, after scipy's align_vectors levels the mean onto the vertical wrist axis."""
    from scipy.spatial.transform import Rotation

    mapping = default_axis_mapping(recording.format)
    axis = mapping.axis_vector(name)
    if recording.gyro is not None:
        angle = np.cumsum(recording.gyro @ axis) * recording.dt
    else:
        up = recording.acc.mean(axis=0)
        vertical_axis = mapping.axis_vector(vertical) * np.sign(mapping.axis_vector(vertical) @ up)
        level, _ = Rotation.align_vectors([vertical_axis], [up])
        force = level.apply(np.array(recording.acc))
        angle = np.arctan2(force @ np.cross(vertical_axis, axis), force @ vertical_axis)
    return angle


@pytest.mark.parametrize(("name", "least_gain"), [(LEFT.name, 0.90), (RIGHT.name, 0.97),
                                                  (WATCH.name, 0.96)])
def test_every_bundled_recording_follows_its_raw_data_in_the_tremor_band(fused_bundled, name,
                                                                         least_gain):
    """Band-passed 3-12 Hz, each fused angle against the raw-data reference above
    (measured: r 0.9995-0.9998 and gain 0.93-0.995 for the accelerometer-only pdkit hands,
    r 0.984-0.987 and gain 0.978-0.984 for the watch, whose 35 deg posture the gyro
    reference does not level). A sign, an axis or a scale wrong fails here."""
    motion, report = fused_bundled[name]
    assert isinstance(report, FusionReport)
    expected = AXES if name == WATCH.name else ("exfl", "supr")
    assert motion.available_axes == expected
    recording = load_recording(*{LEFT.name: (LEFT, "pdkit"), RIGHT.name: (RIGHT, "pdkit"),
                                 WATCH.name: (WATCH, "paradigma")}[name])
    band = sps.butter(4, (3.0, 12.0), btype="bandpass", fs=recording.rate_hz, output="sos")
    least_r = 0.98 if recording.gyro is not None else 0.999
    for axis in expected:
        estimate = sps.sosfiltfilt(band, motion.axis(axis))
        reference = sps.sosfiltfilt(band, _raw_tremor_reference(recording, report.vertical_axis,
                                                                axis))
        assert np.corrcoef(estimate, reference)[0, 1] >= least_r, axis
        gain = np.dot(estimate, reference) / np.dot(reference, reference)
        assert least_gain <= gain <= 1.01, (axis, gain)
    assert np.degrees(motion.as_array()[:, [AXES.index(a) for a in expected]].std(axis=0)
                      ).max() < 10.0  # a resting hand, not a drift


def test_watch_tremor_band_peak(fused_bundled):
    """ParaDigMa's classifier finds tremor at 3.5-6.75 Hz in this slice. The angles are
    dominated by ~1 Hz voluntary motion, and a 1/f^2 spectrum puts the 3-12 Hz maximum of
    an angle at the band's edge, so look at the angular rate of the fused angles."""
    motion, _ = fused_bundled[WATCH.name]
    for name in AXES:
        rate = np.gradient(motion.axis(name), motion.dt)
        assert 3.5 <= dominant_frequency(*power_spectrum(rate, motion.rate_hz),
                                         (3.0, 12.0)) <= 6.75


def _lever_arm_by_whole_design(force, rates, accelerations, up, gravity, rotations, dt):
    """The lever arm's least squares written out whole: the (3N, 3) design of
    alpha x p + omega x (omega x p), column by column from np.cross, high-passed as the
    fusion's, and lstsq with the fusion's rcond."""
    import rig.fusion as fusion

    sos = sps.butter(4, fusion._LEVER_ARM_BAND_HZ, btype="highpass", fs=1.0 / dt,
                     output="sos")
    columns = []
    for unit in np.eye(3):
        column = np.cross(accelerations, unit) + np.cross(rates, np.cross(rates, unit))
        columns.append(sps.sosfiltfilt(sos, column, axis=0, padtype="even").reshape(-1))
    target = sps.sosfiltfilt(sos, force - gravity * np.cross(up, rotations), axis=0,
                             padtype="even").reshape(-1)
    lever, *_ = np.linalg.lstsq(np.column_stack(columns), target, rcond=1e-3)
    return lever


@pytest.mark.parametrize("block_rows", [7, 1000, 65_536])
def test_lever_arm_fit_in_blocks_is_the_whole_least_squares(block_rows, monkeypatch):
    """The fit reduced to a QR factor in blocks of rows, one force component at a time,
    recovers a known lever arm from exact data and equals the whole (3N, 3) least squares
    on noisy data, for blocks much smaller than, about, and larger than the recording."""
    import rig.fusion as fusion

    monkeypatch.setattr(fusion, "_QR_ROWS", block_rows)
    rng = np.random.default_rng(21)
    n, dt = 5000, 0.01
    t = np.arange(n) * dt
    rates = np.column_stack([0.8 * np.sin(2 * np.pi * f * t + phase)
                             for f, phase in ((5.0, 0.1), (4.2, 1.3), (6.1, 2.0))])
    accelerations = np.gradient(rates, dt, axis=0)
    rotations = 0.02 * rng.standard_normal((n, 3))
    up, gravity = np.array([0.0, 0.0, 1.0]), 9.81
    lever = np.array([0.012, -0.03, 0.06])
    exact = (np.cross(accelerations, lever) + np.cross(rates, np.cross(rates, lever))
             + gravity * np.cross(up, rotations))
    found = fusion._fit_lever_arm(exact, rates, accelerations, up, gravity, rotations, dt)
    assert np.allclose(found, lever, rtol=0, atol=1e-9)
    noisy = exact + 0.3 * rng.standard_normal((n, 3))
    found = fusion._fit_lever_arm(noisy, rates, accelerations, up, gravity, rotations, dt)
    whole = _lever_arm_by_whole_design(noisy, rates, accelerations, up, gravity, rotations,
                                       dt)
    assert np.allclose(found, whole, rtol=1e-10, atol=1e-12)
    assert not np.allclose(whole, lever, rtol=0, atol=1e-6)  # the noise moved it
