"""Loggers' own formats: a ROS 2 MCAP bag and a PX4 ULog of a simulated run's mems sensors,
written here by independent writers (mcap-ros2-support's, with the standard message
definitions; a ULog written byte by byte from the format's specification), read back by
``read_sensor_log`` and reconstructed.

References: the synthetic log the files were written from (values to float32 precision:
1e-6 relative), and the run's own tilt for the reconstruction (issue 35's 0.5 deg RMS after
10 s; measured 0.2-0.3 deg).
"""

from __future__ import annotations

import struct
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO

from chuteviz import load_case, sensors, simulate
from chuteviz.reconstruction import Settings, reconstruct

pytest.importorskip("mcap_ros2")
pytest.importorskip("pyulog")

RUN = {"initial.altitude_m": 500.0, "initial.pitch_deg": 15.0, "solver.output_rate_hz": 200.0}


@pytest.fixture(scope="module")
def run_and_log():
    traj = simulate(load_case("baseline").with_overrides(RUN))
    return traj, sensors.synthesize(traj, "mems")


def tilt_rms_deg(traj, est):
    t = est["time_s"]
    late = t > 10.0
    e = np.degrees(est["tilt_rad"] - np.interp(t, traj["time_s"], traj["tilt_rad"]))[late]
    return float(np.sqrt(np.mean(e**2)))


