"""Recordings as they come (rig.orientation, rig.recording_quality, rig.recording_input):
large orientations, dropped samples, spikes, swapped units, free-living motion.

References: the IMU forward model (rig.imu_model) driven by a known motion, and the
bundled recordings read as they are (the stress files are made from them here).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal as sps
from scipy.spatial.transform import Rotation

from rig.bundled import DATA_DIR
from rig.errors import KinematicsError, RecordingError
from rig.imu import STANDARD_GRAVITY, load_recording_with_report, write_csv
from rig.imu_model import SensorErrors, hand_rotation, simulate_imu
from rig.orientation import (
    OrientationSettings,
    decompose,
    neutral_orientation,
    orientation_wrist_motion,
)
from rig.recording_input import recording_motion
from rig.recording_quality import RecordingPolicy
from rig.run import run_scenario
from rig.scenario import RecordingSpec, parse_scenario
from rig.signals import AXES, TremorSettings, WristMotion, synthetic_tremor

PARADIGMA = DATA_DIR / "paradigma_ppp" / "ppp_wrist_imu_300-360s.csv"
PDKIT = DATA_DIR / "pdkit_cloudupdrs" / "subject2458_rest_left_hand.csv"
BUNDLED = [
    ("pdkit_cloudupdrs/subject2458_rest_left_hand.csv", "pdkit"),
    ("pdkit_cloudupdrs/subject2458_rest_right_hand.csv", "pdkit"),
    ("paradigma_ppp/ppp_wrist_imu_300-360s.csv", "paradigma"),
]
RATE = 100.0


def _tremor_band(angles: np.ndarray, rate_hz: float = RATE) -> np.ndarray:
    sos = sps.butter(4, [3.0, 12.0], btype="bandpass", fs=rate_hz, output="sos")
    return sps.sosfiltfilt(sos, angles, axis=0)


def _r(a: np.ndarray, b: np.ndarray) -> float:
    middle = slice(a.size // 10, -a.size // 10)
    return float(np.corrcoef(a[middle], b[middle])[0, 1])


def _spec(path: Path, format: str, **keys) -> RecordingSpec:
    return RecordingSpec(path=path, format=format, **keys)


# --------------------------------------------------------------------------- any posture


def _large_motion(duration_s: float = 20.0) -> WristMotion:
    """Forearm raised and lowered 60 deg (exfl), hand turned over 150 deg (supr), slowly,
    with a 5 Hz tremor of 1-2 deg on top."""
    t = np.arange(round(duration_s * RATE)) / RATE
    tremor = synthetic_tremor(TremorSettings(frequency_hz=5.0, duration_s=duration_s,
                                             rate_hz=RATE, amplitude_deg=[1.0, 2.0, 1.5],
                                             noise_deg=0.0), seed=3)
    raise_lower = np.radians(60.0) * 0.5 * (1 - np.cos(2 * np.pi * 0.1 * t))
    turn_over = np.radians(150.0) * 0.5 * (1 - np.cos(2 * np.pi * 0.07 * t))
    angles = np.column_stack([tremor.abad, tremor.exfl + raise_lower, tremor.supr + turn_over])
    return WristMotion.from_array(t, angles)


@pytest.fixture(scope="module")
def large() -> tuple[WristMotion, object]:
    motion = _large_motion()
    return motion, simulate_imu(motion, errors=SensorErrors.typical(), seed=1)


def _truth(motion: WristMotion, rows: slice | None = None) -> np.ndarray:
    """The true angles relative to the true neutral (same definition as the estimate)."""
    hand = Rotation.from_matrix(hand_rotation(motion.as_array()))
    return decompose(neutral_orientation(hand, rows).inv() * hand)


@pytest.mark.parametrize("filter", ["imufusion", "ahrs"])
def test_round_trip_through_large_orientations(large, filter: str) -> None:
    motion, recording = large
    estimate, report = orientation_wrist_motion(recording,
                                                settings=OrientationSettings(filter=filter))
    truth = _truth(motion)
    angles = estimate.as_array()
    assert report.largest_rotation_deg > 70  # the hand really turned
    assert np.all(np.abs(angles) < np.radians(200))  # no divergence
    assert np.degrees(np.sqrt(np.mean((angles - truth) ** 2))) < 10.0
    for i, name in enumerate(AXES):
        assert _r(_tremor_band(truth[:, i]), _tremor_band(angles[:, i])) >= 0.99, name


def test_neutral_window_is_the_calibration_posture(large) -> None:
    """The first second as calibration posture. Sensor noise but no gyro bias here: a
    bias turns the heading (no magnetometer), and relative to a neutral 10 s away from
    the hand's turns that tilts the axes (r 0.95 with 1 deg/s of bias; docs/recordings.md)."""
    motion, _ = large
    recording = simulate_imu(motion, errors=SensorErrors(acc_noise_mps2=0.02,
                                                         gyro_noise_radps=np.radians(0.2)))
    estimate, report = orientation_wrist_motion(
        recording, settings=OrientationSettings(neutral_s=(0.0, 1.0)))
    assert report.neutral == "window"
    truth = _truth(motion, slice(0, 100))
    angles = estimate.as_array()
    # at the start the hand is at the calibration posture
    assert np.degrees(np.abs(angles[:100].mean(axis=0))).max() < 2.0
    for i in range(3):
        assert _r(_tremor_band(truth[:, i]), _tremor_band(angles[:, i])) >= 0.99


