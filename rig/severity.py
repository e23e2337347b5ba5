"""Clinical tremor severity: MDS-UPDRS amplitude ratings as wrist angles.

MDS-UPDRS items 3.15 (postural tremor) and 3.17 (rest tremor amplitude) rate the largest
tremor excursion seen in the hand in five categories (Goetz et al. 2008, "Movement
Disorder Society-sponsored revision of the Unified Parkinson's Disease Rating Scale
(MDS-UPDRS): scale presentation and clinimetric testing results", Mov Disord
23(15):2129-2170): 0 normal, no tremor; 1 slight, under 1 cm; 2 mild, 1 to 3 cm;
3 moderate, 3 to 10 cm; 4 severe, 10 cm or more.

Within a category, the amplitude follows Elble's logarithmic relation between tremor
amplitude and rating, R = alpha log10(A) + beta (Elble et al. 2006, "Tremor amplitude is
logarithmically related to 4- and 5-point tremor rating scales", Brain 129:2660-2666).
The MDS-UPDRS edges are themselves log-spaced (1 -> 10 cm over two categories: half a
decade per point, a factor of sqrt(10) = 3.16), so the scale's own edges fix alpha = 2 per
decade here (no fit of Elble's data is used). A rating r is a point on that line: the
category edges sit at r = 1.5, 2.5 and 3.5 (1, 3 and 10 cm) and an integer rating is the
geometric centre of its category. The open-ended categories get the same half-decade
width: slight spans 0.316-1 cm, severe 10-31.6 cm. A fractional rating r in [0.5, 4.5)
interpolates logarithmically between its category's edges (log10 A linear in r within the
category, continuous across edges); rating 0 is no tremor.

Assumptions, stated because the scale does not say them:

- "Amplitude" is the peak-to-peak excursion of the fingertips, at one hand length from
  the wrist's centre of rotation. The excursion d of a point at distance L turned through
  an angle range delta is the chord d = 2 L sin(delta / 2).
- The scale rates the *maximal* amplitude seen (Goetz et al. 2008: "... in maximal
  amplitude"), not a typical one, so `rig.transforms` scales the tremor band until its
  largest rotation (`rig.transforms.tremor_peak`, away from the ends) is half the rating's
  peak-to-peak angle. A recording's tremor comes in bursts, so its RMS at a rating is
  below that of a steady sinusoid with the same excursion (peak-to-peak / 2 sqrt 2),
  which is given as `sinusoid_rms_rad` for comparison.
- Default hand length 182.5 mm: the mean of the British adult medians, men 190 mm and
  women 175 mm (wrist crease to the tip of the middle finger; Pheasant & Haslegrave,
  "Bodyspace", 3rd ed., CRC Press 2006, hand-length table). The wrist's centre of
  rotation is taken at the crease.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rig.errors import ScenarioError

__all__ = [
    "CATEGORY_EDGES_M",
    "CATEGORY_NAMES",
    "DEFAULT_HAND_LENGTH_M",
    "SeverityAmplitude",
    "rating_amplitude",
]

DEFAULT_HAND_LENGTH_M = 0.1825
"""Wrist crease to middle fingertip: mean of the British adult medians (men 190 mm, women
175 mm; Pheasant & Haslegrave, Bodyspace, 3rd ed., 2006)."""

CATEGORY_EDGES_M: tuple[float, float, float] = (0.01, 0.03, 0.10)
"""MDS-UPDRS 3.15 / 3.17 edges between categories 1|2, 2|3 and 3|4: 1, 3 and 10 cm."""

CATEGORY_NAMES: tuple[str, ...] = ("normal", "slight", "mild", "moderate", "severe")

_DECADES_PER_POINT = 0.5  # log10(10 cm / 1 cm) over the two points from edge 1|2 to 3|4
_RMS_PER_PEAK_TO_PEAK = 1.0 / (2.0 * math.sqrt(2.0))  # a sinusoid's RMS / peak-to-peak


@dataclass(frozen=True)
class SeverityAmplitude:
    """A rating turned into the tremor amplitude it stands for.

    Attributes
    ----------
    rating : float
        The MDS-UPDRS rating (0, or 0.5 <= rating < 4.5).
    category : int
        Its category 0-4 (rating rounded half up).
    category_name : str
        normal, slight, mild, moderate or severe.
    category_range_m : (low, high)
        The category's peak-to-peak excursion range, m (low and high as above for the
        open-ended categories); (0, 0) for rating 0.
    excursion_m : float
        Peak-to-peak fingertip excursion, m.
    hand_length_m : float
        Wrist centre to fingertip, m.
    peak_to_peak_rad : float
        The wrist rotation that gives the excursion at the fingertip.
    sinusoid_rms_rad : float
        RMS of a steady sinusoid with that excursion (peak-to-peak / 2 sqrt 2).
    """

    rating: float
    category: int
    category_name: str
    category_range_m: tuple[float, float]
    excursion_m: float
    hand_length_m: float
    peak_to_peak_rad: float
    sinusoid_rms_rad: float

    def to_dict(self) -> dict[str, object]:
        """JSON-ready values, units in the key names."""
        return {
            "rating": self.rating,
            "category": self.category,
            "category_name": self.category_name,
            "category_range_cm": [100.0 * edge for edge in self.category_range_m],
            "excursion_peak_to_peak_cm": 100.0 * self.excursion_m,
            "hand_length_mm": 1e3 * self.hand_length_m,
            "wrist_peak_to_peak_deg": math.degrees(self.peak_to_peak_rad),
            "sinusoid_rms_deg": math.degrees(self.sinusoid_rms_rad),
        }


def _category_range(category: int) -> tuple[float, float]:
    """Peak-to-peak excursion range of a category 1-4, m."""
    width = 10.0**_DECADES_PER_POINT
    edges = (CATEGORY_EDGES_M[0] / width, *CATEGORY_EDGES_M, CATEGORY_EDGES_M[-1] * width)
    return edges[category - 1], edges[category]


def rating_amplitude(
    rating: float, hand_length_m: float = DEFAULT_HAND_LENGTH_M
) -> SeverityAmplitude:
    """The tremor amplitude of an MDS-UPDRS 3.15 / 3.17 rating (see the module notes).

    Parameters
    ----------
    rating : float
        0 (no tremor) or 0.5 <= rating < 4.5; an integer is its category's geometric
        centre (Elble et al. 2006: log amplitude linear in rating).
    hand_length_m : float, optional
        Wrist centre of rotation to fingertip, m (default `DEFAULT_HAND_LENGTH_M`).

    Raises
    ------
    ScenarioError
        For a rating outside the scale, a non-positive hand length, or an excursion the
        hand cannot make (more than two hand lengths).
    """
    if isinstance(rating, bool) or not isinstance(rating, int | float) or not (
        rating == 0 or 0.5 <= rating < 4.5
    ):
        raise ScenarioError(
            f"severity_updrs: rating must be 0 or within 0.5 <= rating < 4.5 "
            f"(MDS-UPDRS categories 0-4), got {rating!r}"
        )
    if not (math.isfinite(hand_length_m) and hand_length_m > 0):
        raise ScenarioError(f"severity_updrs: hand length must be > 0, got {hand_length_m!r}")
    rating = float(rating)
    if rating == 0:
        return SeverityAmplitude(0.0, 0, CATEGORY_NAMES[0], (0.0, 0.0), 0.0, hand_length_m,
                                 0.0, 0.0)
    category = math.floor(rating + 0.5)
    low, high = _category_range(category)
    position = rating - (category - 0.5)  # 0 at the lower edge, 1 at the upper one
    excursion = low * (high / low) ** position
    half_chord = excursion / (2.0 * hand_length_m)
    if half_chord >= 1.0:
        raise ScenarioError(
            f"severity_updrs: a {100 * excursion:.3g} cm excursion is more than two hand "
            f"lengths ({1e3 * hand_length_m:g} mm): the hand cannot make it"
        )
    peak_to_peak = 2.0 * math.asin(half_chord)
    return SeverityAmplitude(
        rating=rating,
        category=category,
        category_name=CATEGORY_NAMES[category],
        category_range_m=(low, high),
        excursion_m=excursion,
        hand_length_m=hand_length_m,
        peak_to_peak_rad=peak_to_peak,
        sinusoid_rms_rad=peak_to_peak * _RMS_PER_PEAK_TO_PEAK,
    )
