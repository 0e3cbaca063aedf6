"""Reconstruct the flown motion from a test's sensor log: alignment, the error-state filter
and smoother (:mod:`.kernel`), and the motion in the system's terms (docs/reconstruction.md,
"The estimator").

The noise model comes from a sensor grade (``mems`` unless told), with margins for what the
filter does not model: the scale-factor and misalignment errors act as a bias proportional
to the reading. Of the specific force, which stays near g along the IMU's axis, that bias is
about constant (the accelerometer bias's prior grows by it); of the rates it varies over a
swing (the gyro's bias walk grows by it over :data:`UNMODELLED_TIME_S`). A horizontal
accelerometer bias and a tilt read the same in a steady descent; only the attitude's changes
tell them apart, and an unmodelled error proportional to the force fools that, so the bias
is let wander by its prior 1-sigma in :data:`ACCEL_BIAS_MEMORY_S`: the tilt's 1-sigma then
stays honest (about the bias over g in a steady descent).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np
from scipy.spatial.transform import Rotation

from chuteviz.errors import DataFileError
from chuteviz.reconstruction import alignment, events
from chuteviz.reconstruction import kernel as kn
from chuteviz.sensors.findings import saturated
from chuteviz.sensors.geodesy import geodetic_to_ned
from chuteviz.sensors.grades import Grade, load_grade
from chuteviz.sensors.log import SensorLog
from chuteviz.sensors.truth import mounting

STANDARD_GRAVITY = 9.80665
#: the time over which the scale-factor and misalignment errors of a varying reading change
#: as much as the reading does: a swing's period, about [s]
UNMODELLED_TIME_S = 10.0
#: a saturated reading's unknown excess, 1-sigma, in ranges (an opening load can be several
#: times an accelerometer's range: 112 g on a 16 g part at the seed's release)
SATURATED_EXCESS = 10.0
#: the accelerometer bias wanders by its whole prior 1-sigma in about this time [s]: what a
#: swing says about it (the one way to tell a horizontal bias from a tilt) is kept that long
ACCEL_BIAS_MEMORY_S = 400.0
#: a barometer whose own scatter is more than this many times its grade's noise is taken
#: at its scatter (a grade that does not describe the log's sensor)
NOISIER = 1.5
#: an aligned heading less certain than this [rad] is searched for (``_search_heading``)
HEADING_SEARCH_RAD = np.radians(15.0)
HEADING_CANDIDATES = 12
HEADING_SEARCH_S = 60.0


@dataclass(frozen=True)
class Settings:
    """The estimator's settings (every one has a default: a grade's numbers)."""

    grade: str = "mems"
    epoch_hz: float = 50.0
    gate_sigma: float = 5.0
    baro_walk_m_sqrt_s: float = 0.2
    level_velocity_sigma_m_s: float = 30.0
    gravity_m_s2: float = STANDARD_GRAVITY
    ground_height_m: float | None = None
    atmosphere: str = "us1976"
    passes: int = 2


@dataclass(frozen=True, eq=False)
class Estimate:
    """The smoothed motion at the filter's epochs (read-only arrays, SI, NED about the
    reference point at ``ground_height_m``).

    ``columns``: ``time_s``; ``north_m``, ``east_m``, ``down_m`` and ``velocity_*`` of the
    IMU point; ``quat_w``..``quat_z`` (IMU to NED); the biases; each with ``sigma_*``; and
    the derived ``axis_*`` (the symmetry axis, payload to canopy, NED), ``tilt_rad``,
    ``pitch_rad`` and ``yaw_rad`` (the seed's θ and φ of the axis at heading 0, so that no
    spin enters), their rates as P and Q of a body frame that does not spin, ``altitude_m``
    (the IMU's, above the ground) and ``spin_rate_rad_s`` (about the axis).
    """

    columns: Mapping[str, np.ndarray] = field(repr=False)
    events: events.Events
    alignment: alignment.Alignment
    unobserved: tuple[str, ...]
    used: Mapping[str, int]
    rejected: Mapping[str, int]
    settings: Settings
    source: str = ""
    ground_height_m: float = 0.0           # the ground the altitudes are above
    imu_mounting_euler_zyx_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    imu_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)   # from the payload CG
    notes: tuple[str, ...] = ()            # what the log showed that the grade did not say

    def __post_init__(self):
        cols = {}
        for k, v in self.columns.items():
            a = np.array(v, dtype=float)
            a.setflags(write=False)
            cols[k] = a
        object.__setattr__(self, "columns", MappingProxyType(cols))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


def _imu(log: SensorLog):
    """The gyro's stamps, its rates, and the accelerometer at them (linear between its own
    samples), with each sample's saturation."""
    if log.count("gyro") < 3 or log.count("accel") < 3:
        raise DataFileError(f"{log.name}: a reconstruction needs an IMU: gyro and accelerometer "
                            "samples (this log has "
                            f"{', '.join(log.streams) or 'none'})")
    t = log.streams["gyro"]["time_s"]
    ta = log.streams["accel"]["time_s"]
    keep = (t >= ta[0]) & (t <= ta[-1])
    t = t[keep]
    gyro = log.vector("gyro")[keep]
    accel = log.at("accel", t)
    sat_g = saturated(log, "gyro")[keep]
    sat_a_own = saturated(log, "accel").astype(float)
    sat_a = np.interp(t, ta, sat_a_own) > 0
    return t, gyro, accel, sat_g, sat_a