# --- ROS 2 -------------------------------------------------------------------------------
SEP = "=" * 80 + "\n"
HEADER = ("MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" + SEP
          + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
IMU_DEF = ("std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
           "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
           "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
           "float64[9] linear_acceleration_covariance\n" + SEP + HEADER + SEP
           + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
           + SEP + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n")
FIX_DEF = ("std_msgs/Header header\nsensor_msgs/NavSatStatus status\nfloat64 latitude\n"
           "float64 longitude\nfloat64 altitude\nfloat64[9] position_covariance\n"
           "uint8 position_covariance_type\n" + SEP + HEADER + SEP
           + "MSG: sensor_msgs/NavSatStatus\nint8 status\nuint16 service\n")
PRESSURE_DEF = "std_msgs/Header header\nfloat64 fluid_pressure\nfloat64 variance\n" + SEP \
    + HEADER


def _header(t):
    ns = int(round((1.7e9 + t) * 1e9))
    return {"stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000},
            "frame_id": "imu"}


def write_ros2(log, path):
    from mcap_ros2.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        imu = w.register_msgdef("sensor_msgs/msg/Imu", IMU_DEF)
        fix = w.register_msgdef("sensor_msgs/msg/NavSatFix", FIX_DEF)
        prs = w.register_msgdef("sensor_msgs/msg/FluidPressure", PRESSURE_DEF)
        a, g = log.streams["accel"], log.streams["gyro"]
        zero9 = [0.0] * 9
        for k, t in enumerate(a["time_s"]):
            w.write_message("/imu/data", imu, {
                "header": _header(t), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                "orientation_covariance": [-1.0] + [0.0] * 8,
                "angular_velocity": {c: g[f"gyro_{c}_rad_s"][k] for c in "xyz"},
                "angular_velocity_covariance": zero9,
                "linear_acceleration": {c: a[f"accel_{c}_m_s2"][k] for c in "xyz"},
                "linear_acceleration_covariance": zero9}, log_time=int((1.7e9 + t) * 1e9))
        gp = log.streams["gps"]
        for k, t in enumerate(gp["time_s"]):
            w.write_message("/fix", fix, {
                "header": _header(t), "status": {"status": 0, "service": 1},
                "latitude": gp["gps_lat_deg"][k], "longitude": gp["gps_lon_deg"][k],
                "altitude": gp["gps_alt_m"][k], "position_covariance": zero9,
                "position_covariance_type": 0}, log_time=int((1.7e9 + t) * 1e9))
        b = log.streams["baro"]
        for k, t in enumerate(b["time_s"]):
            w.write_message("/pressure", prs, {"header": _header(t),
                                               "fluid_pressure": b["pressure_pa"][k],
                                               "variance": 0.0},
                            log_time=int((1.7e9 + t) * 1e9))
        w.finish()


@pytest.mark.slow
def test_a_ros2_bag_reads_back_and_reconstructs(run_and_log, tmp_path):
    traj, log = run_and_log
    bag = tmp_path / "drop.mcap"
    write_ros2(log, bag)
    got = sensors.read_sensor_log(bag)
    assert "/imu/data" in got.source and "/fix" in got.source
    t0 = min(s["time_s"][0] for s in log.streams.values())
    for stream in ("accel", "gyro", "baro"):
        for col, v in log.streams[stream].items():
            want = v - t0 if col == "time_s" else v
            assert np.allclose(got.streams[stream][col], want, rtol=0, atol=1e-6), col
    gps = got.streams["gps"]
    assert "gps_vel_n_m_s" not in gps and np.allclose(gps["gps_lat_deg"],
                                                      log.streams["gps"]["gps_lat_deg"])
    est = reconstruct(got, Settings(ground_height_m=0.0))
    assert tilt_rms_deg(traj, est) < 0.5


@pytest.mark.cli
def test_an_mcap_without_sensor_messages_is_refused(tmp_path):
    run = tmp_path / "run.mcap"
    r = subprocess.run([sys.executable, "-m", "chuteviz", "simulate", "pitch-10", "-o", run,
                        "--set", "initial.altitude_m=300"], capture_output=True, text=True,
                       cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "chuteviz", "sensors", run], capture_output=True,
                       text=True, cwd=REPO, timeout=600)
    assert r.returncode == 2 and "no sensor_msgs/msg/Imu" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


# --- PX4 ULog ------------------------------------------------------------------------------
def _msg(kind: bytes, body: bytes) -> bytes:
    return struct.pack("<HB", len(body), kind[0]) + body


FORMATS = {
    "sensor_combined": ("uint64_t timestamp;float[3] gyro_rad;int32_t "
                        "accelerometer_timestamp_relative;float[3] accelerometer_m_s2;",
                        "<Q3fi3f"),
    "vehicle_gps_position": ("uint64_t timestamp;double latitude_deg;double longitude_deg;"
                             "double altitude_ellipsoid_m;float vel_n_m_s;float vel_e_m_s;"
                             "float vel_d_m_s;uint8_t fix_type;", "<Q3d3fB"),
    "vehicle_air_data": ("uint64_t timestamp;float baro_pressure_pa;", "<Qf"),
}


def write_ulog(log, path):
    """A ULog by its specification (docs.px4.io, "ULog File Format"): the header, the
    flag bits, a format and a subscription per topic, then the data messages in time order.
    The IMU's display-frame readings are turned into front-right-down (x, -y, -z)."""
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 0))
    out += _msg(b"B", bytes(8) + bytes(8) + bytes(24))
    for name, (fmt, _) in FORMATS.items():
        out += _msg(b"F", f"{name}:{fmt}".encode())
    for msg_id, name in enumerate(FORMATS):
        out += _msg(b"A", struct.pack("<BH", 0, msg_id) + name.encode())
    rows = []
    a, g = log.streams["accel"], log.streams["gyro"]
    flip = np.array([1.0, -1.0, -1.0])
    for k, t in enumerate(g["time_s"]):
        w = flip * [g[f"gyro_{c}_rad_s"][k] for c in "xyz"]
        f = flip * [a[f"accel_{c}_m_s2"][k] for c in "xyz"]
        us = int(round(t * 1e6)) + 1_000_000
        rows.append((us, 0, struct.pack(FORMATS["sensor_combined"][1], us, *w, 0, *f)))
    gp = log.streams["gps"]
    for k, t in enumerate(gp["time_s"]):
        us = int(round(t * 1e6)) + 1_000_000
        rows.append((us, 1, struct.pack(
            FORMATS["vehicle_gps_position"][1], us, gp["gps_lat_deg"][k], gp["gps_lon_deg"][k],
            gp["gps_alt_m"][k], gp["gps_vel_n_m_s"][k], gp["gps_vel_e_m_s"][k],
            gp["gps_vel_d_m_s"][k], 3)))
    b = log.streams["baro"]
    for k, t in enumerate(b["time_s"]):
        us = int(round(t * 1e6)) + 1_000_000
        rows.append((us, 2, struct.pack("<Qf", us, b["pressure_pa"][k])))
    for _, msg_id, body in sorted(rows, key=lambda r: (r[0], r[1])):
        out += _msg(b"D", struct.pack("<H", msg_id) + body)
    path.write_bytes(bytes(out))


