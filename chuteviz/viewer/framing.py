"""What a replay shows first: the moment, the transient window and the 3D camera of a run.

Pure functions of a trajectory (no Rerun): the blueprint and the screenshots use them.

* :func:`transient_window` is the part of the descent where the motion happens: from the
  first sample whose tilt reaches a tenth of the run's peak until the rates have stayed below
  0.1 deg/s for 60 s after that peak (the settle rule of ``analysis.metrics``), between 60 s
  and 300 s long. It is the second time axis of the replay, beside the whole descent.
* :func:`interesting_time` is the moment a still shows: the window's end when its last 60 s
  are a cone (the ring complete), else the largest tilt once the 60 s trail is full.
* :func:`system_camera` looks at the cone from above its axis when the symmetry axis turns
  one way round the vertical (coning index >= 0.5, ``analysis.metrics.coning_index``), and at
  the swing plane side-on otherwise (the principal axis of the axis-tip trace).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from chuteviz.analysis import metrics
from chuteviz.simulation.trajectory import Trajectory

TRAIL_S = 60.0            # [s] the axis-tip trail the System view shows
SETTLE_RATE_DEG_S = 0.1   # [deg/s] the settle threshold of the run summary
WINDOW_MIN_S, WINDOW_MAX_S = 60.0, 300.0
CONING_INDEX_CONE = 0.5   # at or above: the trail is a ring; seen from above
_NICE_S = (60.0, 90.0, 120.0, 180.0, 240.0, 300.0)


def _tilt_deg(traj: Trajectory) -> np.ndarray:
    return metrics.tilt_deg(traj.pitch_rad, traj.yaw_rad)


def transient_window(traj: Trajectory) -> tuple[float, float]:
    """(start, end) [s of sim_time] of the motion worth a close look (module docstring)."""
    t = traj.time_s
    if len(t) < 2:
        return float(t[0]) if len(t) else 0.0, WINDOW_MIN_S
    tilt = _tilt_deg(traj)
    peak = int(np.argmax(tilt))
    active = np.flatnonzero(tilt >= max(0.1 * tilt[peak], 1e-3))
    start = float(t[active[0]]) if active.size else float(t[0])
    start = max(float(t[0]), 10.0 * np.floor((start - 10.0) / 10.0))
    settle = metrics.settle_altitude(traj.altitude_m[peak:], t[peak:],
                                     np.degrees(traj.rss_rate_rad_s[peak:]), SETTLE_RATE_DEG_S)
    if np.isfinite(settle):
        t_settle = float(t[peak + int(np.argmax(traj.altitude_m[peak:] <= settle))])
        length = t_settle + 30.0 - start
    else:
        length = WINDOW_MAX_S
    length = next(n for n in _NICE_S if n >= min(max(length, WINDOW_MIN_S), WINDOW_MAX_S))
    return start, start + length


def common_window(trajs: Sequence[Trajectory]) -> tuple[float, float]:
    """One window for several runs: from the earliest start, as long as the longest."""
    windows = [transient_window(t) for t in trajs]
    start = min(w[0] for w in windows)
    length = max(w[1] - w[0] for w in windows)
    return start, start + length


def coning_over(traj: Trajectory, start_s: float, end_s: float) -> float:
    """The coning index of the axis tilt trace between two times (NaN for no motion)."""
    sel = (traj.time_s >= start_s) & (traj.time_s <= end_s)
    if np.count_nonzero(sel) < 3:
        return float("nan")
    east, north = traj.tilt_trace()
    return metrics.coning_index(east[sel], north[sel])


def interesting_time(traj: Trajectory, window: tuple[float, float] | None = None) -> float:
    """The moment a still of the run shows, within ``window`` (default: the transient
    window): its end when the last trail there is a cone (the ring complete), else the
    largest tilt once the trail is full."""
    t = traj.time_s
    lo, hi = window or transient_window(traj)
    end = min(hi, float(t[-1]))
    if coning_over(traj, end - TRAIL_S, end) >= CONING_INDEX_CONE:
        return end
    sel = (t >= max(lo, min(TRAIL_S, t[-1]))) & (t <= hi)
    if not np.any(sel):
        return float(min(hi, t[-1]))
    i = np.flatnonzero(sel)[np.argmax(_tilt_deg(traj)[sel])]
    return float(t[i])


@dataclass(frozen=True)
class Camera:
    """A 3D eye in the System view's frame (ENU axes, origin at the CG) [m]."""

    position: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    kind: str   # "cone from above", "swing plane side-on" or "runs side by side"


