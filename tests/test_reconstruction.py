"""The estimator against known truth: simulated runs seen through synthetic sensors
(docs/reconstruction.md, "The estimator").

References: the run's own columns (the tilt of its symmetry axis, the payload's position and
altitude, its attitude from the quaternion columns); for the events, a hand-made IMU record
whose still period, release and opening are known by construction. Each tolerance is stated
where it is used; the coverage tests count how often the truth lies inside the stated
1-sigma and 2-sigma over seeds.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO
from scipy.spatial.transform import Rotation

from chuteviz import load_case, sensors, simulate
from chuteviz.errors import DataFileError
from chuteviz.reconstruction import Settings, detect, reconstruct
from chuteviz.sensors.log import SensorLog
from chuteviz.sensors.truth import truth

G0 = 9.80665
#: the baseline from 1 km at 20 deg (the seed's 100 m/s release, so an opening load that
#: saturates the mems accelerometer for 0.17 s), its IMU 0.3 m off the CG and turned
SWING = {"initial.altitude_m": 1000.0, "initial.pitch_deg": 20.0, "initial.yaw_deg": 5.0,
         "solver.output_rate_hz": 200.0, "sensors.imu_position_m": [0.2, -0.1, 0.3],
         "sensors.imu_mounting_euler_zyx_deg": [40.0, 0.0, 0.0]}
SETTINGS = Settings(ground_height_m=0.0)


@pytest.fixture(scope="module")
def swing():
    return simulate(load_case("baseline").with_overrides(SWING))


def reseeded(traj, seed):
    """The same run with another sensors.seed (the sensors read it from the case)."""
    return dataclasses.replace(traj, case=traj.case.with_overrides({"sensors.seed": seed}))


def attitude_error(traj, est):
    """The estimate's attitude error as a rotation vector in IMU axes [rad], at its epochs."""
    tr = truth(traj)
    i = np.clip(np.searchsorted(tr.time_s, est["time_s"]), 0, len(tr.time_s) - 1)
    true = Rotation.from_matrix(tr.imu_to_ned[i])
    got = Rotation.from_quat(np.column_stack([est["quat_x"], est["quat_y"], est["quat_z"],
                                              est["quat_w"]]))
    return (true.inv() * got).as_rotvec()


def clean_grade(tmp_path):
    """mems's rates, ranges and GPS latency, every error off."""
    f = tmp_path / "clean.toml"
    off = {"gyro": "noise_density bias bias_walk scale_factor misalignment quantum jitter_s",
           "accel": "noise_density bias bias_walk scale_factor misalignment quantum jitter_s",
           "baro": "noise bias bias_walk quantum jitter_s",
           "gps": "horizontal_m vertical_m velocity_m_s jitter_s"}
    f.write_text('base = "mems"\n' + "".join(
        f"[{table}]\n" + "".join(f"{k} = 0.0\n" for k in keys.split())
        for table, keys in off.items()))
    return f


def test_error_free_sensors_give_the_flown_motion(swing, tmp_path):
    """Sensors without errors (the estimator still assumes mems's): the tilt within 0.05
    deg and the payload within 0.05 m of the run's, after the 0.17 s the accelerometer is
    saturated and the first GPS fix (the first 2 s)."""
    log = sensors.synthesize(swing, sensors.load_grade(clean_grade(tmp_path)))
    est = reconstruct(log, SETTINGS)
    t = est["time_s"]
    late = t > 2.0
    tilt_true = np.interp(t, swing["time_s"], swing["tilt_rad"])
    assert np.max(np.abs(np.degrees(est["tilt_rad"] - tilt_true))[late]) < 0.05
    tr = truth(swing)
    C = Rotation.from_euler("ZYX", SWING["sensors.imu_mounting_euler_zyx_deg"],
                            degrees=True).as_matrix()
    p_imu = tr.position_ned_m + tr.imu_to_ned @ (C.T @ SWING["sensors.imu_position_m"])
    p = np.column_stack([np.interp(t, tr.time_s, p_imu[:, k]) for k in range(3)])
    got = np.column_stack([est["north_m"], est["east_m"], est["down_m"]])
    assert np.max(np.linalg.norm(got - p, axis=1)[late]) < 0.05
    assert est.used["gps_position"] > 0 and est.unobserved == ()


