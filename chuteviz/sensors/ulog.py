"""A PX4 flight log (ULog, ``.ulg``): ``sensor_combined``, ``vehicle_gps_position`` (or
``sensor_gps``) and ``vehicle_air_data`` as a :class:`~chuteviz.sensors.log.SensorLog`
(docs/reconstruction.md, "ROS 2 MCAP and PX4 ULog").

Parsed with ``pyulog`` (the ``logs`` extra). Times are the messages' ``timestamp`` [µs since
boot], from the first message read.

* **sensor_combined**: ``accelerometer_m_s2`` (its own time:
  ``timestamp + accelerometer_timestamp_relative``) and ``gyro_rad``, in PX4's body frame,
  front-right-down. A vehicle recovered under a parachute hangs level, its z axis down the
  riser, so the default mounting is the 180° turn about x that takes front-right-down to the
  display frame (z up to the canopy): ``imu_mounting_euler_zyx_deg = (0, 0, 180)``.
* **GPS**: latitude and longitude, the ellipsoid height where logged (else the one above
  mean sea level), and the NED velocity; fixes of ``fix_type`` below 3 (no 3-D fix) left
  out. Both field layouts are read: degrees, metres (PX4 v1.14 on) and 1e-7 degrees,
  millimetres (before).
* **vehicle_air_data**: ``baro_pressure_pa``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from chuteviz.errors import DataFileError
from chuteviz.sensors.log import SensorLog

#: front-right-down hanging level, to the display frame
DEFAULT_MOUNTING = (0.0, 0.0, 180.0)
TOPICS = ("sensor_combined", "vehicle_gps_position", "sensor_gps", "vehicle_air_data")


def _first(log, name):
    found = [d for d in log.data_list if d.name == name]
    return min(found, key=lambda d: d.multi_id).data if found else None


def _gps(d) -> dict[str, np.ndarray] | None:
    if d is None:
        return None
    ok = d["fix_type"] >= 3 if "fix_type" in d else np.ones(len(d["timestamp"]), bool)
    if "latitude_deg" in d:
        lat, lon = d["latitude_deg"], d["longitude_deg"]
        alt = d["altitude_ellipsoid_m"] if "altitude_ellipsoid_m" in d else d["altitude_msl_m"]
    else:
        lat, lon = d["lat"] * 1e-7, d["lon"] * 1e-7
        alt = (d["alt_ellipsoid"] if "alt_ellipsoid" in d else d["alt"]) * 1e-3
    out = {"time_s": d["timestamp"] * 1e-6, "gps_lat_deg": lat, "gps_lon_deg": lon,
           "gps_alt_m": alt}
    if all(f"vel_{c}_m_s" in d for c in "ned"):
        for c in "ned":
            out[f"gps_vel_{c}_m_s"] = d[f"vel_{c}_m_s"]
    return {k: np.asarray(v, float)[ok] for k, v in out.items()}


def read(path: str | Path) -> SensorLog:
    """The sensor topics of a ULog (module docstring).

    Raises
    ------
    DataFileError
        If the file is not a ULog, has no ``sensor_combined``, or ``pyulog`` is missing.
    """
    path = Path(path)
    try:
        from pyulog import ULog
    except ImportError:
        raise DataFileError(f"{path}: reading a PX4 ULog needs pyulog: "
                            "pip install 'chuteviz[logs]'") from None
    try:
        log = ULog(str(path), list(TOPICS))
    except Exception as e:  # noqa: BLE001 - pyulog raises bare Exceptions on a bad file
        raise DataFileError(f"{path}: not a readable PX4 ULog ({e})") from None
    sc = _first(log, "sensor_combined")
    if sc is None:
        names = sorted({d.name for d in log.data_list}) or ["none"]
        raise DataFileError(f"{path}: no sensor_combined topic in this ULog (it has "
                            f"{', '.join(names[:8])}); the estimator needs the IMU's samples")
    t = sc["timestamp"] * 1e-6
    ta = t + sc.get("accelerometer_timestamp_relative", np.zeros(len(t))) * 1e-6
    streams = {
        "gyro": {"time_s": t, **{f"gyro_{c}_rad_s": sc[f"gyro_rad[{i}]"]
                                 for i, c in enumerate("xyz")}},
        "accel": {"time_s": ta, **{f"accel_{c}_m_s2": sc[f"accelerometer_m_s2[{i}]"]
                                   for i, c in enumerate("xyz")}},
    }
    gps = _gps(_first(log, "vehicle_gps_position") or _first(log, "sensor_gps"))
    if gps is not None and len(gps["time_s"]):
        streams["gps"] = gps
    air = _first(log, "vehicle_air_data")
    if air is not None:
        streams["baro"] = {"time_s": air["timestamp"] * 1e-6,
                           "pressure_pa": air["baro_pressure_pa"]}
    t0 = min(float(s["time_s"][0]) for s in streams.values())
    for s in streams.values():
        s["time_s"] = np.asarray(s["time_s"], float) - t0
    order = {k: np.argsort(s["time_s"], kind="stable") for k, s in streams.items()}
    streams = {k: {c: np.asarray(v, float)[order[k]] for c, v in s.items()}
               for k, s in streams.items()}
    sys_name = log.msg_info_dict.get("sys_name", "PX4")
    return SensorLog(streams, imu_mounting_euler_zyx_deg=DEFAULT_MOUNTING, name=path.stem,
                     source=f"PX4 ULog {path.name} ({sys_name}): "
                            + ", ".join(k for k in streams))
