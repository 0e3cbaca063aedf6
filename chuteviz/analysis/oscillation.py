"""The swing's natural frequency and damping ratio, fitted to a motion (a run's or a
reconstruction's angle against time).

One method serves a free decay (a release at 20°) and a motion driven by turbulence: the
second-order autoregression

    x_k = a1 x_{k-1} + a2 x_{k-2} + e_k

fitted by least squares to the angle resampled every ``dt`` seconds. A damped oscillation
obeys it exactly, and under white forcing its poles are the dominant mode's. The poles z of
z² − a1 z − a2 map to s = ln z / dt, and ω_n = |s|, ζ = −Re(s) / |s|, f = ω_n / 2π. The
1-sigma of f and ζ come from the regression's covariance through the Jacobian of that map.

References
----------
.. [1] G. E. P. Box, G. M. Jenkins, G. C. Reinsel and G. M. Ljung, Time Series Analysis:
   Forecasting and Control, 5th ed., Wiley, 2015, §3.2.4 (the AR(2) process, its
   characteristic roots, damped-oscillation form) and §7.1 (least-squares estimates).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Oscillation:
    """A fitted mode: frequency [Hz] and damping ratio [-], each with its 1-sigma; NaN when
    the motion has no oscillatory mode (real poles)."""

    frequency_hz: float
    frequency_sigma_hz: float
    damping_ratio: float
    damping_sigma: float
    samples: int


def _mode(a: np.ndarray, dt: float):
    roots = np.roots([1.0, -a[0], -a[1]])
    if np.all(np.isreal(roots)):
        return np.nan, np.nan
    z = roots[np.argmax(roots.imag)]
    s = np.log(z) / dt
    wn = abs(s)
    return wn / (2.0 * np.pi), -s.real / wn


def fit(time_s: np.ndarray, angle: np.ndarray, dt: float = 0.2) -> Oscillation:
    """The dominant mode of ``angle`` (any unit) over ``time_s`` [s], resampled every ``dt``
    seconds (well under a swing period; the default suits periods of 2-60 s)."""
    t = np.arange(time_s[0], time_s[-1], dt)
    x = np.interp(t, time_s, angle)
    x = x - x.mean()
    if len(x) < 10:
        return Oscillation(np.nan, np.nan, np.nan, np.nan, len(x))
    A = np.column_stack([x[1:-1], x[:-2]])
    y = x[2:]
    a, *_ = np.linalg.lstsq(A, y, rcond=None)
    resid = y - A @ a
    cov = np.linalg.inv(A.T @ A) * (resid @ resid) / max(len(y) - 2, 1)
    f, zeta = _mode(a, dt)
    if not np.isfinite(f):
        return Oscillation(np.nan, np.nan, np.nan, np.nan, len(x))
    J = np.empty((2, 2))
    for k in range(2):
        h = 1e-7 * max(abs(a[k]), 1.0)
        d = a.copy()
        d[k] += h
        fk, zk = _mode(d, dt)
        J[:, k] = [(fk - f) / h, (zk - zeta) / h]
    S = J @ cov @ J.T
    return Oscillation(float(f), float(np.sqrt(S[0, 0])), float(zeta), float(np.sqrt(S[1, 1])),
                       len(x))