def positions(cols) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(CG, payload, canopy), each (n, 3) [m] east, north, up: the CG in the world, the
    payload and canopy relative to it. ``cols``: a trajectory or a block of its columns."""
    cg = np.column_stack([cols["cg_east_m"], cols["cg_north_m"], cols["altitude_m"]])
    payload = np.column_stack([cols["payload_east_m"], cols["payload_north_m"],
                               cols["payload_altitude_m"]]) - cg
    canopy = np.column_stack([cols["canopy_east_m"], cols["canopy_north_m"],
                              cols["canopy_altitude_m"]]) - cg
    return cg, payload, canopy


def axis_tip(payload: np.ndarray, canopy: np.ndarray, tip_beyond_cp_m: float) -> np.ndarray:
    """The traced symmetry-axis tip, ``tip_beyond_cp_m`` beyond the canopy CP along the
    axis, from the payload and canopy positions of :func:`positions` [m]."""
    axis = canopy - payload
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    return canopy + tip_beyond_cp_m * axis


def system_camera(traj: Trajectory, tip_beyond_cp_m: float, extent_m: float,
                  at_time_s: float | None = None) -> Camera:
    """The camera that shows the run's character over the trail before ``at_time_s``
    (default :func:`interesting_time`): the ring from above, or the swing side-on."""
    at = interesting_time(traj) if at_time_s is None else at_time_s
    t = traj.time_s
    sel = (t >= at - TRAIL_S) & (t <= at)
    if np.count_nonzero(sel) < 3:
        sel = np.ones(len(t), bool)
    _, payload, canopy = positions(traj)
    tip = axis_tip(payload[sel], canopy[sel], tip_beyond_cp_m)
    xy = tip[:, :2] - tip[:, :2].mean(axis=0)
    index = coning_over(traj, at - TRAIL_S, at)
    d = 1.7 * extent_m
    if np.isfinite(index) and index >= CONING_INDEX_CONE:
        centre = tip.mean(axis=0)
        target = (float(centre[0]), float(centre[1]), 0.45 * extent_m)
        return Camera((target[0] + 0.12 * d, target[1] - 0.28 * d, 1.15 * d), target,
                      (0.0, 1.0, 0.0), "cone from above")
    if np.sqrt(np.mean(np.sum(xy**2, axis=1))) > 1e-3:
        _, _, vt = np.linalg.svd(xy, full_matrices=False)
        swing = vt[0]
    else:
        swing = np.array([0.0, 1.0])   # no swing to speak of: look from the east
    normal = np.array([-swing[1], swing[0]])
    if normal[1] > 0 or (normal[1] == 0 and normal[0] < 0):
        normal = -normal               # from the south-east side, whichever way it swings
    target = (0.0, 0.0, 0.4 * extent_m)
    return Camera((float(d * normal[0]), float(d * normal[1]), 0.55 * extent_m), target,
                  (0.0, 0.0, 1.0), "swing plane side-on")


def row_offsets(slots: Sequence[int], spacing_m: float) -> list[tuple[float, float, float]]:
    """Where each run's system stands in the System view: run k at place ``slots[k]`` of a
    row along east, centred, so that runs stand side by side instead of on one another."""
    n = max(slots) + 1 if len(slots) else 1
    return [((s - (n - 1) / 2) * spacing_m, 0.0, 0.0) for s in slots]


def row_camera(offsets: Sequence[tuple[float, float, float]], extent_m: float) -> Camera:
    """A camera from the south that fits a row of systems (:func:`row_offsets`, along east):
    far enough for the row's width and for a system's height with room for its name."""
    xs = [o[0] for o in offsets]
    width = max(xs) - min(xs) + extent_m
    d = max(1.25 * width, 2.08 * extent_m)
    target = (0.5 * (max(xs) + min(xs)), 0.0, 0.45 * extent_m)
    return Camera((target[0], -d, target[2] + 0.12 * d), target, (0.0, 0.0, 1.0),
                  "runs side by side")
