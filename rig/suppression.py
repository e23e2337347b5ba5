"""How much a device suppresses tremor: an unsuppressed run against a suppressed one.

Per axis, from Welch spectra of the two runs (see `rig.metrics`, same settings and the
same settle time): the tremor-band (3-12 Hz) power reduction in dB and in %, the
tremor-band amplitude reduction in %, and the change of the voluntary-band (0-2 Hz) power
in dB, which a good device keeps near 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from rig.metrics import (
    AXES,
    MetricsError,
    MetricSettings,
    available_axes,
    band_power,
    band_present,
    power_spectrum,
    sample_rate,
    settled,
)

__all__ = [
    "SuppressionMetrics",
    "compare_suppression",
    "suppression_from_spectra",
    "suppression_metrics",
    "suppression_to_dict",
]

_DEG = 180.0 / math.pi


@dataclass(frozen=True)
class SuppressionMetrics:
    """Tremor suppression on one axis (post-settle samples).

    Attributes
    ----------
    tremor_band_power_unsuppressed_deg2, tremor_band_power_suppressed_deg2
        Tremor-band power of each run, deg^2.
    tremor_band_power_reduction_db
        ``10 log10(unsuppressed / suppressed)``: positive when the device suppresses;
        None if the suppressed run has no tremor-band power at all.
    tremor_band_power_reduction_pct
        ``100 (1 - suppressed / unsuppressed)``.
    tremor_band_amplitude_reduction_pct
        ``100 (1 - sqrt(suppressed / unsuppressed))``.
    voluntary_band_power_unsuppressed_deg2, voluntary_band_power_suppressed_deg2
        Voluntary-band power of each run, deg^2.
    voluntary_band_power_change_db
        ``10 log10(suppressed / unsuppressed)``: 0 when voluntary motion is untouched,
        negative when the device damps it too. None when the unsuppressed run has no
        voluntary motion or the suppressed run has none at all.

    Notes
    -----
    A band "has" motion when its power reaches `MetricSettings.band_floor_db` of the
    unsuppressed run's total power; below that it is leakage of lines outside the band.
    The three tremor reductions are None when the unsuppressed run has no tremor.
    """

    tremor_band_power_unsuppressed_deg2: float
    tremor_band_power_suppressed_deg2: float
    tremor_band_power_reduction_db: float | None
    tremor_band_power_reduction_pct: float | None
    tremor_band_amplitude_reduction_pct: float | None
    voluntary_band_power_unsuppressed_deg2: float
    voluntary_band_power_suppressed_deg2: float
    voluntary_band_power_change_db: float | None

    def to_dict(self) -> dict[str, float | None]:
        """The metrics as a JSON-ready dict with unit-suffixed keys (None stays None)."""
        return asdict(self)


def suppression_metrics(
    unsuppressed: np.ndarray,
    suppressed: np.ndarray,
    rate_hz: float,
    settings: MetricSettings | None = None,
) -> SuppressionMetrics:
    """Suppression metrics of one axis.

    Parameters
    ----------
    unsuppressed, suppressed : (N,) array
        The axis's angle without and with the device, rad, on the same uniform time grid.
    rate_hz : float
        Sample rate, Hz.
    settings : MetricSettings, optional
        Bands, Welch segment, settle time and band floor; defaults to
        ``MetricSettings()``.

    Raises
    ------
    MetricsError
        If lengths differ, a value is not finite or the settled part is shorter than one
        Welch segment.
    """
    settings = settings or MetricSettings()
    before = np.asarray(unsuppressed, dtype=float)
    after = np.asarray(suppressed, dtype=float)
    if before.shape != after.shape:
        raise MetricsError(
            f"unsuppressed and suppressed differ in length: {before.size} and {after.size}"
        )
    before = settled(before, rate_hz, settings.settle_s)
    after = settled(after, rate_hz, settings.settle_s)
    frequencies, psd_before = power_spectrum(before, rate_hz, settings.segment_s)
    _, psd_after = power_spectrum(after, rate_hz, settings.segment_s)
    return suppression_from_spectra(frequencies, psd_before, psd_after, settings)


def suppression_from_spectra(
    frequencies: np.ndarray, psd_before: np.ndarray, psd_after: np.ndarray,
    settings: MetricSettings,
) -> SuppressionMetrics:
    """`suppression_metrics` from the two runs' Welch spectra of one axis (bins in Hz,
    PSD in rad^2/Hz, after the settle time), e.g. a long run's streamed ones."""
    tremor_before = band_power(frequencies, psd_before, settings.tremor_band_hz)
    tremor_after = band_power(frequencies, psd_after, settings.tremor_band_hz)
    voluntary_before = band_power(frequencies, psd_before, settings.voluntary_band_hz)
    voluntary_after = band_power(frequencies, psd_after, settings.voluntary_band_hz)
    tremor = band_present(frequencies, psd_before, tremor_before, settings.band_floor_db)
    voluntary = band_present(frequencies, psd_before, voluntary_before, settings.band_floor_db)
    ratio = tremor_after / tremor_before if tremor else math.nan
    return SuppressionMetrics(
        tremor_band_power_unsuppressed_deg2=tremor_before * _DEG**2,
        tremor_band_power_suppressed_deg2=tremor_after * _DEG**2,
        tremor_band_power_reduction_db=-10.0 * math.log10(ratio) if ratio > 0 else None,
        tremor_band_power_reduction_pct=100.0 * (1.0 - ratio) if tremor else None,
        tremor_band_amplitude_reduction_pct=(
            100.0 * (1.0 - math.sqrt(ratio)) if tremor else None
        ),
        voluntary_band_power_unsuppressed_deg2=voluntary_before * _DEG**2,
        voluntary_band_power_suppressed_deg2=voluntary_after * _DEG**2,
        voluntary_band_power_change_db=(
            10.0 * math.log10(voluntary_after / voluntary_before)
            if voluntary and voluntary_after > 0
            else None
        ),
    )


def compare_suppression(
    t: np.ndarray,
    unsuppressed: Mapping[str, np.ndarray | None],
    suppressed: Mapping[str, np.ndarray | None],
    settings: MetricSettings | None = None,
) -> dict[str, SuppressionMetrics]:
    """Suppression metrics of every axis the unsuppressed run has.

    Parameters
    ----------
    t : (N,) array
        Sample times, s, uniform and increasing (the same for both runs).
    unsuppressed, suppressed : mapping axis -> (N,) array or None
        Measured angles of the two runs, rad. An axis missing or None in ``unsuppressed``
        is left out (`suppression_to_dict` writes it as None).
    settings : MetricSettings, optional
        Defaults to ``MetricSettings()``.

    Raises
    ------
    MetricsError
        As `suppression_metrics`, the message starting with the axis name.
    """
    settings = settings or MetricSettings()
    rate_hz = sample_rate(t)
    result: dict[str, SuppressionMetrics] = {}
    for axis in available_axes(unsuppressed, suppressed, ("unsuppressed", "suppressed")):
        try:
            before = np.asarray(unsuppressed[axis], dtype=float)
            if before.shape != np.shape(t):
                raise MetricsError(f"has {before.size} samples, t has {np.size(t)}")
            result[axis] = suppression_metrics(before, suppressed[axis], rate_hz, settings)
        except MetricsError as error:
            raise MetricsError(f"{axis}: {error}") from error
    return result


def suppression_to_dict(
    metrics: Mapping[str, SuppressionMetrics],
) -> dict[str, dict[str, Any] | None]:
    """Every wrist axis -> its suppression metrics dict, or None when unavailable."""
    return {axis: metrics[axis].to_dict() if axis in metrics else None for axis in AXES}
