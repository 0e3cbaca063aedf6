"""Benchmark: drop-test reconstruction against known truth, and its speed (issue 35).

    python benchmarks/bench_reconstruction.py [--seeds N]

Three synthetic tests, each a simulated run at 200 Hz seen through ``mems`` sensors (issue
35's figures: gyro noise 0.1 deg/s per sample and bias 0.3 deg/s; accelerometer 0.03 and
0.05 m/s^2; barometer 3 Pa; GPS at 5 Hz, 1.5 m horizontal, 3 m vertical, 0.1 m/s), with
``--seeds`` sensor-noise seeds each (default 5):

* ``swing``: the baseline system released at 3 km at 20 deg (at 100 m/s, the seed's, so the
  opening load saturates the accelerometer);
* ``coning``: coning-trim15 from 3 km;
* ``ringsail``: droptest-ringsail from 10 km in light turbulence.

Each seed's log is reconstructed (``reconstruction.reconstruct`` and ``as_run`` with the
run's own case) and compared with the run after the first 10 s:

* tilt RMS and max error [deg] (targets <= 0.5 and <= 2);
* payload position RMS error [m], 3-D (target <= 2);
* the swing's frequency and damping ratio, fitted with ``analysis.oscillation.fit`` to the
  reconstructed pitch and to the run's over the same span: frequency within 2 %, damping
  ratio within 0.03;
* beside it, an AHRS on the same IMU samples (imufusion, Madgwick's revised AHRS: gain 0.5,
  acceleration rejection 10 deg), its tilt RMS error: the pendulum trap in numbers. It is
  skipped if imufusion is not installed (``pip install -e '.[bench]'``).

A target is judged per system on the median over seeds and on the worst seed; the first
is the estimator's accuracy, the second what one test can be off by. Both are printed.

Speed: 10 min of the ringsail's 200 Hz IMU data (and its barometer and GPS), as the whole
``chuteviz reconstruct`` process from the canonical CSV (target <= 10 s), with the filter
and smoother alone and the AHRS on the same samples for scale. The numba kernels are
compiled (and cached) before anything is timed.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _bench_env  # noqa: F401 - before numpy: the environment its processes run in
import numpy as np

import chuteviz
from chuteviz import reconstruction, sensors
from chuteviz.analysis import oscillation
from chuteviz.sensors.truth import mounting

SYSTEMS = {
    "swing": ("baseline", {"initial.altitude_m": 3000.0, "initial.pitch_deg": 20.0}, 200.0),
    "coning": ("coning-trim15", {"initial.altitude_m": 3000.0}, None),
    "ringsail": ("droptest-ringsail", {"initial.altitude_m": 10000.0,
                                       "wind.turbulence.intensity": "light"}, None),
}
AFTER_S = 10.0
TARGETS = {"tilt_rms_deg": 0.5, "tilt_max_deg": 2.0, "position_rms_m": 2.0,
           "frequency_pct": 2.0, "damping": 0.03}
SPEED_TARGET_S = 10.0
SPEED_SPAN_S = 600.0


def ahrs_tilt(log: sensors.SensorLog) -> tuple[np.ndarray, np.ndarray] | None:
    """The tilt [rad] of the symmetry axis by imufusion's AHRS, at the gyro's stamps."""
    try:
        import imufusion
    except ImportError:
        return None
    t = log.streams["gyro"]["time_s"]
    gyro = np.degrees(log.vector("gyro"))
    accel = log.at("accel", t) / 9.80665
    rate = 1.0 / float(np.median(np.diff(t)))
    ahrs = imufusion.Ahrs()
    st = imufusion.AhrsSettings()
    st.convention, st.gain, st.gyroscope_range = imufusion.CONVENTION_NED, 0.5, 2000.0
    st.acceleration_rejection, st.rejection_timeout = 10.0, int(5 * rate)
    st.sample_rate = int(round(rate))
    ahrs.set_settings(st)
    q = np.empty((len(t), 4))
    for i in range(len(t)):
        ahrs.update_no_magnetometer(gyro[i], accel[i])
        q[i] = ahrs.get_quaternion()
    from scipy.spatial.transform import Rotation

    R = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
    axis = R @ (mounting(log.imu_mounting_euler_zyx_deg).T @ np.array([0.0, 0.0, 1.0]))
    return t, np.arccos(np.clip(-axis[:, 2], -1.0, 1.0))


def one(traj, seed: int, fit_span: float | None, with_ahrs: bool) -> dict:
    t2 = dataclasses.replace(traj, case=traj.case.with_overrides({"sensors.seed": seed}))
    log = sensors.synthesize(t2, "mems")
    est = reconstruction.reconstruct(log, reconstruction.Settings(ground_height_m=0.0))
    rec, _ = reconstruction.as_run(est, traj.case)
    t = rec["time_s"]
    late = t > AFTER_S

    def truth(col, at=t):
        return np.interp(at, traj["time_s"], traj[col])

    e_tilt = np.degrees(rec["tilt_rad"] - truth("tilt_rad"))[late]
    e_pos = np.column_stack([rec[c] - truth(c) for c in
                             ("payload_east_m", "payload_north_m", "payload_altitude_m")])[late]
    span = t <= (fit_span or t[-1])
    f_rec = oscillation.fit(t[span], rec["pitch_rad"][span])
    f_true = oscillation.fit(t[span], truth("pitch_rad")[span])
    out = {"tilt_rms_deg": float(np.sqrt(np.mean(e_tilt**2))),
           "tilt_max_deg": float(np.max(np.abs(e_tilt))),
           "position_rms_m": float(np.sqrt(np.mean(np.sum(e_pos**2, axis=1)))),
           "frequency_pct": float(100 * abs(f_rec.frequency_hz / f_true.frequency_hz - 1)),
           "damping": float(abs(f_rec.damping_ratio - f_true.damping_ratio)),
           "f_true_hz": f_true.frequency_hz, "zeta_true": f_true.damping_ratio}
    if with_ahrs:
        got = ahrs_tilt(log)
        if got is not None:
            ta, tilt = got
            keep = ta > AFTER_S
            e = np.degrees(tilt - truth("tilt_rad", ta))[keep]
            out["ahrs_tilt_rms_deg"] = float(np.sqrt(np.mean(e**2)))
            out["ahrs_tilt_max_deg"] = float(np.max(np.abs(e)))
    return out


def accuracy(n_seeds: int) -> bool:
    ok = True
    for name, (preset, over, fit_span) in SYSTEMS.items():
        case = chuteviz.load_case(preset).with_overrides({**over, "solver.output_rate_hz": 200.0})
        traj = chuteviz.simulate(case)
        rows = [one(traj, seed, fit_span, seed == 0) for seed in range(n_seeds)]
        f0, z0 = rows[0]["f_true_hz"], rows[0]["zeta_true"]
        print(f"\n{name}: {preset}, {traj['time_s'][-1]:.0f} s, the run's pitch fits "
              f"f = {f0:.4f} Hz, zeta = {z0:.3f}" + (f" over the first {fit_span:g} s"
                                                     if fit_span else ""))
        for key, target in TARGETS.items():
            v = [r[key] for r in rows]
            med, worst = statistics.median(v), max(v)
            verdict = "PASS" if med <= target else "FAIL"
            ok &= med <= target
            print(f"  {key:15s} median {med:7.3f}  worst {worst:7.3f}  target <= {target:g}  "
                  f"{verdict} (median){'' if worst <= target else ', worst seed over'}")
        if "ahrs_tilt_rms_deg" in rows[0]:
            print(f"  AHRS (imufusion) on seed 0: tilt RMS {rows[0]['ahrs_tilt_rms_deg']:.2f} "
                  f"deg, max {rows[0]['ahrs_tilt_max_deg']:.2f} deg; chuteviz on seed 0: RMS "
                  f"{rows[0]['tilt_rms_deg']:.2f} deg, max {rows[0]['tilt_max_deg']:.2f} deg")
        else:
            print("  AHRS baseline skipped: imufusion is not installed "
                  "(pip install -e '.[bench]')")
    return ok


def speed() -> bool:
    preset, over, _ = SYSTEMS["ringsail"]
    case = chuteviz.load_case(preset).with_overrides({**over, "solver.output_rate_hz": 200.0})
    traj = chuteviz.simulate(case)
    log = sensors.synthesize(traj, "mems")
    streams = {k: {c: v[v_t <= SPEED_SPAN_S] for c, v in s.items()}
               for k, s in log.streams.items() for v_t in [s["time_s"]]}
    log = dataclasses.replace(log, streams=streams)
    n = log.count("gyro")
    reconstruction.reconstruct(log)            # compiles, or loads the cache
    t0 = time.perf_counter()
    reconstruction.reconstruct(log)
    t_filter = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        csv = Path(d) / "ten-minutes.csv"
        sensors.write_csv(log, csv)
        cmd = [sys.executable, "-m", "chuteviz", "reconstruct", str(csv), "-o",
               str(Path(d) / "r.csv"), "--force"]
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
    t_cli = statistics.median(times)
    t0 = time.perf_counter()
    have_ahrs = ahrs_tilt(log) is not None
    t_ahrs = time.perf_counter() - t0
    print(f"\nspeed: {n} IMU samples ({n / 200.0:.0f} s at 200 Hz), "
          f"{log.count('baro')} barometer and {log.count('gps')} GPS samples")
    print(f"  filter and smoother (2 passes)    {t_filter:6.2f} s")
    if have_ahrs:
        print(f"  AHRS (imufusion), same samples    {t_ahrs:6.2f} s  (the filter takes "
              f"{t_filter / t_ahrs:.1f}x)")
    verdict = "PASS" if t_cli <= SPEED_TARGET_S else "FAIL"
    print(f"  chuteviz reconstruct, whole process from the CSV (median of 3)  {t_cli:6.2f} s  "
          f"target <= {SPEED_TARGET_S:g} s  {verdict}")
    return t_cli <= SPEED_TARGET_S


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, default=5, help="sensor-noise seeds per system")
    args = p.parse_args()
    _bench_env.announce("bench_reconstruction", "90 s with 5 seeds (4 min with 20)")
    ok = accuracy(args.seeds)
    ok &= speed()
    print("\nPASS" if ok else "\nFAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
