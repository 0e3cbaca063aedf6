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


def settle_altitude(altitude_m, time_s, rss_rate, threshold, hold_s=60.0) -> float:
    """Altitude where the release transient has died out: the first sample from which
    ``rss_rate`` stays under ``threshold`` for at least ``hold_s`` (seed Figs. 2, 5, 18-19:
    "settle near zero at ~45 km").

    The hold is longer than a swing period, so the instants where a planar oscillation's rate
    passes through zero do not count. Motion that comes later (turbulence, a gust, a low-
    altitude instability) does not move it: that is what the onset metric is for. NaN if the
    rate never stays under the threshold that long.
    """
    h = np.asarray(altitude_m, dtype=float)
    t = np.asarray(time_s, dtype=float)
    for s0, s1 in zip(*runs(np.asarray(rss_rate, dtype=float) < threshold)):
        if t[s1 - 1] - t[s0] >= hold_s:
            return float(h[s0])
    return float("nan")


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


def tilt_deg(pitch_rad, yaw_rad):
    """Angle between the symmetry axis and the vertical [deg], from the seed's Euler angles.

    cos(tilt) = cos(theta) cos(phi) (the body z axis's vertical component); written with atan2
    so that it keeps full relative precision down to the smallest angles (an arccos would
    round everything below ~1e-8 rad to 0).
    """
    th = np.asarray(pitch_rad, dtype=float)
    ph = np.asarray(yaw_rad, dtype=float)
    horizontal = np.hypot(np.sin(th), np.cos(th) * np.sin(ph))
    return np.degrees(np.arctan2(horizontal, np.cos(th) * np.cos(ph)))


def envelope(time_s, values, window_s):
    """Trailing running maximum of ``values`` over ``window_s`` [s]: the amplitude of an
    oscillation, once the window is longer than its half period."""
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(values, dtype=float)
    first = np.searchsorted(t, t - window_s, side="left")
    # a sparse table of maxima over power-of-two spans answers every window in O(n log n)
    table = [v]
    span = 1
    while 2 * span <= len(v):
        prev = table[-1]
        table.append(np.maximum(prev[:-span], prev[span:]))
        span *= 2
    idx = np.arange(len(v))
    length = idx - first + 1
    level = np.floor(np.log2(length)).astype(int)
    out = np.empty_like(v)
    for k in np.unique(level):
        sel = level == k
        row = table[k]
        out[sel] = np.maximum(row[first[sel]], row[idx[sel] - (1 << k) + 1])
    return out


#: The states of an instability onset (docs/sweeps.md).
ONSET_STATUSES = {
    "growing": "a mode the linearised descent finds unstable grew past the threshold",
    "undisturbed": "it grew from a residual below the floor, with no disturbance acting: the "
                   "altitude would only measure how deep the numerical decay went",
    "below-threshold": "the linearised descent is unstable below the crossing, but the motion "
                       "stayed under the threshold down to the ground",
    "stable": "the linearised descent is stable at every altitude: any motion is a forced "
              "response, not an instability",
    "neutral": "nothing grows, but the least damped mode is neutral (zeta < 0.001): motion "
               "persists without growing or dying out",
    "no-trim": "no steady-descent trim to linearise about",
}


@dataclass(frozen=True)
class Onset:
    """Where a growing mode's amplitude passes the threshold (see :func:`instability_onset`)."""

    altitude_m: float
    index: int
    status: str
    floor_deg: float     # smallest envelope between the linear crossing and the onset


def instability_onset(time_s, altitude_m, tilt, crossing_m, disturbance_m_s, *,
                      threshold_deg=1.0, window_s=30.0, growth_factor=2.0, floor_deg=1e-3,
                      floor_wind_m_s=1e-3) -> Onset:
    """Instability onset of a trajectory: a growing mode, told apart from a forced response
    and from the regrowth of a numerically decayed residual.

    Parameters
    ----------
    time_s, altitude_m : array_like
        The samples, in flight order.
    tilt : array_like
        Amplitude of the motion [deg] (the symmetry axis's tilt from the vertical).
    crossing_m : float
        Altitude where the linearised descent first turns unstable (an eigenvalue enters the
        right half plane; :meth:`chuteviz.analysis.stability.ModeProfile.crossing_altitude_m`),
        NaN if it never does.
    disturbance_m_s : array_like
        Size of the wind disturbance acting at each sample [m/s] (turbulence RMS plus active
        gusts).
    threshold_deg, window_s, growth_factor : float
        The onset is the first sample below the crossing where the envelope (trailing maximum
        over ``window_s``) reaches both ``threshold_deg`` and ``growth_factor`` times its
        smallest value since the crossing: the motion has grown, not merely persisted.
    floor_deg, floor_wind_m_s : float
        If the envelope fell below ``floor_deg`` after the crossing and no disturbance of at
        least ``floor_wind_m_s`` acted from then to the onset, the growth started from a
        residual smaller than anything real air leaves (representative values: light Dryden
        turbulence alone holds the tilt near 0.1-1 deg), and the status is "undisturbed".

    Returns
    -------
    Onset
        The altitude is NaN unless the status is "growing".
    """
    t = np.asarray(time_s, dtype=float)
    h = np.asarray(altitude_m, dtype=float)
    a = np.asarray(tilt, dtype=float)
    d = np.asarray(disturbance_m_s, dtype=float)
    nan = float("nan")
    if not np.isfinite(crossing_m):
        return Onset(nan, -1, "stable", nan)
    below = np.flatnonzero(h <= crossing_m)
    if below.size == 0:
        return Onset(nan, -1, "below-threshold", nan)
    i0 = int(below[0])
    env = envelope(t, a, window_s)[i0:]
    floor = np.minimum.accumulate(env)
    hit = np.flatnonzero((env >= threshold_deg) & (env >= growth_factor * floor))
    k = int(hit[0]) if hit.size else len(env) - 1
    i, low = i0 + k, float(floor[k])
    if low < floor_deg:
        j = i0 + int(np.argmax(env <= low))   # where the envelope was lowest
        if not np.any(d[j:i + 1] >= floor_wind_m_s):
            return Onset(nan, i if hit.size else -1, "undisturbed", low)
    if not hit.size:
        return Onset(nan, -1, "below-threshold", low)
    return Onset(float(h[i]), i, "growing", low)


def coning_index(tilt_east, tilt_north, min_amplitude=1e-4) -> float:
    """How much the symmetry axis turns steadily one way round the vertical: the normalised
    mean angular momentum of its horizontal tilt trace (x, y),

        |sum(x dy - y dx)| / sum(|r| |dr|),   r = (x, y) less its mean.

    1 for circular coning, 0 for planar pitching (in any plane, precessing slowly or not) and
    near 0 for the random motion turbulence forces (the turns cancel); an ellipse with axes
    a, b lies between. NaN if the RMS motion is below ``min_amplitude`` (radians of tilt:
    about 0.006 deg), where the ratio means nothing.
    """
    x = np.asarray(tilt_east, dtype=float)
    y = np.asarray(tilt_north, dtype=float)
    if x.size < 3:
        return float("nan")
    x = x - x.mean()
    y = y - y.mean()
    if not np.mean(x * x + y * y) > min_amplitude**2:
        return float("nan")
    dx, dy = np.diff(x), np.diff(y)
    turn = np.sum(x[:-1] * dy - y[:-1] * dx)
    scale = np.sum(np.hypot(x[:-1], y[:-1]) * np.hypot(dx, dy))
    return float(abs(turn) / scale) if scale > 0 else float("nan")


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
