"""The estimator's compiled loops: an error-state extended Kalman filter driven by the IMU,
and its Rauch-Tung-Striebel smoother (docs/reconstruction.md, "The estimator").

**Nominal state** (17 numbers): the IMU point's NED position p [m] and velocity v [m/s],
the attitude quaternion q (IMU axes to NED, scalar first), the gyro bias b_g [rad/s], the
accelerometer bias b_a [m/s²] and the barometric altitude bias b_h [m].

**Error state** (16): δp, δv, δθ (the attitude error as a small rotation in IMU axes,
q_true = q ⊗ Exp(δθ)), δb_g, δb_a, δb_h.

**Propagation** over an IMU step dt, with the mean of the step's two samples (ω = ω̃ − b_g,
f = f̃ − b_a; R the attitude matrix; g the gravity vector, NED)::

    q ← q ⊗ Exp(ω dt),   v ← v + (R f + g) dt,   p ← p + v dt + ½ (R f + g) dt²

    δp' = δv,  δv' = −R [f]× δθ − R δb_a + n_a,  δθ' = −[ω]× δθ − δb_g + n_g,
    δb_g' = w_g,  δb_a' = w_a,  δb_h' = w_h

(the attitude error's transition over a step taken exactly, Exp(−ω dt), Solà §5.4.3, not
to first order, which grows a spinning payload's unobserved attitude error every step)

with white noises of spectral densities N_g², N_a² (the sensors' noise densities) and the
bias walks'. A step with a saturated sample adds (σ_sat dt)² to the attitude (gyro) or the
velocity (accelerometer) variance: its reading is only a bound, the excess unknown.

**Updates** are scalar, one measurement component at a time, in Joseph form, at *epochs*:
every ``epoch_every`` IMU samples. A measurement valid at t_m is applied at the nearest
epoch t_e with its prediction carried to t_m to first order (τ = t_m − t_e, under half an
epoch). An innovation beyond ``gate`` standard deviations is rejected and counted. After
an epoch's updates the error is injected into the nominal state and reset (the attitude
block of the covariance through G = I − [½ δθ]×).

**The smoother** runs backwards over the epochs (Rauch-Tung-Striebel on the error state):
C_e = P_e Φ_eᵀ (P⁻_{e+1})⁻¹, δx^s_e = C_e (Δx_{e+1} + δx^s_{e+1}), P^s_e = P_e + C_e (P^s_{e+1}
− P⁻_{e+1}) C_eᵀ, where Φ_e is the error transition from epoch e to e+1, P⁻ the covariance
before an epoch's updates and Δx the correction those updates made.

Written here rather than with filterpy: its filters step one sample per Python call (120 000
calls for 10 minutes of 200 Hz data, several seconds each way) and have no multiplicative
(quaternion) reset or error-state smoother.

References
----------
.. [1] J. Solà, "Quaternion kinematics for the error-state Kalman filter",
   arXiv:1711.02508, 2017: §5 (the error-state kinematics, eqs. 236-247 in local angular
   error), §6.3 (the reset), §7.
.. [2] H. E. Rauch, F. Tung and C. T. Striebel, "Maximum likelihood estimates of linear
   dynamic systems", AIAA Journal 3(8), 1965, pp. 1445-1450.
.. [3] P. D. Groves, Principles of GNSS, Inertial, and Multisensor Integrated Navigation
   Systems, 2nd ed., Artech House, 2013: §14.2 (lever arms), §17.2 (Joseph form).
"""

from __future__ import annotations

import numpy as np
from numba import njit

N = 16
#: error-state slices
IP, IV, ITH, IBG, IBA, IBH = 0, 3, 6, 9, 12, 15
#: measurement kinds
GPS_POSITION, GPS_VELOCITY, BARO_ALTITUDE, LEVEL_VELOCITY = 0, 1, 2, 3


@njit(cache=True)
def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@njit(cache=True)
def _qmul(a, b):
    return np.array([
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]])


@njit(cache=True)
def _qexp(r):
    """The quaternion of the rotation vector r [rad]."""
    a = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    if a < 1e-12:
        return np.array([1.0, 0.5 * r[0], 0.5 * r[1], 0.5 * r[2]])
    s = np.sin(0.5 * a) / a
    return np.array([np.cos(0.5 * a), s * r[0], s * r[1], s * r[2]])