def pressure_altitude(pressure_pa: np.ndarray, model_name: str = "us1976") -> np.ndarray:
    """The altitude [m] at which the atmosphere model has the pressure (log-linear between
    5 m samples; below the model's floor, extended with its lowest slope)."""
    model = _model(model_name)
    lo, hi = model.altitude_range_m
    h = np.arange(lo, hi, 5.0)
    lnp = np.log(model(h).pressure_pa)
    x = np.log(np.maximum(pressure_pa, 1e-6))
    out = np.interp(-x, -lnp, h)
    below = x > lnp[0]
    slope = (h[1] - h[0]) / (lnp[1] - lnp[0])
    out[below] = h[0] + (x[below] - lnp[0]) * slope
    return out


def _model(atmosphere):
    from chuteviz import models

    return models.ATMOSPHERES.load(atmosphere)() if isinstance(atmosphere, str) else atmosphere


def _density(atmosphere, altitude_m: np.ndarray) -> np.ndarray:
    model = _model(atmosphere)
    return model(np.clip(altitude_m, *model.altitude_range_m)).density_kg_m3


def reconstruct(log: SensorLog, settings: Settings = Settings()) -> Estimate:
    """The flown motion of a test from its sensor log (module docstring).

    Raises
    ------
    DataFileError
        If the log has no IMU, or neither GPS nor a barometer.
    """
    grade: Grade = load_grade(settings.grade)
    gravity = settings.gravity_m_s2
    t, gyro, accel, sat_g, sat_a = _imu(log)
    ev = events.detect(t, gyro, accel, gravity, sat_a)
    start = ev.release_s
    tracks = _tracks(log, settings, grade)
    unobserved = []
    notes: list[str] = []
    C = mounting(log.imu_mounting_euler_zyx_deg)
    lever = C.T @ np.asarray(log.imu_position_m, float)     # IMU from the antenna, IMU axes
    al = _align(t, gyro, accel, ev, tracks, grade, gravity)
    # the run from release on
    run = t >= start
    t, gyro, accel, sat_g, sat_a = t[run], gyro[run], accel[run], sat_g[run], sat_a[run]
    every = max(1, int(round(1.0 / np.median(np.diff(t)) / settings.epoch_hz)))
    epochs = t[::every]
    R0 = al.imu_to_ned
    x0 = np.zeros(17)
    P0 = np.zeros((16, 16))
    _start_attitude(x0, P0, R0, al.tilt_sigma_rad, al.heading_sigma_rad)
    P0[9:12, 9:12] = np.eye(3) * max(grade.gyro.bias, 1e-4) ** 2
    P0[12:15, 12:15] = np.eye(3) * max(grade.accel.bias, 1e-3) ** 2
    meas = []      # (valid time, kind, value(3), variance(3))
    if tracks.gps_t is not None:
        _gps_prior(tracks, grade, t, accel, start, gravity, R0 @ lever, x0, P0, meas)
    else:
        unobserved += ["horizontal position and velocity (no GPS)",
                       "barometric altitude bias (no GPS: altitudes are pressure altitudes "
                       f"in {settings.atmosphere}, ground where the log ends)"]
        s2 = settings.level_velocity_sigma_m_s**2
        P0[0:2, 0:2] = np.eye(2) * 1e-6
        P0[3:5, 3:5] = np.eye(2) * s2
        meas += [(te, kn.LEVEL_VELOCITY, np.zeros(3), np.array([s2, s2, np.nan]))
                 for te in epochs]
        P0[15, 15] = 1e-6
    if tracks.baro_h is not None:
        _baro_prior(tracks, grade, t, accel, start, gravity, x0, P0, meas)
        grade_pa = _baro_noise_pa(grade)
        if tracks.baro_noise_pa > NOISIER * grade_pa:
            notes.append(f"barometer noise {tracks.baro_noise_pa:.1f} Pa, the log's own "
                         f"scatter, used (the {settings.grade} grade says {grade_pa:.1f} Pa)")
    else:
        unobserved.append("barometric altitude (no barometer)")
    packed = _pack(meas, epochs, settings.epoch_hz)
    noise = _noise(grade, gyro, gravity, P0, settings, tracks.gps_t is not None)
    if tracks.gps_t is not None and al.heading_sigma_rad > HEADING_SEARCH_RAD:
        al = _search_heading(al, t, gyro, accel, sat_g, sat_a, x0, P0, noise, gravity,
                             lever, every, packed, settings)
    if al.heading_sigma_rad >= alignment.UNKNOWN_HEADING:
        unobserved.append("heading (no GPS velocity with horizontal accelerations)")
    kept = None
    for k in range(settings.passes):
        X, Pp, Pm, Phi, dX, used, rejected, _nis = kn.forward(
            t, gyro, accel, sat_g, sat_a, x0, P0, noise, gravity, lever, every, *packed,
            settings.gate_sigma)
        try:
            _converged(log.name, epochs, X, Pp, used, rejected, gyro, settings.gate_sigma)
        except DataFileError as e:
            if kept is None:
                raise
            # a later pass that leaves its measurements: the pass before it stands
            notes.append(f"pass {k + 1} did not converge ({str(e)[len(log.name) + 2:]}); "
                         f"pass {k} is kept")
            break
        kept = (kn.smooth(X, Pp, Pm, Phi, dX), used, rejected)
        # the next pass starts from the attitude and biases the whole test says it started
        # with (its position and velocity from the measurements, as the first pass's)
        x0[6:] = kept[0][0][0, 6:]
    (Xs, Ps), used, rejected = kept
    cols = _columns(epochs, Xs, Ps, gyro[::every], C)
    if tracks.gps_t is None and tracks.baro_h is not None:
        # a barometer's pressure bias b moves the altitude by b / (rho g); when the ground is
        # where the log ends, by b (1/rho(h) - 1/rho(ground)) / g
        h0 = tracks.ground_m
        rho = _density(settings.atmosphere, cols["altitude_m"] + h0)
        rho0 = _density(settings.atmosphere, np.array([h0]))[0] \
            if settings.ground_height_m is None else np.inf
        spread = grade.baro.bias * np.abs(1.0 / rho - 1.0 / rho0) / gravity
        cols["sigma_altitude_m"] = np.hypot(cols["sigma_altitude_m"], spread)
    kinds = ("gps_position", "gps_velocity", "baro_altitude", "level_velocity")
    if tracks.gps_t is None and settings.ground_height_m is None and baro_end_up(cols):
        notes.append("the log ends in the air (still descending): its last altitude is "
                     "taken as the ground's; give the ground with --case")
    return Estimate(cols, ev, al, tuple(unobserved),
                    dict(zip(kinds, used.tolist())), dict(zip(kinds, rejected.tolist())),
                    settings, source=log.source, ground_height_m=tracks.ground_m,
                    imu_mounting_euler_zyx_deg=tuple(log.imu_mounting_euler_zyx_deg),
                    imu_position_m=tuple(log.imu_position_m), notes=tuple(notes))


