"""Sensors on a simulated run, and sensor logs read back (docs/reconstruction.md).

The references: the steady-descent limit (an accelerometer reads +g up the riser, a gyro
reads nothing); an independent derivation of the IMU's readings in this file (its position
differenced twice, its rate from the attitude matrices' differences), against the truth's
lever-arm formulas; the error model's own definitions checked by their sample statistics
(each tolerance a few standard errors of the statistic, stated where it is used); WGS-84's
meridian radius of curvature.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO, write_constant_atmosphere
from scipy.spatial.transform import Rotation

from chuteviz import load_case, sensors, simulate
from chuteviz.errors import CaseError, DataFileError
from chuteviz.sensors import error_model as em
from chuteviz.sensors.geodesy import A_M, E2, geodetic_to_ned, ned_to_geodetic
from chuteviz.sensors.grades import GpsErrors, TriadErrors
from chuteviz.sensors.truth import NED_FROM_ENU, truth
from chuteviz.simulation.packing import gravity_for

G0 = 9.80665
#: A swinging descent from 800 m, sampled at 200 Hz: pitch 20 deg, yaw 8 deg, a turning start.
SWING = {"initial.altitude_m": 800.0, "initial.velocity_m_s": [0.0, 0.0, 20.0],
         "initial.pitch_deg": 20.0, "initial.yaw_deg": 8.0, "initial.yaw_rate_deg_s": 3.0,
         "solver.output_rate_hz": 200.0}
LEVER = {"sensors.imu_position_m": [0.3, -0.2, 0.5],
         "sensors.imu_mounting_euler_zyx_deg": [30.0, -10.0, 5.0]}


@pytest.fixture(scope="module")
def swing():
    return simulate(load_case("baseline").with_overrides({**SWING, **LEVER}))


@pytest.fixture(scope="module")
def settled(tmp_path_factory):
    """Released vertical into air of one density: after the settling, a steady descent
    (in a real atmosphere the air thickens on the way down and the descent slows by
    v^2 / 2H, 2e-3 m/s2 here)."""
    air = write_constant_atmosphere(tmp_path_factory.mktemp("air") / "air.csv", 1.2)
    return simulate(load_case("baseline").with_overrides(
        {"atmosphere": str(air), "initial.altitude_m": 300.0,
         "initial.velocity_m_s": [0.0, 0.0, 6.5], "solver.output_rate_hz": 200.0}))


# ---- the truth --------------------------------------------------------------------------


def test_a_settled_descent_reads_plus_g_along_the_riser_and_no_rate(settled):
    """Steady descent: drag balances weight, so the specific force is g up the symmetry
    axis (display z), 0 across it, and the body does not turn. Tolerance 1e-3 m/s2 (0.01 %
    of g; the settling from the release speed is over after 30 s)."""
    tr = truth(settled)
    late = tr.time_s > 30.0
    f = tr.specific_force_m_s2[late]
    g = gravity_for(settled.case)
    assert np.max(np.abs(f[:, 2] - g)) < 1e-3
    assert np.max(np.abs(f[:, :2])) < 1e-9
    assert np.max(np.abs(tr.angular_rate_rad_s[late])) < 1e-12


def test_the_imu_readings_match_an_independent_derivation(swing):
    """Specific force from the IMU point's position differenced twice (the payload CG's
    position column plus the lever rotated to NED), and the rate from R^T dR/dt of the
    attitude matrices, against the truth's lever-arm formulas with the velocity and rate
    columns. Tolerances: 2e-3 m/s2 and 1e-4 rad/s (0.006 deg/s), the second differences'
    truncation at 200 Hz; the mems noise per sample is 0.03 m/s2 and 0.1 deg/s."""
    c = swing.columns
    t = np.asarray(c["time_s"])
    tr = truth(swing)
    R = NED_FROM_ENU @ Rotation.from_quat(np.column_stack(
        [c["quat_x"], c["quat_y"], c["quat_z"], c["quat_w"]])).as_matrix()
    C = Rotation.from_euler("ZYX", LEVER["sensors.imu_mounting_euler_zyx_deg"],
                            degrees=True).as_matrix()
    r = np.asarray(LEVER["sensors.imu_position_m"])
    p = np.column_stack([c["payload_north_m"], c["payload_east_m"],
                         -np.asarray(c["payload_altitude_m"])]) + R @ r
    h = t[1] - t[0]
    acc = (p[2:] - 2.0 * p[1:-1] + p[:-2]) / h**2
    f_ned = acc - [0.0, 0.0, gravity_for(swing.case)]
    f_imu = np.einsum("nji,nj->ni", R[1:-1] @ C, f_ned)
    dR = (R[2:] - R[:-2]) / (2.0 * h)
    W = np.einsum("nji,njk->nik", R[1:-1], dR)            # skew(omega), display axes
    omega = np.column_stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]]) @ C
    inner = slice(5, -5)
    assert np.max(np.abs(f_imu - tr.specific_force_m_s2[1:-1])[inner]) < 2e-3
    assert np.max(np.abs(omega - tr.angular_rate_rad_s[1:-1])[inner]) < 1e-4
    # and the swing is real: the rates and the lateral force are far above those tolerances
    assert np.max(np.abs(tr.angular_rate_rad_s)) > 0.1
    assert np.max(np.abs(tr.specific_force_m_s2[:, :2])) > 0.5


def test_the_pressure_is_the_atmosphere_at_the_imu(swing):
    """US 1976 at the IMU's height: 95 461 Pa at 500 m (NASA-TM-X-74335, Table I)."""
    from chuteviz.simulation.packing import atmosphere_for

    tr = truth(swing)
    assert abs(float(atmosphere_for(swing.case)(np.array([500.0])).pressure_pa[0]) - 95461.0) < 1.0
    h = tr.position_ned_m[:, 2] * -1.0
    assert np.all(np.diff(tr.pressure_pa[h > 20]) [::200] != 0)
    lo, hi = tr.pressure_pa.min(), tr.pressure_pa.max()
    assert 101325.0 * 0.9 < lo < hi < 101325.0 + 1.0