@njit(cache=True)
def _qmat(q):
    w, x, y, z = q[0], q[1], q[2], q[3]
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@njit(cache=True)
def _rotation(r):
    """The rotation matrix Exp(r) of a rotation vector (Rodrigues). Exactly orthogonal: the
    first-order transition I - [w]x dt grows an unobserved attitude error's variance by
    (1 + |w|^2 dt^2) a step, and on a real descent spinning at 200 deg/s, logged at 100 Hz
    without GPS, the state stopped being finite within 100 s."""
    th = np.sqrt(np.sum(r * r))
    K = _skew(r)
    if th < 1e-8:
        return np.eye(3) + K
    return np.eye(3) + np.sin(th) / th * K + (1.0 - np.cos(th)) / (th * th) * (K @ K)


@njit(cache=True)
def _inject(x, dx):
    """The nominal state with an error-state correction applied."""
    out = x.copy()
    out[0:6] += dx[0:6]
    q = _qmul(x[6:10], _qexp(dx[6:9]))
    out[6:10] = q / np.sqrt(np.sum(q * q))
    out[10:17] += dx[9:16]
    return out


@njit(cache=True)
def _scalar_update(P, dx, h, innov, r, gate):
    """One scalar measurement: innovation ``innov`` (measured minus predicted from the
    nominal state), row ``h``, variance ``r``. Returns whether it was used, and its
    normalised innovation squared (the gate's square for one gated out)."""
    ph = P @ h
    s = h @ ph + r
    nu = innov - h @ dx
    if nu * nu > gate * gate * s:
        return False, gate * gate
    k = ph / s
    dx += k * nu
    ikh = np.eye(N) - np.outer(k, h)
    P[:, :] = ikh @ P @ ikh.T + r * np.outer(k, k)
    return True, nu * nu / s


