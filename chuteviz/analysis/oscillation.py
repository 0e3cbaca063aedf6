"""The swing's natural frequency and damping ratio, fitted to a motion (a run's or a
reconstruction's angle against time).

One method serves a free decay (a release at 20°) and a motion driven by turbulence: the
second-order autoregression

    x_k = a1 x_{k-1} + a2 x_{k-2} + c + e_k

fitted by least squares to the angle averaged over spans of ``dt`` seconds. A damped oscillation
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


def _resampled(time_s: np.ndarray, angle: np.ndarray, dt: float) -> tuple[np.ndarray, float]:
    """Means of ``angle`` over consecutive ``dt`` spans (from its own sample rate): a
    boxcar that leaves a sum of damped exponentials one of the same exponentials, so the
    AR(2) model still holds, while white noise falls by the square root of the samples.
    Returns the means and their spacing [s] (``dt`` to the nearest whole sample)."""
    native = float(np.median(np.diff(time_s)))
    t = np.arange(time_s[0], time_s[-1], native)
    x = np.interp(t, time_s, angle)
    m = max(1, int(round(dt / native)))
    n = len(x) // m
    return x[: n * m].reshape(n, m).mean(axis=1), m * native


def fit(time_s: np.ndarray, angle: np.ndarray, dt: float | None = None) -> Oscillation:
    """The dominant mode of ``angle`` (any unit) over ``time_s`` [s].

    The angle is averaged over spans of ``dt`` seconds; by default a first fit at 0.2 s
    finds the frequency and the fit is made again at eight spans per period (between 0.05
    and 5 s), where the regression is well conditioned: at many samples per period the
    AR(2) poles crowd the unit circle and a little noise moves them far.
    """
    if dt is None:
        first = fit(time_s, angle, 0.2)
        if not np.isfinite(first.frequency_hz):
            return first
        dt = float(np.clip(1.0 / (8.0 * first.frequency_hz), 0.05, 5.0))
    x, dt = _resampled(np.asarray(time_s, float), np.asarray(angle, float), dt)
    if len(x) < 10 or not np.ptp(x) > 0:
        return Oscillation(np.nan, np.nan, np.nan, np.nan, len(x))
    # x_k = a1 x_{k-1} + a2 x_{k-2} + c: the intercept takes the motion's mean (a trim
    # angle, a cone), which subtracting the sample mean would leave in the regression
    A = np.column_stack([x[1:-1], x[:-2], np.ones(len(x) - 2)])
    y = x[2:]
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    resid = y - A @ coef
    cov = (np.linalg.pinv(A.T @ A) * (resid @ resid) / max(len(y) - 3, 1))[:2, :2]
    a = coef[:2]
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
