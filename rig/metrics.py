"""How well simulated wrist motion follows its reference: the paper's evaluation (sec. 2.5).

Per axis, on two uniformly sampled signals in rad (reference ``x``, simulated ``y``): the
Pearson correlation coefficient (paper eq. 25), RMS and peak error, the lag of ``y``
behind ``x`` from their cross-correlation, Welch power spectra (paper Fig. 13), the
dominant frequency, the tremor-band power and the tremor-band amplitude ratio.

Everything here is SI (rad, s, Hz). Only `AxisMetrics`, the report of one axis, carries
degrees, and its field names say so (``rms_error_deg``, ``..._deg2``).

The first `MetricSettings.settle_s` seconds of every signal are left out: the rig starts
at home and ramps into the recording, so its first second says how it was started, not
how it tracks (the dispersed dark points of paper Fig. 14).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from rig.errors import RigError
from rig.signals import AXES

__all__ = [
    "AXES",
    "DOMINANT_BAND_HZ",
    "TREMOR_BAND_HZ",
    "VOLUNTARY_BAND_HZ",
    "AxisMetrics",
    "MetricSettings",
    "MetricsError",
    "available_axes",
    "axes_to_dict",
    "band_power",
    "band_present",
    "compare_axes",
    "compare_signals",
    "dominant_frequency",
    "lag",
    "lag_from_correlation",
    "peak_error",
    "pearson_r",
    "power_spectrum",
    "rms_error",
    "sample_rate",
    "settled",
]

TREMOR_BAND_HZ: tuple[float, float] = (3.0, 12.0)
"""Band of pathological tremor: resting 3-6 Hz up to 9 Hz, postural up to 12 Hz."""

VOLUNTARY_BAND_HZ: tuple[float, float] = (0.0, 2.0)
"""Band of voluntary movement, which a suppression device should leave alone."""

DOMINANT_BAND_HZ: tuple[float, float] = (1.0, 15.0)
"""Band searched for the dominant frequency."""

_DEG = 180.0 / math.pi
_UNIFORM_RTOL = 1e-3  # of a step: times read back from a CSV are rounded
_PEAK_TIE = 1e-3


class MetricsError(RigError, ValueError):
    """Signals that cannot be compared (lengths, non-finite values, too short, flat)."""


@dataclass(frozen=True)
class MetricSettings:
    """How the metrics are computed.

    Parameters
    ----------
    settle_s : float, optional
        Time at the start of every signal left out of every metric, s (default 1.0: the rig
        ramps in from home). 0 keeps every sample.
    segment_s : float, optional
        Welch segment length, s (default 4.0, the common choice for tremor: 0.25 Hz bins).
        Segments are Hann-windowed, overlap by half and have their mean removed.
    max_lag_s : float, optional
        Half-width of the window searched for the cross-correlation peak, s (default 0.25).
    dominant_band_hz, tremor_band_hz, voluntary_band_hz : (low, high), optional
        Bands in Hz: dominant-frequency search (1-15), tremor (3-12), voluntary (0-2).
    band_floor_db : float, optional
        Band power below this fraction of the signal's total power (dB, default -30) counts
        as absent: it is then spectral leakage of lines outside the band (a pure 3.1 Hz
        line leaks -32 dB into 0-2 Hz). Ratios and reductions relative to an absent band
        are reported as None.
    """

    settle_s: float = 1.0
    segment_s: float = 4.0
    max_lag_s: float = 0.25
    dominant_band_hz: tuple[float, float] = DOMINANT_BAND_HZ
    tremor_band_hz: tuple[float, float] = TREMOR_BAND_HZ
    voluntary_band_hz: tuple[float, float] = VOLUNTARY_BAND_HZ
    band_floor_db: float = -30.0

    def __post_init__(self) -> None:
        for name in ("settle_s", "segment_s", "max_lag_s", "band_floor_db"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise MetricsError(f"metrics: {name} must be finite, got {value}")
        if self.settle_s < 0:
            raise MetricsError(f"metrics: settle_s must be >= 0, got {self.settle_s}")
        for name in ("segment_s", "max_lag_s"):
            if getattr(self, name) <= 0:
                raise MetricsError(f"metrics: {name} must be > 0, got {getattr(self, name)}")
        for name in ("dominant_band_hz", "tremor_band_hz", "voluntary_band_hz"):
            band = tuple(float(edge) for edge in getattr(self, name))
            if len(band) != 2 or not (0 <= band[0] < band[1] < math.inf):
                raise MetricsError(
                    f"metrics: {name} must be (low, high) with 0 <= low < high, got {band}"
                )
            object.__setattr__(self, name, band)

    def to_dict(self) -> dict[str, Any]:
        """The settings as JSON-ready values (bands as lists)."""
        return {key: list(value) if isinstance(value, tuple) else value
                for key, value in asdict(self).items()}


@dataclass(frozen=True)
class AxisMetrics:
    """How the simulated motion of one axis follows its reference (post-settle samples).

    Attributes
    ----------
    pearson_r
        Pearson correlation coefficient (paper eq. 25).
    rms_error_deg, peak_error_deg
        RMS and largest absolute value of ``simulated - reference``, deg; not lag-corrected.
    lag_s
        Delay of the simulated signal behind the reference, s (positive: output lags),
        searched within ``max_lag_s`` and within half the period of the reference's
        dominant frequency (the lag of a periodic signal is defined only modulo its period,
        so a wider search can land a whole period off); None when the correlation peak lies
        at the edge of that window.
    dominant_frequency_ref_hz, dominant_frequency_sim_hz
        Frequency of the largest Welch peak in the dominant band, Hz; None for a signal
        without power there.
    tremor_band_power_ref_deg2, tremor_band_power_sim_deg2
        Power in the tremor band (integrated Welch PSD), deg^2.
    tremor_band_amplitude_ratio
        ``sqrt(sim power / ref power)`` in the tremor band; None when the reference has no
        tremor (its tremor-band power is under `MetricSettings.band_floor_db`).
    samples
        Number of samples the metrics were computed on.
    """

    pearson_r: float
    rms_error_deg: float
    peak_error_deg: float
    lag_s: float | None
    dominant_frequency_ref_hz: float | None
    dominant_frequency_sim_hz: float | None
    tremor_band_power_ref_deg2: float
    tremor_band_power_sim_deg2: float
    tremor_band_amplitude_ratio: float | None
    samples: int

    def to_dict(self) -> dict[str, float | int | None]:
        """The metrics as a JSON-ready dict with unit-suffixed keys (None stays None)."""
        return asdict(self)


# --------------------------------------------------------------------------- validation


def _signal(value: Any, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim != 1:
        raise MetricsError(f"{name} must be one-dimensional, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        bad = int(np.flatnonzero(~np.isfinite(array))[0])
        raise MetricsError(f"{name} has a non-finite value at sample {bad}")
    return array


def _pair(x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
    x = _signal(x, "reference")
    y = _signal(y, "simulated")
    if x.shape != y.shape:
        raise MetricsError(
            f"reference and simulated differ in length: {x.size} and {y.size} samples"
        )
    if x.size < 2:
        raise MetricsError(f"signals need at least 2 samples, got {x.size}")
    return x, y


def _rate(rate_hz: float) -> float:
    rate_hz = float(rate_hz)
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise MetricsError(f"rate_hz must be a finite number > 0, got {rate_hz}")
    return rate_hz


def sample_rate(t: np.ndarray) -> float:
    """Sample rate of a uniform, strictly increasing time grid, Hz.

    Every step must be within 0.1 % of the mean step, so times rounded to the microsecond
    (a CSV's ``t_s`` at 1 kHz) still count as uniform.

    Raises
    ------
    MetricsError
        If ``t`` has fewer than 2 samples, is not finite, not increasing or not uniform.
    """
    t = _signal(t, "t")
    if t.size < 2:
        raise MetricsError(f"t needs at least 2 samples, got {t.size}")
    steps = np.diff(t)
    step = (t[-1] - t[0]) / (t.size - 1)
    if not step > 0 or np.any(steps <= 0):
        raise MetricsError("t must be strictly increasing")
    worst = int(np.argmax(np.abs(steps - step)))
    if abs(steps[worst] - step) > _UNIFORM_RTOL * step + 1e-12 * float(np.abs(t).max()):
        raise MetricsError(
            f"t must be uniform: step {steps[worst]:.6g} s at sample {worst + 1}, "
            f"mean step {step:.6g} s"
        )
    return float(1.0 / step)


def settled(signal: np.ndarray, rate_hz: float, settle_s: float) -> np.ndarray:
    """The signal without its first ``settle_s`` seconds (samples at t - t0 < settle_s)."""
    skip = math.ceil(round(settle_s * _rate(rate_hz), 9))
    return np.asarray(signal)[skip:]


# --------------------------------------------------------------------------- time domain


def pearson_r(x: np.ndarray, y: np.ndarray) -> float:
    """Pearson correlation coefficient of two signals.

    ``r = sum((x_i - mean x)(y_i - mean y)) / (n sigma_x sigma_y)``, with the population
    standard deviations. Paper eq. 25.

    Raises
    ------
    MetricsError
        If lengths differ, a value is not finite, or either signal is constant.
    """
    x, y = _pair(x, y)
    dx = x - x.mean()
    dy = y - y.mean()
    sigma_x = math.sqrt(float(np.mean(dx * dx)))
    sigma_y = math.sqrt(float(np.mean(dy * dy)))
    for name, sigma, values in (("reference", sigma_x, x), ("simulated", sigma_y, y)):
        if sigma <= 1e-12 * max(1.0, float(np.abs(values).max())):
            raise MetricsError(f"Pearson r is undefined: the {name} signal is constant")
    r = float(np.sum(dx * dy)) / (x.size * sigma_x * sigma_y)
    return min(1.0, max(-1.0, r))


def rms_error(x: np.ndarray, y: np.ndarray) -> float:
    """Root mean square of ``y - x``, in the unit of the signals."""
    x, y = _pair(x, y)
    return float(np.sqrt(np.mean((y - x) ** 2)))


def peak_error(x: np.ndarray, y: np.ndarray) -> float:
    """Largest absolute value of ``y - x``, in the unit of the signals."""
    x, y = _pair(x, y)
    return float(np.max(np.abs(y - x)))


def lag(x: np.ndarray, y: np.ndarray, rate_hz: float, max_lag_s: float = 0.25) -> float | None:
    """Delay of ``y`` behind ``x`` from the peak of their cross-correlation, s.

    Parameters
    ----------
    x, y : (N,) array
        Reference and output; their means are removed.
    rate_hz : float
        Sample rate, Hz.
    max_lag_s : float, optional
        The peak is searched for lags in ``[-max_lag_s, max_lag_s]`` (default 0.25 s);
        the window must be under a quarter of the signal's length.

    Returns
    -------
    float or None
        The lag, positive when ``y`` lags ``x`` (``y(t) = x(t - lag)``), refined between
        samples by a parabola through the peak and its two neighbours. None when the peak
        lies on the edge of the window (the true peak is outside it).

    Notes
    -----
    The correlation at lag k is ``sum_j w_j x_(K+j) y_(K+j+k)``: the reference without
    its first and last K = window samples, Hann-tapered (w), against the output. Every lag
    then sums the same samples, so the plain sum's triangular bias toward zero lag is
    gone, and the taper removes the ripple a finite record puts on the peak (without it,
    a 0.5 Hz tone over 20 s comes out 5 ms short). Peaks within 0.1 % of the largest
    count as equal and the one nearest zero lag wins: the lag of a periodic signal is
    defined only modulo its period.
    """
    from scipy import signal as sps

    x, y = _pair(x, y)
    rate_hz = _rate(rate_hz)
    window = math.floor(max_lag_s * rate_hz)
    if window < 1:
        raise MetricsError(
            f"max_lag_s must span at least one sample, got {max_lag_s} s at {rate_hz} Hz"
        )
    if 4 * window >= x.size:
        raise MetricsError(
            f"max_lag_s must be under a quarter of the signal's length: {max_lag_s} s, "
            f"signal {x.size / rate_hz:.3g} s"
        )
    x = x - x.mean()
    core = x[window : x.size - window] * np.hanning(x.size - 2 * window)
    correlation = sps.correlate(y - y.mean(), core, mode="valid", method="fft")
    return lag_from_correlation(correlation, window, rate_hz)


def lag_from_correlation(correlation: np.ndarray, window: int, rate_hz: float) -> float | None:
    """The lag of `lag` from its tapered cross-correlation at lags -window ... window
    (samples), s: the tied peak nearest zero lag, refined by a parabola; None on an edge."""
    maxima = np.flatnonzero(
        (correlation[1:-1] >= correlation[:-2]) & (correlation[1:-1] >= correlation[2:])
    ) + 1
    best = float(np.max(correlation))
    tied = maxima[correlation[maxima] >= best - _PEAK_TIE * abs(best)]
    if tied.size == 0:
        return None  # the largest value sits on an edge of the window
    peak = int(tied[np.argmin(np.abs(tied - window))])
    before, at, after = correlation[peak - 1 : peak + 2]
    curvature = before - 2.0 * at + after
    offset = 0.5 * (before - after) / curvature if curvature < 0 else 0.0
    return float((peak - window + offset) / rate_hz)


# --------------------------------------------------------------------------- spectra


def power_spectrum(
    signal: np.ndarray, rate_hz: float, segment_s: float = 4.0
) -> tuple[np.ndarray, np.ndarray]:
    """Welch power spectral density (paper Fig. 13).

    Hann segments of ``segment_s`` seconds, half overlap, mean removed per segment.

    Returns
    -------
    frequencies : (M,) array
        Bin frequencies, Hz, spaced ``1 / segment_s``.
    psd : (M,) array
        One-sided power spectral density, (signal unit)^2 / Hz.

    Raises
    ------
    MetricsError
        If the signal is not finite or shorter than one segment.
    """
    from scipy import signal as sps

    signal = _signal(signal, "signal")
    rate_hz = _rate(rate_hz)
    samples = round(segment_s * rate_hz)
    if samples < 8:
        raise MetricsError(f"segment_s = {segment_s} s is under 8 samples at {rate_hz} Hz")
    if signal.size < samples:
        raise MetricsError(
            f"signal is too short for one Welch segment: {signal.size / rate_hz:.3g} s, "
            f"segment_s = {segment_s} s"
        )
    frequencies, psd = sps.welch(
        signal, fs=rate_hz, window="hann", nperseg=samples, detrend="constant",
        scaling="density",
    )
    return frequencies, psd


def band_power(frequencies: np.ndarray, psd: np.ndarray, band: tuple[float, float]) -> float:
    """Power in a band: the PSD integrated over the bins whose centre lies in it.

    The sum of ``psd * bin width`` over bins with ``low <= f <= high``, so the power of
    all bins is the signal's variance (Parseval) and a sine of amplitude A well inside
    the band gives ``A^2 / 2``.

    Notes
    -----
    A Hann main lobe spans 4 bins (1 Hz with 4 s segments): a line within 2 bins of a band
    edge is only partly counted (a line exactly on the edge: 5/6 of it).
    """
    frequencies = np.asarray(frequencies, dtype=float)
    psd = np.asarray(psd, dtype=float)
    step = float(frequencies[1] - frequencies[0])
    inside = (frequencies >= band[0]) & (frequencies <= band[1])
    return float(np.sum(psd[inside]) * step)


def band_present(
    frequencies: np.ndarray, psd: np.ndarray, power: float, floor_db: float
) -> bool:
    """Whether a band's ``power`` reaches ``floor_db`` of the spectrum's total (and is > 0)."""
    total = float(np.sum(psd) * (frequencies[1] - frequencies[0]))
    return power > 0 and power >= total * 10.0 ** (floor_db / 10.0)


def dominant_frequency(
    frequencies: np.ndarray, psd: np.ndarray, band: tuple[float, float] = DOMINANT_BAND_HZ
) -> float | None:
    """Frequency of the largest spectral peak in a band, Hz.

    The largest bin in the band, refined by a parabola through the logarithm of it and its
    two neighbours when it is a local maximum of the whole spectrum (a Hann lobe is close
    to a parabola in log power). None when the band holds no power.
    """
    frequencies = np.asarray(frequencies, dtype=float)
    psd = np.asarray(psd, dtype=float)
    inside = np.flatnonzero((frequencies >= band[0]) & (frequencies <= band[1]))
    if inside.size == 0 or not np.max(psd[inside]) > 0:
        return None
    peak = int(inside[np.argmax(psd[inside])])
    found = float(frequencies[peak])
    if 0 < peak < psd.size - 1 and psd[peak - 1] > 0 and psd[peak + 1] > 0:
        before, at, after = np.log(psd[peak - 1 : peak + 2])
        curvature = before - 2.0 * at + after
        if curvature < 0 and at >= max(before, after):
            step = float(frequencies[1] - frequencies[0])
            found += 0.5 * (before - after) / curvature * step
    return found


# --------------------------------------------------------------------------- per axis


def _lag_window_s(max_lag_s: float, dominant_hz: float | None, rate_hz: float) -> float:
    """The lag search window: ``max_lag_s``, narrowed to just under half the period of the
    reference's dominant frequency, where a periodic signal's lag is unambiguous."""
    if dominant_hz is None or dominant_hz <= 0:
        return max_lag_s
    return max(min(max_lag_s, 0.5 / dominant_hz - 1.0 / rate_hz), 1.0 / rate_hz)


def compare_signals(
    reference: np.ndarray,
    simulated: np.ndarray,
    rate_hz: float,
    settings: MetricSettings | None = None,
) -> AxisMetrics:
    """All metrics of one axis, on the samples after the settle time.

    Parameters
    ----------
    reference, simulated : (N,) array
        Commanded and simulated angle of one axis, rad, on the same uniform time grid.
    rate_hz : float
        Sample rate, Hz.
    settings : MetricSettings, optional
        Defaults to ``MetricSettings()``.

    Raises
    ------
    MetricsError
        If lengths differ, a value is not finite, the settled part is shorter than one
        Welch segment, or a signal is constant.
    """
    settings = settings or MetricSettings()
    x, y = _pair(reference, simulated)
    rate_hz = _rate(rate_hz)
    x = settled(x, rate_hz, settings.settle_s)
    y = settled(y, rate_hz, settings.settle_s)
    if x.size < round(settings.segment_s * rate_hz):
        raise MetricsError(
            f"too short for one Welch segment after the settle time: {x.size / rate_hz:.3g} s "
            f"left after settle_s = {settings.settle_s} s, segment_s = {settings.segment_s} s"
        )
    frequencies, psd_x = power_spectrum(x, rate_hz, settings.segment_s)
    _, psd_y = power_spectrum(y, rate_hz, settings.segment_s)
    power_x = band_power(frequencies, psd_x, settings.tremor_band_hz)
    power_y = band_power(frequencies, psd_y, settings.tremor_band_hz)
    dominant_ref = dominant_frequency(frequencies, psd_x, settings.dominant_band_hz)
    return AxisMetrics(
        pearson_r=pearson_r(x, y),
        rms_error_deg=rms_error(x, y) * _DEG,
        peak_error_deg=peak_error(x, y) * _DEG,
        lag_s=lag(x, y, rate_hz, _lag_window_s(settings.max_lag_s, dominant_ref, rate_hz)),
        dominant_frequency_ref_hz=dominant_ref,
        dominant_frequency_sim_hz=dominant_frequency(frequencies, psd_y,
                                                     settings.dominant_band_hz),
        tremor_band_power_ref_deg2=power_x * _DEG**2,
        tremor_band_power_sim_deg2=power_y * _DEG**2,
        tremor_band_amplitude_ratio=(
            math.sqrt(power_y / power_x)
            if band_present(frequencies, psd_x, power_x, settings.band_floor_db)
            else None
        ),
        samples=int(x.size),
    )


def available_axes(
    reference: Mapping[str, np.ndarray | None],
    simulated: Mapping[str, np.ndarray | None],
    names: tuple[str, str] = ("reference", "simulated"),
) -> tuple[str, ...]:
    """The axes, in `AXES` order, whose reference is present (not missing, not None).

    Parameters
    ----------
    reference, simulated : mapping axis -> array or None
        The two sets of signals.
    names : (str, str), optional
        What to call them in error messages.

    Raises
    ------
    MetricsError
        If a key is not a wrist axis, or an axis with a reference has no simulated signal.
    """
    for name, mapping in zip(names, (reference, simulated), strict=True):
        unknown = [key for key in mapping if key not in AXES]
        if unknown:
            raise MetricsError(
                f"{name}: unknown wrist axis {unknown[0]!r} (valid: {', '.join(AXES)})"
            )
    present = tuple(axis for axis in AXES if reference.get(axis) is not None)
    for axis in present:
        if simulated.get(axis) is None:
            raise MetricsError(f"{axis}: {names[0]} is present but {names[1]} is not")
    return present


def compare_axes(
    t: np.ndarray,
    reference: Mapping[str, np.ndarray | None],
    simulated: Mapping[str, np.ndarray | None],
    settings: MetricSettings | None = None,
) -> dict[str, AxisMetrics]:
    """Metrics of every axis the reference has (paper sec. 2.5, Figs 12-15).

    Parameters
    ----------
    t : (N,) array
        Sample times, s, uniform and increasing.
    reference, simulated : mapping axis -> (N,) array or None
        Angles in rad, keys among ``"abad"``, ``"exfl"``, ``"supr"``. An axis missing or
        None in ``reference`` is unavailable: it is left out of the result, never
        reported as zeros (`axes_to_dict` writes it as None).
    settings : MetricSettings, optional
        Defaults to ``MetricSettings()``.

    Returns
    -------
    dict
        Axis name -> `AxisMetrics`, in `AXES` order.

    Raises
    ------
    MetricsError
        As `compare_signals`, the message starting with the axis name; also for a bad
        time grid or an axis with a reference but no simulated signal.
    """
    settings = settings or MetricSettings()
    rate_hz = sample_rate(t)
    result: dict[str, AxisMetrics] = {}
    for axis in available_axes(reference, simulated):
        x = np.asarray(reference[axis], dtype=float)
        y = np.asarray(simulated[axis], dtype=float)
        if x.shape != np.shape(t) or y.shape != np.shape(t):
            raise MetricsError(
                f"{axis}: reference has {x.size} samples and simulated {y.size}, "
                f"t has {np.size(t)}"
            )
        try:
            result[axis] = compare_signals(x, y, rate_hz, settings)
        except MetricsError as error:
            raise MetricsError(f"{axis}: {error}") from error
    return result


def axes_to_dict(metrics: Mapping[str, AxisMetrics]) -> dict[str, dict[str, Any] | None]:
    """Every wrist axis -> its metrics dict, or None for an unavailable axis (JSON null)."""
    return {axis: metrics[axis].to_dict() if axis in metrics else None for axis in AXES}