def _start_attitude(x0, P0, R, tilt_sigma_rad, heading_sigma_rad):
    """The starting attitude (IMU to NED) into the state, and its 1-sigma, given as a
    global rotation (tilt about the horizontal axes, heading about down), carried into IMU
    axes into the covariance: delta-theta_local = R^T delta-theta_global (in place)."""
    q = Rotation.from_matrix(R).as_quat()          # x, y, z, w
    x0[6:10] = [q[3], q[0], q[1], q[2]]
    Sg = np.diag([tilt_sigma_rad**2, tilt_sigma_rad**2, heading_sigma_rad**2])
    P0[6:9, 6:9] = R.T @ Sg @ R


def _search_heading(al, t, gyro, accel, sat_g, sat_a, x0, P0, noise, gravity, lever,
                    every, packed, settings):
    """The heading at release, where the alignment could not tell it (a near-vertical
    release, little horizontal acceleration): the filter is run over the first
    :data:`HEADING_SEARCH_S` from each of :data:`HEADING_CANDIDATES` headings about the
    aligned one, and the start whose GPS innovations are the most likely (the least sum
    of normalised innovations squared) is kept, with a heading 1-sigma of half their
    spacing. ``x0`` and ``P0`` are set to it in place; returns the new alignment."""
    n = min(len(t), int(np.searchsorted(t, t[0] + HEADING_SEARCH_S)) + 1)
    n_epochs = (n - 1) // every + 1
    m_epoch = packed[0]
    inside = m_epoch < n_epochs
    sub = tuple(a[inside] for a in packed)
    spacing = 2.0 * np.pi / HEADING_CANDIDATES
    R0 = al.imu_to_ned
    best = None
    for k in range(HEADING_CANDIDATES):
        Rk = Rotation.from_rotvec([0.0, 0.0, k * spacing]).as_matrix() @ R0
        xk, Pk = x0.copy(), P0.copy()
        _start_attitude(xk, Pk, Rk, al.tilt_sigma_rad, 0.5 * spacing)
        *_, nis = kn.forward(t[:n], gyro[:n], accel[:n], sat_g[:n], sat_a[:n], xk, Pk, noise,
                             gravity, lever, every, *sub, settings.gate_sigma)
        score = float(nis[kn.GPS_POSITION] + nis[kn.GPS_VELOCITY])
        if best is None or score < best[0]:
            best = (score, k, Rk, xk, Pk)
    _, k, Rk, xk, Pk = best
    x0[:], P0[:, :] = xk, Pk
    turn = np.degrees(k * spacing)
    return alignment.Alignment(
        al.time_s, Rk, al.tilt_sigma_rad, 0.5 * spacing,
        f"{al.how}; heading then searched: {HEADING_CANDIDATES} starts "
        f"{np.degrees(spacing):.0f} deg apart over the first {HEADING_SEARCH_S:.0f} s, the "
        f"best {turn:.0f} deg from the aligned one")


