"""Transform cases the mutation run found untested: the tremor-band taper at the ends,
tiny and empty tremor bands, a motion that does not start at t = 0, the Nyquist edge,
the default seed, and the entry each error names."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from rig.errors import ScenarioError
from rig.signals import WristMotion
from rig.transforms import (
    TREMOR_EDGE_S,
    apply_transforms,
    crop,
    frequency_shift,
    lowpass,
    scale_tremor_band,
    shift,
)


def _sine_motion(duration_s=6.0, rate_hz=100.0, amplitude=0.02, t0=0.0):
    t = t0 + np.arange(round(duration_s * rate_hz)) / rate_hz
    line = amplitude * np.sin(2 * np.pi * 5.0 * t)
    return WristMotion(t=t, abad=line, exfl=0.5 * line, supr=np.zeros_like(t))


@pytest.mark.parametrize("duration_s", [6.0, 4.5])
def test_scaling_fades_in_from_the_untouched_ends(duration_s):
    """A raised cosine from 0 at each end (4.5 s: still tapered, over 4 edges long)."""
    motion = _sine_motion(duration_s)
    scaled, report = scale_tremor_band(motion, 2.0 * np.sqrt(np.mean(motion.abad**2)
                                                             + np.mean(motion.exfl**2)))
    assert scaled.abad[0] == motion.abad[0] and scaled.abad[-1] == motion.abad[-1]
    edge = round(TREMOR_EDGE_S * motion.rate_hz)
    middle = slice(edge, -edge)
    ratio = np.dot(scaled.abad[middle], motion.abad[middle]) / np.dot(motion.abad[middle],
                                                                       motion.abad[middle])
    assert ratio == pytest.approx(2.0, rel=0.02)
    assert report["factor"] == pytest.approx(2.0, rel=0.02)


def test_a_tiny_tremor_is_scaled_and_an_absent_one_stays_absent():
    tiny = _sine_motion(amplitude=1e-4)
    scaled, _ = scale_tremor_band(tiny, np.radians(1.0))
    assert np.sqrt(np.mean(scaled.abad[100:-100] ** 2)) > 1e-2
    still = WristMotion(t=np.arange(600) / 100.0, abad=np.zeros(600), exfl=np.zeros(600),
                        supr=np.zeros(600))
    unchanged, report = scale_tremor_band(still, 0.0)
    assert np.array_equal(unchanged.abad, still.abad) and report["factor"] == 0.0


def test_the_band_reported_stops_below_the_nyquist_frequency():
    motion = _sine_motion(rate_hz=25.0)
    _, report = scale_tremor_band(motion, 0.01, band_hz=(3.0, 12.0))
    assert report["band_hz"] == [3.0, pytest.approx(0.45 * 25.0)]


def test_crop_counts_from_the_motion_start_not_from_zero():
    motion = _sine_motion(duration_s=4.0, t0=7.0)
    cropped = crop(motion, 1.0, 2.0)
    assert cropped.t.size == 100
    np.testing.assert_array_equal(cropped.abad, motion.abad[100:200])


def test_a_shift_of_exactly_the_nyquist_frequency_is_refused():
    with pytest.raises(ScenarioError, match="must be below the Nyquist frequency 50 Hz"):
        frequency_shift(_sine_motion(), 50.0)


def test_shift_is_the_cubic_spline_of_the_samples():
    motion = _sine_motion()
    t = motion.t
    expected = CubicSpline(t, motion.abad)(np.clip(t - 0.0137, t[0], t[-1]))
    np.testing.assert_allclose(shift(motion, 0.0137).abad, expected, rtol=0, atol=1e-15)


def test_too_short_for_the_filter_names_the_transform():
    short = _sine_motion(duration_s=0.05)
    with pytest.raises(ScenarioError, match=r"^lowpass: motion too short for the filter"):
        lowpass(short, 10.0)


def test_the_default_seed_is_zero():
    motion = _sine_motion()
    spec = [{"noise_deg": 0.2}]
    assert np.array_equal(apply_transforms(motion, spec).abad,
                          apply_transforms(motion, spec, seed=0).abad)


@pytest.mark.parametrize(("spec", "match"), [
    ({"bandpass_hz": [2.0, "high"]}, r"^transforms\[0\]\.bandpass_hz"),
    ({"frequency_shift_hz": "up"}, r"^transforms\[0\]\.frequency_shift_hz"),
])
def test_a_bad_value_names_its_entry(spec, match):
    with pytest.raises(ScenarioError, match=match):
        apply_transforms(_sine_motion(), [spec])


def test_downsampling_filters_with_the_8th_order_butterworth_it_names():
    """A 48 Hz line resampled from 1000 to 100 Hz: zero-phase 8th-order Butterworth at
    40 Hz, so the gain is 1 / (1 + (tan(pi f / fs) / tan(pi fc / fs))^16) (bilinear
    Butterworth magnitude, squared by the forward-backward pass): 0.049; a 9th order
    gives 0.035."""
    from rig.transforms import resample

    t = np.arange(4000) / 1000.0
    line = np.sin(2 * np.pi * 48.0 * t)
    motion = WristMotion(t=t, abad=line, exfl=line, supr=line)
    low = resample(motion, 100.0)
    inner = slice(50, -50)
    tt = low.t[inner]
    design = np.column_stack([np.sin(2 * np.pi * 48.0 * tt), np.cos(2 * np.pi * 48.0 * tt)])
    amplitude = np.hypot(*np.linalg.lstsq(design, low.abad[inner], rcond=None)[0])
    ratio = np.tan(np.pi * 48.0 / 1000.0) / np.tan(np.pi * 40.0 / 1000.0)
    assert amplitude == pytest.approx(1.0 / (1.0 + ratio**16), rel=0.05)