@pytest.mark.slow
def test_mems_tilt_is_within_its_stated_uncertainty_as_often_as_it_says():
    """Six seeds of mems sensors on the same run: the attitude error about the two IMU
    axes across the riser (the tilt's two components), after the first 10 s, lies within
    the smoother's 1-sigma for 55-97 % of the samples and within 2-sigma for at least 90 %
    (a Gaussian: 68 % and 95 %; each seed's error is one slowly varying draw, so six seeds
    pin the fraction down to about +/-15 %). The tilt's RMS error averages under 0.5 deg."""
    traj = simulate(load_case("baseline").with_overrides(SWING))
    z, rms = [], []
    for seed in range(6):
        run = reseeded(traj, seed)
        est = reconstruct(sensors.synthesize(run, "mems"), SETTINGS)
        late = est["time_s"] > 10.0
        e = attitude_error(run, est)[late][:, :2]
        s = np.column_stack([est["sigma_attitude_x_rad"], est["sigma_attitude_y_rad"]])[late]
        z.append(np.abs(e) / s)
        tilt_true = np.interp(est["time_s"], run["time_s"], run["tilt_rad"])
        rms.append(np.sqrt(np.mean(np.degrees(est["tilt_rad"] - tilt_true)[late] ** 2)))
    z = np.concatenate(z)
    assert 0.55 < np.mean(z < 1.0) < 0.97, np.mean(z < 1.0)
    assert np.mean(z < 2.0) >= 0.90, np.mean(z < 2.0)
    assert np.mean(rms) < 0.5, rms


def test_without_gps_it_still_gives_attitude_and_altitude_and_says_what_it_could_not(swing):
    """No GPS: the tilt within 1 deg RMS after 10 s (a weak zero-mean horizontal velocity,
    1-sigma 30 m/s, holds the vertical), the altitude within its stated 2-sigma (a pressure
    altitude, biased by the barometer's bias), and the heading, the horizontal motion and
    the barometer's bias named as not observed."""
    log = sensors.synthesize(swing, "mems")
    no_gps = dataclasses.replace(log, streams={k: v for k, v in log.streams.items()
                                               if k != "gps"})
    est = reconstruct(no_gps, SETTINGS)
    t = est["time_s"]
    late = t > 10.0
    tilt_err = np.degrees(est["tilt_rad"] - np.interp(t, swing["time_s"], swing["tilt_rad"]))
    assert np.sqrt(np.mean(tilt_err[late] ** 2)) < 1.0
    alt_err = est["altitude_m"] - np.interp(t, swing["time_s"], swing["payload_altitude_m"])
    assert np.mean(np.abs(alt_err[late]) < 2.0 * est["sigma_altitude_m"][late]) > 0.95
    said = " ".join(est.unobserved)
    assert "heading" in said and "horizontal" in said and "barometric altitude bias" in said


def test_a_saturated_accelerometer_is_down_weighted_not_trusted(swing):
    """The opening load (112 g at the 100 m/s release) saturates a 16 g accelerometer for
    0.17 s. The filter widens the velocity's uncertainty over those samples rather than
    trusting them: the smoothed velocity at release is within its stated 3-sigma of the
    run's, and from 2 s on the position is back within 0.5 m."""
    log = sensors.synthesize(swing, "mems")
    assert sensors.saturated(log, "accel").sum() > 10
    est = reconstruct(log, SETTINGS)
    tr = truth(swing)
    v0 = tr.velocity_ned_m_s[0]
    got = np.array([est["velocity_north_m_s"][0], est["velocity_east_m_s"][0],
                    est["velocity_down_m_s"][0]])
    sig = np.array([est["sigma_velocity_north_m_s"][0], est["sigma_velocity_east_m_s"][0],
                    est["sigma_velocity_down_m_s"][0]])
    assert np.all(np.abs(got - v0) < 3.0 * sig) and sig.max() > 1.0
    t = est["time_s"]
    late = t > 2.0
    p = np.column_stack([np.interp(t, tr.time_s, tr.position_ned_m[:, k]) for k in range(3)])
    got_p = np.column_stack([est["north_m"], est["east_m"], est["down_m"]])
    assert np.max(np.linalg.norm(got_p - p, axis=1)[late]) < 0.5 + 0.35  # + the IMU's lever