def test_accelerometer_only_reports_the_unobservable_axis(tmp_path: Path) -> None:
    motion = synthetic_tremor(TremorSettings(frequency_hz=5.0, duration_s=10.0, rate_hz=RATE,
                                             noise_deg=0.0), seed=2)
    path = write_csv(simulate_imu(motion, with_gyro=False), tmp_path / "acc.csv")
    estimate, report = recording_motion(_spec(path, "csv"), tmp_path, "s")
    assert report["orientation"]["unobservable_axis"] == "abad"  # gravity along abad
    assert estimate.abad is None
    with pytest.raises(RecordingError, match="neutral_s: an accelerometer-only recording"):
        recording_motion(_spec(path, "csv", neutral_s=(0, 1)), tmp_path, "s")


def test_per_axis_kalman_is_refused_through_large_rotations(large, tmp_path: Path) -> None:
    path = write_csv(large[1], tmp_path / "large.csv")
    with pytest.raises(RecordingError, match=r"kalman: paper .* use input.recording.kalman: "
                                             r"default"):
        recording_motion(_spec(path, "csv", kalman="paper"), tmp_path, "s")


# --------------------------------------------------------------------------- stress files


def _paradigma_table() -> tuple[list[str], np.ndarray]:
    lines = PARADIGMA.read_text().splitlines()
    header = lines[0].split(",")
    return header, np.loadtxt(lines[1:], delimiter=",")


def _write(path: Path, header: list[str], table: np.ndarray) -> Path:
    np.savetxt(path, table, delimiter=",", header=",".join(header), comments="", fmt="%.9g")
    return path


@pytest.fixture(scope="module")
def paradigma_reference() -> WristMotion:
    """The bundled recording as it is, 0-20 s, its tremor band."""
    motion, _ = recording_motion(_spec(PARADIGMA, "paradigma", window_s=(0, 20)),
                                 DATA_DIR, "s")
    return motion


def _compare_tremor(reference: WristMotion, motion: WristMotion) -> None:
    n = min(reference.n_samples, motion.n_samples)
    for name in reference.available_axes:
        a, b = reference.axis(name)[:n], motion.axis(name)[:n]
        assert _r(_tremor_band(a), _tremor_band(b)) >= 0.99, name


@pytest.mark.parametrize("missing", [5, 10])
def test_dropped_samples(tmp_path: Path, paradigma_reference, missing: int) -> None:
    header, table = _paradigma_table()
    table = table[:2000]
    dropped = np.delete(table, np.s_[800:800 + missing], axis=0)
    path = _write(tmp_path / "dropped.csv", header, dropped)
    gap_s = (missing + 1) / RATE
    with pytest.raises(RecordingError, match=rf"gap of {gap_s:.4g} s at t = 8.0\d* s.*"
                                             r"max_gap_s: .* or more"):
        recording_motion(_spec(path, "paradigma"), tmp_path, "s")
    with pytest.raises(RecordingError, match=r"gaps: refuse; set input.recording.gaps: "
                                             r"interpolate"):
        recording_motion(_spec(path, "paradigma", gaps="refuse"), tmp_path, "s")
    bridged, report = recording_motion(_spec(path, "paradigma", max_gap_s=0.12), tmp_path, "s")
    (gap,) = report["gaps"]
    assert gap["missing_samples"] == missing and gap["t_s"] == pytest.approx(8.0, abs=0.01)
    _compare_tremor(paradigma_reference, bridged)
    longest, report = recording_motion(_spec(path, "paradigma", gaps="longest"), tmp_path, "s")
    assert report["stretch_s"][0] == pytest.approx(8.0 + (missing + 1) / RATE, abs=0.01)
    assert longest.duration == pytest.approx(20.0 - 8.0 - missing / RATE, abs=0.02)