#: a reconstruction that gates out more than this share of an aiding sensor's samples has
#: left them: it is refused, not written
MAX_REJECTED = 0.5


def _converged(name, epochs, X, P, used, rejected, gyro, gate):
    """Refuse a filter pass that diverged: a state or covariance no longer finite, or the
    GPS or barometer gated out at more than :data:`MAX_REJECTED` of its samples."""
    spin = float(np.degrees(np.median(np.linalg.norm(gyro, axis=1))))
    hint = (f"; the log turns at a median {spin:.0f} deg/s" if spin > 90 else "") + \
        "; the sensors' grade (--sensors FILE with their real noise) or GPS may let it follow"
    finite = np.isfinite(X).all(axis=1) & np.isfinite(P).all(axis=(1, 2))
    if not finite.all():
        t_bad = float(epochs[np.argmin(finite)])
        raise DataFileError(f"{name}: the reconstruction diverged at t = {t_bad:.2f} s (its "
                            f"state is no longer finite){hint}")
    for k, kind in ((kn.GPS_POSITION, "GPS position"), (kn.BARO_ALTITUDE, "barometer")):
        n = used[k] + rejected[k]
        if n and rejected[k] > MAX_REJECTED * n:
            raise DataFileError(
                f"{name}: the reconstruction did not follow its {kind}: it gated out "
                f"{100 * rejected[k] / n:.0f} % of the samples as more than {gate:g} sigma from "
                f"its state{hint}")


