"""What ideal instruments on the payload read during a simulated run: the truth the
synthetic sensors add their errors to (:mod:`chuteviz.sensors.synthesize`).

Everything is derived from the trajectory's own columns, so that it is consistent with the
positions, velocities and attitude the trajectory reports (what a reconstruction is compared
against):

* **Frames.** The IMU frame is the display frame of ``/tf`` (x_d = y_b, y_d = x_b,
  z_d = -z_b: z from the payload up the symmetry axis to the canopy), rotated by the case's
  ``sensors.imu_mounting_euler_zyx_deg``: ``v_display = C v_imu`` with
  ``C = Rz(psi) Ry(theta) Rx(phi)``. World vectors are north-east-down (NED).
* **The IMU point** is the payload CG plus ``sensors.imu_position_m`` (display axes). Its
  lever from the system CG is ``w = (0, 0, -L_p) + r_imu`` in display axes, where L_p (the
  ``payload_to_cg_m`` column) changes with the apparent mass. Its acceleration is
  ``a = a_cg + R (alpha x w + omega x (omega x w) + 2 omega x w' + w'')``, with the CG's
  acceleration, the body rate's derivative alpha and L_p's derivatives taken by second-order
  central differences of the velocity, rate and L_p columns (``numpy.gradient``): one
  difference of smooth columns, never two of positions.
* **Specific force**, what an accelerometer reads: ``f = a - g``, g = (0, 0, g) NED, in IMU
  axes. **Angular rate**: the body rate (P, Q, 0) of the 5-DOF model (no spin about the
  axis), in IMU axes.
* **Static pressure** at the IMU point's height, from the case's atmosphere model.
* **GPS**: the payload CG's NED position about the ground point below release, and its NED
  velocity (the antenna at the payload CG).

References
----------
.. [1] P. D. Groves, Principles of GNSS, Inertial, and Multisensor Integrated Navigation
   Systems, 2nd ed., Artech House, 2013, chapter 2 (specific force, lever arms).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from chuteviz.simulation.packing import atmosphere_for, gravity_for
from chuteviz.simulation.trajectory import Trajectory, require_trajectory

#: NED from ENU: (e, n, u) -> (n, e, -u) (a proper rotation).
NED_FROM_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def mounting(euler_zyx_deg) -> np.ndarray:
    """The IMU axes in display axes, ``C = Rz(psi) Ry(theta) Rx(phi)`` (``v_display =
    C v_imu``), from z-y-x Euler angles [deg]."""
    return Rotation.from_euler("ZYX", euler_zyx_deg, degrees=True).as_matrix()


@dataclass(frozen=True, eq=False)
class Truth:
    """Ideal readings at the trajectory's samples (arrays of one length, read-only)."""

    time_s: np.ndarray = field(repr=False)
    specific_force_m_s2: np.ndarray = field(repr=False)   # (n, 3), IMU axes
    angular_rate_rad_s: np.ndarray = field(repr=False)    # (n, 3), IMU axes
    pressure_pa: np.ndarray = field(repr=False)           # at the IMU point
    position_ned_m: np.ndarray = field(repr=False)        # (n, 3), payload CG
    velocity_ned_m_s: np.ndarray = field(repr=False)      # (n, 3), payload CG
    imu_to_ned: np.ndarray = field(repr=False)            # (n, 3, 3), v_ned = R v_imu
    ground_elevation_m: float = 0.0

    def __post_init__(self):
        for f in ("time_s", "specific_force_m_s2", "angular_rate_rad_s", "pressure_pa",
                  "position_ned_m", "velocity_ned_m_s", "imu_to_ned"):
            getattr(self, f).setflags(write=False)


def _cross(a, b):
    return np.cross(a, b, axis=-1)


def truth(traj: Trajectory) -> Truth:
    """The ideal instrument readings of a run, at its samples (see the module docstring).

    A reading between samples is their linear interpolation, so the run's output rate should
    be at least the IMU's (``chuteviz simulate --sensors`` sees to it).

    References
    ----------
    .. [1] P. D. Groves, Principles of GNSS, Inertial, and Multisensor Integrated Navigation
       Systems, 2nd ed., Artech House, 2013, chapter 2 (specific force, lever arms).
    """
    c = require_trajectory(traj, "sensors.truth").columns
    case = traj.case
    t = np.asarray(c["time_s"])
    if len(t) < 3:
        raise ValueError("sensor truth needs at least 3 samples of a run")
    s = case.sensors
    display_to_ned = NED_FROM_ENU @ Rotation.from_quat(
        np.column_stack([c["quat_x"], c["quat_y"], c["quat_z"], c["quat_w"]])).as_matrix()
    imu_axes = mounting(s.imu_mounting_euler_zyx_deg)
    imu_to_ned = display_to_ned @ imu_axes
    # body rate (P, Q, 0) in display axes: (Q, P, 0)
    omega = np.column_stack([c["pitch_rate_rad_s"], c["yaw_rate_rad_s"], np.zeros_like(t)])
    alpha = np.gradient(omega, t, axis=0, edge_order=2)
    l_p = np.asarray(c["payload_to_cg_m"])
    dl_p = np.gradient(l_p, t, edge_order=2)
    ddl_p = np.gradient(dl_p, t, edge_order=2)
    zeros = np.zeros_like(t)
    r_imu = np.asarray(s.imu_position_m, dtype=float)
    w = np.column_stack([zeros, zeros, -l_p]) + r_imu
    dw = np.column_stack([zeros, zeros, -dl_p])
    ddw = np.column_stack([zeros, zeros, -ddl_p])
    v_cg = np.column_stack([c["velocity_north_m_s"], c["velocity_east_m_s"],
                            -np.asarray(c["velocity_up_m_s"])])
    a_cg = np.gradient(v_cg, t, axis=0, edge_order=2)
    rel_acc = (_cross(alpha, w) + _cross(omega, _cross(omega, w)) + 2.0 * _cross(omega, dw)
               + ddw)
    a_imu = a_cg + np.einsum("nij,nj->ni", display_to_ned, rel_acc)
    f_ned = a_imu - np.array([0.0, 0.0, gravity_for(case)])
    ned_to_imu = np.transpose(imu_to_ned, (0, 2, 1))
    specific_force = np.einsum("nij,nj->ni", ned_to_imu, f_ned)
    rate = omega @ imu_axes      # C^T omega, row by row
    # the payload CG: position from its columns, velocity as the CG's plus the lever's rate
    w_p = np.column_stack([zeros, zeros, -l_p])
    v_p = v_cg + np.einsum("nij,nj->ni", display_to_ned, _cross(omega, w_p) + dw)
    p_p = np.column_stack([c["payload_north_m"], c["payload_east_m"],
                           -np.asarray(c["payload_altitude_m"])])
    down_of_lever = np.einsum("nij,j->ni", display_to_ned, r_imu)[:, 2]
    h_imu = np.asarray(c["payload_altitude_m"]) - down_of_lever + case.ground_elevation_m
    model = atmosphere_for(case)
    # at ground contact the IMU may be a hair below the ground (the event's tolerance, or its
    # lever below the payload): held at the model's floor there
    pressure = model(np.clip(h_imu, *model.altitude_range_m)).pressure_pa
    return Truth(t.copy(), specific_force, rate, np.asarray(pressure, dtype=float).copy(),
                 p_p, v_p, imu_to_ned, case.ground_elevation_m)