def test_single_sample_spikes(tmp_path: Path, paradigma_reference) -> None:
    header, table = _paradigma_table()
    table = table[:2000].copy()
    table[500, header.index("acc_y_g")] += 3.0  # a knock: 3 g for one sample
    table[1200, header.index("gyr_x_degps")] += 400.0  # 400 deg/s for one sample
    path = _write(tmp_path / "spikes.csv", header, table)
    with pytest.raises(RecordingError, match=r"glitch at row 502 \(t = 5.0\d* s\): acc_y_g "
                                             r".* spike \(2 glitch samples .*glitches: remove"):
        recording_motion(_spec(path, "paradigma"), tmp_path, "s")
    cleaned, report = recording_motion(_spec(path, "paradigma", glitches="remove"), tmp_path,
                                       "s")
    assert [(g["row"], g["column"]) for g in report["glitches"]] == [
        (502, "acc_y_g"), (1202, "gyr_x_degps")]
    assert report["gaps"] == []  # a removed glitch is listed once, as a glitch
    _compare_tremor(paradigma_reference, cleaned)


def test_beyond_the_sensor_range(tmp_path: Path) -> None:
    header, table = _paradigma_table()
    table = table[:1000].copy()
    table[300:302, header.index("acc_z_g")] = 20.0  # past a 16 g full scale
    path = _write(tmp_path / "range.csv", header, table)
    _, report = recording_motion(_spec(path, "paradigma", glitches="remove"), tmp_path, "s")
    rules = {(g["row"], g["rule"]) for g in report["glitches"]}
    assert rules == {(302, "beyond the sensor's range"), (303, "beyond the sensor's range")}


@pytest.mark.parametrize(
    ("column", "factor", "keys", "match"),
    [
        ("acc", STANDARD_GRAVITY, {"acc": "m/s^2"},
         r"are the values really in g\? the values look like m/s\^2: set input.recording.units: "
         r"\{acc: m/s\^2\}"),
        ("gyr", math.pi / 180.0, {"gyro": "rad/s"},
         r"the values look like rad/s; set input.recording.units: \{gyro: rad/s\}"),
    ],
)
def test_swapped_units(tmp_path: Path, paradigma_reference, column, factor, keys,
                       match) -> None:
    header, table = _paradigma_table()
    table = table[:2000].copy()
    columns = [i for i, name in enumerate(header) if name.startswith(column)]
    table[:, columns] *= factor
    path = _write(tmp_path / "units.csv", header, table)
    with pytest.raises(RecordingError, match=match):
        recording_motion(_spec(path, "paradigma"), tmp_path, "s")
    fixed, report = recording_motion(_spec(path, "paradigma", units=keys), tmp_path, "s")
    assert report["units"][f"{next(iter(keys))}_stated"] is True
    _compare_tremor(paradigma_reference, fixed)


def test_timestamp_problems_get_one_line(tmp_path: Path) -> None:
    lines = PDKIT.read_text().splitlines()
    cases = {
        "overflow": (lambda rows: [*rows[:5], "9223372036854775808" + rows[5][
            rows[5].index(","):], *rows[6:]], r"timestamp_ns at row 6 is 9223372036854775808, "
                                                 r"beyond the largest 64-bit timestamp"),
        "nan": (lambda rows: [*rows[:7], rows[7].split(",")[0] + ",nan,1,1,3", *rows[8:]],
                r"NaN in column acc_x, row 8"),
        "duplicate": (lambda rows: [*rows[:9], rows[8], *rows[10:]],
                      r"duplicate timestamp at row 10"),
        "backwards": (lambda rows: [*rows[:9], rows[7], *rows[10:]],
                      r"time does not increase at row 10"),
    }
    for name, (change, match) in cases.items():
        path = tmp_path / f"{name}.csv"
        path.write_text("\n".join(change(lines)) + "\n")
        with pytest.raises(RecordingError, match=match) as caught:
            load_recording_with_report(path, "pdkit", RecordingPolicy())
        assert "\n" not in str(caught.value) and str(caught.value).startswith(str(path))


