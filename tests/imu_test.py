"""Tests of rig.imu: loaders, plausibility checks, resampling, axis mapping."""

from __future__ import annotations

import numpy as np
import pytest

from rig.bundled import DATA_DIR
from rig.errors import RecordingError, ScenarioError
from rig.imu import (
    STANDARD_GRAVITY,
    AxisMapping,
    ImuRecording,
    default_axis_mapping,
    load_recording,
    write_csv,
)

DATA = DATA_DIR
BUNDLED = [
    (DATA / "pdkit_cloudupdrs" / "subject2458_rest_left_hand.csv", "pdkit"),
    (DATA / "pdkit_cloudupdrs" / "subject2458_rest_right_hand.csv", "pdkit"),
    (DATA / "paradigma_ppp" / "ppp_wrist_imu_300-360s.csv", "paradigma"),
]


@pytest.mark.parametrize(("path", "format"), BUNDLED, ids=lambda v: getattr(v, "name", v))
def test_bundled_recordings_load(path, format):
    recording = load_recording(path, format)
    assert recording.format == format and recording.source == str(path)
    assert recording.rate_hz == pytest.approx(100.0, rel=1e-3)
    assert recording.duration == pytest.approx(32.0 if format == "pdkit" else 60.0, abs=0.1)
    np.testing.assert_allclose(recording.t, np.arange(recording.n_samples) / recording.rate_hz)
    gravity = np.linalg.norm(recording.acc, axis=1).mean()
    assert gravity == pytest.approx(STANDARD_GRAVITY, rel=0.1)
    assert (recording.gyro is None) == (format == "pdkit")
    if recording.gyro is not None:
        assert np.abs(recording.gyro).max() < 5.0  # rad/s: a resting wrist


def test_every_bundled_folder_has_licence_and_readme():
    assert (DATA / "README.md").is_file()
    for folder in ("pdkit_cloudupdrs", "paradigma_ppp"):
        assert (DATA / folder / "LICENSE").is_file()
    assert (DATA / "paradigma_ppp" / "source_meta.json").is_file()


def _csv_lines(t, acc, gyro=None, header=None):
    names = header or ["t_s", "acc_x_mps2", "acc_y_mps2", "acc_z_mps2"]
    if gyro is not None and header is None:
        names += ["gyr_x_radps", "gyr_y_radps", "gyr_z_radps"]
    columns = [t[:, None], acc] + ([gyro] if gyro is not None else [])
    rows = np.hstack(columns)
    return "\n".join([",".join(names)] + [",".join(f"{v:.9g}" for v in row) for row in rows])


def _resting(n=400, rate=100.0):
    t = np.arange(n) / rate
    acc = np.tile([0.0, 0.0, STANDARD_GRAVITY], (n, 1))
    acc[:, 0] = 0.3 * np.sin(2 * np.pi * 5 * t)
    gyro = np.column_stack([0.2 * np.cos(2 * np.pi * 5 * t), np.zeros(n), np.zeros(n)])
    return t, acc, gyro


def test_csv_round_trip(tmp_path):
    t, acc, gyro = _resting()
    recording = ImuRecording(t=t, acc=acc, gyro=gyro, rate_hz=100.0, source="x", format="csv")
    path = write_csv(recording, tmp_path / "rec.csv")
    loaded = load_recording(path, "csv")
    np.testing.assert_allclose(loaded.acc, acc, atol=1e-7)
    np.testing.assert_allclose(loaded.gyro, gyro, atol=1e-8)
    assert loaded.rate_hz == pytest.approx(100.0)
    no_gyro = ImuRecording(t=t, acc=acc, gyro=None, rate_hz=100.0, source="x", format="csv")
    assert load_recording(write_csv(no_gyro, tmp_path / "acc.csv"), "csv").gyro is None


def test_jittered_timestamps_are_resampled_linearly(tmp_path):
    rng = np.random.default_rng(0)
    n = 500
    stamps = 1.0e9 * (np.arange(n) * 0.01 + rng.uniform(-0.003, 0.003, n))
    stamps[0] = 0.0
    stamps = 7_000_000_000_000 + stamps.astype(np.int64)  # arbitrary clock origin
    seconds = (stamps - stamps[0]) * 1e-9
    acc = np.column_stack([0.1 + 0.2 * seconds, -0.3 * seconds, 9.8 + 0 * seconds])
    lines = [f"{s},{a[0]:.9g},{a[1]:.9g},{a[2]:.9g},3" for s, a in zip(stamps, acc, strict=True)]
    path = tmp_path / "jitter.csv"
    path.write_text("\n".join(lines))
    recording = load_recording(path, "pdkit")
    np.testing.assert_allclose(np.diff(recording.t), 1.0 / recording.rate_hz)
    assert recording.rate_hz == pytest.approx(100.0, rel=0.05)  # median of jittered periods
    # a linear function of time is reproduced exactly by linear interpolation
    np.testing.assert_allclose(recording.acc[:, 0], 0.1 + 0.2 * recording.t, atol=1e-6)
    np.testing.assert_allclose(recording.acc[:, 1], -0.3 * recording.t, atol=1e-6)