# ---- the error model ----------------------------------------------------------------------


def test_white_noise_has_its_density_times_root_rate():
    """n = 200 000 samples: the standard error of a standard deviation is 1/sqrt(2n) =
    0.16 %; tolerance 1 %."""
    e = TriadErrors(rate_hz=200.0, noise_density=1.234134e-4)
    y, _ = em.triad(np.zeros((200_000, 3)), e, np.random.default_rng(1))
    expected = 0.1 * np.pi / 180.0      # issue 35: 0.1 deg/s per sample at 200 Hz
    assert np.allclose(y.std(axis=0), expected, rtol=0.01)


def test_constant_bias_scale_and_misalignment_are_drawn_once_per_run():
    """Across 400 runs each error's sample standard deviation is within 15 % of its
    1-sigma (standard error 3.5 %; 4 sigma), and within a run it does not change."""
    e = TriadErrors(rate_hz=100.0, bias=0.05, scale_factor=0.01, misalignment=0.002)
    truth_x = np.tile([10.0, 0.0, 0.0], (50, 1))
    biases, gains, mis = [], [], []
    for seed in range(400):
        rng = np.random.default_rng(seed)
        y0, _ = em.triad(np.zeros((50, 3)), e, rng)
        assert np.ptp(y0, axis=0).max() == 0.0        # constant within the run
        y1, _ = em.triad(truth_x, e, np.random.default_rng(seed))
        biases.append(y0[0])
        gains.append((y1[0, 0] - y0[0, 0]) / 10.0 - 1.0)
        mis.append((y1[0, 1:] - y0[0, 1:]) / 10.0)
    assert np.allclose(np.std(biases, axis=0), 0.05, rtol=0.15)
    assert abs(np.std(gains) - 0.01) < 0.0015
    assert np.allclose(np.std(mis, axis=0), 0.002, rtol=0.15)


