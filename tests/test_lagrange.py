"""Independent derivation: a planar two-body model in inertial coordinates.

The canopy is a point carrying its mass m_c and apparent mass m_a (weightless), the payload a
point mass m_p, joined by a rigid line of length L; both bodies also carry their own
rotational inertia I_p + I_c. Generalised coordinates: payload position (x north, z up) and
the line's angle beta from the vertical, canopy at r_p + L (sin beta, cos beta). With

    T = 1/2 m_p |r_p'|^2 + 1/2 (m_c + m_a) |r_c'|^2 + 1/2 (I_p + I_c) beta'^2
    V = m_p g z_p + m_c g z_c

Lagrange's equations, with the canopy's aerodynamic force F as generalised forces
(Q_x = F_x, Q_z = F_z, Q_beta = L (F_x cos beta - F_z sin beta)), give, with M_c = m_c + m_a,

    (m_p + M_c) x'' + M_c L c beta''       = F_x + M_c L s beta'^2
    (m_p + M_c) z'' - M_c L s beta''       = F_z - (m_p + m_c) g + M_c L c beta'^2
    M_c L c x'' - M_c L s z'' + (M_c L^2 + I) beta'' = L (F_x c - F_z s) + m_c g L s

This never mentions a CG, body axes or a gravity moment, so it checks the sign independently.
At constant density it must reproduce the consistent body-axis equations; the seed's printed
Q equation must not agree with it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import chuteviz
from chuteviz.case import load_case
from chuteviz.physics import aero, mass

RHO = 0.4  # [kg/m^3] about 10 km: apparent mass (1650 kg) exceeds the system mass
THETA0 = 10.0  # [deg] initial pitch
W0 = 30.0  # [m/s] initial speed along the axis
DURATION = 120.0  # [s]


def lagrange_solution(t_eval):
    c = load_case("baseline")
    m_p, m_c, L = c.payload.mass_kg, c.canopy.mass_kg, c.canopy.trailing_distance_m
    inertia = c.payload.inertia_kg_m2 + c.canopy.inertia_kg_m2
    m_a = float(mass.apparent_mass_k(RHO, c.canopy.apparent_mass_coefficient, c.canopy.diameter_m))
    M_c = m_c + m_a
    S = math.pi * c.canopy.diameter_m**2 / 4
    g = 9.80665
    table = aero.load("dgb")

    def canopy_force(rc_dot, beta):
        axis = -np.array([math.sin(beta), math.cos(beta)])  # canopy -> payload
        v_a = rc_dot @ axis
        v_l = rc_dot - v_a * axis
        lat = float(np.hypot(*v_l))
        alpha = math.atan2(lat, v_a)
        ct, cn = table.coefficients(alpha)
        q = 0.5 * RHO * float(rc_dot @ rc_dot)
        e_lat = v_l / lat if lat > 0 else np.zeros(2)
        return -q * S * (ct * axis + cn * e_lat), alpha

    def rhs(t, s):
        x, z, beta, xd, zd, bd = s
        cb, sb = math.cos(beta), math.sin(beta)
        rc_dot = np.array([xd + L * cb * bd, zd - L * sb * bd])
        F, _ = canopy_force(rc_dot, beta)
        M = np.array([[m_p + M_c, 0.0, M_c * L * cb],
                      [0.0, m_p + M_c, -M_c * L * sb],
                      [M_c * L * cb, -M_c * L * sb, M_c * L**2 + inertia]])
        f = np.array([F[0] + M_c * L * sb * bd**2,
                      F[1] - (m_p + m_c) * g + M_c * L * cb * bd**2,
                      L * (F[0] * cb - F[1] * sb) + m_c * g * L * sb])
        acc = np.linalg.solve(M, f)
        return [xd, zd, bd, *acc]

    # initial state: seed pitch theta tilts the canopy->payload axis to (sin th, -cos th)
    # (north, up), so beta = -theta; the CG at 20 km moves at W0 along the axis, no rotation
    th = math.radians(THETA0)
    l_p, _, _ = mass.cg_split(m_p, m_c, m_a, L)
    s0 = [l_p * math.sin(th), 20000.0 - l_p * math.cos(th), -th,
          W0 * math.sin(th), -W0 * math.cos(th), 0.0]
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), s0, method="DOP853", t_eval=t_eval,
                    rtol=1e-12, atol=1e-12)
    assert sol.success
    alpha = []
    for _x, _z, beta, xd, zd, bd in sol.y.T:
        rc_dot = np.array([xd + L * math.cos(beta) * bd, zd - L * math.sin(beta) * bd])
        alpha.append(canopy_force(rc_dot, beta)[1])
    cg_up = sol.y[1] + l_p * np.cos(sol.y[2])
    return np.array(alpha), np.abs(sol.y[2]), cg_up


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from conftest import write_constant_atmosphere
    path = write_constant_atmosphere(tmp_path_factory.mktemp("atm") / "const.csv", RHO)
    out = {}
    for eq in ("consistent", "as-published"):
        case = load_case("baseline", {
            "atmosphere": str(path), "initial.altitude_m": 20000.0,
            "initial.pitch_deg": THETA0, "initial.velocity_m_s": [0.0, 0.0, W0],
            "solver.rtol": 1e-12, "solver.atol": 1e-12, "solver.max_time_s": DURATION,
        }, equations=eq)
        out[eq] = chuteviz.simulate(case)
    t = out["consistent"].time_s
    out["lagrange"] = lagrange_solution(t)
    return out


def test_consistent_body_axis_equations_reproduce_the_lagrange_model(runs):
    """Tolerance 1e-4 deg on alpha_tot and axis tilt, 1e-6 m on CG altitude, over 120 s."""
    traj = runs["consistent"]
    alpha, tilt, cg_up = runs["lagrange"]
    assert traj.termination == "max_time"
    assert np.max(np.abs(np.degrees(traj.total_angle_of_attack_rad - alpha))) < 1e-4
    assert np.max(np.abs(np.degrees(traj.tilt_rad - tilt))) < 1e-4
    assert np.max(np.abs(traj.altitude_m - cg_up)) < 1e-6
    assert np.degrees(alpha).max() > 2.0  # a real, non-trivial motion


def test_the_printed_gravity_moment_sign_disagrees_with_the_lagrange_model(runs):
    """The seed's printed Q equation destabilises the pitch plane when m_app > m_sys: its
    tilt departs from the Lagrange model by degrees within the same 120 s."""
    published = runs["as-published"]
    _, tilt, _ = runs["lagrange"]
    n = min(len(published), len(tilt))
    assert np.max(np.abs(np.degrees(published.tilt_rad[:n] - tilt[:n]))) > 5.0
