"""The per-case numbers of a sweep (docs/sweeps.md), from a trajectory."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chuteviz.analysis import metrics as m
from chuteviz.case import MARGIN_BANDS_PCT
from chuteviz.simulation.packing import steady_descent_q_pa
from chuteviz.simulation.trajectory import Trajectory


@dataclass(frozen=True)
class MetricSettings:
    settle_threshold_deg_s: float = 0.1   # RSS rate under which the motion counts as settled
    onset_threshold_deg: float = 1.0      # alpha_tot that marks instability after settling
    settle_window_s: float = 30.0         # how long alpha_tot must stay below it first
    resonance_band_pct: float = MARGIN_BANDS_PCT[0]  # |margin| of the reported resonance band
    steady_q_tolerance: float = 0.10      # |q / q_steady - 1| that counts as steady descent
    steady_q_hold_s: float = 60.0         # ... held for at least this long


#: name -> (unit, meaning); the columns every sweep row carries.
METRICS = {
    "descent_time_s": ("s", "time from release to ground contact"),
    "impact_speed_m_s": ("m/s", "payload speed at ground contact"),
    "settle_altitude_m": ("m", "highest altitude below which the RSS rate stays under the "
                               "threshold (NaN: never settles)"),
    "steady_q_altitude_m": ("m", "first altitude from which the dynamic pressure stays within "
                                 "10% of its steady-descent value for 60 s (Figs. 18-19)"),
    "onset_altitude_m": ("m", "altitude where alpha_tot grows past the onset threshold after "
                              "having settled (NaN: no instability)"),
    "cg_fraction_at_onset": ("-", "L_c/L at the onset (NaN: no instability)"),
    "max_alpha_80_40km_deg": ("deg", "largest alpha_tot between 80 and 40 km"),
    "max_alpha_40_10km_deg": ("deg", "largest alpha_tot between 40 and 10 km"),
    "max_alpha_10_0km_deg": ("deg", "largest alpha_tot below 10 km"),
    "coning_index_80_40km": ("-", "0 planar ... 1 circular coning, 80-40 km (NaN: no motion)"),
    "coning_index_40_10km": ("-", "the same, 40-10 km"),
    "coning_index_10_0km": ("-", "the same, below 10 km"),
    "resonance_top_m": ("m", "top of the highest |margin| <= 20% band (NaN: none)"),
    "resonance_bottom_m": ("m", "bottom of that band"),
}


def case_metrics(traj: Trajectory, settings: MetricSettings = MetricSettings()) -> dict:
    """Every metric of :data:`METRICS` for one trajectory."""
    h, t = traj.altitude_m, traj.time_s
    alpha = np.degrees(traj.total_angle_of_attack_rad)
    out = {
        "descent_time_s": float(t[-1]) if traj.termination == "impact" else float("nan"),
        "impact_speed_m_s": (float(traj.payload_speed_m_s[-1]) if traj.termination == "impact"
                             else float("nan")),
        "settle_altitude_m": m.settle_altitude(h, np.degrees(traj.rss_rate_rad_s),
                                               settings.settle_threshold_deg_s),
    }
    out["steady_q_altitude_m"] = m.steady_altitude(
        h, t, traj.dynamic_pressure_pa / steady_descent_q_pa(traj.case),
        settings.steady_q_tolerance, settings.steady_q_hold_s)
    onset, i = m.onset_altitude(h, alpha, t, settings.onset_threshold_deg,
                                settings.settle_window_s)
    out["onset_altitude_m"] = onset
    out["cg_fraction_at_onset"] = float(traj.cg_fraction[i]) if i >= 0 else float("nan")
    length = traj.payload_to_cg_m + traj.canopy_to_cg_m
    tilt_e = (traj.canopy_east_m - traj.payload_east_m) / length
    tilt_n = (traj.canopy_north_m - traj.payload_north_m) / length
    for band in m.BANDS:
        sel = band.contains(h)
        out[f"max_alpha_{band.tag}_deg"] = m.band_maximum(h, alpha, band.top_m, band.bottom_m)
        out[f"coning_index_{band.tag}"] = m.coning_index(tilt_e[sel], tilt_n[sel])
    found = m.resonance_bands(h, traj.frequency_margin_pct, settings.resonance_band_pct)
    out["resonance_top_m"] = found[0][0] if found else float("nan")
    out["resonance_bottom_m"] = found[0][1] if found else float("nan")
    return out
