"""Transforms of wrist motion: pure functions WristMotion -> WristMotion.

Each one acts on every available axis and leaves an unavailable (None) axis None. Filters
are zero-phase (scipy ``butter`` + ``sosfiltfilt``), so no transform but `shift` moves the
motion in time. `apply_transforms` runs a list of them as written in a scenario, e.g.
``[{"scale": 1.5}, {"bandpass_hz": [2, 12]}, {"noise_deg": 0.1}]``.

Two transforms act on the tremor band alone and leave the rest of the motion (the
voluntary band) exactly as it was: `scale_tremor_band` (``tremor_amplitude_deg``) and
the clinical ``severity_updrs`` (an MDS-UPDRS rating turned into an amplitude by
`rig.severity`). `apply_transforms_with_report` also returns what they did, for
metrics.json.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import numpy as np

from rig.errors import ScenarioError
from rig.metrics import TREMOR_BAND_HZ
from rig.severity import DEFAULT_HAND_LENGTH_M, rating_amplitude
from rig.signals import AXES, MAX_SAMPLES, WristMotion

__all__ = [
    "TRANSFORMS",
    "TREMOR_EDGE_S",
    "add_noise",
    "apply_transforms",
    "apply_transforms_with_report",
    "bandpass",
    "crop",
    "frequency_shift",
    "lowpass",
    "resample",
    "scale",
    "scale_tremor_band",
    "shift",
    "tremor_band",
    "tremor_peak",
    "tremor_rms",
]

TRANSFORMS: tuple[str, ...] = (
    "scale",
    "bandpass_hz",
    "lowpass_hz",
    "noise_deg",
    "resample_hz",
    "crop_s",
    "shift_s",
    "frequency_shift_hz",
    "tremor_amplitude_deg",
    "severity_updrs",
)
"""The names `apply_transforms` accepts, each the key of a one-entry mapping."""


def _map_axes(motion: WristMotion, function: Callable[[np.ndarray], np.ndarray]) -> WristMotion:
    changes = {name: function(getattr(motion, name)) for name in motion.available_axes}
    return motion.replace(**changes)


def _filtfilt(motion: WristMotion, sos: np.ndarray, name: str) -> WristMotion:
    from scipy import signal as sps

    try:
        return _map_axes(motion, lambda angles: sps.sosfiltfilt(sos, angles))
    except ValueError as error:  # input shorter than the filter's padding
        raise ScenarioError(f"{name}: motion too short for the filter ({error})") from None


def _nyquist_check(name: str, frequency_hz: float, motion: WristMotion) -> None:
    nyquist = 0.5 * motion.rate_hz
    if not 0 < frequency_hz < nyquist:
        raise ScenarioError(
            f"{name}: {frequency_hz:g} Hz must be within 0 and the Nyquist frequency "
            f"{nyquist:g} Hz"
        )


def scale(motion: WristMotion, factor: float) -> WristMotion:
    """Multiply every angle by ``factor`` (band power scales by factor^2)."""
    if not np.isfinite(factor):
        raise ScenarioError(f"scale: factor must be finite, got {factor}")
    return _map_axes(motion, lambda angles: angles * float(factor))


def bandpass(motion: WristMotion, low_hz: float, high_hz: float, order: int = 4) -> WristMotion:
    """Zero-phase Butterworth band-pass (``order`` each way, so 2 x order in effect)."""
    from scipy import signal as sps

    if not low_hz < high_hz:
        raise ScenarioError(f"bandpass: low {low_hz:g} Hz must be below high {high_hz:g} Hz")
    _nyquist_check("bandpass", low_hz, motion)
    _nyquist_check("bandpass", high_hz, motion)
    sos = sps.butter(order, [low_hz, high_hz], btype="bandpass", fs=motion.rate_hz, output="sos")
    return _filtfilt(motion, sos, "bandpass")


def lowpass(motion: WristMotion, cutoff_hz: float, order: int = 4) -> WristMotion:
    """Zero-phase Butterworth low-pass (``order`` each way)."""
    from scipy import signal as sps

    _nyquist_check("lowpass", cutoff_hz, motion)
    sos = sps.butter(order, cutoff_hz, btype="lowpass", fs=motion.rate_hz, output="sos")
    return _filtfilt(motion, sos, "lowpass")


def add_noise(
    motion: WristMotion, std_rad: float, seed: int | Sequence[int] = 0
) -> WristMotion:
    """Add white Gaussian noise of RMS ``std_rad`` to every available axis (seeded)."""
    if not std_rad >= 0:
        raise ScenarioError(f"noise: RMS must be >= 0, got {std_rad}")
    rng = np.random.default_rng(seed)
    return _map_axes(motion, lambda angles: angles + rng.normal(0.0, std_rad, angles.shape))


def resample(motion: WristMotion, rate_hz: float) -> WristMotion:
    """Resample onto ``t0 + k / rate_hz`` within the motion's time span.

    When the new rate is lower, a zero-phase 8th-order Butterworth low-pass at
    0.4 x ``rate_hz`` (0.8 of the new Nyquist frequency) removes what would alias; then a
    cubic spline through the samples is evaluated on the new grid.
    """
    from scipy import signal as sps
    from scipy.interpolate import make_interp_spline

    if not rate_hz > 0:
        raise ScenarioError(f"resample: rate must be > 0 Hz, got {rate_hz}")
    span = float(motion.t[-1] - motion.t[0])
    if not span * rate_hz < MAX_SAMPLES:
        raise ScenarioError(f"resample: {rate_hz:g} Hz over {span:g} s would give "
                            f"{span * rate_hz:.3g} samples, more than the limit of "
                            f"{MAX_SAMPLES:,}")
    count = int(np.floor(span * rate_hz + 1e-9)) + 1
    if count < 2:
        raise ScenarioError(f"resample: {rate_hz:g} Hz leaves fewer than 2 samples")
    grid = motion.t[0] + np.arange(count) / rate_hz
    source = motion
    if rate_hz < motion.rate_hz:
        sos = sps.butter(8, 0.4 * rate_hz, btype="lowpass", fs=motion.rate_hz, output="sos")
        source = _filtfilt(motion, sos, "resample")
    columns = {name: None for name in AXES}
    for name in source.available_axes:
        columns[name] = make_interp_spline(source.t, getattr(source, name), k=3)(grid)
    return WristMotion(t=grid, **columns)


def crop(motion: WristMotion, start_s: float, stop_s: float) -> WristMotion:
    """Keep the samples with start_s <= t - t0 < stop_s; the result starts at t = 0."""
    if not 0 <= start_s < stop_s:
        raise ScenarioError(f"crop: need 0 <= start < stop, got [{start_s:g}, {stop_s:g}] s")
    if stop_s > motion.duration + 0.5 * motion.dt:
        raise ScenarioError(
            f"crop: stop {stop_s:g} s is beyond the motion's {motion.duration:g} s"
        )
    elapsed = motion.t - motion.t[0]
    tolerance = 1e-9 * motion.dt
    keep = (elapsed >= start_s - tolerance) & (elapsed < stop_s - tolerance)
    if np.count_nonzero(keep) < 2:
        raise ScenarioError(f"crop: [{start_s:g}, {stop_s:g}] s keeps fewer than 2 samples")
    t = motion.t[keep]
    columns = {name: None for name in AXES}
    for name in motion.available_axes:
        columns[name] = getattr(motion, name)[keep]
    return WristMotion(t=t - t[0], **columns)


def shift(motion: WristMotion, delay_s: float) -> WristMotion:
    """Delay the motion by ``delay_s`` (negative: advance) on the same time grid.

    The new angle at t is the old one at t - delay (cubic spline, so fractions of a
    sample are exact for smooth motion). Times before the start hold the first sample,
    times after the end hold the last one; the length does not change.
    """
    from scipy.interpolate import make_interp_spline

    if not np.isfinite(delay_s):
        raise ScenarioError(f"shift: delay must be finite, got {delay_s}")
    source_times = np.clip(motion.t - delay_s, motion.t[0], motion.t[-1])

    def delayed(angles: np.ndarray) -> np.ndarray:
        return make_interp_spline(motion.t, angles, k=3)(source_times)

    return _map_axes(motion, delayed)


def frequency_shift(motion: WristMotion, shift_hz: float) -> WristMotion:
    """Move every spectral line by ``shift_hz`` (negative moves down).

    Per axis: remove the mean, form the analytic signal z (Hilbert transform, with mirror
    padding against edge ringing), take Re(z exp(i 2 pi shift_hz (t - t0))), add the mean
    back. The whole spectrum moves, the slow voluntary part too; a line pushed below
    0 Hz comes back as its mirror image. Band-pass first to move the tremor alone.
    """
    from scipy import signal as sps

    nyquist = 0.5 * motion.rate_hz
    if not abs(shift_hz) < nyquist:
        raise ScenarioError(
            f"frequency_shift: |{shift_hz:g}| Hz must be below the Nyquist frequency "
            f"{nyquist:g} Hz"
        )
    carrier = np.exp(2j * np.pi * shift_hz * (motion.t - motion.t[0]))

    def shifted(angles: np.ndarray) -> np.ndarray:
        mean = float(angles.mean())
        centred = angles - mean
        n = centred.size
        padded = np.concatenate([centred[::-1], centred, centred[::-1]])
        analytic = sps.hilbert(padded)[n : 2 * n]
        return np.real(analytic * carrier) + mean

    return _map_axes(motion, shifted)


def tremor_band(
    motion: WristMotion, band_hz: tuple[float, float] = TREMOR_BAND_HZ, order: int = 4
) -> WristMotion:
    """The tremor-band part of a motion: zero-phase Butterworth band-pass, ``order`` each
    way (default 3-12 Hz, `rig.metrics.TREMOR_BAND_HZ`). The motion minus it is the rest
    (voluntary motion below the band, anything above it)."""
    low, high = band_hz
    high = min(high, 0.45 * motion.rate_hz)  # a 20 Hz recording still has a tremor band
    return bandpass(motion, low, high, order)


def tremor_rms(motion: WristMotion) -> float:
    """RMS over time of the rotation magnitude sqrt(sum of the available axes' squares),
    rad (small-angle rotation vector of the motion)."""
    angles = motion.as_array(unavailable=0.0)
    return float(np.sqrt(np.mean(np.sum(angles**2, axis=1))))


def tremor_peak(motion: WristMotion) -> float:
    """Largest rotation magnitude over time, sqrt(sum of the available axes' squares), rad.

    Of a zero-mean tremor band this is half its largest peak-to-peak excursion: exact for
    a sinusoid on any mix of axes in phase, and the ellipse's semi-major axis when they are
    out of phase (an asymmetric waveform, with strong harmonics, makes it a slight
    over-estimate of the half excursion)."""
    angles = motion.as_array(unavailable=0.0)
    return float(np.sqrt(np.max(np.sum(angles**2, axis=1))))


TREMOR_EDGE_S = 1.0
"""At each end of a motion, the span left out of the tremor amplitude and over which a
change of the tremor band fades in and out (see `scale_tremor_band`)."""


def _edge_taper(n: int, rate_hz: float) -> tuple[np.ndarray, slice]:
    """Raised-cosine weights, 0 at the ends and 1 after `TREMOR_EDGE_S`, and the interior
    slice the amplitude is measured on (the whole motion when it is under 4 edges long)."""
    edge = round(TREMOR_EDGE_S * rate_hz)
    weights = np.ones(n)
    if n < 4 * edge:
        return weights, slice(0, n)
    ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(edge) / edge)
    weights[:edge] = ramp
    weights[n - edge:] = ramp[::-1]
    return weights, slice(edge, n - edge)


def scale_tremor_band(
    motion: WristMotion,
    amplitude_rad: float,
    band_hz: tuple[float, float] = TREMOR_BAND_HZ,
    measure: Literal["rms", "peak"] = "rms",
) -> tuple[WristMotion, dict[str, Any]]:
    """Scale the tremor band to an amplitude of ``amplitude_rad``; the rest is unchanged.

    The tremor band T is `tremor_band` of the motion and its amplitude is `tremor_rms`
    (``measure="rms"``) or `tremor_peak` (``measure="peak"``: the largest rotation, half
    the largest peak-to-peak excursion), all available axes together (their proportions
    are kept), measured without the
    first and last `TREMOR_EDGE_S`, where the zero-phase filter's start-up transients
    (from the padding of a large voluntary movement) sit. The result is
    ``motion + (k - 1) w T``, ``k = amplitude_rad / amplitude(T)``, with w a raised cosine from 0 at
    each end to 1 after `TREMOR_EDGE_S` (so those transients are not amplified): away
    from the ends the tremor band has the asked amplitude and what lies outside it (the
    voluntary motion) is the input's.

    Returns
    -------
    (WristMotion, dict)
        The motion and a report: band, filter, RMS and largest rotation of the tremor band
        before and after (deg), factor k.

    Raises
    ------
    ScenarioError
        For a negative or non-finite amplitude, or a motion without tremor-band content
        to scale (RMS under 1e-5 of the motion's) when a non-zero amplitude is asked for.
    """
    if not (math.isfinite(amplitude_rad) and amplitude_rad >= 0):
        raise ScenarioError(
            f"tremor amplitude: {'RMS' if measure == 'rms' else 'peak'} must be >= 0, "
            f"got {math.degrees(amplitude_rad)!r}"
        )
    band = tremor_band(motion, band_hz)
    weights, interior = _edge_taper(motion.n_samples, motion.rate_hz)
    inner_band = _slice(band, interior)
    rms_before = tremor_rms(inner_band)
    peak_before = tremor_peak(inner_band)
    total = tremor_rms(_slice(motion, interior))
    if amplitude_rad > 0 and not rms_before > 1e-5 * total:
        raise ScenarioError(
            f"tremor amplitude: the motion has no tremor in {band_hz[0]:g}-{band_hz[1]:g} Hz "
            f"(RMS {math.degrees(rms_before):.3g} deg) to scale"
        )
    before = rms_before if measure == "rms" else peak_before
    factor = amplitude_rad / before if before > 0 else 0.0
    scaled = motion.replace(**{
        name: getattr(motion, name) + (factor - 1.0) * weights * getattr(band, name)
        for name in motion.available_axes
    })
    report = {
        "band_hz": [float(band_hz[0]), float(min(band_hz[1], 0.45 * motion.rate_hz))],
        "filter": "zero-phase Butterworth band-pass, order 4 each way (sosfiltfilt)",
        "edge_taper_s": TREMOR_EDGE_S if interior.stop - interior.start < motion.n_samples
        else 0.0,
        "measure": measure,
        "tremor_rms_before_deg": math.degrees(rms_before),
        "tremor_rms_deg": math.degrees(amplitude_rad if measure == "rms" else factor * rms_before),
        "tremor_peak_before_deg": math.degrees(peak_before),
        "tremor_peak_deg": math.degrees(amplitude_rad if measure == "peak"
                                        else factor * peak_before),
        "factor": factor,
        "axes": list(motion.available_axes),
    }
    return scaled, report


def _slice(motion: WristMotion, rows: slice) -> WristMotion:
    return WristMotion(t=motion.t[rows], **{
        name: None if getattr(motion, name) is None else getattr(motion, name)[rows]
        for name in AXES})


def _severity_arguments(value: Any, where: str) -> tuple[float, float]:
    """``N`` or ``{rating: N, hand_length_mm: L}`` -> (rating, hand length in m)."""
    if isinstance(value, Mapping):
        unknown = [key for key in value if key not in ("rating", "hand_length_mm")]
        if unknown:
            raise ScenarioError(
                f"{where}: unknown key {unknown[0]!r} (valid: rating, hand_length_mm)"
            )
        if "rating" not in value:
            raise ScenarioError(f"{where}: rating is required")
        hand = _number(value.get("hand_length_mm", 1e3 * DEFAULT_HAND_LENGTH_M),
                       f"{where}.hand_length_mm")
        return _number(value["rating"], f"{where}.rating"), hand * 1e-3
    return _number(value, where), DEFAULT_HAND_LENGTH_M


# --------------------------------------------------------------------------- scenario lists


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{where} must be a number, got {value!r}")
    return float(value)


def _pair(value: Any, where: str) -> tuple[float, float]:
    if isinstance(value, str | bytes) or not isinstance(value, Sequence) or len(value) != 2:
        raise ScenarioError(f"{where} must be a list of two numbers, got {value!r}")
    return _number(value[0], where), _number(value[1], where)


def apply_transforms(
    motion: WristMotion,
    specs: Sequence[Mapping[str, Any]],
    seed: int = 0,
    where: str = "transforms",
) -> WristMotion:
    """Apply a list of transforms in order, as a scenario writes them.

    Parameters
    ----------
    motion : WristMotion
        The input.
    specs : list of one-entry mappings
        Each ``{name: value}`` with name in `TRANSFORMS`: ``scale`` (factor),
        ``bandpass_hz`` ([low, high]), ``lowpass_hz``, ``noise_deg`` (RMS),
        ``resample_hz``, ``crop_s`` ([start, stop]), ``shift_s`` (delay),
        ``frequency_shift_hz``, ``tremor_amplitude_deg`` (RMS of the tremor band),
        ``severity_updrs`` (a rating, or ``{rating: N, hand_length_mm: L}``).
    seed : int, optional
        Seed of the noise; transform i uses the generator seeded with [seed, i].
    where : str, optional
        Prefix for error messages (e.g. ``"scenarios/x.yaml: input.transforms"``).

    Raises
    ------
    ScenarioError
        On an unknown name (listing the valid ones) or a bad value, naming the entry.
    """
    return apply_transforms_with_report(motion, specs, seed, where)[0]


def apply_transforms_with_report(
    motion: WristMotion,
    specs: Sequence[Mapping[str, Any]],
    seed: int = 0,
    where: str = "transforms",
) -> tuple[WristMotion, list[dict[str, Any]]]:
    """`apply_transforms`, also returning one report per tremor-band transform
    (``tremor_amplitude_deg``, ``severity_updrs``): its index, name, the amplitude it set
    and, for a severity, the rating's category, excursion and hand length."""
    reports: list[dict[str, Any]] = []
    for index, spec in enumerate(specs):
        place = f"{where}[{index}]"
        if not isinstance(spec, Mapping) or len(spec) != 1:
            raise ScenarioError(
                f"{place}: each transform is a mapping with one key, got {spec!r}"
            )
        ((name, value),) = spec.items()
        if name not in TRANSFORMS:
            close = difflib.get_close_matches(str(name), TRANSFORMS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ScenarioError(
                f"{place}: unknown transform {name!r}{hint}; valid: {', '.join(TRANSFORMS)}"
            )
        label = f"{place}.{name}"
        try:
            if name == "scale":
                motion = scale(motion, _number(value, label))
            elif name == "bandpass_hz":
                motion = bandpass(motion, *_pair(value, label))
            elif name == "lowpass_hz":
                motion = lowpass(motion, _number(value, label))
            elif name == "noise_deg":
                std = np.deg2rad(_number(value, label))
                motion = add_noise(motion, std, seed=[seed, index])
            elif name == "resample_hz":
                motion = resample(motion, _number(value, label))
            elif name == "crop_s":
                motion = crop(motion, *_pair(value, label))
            elif name == "shift_s":
                motion = shift(motion, _number(value, label))
            elif name == "tremor_amplitude_deg":
                amplitude = math.radians(_number(value, label))
                motion, report = scale_tremor_band(motion, amplitude)
                reports.append({"index": index, "transform": name, **report})
            elif name == "severity_updrs":
                rating, hand_length = _severity_arguments(value, label)
                severity = rating_amplitude(rating, hand_length)
                motion, report = scale_tremor_band(motion, severity.peak_to_peak_rad / 2.0,
                                                   measure="peak")
                reports.append({"index": index, "transform": name,
                                "severity": severity.to_dict(), **report})
            else:
                motion = frequency_shift(motion, _number(value, label))
        except ScenarioError as error:
            message = str(error)
            if not message.startswith(label):  # "bandpass: low ..." -> "<label>: low ..."
                message = f"{label}: {message.split(': ', 1)[-1]}"
            raise ScenarioError(message) from None
    return motion, reports