def test_the_bias_walk_grows_as_root_time():
    """Var w(T) = bias_walk^2 T: over 2000 runs of T = 100 s the sample variance's
    standard error is sqrt(2/2000) = 3.2 %; tolerance 12 %."""
    e = TriadErrors(rate_hz=50.0, bias_walk=1e-3)
    ends = np.array([em.triad(np.zeros((5001, 3)), e, np.random.default_rng(s))[0][-1]
                     for s in range(2000)])
    assert np.allclose(ends.var(axis=0), 1e-6 * 100.0, rtol=0.12)


def test_saturation_clips_and_flags_and_quantisation_rounds_to_counts():
    e = TriadErrors(rate_hz=100.0, range=20.0, quantum=0.05)
    x = np.array([[0.0, 19.97, -30.0], [1.234, -0.026, 5.0]])
    y, sat = em.triad(x, e, np.random.default_rng(0))
    assert sat.tolist() == [True, False]
    assert y[0, 2] == -20.0
    assert np.allclose(y / 0.05, np.round(y / 0.05), atol=1e-9)
    assert np.max(np.abs(y[1] - x[1])) <= 0.025 + 1e-12


def test_sample_times_drop_jitter_and_lag():
    """Dropouts: 100 000 samples at p = 0.1, binomial standard error 0.1 %; tolerance 0.5 %.
    Jitter: the instants' scatter about the stamps has its 1-sigma within 2 %. Latency: a fix
    describes the instant latency before its stamp, exactly."""
    rng = np.random.default_rng(3)
    stamps, instants = em.sample_times(0.0, 999.99, 100.0, 1e-4, 0.0, 0.1, rng)
    assert abs(len(stamps) / 100_000 - 0.9) < 0.005
    assert abs(np.std(instants - stamps) - 1e-4) < 2e-6
    stamps, instants = em.sample_times(0.0, 10.0, 5.0, 0.0, 0.25, 0.0, rng)
    assert np.allclose(stamps - instants, 0.25) and instants[0] >= 0.0


def test_gauss_markov_gps_error_has_its_sigma_and_correlation():
    """First-order Gauss-Markov at 5 Hz, tau = 10 s: lag-1 correlation exp(-0.02) = 0.9802,
    1-sigma 1.5 m. Over 200 000 fixes the correlation's standard error is about 4e-4 and the
    sigma's (effective samples n dt / 2 tau = 2000) 1.6 %; tolerances 0.003 and 6 %."""
    e = GpsErrors(rate_hz=5.0, horizontal_m=1.5, vertical_m=3.0, correlation_s=10.0)
    n = 200_000
    pos, _ = em.gps(np.zeros((n, 3)), np.zeros((n, 3)), e, np.random.default_rng(7))
    x = pos[:, 0]
    assert abs(np.corrcoef(x[1:], x[:-1])[0, 1] - np.exp(-0.2 / 10.0)) < 0.003
    assert abs(x.std() - 1.5) < 0.09 and abs(pos[:, 2].std() - 3.0) < 0.18


def test_a_barometer_reads_no_less_than_nothing():
    b = sensors.load_grade("mems").baro
    y = em.barometer(np.full(1000, 1.0), b, np.random.default_rng(0))
    assert y.min() >= 0.0


# ---- the grades -------------------------------------------------------------------------


def test_the_mems_grade_has_issue_35s_figures():
    """Issue 35: gyro 0.1 deg/s per sample at 200 Hz and bias 0.3 deg/s; accelerometer 0.03
    and 0.05 m/s2; barometer 3 Pa; GPS at 5 Hz, 1.5 m, 3 m and 0.1 m/s."""
    g = sensors.load_grade("mems")
    deg = np.pi / 180.0
    assert g.gyro.rate_hz == 200.0
    assert abs(g.gyro.noise_density * np.sqrt(200.0) - 0.1 * deg) < 1e-9
    assert abs(g.gyro.bias - 0.3 * deg) < 1e-8
    assert abs(g.accel.noise_density * np.sqrt(g.accel.rate_hz) - 0.03) < 1e-8
    assert g.accel.bias == 0.05 and g.baro.noise == 3.0
    assert (g.gps.rate_hz, g.gps.horizontal_m, g.gps.vertical_m, g.gps.velocity_m_s) == \
        (5.0, 1.5, 3.0, 0.1)


