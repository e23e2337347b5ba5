"""Clinical severity (rig.severity) and the tremor-band transforms (rig.transforms).

References: the MDS-UPDRS category edges as the scale writes them (1, 3, 10 cm), the
fingertip's excursion computed from the hand's rotation matrices (rig.imu_model, paper
eq. 1), and sinusoid amplitudes fitted by least squares (independent of the filters).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rig import transforms
from rig.errors import ScenarioError
from rig.imu_model import hand_rotation
from rig.severity import DEFAULT_HAND_LENGTH_M, rating_amplitude
from rig.signals import AXES, WristMotion

RATE = 100.0
TREMOR_HZ = 5.0
VOLUNTARY_HZ = 0.3


def _motion(tremor_deg: dict[str, float], voluntary_deg: float = 0.0,
            duration_s: float = 20.0) -> WristMotion:
    """A 5 Hz tremor of the given peak amplitude per axis (0 -> still) plus a 0.3 Hz
    voluntary movement on every axis."""
    t = np.arange(round(duration_s * RATE)) / RATE
    columns = {}
    for index, name in enumerate(AXES):
        phase = 0.5 * np.pi * index  # the samples hit the peaks of a 5 Hz sine
        columns[name] = np.radians(
            tremor_deg.get(name, 0.0) * np.sin(2 * np.pi * TREMOR_HZ * t + phase)
            + voluntary_deg * np.sin(2 * np.pi * VOLUNTARY_HZ * t + phase)
        )
    return WristMotion(t=t, **columns)


def _fit(t: np.ndarray, angles: np.ndarray, frequency_hz: float) -> float:
    """Least-squares amplitude of the sinusoid at ``frequency_hz``, fitted together with
    the tremor and voluntary lines and a constant on the middle of the signal (away from
    the edges the transforms fade over)."""
    middle = slice(t.size // 5, -t.size // 5)
    frequencies = [frequency_hz, *({TREMOR_HZ, VOLUNTARY_HZ} - {frequency_hz})]
    w = 2 * np.pi * np.outer(t[middle], frequencies)
    design = np.column_stack([np.sin(w), np.cos(w), np.ones(w.shape[0])])
    coefficients, *_ = np.linalg.lstsq(design, angles[middle], rcond=None)
    return float(np.hypot(coefficients[0], coefficients[len(frequencies)]))


def _largest_rotation(t: np.ndarray, out: WristMotion, frequency_hz: float) -> float:
    """Semi-major axis of the ellipse the fitted sinusoid at ``frequency_hz`` traces in
    the rotation vector's space: the largest rotation it reaches (SVD of the per-axis sine
    and cosine coefficients, fitted as `_fit` does)."""
    middle = slice(t.size // 5, -t.size // 5)
    frequencies = [frequency_hz, *({TREMOR_HZ, VOLUNTARY_HZ} - {frequency_hz})]
    w = 2 * np.pi * np.outer(t[middle], frequencies)
    design = np.column_stack([np.sin(w), np.cos(w), np.ones(w.shape[0])])
    columns = np.column_stack([out.axis(name)[middle] for name in AXES])
    coefficients, *_ = np.linalg.lstsq(design, columns, rcond=None)
    ellipse = coefficients[[0, len(frequencies)], :]  # 2 x 3: sine and cosine parts
    return float(np.linalg.svd(ellipse, compute_uv=False)[0])


def test_category_edges_are_the_scale_text() -> None:
    """MDS-UPDRS 3.15 / 3.17: slight < 1 cm <= mild < 3 cm <= moderate < 10 cm <= severe."""
    for rating, edge_cm in ((1.5, 1.0), (2.5, 3.0), (3.5, 10.0)):
        assert 100 * rating_amplitude(rating).excursion_m == pytest.approx(edge_cm)
        assert 100 * rating_amplitude(rating - 1e-9).excursion_m == pytest.approx(edge_cm)
    names = [rating_amplitude(n).category_name for n in range(5)]
    assert names == ["normal", "slight", "mild", "moderate", "severe"]
    excursions_cm = [100 * rating_amplitude(n).excursion_m for n in (1, 2, 3, 4)]
    assert 0 < excursions_cm[0] < 1 <= excursions_cm[1] < 3 <= excursions_cm[2] < 10
    assert excursions_cm[3] >= 10
    assert rating_amplitude(0).sinusoid_rms_rad == 0.0


def test_integer_rating_is_the_geometric_centre_of_its_category() -> None:
    """Elble's log relation: the midpoint in rating is the midpoint in log amplitude."""
    assert rating_amplitude(2).excursion_m == pytest.approx(math.sqrt(0.01 * 0.03))
    assert rating_amplitude(3).excursion_m == pytest.approx(math.sqrt(0.03 * 0.10))


