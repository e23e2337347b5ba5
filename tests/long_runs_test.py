"""Long runs (issue 21): the segmented command, the streamed metrics, the run recorder's
segments and decimation, each against the whole-run computation it replaces."""

from __future__ import annotations

import itertools
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rerun.chunk import RrdReader

import rig.rerun_observer
import rig.run_stream
import rig.simulation
import rig.streaming_metrics
from rig import metrics
from rig.bundled import SCENARIOS_DIR
from rig.errors import KinematicsError
from rig.geometry import PlatformGeometry
from rig.replay import ReplaySettings, replay_command
from rig.rerun_recording import TIMELINE, wrist_path
from rig.run import run_scenario
from rig.scenario import parse_scenario
from rig.segmented_command import SegmentedCommand, plan_command
from rig.signals import TremorSettings, synthetic_tremor
from rig.streaming_metrics import SampleSpill, compare_spilled

GEOMETRY = PlatformGeometry()


def _motion(duration_s: float, seed: int, amplitude_deg: float = 3.0):
    return synthetic_tremor(TremorSettings.from_mapping(
        {"frequency_hz": 5.0, "amplitude_deg": [amplitude_deg] * 3,
         "duration_s": duration_s, "rate_hz": 200.0}, "test"), seed=seed)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 1000), cuts=st.lists(st.integers(1, 2999), max_size=6),
       physics_hz=st.sampled_from([1000.0, 1024.0, 700.0]))
def test_segments_of_the_command_are_the_whole_commands_rows_bit_for_bit(
        seed: int, cuts: list[int], physics_hz: float) -> None:
    motion = _motion(4.0, seed)
    replay = ReplaySettings(ramp_s=1.0, settle_s=1.5, pivot_height=0.02)
    whole = replay_command(GEOMETRY, motion, physics_hz, replay, 3.0)
    command = plan_command(GEOMETRY, motion, physics_hz, replay, 3.0)
    assert isinstance(command, SegmentedCommand)
    edges = sorted({0, command.steps, *(c % command.steps for c in cuts)})
    for a, b in itertools.pairwise(edges):
        if a == b:
            continue
        rows = command.rows(a, b)
        for found, expected in ((rows.t, whole.t), (rows.reference, whole.reference),
                                (rows.trajectory.t, whole.trajectory.t),
                                (rows.trajectory.angles, whole.trajectory.angles),
                                (rows.trajectory.rates, whole.trajectory.rates),
                                (rows.trajectory.accelerations,
                                 whole.trajectory.accelerations)):
            np.testing.assert_array_equal(found, expected[a:b])


def test_an_unreachable_pose_raises_the_whole_commands_error() -> None:
    motion = _motion(4.0, 0, amplitude_deg=40.0)
    replay = ReplaySettings()
    with pytest.raises(KinematicsError) as whole:
        replay_command(GEOMETRY, motion, 1000.0, replay, 3.0)
    with pytest.raises(KinematicsError) as segmented:
        plan_command(GEOMETRY, motion, 1000.0, replay, 3.0)
    assert str(segmented.value) == str(whole.value)


def test_clip_falls_back_to_the_whole_command() -> None:
    motion = _motion(4.0, 0, amplitude_deg=40.0)
    command = plan_command(GEOMETRY, motion, 1000.0, ReplaySettings(on_unreachable="clip"), 3.0)
    assert not isinstance(command, SegmentedCommand) and command.clipping.count > 0


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000), block=st.integers(300, 5000),
       chunk=st.integers(1, 3000), lag_samples=st.integers(0, 12),
       settle_s=st.sampled_from([0.0, 1.0, 1.5]))