@dataclass(frozen=True)
class _Tracks:
    """The aiding measurements in the filter's terms: GPS as NED about the reference at the
    ground (valid at ``gps_t``, the stamps less the latency), barometric altitude."""

    ground_m: float
    baro_noise_pa: float = 0.0      # the barometer's white noise as the log shows it
    gps_t: np.ndarray | None = None
    gps_ned: np.ndarray | None = None
    gps_vel: np.ndarray | None = None
    baro_t: np.ndarray | None = None
    baro_h: np.ndarray | None = None


def _tracks(log: SensorLog, settings: Settings, grade: Grade) -> _Tracks:
    """GPS and barometer, and the ground: given, else where the GPS (or the barometer) is
    in the log's last 2 s."""
    given = settings.ground_height_m

    def ground(h, tt):
        return given if given is not None else float(np.median(h[tt >= tt[-1] - 2.0]))

    kw = {}
    baro = log.streams.get("baro")
    if baro is not None and len(baro["time_s"]):
        kw["baro_t"] = baro["time_s"]
        kw["baro_h"] = pressure_altitude(baro["pressure_pa"], settings.atmosphere)
        kw["baro_noise_pa"] = scatter(baro["pressure_pa"])
    g = log.streams.get("gps")
    if g is not None and len(g["time_s"]) >= 3:
        ref = log.gps_reference_lat_lon_deg or (float(g["gps_lat_deg"][0]),
                                                float(g["gps_lon_deg"][0]))
        h0 = ground(g["gps_alt_m"], g["time_s"])
        kw["gps_t"] = g["time_s"] - grade.gps.latency_s
        kw["gps_ned"] = geodetic_to_ned(g["gps_lat_deg"], g["gps_lon_deg"], g["gps_alt_m"],
                                        ref, h0)
        if "gps_vel_n_m_s" in g:
            kw["gps_vel"] = np.column_stack([g["gps_vel_n_m_s"], g["gps_vel_e_m_s"],
                                             g["gps_vel_d_m_s"]])
    elif "baro_h" in kw:
        h0 = ground(kw["baro_h"], kw["baro_t"])
    else:
        raise DataFileError(f"{log.name}: a reconstruction needs GPS or a barometer besides "
                            "the IMU (this log has neither)")
    return _Tracks(h0, **kw)


