"""A ROS 2 bag recorded as MCAP: ``sensor_msgs/msg/Imu``, ``NavSatFix`` and
``FluidPressure`` as a :class:`~chuteviz.sensors.log.SensorLog`, read (:func:`read`) and
written (:func:`write`, ``chuteviz simulate --sensors-mcap``) (docs/reconstruction.md,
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

:func:`write` writes the three on ``/imu``, ``/fix`` and ``/pressure`` with the standard
message definitions (ROS 2 Humble), stamped from the log's time 0 at the Unix epoch plus
the case's release time. NavSatFix has no velocity, so a log's GPS velocity is not written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from chuteviz.errors import ChutevizError, DataFileError
from chuteviz.overwrite import atomic, claim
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


_SEP = "=" * 80 + "\n"
_HEADER = ("MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" + _SEP
           + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
#: the message definitions (sensor_msgs, std_msgs, geometry_msgs, builtin_interfaces of ROS 2
#: Humble), each with its dependencies, as MCAP's ros2msg encoding carries them
DEFINITIONS = {
    IMU: ("std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
          "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
          "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
          "float64[9] linear_acceleration_covariance\n" + _SEP + _HEADER + _SEP
          + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
          + _SEP + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"),
    FIX: ("std_msgs/Header header\nsensor_msgs/NavSatStatus status\nfloat64 latitude\n"
          "float64 longitude\nfloat64 altitude\nfloat64[9] position_covariance\n"
          "uint8 position_covariance_type\n" + _SEP + _HEADER + _SEP
          + "MSG: sensor_msgs/NavSatStatus\nint8 status\nuint16 service\n"),
    PRESSURE: ("std_msgs/Header header\nfloat64 fluid_pressure\nfloat64 variance\n" + _SEP
               + _HEADER),
}


def write(log: SensorLog, path: str | Path, *, epoch_ns: int = 0,
          overwrite: bool = False) -> Path:
    """The log as a ROS 2 MCAP bag (module docstring); ``epoch_ns`` is the Unix time of the
    log's time 0. An existing file is replaced only with ``overwrite``."""
    path = Path(path)
    try:
        from mcap_ros2.writer import Writer
    except ImportError:
        raise ChutevizError(f"{path}: writing a ROS 2 MCAP needs mcap-ros2-support: "
                            "pip install 'chuteviz[logs]'") from None
    if any(log.imu_mounting_euler_zyx_deg) or any(log.imu_position_m):
        raise ChutevizError(f"{path}: a ROS 2 bag does not carry the IMU's mounting and "
                            "position; write this log as the canonical CSV, whose header does")
    claim([path], overwrite=overwrite)
    rows = []
    s = log.streams
    if "accel" in s and "gyro" in s:
        g, acc = log.vector("gyro"), log.at("accel", s["gyro"]["time_s"])
        for t, w, f in zip(s["gyro"]["time_s"], g, acc):
            rows.append((t, "/imu", IMU, {
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                "orientation_covariance": [-1.0] + [0.0] * 8,      # REP 145: not given
                "angular_velocity": dict(zip("xyz", w.tolist())),
                "angular_velocity_covariance": [0.0] * 9,
                "linear_acceleration": dict(zip("xyz", f.tolist())),
                "linear_acceleration_covariance": [0.0] * 9}))
    if "gps" in s:
        gp = s["gps"]
        for k, t in enumerate(gp["time_s"]):
            rows.append((t, "/fix", FIX, {
                "status": {"status": 0, "service": 1}, "latitude": float(gp["gps_lat_deg"][k]),
                "longitude": float(gp["gps_lon_deg"][k]), "altitude": float(gp["gps_alt_m"][k]),
                "position_covariance": [0.0] * 9, "position_covariance_type": 0}))
    if "baro" in s:
        for t, p in zip(s["baro"]["time_s"], s["baro"]["pressure_pa"]):
            rows.append((t, "/pressure", PRESSURE, {"fluid_pressure": float(p),
                                                    "variance": 0.0}))
    rows.sort(key=lambda r: r[0])
    with atomic(path) as tmp, open(tmp, "wb") as f:
        w = Writer(f)
        schemas = {k: w.register_msgdef(k, d) for k, d in DEFINITIONS.items()}
        for t, topic, kind, msg in rows:
            ns = epoch_ns + int(round(t * 1e9))
            msg["header"] = {"stamp": {"sec": ns // 1_000_000_000,
                                       "nanosec": ns % 1_000_000_000},
                             "frame_id": "imu" if kind == IMU else topic[1:]}
            w.write_message(topic, schemas[kind], msg, log_time=ns, publish_time=ns)
        w.finish()
    return path
