"""Signal cases the mutation run found untested: validation edges and messages, the burst
envelope's ramp, the slow process's integral."""

from __future__ import annotations

import re

import numpy as np
import pytest

from rig.errors import ScenarioError
from rig.signals import TremorSettings, _burst_envelope, _slow_process, synthetic_tremor


def test_a_run_shorter_than_a_second_is_valid():
    motion = synthetic_tremor(TremorSettings(duration_s=0.5), seed=1)
    assert motion.t.size == 50


def test_no_bursts_needs_no_pause():
    settings = TremorSettings(burst_on_s=0.0, burst_off_s=0.0)
    assert np.all(_burst_envelope(np.random.default_rng(0), np.arange(100) / 100.0,
                                  settings) == 1.0)


@pytest.mark.parametrize("change", [{"amplitude_deg": (1.0, -1.0, 1.0)}, {"noise_deg": -0.1},
                                    {"burst_ramp_s": -0.2}])
def test_negative_sizes_are_named_with_their_value(change):
    name, value = next(iter(change.items()))
    with pytest.raises(ScenarioError, match=rf"synthetic tremor: {name} must be >= 0, got "
                                            + re.escape(str(value))):
        TremorSettings(**change)


@pytest.mark.parametrize("ramp_samples", [2, 3, 8])
def test_each_burst_edge_ramps_over_the_ramp_s_samples(ramp_samples):
    """A ramp of n samples (a Hann window of n points) leaves n - 1 samples strictly
    between off and on at every edge."""
    settings = TremorSettings(duration_s=60.0, burst_on_s=1.0, burst_off_s=1.0,
                              burst_ramp_s=ramp_samples / 100.0)
    envelope = _burst_envelope(np.random.default_rng(4), np.arange(6000) / 100.0, settings)
    between = (envelope > 1e-12) & (envelope < 1 - 1e-12)
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], between, [0]]).astype(int))))
    lengths = runs[::2]
    assert lengths.size > 20
    assert np.all(lengths == ramp_samples - 1), lengths


def test_slow_process_integral_starts_at_zero_and_has_the_value_as_derivative():
    t = np.arange(0.0, 20.0, 1e-3)
    value, integral = _slow_process(np.random.default_rng(7), t, cutoff_hz=0.8)
    assert integral[0] == 0.0
    np.testing.assert_allclose(np.gradient(integral, t)[1:-1], value[1:-1], atol=1e-5)