def _good_rows(n=300):
    t, acc, gyro = _resting(n)
    return t, acc, gyro


def _paradigma(t, acc_g, gyro_dps, header=None):
    names = header or ["t_s", "acc_x_g", "acc_y_g", "acc_z_g",
                       "gyr_x_degps", "gyr_y_degps", "gyr_z_degps"]
    rows = np.hstack([t[:, None], acc_g, gyro_dps])
    return "\n".join([",".join(names)] + [",".join(f"{v:.6f}" for v in r) for r in rows])


def _pdkit(t, acc, scale_ns=1e9, constant=3):
    return "\n".join(
        f"{int(1e15 + s * scale_ns)},{a[0]:.7g},{a[1]:.7g},{a[2]:.7g},{constant}"
        for s, a in zip(t, acc, strict=True)
    )


def _bad_files():
    t, acc, gyro = _good_rows()
    acc_g, gyro_dps = acc / STANDARD_GRAVITY, np.degrees(gyro)
    nan_acc = acc.copy()
    nan_acc[4, 0] = np.nan
    back_t = t.copy()
    back_t[10] = back_t[9]
    gap_t = np.where(t > 1.0, t + 0.5, t)
    short = slice(0, 150)  # 1.5 s
    five = _paradigma(t, acc_g, gyro_dps).splitlines()
    return [
        # (id, format, content, match)
        ("missing-column", "paradigma",
         _paradigma(t, acc_g[:, :2], gyro_dps,
                    header=["t_s", "acc_x_g", "acc_y_g", "gyr_x_degps", "gyr_y_degps",
                            "gyr_z_degps"]),
         "column acc_z_g missing"),
        ("csv-missing-column", "csv", _csv_lines(t, acc[:, :2],
                                                 header=["t_s", "acc_x_mps2", "acc_z_mps2"]),
         "column acc_y_mps2 missing"),
        ("csv-partial-gyro", "csv",
         _csv_lines(t, np.hstack([acc, gyro[:, :1]]),
                    header=["t_s", "acc_x_mps2", "acc_y_mps2", "acc_z_mps2", "gyr_x_radps"]),
         "gyroscope columns must be all three or none, found gyr_x_radps"),
        ("csv-unknown-column", "csv",
         _csv_lines(t, np.hstack([acc, gyro]),
                    header=["t_s", "acc_x_mps2", "acc_y_mps2", "acc_z_mps2", "gyr_x_degps",
                            "gyr_y_degps", "gyr_z_degps"]),
         "unknown column 'gyr_x_degps'"),
        ("nan", "csv", _csv_lines(t, nan_acc), r"NaN in column acc_x_mps2, row 6"),
        ("not-a-number", "csv", _csv_lines(t, acc).replace("\n0.05,", "\n0.05x,", 1),
         r"row 7, column t_s: '0.05x' is not a number"),
        ("duplicate-time", "csv", _csv_lines(back_t, acc),
         r"duplicate timestamp at row 12 \(the same 0.09 s as row 11"),
        ("time-not-increasing", "csv", _csv_lines(np.where(np.arange(t.size) == 10, t[8], t),
                                                  acc), "time does not increase at row 12"),
        ("too-short", "csv", _csv_lines(t[short], acc[short]),
         r"too short \(150 samples, 1.49 s\)"),
        ("gap", "csv", _csv_lines(gap_t, acc), r"gap of 0.51 s at t = 1 s"),
        ("acc-in-g-not-mps2", "csv", _csv_lines(t, acc_g), r"far from 9.81 m/s\^2: .*in m/s\^2"),
        ("acc-in-mps2-not-g", "paradigma", _paradigma(t, acc, gyro_dps), r"far from 9.81 .*in g\?"),
        ("gyro-in-degps-not-radps", "csv", _csv_lines(t, acc, 50 * gyro_dps),
         "gyroscope reaches .* rad/s, beyond any wrist sensor's range"),
        ("pdkit-in-g", "pdkit", _pdkit(t, acc_g), r"far from 9.81 .*in m/s\^2"),
        ("pdkit-four-columns", "pdkit", "1,0,0,9.8\n2,0,0,9.8", "row 1 has 4 columns, expected 5"),
        ("pdkit-microseconds-not-ns", "pdkit", _pdkit(t, acc, scale_ns=1e3),
         "sample rate .* Hz is implausible"),
        ("no-header", "csv", _csv_lines(t, acc).split("\n", 1)[1], "no header row"),
        ("ragged-row", "paradigma", "\n".join([*five[:5], five[5] + ",1", *five[6:]]),
         "row 6 has 8 columns, the header has 7"),
        ("one-row", "csv", _csv_lines(t[:1], acc[:1]), r"too short \(1 sample\)"),
        ("header-only", "paradigma", five[0], "no data rows"),
        ("empty", "csv", "", "file is empty"),
    ]


