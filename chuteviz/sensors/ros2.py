"""A ROS 2 bag recorded as MCAP: ``sensor_msgs/msg/Imu``, ``NavSatFix`` and
``FluidPressure`` as a :class:`~chuteviz.sensors.log.SensorLog` (docs/reconstruction.md,
"ROS 2 MCAP and PX4 ULog").

Decoded with ``mcap-ros2-support`` (the ``logs`` extra). Each message's time is its header
stamp (the sensor's), or the log time where the stamp is zero. For each type, the topic with
the most messages is read, and any other is named in :data:`SensorLog.source`.

* **Imu**: ``linear_acceleration`` is the specific force and ``angular_velocity`` the rate,
  in the message's frame (REP 145). That frame is taken as the display frame (z up the riser
  to the canopy) unless a mounting is given: a ROS body frame (REP 103: x forward, y left,
  z up) on a payload hanging level is just that.
* **NavSatFix**: latitude, longitude and altitude (WGS-84), fixes with ``status.status`` < 0
  (no fix) left out. NavSatFix has no velocity.
* **FluidPressure**: ``fluid_pressure`` [Pa].
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from chuteviz.errors import DataFileError
from chuteviz.sensors.log import SensorLog

IMU = "sensor_msgs/msg/Imu"
FIX = "sensor_msgs/msg/NavSatFix"
PRESSURE = "sensor_msgs/msg/FluidPressure"
TYPES = (IMU, FIX, PRESSURE)


def _stamp(msg, log_time_ns: int) -> float:
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return (ns if ns > 0 else log_time_ns) * 1e-9


def read(path: str | Path) -> SensorLog:
    """The sensor messages of a ROS 2 MCAP (module docstring).

    Raises
    ------
    DataFileError
        If the file has none of the three types, or ``mcap-ros2-support`` is missing.
    """
    path = Path(path)
    try:
        from mcap.exceptions import McapError
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory
    except ImportError:
        raise DataFileError(f"{path}: reading a ROS 2 MCAP needs mcap-ros2-support: "
                            "pip install 'chuteviz[logs]'") from None
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise DataFileError(f"{path}: the MCAP has no summary section (cut short?); "
                                    "recover it with 'mcap recover' first")
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            by_type: dict[str, list[tuple[int, str]]] = {}
            for cid, ch in summary.channels.items():
                schema = summary.schemas.get(ch.schema_id)
                if schema is not None and schema.name in TYPES and ch.message_encoding == "cdr":
                    by_type.setdefault(schema.name, []).append((counts.get(cid, 0), ch.topic))
            if not by_type:
                found = sorted({s.name for s in summary.schemas.values()}) or ["none"]
                raise DataFileError(
                    f"{path}: no {', '.join(TYPES)} messages in this MCAP (its schemas: "
                    f"{', '.join(found[:6])}); a chuteviz run log is read by 'chuteviz info', "
                    "not as a sensor log")
            topics = {t: max(v)[1] for t, v in by_type.items()}
            others = [topic for t, v in by_type.items() for _, topic in v if topic != topics[t]]
            rows: dict[str, list] = {IMU: [], FIX: [], PRESSURE: []}
            f.seek(0)
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            kind = {topic: t for t, topic in topics.items()}
            for _, channel, message, msg in reader.iter_decoded_messages(
                    topics=list(kind), log_time_order=True):
                t = _stamp(msg, message.log_time)
                k = kind[channel.topic]
                if k == IMU:
                    a, w = msg.linear_acceleration, msg.angular_velocity
                    rows[IMU].append((t, a.x, a.y, a.z, w.x, w.y, w.z))
                elif k == FIX:
                    if msg.status.status >= 0:
                        rows[FIX].append((t, msg.latitude, msg.longitude, msg.altitude))
                else:
                    rows[PRESSURE].append((t, msg.fluid_pressure))
    except (McapError, OSError, ValueError, KeyError, EOFError) as e:
        raise DataFileError(f"{path}: not a readable ROS 2 MCAP ({e})") from None
    streams = {}
    if rows[IMU]:
        a = np.array(sorted(rows[IMU]))
        streams["accel"] = {"time_s": a[:, 0], "accel_x_m_s2": a[:, 1],
                            "accel_y_m_s2": a[:, 2], "accel_z_m_s2": a[:, 3]}
        streams["gyro"] = {"time_s": a[:, 0], "gyro_x_rad_s": a[:, 4],
                           "gyro_y_rad_s": a[:, 5], "gyro_z_rad_s": a[:, 6]}
    if rows[FIX]:
        g = np.array(sorted(rows[FIX]))
        streams["gps"] = {"time_s": g[:, 0], "gps_lat_deg": g[:, 1], "gps_lon_deg": g[:, 2],
                          "gps_alt_m": g[:, 3]}
    if rows[PRESSURE]:
        p = np.array(sorted(rows[PRESSURE]))
        streams["baro"] = {"time_s": p[:, 0], "pressure_pa": p[:, 1]}
    t0 = min(s["time_s"][0] for s in streams.values())
    for s in streams.values():
        s["time_s"] = s["time_s"] - t0
    used = ", ".join(f"{topic} ({t.rsplit('/', 1)[-1]})" for t, topic in topics.items())
    source = f"ROS 2 MCAP {path.name}: {used}" + (
        f"; not read: {', '.join(others)}" if others else "")
    return SensorLog(streams, name=path.stem, source=source)
