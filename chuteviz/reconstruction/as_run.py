"""A reconstruction in a run's terms: every chuteviz output column that a test observes,
from the smoothed estimate and the case's geometry (docs/reconstruction.md, "The
reconstruction log").

* **Positions.** The payload CG is the IMU point less the IMU's position from it
  (``imu_position_m``, display axes); the canopy is a trailing distance L up the estimated
  symmetry axis; the CG lies between them where the case's masses put it, with the
  apparent mass at the density of the moment (seed II.A and IV.B eq. 4). East and north are
  from the GPS reference point (the log's ``gps_reference_lat_lon_deg``, else its first
  fix), not from the CG at release, whose estimate is the least certain of all (an opening
  shock can saturate the IMU there); the altitudes are above the ground the estimate found.
* **Time** is from release (a run's t = 0).
* **Attitude.** ``/tf`` carries the full estimated attitude, spin included; the Euler
  angles are the symmetry axis' (heading 0, :class:`~chuteviz.reconstruction.Estimate`).
* **Wind** (horizontal, at the canopy), from GPS and the case's aerodynamics: the system's
  horizontal drag pulls its CG towards the air's velocity with a lag
  tau = 2 (m + m_app) / (rho C_D S V) (the drag law linearised about a vertical descent at V;
  C_D S the case's drag area), so w = v + tau dv/dt. Over the :data:`WIND_SMOOTHING_S`
  smoothed CG velocity; held from the nearest valid sample where the relative wind would
  exceed :data:`MAX_RELATIVE` of the descent speed (the opening). The vertical wind is taken
  as zero. Without GPS the horizontal motion is not observed and every air-relative column
  is NaN.
* **Air-relative columns** (airspeed, alpha_tot, q, Mach, Reynolds, the resonance
  frequencies, the shedding phase and the air path) follow from that wind and the case's
  atmosphere at the canopy, with the log's ground height as the altitude of the ground (a
  GPS height is taken as one above mean sea level).
* **The end.** The descent ends at the first sample whose payload altitude is within
  :data:`LANDED_M` or twice its 1-sigma of the ground (``termination = "impact"``); a log
  that ends in the air ends there (``"end of log"``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.ndimage import uniform_filter1d
from scipy.spatial.transform import Rotation

from chuteviz import __version__
from chuteviz.analysis.resonance import frequencies_along
from chuteviz.case import Case
from chuteviz.physics import mass
from chuteviz.reconstruction.estimate import Estimate
from chuteviz.sensors.truth import mounting
from chuteviz.simulation.packing import (
    apparent_mass_per_density,
    atmosphere_for,
    drag_area_m2,
    resonance_inputs,
)
from chuteviz.simulation.trajectory import COLUMNS, Trajectory

#: the CG's horizontal velocity is smoothed over this [s] before it is differentiated
WIND_SMOOTHING_S = 2.0
#: the window [s] of the wind's scatter (its 1-sigma)
WIND_WINDOW_S = 10.0
#: the linear drag law holds where the relative wind is below this share of the descent
MAX_RELATIVE = 0.3
#: the share of the lag term's own RMS (over the window) that is its 1-sigma
LAG_DOUBT = 0.5
#: a payload within this height [m] of the ground (or twice its 1-sigma) has landed
LANDED_M = 1.0
_ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def _landing(altitude_m: np.ndarray, sigma_m: np.ndarray) -> int | None:
    """Index of the first sample on the ground, or None."""
    down = np.flatnonzero(altitude_m <= np.maximum(LANDED_M, 2.0 * sigma_m))
    down = down[down > 0]
    return int(down[0]) if len(down) else None


def _body_from_ned(pitch_rad: np.ndarray, yaw_rad: np.ndarray) -> np.ndarray:
    """(n, 3, 3) matrices taking NED vectors into the seed's body axes at heading 0,
    R_b->NED = Ry(theta) Rx(phi) (seed 3-2-1 sequence), transposed."""
    return Rotation.from_euler("YX", np.column_stack([pitch_rad, yaw_rad])).as_matrix() \
        .transpose(0, 2, 1)


def _wind(t, v_cg_ne, sigma_v_ne, tau_s, descent_m_s):
    """The horizontal wind and its 1-sigma from the CG's velocity and the case's drag
    (module docstring): w = v + tau dv/dt, the velocity smoothed over
    :data:`WIND_SMOOTHING_S`; where the linear drag law does not hold (a relative wind over
    :data:`MAX_RELATIVE` of the descent speed: the opening), the nearest valid estimate is
    held. The 1-sigma: the estimate's scatter about its :data:`WIND_WINDOW_S` mean, the
    velocity's carried through the lag, and :data:`LAG_DOUBT` of the lag term's RMS."""
    rate = 1.0 / float(np.median(np.diff(t)))
    smooth = max(1, int(round(WIND_SMOOTHING_S * rate)))
    v = uniform_filter1d(v_cg_ne, smooth, axis=0, mode="nearest")
    lag = tau_s[:, None] * np.gradient(v, t, axis=0)
    w = v + lag
    good = np.linalg.norm(lag, axis=1) < MAX_RELATIVE * np.maximum(descent_m_s, 1.0)
    if not good.any():
        nan = np.full_like(v_cg_ne, np.nan)
        return nan, nan
    w = np.column_stack([np.interp(t, t[good], w[good, k]) for k in range(2)])
    size = max(1, int(round(WIND_WINDOW_S * rate)))
    mean = uniform_filter1d(w, size, axis=0, mode="nearest")
    scatter = np.sqrt(uniform_filter1d((w - mean) ** 2, size, axis=0, mode="nearest"))
    sig_v = sigma_v_ne * np.sqrt(1.0 + (tau_s[:, None] / WIND_SMOOTHING_S) ** 2)
    # the drag law ignores the canopy's normal force, which swings the CG without a wind:
    # the lag term is uncertain by its own size over the window
    sig_lag = np.sqrt(uniform_filter1d(np.sum(lag**2, axis=1), size, mode="nearest"))
    return w, np.sqrt(scatter**2 + sig_v**2 + (LAG_DOUBT * sig_lag[:, None]) ** 2)


def as_run(est: Estimate, case: Case) -> tuple[Trajectory, dict[str, np.ndarray]]:
    """The reconstruction as a trajectory of every output column (NaN where the test does
    not observe it), and the ``/chute/reconstruction`` columns: the 1-sigma, the spin and
    the biases.

    References
    ----------
    .. [1] The seed, Section II.A (m_app = pi K_app rho D0^3) and IV.B eq. 4 (the CG split
       and the parallel-axis inertia), eqs. 1-6 (the resonance frequencies).
    """
    c = est.columns
    n_all = len(c["time_s"])
    R_imu = Rotation.from_quat(np.column_stack([c["quat_x"], c["quat_y"], c["quat_z"],
                                                c["quat_w"]])).as_matrix()
    R_disp = R_imu @ mounting(est.imu_mounting_euler_zyx_deg).T       # display -> NED
    axis = np.column_stack([c["axis_north"], c["axis_east"], c["axis_down"]])
    imu = np.column_stack([c["north_m"], c["east_m"], c["down_m"]])
    payload = imu - R_disp @ np.asarray(est.imu_position_m, float)
    end = _landing(-payload[:, 2], c["sigma_altitude_m"])
    keep = slice(0, end + 1 if end is not None else n_all)
    t = c["time_s"][keep] - c["time_s"][0]
    axis, payload, R_disp = axis[keep], payload[keep], R_disp[keep]
    sig = {k: np.asarray(v)[keep] for k, v in c.items() if k.startswith("sigma_")}

    cv, pl = case.canopy, case.payload
    L = cv.trailing_distance_m
    canopy = payload + L * axis
    atm = atmosphere_for(case)(np.maximum(-canopy[:, 2], 0.0) + est.ground_height_m)
    rho = atm.density_kg_m3
    m_app = apparent_mass_per_density(case) * rho
    l_p, l_c, frac = mass.cg_split(pl.mass_kg, cv.structural_mass_kg, m_app, L)
    cg = payload + l_p[:, None] * axis
    i_tot = mass.total_inertia(pl.mass_kg, pl.inertia_kg_m2, cv.structural_mass_kg,
                               cv.structural_inertia_kg_m2, m_app, l_p, l_c)
    # velocities: the filter's at the IMU point plus the rate of the (smooth) offsets from it
    v_imu = np.column_stack([c["velocity_north_m_s"], c["velocity_east_m_s"],
                             c["velocity_down_m_s"]])[keep]
    imu = imu[keep]
    v_cg, v_can, v_pay = (v_imu + np.gradient(p - imu, t, axis=0)
                          for p in (cg, canopy, payload))

    observed = "gps_position" in est.used and est.used["gps_position"] > 0
    sig_v_ne = np.column_stack([sig["sigma_velocity_north_m_s"],
                                sig["sigma_velocity_east_m_s"]])
    if observed:
        # the horizontal drag's lag: (m + m_app) dv/dt = (rho/2) C_D S V (w - v), linearised
        # about a vertical descent at V
        tau = 2.0 * (pl.mass_kg + cv.structural_mass_kg + m_app) / (
            rho * drag_area_m2(case) * np.maximum(v_cg[:, 2], 1.0))
        wind_ne, sig_wind = _wind(t, v_cg[:, :2], sig_v_ne, tau, v_cg[:, 2])
    else:
        wind_ne = sig_wind = np.full((len(t), 2), np.nan)
    rel = v_can - np.column_stack([wind_ne, np.zeros(len(t))])
    V = np.linalg.norm(rel, axis=1)
    zb = -axis
    alpha = np.arccos(np.clip(np.einsum("ni,ni->n", zb, rel) / V, -1.0, 1.0))
    ins = resonance_inputs(case)
    freq = {k: np.full(len(t), np.nan) for k in
            ("natural_frequency_ivb_hz", "natural_frequency_5dof_hz", "natural_frequency_hz",
             "pvs_frequency_hz", "frequency_margin_pct")}
    ok = np.isfinite(V)
    if ok.any():
        got = frequencies_along(case, ins, -cg[ok, 2], rho[ok], V[ok])
        for k in freq:
            freq[k][ok] = got[k]
    with np.errstate(invalid="ignore"):
        shedding = 2.0 * np.pi * cumulative_trapezoid(freq["pvs_frequency_hz"], t, initial=0.0)
        air_path = cumulative_trapezoid(V, t, initial=0.0)
    pitch, yaw = c["pitch_rad"][keep], c["yaw_rad"][keep]
    uvw = np.einsum("nij,nj->ni", _body_from_ned(pitch, yaw), v_cg)
    P, Q = c["yaw_rate_rad_s"][keep], c["pitch_rate_rad_s"][keep]
    quat = Rotation.from_matrix(_ENU_FROM_NED @ R_disp).as_quat()     # x, y, z, w
    cols = {
        "time_s": t, "u_m_s": uvw[:, 0], "v_m_s": uvw[:, 1], "w_m_s": uvw[:, 2],
        "yaw_rate_rad_s": P, "pitch_rate_rad_s": Q, "shedding_phase_rad": shedding,
        "altitude_m": -cg[:, 2], "canopy_altitude_m": -canopy[:, 2],
        "payload_altitude_m": -payload[:, 2], "density_kg_m3": rho,
        "speed_of_sound_m_s": atm.speed_of_sound_m_s, "viscosity_pa_s": atm.viscosity_pa_s,
        "temperature_k": atm.temperature_k, "airspeed_m_s": V,
        "total_angle_of_attack_rad": alpha, "dynamic_pressure_pa": 0.5 * rho * V**2,
        "mach": V / atm.speed_of_sound_m_s,
        "reynolds": rho * V * cv.diameter_m / atm.viscosity_pa_s,
        "apparent_mass_kg": m_app, "payload_to_cg_m": l_p, "canopy_to_cg_m": l_c,
        "total_inertia_kg_m2": i_tot, "wind_east_m_s": wind_ne[:, 1],
        "wind_north_m_s": wind_ne[:, 0], "wind_up_m_s": np.where(ok, 0.0, np.nan),
        "air_path_m": air_path, "cg_east_m": cg[:, 1], "cg_north_m": cg[:, 0],
        "canopy_east_m": canopy[:, 1], "canopy_north_m": canopy[:, 0],
        "payload_east_m": payload[:, 1], "payload_north_m": payload[:, 0],
        "velocity_east_m_s": v_cg[:, 1], "velocity_north_m_s": v_cg[:, 0],
        "velocity_up_m_s": -v_cg[:, 2], "descent_rate_m_s": v_cg[:, 2],
        "rss_rate_rad_s": np.hypot(P, Q), "pitch_rad": pitch, "yaw_rad": yaw,
        "heading_rad": np.zeros(len(t)), "tilt_rad": c["tilt_rad"][keep],
        "cg_fraction": frac, "quat_x": quat[:, 0], "quat_y": quat[:, 1],
        "quat_z": quat[:, 2], "quat_w": quat[:, 3],
        "payload_speed_m_s": np.linalg.norm(v_pay, axis=1),
        **freq, "strouhal": np.full(len(t), ins.strouhal),
    }
    missing = set(COLUMNS) - set(cols)
    assert not missing, missing
    meta = {"reconstruction": True, "release_log_time_s": float(c["time_s"][0])}
    # the stored case: the system's, released as the test was (its state at the first
    # sample, NED velocity), so that its initial conditions describe the test
    deg = np.degrees
    case = case.with_overrides({
        "initial.altitude_m": float(cols["altitude_m"][0]),
        "initial.velocity_frame": "ned",
        "initial.velocity_m_s": [float(v) for v in v_cg[0]],
        "initial.pitch_deg": float(deg(pitch[0])), "initial.yaw_deg": float(deg(yaw[0])),
        "initial.heading_deg": 0.0, "initial.pitch_rate_deg_s": float(deg(Q[0])),
        "initial.yaw_rate_deg_s": float(deg(P[0])),
        "description": f"a test reconstructed with the system of {case.name} "
                       f"({case.description}); initial: the test's state at release"})
    traj = Trajectory({k: cols[k] for k in COLUMNS}, case, case.equations,
                      "impact" if end is not None else "end of log", None, meta)
    extra = {
        "time_s": t, "spin_rate_rad_s": c["spin_rate_rad_s"][keep],
        "sigma_tilt_rad": sig["sigma_tilt_rad"], "sigma_pitch_rad": sig["sigma_pitch_rad"],
        "sigma_yaw_rad": sig["sigma_yaw_rad"], "sigma_east_m": sig["sigma_east_m"],
        "sigma_north_m": sig["sigma_north_m"], "sigma_altitude_m": sig["sigma_altitude_m"],
        "sigma_velocity_east_m_s": sig["sigma_velocity_east_m_s"],
        "sigma_velocity_north_m_s": sig["sigma_velocity_north_m_s"],
        "sigma_velocity_up_m_s": sig["sigma_velocity_down_m_s"],
        "sigma_wind_east_m_s": sig_wind[:, 1], "sigma_wind_north_m_s": sig_wind[:, 0],
    }
    for ax_ in "xyz":
        extra[f"gyro_bias_{ax_}_rad_s"] = c[f"gyro_bias_{ax_}_rad_s"][keep]
        extra[f"accel_bias_{ax_}_m_s2"] = c[f"accel_bias_{ax_}_m_s2"][keep]
    return traj, extra


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def describe(est: Estimate, files: Sequence[str | Path], case_source: str) -> dict[str, str]:
    """The ``reconstruction`` metadata of a log: the sources with their SHA-256, the
    estimator and its settings, the events, the alignment, what was not observed."""
    ev, al = est.events, est.alignment
    return {
        "sources": ", ".join(f"{Path(f).name} (sha256 {_sha256(Path(f))})" for f in files),
        "source_paths": json.dumps([str(f) for f in files]),
        "source": est.source,
        "estimator": f"chuteviz {__version__}: error-state EKF (16 states) and "
                     "Rauch-Tung-Striebel smoother (docs/reconstruction.md)",
        "settings": json.dumps(asdict(est.settings), default=str),
        "case": case_source,
        "release_log_time_s": f"{ev.release_s:.6f}",
        "line_stretch_log_time_s": f"{ev.line_stretch_s:.6f}",
        "opening_load_m_s2": f"{ev.opening_load_m_s2:.3f}"
                             + (" (saturated: a lower bound)" if ev.opening_load_saturated
                                else ""),
        "alignment": al.how,
        "ground_height_m": f"{est.ground_height_m:.3f}",
        "measurements_used": json.dumps(dict(est.used)),
        "measurements_rejected": json.dumps(dict(est.rejected)),
        "not_observed": "; ".join(est.unobserved) or "none",
        "wind": "the CG's horizontal velocity plus the drag lag tau dv/dt (tau from the "
                "case's drag area and masses); vertical wind zero",
    }
