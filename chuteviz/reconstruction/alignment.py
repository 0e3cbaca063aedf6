"""The attitude the filter starts from (docs/reconstruction.md, "Alignment").

* **From a still period**: the IMU at rest reads f = −g up, so the mean specific force
  gives the tilt (roll and pitch of the IMU); the heading is not seen.
* **From GPS and gravity** (no still period, or the heading after one): over the first
  :data:`WINDOW_S` seconds, the gyro carries the IMU's attitude relative to its start,
  ΔR(t), and between GPS fixes the velocity change less gravity's, Δv − g Δt, equals R₀
  ∫ΔR f dt. Wahba's problem over those pairs gives R₀, solved by
  :meth:`scipy.spatial.transform.Rotation.align_vectors`. The vertical comes from gravity,
  the heading from the horizontal accelerations of the swing; its uncertainty is the fit's
  horizontal residuals over the horizontal signal.
* **Without either**: level from the mean specific force over the first 0.5 s (right only
  in a steady descent: on a swing it reads along the riser) and the heading unknown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

WINDOW_S = 20.0
#: a heading uncertainty at least this [rad] is "not observed" (the filter starts with it)
UNKNOWN_HEADING = np.pi / 2


@dataclass(frozen=True)
class Alignment:
    """The IMU-to-NED attitude at ``time_s`` and its 1-sigma tilt and heading [rad]."""

    time_s: float
    imu_to_ned: np.ndarray
    tilt_sigma_rad: float
    heading_sigma_rad: float
    how: str


def _level(f_mean: np.ndarray) -> Rotation:
    """The rotation, heading zero, that puts a specific force ``f_mean`` (IMU axes) up."""
    up_imu = f_mean / np.linalg.norm(f_mean)          # the IMU's reading of 'up' (-down)
    r, _ = Rotation.align_vectors([[0.0, 0.0, -1.0]], [up_imu])
    return r


def from_still(t, accel, start_s, end_s, accel_noise_m_s2: float, accel_bias_m_s2: float):
    """Tilt from a still period's mean specific force; heading unknown."""
    w = (t >= start_s) & (t <= end_s)
    f = accel[w].mean(axis=0)
    sigma = np.hypot(accel_noise_m_s2 / np.sqrt(w.sum()), accel_bias_m_s2) / np.linalg.norm(f)
    return Alignment(float(end_s), _level(f).as_matrix(), float(sigma), UNKNOWN_HEADING,
                     "still period: tilt from the accelerometer, heading unknown")


def from_gps(t, gyro, accel, gps_t, gps_v, gravity: float, start_s: float,
             gps_vel_sigma: float, gyro_bias: float):
    """Wahba's problem over GPS velocity changes and gyro-carried specific forces from
    ``start_s`` (module docstring). ``None`` if fewer than 3 fixes fall in the window."""
    sel = (gps_t >= start_s) & (gps_t <= start_s + WINDOW_S)
    if sel.sum() < 3:
        return None
    gt, gv = gps_t[sel], gps_v[sel]
    imu = (t >= start_s) & (t <= gt[-1])
    ti, wi, fi = t[imu], gyro[imu], accel[imu]
    if len(ti) < 3:
        return None
    dt = np.diff(ti)
    steps = Rotation.from_rotvec(0.5 * (wi[1:] + wi[:-1]) * dt[:, None])
    rel = [Rotation.identity()]
    for s in steps:               # the attitude relative to the start (a few thousand steps)
        rel.append(rel[-1] * s)
    mats = Rotation.concatenate(rel).as_matrix()
    f_start = np.einsum("nij,nj->ni", mats, fi)          # specific force, start axes
    cum = np.concatenate([[np.zeros(3)], np.cumsum(0.5 * (f_start[1:] + f_start[:-1])
                                                   * dt[:, None], axis=0)])
    integ = np.column_stack([np.interp(gt, ti, cum[:, k]) for k in range(3)])
    u = np.diff(integ, axis=0)                           # ∫ΔR f dt between fixes
    b = np.diff(gv, axis=0) - np.outer(np.diff(gt), [0.0, 0.0, gravity])
    keep = np.linalg.norm(u, axis=1) > 0
    r, _ = Rotation.align_vectors(b[keep], u[keep])
    # the heading's 1-sigma: the fit's horizontal residuals over the horizontal signal, as
    # if the residuals were one error throughout (they are mostly the gyro bias's drift
    # tilting the gravity-sized vectors, the same error in every pair)
    resid = b[keep] - r.apply(u[keep])
    signal = np.sqrt(np.mean(np.sum(b[keep][:, :2] ** 2, axis=1)))
    spread = np.sqrt(np.mean(np.sum(resid[:, :2] ** 2, axis=1)))
    heading_sigma = min(spread / signal if signal > 0 else np.inf, UNKNOWN_HEADING)
    noise = np.sqrt(2.0) * gps_vel_sigma
    vertical = np.sqrt(np.sum(b[keep][:, 2] ** 2))
    tilt_sigma = np.hypot(noise / vertical, gyro_bias * WINDOW_S / 2)
    heading_sigma = float(np.hypot(heading_sigma, gyro_bias * WINDOW_S / 2))
    how = ("GPS and gravity: Wahba over the first "
           f"{gt[-1] - start_s:.0f} s, heading 1-sigma {np.degrees(heading_sigma):.1f} deg")
    return Alignment(float(start_s), r.as_matrix(), float(tilt_sigma),
                     min(heading_sigma, UNKNOWN_HEADING), how)


def level_start(t, accel, start_s: float):
    """Level from the first 0.5 s's mean specific force, heading unknown (no GPS, no still
    period)."""
    w = (t >= start_s) & (t <= start_s + 0.5)
    f = accel[w].mean(axis=0)
    return Alignment(float(start_s), _level(f).as_matrix(), np.radians(10.0), UNKNOWN_HEADING,
                     "no still period and no GPS: level from the first 0.5 s's specific "
                     "force (the pendulum trap if it swings), heading unknown")