@njit(cache=True)
def forward(t, gyro, accel, sat_gyro, sat_accel, x0, P0, noise, gravity, lever,  # noqa: C901
            epoch_every, m_epoch, m_tau, m_kind, m_value, m_var, gate):
    """The filter over every IMU sample.

    Parameters
    ----------
    t, gyro, accel, sat_gyro, sat_accel : (n,), (n, 3), (n, 3), (n,), (n,)
        The IMU's stamps [s], rates [rad/s], specific forces [m/s²] and saturation flags.
    x0, P0 : (17,), (16, 16)
        The nominal state and error covariance at ``t[0]``.
    noise : (7,)
        N_g², N_a², the bias-walk densities² of the gyro, accelerometer and barometric
        altitude (per second), and the variances of a saturated gyro's and accelerometer's
        unknown excess [(rad/s)², (m/s²)²].
    gravity : float
        [m/s²], down.
    lever : (3,)
        The IMU from the GPS antenna, IMU axes [m].
    epoch_every : int
    m_epoch, m_tau, m_kind, m_value, m_var : (m,), (m,), (m,), (m, 3), (m, 3)
        Each measurement's epoch (sorted), time from it [s], kind, value and component
        variances (NaN: a component not measured).
    gate : float
        Innovations beyond this many sigma are rejected.

    Returns
    -------
    X, P_post, P_prior, Phi, dX : (E, 17), (E, 16, 16), (E, 16, 16), (E, 16, 16), (E, 16)
        Per epoch: the state and covariance after its updates, the covariance before them,
        the transition to the next epoch, the correction its updates made.
    used, rejected : (4,) int arrays
        Measurement components used and gated out, by kind.
    nis : (4,)
        The sum of their normalised innovations squared, by kind (a gated-out one counts
        the gate's square): how well a start explains the measurements.
    """
    n = len(t)
    n_epochs = (n - 1) // epoch_every + 1
    X = np.empty((n_epochs, 17))
    P_post = np.empty((n_epochs, N, N))
    P_prior = np.empty((n_epochs, N, N))
    Phi = np.empty((n_epochs, N, N))
    dX = np.zeros((n_epochs, N))
    used = np.zeros(4, np.int64)
    rejected = np.zeros(4, np.int64)
    nis = np.zeros(4)
    x = x0.copy()
    P = P0.copy()
    g = np.array([0.0, 0.0, gravity])
    phi = np.eye(N)
    j = 0
    m = len(m_epoch)
    for k in range(n):
        if k > 0:
            dt = t[k] - t[k - 1]
            w = 0.5 * (gyro[k] + gyro[k - 1]) - x[10:13]
            f = 0.5 * (accel[k] + accel[k - 1]) - x[13:16]
            R = _qmat(x[6:10])
            a = R @ f + g
            x[0:3] += x[3:6] * dt + 0.5 * a * dt * dt
            x[3:6] += a * dt
            q = _qmul(x[6:10], _qexp(w * dt))
            x[6:10] = q / np.sqrt(np.sum(q * q))
            F = np.eye(N)
            for i in range(3):
                F[IP + i, IV + i] = dt
                F[ITH + i, IBG + i] = -dt
            F[IV:IV + 3, ITH:ITH + 3] = -R @ _skew(f) * dt
            F[IV:IV + 3, IBA:IBA + 3] = -R * dt
            F[ITH:ITH + 3, ITH:ITH + 3] = _rotation(-w * dt)
            P = F @ P @ F.T
            qg = noise[0] * dt + (noise[5] * dt * dt if sat_gyro[k] or sat_gyro[k - 1] else 0.0)
            qa = noise[1] * dt + (noise[6] * dt * dt if sat_accel[k] or sat_accel[k - 1]
                                  else 0.0)
            for i in range(3):
                P[IV + i, IV + i] += qa
                P[ITH + i, ITH + i] += qg
                P[IBG + i, IBG + i] += noise[2] * dt
                P[IBA + i, IBA + i] += noise[3] * dt
            P[IBH, IBH] += noise[4] * dt
            phi = F @ phi
        if k % epoch_every != 0:
            continue
        e = k // epoch_every
        if e > 0:
            Phi[e - 1] = phi
        phi = np.eye(N)
        P_prior[e] = P
        dx = np.zeros(N)
        R = _qmat(x[6:10])
        w = gyro[k] - x[10:13]
        f = accel[k] - x[13:16]
        while j < m and m_epoch[j] == e:
            kind, tau = m_kind[j], m_tau[j]
            for c in range(3):
                r = m_var[j, c]
                if np.isnan(r):
                    continue
                h = np.zeros(N)
                if kind == GPS_POSITION:
                    rl = R @ lever
                    pred = x[c] - rl[c] + x[3 + c] * tau
                    h[IP + c] = 1.0
                    h[IV + c] = tau
                    h[ITH:ITH + 3] = (R @ _skew(lever))[c]
                elif kind == GPS_VELOCITY:
                    wl = np.cross(w, lever)
                    rwl = R @ wl
                    pred = x[3 + c] - rwl[c] + ((R @ f)[c] + g[c]) * tau
                    h[IV + c] = 1.0
                    h[ITH:ITH + 3] = (R @ _skew(wl))[c]
                elif kind == BARO_ALTITUDE:
                    if c > 0:
                        continue
                    pred = -(x[2] + x[5] * tau) + x[16]
                    h[IP + 2] = -1.0
                    h[IV + 2] = -tau
                    h[IBH] = 1.0
                else:   # LEVEL_VELOCITY: a weak zero-mean horizontal velocity, no GPS
                    if c > 1:
                        continue
                    pred = x[3 + c]
                    h[IV + c] = 1.0
                # a pseudo-measurement is an assumption, never an outlier
                g_j = np.inf if kind == LEVEL_VELOCITY else gate
                ok, z2 = _scalar_update(P, dx, h, m_value[j, c] - pred, r, g_j)
                nis[kind] += z2
                if ok:
                    used[kind] += 1
                else:
                    rejected[kind] += 1
            j += 1
        x = _inject(x, dx)
        G = np.eye(N)
        G[ITH:ITH + 3, ITH:ITH + 3] = np.eye(3) - 0.5 * _skew(dx[ITH:ITH + 3])
        P = G @ P @ G.T
        P = 0.5 * (P + P.T)
        X[e] = x
        P_post[e] = P
        dX[e] = dx
    Phi[n_epochs - 1] = np.eye(N)
    return X, P_post, P_prior, Phi, dX, used, rejected, nis


@njit(cache=True)
def smooth(X, P_post, P_prior, Phi, dX):
    """The Rauch-Tung-Striebel pass over the filter's epochs (module docstring).

    Returns
    -------
    X_s, P_s : (E, 17), (E, 16, 16)
        The smoothed nominal states and their error covariances.
    """
    n_epochs = len(X)
    X_s = X.copy()
    P_s = P_post.copy()
    ds = np.zeros(N)      # the smoothed error at e + 1, about the filter's state there
    for e in range(n_epochs - 2, -1, -1):
        # C = P_e Phi^T inv(P-_{e+1}), from the solve of P-_{e+1} C^T = Phi P_e
        Ct = np.linalg.solve(P_prior[e + 1], Phi[e] @ P_post[e])
        C = Ct.T
        ds = C @ (dX[e + 1] + ds)
        P = P_post[e] + C @ (P_s[e + 1] - P_prior[e + 1]) @ Ct
        P_s[e] = 0.5 * (P + P.T)
        X_s[e] = _inject(X[e], ds)
    return X_s, P_s
