"""A natural cubic spline of a long input, evaluated a stretch at a time (issue 21).

`rig.replay` resamples the input motion onto the physics grid with scipy's natural
`~scipy.interpolate.CubicSpline`. Its coefficients are global (one tridiagonal solve for
the knot slopes), but once the slopes are known each interval's cubic is made from its
two knots' values and slopes alone: scipy builds it as a
`~scipy.interpolate.CubicHermiteSpline`, elementwise. `SegmentableSpline` therefore keeps
only the knots, the values and the slopes of the whole spline (24 B a sample, against the
~40 B of the spline's breakpoints and four coefficient rows on top of the samples) and
builds, for each stretch of queries, the Hermite spline of the few intervals those
queries fall in: the same coefficients bit for bit, evaluated by the same code, so equal
to the whole-record spline's values exactly (tests/spline_segments_test.py).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline, PPoly

__all__ = ["SegmentableSpline"]


class SegmentableSpline:
    """``CubicSpline(knots, values, bc_type="natural", extrapolate=True)``, held as its
    knots, values and slopes; `__call__` gives the same values, a stretch at a time.

    Parameters
    ----------
    knots
        Strictly increasing (n,) times, s (kept by reference: not to be changed after).
    values
        (n,) samples at the knots (kept by reference).
    """

    def __init__(self, knots: np.ndarray, values: np.ndarray) -> None:
        self.knots = np.ascontiguousarray(knots, dtype=float)
        self.values = np.ascontiguousarray(values, dtype=float)
        whole = CubicSpline(self.knots, self.values, bc_type="natural", extrapolate=True)
        # the slopes at knots 0..n-2 are the spline's linear coefficients (Hermite form)
        self.slopes = whole.c[2].copy()
        # the last interval's cubic, whose right-hand slope the coefficients do not hold
        self.last_interval = whole.c[:, -1].copy()

    def __call__(self, query: np.ndarray) -> np.ndarray:
        """The spline at ``query`` (any order), equal to the whole spline's values."""
        query = np.asarray(query, dtype=float)
        if query.size == 0:
            return np.zeros(query.shape)
        return self.piece(float(query.min()), float(query.max()))(query)

    def piece(self, low: float, high: float) -> PPoly:
        """The spline's intervals that the times [low, high] fall in, as a `PPoly` whose
        values there are the whole spline's (a query exactly on a knot is evaluated in
        the interval to its right, as the whole spline does, so that interval is kept)."""
        last = self.knots.size - 2  # the index of the last interval
        first = min(last, max(0, int(np.searchsorted(self.knots, low, side="right")) - 1))
        final = min(last, max(0, int(np.searchsorted(self.knots, high, side="right")) - 1))
        inner_end = min(final, last - 1)  # intervals whose two slopes are both held
        columns = []
        if first <= inner_end:
            knots = self.knots[first:inner_end + 2]
            hermite = CubicHermiteSpline(knots, self.values[first:inner_end + 2],
                                         self.slopes[first:inner_end + 2], extrapolate=True)
            columns.append(hermite.c)
        if final == last:
            columns.append(self.last_interval[:, None])
        stop = final + 2
        return PPoly(np.concatenate(columns, axis=1), self.knots[first:stop],
                     extrapolate=True)