def _align(t, gyro, accel, ev, tracks, grade, gravity):
    """From GPS and gravity at the start; else from a still period; else level."""
    al = None
    if tracks.gps_vel is not None:
        al = alignment.from_gps(t, gyro, accel, tracks.gps_t, tracks.gps_vel, gravity,
                                ev.release_s, grade.gps.velocity_m_s, grade.gyro.bias)
    if al is None and np.isfinite(ev.still_end_s):
        al = alignment.from_still(t, accel, ev.still_start_s, ev.still_end_s,
                                  grade.accel.noise_density * np.sqrt(grade.accel.rate_hz),
                                  grade.accel.bias)
    return al if al is not None else alignment.level_start(t, accel, ev.release_s)


def _departure(t, accel, t0, t1, gravity):
    """The largest departure of |f| from g in [t0, t1] [m/s²]."""
    inside = (t >= t0) & (t <= t1)
    if not inside.any():
        return 0.0
    return float(np.max(np.abs(np.linalg.norm(accel[inside], axis=1) - gravity)))


def _gps_prior(tr: _Tracks, grade, t, accel, start, gravity, lever_ned, x0, P0, meas):
    """GPS fixes as measurements, and the start from them (in place)."""
    e = grade.gps
    var_p = np.array([e.horizontal_m**2, e.horizontal_m**2, e.vertical_m**2])
    var_v = np.full(3, e.velocity_m_s**2)
    for k in range(len(tr.gps_t)):
        meas.append((tr.gps_t[k], kn.GPS_POSITION, tr.gps_ned[k], var_p))
        if tr.gps_vel is not None and np.all(np.isfinite(tr.gps_vel[k])):
            meas.append((tr.gps_t[k], kn.GPS_VELOCITY, tr.gps_vel[k], var_v))
    x0[0:3] = [np.interp(start, tr.gps_t, tr.gps_ned[:, k]) for k in range(3)]
    x0[0:3] += lever_ned
    # before the first fix the state is the first fix's, as uncertain as the specific
    # force in the gap can have moved it (an opening shock can fall there)
    after = tr.gps_t >= start
    gap = max(float(tr.gps_t[after][0]) - start, 0.0) if after.any() else 0.0
    var_v_gap = (_departure(t, accel, start, start + gap + 0.2, gravity) * gap) ** 2
    if tr.gps_vel is not None:
        x0[3:6] = [np.interp(start, tr.gps_t, tr.gps_vel[:, k]) for k in range(3)]
        P0[3:6, 3:6] = np.eye(3) * ((2.0 * e.velocity_m_s) ** 2 + var_v_gap)
    else:
        P0[3:6, 3:6] = np.eye(3) * (4.0 + var_v_gap)
    P0[0:3, 0:3] = np.diag(var_p) + np.eye(3) * P0[3, 3] * gap**2
    P0[15, 15] = 30.0**2 if tr.baro_h is not None else 1e-6


def _baro_noise_pa(grade: Grade) -> float:
    """The grade's barometer white noise with its quantisation's (q / sqrt 12) [Pa]."""
    return float(np.hypot(grade.baro.noise, grade.baro.quantum / np.sqrt(12.0)))


def scatter(values: np.ndarray) -> float:
    """A sampled signal's white noise, from the scatter of its successive differences about
    their median (1.4826 MAD, over √2): robust to the signal's own trend and to outliers."""
    d = np.diff(np.asarray(values, float))
    if len(d) < 10:
        return 0.0
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(2.0))