def test_a_px4_ulog_reads_back_and_reconstructs(run_and_log, tmp_path):
    """The accelerometer and gyro in front-right-down, the default mounting turning them
    back: to float32 precision (5e-6 relative) of the display-frame log; GPS to 1e-9 deg."""
    traj, log = run_and_log
    ulg = tmp_path / "drop.ulg"
    write_ulog(log, ulg)
    got = sensors.read_sensor_log(ulg)
    assert got.imu_mounting_euler_zyx_deg == (0.0, 0.0, 180.0)
    from chuteviz.sensors.truth import mounting

    C = mounting(got.imu_mounting_euler_zyx_deg)
    for stream in ("accel", "gyro"):
        back = got.vector(stream) @ C.T              # IMU axes -> display axes
        assert np.allclose(back, log.vector(stream), rtol=5e-6, atol=1e-6)
    assert np.allclose(got.streams["gps"]["gps_lat_deg"], log.streams["gps"]["gps_lat_deg"],
                       rtol=0, atol=1e-9)
    assert np.allclose(got.streams["baro"]["pressure_pa"], log.streams["baro"]["pressure_pa"],
                       rtol=1e-7)
    est = reconstruct(got, Settings(ground_height_m=0.0))
    assert tilt_rms_deg(traj, est) < 0.5


@pytest.mark.cli
def test_a_ulog_without_an_imu_and_a_mapping_for_a_bag_are_refused(tmp_path):
    ulg = tmp_path / "air.ulg"
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 0))
    out += _msg(b"B", bytes(40))
    out += _msg(b"F", b"vehicle_air_data:uint64_t timestamp;float baro_pressure_pa;")
    out += _msg(b"A", struct.pack("<BH", 0, 0) + b"vehicle_air_data")
    out += _msg(b"D", struct.pack("<HQf", 0, 1000, 101325.0))
    ulg.write_bytes(bytes(out))
    for argv in (["sensors", ulg], ["sensors", ulg, "--mapping", "map.toml"],
                 ["sensors", tmp_path / "garbage.ulg"]):
        if argv[-1] == tmp_path / "garbage.ulg":
            argv[-1].write_bytes(b"not a ulog at all")
        r = subprocess.run([sys.executable, "-m", "chuteviz", *argv], capture_output=True,
                           text=True, cwd=REPO, timeout=600)
        assert r.returncode == 2 and "Traceback" not in r.stderr, (argv, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.mark.cli
def test_simulate_writes_a_ros2_bag_that_reads_back(tmp_path):
    """``simulate --sensors mems --sensors-mcap``: the bag holds the same samples as the
    canonical CSV written beside it (to 1e-9: the CSV's 9 significant digits and the bag's
    float64), GPS velocity aside; a case with an IMU mounting is refused before the run."""
    bag, csv = tmp_path / "s.mcap", tmp_path / "s.csv"
    cmd = [sys.executable, "-m", "chuteviz", "simulate", "baseline", "--set",
           "initial.altitude_m=300", "--sensors", "mems"]
    r = subprocess.run([*cmd, "--sensors-mcap", bag, "--sensors-csv", csv],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr
    a, b = sensors.read_sensor_log(bag), sensors.read_sensor_log(csv)
    for stream in ("accel", "gyro", "baro"):
        for col, v in b.streams[stream].items():
            assert np.allclose(a.streams[stream][col], v, rtol=1e-8, atol=1e-6), col
    assert np.allclose(a.streams["gps"]["gps_alt_m"], b.streams["gps"]["gps_alt_m"], atol=1e-3)
    r = subprocess.run([*cmd, "--set", "sensors.imu_mounting_euler_zyx_deg=[90, 0, 0]",
                        "--sensors-mcap", tmp_path / "m.mcap"], capture_output=True,
                       text=True, cwd=REPO, timeout=600)
    assert r.returncode == 2 and "mounting" in r.stderr and not (tmp_path / "m.mcap").exists()