@given(st.floats(0.5, 4.49), st.floats(0.5, 4.49))
def test_amplitude_grows_with_the_rating(first: float, second: float) -> None:
    low, high = sorted((first, second))
    assert rating_amplitude(low).excursion_m <= rating_amplitude(high).excursion_m
    # a quarter point always multiplies the amplitude by 10^(1/8) to 3^(1/4)-ish: log-linear
    if high - low > 1e-6:
        ratio = rating_amplitude(high).excursion_m / rating_amplitude(low).excursion_m
        decades = math.log10(ratio) / (high - low)
        assert 0.45 <= decades <= 0.53


@pytest.mark.parametrize("rating", [1, 2, 3, 4, 2.3])
@pytest.mark.parametrize("hand_length_mm", [150.0, 1e3 * DEFAULT_HAND_LENGTH_M])
def test_fingertip_excursion_matches_the_rating(rating: float, hand_length_mm: float) -> None:
    """Rotate a hand of the given length by the transformed motion (paper eq. 1) and
    measure the fingertip's peak-to-peak excursion: it is the rating's amplitude."""
    motion = _motion({"exfl": 0.4})
    spec = {"severity_updrs": {"rating": rating, "hand_length_mm": hand_length_mm}}
    out, reports = transforms.apply_transforms_with_report(motion, [spec])
    middle = slice(out.n_samples // 5, -out.n_samples // 5)
    rotation = hand_rotation(out.as_array()[middle])
    tips = rotation @ np.array([0.0, 0.0, 1e-3 * hand_length_mm])  # hand along supr (z)
    reach = tips[:, [0, 2]]
    excursion = float(np.max(np.linalg.norm(reach - reach[np.argmin(out.exfl[middle])],
                                            axis=1)))
    expected = rating_amplitude(rating, 1e-3 * hand_length_mm)
    assert excursion == pytest.approx(expected.excursion_m, rel=2e-3)
    severity = reports[0]["severity"]
    assert severity["hand_length_mm"] == pytest.approx(hand_length_mm)
    assert severity["category"] == math.floor(rating + 0.5)
    assert severity["excursion_peak_to_peak_cm"] == pytest.approx(100 * expected.excursion_m)


def test_severity_leaves_the_voluntary_motion_alone() -> None:
    motion = _motion({"abad": 0.2, "exfl": 0.5, "supr": 0.3}, voluntary_deg=15.0)
    out = transforms.apply_transforms(motion, [{"severity_updrs": 3}])
    tremor_rms = []
    for name in AXES:
        before, after = motion.axis(name), out.axis(name)
        assert _fit(out.t, after, VOLUNTARY_HZ) == pytest.approx(
            _fit(motion.t, before, VOLUNTARY_HZ), rel=1e-3)
        tremor_rms.append(_fit(out.t, after, TREMOR_HZ) / math.sqrt(2))
        # the axes keep their proportions
        assert _fit(out.t, after, TREMOR_HZ) / _fit(motion.t, before, TREMOR_HZ) == \
            pytest.approx(_fit(out.t, out.exfl, TREMOR_HZ) / _fit(motion.t, motion.exfl,
                                                                  TREMOR_HZ), rel=1e-3)
    # the scale rates the largest excursion: the tremor's ellipse reaches half of it
    assert _largest_rotation(out.t, out, TREMOR_HZ) == pytest.approx(
        rating_amplitude(3).peak_to_peak_rad / 2, rel=5e-3)
    # the axes are out of phase: the ellipse's minor axis adds to the RMS, not the peak
    assert math.hypot(*tremor_rms) > 1.05 * rating_amplitude(3).sinusoid_rms_rad


def test_severity_sets_the_largest_excursion_of_a_bursty_tremor() -> None:
    """Tremor in bursts (a 5 Hz sine under a slow Gaussian envelope, peak 1 at t = 10 s):
    the rating's excursion is the largest one, so the bursts' peak is set, and the RMS is
    the envelope's RMS times that of a sine (independent of the transform's code)."""
    t = np.arange(round(20.0 * RATE)) / RATE
    envelope = np.exp(-0.5 * ((t - 10.0) / 2.0) ** 2)
    motion = WristMotion(t=t, abad=None, exfl=np.radians(3.0) * envelope *
                         np.sin(2 * np.pi * TREMOR_HZ * t), supr=None)
    out, (report,) = transforms.apply_transforms_with_report(motion, [{"severity_updrs": 3}])
    expected = rating_amplitude(3)
    middle = (t > 1.0) & (t < 19.0)
    peak_to_peak = out.exfl[middle].max() - out.exfl[middle].min()
    assert peak_to_peak == pytest.approx(expected.peak_to_peak_rad, rel=2e-3)
    window_rms = np.sqrt(np.mean(envelope[middle] ** 2)) / math.sqrt(2)
    assert math.radians(report["tremor_rms_deg"]) == pytest.approx(
        expected.peak_to_peak_rad / 2 * window_rms, rel=2e-2)
    assert report["measure"] == "peak"


def test_tremor_amplitude_sets_the_rms_of_the_tremor_band() -> None:
    motion = _motion({"exfl": 0.3, "supr": 0.1}, voluntary_deg=5.0).replace(abad=None)
    out, reports = transforms.apply_transforms_with_report(
        motion, [{"scale": 2.0}, {"tremor_amplitude_deg": 4.0}])
    rms = math.hypot(*(_fit(out.t, out.axis(n), TREMOR_HZ) for n in ("exfl", "supr")))
    assert math.degrees(rms / math.sqrt(2)) == pytest.approx(4.0, rel=5e-3)
    assert out.abad is None
    assert _fit(out.t, out.exfl, VOLUNTARY_HZ) == pytest.approx(
        2 * _fit(motion.t, motion.exfl, VOLUNTARY_HZ), rel=1e-3)
    assert len(reports) == 1 and reports[0]['edge_taper_s'] == 1.0
    assert reports[0]["index"] == 1 and reports[0]["transform"] == "tremor_amplitude_deg"
    assert reports[0]["tremor_rms_deg"] == 4.0
    assert reports[0]["tremor_rms_before_deg"] == pytest.approx(
        math.degrees(2 * math.hypot(0.3, 0.1) * math.pi / 180 / math.sqrt(2)), rel=1e-2)


def test_severity_zero_removes_the_tremor() -> None:
    motion = _motion({"exfl": 1.0}, voluntary_deg=5.0)
    out = transforms.apply_transforms(motion, [{"severity_updrs": 0}])
    assert _fit(out.t, out.exfl, TREMOR_HZ) < 1e-2 * _fit(motion.t, motion.exfl, TREMOR_HZ)
    assert _fit(out.t, out.exfl, VOLUNTARY_HZ) == pytest.approx(
        _fit(motion.t, motion.exfl, VOLUNTARY_HZ), rel=1e-3)


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"severity_updrs": 5}, r"input.transforms\[0\].severity_updrs: rating must be"),
        ({"severity_updrs": 0.3}, r"severity_updrs: rating must be 0 or within"),
        ({"severity_updrs": "3"}, r"severity_updrs must be a number"),
        ({"severity_updrs": {"rating": 2, "hand_mm": 170}}, r"unknown key 'hand_mm'"),
        ({"severity_updrs": {"hand_length_mm": 170}}, r"rating is required"),
        ({"severity_updrs": {"rating": 2, "hand_length_mm": -1}}, r"hand length must be > 0"),
        ({"severity_updrs": {"rating": 4.4, "hand_length_mm": 50}}, r"cannot make it"),
        ({"tremor_amplitude_deg": -1}, r"tremor_amplitude_deg: RMS must be >= 0"),
        ({"tremor_amplitud_deg": 1}, r"did you mean 'tremor_amplitude_deg'"),
    ],
)
def test_bad_severity_values_get_one_line(spec: dict, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        transforms.apply_transforms(_motion({"exfl": 0.5}), [spec], where="input.transforms")


def test_a_motion_without_tremor_cannot_be_scaled_up() -> None:
    still = _motion({}, voluntary_deg=10.0)
    with pytest.raises(ScenarioError, match=r"\[0\].severity_updrs: the motion has no tremor"):
        transforms.apply_transforms(still, [{"severity_updrs": 2}])


def test_a_run_writes_the_severity_to_metrics_json(tmp_path) -> None:
    import json

    from rig.run import run_scenario
    from rig.scenario import parse_scenario

    scenario = parse_scenario({
        "name": "severity", "duration_s": 2.6,
        "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": 1, "duration_s": 10},
                  "transforms": [{"severity_updrs": {"rating": 2, "hand_length_mm": 170}}]},
        "outputs": {"rerun": "off", "figures": False},
    })
    summary = run_scenario(scenario, tmp_path, tmp_path / "out", rerun="off")
    written = json.loads((tmp_path / "out" / "metrics.json").read_text())
    (entry,) = written["input"]["transforms"]
    assert entry == summary["input"]["transforms"][0]
    assert entry["transform"] == "severity_updrs"
    assert entry["severity"]["category_name"] == "mild"
    assert entry["severity"]["hand_length_mm"] == 170
    expected = rating_amplitude(2, 0.170)
    assert entry["tremor_peak_deg"] == pytest.approx(math.degrees(expected.peak_to_peak_rad) / 2)
    assert entry["severity"]["wrist_peak_to_peak_deg"] == pytest.approx(
        math.degrees(expected.peak_to_peak_rad))
    assert written["runs"]["unsuppressed"]["axes"]["exfl"]["pearson_r"] > 0.99