def _baro_prior(tr: _Tracks, grade, t, accel, start, gravity, x0, P0, meas):
    """Barometric altitudes as measurements; without GPS, the start from them (in place).
    The barometer's noise is the grade's, or the log's own scatter where that is more than
    :data:`NOISIER` times larger."""
    noise = _baro_noise_pa(grade)
    if tr.baro_noise_pa > NOISIER * noise:
        noise = tr.baro_noise_pa
    rho_g = 1.2 * gravity * np.exp(-np.maximum(tr.baro_h, 0.0) / 8500.0)  # dp/dh, roughly
    var_h = np.maximum((noise / rho_g) ** 2, 0.01)
    for k in range(len(tr.baro_h)):
        meas.append((tr.baro_t[k], kn.BARO_ALTITUDE,
                     np.array([tr.baro_h[k] - tr.ground_m, 0.0, 0.0]),
                     np.array([var_h[k], np.nan, np.nan])))
    if tr.gps_t is None:
        # the start from the barometer: its altitude, and its rate over the first second
        first = (tr.baro_t >= start) & (tr.baro_t <= start + 1.0)
        x0[2] = -(np.interp(start, tr.baro_t, tr.baro_h) - tr.ground_m)
        P0[2, 2] = var_h[0] + 1.0
        if first.sum() >= 3:
            x0[5] = -np.polyfit(tr.baro_t[first], tr.baro_h[first], 1)[0]
            P0[5, 5] = 25.0 + _departure(t, accel, start, start + 1.0, gravity) ** 2


def _pack(meas, epochs, epoch_hz):
    """The measurements in time order as the kernel's arrays: each one's epoch, its time
    from it, kind, value and variance (those outside the filtered span dropped)."""
    meas.sort(key=lambda m: m[0])
    mt = np.array([m[0] for m in meas])
    inside = (mt >= epochs[0]) & (mt <= epochs[-1] + 0.5 / epoch_hz)
    meas = [m for m, ok in zip(meas, inside) if ok]
    mt = mt[inside]
    m_epoch = np.clip(np.round(np.interp(mt, epochs, np.arange(len(epochs)))).astype(np.int64),
                      0, len(epochs) - 1)
    return (m_epoch, mt - epochs[m_epoch], np.array([m[1] for m in meas], np.int64),
            np.array([m[2] for m in meas]).reshape(-1, 3),
            np.array([m[3] for m in meas]).reshape(-1, 3))


def _noise(grade, gyro, gravity, P0, settings, with_gps):
    """The process noise (and the accelerometer bias's prior, in place in ``P0``).

    Scale factor and misalignment act as a bias proportional to the reading. Of a specific
    force that stays near g along the IMU's axis, a constant one (the bias's prior grows);
    of the rates and the force's changes, one that varies over a swing (the walks grow).
    """
    k_g = grade.gyro.scale_factor**2 + 2.0 * grade.gyro.misalignment**2
    k_a = grade.accel.scale_factor**2 + 2.0 * grade.accel.misalignment**2
    P0[12:15, 12:15] += np.eye(3) * k_a * gravity**2
    rate_var = float(np.mean(np.sum(gyro**2, axis=1)))
    return np.array([
        grade.gyro.noise_density**2, grade.accel.noise_density**2,
        grade.gyro.bias_walk**2 + k_g * rate_var / UNMODELLED_TIME_S,
        grade.accel.bias_walk**2 + 2.0 * P0[12, 12] / ACCEL_BIAS_MEMORY_S,
        settings.baro_walk_m_sqrt_s**2 if with_gps else 0.0,
        (SATURATED_EXCESS * (grade.gyro.range or 35.0)) ** 2,
        (SATURATED_EXCESS * (grade.accel.range or 160.0)) ** 2])


def baro_end_up(cols) -> bool:
    """Whether the estimate is still descending at its end (faster than 2 m/s over the
    last 2 s): a log cut before the landing."""
    t = cols["time_s"]
    tail = t >= t[-1] - 2.0
    return bool(np.median(cols["velocity_down_m_s"][tail]) > 2.0)


