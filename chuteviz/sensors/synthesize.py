"""Sensors on a simulated run: what the instruments of a drop test of the case would have
logged, for tests with a known truth (docs/reconstruction.md).

The truth at each instrument's sample instants (:mod:`chuteviz.sensors.truth`,
interpolated between the run's samples) plus the errors of the case's sensor grade
(:mod:`chuteviz.sensors.error_model`). Every random draw comes from the case's
``sensors.seed``: one :class:`numpy.random.SeedSequence` child per instrument (gyro,
accelerometer, barometer, GPS), so that changing one instrument's errors leaves the others'
draws alone.
"""

from __future__ import annotations

import numpy as np

from chuteviz.errors import CaseError
from chuteviz.sensors import error_model as em
from chuteviz.sensors.geodesy import ned_to_geodetic
from chuteviz.sensors.grades import Grade, load_grade
from chuteviz.sensors.log import STREAMS, SensorLog, at
from chuteviz.sensors.truth import truth
from chuteviz.simulation.trajectory import Trajectory, require_trajectory

#: The instruments, in the order their generators are spawned.
INSTRUMENTS = ("gyro", "accel", "baro", "gps")


def grade_of(traj: Trajectory, grade: str | Grade | None = None) -> Grade:
    """The grade to use: ``grade`` (a :class:`Grade`, a name or a file), else the case's."""
    if isinstance(grade, Grade):
        return grade
    spec = grade or traj.case.sensors.grade
    if not spec:
        raise CaseError("sensors.grade", "no sensors: give a grade (mems, tactical or a grade "
                        "file), e.g. --sensors mems")
    return load_grade(spec)


def synthesize(traj: Trajectory, grade: str | Grade | None = None) -> SensorLog:
    """The sensor log of a simulated run, with the case's ``[sensors]`` (or ``grade``).

    Each instrument samples at its grade's rate from the run's first to its last sample.
    The run's own output rate should be at least the fastest instrument's (the truth is
    interpolated linearly between its samples).

    Raises
    ------
    CaseError
        If no grade is given and the case has none.
    """
    case = require_trajectory(traj, "synthesize").case
    g = grade_of(traj, grade)
    tr = truth(traj)
    s = case.sensors
    rngs = dict(zip(INSTRUMENTS, (np.random.default_rng(c) for c in
                                  np.random.SeedSequence(s.seed).spawn(len(INSTRUMENTS)))))
    t0, t1 = float(tr.time_s[0]), float(tr.time_s[-1])
    streams: dict[str, dict[str, np.ndarray]] = {}
    for name, values in (("gyro", tr.angular_rate_rad_s), ("accel", tr.specific_force_m_s2)):
        e = getattr(g, name)
        stamps, instants = em.sample_times(t0, t1, e.rate_hz, e.jitter_s, 0.0, e.dropout,
                                           rngs[name])
        y, _ = em.triad(at(values, tr.time_s, instants), e, rngs[name])
        streams[name] = {"time_s": stamps, **dict(zip(STREAMS[name], y.T))}
    b = g.baro
    stamps, instants = em.sample_times(t0, t1, b.rate_hz, b.jitter_s, 0.0, b.dropout,
                                       rngs["baro"])
    streams["baro"] = {"time_s": stamps, "pressure_pa": em.barometer(
        np.interp(instants, tr.time_s, tr.pressure_pa), b, rngs["baro"])}
    e = g.gps
    stamps, instants = em.sample_times(t0, t1, e.rate_hz, e.jitter_s, e.latency_s, e.dropout,
                                       rngs["gps"])
    pos, vel = em.gps(at(tr.position_ned_m, tr.time_s, instants),
                      at(tr.velocity_ned_m_s, tr.time_s, instants), e, rngs["gps"])
    lat, lon, h = ned_to_geodetic(pos, s.gps_reference_lat_lon_deg, tr.ground_elevation_m)
    streams["gps"] = {"time_s": stamps, "gps_lat_deg": lat, "gps_lon_deg": lon, "gps_alt_m": h,
                      "gps_vel_n_m_s": vel[:, 0], "gps_vel_e_m_s": vel[:, 1],
                      "gps_vel_d_m_s": vel[:, 2]}
    ranges = {k: getattr(g, k).range for k in ("accel", "gyro") if getattr(g, k).range > 0}
    return SensorLog(streams, tuple(s.imu_mounting_euler_zyx_deg), tuple(s.imu_position_m),
                     tuple(s.gps_reference_lat_lon_deg), ranges,
                     name=f"{case.name} ({g.name} sensors, seed {s.seed})",
                     source=f"SYNTHETIC, not flight data: chuteviz sensors of grade {g.name} "
                            f"on a simulated run of {case.name}")