def test_a_grade_file_starts_from_a_built_in_one(tmp_path):
    f = tmp_path / "ours.toml"
    f.write_text('base = "mems"\nsource = "our bench"\n[gyro]\nrate_hz = 1000.0\n')
    g = sensors.load_grade(f)
    assert g.name == "ours" and g.gyro.rate_hz == 1000.0
    assert g.gyro.bias == sensors.load_grade("mems").gyro.bias


@pytest.mark.parametrize("text, words", [
    ('[gyro]\nbias = -1.0\n', "gyro.bias"),
    ('[gyro]\nrate = 5.0\n', "gyro.rate"),
    ('[gps]\ndropout = 1.5\n', "gps.dropout"),
    ('base = "nonesuch"\n', "base"),
    ('[gyro\n', "not valid TOML"),
])
def test_a_bad_grade_file_names_its_key(tmp_path, text, words):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(CaseError) as e:
        sensors.load_grade(f)
    assert words in str(e.value) and str(f) in str(e.value)


def test_an_unknown_grade_is_a_case_error():
    with pytest.raises(CaseError, match="sensors.grade"):
        load_case("baseline").with_overrides({"sensors.grade": "navy-ins"})


# ---- synthesize ------------------------------------------------------------------------


def test_perfect_sensors_give_the_truth_and_the_csv_gives_them_back(swing, tmp_path):
    """Sensors with no errors read the truth at their stamps; the canonical CSV keeps 9
    significant digits (half a unit in the 9th: 5e-9 relative) and GPS positions to 1e-10
    deg (11 mm at most) and 0.1 mm, which the check of the positions allows (2 cm)."""
    log = sensors.synthesize(swing, sensors.PERFECT)
    tr = truth(swing)
    gy = log.streams["gyro"]
    assert np.allclose(log.vector("gyro"), tr.angular_rate_rad_s[:len(gy["time_s"])],
                       atol=1e-15)
    back = sensors.read_csv(sensors.write_csv(log, tmp_path / "s.csv"))
    assert back.imu_position_m == tuple(LEVER["sensors.imu_position_m"])
    written_to = {"gps_lat_deg": 5.1e-11, "gps_lon_deg": 5.1e-11, "gps_alt_m": 5.1e-5}
    for stream in log.streams:
        assert np.array_equal(back.streams[stream]["time_s"], log.streams[stream]["time_s"])
        for col, v in log.streams[stream].items():
            assert np.allclose(back.streams[stream][col], v, rtol=5.1e-9,
                               atol=written_to.get(col, 1e-12)), col
    ned = geodetic_to_ned(back.streams["gps"]["gps_lat_deg"], back.streams["gps"]["gps_lon_deg"],
                          back.streams["gps"]["gps_alt_m"], (0.0, 0.0))
    stamps = back.streams["gps"]["time_s"]
    ref = np.column_stack([np.interp(stamps, tr.time_s, tr.position_ned_m[:, k])
                           for k in range(3)])
    assert np.max(np.abs(ned - ref)) < 0.02


def test_the_same_seed_gives_the_same_log_and_instruments_draw_apart(swing):
    a = sensors.synthesize(swing, "mems")
    b = sensors.synthesize(swing, "mems")
    assert all(np.array_equal(a.vector(s), b.vector(s)) for s in a.streams)
    c = sensors.synthesize(simulate(swing.case.with_overrides({"sensors.seed": 1})), "mems")
    assert not np.array_equal(a.vector("gyro"), c.vector("gyro"))
    # a grade that changes only the GPS leaves the IMU's draws as they were
    g = sensors.load_grade("mems")
    from dataclasses import replace

    d = sensors.synthesize(swing, replace(g, gps=replace(g.gps, horizontal_m=10.0)))
    assert np.array_equal(a.vector("gyro"), d.vector("gyro"))
    assert not np.array_equal(a.vector("gps"), d.vector("gps"))