def test_events_of_a_hand_made_drop():
    """2 s still on the hook (|f| = g), 1 s of free fall (|f| = 0.1 g), the lines stretching
    to a 6 g opening for 0.4 s, then a 1 g descent: the still period ends at 2 s, release
    and line stretch are found within one sample (5 ms), and the opening load is 6 g."""
    t = np.arange(0.0, 8.0, 0.005)
    f = np.where(t < 2.0, 1.0, np.where(t < 3.0, 0.1, np.where(t < 3.4, 6.0, 1.0))) * G0
    rng = np.random.default_rng(0)
    accel = np.column_stack([np.zeros_like(t), np.zeros_like(t), f]) + \
        rng.normal(0.0, 0.03, (len(t), 3))
    gyro = rng.normal(0.0, 0.002, (len(t), 3))
    ev = detect(t, gyro, accel, G0)
    assert abs(ev.still_end_s - 2.0) <= 0.01 and ev.still_start_s == 0.0
    assert abs(ev.release_s - 2.0) <= 0.005
    assert abs(ev.line_stretch_s - 3.0) <= 0.005
    assert abs(ev.opening_load_m_s2 - 6.0 * G0) < 0.2


def test_a_log_without_an_imu_is_refused():
    log = SensorLog({"baro": {"time_s": [0.0, 1.0], "pressure_pa": [90000.0, 90010.0]}},
                    name="baro only")
    with pytest.raises(DataFileError, match="needs an IMU"):
        reconstruct(log)


def test_pressure_altitude_inverts_the_atmosphere():
    """US 1976 at 0, 1, 11 and 20 km back from their pressures to 0.01 m (log-linear
    between 5 m samples); 103 000 Pa, above the model's floor, within 1 m of the first
    layer's own formula extended below sea level (138.5 m below)."""
    from chuteviz.physics.atmosphere import US1976
    from chuteviz.reconstruction import pressure_altitude

    h = np.array([0.0, 1000.0, 11000.0, 20000.0])
    assert np.max(np.abs(pressure_altitude(US1976()(h).pressure_pa) - h)) < 0.01
    below = pressure_altitude(np.array([103000.0]))[0]
    t0, lapse, gmr = 288.15, -0.0065, 9.80665 * 0.0289644 / 8.31432
    exact = t0 / lapse * ((103000.0 / 101325.0) ** (-lapse / gmr) - 1.0)
    assert abs(below - exact) < 1.0 and -139.0 < exact < -138.0


