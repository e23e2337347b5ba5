"""The metrics of `rig.metrics.compare_axes` for a run too long to hold (issue 21).

A run's output-rate reference and simulated angles go, as they are made, into a
`SampleSpill`: an anonymous temporary file (48 bytes a sample, deleted when closed), not
memory. `compare_spilled` then reads it back in blocks and computes every metric of
`rig.metrics.compare_signals` on the samples after the settle time, with the same
definitions: the means first; the Welch spectra accumulated segment by segment (Hann
segments, half overlap, each segment's mean removed, the periodograms averaged, as
`scipy.signal.welch`); Pearson r, RMS and peak error from the deviations; the lag's
tapered cross-correlation summed block by block over the reference's core. Memory is a
few blocks, whatever the run's length; the figures agree with `compare_signals` to
rounding (sums in another order: about 1e-15 relative).
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from rig import metrics
from rig.metrics import AxisMetrics, MetricsError, MetricSettings

__all__ = ["BLOCK_SAMPLES", "SampleSpill", "Spectra", "compare_spilled"]

BLOCK_SAMPLES = 1 << 16
"""Samples read back at a time."""

_COLUMNS = 6  # reference abad, exfl, supr, then simulated (after the spill's time)
_DEG = 180.0 / math.pi


class SampleSpill:
    """A run's output-rate times (s), reference and simulated angles (rad), appended chunk
    by chunk to an anonymous temporary file; ``count`` samples so far. Close it (or use
    ``with``)."""

    def __init__(self) -> None:
        self._file = tempfile.TemporaryFile(prefix="tremor-rig-samples-")  # noqa: SIM115
        self.count = 0

    width = 1 + _COLUMNS

    def append(self, t: np.ndarray, reference: np.ndarray, simulated: np.ndarray) -> None:
        rows = np.hstack([np.reshape(t, (-1, 1)), reference, simulated]).astype(
            np.float64, copy=False)
        self._file.seek(0, 2)
        self._file.write(np.ascontiguousarray(rows).tobytes())
        self.count += rows.shape[0]

    def read(self, a: int, b: int) -> np.ndarray:
        """Samples [a, b) as an (n, 7) array: t, reference abad, exfl, supr, simulated."""
        self._file.seek(a * self.width * 8)
        raw = self._file.read((b - a) * self.width * 8)
        return np.frombuffer(raw, dtype=np.float64).reshape(-1, self.width)

    def angles(self, a: int, b: int) -> np.ndarray:
        """Samples [a, b) as (n, 6): reference then simulated angles."""
        return self.read(a, b)[:, 1:]

    def blocks(self, a: int, b: int, size: int | None = None) -> Iterator[np.ndarray]:
        """The angles of samples [a, b), ``size`` (default `BLOCK_SAMPLES`) at a time."""
        size = size or BLOCK_SAMPLES
        for start in range(a, b, size):
            yield self.angles(start, min(b, start + size))

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> SampleSpill:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class Spectra:
    """Welch spectra of one axis after the settle time: bins (Hz), reference and simulated
    PSD (rad^2/Hz)."""

    frequencies: np.ndarray
    reference: np.ndarray
    simulated: np.ndarray


def _welch(spill: SampleSpill, start: int, count: int, rate_hz: float, segment_s: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD of all six columns of samples [start, start + count): (M,), (M, 6)."""
    from scipy import fft
    from scipy import signal as sps

    samples = round(segment_s * rate_hz)
    if samples < 8:
        raise MetricsError(f"segment_s = {segment_s} s is under 8 samples at {rate_hz} Hz")
    step = samples - samples // 2
    segments = (count - samples) // step + 1
    window = sps.get_window("hann", samples)
    scale = 1.0 / (rate_hz * float((window * window).sum()))
    total = np.zeros((samples // 2 + 1, _COLUMNS))
    per_block = max(1, BLOCK_SAMPLES // samples)
    for first in range(0, segments, per_block):
        last = min(segments, first + per_block)
        rows = spill.angles(start + first * step, start + (last - 1) * step + samples)
        frames = np.lib.stride_tricks.sliding_window_view(rows, samples, axis=0)[::step]
        frames = frames - frames.mean(axis=-1, keepdims=True)
        spectrum = fft.rfft(frames * window, axis=-1)
        total += np.sum((np.conjugate(spectrum) * spectrum).real * scale, axis=0).T
    psd = total / segments
    if samples % 2:
        psd[1:] *= 2.0
    else:
        psd[1:-1] *= 2.0
    return fft.rfftfreq(samples, 1.0 / rate_hz), psd


def _lag_correlation(spill: SampleSpill, start: int, count: int, axis: int, window: int,
                     means: np.ndarray) -> np.ndarray:
    """`rig.metrics.lag`'s correlation of one axis, summed over blocks of the core."""
    from scipy import signal as sps

    core_length = count - 2 * window
    correlation = np.zeros(2 * window + 1)
    for j0 in range(0, core_length, BLOCK_SAMPLES):
        j1 = min(core_length, j0 + BLOCK_SAMPLES)
        rows = spill.angles(start + j0, start + j1 + 2 * window)
        taper = 0.5 + 0.5 * np.cos(np.pi * np.arange(1 - core_length + 2 * j0,
                                                      1 - core_length + 2 * j1, 2)
                                   / (core_length - 1))
        core = (rows[window:window + j1 - j0, axis] - means[axis]) * taper
        correlation += sps.correlate(rows[:, 3 + axis] - means[3 + axis], core,
                                     mode="valid", method="fft")
    return correlation


def compare_spilled(spill: SampleSpill, rate_hz: float, available: Sequence[str],
                    settings: MetricSettings) -> tuple[dict[str, AxisMetrics],
                                                       dict[str, Spectra]]:
    """`rig.metrics.compare_axes` of the spilled samples (uniform at ``rate_hz``) for the
    ``available`` axes, and their Welch spectra (for figures and suppression).

    Raises
    ------
    MetricsError
        As `rig.metrics.compare_axes`, the message starting with the axis name.
    """
    start = math.ceil(round(settings.settle_s * rate_hz, 9))
    count = spill.count - start
    columns = [metrics.AXES.index(axis) for axis in available]
    first_axis = available[0] if available else "abad"
    if count < round(settings.segment_s * rate_hz):
        raise MetricsError(
            f"{first_axis}: too short for one Welch segment after the settle time: "
            f"{max(count, 0) / rate_hz:.3g} s left after settle_s = {settings.settle_s} s, "
            f"segment_s = {settings.segment_s} s")
    sums, largest = np.zeros(_COLUMNS), np.zeros(_COLUMNS)
    for rows in spill.blocks(start, spill.count):
        if not np.all(np.isfinite(rows)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(rows), axis=1))[0])
            raise MetricsError(f"{first_axis}: a non-finite value at sample {bad}")
        sums += rows.sum(axis=0)
        largest = np.maximum(largest, np.abs(rows).max(axis=0))
    means = sums / count
    frequencies, psd = _welch(spill, start, count, rate_hz, settings.segment_s)
    products, errors = np.zeros((3, _COLUMNS // 2)), np.zeros((2, _COLUMNS // 2))
    for rows in spill.blocks(start, spill.count):
        deviations = rows - means
        x, y = deviations[:, :3], deviations[:, 3:]
        products += [np.sum(x * x, axis=0), np.sum(y * y, axis=0), np.sum(x * y, axis=0)]
        difference = rows[:, 3:] - rows[:, :3]
        errors[0] += np.sum(difference * difference, axis=0)
        errors[1] = np.maximum(errors[1], np.abs(difference).max(axis=0))
    result: dict[str, AxisMetrics] = {}
    spectra: dict[str, Spectra] = {}
    for axis, k in zip(available, columns, strict=True):
        psd_x, psd_y = psd[:, k], psd[:, 3 + k]
        spectra[axis] = Spectra(frequencies, psd_x, psd_y)
        sigma_x = math.sqrt(float(products[0, k] / count))
        sigma_y = math.sqrt(float(products[1, k] / count))
        for name, sigma, peak in (("reference", sigma_x, largest[k]),
                                  ("simulated", sigma_y, largest[3 + k])):
            if sigma <= 1e-12 * max(1.0, float(peak)):
                raise MetricsError(f"{axis}: Pearson r is undefined: the {name} signal is "
                                   "constant")
        pearson = min(1.0, max(-1.0, float(products[2, k]) / (count * sigma_x * sigma_y)))
        power_x = metrics.band_power(frequencies, psd_x, settings.tremor_band_hz)
        power_y = metrics.band_power(frequencies, psd_y, settings.tremor_band_hz)
        dominant_ref = metrics.dominant_frequency(frequencies, psd_x, settings.dominant_band_hz)
        result[axis] = AxisMetrics(
            pearson_r=pearson,
            rms_error_deg=math.sqrt(float(errors[0, k] / count)) * _DEG,
            peak_error_deg=float(errors[1, k]) * _DEG,
            lag_s=_lag(spill, start, count, k, means, rate_hz, settings, dominant_ref, axis),
            dominant_frequency_ref_hz=dominant_ref,
            dominant_frequency_sim_hz=metrics.dominant_frequency(frequencies, psd_y,
                                                                 settings.dominant_band_hz),
            tremor_band_power_ref_deg2=power_x * _DEG**2,
            tremor_band_power_sim_deg2=power_y * _DEG**2,
            tremor_band_amplitude_ratio=(
                math.sqrt(power_y / power_x)
                if metrics.band_present(frequencies, psd_x, power_x, settings.band_floor_db)
                else None),
            samples=int(count),
        )
    return result, spectra


def _lag(spill: SampleSpill, start: int, count: int, k: int, means: np.ndarray,
         rate_hz: float, settings: MetricSettings, dominant_ref: float | None,
         axis: str) -> float | None:
    max_lag_s = metrics._lag_window_s(settings.max_lag_s, dominant_ref, rate_hz)
    window = math.floor(max_lag_s * rate_hz)
    if window < 1:
        raise MetricsError(f"{axis}: max_lag_s must span at least one sample, got "
                           f"{max_lag_s} s at {rate_hz} Hz")
    if 4 * window >= count:
        raise MetricsError(f"{axis}: max_lag_s must be under a quarter of the signal's "
                           f"length: {max_lag_s} s, signal {count / rate_hz:.3g} s")
    correlation = _lag_correlation(spill, start, count, k, window, means)
    return metrics.lag_from_correlation(correlation, window, rate_hz)