def test_window_reads_only_the_window() -> None:
    recording, report = load_recording_with_report(PARADIGMA, "paradigma",
                                                   RecordingPolicy(window_s=(10.0, 14.0)))
    whole, _ = load_recording_with_report(PARADIGMA, "paradigma", RecordingPolicy())
    assert report["window_s"] == [10.0, 14.0]
    assert recording.duration == pytest.approx(4.0, abs=0.011)
    raw_t = np.loadtxt(PARADIGMA, delimiter=",", skiprows=1, usecols=0)
    raw_t = raw_t - raw_t[0]
    start = raw_t[np.searchsorted(raw_t, 10.0)]
    for i in range(3):  # the same samples, on the window's own grid
        expected = np.interp(start + recording.t, whole.t, whole.acc[:, i])
        np.testing.assert_allclose(recording.acc[:, i], expected, atol=0.05 * 9.81)


# --------------------------------------------------------------------------- free living


@pytest.fixture(scope="module")
def free_living(tmp_path_factory) -> tuple[Path, WristMotion]:
    """A free-living slice with large voluntary motion: the bundled ParaDigMa motion (10 s)
    with the forearm raised 60 deg and the hand turned over 150 deg on top, through the
    IMU forward model."""
    base, _ = recording_motion(_spec(PARADIGMA, "paradigma", window_s=(0, 10)), DATA_DIR, "s")
    big = _large_motion(base.duration)
    tremor = synthetic_tremor(TremorSettings(frequency_hz=5.5, duration_s=base.duration,
                                             rate_hz=RATE, amplitude_deg=0.5, noise_deg=0.0,
                                             voluntary_deg=0.0), seed=5)
    n = min(base.n_samples, big.n_samples, tremor.n_samples)
    angles = base.as_array()[:n] + tremor.as_array()[:n]
    angles[:, 1] += (big.exfl - _tremor_only(big, "exfl"))[:n]
    angles[:, 2] += (big.supr - _tremor_only(big, "supr"))[:n]
    motion = WristMotion.from_array(base.t[:n], angles)
    recording = simulate_imu(motion, errors=SensorErrors.typical(), seed=4)
    path = write_csv(recording, tmp_path_factory.mktemp("free") / "free_living.csv")
    return path, motion


def _tremor_only(motion: WristMotion, name: str) -> np.ndarray:
    return _tremor_band(motion.axis(name))


def test_free_living_tremor_band_is_recovered(free_living) -> None:
    path, motion = free_living
    estimate, report = recording_motion(_spec(path, "csv", motion="tremor"), path.parent, "s")
    assert report["orientation"]["largest_rotation_from_neutral_deg"] > 70
    truth = _truth(motion)
    for i, name in enumerate(AXES):
        assert _r(_tremor_band(truth[:, i]), estimate.axis(name)) >= 0.99, name


def _scenario(path: Path, **recording) -> object:
    return parse_scenario({
        "name": "free", "duration_s": 2.6,
        "input": {"recording": {"path": str(path), "format": "csv", **recording}},
        "outputs": {"rerun": "off", "figures": False},
    })


def test_free_living_full_motion_names_the_keys_and_tremor_replays(free_living,
                                                                  tmp_path: Path) -> None:
    path, _ = free_living
    with pytest.raises(KinematicsError, match=r"out of reach.*replay.on_unreachable: clip .* "
                                              r"crop .* input.recording.motion: tremor"):
        run_scenario(_scenario(path), path.parent, tmp_path / "full", rerun="off")
    assert not (tmp_path / "full").exists()
    summary = run_scenario(_scenario(path, motion="tremor"), path.parent, tmp_path / "t",
                           rerun="off")
    assert summary["input"]["recording"]["motion"] == "tremor"
    for entry in summary["runs"]["unsuppressed"]["axes"].values():
        assert entry["pearson_r"] >= 0.99


def test_crop_replays_the_longest_reachable_stretch(tmp_path: Path) -> None:
    t = np.arange(1200) / RATE
    exfl = np.radians(2.0) * np.sin(2 * np.pi * 5 * t)
    exfl[(t > 3.0) & (t < 3.5)] += np.radians(60.0)  # out of reach for half a second
    from rig.geometry import PlatformGeometry
    from rig.replay import ReplaySettings, replay_command

    motion = WristMotion(t=t, abad=np.zeros_like(t), exfl=exfl, supr=np.zeros_like(t))
    command = replay_command(PlatformGeometry(), motion, 1000.0,
                             ReplaySettings(on_unreachable="crop"))
    assert command.crop_s == pytest.approx((3.5, 12.0), abs=0.011)
    assert command.unreachable_to_dict("crop")["crop_s"] == list(command.crop_s)
    with pytest.raises(KinematicsError, match=r"crop: the longest reachable stretch is .* s, "
                                              r"shorter than"):
        replay_command(PlatformGeometry(), motion, 1000.0,
                       ReplaySettings(on_unreachable="crop", settle_s=8.0))