def test_mems_errors_are_the_size_the_grade_says(settled):
    """On a settled descent the gyro reads its bias plus noise: the per-axis mean is a bias
    drawn from N(0, 0.3 deg/s), so each is within 4 sigma (1.2 deg/s); the scatter about the
    mean is the 0.1 deg/s noise within 5 % (quantisation adds q^2/12, 0.2 %)."""
    log = sensors.synthesize(settled, "mems")
    late = log.streams["gyro"]["time_s"] > 30.0
    w = log.vector("gyro")[late] * 180.0 / np.pi
    assert np.all(np.abs(w.mean(axis=0)) < 1.2)
    assert np.allclose(w.std(axis=0), 0.1, rtol=0.05)


# ---- geodesy ----------------------------------------------------------------------------


def test_geodesy_north_is_the_meridian_radius():
    """1 km north of 45 deg N on the tangent plane: the latitude changes by 1000 / M, M = a
    (1 - e^2) / (1 - e^2 sin^2 phi)^1.5 the meridian radius of curvature at the mid
    latitude, and the point stands d^2 / 2M above the ellipsoid. Tolerances 2e-10 deg (0.02
    mm) and 0.1 mm: the next terms of the expansions. A round trip is exact to 1e-6 m."""
    lat, lon, h = ned_to_geodetic(np.array([[1000.0, 0.0, 0.0]]), (45.0, 7.0))
    phi = np.radians(45.0 + np.degrees(1000.0 / A_M) / 2.0)
    m = A_M * (1 - E2) / (1 - E2 * np.sin(phi) ** 2) ** 1.5
    assert abs(lat[0] - 45.0 - np.degrees(1000.0 / m)) < 2e-10 and abs(lon[0] - 7.0) < 1e-12
    assert abs(h[0] - 1000.0**2 / (2.0 * m)) < 1e-4
    pts = np.array([[1000.0, -2500.0, -3000.0], [12000.0, 4000.0, -10000.0]])
    back = geodetic_to_ned(*ned_to_geodetic(pts, (34.5, -117.0)), (34.5, -117.0))
    assert np.max(np.abs(back - pts)) < 1e-6


# ---- reading logs -----------------------------------------------------------------------


CANONICAL = """# name: bench
time_s,accel_x_m_s2,accel_y_m_s2,accel_z_m_s2,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,pressure_pa
0.00,0.1,0.2,9.8,0.01,0.02,0.03,101000
0.01,0.1,0.2,9.8,0.01,0.02,0.03,
0.02,0.1,0.2,9.8,0.01,0.02,0.03,
0.02,,,,,,,100990
0.03,0.1,0.2,9.8,0.01,0.02,0.03,
"""


def test_a_sparse_canonical_csv_reads_each_sensor_at_its_own_times(tmp_path):
    f = tmp_path / "s.csv"
    f.write_text(CANONICAL)
    log = sensors.read_csv(f)
    assert log.name == "bench" and set(log.streams) == {"accel", "gyro", "baro"}
    assert log.streams["accel"]["time_s"].tolist() == [0.0, 0.01, 0.02, 0.03]
    assert log.streams["baro"]["time_s"].tolist() == [0.0, 0.02]
    assert log.streams["baro"]["pressure_pa"].tolist() == [101000.0, 100990.0]