def test_streamed_metrics_equal_compare_axes(seed: int, block: int, chunk: int,
                                             lag_samples: int, settle_s: float) -> None:
    rng = np.random.default_rng(seed)
    rate, n = 250.0, 6000
    t = 0.004 + np.arange(n) / rate
    frequency = rng.uniform(2.0, 11.0)
    reference = np.stack([rng.uniform(0.01, 0.1) * np.sin(2 * np.pi * frequency * t
                                                          + rng.uniform(0, 6))
                          + 0.01 * rng.standard_normal(n) + rng.uniform(-0.05, 0.05)
                          for _ in range(3)], axis=1)
    simulated = 0.9 * np.roll(reference, lag_samples, axis=0) \
        + 0.003 * rng.standard_normal((n, 3))
    segment = metrics.MetricSettings(settle_s=settle_s, segment_s=4.0)
    available = ("exfl", "supr")
    whole = metrics.compare_axes(t, {axis: reference[:, i] if axis in available else None
                                     for i, axis in enumerate(metrics.AXES)},
                                 {axis: simulated[:, i] for i, axis in enumerate(metrics.AXES)},
                                 segment)
    old = rig.streaming_metrics.BLOCK_SAMPLES
    rig.streaming_metrics.BLOCK_SAMPLES = block
    try:
        with SampleSpill() as spill:
            for a in range(0, n, chunk):
                spill.append(t[a:a + chunk], reference[a:a + chunk], simulated[a:a + chunk])
            streamed, spectra = compare_spilled(spill, rate, available, segment)
    finally:
        rig.streaming_metrics.BLOCK_SAMPLES = old
    assert list(streamed) == list(whole)
    for axis in available:
        expected, found = whole[axis].to_dict(), streamed[axis].to_dict()
        for key, value in expected.items():
            if value is None:
                assert found[key] is None, key
            else:
                assert math.isclose(found[key], value, rel_tol=1e-9, abs_tol=1e-12), key
        frequencies, psd = metrics.power_spectrum(
            metrics.settled(simulated[:, metrics.AXES.index(axis)], rate, settle_s), rate, 4.0)
        np.testing.assert_allclose(spectra[axis].simulated, psd, rtol=1e-9, atol=1e-20)
        np.testing.assert_array_equal(spectra[axis].frequencies, frequencies)


def test_the_time_figures_envelope_keeps_every_buckets_extremes(monkeypatch) -> None:
    monkeypatch.setattr(rig.run_stream, "ENVELOPE_BUCKETS", 50)
    rng = np.random.default_rng(3)
    n = 12_345
    t = np.arange(n) / 250.0
    reference, simulated = rng.standard_normal((n, 3)), rng.standard_normal((n, 3))
    with SampleSpill() as spill:
        spill.append(t, reference, simulated)
        envelope_t, envelope_reference, envelope_simulated = rig.run_stream._envelope(
            spill, ("abad", "exfl", "supr"))
    assert np.all(np.diff(envelope_t) > 0)
    bucket = math.ceil(n / 50)
    for start in range(0, n, bucket):
        inside = (envelope_t >= t[start]) & (envelope_t <= t[min(n, start + bucket) - 1])
        for kept, values in ((envelope_reference, reference), (envelope_simulated, simulated)):
            np.testing.assert_array_equal(kept[inside].max(axis=0),
                                          values[start:start + bucket].max(axis=0))
            np.testing.assert_array_equal(kept[inside].min(axis=0),
                                          values[start:start + bucket].min(axis=0))


def test_a_run_simulates_in_bounded_segments_and_decimates_its_recording(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Segments of 2 s; the recording decimated as a long run's (over 5 s here)."""
    monkeypatch.setattr(rig.run_stream, "SEGMENT_S", 2.0)
    monkeypatch.setattr(rig.rerun_observer, "FULL_RATE_S", 5.0)
    monkeypatch.setattr(rig.run_stream, "FIGURE_SAMPLES", 500)
    simulated_rows: list[int] = []
    simulate = rig.simulation.simulate

    def counting(world, drive, trajectory, **options):
        simulated_rows.append(trajectory.t.size)
        return simulate(world, drive, trajectory, **options)

    monkeypatch.setattr(rig.simulation, "simulate", counting)
    scenario = parse_scenario({
        "name": "segments", "seed": 4, "duration_s": 9.0,
        "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": [2, 4, 3],
                                "duration_s": 9, "rate_hz": 200}},
        "outputs": {"rerun": "save", "figures": True}})
    out = tmp_path / "out"
    summary = run_scenario(scenario, SCENARIOS_DIR, out)
    assert simulated_rows == [2000, 2000, 2000, 2000, 1000]
    table = np.genfromtxt(out / "unsuppressed" / "trajectory.csv", delimiter=",", names=True)
    assert table.size == 9 * 250
    assert summary["runs"]["unsuppressed"]["axes"]["exfl"]["pearson_r"] > 0.99
    for name in ("unsuppressed_time", "unsuppressed_spectra", "unsuppressed_scatter"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 10_000
    batches: dict[str, list[pa.RecordBatch]] = defaultdict(list)
    for chunk in RrdReader(out / "recording.rrd").stream().to_chunks():
        batches[chunk.entity_path].append(chunk.to_record_batch())
    times = [time for batch in batches[wrist_path("unsuppressed", "exfl")]
             if "Scalars:scalars" in batch.schema.names
             for time in batch.column(TIMELINE).cast(pa.int64()).to_numpy() * 1e-9]
    # every fifth output sample (250 Hz -> 50 Hz), the values of trajectory.csv there
    np.testing.assert_allclose(np.sort(times), table["t_s"][::5], atol=1e-6)