@pytest.mark.parametrize(
    ("format", "content", "match"),
    [case[1:] for case in _bad_files()],
    ids=[case[0] for case in _bad_files()],
)
def test_bad_files_give_one_clear_line(tmp_path, format, content, match):
    path = tmp_path / "x.csv"
    path.write_text(content)
    with pytest.raises(RecordingError, match=match) as caught:
        load_recording(path, format)
    message = str(caught.value)
    assert message.startswith(f"{path}: ")
    assert "\n" not in message


def test_missing_file_and_unknown_format(tmp_path):
    with pytest.raises(RecordingError, match=r"nope\.csv: file not found"):
        load_recording(tmp_path / "nope.csv", "csv")
    with pytest.raises(
        RecordingError, match=r"unknown recording format 'xsens' \(valid: csv, paradigma, pdkit\)"
    ):
        load_recording(BUNDLED[0][0], "xsens")


def test_recording_validates_itself():
    t, acc, _ = _resting()
    with pytest.raises(RecordingError, match="uniform grid"):
        ImuRecording(t=t**2, acc=acc, gyro=None, rate_hz=100.0, source="s", format="csv")
    with pytest.raises(RecordingError, match="acc must have shape"):
        ImuRecording(t=t, acc=acc[:, :2], gyro=None, rate_hz=100.0, source="s", format="csv")
    with pytest.raises(RecordingError, match="unknown format"):
        ImuRecording(t=t, acc=acc, gyro=None, rate_hz=100.0, source="s", format="xsens")


# --------------------------------------------------------------------------- axis mapping


def test_axis_mapping_from_dict_and_matrix():
    """What the matrix means (hand = M @ sensor): each wrist axis, written in the sensor
    frame as the mapping names it, is that wrist axis of the hand frame; a sensor turned
    so, spun about exfl, reads the spin on its -y axis."""
    from scipy.spatial.transform import Rotation

    mapping = AxisMapping.from_dict({"abad": "+z", "exfl": "-y", "supr": "+x"})
    np.testing.assert_array_equal(mapping.axis_vector("exfl"), [0.0, -1.0, 0.0])
    matrix = mapping.matrix()
    for index, name in enumerate(("abad", "exfl", "supr")):
        np.testing.assert_array_equal(matrix @ mapping.axis_vector(name), np.eye(3)[index])
    spin = Rotation.from_rotvec([0.0, 0.3, 0.0])  # about the hand's exfl axis
    in_sensor = Rotation.from_matrix(matrix.T) * spin * Rotation.from_matrix(matrix)
    np.testing.assert_allclose(in_sensor.as_rotvec(), [0.0, -0.3, 0.0], atol=1e-12)
    assert mapping.as_dict() == {"abad": "+z", "exfl": "-y", "supr": "+x"}


@pytest.mark.parametrize(("path", "format"), BUNDLED, ids=[p.name for p, _ in BUNDLED])
def test_default_mappings_put_the_recordings_gravity_along_abad(path, format):
    """The format's default mounting against its data: the paper's posture (forearm
    horizontal, palm to the side) has gravity along abad; the bundled recordings' mean
    specific force, turned into the hand frame, lies within 40 deg of that axis."""
    recording = load_recording(path, format)
    up = recording.acc.mean(axis=0)
    hand_up = default_axis_mapping(format).matrix() @ (up / np.linalg.norm(up))
    assert np.degrees(np.arccos(abs(hand_up[0]))) < 40.0, hand_up


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"abad": "x+", "exfl": "+y", "supr": "+z"}, "abad must be one of"),
        ({"abad": "+x", "exfl": "+x", "supr": "+z"}, "abad and exfl both use sensor axis x"),
        # the issue's own example is left-handed: no rigid mounting gives it
        ({"abad": "+x", "exfl": "-y", "supr": "+z"}, "left-handed"),
        ({"abad": "+x", "exfl": "+y", "flex": "+z"}, "unknown wrist axis 'flex'"),
        ({"abad": "+x", "exfl": "+y"}, "supr missing"),
    ],
)
def test_bad_axis_mappings(spec, match):
    with pytest.raises(ScenarioError, match=match):
        AxisMapping.from_dict(spec)


def test_default_mapping_of_unknown_format():
    with pytest.raises(RecordingError, match="valid: csv, paradigma, pdkit"):
        default_axis_mapping("xsens")