def _columns(t, X, P, gyro, C):
    """The smoothed states as named columns, with their 1-sigma, and the symmetry axis."""
    sig = np.sqrt(np.maximum(np.einsum("nii->ni", P), 0.0))
    cols = {"time_s": t}
    for i, name in enumerate(("north_m", "east_m", "down_m", "velocity_north_m_s",
                              "velocity_east_m_s", "velocity_down_m_s")):
        cols[name] = X[:, i]
        cols["sigma_" + name] = sig[:, i]
    for i, c in enumerate("wxyz"):
        cols["quat_" + c] = X[:, 6 + i]
    for i, c in enumerate("xyz"):
        cols[f"gyro_bias_{c}_rad_s"] = X[:, 10 + i]
        cols[f"accel_bias_{c}_m_s2"] = X[:, 13 + i]
        cols[f"sigma_attitude_{c}_rad"] = sig[:, 6 + i]
    cols["baro_bias_m"] = X[:, 16]
    R = Rotation.from_quat(np.column_stack([X[:, 7], X[:, 8], X[:, 9], X[:, 6]])).as_matrix()
    axis_imu = C.T @ np.array([0.0, 0.0, 1.0])          # display z in IMU axes
    axis = R @ axis_imu
    for i, c in enumerate(("north", "east", "down")):
        cols[f"axis_{c}"] = axis[:, i]
    cols["tilt_rad"] = np.arccos(np.clip(-axis[:, 2], -1.0, 1.0))
    # the seed's theta and phi of the body z axis (canopy to payload, -axis) at heading 0:
    # z_b = (cos phi sin theta, -sin phi, cos phi cos theta) in NED; no spin enters
    zb = -axis
    theta = np.arctan2(zb[:, 0], zb[:, 2])
    phi = -np.arcsin(np.clip(zb[:, 1], -1.0, 1.0))
    cols["pitch_rad"], cols["yaw_rad"] = theta, phi
    # the rates of a body frame that does not spin, at heading 0: P = phi', Q = theta' cos phi
    cols["yaw_rate_rad_s"] = np.gradient(phi, t)
    cols["pitch_rate_rad_s"] = np.gradient(np.unwrap(theta), t) * np.cos(phi)
    cols["altitude_m"] = -X[:, 2]
    cols["sigma_altitude_m"] = sig[:, 2]
    # tilt's 1-sigma: the attitude error about the horizontal axis normal to the axis' plane
    Pth = P[:, 6:9, 6:9]
    horiz = np.cross(axis, [0.0, 0.0, 1.0])
    nrm = np.linalg.norm(horiz, axis=1, keepdims=True)
    horiz = np.where(nrm > 1e-9, horiz / np.maximum(nrm, 1e-12), [1.0, 0.0, 0.0])
    d_local = np.einsum("nji,nj->ni", R, horiz)
    cols["sigma_tilt_rad"] = np.sqrt(np.einsum("ni,nij,nj->n", d_local, Pth, d_local))
    # pitch's and yaw's: the axis moves by d(z_b) = [a]x d(theta_global), d(theta_global) =
    # R d(theta_local); theta = atan2(z_b0, z_b2), phi = -asin(z_b1)
    ax = np.zeros((len(t), 3, 3))
    ax[:, 0, 1], ax[:, 0, 2], ax[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    ax[:, 1, 0], ax[:, 2, 0], ax[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    J = ax @ R                                        # d(z_b) / d(theta_local)
    rho2 = np.maximum(zb[:, 0] ** 2 + zb[:, 2] ** 2, 1e-12)
    g_theta = np.column_stack([zb[:, 2] / rho2, np.zeros(len(t)), -zb[:, 0] / rho2])
    g_phi = np.zeros((len(t), 3))
    g_phi[:, 1] = -1.0 / np.sqrt(np.maximum(1.0 - zb[:, 1] ** 2, 1e-12))
    for name, g in (("sigma_pitch_rad", g_theta), ("sigma_yaw_rad", g_phi)):
        row = np.einsum("ni,nij->nj", g, J)
        cols[name] = np.sqrt(np.einsum("ni,nij,nj->n", row, Pth, row))
    w = gyro - X[:, 10:13]
    cols["spin_rate_rad_s"] = w @ axis_imu
    return cols
