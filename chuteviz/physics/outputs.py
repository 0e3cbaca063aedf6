"""The names of the compiled kernel's outputs: the columns of every trajectory.

A plain module (no numba), so that reading a log or a table needs only these names, not the
kernel. Units are in the names; frames and sign conventions are in
:mod:`chuteviz.simulation.trajectory`.
"""

#: Quantities the right-hand side derives at each state (``aux``), in slot order.
AUX_NAMES = ("altitude_m", "canopy_altitude_m", "payload_altitude_m", "density_kg_m3",
             "speed_of_sound_m_s", "viscosity_pa_s", "temperature_k", "airspeed_m_s",
             "total_angle_of_attack_rad", "dynamic_pressure_pa", "mach", "reynolds",
             "apparent_mass_kg", "payload_to_cg_m", "canopy_to_cg_m", "total_inertia_kg_m2",
             "wind_east_m_s", "wind_north_m_s", "wind_up_m_s", "air_path_m")

#: Output columns written for every sample, in order.
OUTPUT_NAMES = (
    "time_s",
    # state (the attitude is in quat_*, positions in cg_*/altitude_m)
    "u_m_s", "v_m_s", "w_m_s", "yaw_rate_rad_s", "pitch_rate_rad_s", "shedding_phase_rad",
) + AUX_NAMES + (
    # geometry and kinematics derived at output time
    "cg_east_m", "cg_north_m",
    "canopy_east_m", "canopy_north_m",
    "payload_east_m", "payload_north_m",
    "velocity_east_m_s", "velocity_north_m_s", "velocity_up_m_s", "descent_rate_m_s",
    "rss_rate_rad_s", "pitch_rad", "yaw_rad", "heading_rad", "tilt_rad", "cg_fraction",
    "quat_x", "quat_y", "quat_z", "quat_w", "payload_speed_m_s",
    # vortex-shedding resonance along the trajectory (seed IV.B, at the actual airspeed)
    "natural_frequency_ivb_hz", "natural_frequency_5dof_hz", "natural_frequency_hz",
    "pvs_frequency_hz", "frequency_margin_pct", "strouhal",
)

#: The columns a metrics-only run computes and keeps (``simulate(..., metrics_only=True)``, what
#: a sweep runs when it saves no logs): those :func:`chuteviz.studies.case_metrics.case_metrics`
#: reads, and those the linear f_n of the margin is filled from. The kernel leaves the others
#: out (the Euler angles' trigonometry, the f_n the margin does not use, and copying the other
#: 36 columns out of its tile): 11 % of a Monte Carlo case's kernel time, measured in one
#: process, interleaved. tests/test_sweeps.py checks that the columns kept and the metrics
#: are the full run's to the bit.
METRIC_OUTPUTS = (
    "time_s", "altitude_m", "airspeed_m_s", "total_angle_of_attack_rad", "dynamic_pressure_pa",
    "payload_to_cg_m", "canopy_to_cg_m", "canopy_east_m", "canopy_north_m", "payload_east_m",
    "payload_north_m", "rss_rate_rad_s", "tilt_rad", "cg_fraction", "payload_speed_m_s",
    "natural_frequency_hz", "pvs_frequency_hz", "frequency_margin_pct",
)