MAPPED = """timestamp_ms,ax_g,ay_g,az_g,gx_dps,gy_dps,gz_dps,p_hpa,temp_c
1000,0.0,0.0,1.0,90.0,0.0,-45.0,,21.5
1005,0.5,0.0,1.0,90.0,0.0,-45.0,,21.5
1010,,,,,,,1013.25,21.5
1010,0.0,-0.5,1.0,0.0,180.0,0.0,,21.5
"""
MAP = """name = "bench logger"
[time]
column = "timestamp_ms"
unit = "ms"
[accel]
columns = ["ax_g", "ay_g", "az_g"]
unit = "g"
range = 16
[gyro]
columns = ["gx_dps", "gy_dps", "gz_dps"]
unit = "deg/s"
[pressure]
column = "p_hpa"
unit = "hPa"
[imu]
mounting_euler_zyx_deg = [90.0, 0.0, 0.0]
"""


def test_a_mapped_csv_reads_in_si(tmp_path):
    """1 g = 9.80665 m/s2 (standard gravity), 90 deg/s = pi/2 rad/s, 1013.25 hPa =
    101 325 Pa, 1005 ms = 1.005 s: exact conversions."""
    (tmp_path / "log.csv").write_text(MAPPED)
    (tmp_path / "map.toml").write_text(MAP)
    log = sensors.read_sensor_log(tmp_path / "log.csv", tmp_path / "map.toml")
    assert log.name == "bench logger" and log.imu_mounting_euler_zyx_deg == (90.0, 0.0, 0.0)
    assert np.allclose(log.streams["accel"]["time_s"], [1.0, 1.005, 1.01], rtol=0, atol=1e-12)
    assert log.vector("accel")[1].tolist() == [0.5 * G0, 0.0, G0]
    assert np.allclose(log.vector("gyro")[0], [np.pi / 2, 0.0, -np.pi / 4], rtol=1e-15)
    assert log.streams["baro"]["pressure_pa"].tolist() == [101325.0]
    assert log.ranges["accel"] == 16 * G0


@pytest.mark.parametrize("edit, words", [
    (lambda c, m: (c.replace("ax_g", "acc_x"), m), ["log.csv", "'ax_g'", "map.toml"]),
    (lambda c, m: (c, m.replace('unit = "g"', 'unit = "gee"')), ["map.toml", "accel.unit",
                                                                  "'gee'", "m/s2"]),
    (lambda c, m: (c, m.replace("[imu]", "[imu]\nlever = 1")), ["map.toml", "imu.lever"]),
    (lambda c, m: (c, m.replace("[time]\n", "[clock]\n")), ["map.toml", "clock"]),
    (lambda c, m: (c.replace("1005,", "995,"), m), ["log.csv", "timestamp_ms", "line 3",
                                                    "never decrease"]),
    (lambda c, m: (c.replace("1005,0.5", "1005,nan"), m), ["log.csv", "ax_g", "line 3",
                                                           "finite"]),
    (lambda c, m: (c.replace("1005,0.5", "1005,inf"), m), ["log.csv", "ax_g", "line 3"]),
    (lambda c, m: (c.replace("1005,0.5,0.0", "1005,0.5,"), m), ["log.csv", "ay_g", "line 3",
                                                                "empty"]),
])
def test_a_bad_mapped_log_names_the_file_the_column_and_the_line(tmp_path, edit, words):
    csv_text, map_text = edit(MAPPED, MAP)
    (tmp_path / "log.csv").write_text(csv_text)
    (tmp_path / "map.toml").write_text(map_text)
    with pytest.raises(DataFileError) as e:
        sensors.read_sensor_log(tmp_path / "log.csv", tmp_path / "map.toml")
    message = str(e.value)
    assert "\n" not in message
    for w in words:
        assert w in message, message


@pytest.mark.parametrize("edit, words", [
    (lambda c: c.replace("pressure_pa", "pressure_psi"), ["unknown column 'pressure_psi'"]),
    (lambda c: c.replace("0.03,0.1", "0.015,0.1"), ["time_s", "line 7", "never decrease"]),
    (lambda c: c.replace("0.01,0.1,0.2", "0.01,0.1,"), ["accel_y_m_s2", "line 4", "empty"]),
    (lambda c: c.replace("101000", "NaN"), ["pressure_pa", "line 3", "finite"]),
    (lambda c: "time_s,gyro_x_rad_s,gyro_y_rad_s\n0,0.1,0.2\n", ["gyro_z_rad_s", "missing"]),
])
def test_a_bad_canonical_log_names_the_column_and_the_line(tmp_path, edit, words):
    f = tmp_path / "s.csv"
    f.write_text(edit(CANONICAL))
    with pytest.raises(DataFileError) as e:
        sensors.read_csv(f)
    for w in words:
        assert w in str(e.value), str(e.value)


