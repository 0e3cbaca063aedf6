"""Scalar measures of a trajectory: settle altitude, band maxima, and the like.

Pure functions of arrays, so they can be tested on synthetic signals with known answers and
reused by the CLI summary and the sweep tables. Altitude arrays are in time order (the
descent), not necessarily monotonic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AltitudeBand:
    """A band of altitudes above ground [m], top first."""

    top_m: float
    bottom_m: float

    @property
    def tag(self) -> str:
        """Its part of a metric name: ``"80_40km"``."""
        return f"{self.top_m / 1e3:.0f}_{self.bottom_m / 1e3:.0f}km"

    @property
    def label(self) -> str:
        """For people: ``"80-40 km"``."""
        return f"{self.top_m / 1e3:.0f}-{self.bottom_m / 1e3:.0f} km"

    def contains(self, altitude_m):
        """True where bottom_m <= altitude <= top_m."""
        h = np.asarray(altitude_m, dtype=float)
        return (h <= self.top_m) & (h >= self.bottom_m)


#: The seed's altitude bands (Section III: above 40 km is not at steady state, 40-10 km is
#: damped, below 10 km is the low-altitude region). Every band table, metric name and plot
#: colour of chuteviz comes from this one tuple.
BANDS = (AltitudeBand(80000.0, 40000.0), AltitudeBand(40000.0, 10000.0),
         AltitudeBand(10000.0, 0.0))


def runs(mask) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop indexes (stop exclusive) of each run of True samples in ``mask``."""
    edges = np.diff(np.concatenate([[0], np.asarray(mask).astype(np.int8), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def settle_altitude(altitude_m, rss_rate, threshold) -> float:
    """Highest altitude below which ``rss_rate`` stays under ``threshold`` to the end.

    Returns the altitude of the first sample after the last one at or above the threshold;
    the initial altitude if the rate never reaches it; NaN if it is still above the threshold
    at the last sample (the motion never settles).
    """
    h = np.asarray(altitude_m, dtype=float)
    r = np.asarray(rss_rate, dtype=float)
    above = np.flatnonzero(r >= threshold)
    if above.size == 0:
        return float(h[0])
    last = above[-1]
    if last == len(h) - 1:
        return float("nan")
    return float(h[last + 1])


def band_maximum(altitude_m, values, top_m, bottom_m) -> float:
    """Largest value among samples with bottom_m <= altitude <= top_m (NaN if none)."""
    v = np.asarray(values, dtype=float)
    sel = AltitudeBand(top_m, bottom_m).contains(altitude_m)
    return float(np.max(v[sel])) if np.any(sel) else float("nan")


def resonance_bands(altitude_m, margin_pct, threshold_pct) -> list[tuple[float, float]]:
    """Altitude ranges [(top, bottom), ...] where |margin| <= threshold, in flight order
    (seed IV.D-E).

    Contiguous runs of samples within the threshold; NaN margins count as outside.
    """
    h = np.asarray(altitude_m, dtype=float)
    inside = np.abs(np.asarray(margin_pct, dtype=float)) <= threshold_pct
    return [(float(np.max(h[a:b])), float(np.min(h[a:b]))) for a, b in zip(*runs(inside))]


def onset_altitude(altitude_m, alpha_deg, time_s, threshold_deg, settle_window_s=30.0):
    """Instability onset: the altitude where alpha_tot grows past ``threshold_deg`` after
    having settled, and does not settle again.

    "Settled" is a run of samples with alpha_tot below the threshold lasting at least
    ``settle_window_s`` (longer than a swing period, so the zero crossings of a planar
    oscillation do not count). The onset is the first exceedance after the *last* settled
    run, so a gust response that decays and re-settles is not an instability; one that is
    still above the threshold at impact is.

    Returns ``(altitude_m, index)``; ``(nan, -1)`` if the motion never settles or never
    grows again (no instability).
    """
    h = np.asarray(altitude_m, dtype=float)
    a = np.asarray(alpha_deg, dtype=float)
    t = np.asarray(time_s, dtype=float)
    starts, stops = runs(a < threshold_deg)
    settled = [s1 for s0, s1 in zip(starts, stops) if t[s1 - 1] - t[s0] >= settle_window_s]
    if not settled or settled[-1] >= len(a):
        return float("nan"), -1
    i = int(settled[-1])  # first sample at or above the threshold after the last settled run
    return float(h[i]), i


def coning_index(tilt_east, tilt_north, min_amplitude=1e-4) -> float:
    """How circular the symmetry axis's motion is: sqrt(lambda_min / lambda_max) of the
    covariance of the horizontal tilt-vector trace (the axis's east and north components).

    0 for planar pitching (a line), 1 for circular coning; NaN if the RMS motion is below
    ``min_amplitude`` (radians of tilt: about 0.006 deg), where the ratio means nothing.
    """
    x = np.asarray(tilt_east, dtype=float)
    y = np.asarray(tilt_north, dtype=float)
    if x.size < 3:
        return float("nan")
    cov = np.cov(np.vstack([x - x.mean(), y - y.mean()]))
    lo, hi = np.linalg.eigvalsh(cov)
    if not hi > min_amplitude**2:
        return float("nan")
    return float(np.sqrt(max(lo, 0.0) / hi))


def steady_altitude(altitude_m, time_s, ratio, tolerance=0.1, hold_s=60.0) -> float:
    """Altitude of the first sample from which ``|ratio - 1| <= tolerance`` holds for at least
    ``hold_s`` (e.g. ratio = dynamic pressure / its steady-descent value; Figs. 18-19).

    NaN if it never holds that long.
    """
    h = np.asarray(altitude_m, dtype=float)
    t = np.asarray(time_s, dtype=float)
    for s0, s1 in zip(*runs(np.abs(np.asarray(ratio, dtype=float) - 1.0) <= tolerance)):
        if t[s1 - 1] - t[s0] >= hold_s or s1 == len(t):
            return float(h[s0])
    return float("nan")