@pytest.mark.cli
def test_reconstruct_writes_an_overlay_that_view_reads(tmp_path):
    sets = ["--set", "initial.altitude_m=400", "--set", "initial.pitch_deg=10"]
    s = tmp_path / "s.csv"
    r = subprocess.run([sys.executable, "-m", "chuteviz", "simulate", "baseline", *sets,
                        "--sensors", "mems", "--sensors-csv", s, "-o", tmp_path / "run.mcap"],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "recon.csv"
    r = subprocess.run([sys.executable, "-m", "chuteviz", "reconstruct", s, "-o", out],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "alignment" in r.stdout and "wrote" in r.stdout
    from chuteviz.viewer.overlay import load_reconstruction

    rec = load_reconstruction(out)
    assert "pitch_deg" in rec.columns and len(rec.columns["time_s"]) > 1000
    r = subprocess.run([sys.executable, "-m", "chuteviz", "view", tmp_path / "run.mcap",
                        "--overlay", out, "-o", tmp_path / "v.rrd"],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr


CLI = [sys.executable, "-m", "chuteviz"]


@pytest.fixture(scope="module")
def windy_test(tmp_path_factory):
    """A run of the baseline from 600 m at 10 deg in a constant 4 m/s east, -2 m/s north
    wind, its mems sensors as a CSV, and their reconstruction as a log (the CLI's way)."""
    d = tmp_path_factory.mktemp("windy")
    sets = ["--set", "initial.altitude_m=600", "--set", "initial.pitch_deg=10",
            "--set", "wind.altitude_m=[0, 5000]", "--set", "wind.east_m_s=[4, 4]",
            "--set", "wind.north_m_s=[-2, -2]"]
    s, run, out = d / "s.csv", d / "run.mcap", d / "recon.mcap"
    r = subprocess.run([*CLI, "simulate", "baseline", *sets, "--sensors", "mems",
                        "--sensors-csv", s, "-o", run], capture_output=True, text=True,
                       cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([*CLI, "reconstruct", s, "-o", out], capture_output=True, text=True,
                       cwd=REPO, timeout=600)
    assert r.returncode == 2 and "--case" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()
    r = subprocess.run([*CLI, "reconstruct", s, "--case", "baseline", "-o", out],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr
    return s, run, out


@pytest.mark.cli
def test_a_reconstruction_log_is_read_as_a_run(windy_test, tmp_path):
    """``-o recon.mcap --case``: a chuteviz.v2 log that read_mcap, info, export, resonance
    and view take as a run (without --case, a .mcap is refused, exit 2, nothing written).
    Reference: the simulated run's own log. Tolerances: the tilt within 0.5 deg RMS and the
    CG within 2 m RMS after 10 s (issue 35's targets; measured 0.27 deg and 0.4 m); the
    wind within 0.5 m/s RMS of the run's constant 4 m/s east, -2 m/s north after 20 s
    (measured 0.26 m/s: the drag-lag term carries some of the swing), inside its stated
    2-sigma at 90 % of the epochs or more (measured 97 %); the apparent mass, computed from
    the case at the reconstructed density, within 0.5 % of the kernel's; the pitch inside
    its stated 2-sigma at 90 % of the epochs or more; the sources' SHA-256 as hashlib gives
    it."""
    import hashlib

    from chuteviz.telemetry import read_mcap, read_reconstruction

    s, run, out = windy_test
    sim, rec = read_mcap(run), read_mcap(out)
    assert rec.termination == "impact" and rec.metadata["reconstruction"]["not_observed"] == "none"
    t = rec["time_s"]
    late = t > 10.0

    def err(col):
        return rec[col] - np.interp(t, sim["time_s"], sim[col])

    assert np.sqrt(np.mean(np.degrees(err("tilt_rad"))[late] ** 2)) < 0.5
    cg = np.hypot(err("cg_east_m"), err("cg_north_m"))
    assert np.sqrt(np.mean(cg[late] ** 2 + err("altitude_m")[late] ** 2)) < 2.0
    windy = t > 20.0
    assert np.sqrt(np.mean(err("wind_east_m_s")[windy] ** 2
                           + err("wind_north_m_s")[windy] ** 2)) < 0.5
    assert np.max(np.abs(err("apparent_mass_kg") / rec["apparent_mass_kg"])[late]) < 5e-3
    extra = read_reconstruction(out)
    assert np.array_equal(extra["time_s"], t)
    for c in ("east", "north"):
        inside = np.abs(err(f"wind_{c}_m_s")) <= 2.0 * extra[f"sigma_wind_{c}_m_s"]
        assert inside[windy].mean() >= 0.9, c
    inside = np.abs(err("pitch_rad")) <= 2.0 * extra["sigma_pitch_rad"]
    assert inside[late].mean() >= 0.9
    assert read_reconstruction(run) is None
    digest = hashlib.sha256(s.read_bytes()).hexdigest()
    assert digest in rec.metadata["reconstruction"]["sources"]
    for cmd in (["info", out], ["export", out, "-o", tmp_path / "recon.parquet"],
                ["resonance", out, "-o", tmp_path / "res"],
                ["view", run, out, "-o", tmp_path / "both.rrd"]):
        r = subprocess.run([*CLI, *cmd], capture_output=True, text=True, cwd=REPO, timeout=600)
        assert r.returncode == 0, (cmd, r.stderr)
        if cmd[0] == "info":
            assert "reconstructed from s.csv (sha256 " + digest in r.stdout
    # the view draws the test's 2-sigma band about its pitch and yaw
    from rerun.chunk import RrdReader

    schema = str(RrdReader(str(tmp_path / "both.rrd")).store().schema())
    for q in ("pitch_deg", "yaw_deg"):
        for side in ("hi", "lo"):
            assert f"angles/{q}_2sigma_{side}" in schema, (q, side)


def test_the_swing_fit_recovers_an_analytic_damped_oscillation():
    """oscillation.fit against x = A e^(-zeta w t) cos(w_d t): a free decay and the same
    decay with 0.05 deg of white noise (a reconstruction's). References: the analytic
    frequency and damping ratio. Tolerances: 1e-6 relative and 1e-6 noise-free (a damped
    sinusoid, and its span means, obey AR(2) exactly), 0.1 % and 0.002 with noise (measured
    5e-5 and 3e-5), and the stated 1-sigma covering the error at 3 sigma."""
    f, zeta = 0.08, 0.05
    wn = 2 * np.pi * f
    t = np.arange(0.0, 200.0, 0.02)
    x = 20.0 * np.exp(-zeta * wn * t) * np.cos(wn * np.sqrt(1 - zeta**2) * t)
    from chuteviz.analysis import oscillation

    got = oscillation.fit(t, x)
    assert abs(got.frequency_hz / f - 1) < 1e-6 and abs(got.damping_ratio - zeta) < 1e-6
    noisy = oscillation.fit(t, x + np.random.default_rng(1).normal(0.0, 0.05, len(t)))
    assert abs(noisy.frequency_hz / f - 1) < 1e-3 and abs(noisy.damping_ratio - zeta) < 2e-3
    assert abs(noisy.frequency_hz - f) < 3 * noisy.frequency_sigma_hz
    assert abs(noisy.damping_ratio - zeta) < 3 * noisy.damping_sigma
    steady = oscillation.fit(t, np.full(len(t), 3.0))
    assert np.isnan(steady.frequency_hz)


@pytest.mark.slow
def test_a_near_vertical_release_finds_its_heading():
    """droptest-ringsail from 10 km in light turbulence: released near the vertical, its
    first 20 s hold too little horizontal acceleration for the alignment's heading (off by
    95-135 deg on these two seeds before the heading search, and the filter then locked
    into a tilt 15 deg off with a 2.4 m/s^2 accelerometer bias). The search must find it.
    Reference: the run's tilt and payload position; tolerances issue 35's 0.5 deg RMS and
    2 m RMS after 10 s."""
    case = load_case("droptest-ringsail").with_overrides({
        "initial.altitude_m": 10000.0, "wind.turbulence.intensity": "light",
        "solver.output_rate_hz": 200.0})
    traj = simulate(case)
    for seed in (5, 16):
        est = reconstruct(sensors.synthesize(reseeded(traj, seed), "mems"), SETTINGS)
        assert "heading then searched" in est.alignment.how
        t = est["time_s"]
        late = t > 10.0
        tilt = np.degrees(est["tilt_rad"] - np.interp(t, traj["time_s"], traj["tilt_rad"]))
        assert np.sqrt(np.mean(tilt[late] ** 2)) < 0.5, seed
        tr = truth(traj)
        pos = np.column_stack([est["north_m"], est["east_m"], est["down_m"]]) - np.column_stack(
            [np.interp(t, tr.time_s, tr.position_ned_m[:, k]) for k in range(3)])
        assert np.sqrt(np.mean(np.sum(pos[late] ** 2, axis=1))) < 2.0, seed


@pytest.mark.cli
def test_compare_reports_the_test_against_the_run_within_its_uncertainty(windy_test, tmp_path):
    """``chuteviz compare recon.mcap run.mcap``: per band, the test's tilt RMS within twice
    its stated 1-sigma of the run's (the truth), and where both swings were fitted, the
    frequency within 2 % and the damping ratio within 0.03 (issue 35's targets). Reference:
    the run the sensors were simulated on. Bad --bands: one line, exit 2."""
    import csv

    _, run, out = windy_test
    d = tmp_path / "cmp"
    r = subprocess.run([*CLI, "compare", out, run, "-o", d, "--bands", "600,400,200,0"],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr
    assert (d / "report.md").read_text().count("## 0.") == 3 and (d / "tilt.png").is_file()
    rows = list(csv.DictReader(open(d / "bands.csv")))
    got = {(row["log"], row["top_m"], row["quantity"]): row for row in rows}
    tops = sorted({row["top_m"] for row in rows})
    assert len(tops) == 3
    fitted = 0
    for top in tops:
        test = {q: got[("recon (test)", top, q)] for q in ("tilt_rms_rad", "frequency_hz",
                                                           "damping_ratio")}
        model = {q: got[("run", top, q)] for q in test}
        tilt, sigma = float(test["tilt_rms_rad"]["value"]), float(test["tilt_rms_rad"]["sigma"])
        assert abs(tilt - float(model["tilt_rms_rad"]["value"])) <= 2 * sigma
        f_t, f_m = float(test["frequency_hz"]["value"]), float(model["frequency_hz"]["value"])
        if np.isfinite(f_t) and np.isfinite(f_m):
            fitted += 1
            assert abs(f_t / f_m - 1) < 0.02
            assert abs(float(test["damping_ratio"]["value"])
                       - float(model["damping_ratio"]["value"])) < 0.03
    assert fitted >= 1
    r = subprocess.run([*CLI, "compare", out, run, "-o", tmp_path / "bad", "--bands", "6OO,0"],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 2 and "--bands" in r.stderr and "Traceback" not in r.stderr


def test_a_spinning_payload_keeps_its_tilt_and_reports_its_spin(tmp_path):
    """A 5-DOF run gives no spin, so the IMU is turned here about the symmetry axis at
    200 deg/s (the spin measured under the drogue of a real rocket's descent,
    docs/reconstruction.md): its readings are the run's rotated into the spinning axes,
    plus the spin on the gyro (the IMU on the axis: no centripetal term). Error-free
    sensors, with GPS and without. References: the run's tilt, and the spin rate given.
    Tolerances: the tilt within 0.1 deg RMS after 2 s with GPS, 1 deg without (measured
    0.005 and 0.25), its stated 1-sigma under 2 deg, the spin within 0.5 deg/s, and the
    unobserved heading's 1-sigma under half a turn."""
    import dataclasses as dc

    traj = simulate(load_case("baseline").with_overrides(
        {"initial.altitude_m": 400.0, "initial.pitch_deg": 15.0,
         "solver.output_rate_hz": 200.0}))
    log = sensors.synthesize(traj, sensors.load_grade(clean_grade(tmp_path)))
    spin = np.radians(200.0)
    streams = {k: dict(v) for k, v in log.streams.items()}
    for stream in ("gyro", "accel"):
        t = streams[stream]["time_s"]
        v = log.vector(stream)
        turned = Rotation.from_rotvec(np.outer(-spin * t, [0.0, 0.0, 1.0])).apply(v)
        if stream == "gyro":
            turned[:, 2] += spin
        for i, c in enumerate(sensors.STREAMS[stream]):
            streams[stream][c] = turned[:, i]
    for gps in (True, False):
        kept = {k: v for k, v in streams.items() if gps or k != "gps"}
        est = reconstruct(dc.replace(log, streams=kept), SETTINGS)
        t = est["time_s"]
        late = t > 2.0
        tilt = np.degrees(est["tilt_rad"] - np.interp(t, traj["time_s"], traj["tilt_rad"]))
        # the heading about the spinning axis: unobserved without GPS, its 1-sigma must
        # stay a rotation's (under a half turn)
        assert np.max(est["sigma_attitude_z_rad"]) < np.pi, gps
        assert np.sqrt(np.mean(tilt[late] ** 2)) < (0.1 if gps else 1.0), gps
        assert np.median(est["sigma_tilt_rad"][late]) < np.radians(2.0), gps
        assert abs(np.degrees(np.median(est["spin_rate_rad_s"][late])) - 200.0) < 0.5


def test_a_later_pass_that_does_not_converge_leaves_the_one_before(swing, monkeypatch):
    """The second pass starts from the first's smoothed state at release; on a real log
    (docs/reconstruction.md, "A real log") it diverged while the first had converged. The
    first pass then stands, and a note says so; when the first fails, the log is refused.
    Reference: a one-pass reconstruction of the same log (identical columns)."""
    from chuteviz.reconstruction import estimate as E

    log = sensors.synthesize(swing, "mems")
    one = reconstruct(log, dataclasses.replace(SETTINGS, passes=1))
    real = E._converged
    calls = []

    def second_fails(name, *a):
        calls.append(name)
        if len(calls) == 2:
            raise DataFileError(f"{name}: the reconstruction diverged (made up here)")
        return real(name, *a)

    monkeypatch.setattr(E, "_converged", second_fails)
    kept = reconstruct(log, SETTINGS)
    assert any("pass 2 did not converge" in n and "pass 1 is kept" in n for n in kept.notes)
    for col in ("tilt_rad", "north_m", "sigma_tilt_rad"):
        assert np.array_equal(kept[col], one[col]), col
    calls.clear()
    monkeypatch.setattr(E, "_converged", lambda name, *a: (_ for _ in ()).throw(
        DataFileError(f"{name}: the reconstruction diverged (made up here)")))
    with pytest.raises(DataFileError, match="diverged"):
        reconstruct(log, SETTINGS)
