"""A test against the model: the motion of each log per altitude band, each number with its
uncertainty (``chuteviz compare``, docs/reconstruction.md "Test against model").

Per band and per log:

* **tilt**: its RMS and its largest value. A reconstruction's 1-sigma is the smoother's
  tilt 1-sigma (the median over the band for the RMS, at the largest value for the max):
  its errors are bias-like (the accelerometer's bias reads as tilt), so they do not
  average down over the band's samples. A run's is 0.
* **swing frequency and damping ratio**: :func:`chuteviz.analysis.oscillation.fit` on the
  band's pitch or yaw, whichever swings more in the first log, with the fit's 1-sigma.
* **coning index** (:func:`chuteviz.analysis.metrics.coning_index`): 1-sigma from the spread
  of the index over the band's four quarters (the standard error of their mean): what one
  band of motion says about it, for a test or a run alike. It removes the trace's mean, so
  an attitude bias does not enter it.

The bands: ``bands_m`` if given, else :data:`N_BANDS` equal bands over the altitudes all the
logs share, from the lowest release down to the highest last altitude.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from chuteviz.analysis import metrics, oscillation
from chuteviz.errors import ChutevizError
from chuteviz.simulation.trajectory import Trajectory

N_BANDS = 4
#: a band needs this many seconds of a log to be fitted (three periods of a 0.1 Hz swing)
MIN_BAND_S = 30.0
QUANTITIES = ("tilt_rms_rad", "tilt_max_rad", "frequency_hz", "damping_ratio",
              "coning_index")


@dataclass(frozen=True)
class Value:
    """A number and its 1-sigma (0: exact, as a run's tilt; NaN: not known)."""

    value: float
    sigma: float


@dataclass(frozen=True)
class BandMotion:
    """One log's motion in one band [top_m, bottom_m] (CG altitude above ground [m])."""

    top_m: float
    bottom_m: float
    duration_s: float
    axis: str                  # "pitch" or "yaw": the angle the swing was fitted to
    values: Mapping[str, Value]


def shared_bands(logs: Sequence[Trajectory], n: int = N_BANDS) -> list[tuple[float, float]]:
    """``n`` equal bands over the altitudes every log covers."""
    top = min(float(np.max(t["altitude_m"])) for t in logs)
    bottom = max(float(np.min(t["altitude_m"])) for t in logs)
    if not top > bottom:
        raise ChutevizError("the logs share no altitude: the test spans "
                            f"{np.min(logs[0]['altitude_m']):.0f}-"
                            f"{np.max(logs[0]['altitude_m']):.0f} m, and a run does not reach it")
    edges = np.linspace(top, max(bottom, 0.0), n + 1)
    return list(zip(edges[:-1].tolist(), edges[1:].tolist()))


def _fit(t, angle) -> tuple[Value, Value]:
    if len(t) < 10 or t[-1] - t[0] < MIN_BAND_S:
        nan = Value(np.nan, np.nan)
        return nan, nan
    f = oscillation.fit(t, angle)
    return Value(f.frequency_hz, f.frequency_sigma_hz), Value(f.damping_ratio, f.damping_sigma)


def _coning(x, y) -> Value:
    ci = metrics.coning_index(x, y)
    quarters = [metrics.coning_index(a, b) for a, b in
                zip(np.array_split(x, 4), np.array_split(y, 4))]
    q = np.array([v for v in quarters if np.isfinite(v)])
    sigma = float(np.std(q, ddof=1) / np.sqrt(len(q))) if len(q) >= 2 else np.nan
    return Value(ci, sigma)


def band_motion(traj: Trajectory, top_m: float, bottom_m: float, axis: str,
                sigma: Mapping[str, np.ndarray] | None = None) -> BandMotion:
    """The motion of ``traj`` in one band; ``sigma`` is a reconstruction's 1-sigma columns
    (``telemetry.read_reconstruction``), None for a run."""
    h = traj["altitude_m"]
    sel = (h <= top_m) & (h >= bottom_m)
    t = traj["time_s"][sel]
    tilt = traj["tilt_rad"][sel]
    vals: dict[str, Value] = {}
    if not sel.any():
        nan = Value(np.nan, np.nan)
        vals = dict.fromkeys(QUANTITIES, nan)
        return BandMotion(top_m, bottom_m, 0.0, axis, vals)
    s_tilt = sigma["sigma_tilt_rad"][sel] if sigma is not None else np.zeros(len(t))
    i = int(np.argmax(tilt))
    vals["tilt_rms_rad"] = Value(float(np.sqrt(np.mean(tilt**2))), float(np.median(s_tilt)))
    vals["tilt_max_rad"] = Value(float(tilt[i]), float(s_tilt[i]))
    vals["frequency_hz"], vals["damping_ratio"] = _fit(t, traj[f"{axis}_rad"][sel])
    x, y = traj.tilt_trace()
    vals["coning_index"] = _coning(x[sel], y[sel])
    return BandMotion(top_m, bottom_m, float(t[-1] - t[0]), axis, vals)


def dominant_axis(traj: Trajectory, top_m: float, bottom_m: float) -> str:
    """"pitch" or "yaw": the angle that varies more in the band."""
    h = traj["altitude_m"]
    sel = (h <= top_m) & (h >= bottom_m)
    if not sel.any():
        return "pitch"
    return "pitch" if np.var(traj["pitch_rad"][sel]) >= np.var(traj["yaw_rad"][sel]) \
        else "yaw"


@dataclass(frozen=True)
class Comparison:
    """Each log's motion per band: ``motions[k][b]`` of log k in band b."""

    names: tuple[str, ...]
    bands: tuple[tuple[float, float], ...]
    motions: tuple[tuple[BandMotion, ...], ...]

    def difference(self, k: int, b: int, quantity: str) -> Value:
        """Log k less log 0 in band b, with the two 1-sigma combined."""
        a = self.motions[0][b].values[quantity]
        c = self.motions[k][b].values[quantity]
        return Value(c.value - a.value, float(np.hypot(a.sigma, c.sigma)))


def compare(logs: Sequence[Trajectory], names: Sequence[str],
            sigmas: Sequence[Mapping[str, np.ndarray] | None],
            bands_m: Sequence[float] | None = None) -> Comparison:
    """The motion of every log per band (module docstring); the first log (the test)
    chooses each band's swing axis."""
    if bands_m:
        edges = sorted(set(float(b) for b in bands_m), reverse=True)
        bands = list(zip(edges[:-1], edges[1:]))
    else:
        bands = shared_bands(logs)
    motions = []
    axes = [dominant_axis(logs[0], top, bottom) for top, bottom in bands]
    for traj, sig in zip(logs, sigmas):
        motions.append(tuple(band_motion(traj, top, bottom, ax, sig)
                             for (top, bottom), ax in zip(bands, axes)))
    return Comparison(tuple(names), tuple(bands), tuple(motions))