# ---- checks ------------------------------------------------------------------------------


def test_gaps_are_reported_with_their_times_and_never_filled(swing):
    g = sensors.load_grade("mems")
    from dataclasses import replace

    lossy = replace(g, gyro=replace(g.gyro, dropout=0.01), gps=replace(g.gps, dropout=0.2))
    log = sensors.synthesize(swing, lossy)
    found = {(f.stream, f.kind): f for f in sensors.check(log)}
    gap = found["gyro", "gap"]
    t = log.streams["gyro"]["time_s"]
    assert gap.times_s[0] in t and np.min(np.diff(t)) > 0
    missing = round((t[-1] - t[0]) * 200.0) + 1 - len(t)
    assert f"about {missing} missing" in gap.message
    assert ("gps", "gap") in found and ("accel", "gap") not in found


def test_readings_at_the_range_are_saturated_and_clips_without_one_are_suspected(swing):
    g = sensors.load_grade("mems")
    from dataclasses import replace

    tight = replace(g, gyro=replace(g.gyro, range=0.05, quantum=0.0))
    log = sensors.synthesize(swing, tight)
    sat = sensors.saturated(log, "gyro")
    assert sat.any() and not sat.all()
    assert any(f.kind == "saturated" and f.count == sat.sum() for f in sensors.check(log))
    unranged = sensors.SensorLog({k: dict(v) for k, v in log.streams.items()})
    assert any(f.kind == "clipped" and f.stream == "gyro" for f in sensors.check(unranged))
    assert not any(f.kind == "clipped" for f in sensors.check(
        sensors.SensorLog({k: dict(v) for k, v in sensors.synthesize(swing, g).streams.items()})))


# ---- the command line -----------------------------------------------------------------------


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "chuteviz", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd or REPO, timeout=600)


@pytest.mark.cli
def test_simulate_writes_a_sensor_log_that_reads_back(tmp_path):
    out = tmp_path / "s.csv"
    sets = ["--set", "initial.altitude_m=400", "--set", "initial.velocity_m_s=[0,0,7]"]
    r = cli("simulate", "baseline", *sets, "--sensors", "mems", "--sensors-csv", out)
    assert r.returncode == 0, r.stderr
    assert "sensors (mems)" in r.stdout
    log = sensors.read_csv(out)
    assert abs(1.0 / np.median(np.diff(log.streams["gyro"]["time_s"])) - 200.0) < 1e-6
    r = cli("sensors", out)
    assert r.returncode == 0 and "200 Hz" in r.stdout and "5 Hz (with velocity)" in r.stdout
    before = out.read_bytes()
    r = cli("simulate", "baseline", *sets, "--sensors", "mems", "--sensors-csv", out)
    assert r.returncode == 2 and "--force" in r.stderr and out.read_bytes() == before
    r = cli("simulate", "baseline", "--sensors", "mems")
    assert r.returncode == 2 and "--sensors-csv" in r.stderr


@pytest.mark.cli
def test_a_bad_log_is_one_line_and_exit_2(tmp_path):
    (tmp_path / "log.csv").write_text(MAPPED)
    (tmp_path / "map.toml").write_text(MAP.replace('"deg/s"', '"dps"'))
    r = cli("sensors", tmp_path / "log.csv", "--mapping", tmp_path / "map.toml")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1 and "gyro.unit" in r.stderr


