"""A reconstruction's files: the overlay CSV that ``chuteviz view --overlay`` plots beside
runs (docs/overlays.md), with the smoother's 1-sigma and the states the overlay does not
draw."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from chuteviz.overwrite import atomic, claim
from chuteviz.reconstruction import Estimate

DEG = 180.0 / np.pi
#: overlay column -> (estimate column, scale); the overlay's own columns first
COLUMNS = {
    "time_s": ("time_s", 1.0),
    "altitude_m": ("altitude_m", 1.0),
    "pitch_deg": ("pitch_rad", DEG),
    "yaw_deg": ("yaw_rad", DEG),
    "sigma_pitch_deg": ("sigma_pitch_rad", DEG),
    "sigma_yaw_deg": ("sigma_yaw_rad", DEG),
    "pitch_rate_deg_s": ("pitch_rate_rad_s", DEG),
    "yaw_rate_deg_s": ("yaw_rate_rad_s", DEG),
    "tilt_deg": ("tilt_rad", DEG),
    "sigma_tilt_deg": ("sigma_tilt_rad", DEG),
    "spin_rate_deg_s": ("spin_rate_rad_s", DEG),
    "sigma_altitude_m": ("sigma_altitude_m", 1.0),
    "north_m": ("north_m", 1.0),
    "east_m": ("east_m", 1.0),
    "sigma_north_m": ("sigma_north_m", 1.0),
    "sigma_east_m": ("sigma_east_m", 1.0),
    "velocity_north_m_s": ("velocity_north_m_s", 1.0),
    "velocity_east_m_s": ("velocity_east_m_s", 1.0),
    "velocity_down_m_s": ("velocity_down_m_s", 1.0),
}


def write_overlay_csv(est: Estimate, path: str | Path, *, name: str,
                      overwrite: bool = False) -> Path:
    """The estimate as an overlay CSV, ``# name`` and ``# source`` at the top (the
    estimator, the sensors' source, what was not observed)."""
    (p,) = claim([path], overwrite=overwrite)
    unobserved = "; ".join(est.unobserved) or "nothing"
    header = [f"# name: {name}",
              f"# source: chuteviz reconstruction (error-state EKF + RTS smoother, grade "
              f"{est.settings.grade}) of: {est.source or 'a sensor log'}",
              f"# not observed: {unobserved}",
              f"# alignment: {est.alignment.how}"]
    cols = {k: np.asarray(est[c]) * s for k, (c, s) in COLUMNS.items()}
    text = [np.char.mod("%.9g", v) for v in cols.values()]
    with atomic(p) as tmp, open(tmp, "w") as f:
        f.write("\n".join(h.replace("\n", " ") for h in header) + "\n")
        f.write(",".join(cols) + "\n")
        f.writelines(",".join(row) + "\n" for row in zip(*text))
    return p
