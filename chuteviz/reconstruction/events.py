"""The test's events, from the accelerometer alone: a still period before release, release,
and line stretch (docs/reconstruction.md, "Events").

An IMU at rest reads |f| = g and no rate. In free fall after release it reads |f| near 0
(the drag of a payload just let go is small); when the lines stretch and the canopy opens,
|f| rises past g to the opening load. A log that starts in descent (a simulated run, which
starts at release with the canopy open) has neither a still period nor a free fall:
release is its first sample.

* **Still**: :data:`STILL_S` seconds or more, starting in the log's first :data:`STILL_S`,
  in which every sample's |f| is within :data:`STILL_F` of g and |ω| below
  :data:`STILL_W` (a steady descent later in the log reads much the same).
* **Release**: after a still period, the first sample at which |f| leaves g by more than
  :data:`RELEASE_F` for :data:`RELEASE_S` seconds; with none, the first sample.
* **Line stretch**: the first sample after release at which |f| exceeds
  :data:`STRETCH_G` g, found only if |f| fell below 0.5 g first (a free fall) or the
  release is the first sample. The opening load is the largest |f| in the
  :data:`OPENING_S` seconds from it (a saturated accelerometer's range: a lower bound).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STILL_S = 1.0
STILL_F = 0.05      # of g
STILL_W = 0.02      # rad/s (1.1 deg/s)
RELEASE_F = 0.3     # of g
RELEASE_S = 0.05
STRETCH_G = 2.0
OPENING_S = 5.0


@dataclass(frozen=True)
class Events:
    """Times [s] (NaN: not found), the opening load [m/s²], and what was seen."""

    still_start_s: float
    still_end_s: float
    release_s: float
    line_stretch_s: float
    opening_load_m_s2: float
    opening_load_saturated: bool
    notes: tuple[str, ...]


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def detect(t: np.ndarray, gyro: np.ndarray, accel: np.ndarray, gravity: float,
           saturated: np.ndarray | None = None) -> Events:
    """The events of an IMU record (stamps [s], rates [rad/s], specific forces [m/s²])."""
    fn = np.linalg.norm(accel, axis=1)
    wn = np.linalg.norm(gyro, axis=1)
    notes = []
    still = (np.abs(fn - gravity) < STILL_F * gravity) & (wn < STILL_W)
    still_start = still_end = np.nan
    for a, b in _runs(still):
        if t[a] - t[0] > STILL_S:       # a still period starts the log (a steady descent
            break                       # later on reads much the same, and is no release)
        if t[b - 1] - t[a] >= STILL_S:
            still_start, still_end = float(t[a]), float(t[b - 1])
            break
    release_i = 0
    if np.isfinite(still_end):
        after = t > still_end
        off = after & (np.abs(fn - gravity) > RELEASE_F * gravity)
        for a, b in _runs(off):
            if t[b - 1] - t[a] >= RELEASE_S:
                release_i = int(a)
                break
        else:
            notes.append("a still period but no release after it")
    else:
        notes.append("no still period before release: the log is taken to start at release")
    release = float(t[release_i])
    stretch = np.nan
    load = np.nan
    sat = False
    fell = np.flatnonzero((t >= release) & (fn < 0.5 * gravity))
    if release_i == 0 or len(fell):
        start = release if release_i == 0 else float(t[fell[0]])
        high = np.flatnonzero((t >= start) & (fn > STRETCH_G * gravity))
        if len(high):
            stretch = float(t[high[0]])
            window = (t >= stretch) & (t <= stretch + OPENING_S)
            k = int(np.flatnonzero(window)[np.argmax(fn[window])])
            load = float(fn[k])
            sat = bool(saturated[k]) if saturated is not None else False
    if not np.isfinite(stretch):
        notes.append(f"no line stretch: |f| never exceeded {STRETCH_G:g} g after release")
    return Events(still_start, still_end, release, stretch, load, sat, tuple(notes))