@pytest.mark.cli
def test_the_logger_example_reads_back_through_its_mapping(tmp_path):
    """examples/sensors/logger.py writes mems sensors as a hobby logger would (ms, g, deg/s,
    hPa, interleaved rows); through examples/sensors/logger-map.toml they are the synthesized
    log again, in SI, to the logger's written digits: 5e-6 g (4.9e-5 m/s2), 5e-5 deg/s
    (8.7e-7 rad/s), 5e-5 hPa (5e-3 Pa), 0.5 ns."""
    import importlib.util

    out = tmp_path / "flight.csv"
    r = subprocess.run([sys.executable, "examples/sensors/logger.py", "-o", out], cwd=REPO,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    log = sensors.read_sensor_log(out, REPO / "examples" / "sensors" / "logger-map.toml")
    spec = importlib.util.spec_from_file_location("logger", REPO / "examples" / "sensors" /
                                                  "logger.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    truth_log = sensors.synthesize(simulate(load_case("baseline").with_overrides(example.CASE)),
                                   "mems")
    assert log.imu_position_m == (0.0, 0.0, 0.4)
    assert abs(log.ranges["gyro"] - 2000 * np.pi / 180) < 1e-12
    for stream, atol in (("accel", 5e-6 * G0), ("gyro", 5.1e-5 * np.pi / 180),
                         ("baro", 5.1e-3)):
        assert np.allclose(log.streams[stream]["time_s"], truth_log.streams[stream]["time_s"],
                           rtol=0, atol=5e-10)
        assert np.allclose(log.vector(stream), truth_log.vector(stream), rtol=0, atol=atol)


def test_one_mapping_reads_a_logger_that_writes_a_file_per_sensor(tmp_path):
    """A CATS-style logger: imu.csv and baro.csv, one mapping naming both. Each file gives
    the sensors whose columns it has; a file with some of a sensor's columns, or none of any
    sensor's, is one line naming the column. Reference: the values written (deg/s to rad/s
    by pi/180 exactly)."""
    from chuteviz.errors import DataFileError
    from chuteviz.sensors.log import merge

    (tmp_path / "imu.csv").write_text("ts,id,Ax,Ay,Az,Gx,Gy,Gz\n0.00,IMU0,0,0,9.8,1,2,3\n"
                                      "0.01,IMU0,0,0,9.8,1,2,3\n0.02,IMU0,0,0,9.8,1,2,3\n")
    (tmp_path / "baro.csv").write_text("ts,id,T,P\n0.00,BARO0,20,99000\n0.01,BARO0,20,98990\n")
    (tmp_path / "map.toml").write_text(
        '[time]\ncolumn = "ts"\nunit = "s"\n[accel]\ncolumns = ["Ax", "Ay", "Az"]\n'
        'unit = "m/s2"\n[gyro]\ncolumns = ["Gx", "Gy", "Gz"]\nunit = "deg/s"\n'
        '[pressure]\ncolumn = "P"\nunit = "Pa"\n')
    log = merge(sensors.read_sensor_log(tmp_path / f, tmp_path / "map.toml")
                for f in ("imu.csv", "baro.csv"))
    assert set(log.streams) == {"accel", "gyro", "baro"}
    assert np.array_equal(log.streams["baro"]["pressure_pa"], [99000.0, 98990.0])
    assert np.allclose(log.streams["gyro"]["gyro_z_rad_s"], np.radians(3.0), rtol=1e-15)
    (tmp_path / "half.csv").write_text("ts,Ax,Ay\n0,1,2\n")
    (tmp_path / "other.csv").write_text("ts,volts\n0,3.7\n")
    for name, words in (("half.csv", "no column 'Az'"), ("other.csv", "none of the sensor")):
        with pytest.raises(DataFileError, match=words):
            sensors.read_sensor_log(tmp_path / name, tmp_path / "map.toml")
    twice = [sensors.read_sensor_log(tmp_path / "imu.csv", tmp_path / "map.toml")] * 2
    with pytest.raises(DataFileError, match="b.csv: both it and a.csv have accel samples"):
        merge(twice, ["a.csv", "b.csv"])