# --------------------------------------------------------------------------- bundled ones


def _bundled_run(tmp_path: Path, relative: str, format: str, transforms: list,
                 duration_s: float = 2.6, rig: dict | None = None, **recording) -> dict:
    scenario = parse_scenario({
        "name": "bundled", "duration_s": duration_s,
        "input": {"recording": {"path": relative, "format": format, **recording},
                  "transforms": transforms},
        "outputs": {"rerun": "off", "figures": False},
        **({"rig": rig} if rig else {}),
    })
    return run_scenario(scenario, DATA_DIR, tmp_path / "out", rerun="off")


@pytest.mark.parametrize(("relative", "format"), BUNDLED, ids=[b[0].split("/")[1] for b in
                                                               BUNDLED])
def test_every_bundled_recording_replays_its_tremor_band(tmp_path, relative, format) -> None:
    summary = _bundled_run(tmp_path, relative, format, [], motion="tremor")
    assert summary["input"]["recording"]["motion"] == "tremor"
    axes = summary["runs"]["unsuppressed"]["axes"]
    assert all(entry is None or entry["pearson_r"] > 0 for entry in axes.values())


@pytest.mark.parametrize("rating", [1, 2, 3, 4])
@pytest.mark.parametrize(("relative", "format"), BUNDLED, ids=[b[0].split("/")[1] for b in
                                                               BUNDLED])
def test_every_bundled_recording_replays_at_severity(tmp_path, relative, format,
                                                     rating) -> None:
    """On the paper rig, but the phone recordings at 4 on a rig with 36 mm horns (below)."""
    rig = {"geometry": {"horn_length_mm": 36.0}} if (rating, format) == (4, "pdkit") else None
    summary = _bundled_run(tmp_path, relative, format, [{"severity_updrs": rating}], rig=rig)
    (entry,) = summary["input"]["transforms"]
    assert entry["severity"]["category"] == rating
    for axis in summary["runs"]["unsuppressed"]["axes"].values():
        assert axis is None or axis["pearson_r"] >= 0.99


def test_the_largest_severity_4_burst_needs_longer_horns(tmp_path) -> None:
    """The left-hand phone recording at severity 4: its largest burst (29 deg, at 1.58 s,
    with the posture under it) is beyond the paper rig's 24 mm horns, and the run stops
    naming the time and the leg; on a rig with 36 mm horns it replays."""
    relative, format = BUNDLED[0]
    with pytest.raises(KinematicsError, match=r"t = 1\.5\d+ s: wrist pose out of reach"):
        _bundled_run(tmp_path, relative, format, [{"severity_updrs": 4}])
    summary = _bundled_run(tmp_path, relative, format, [{"severity_updrs": 4}],
                           rig={"geometry": {"horn_length_mm": 36.0}})
    (entry,) = summary["input"]["transforms"]
    assert entry["tremor_peak_deg"] == pytest.approx(
        entry["severity"]["wrist_peak_to_peak_deg"] / 2)
    for axis in summary["runs"]["unsuppressed"]["axes"].values():
        assert axis is None or axis["pearson_r"] >= 0.99


def test_the_documented_example_runs(tmp_path) -> None:
    """docs/recordings.md's example file and scenario, as written there."""
    import re

    import yaml

    docs = Path(__file__).resolve().parent.parent / "docs"
    text = (docs / "recordings.md").read_text()
    document = yaml.safe_load(re.search(r"```yaml\n(.*?)```", text, re.S).group(1))
    summary = run_scenario(parse_scenario(document), docs, tmp_path / "out", rerun="off")
    (entry,) = summary["input"]["transforms"]
    assert entry["severity"]["category_name"] == "mild"
    assert summary["input"]["recording"]["motion"] == "tremor"
    for axis in summary["runs"]["unsuppressed"]["axes"].values():
        assert axis["pearson_r"] >= 0.99


def test_a_unit_a_key_does_not_take_names_the_key(tmp_path) -> None:
    with pytest.raises(RecordingError, match=r"s: input.recording.units: acc: 'deg/s' is not a "
                                             r"unit this key takes"):
        recording_motion(_spec(PARADIGMA, "paradigma", units={"acc": "deg/s"}), DATA_DIR, "s")
