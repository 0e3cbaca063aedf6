"""Mass properties against hand calculations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chuteviz.physics import mass


def test_apparent_mass_k_form_of_the_seed_canopy():
    """Seed Table 1 canopy (K_app = 0.035, D0 = 33.5 m) at sea level (rho = 1.225 kg/m^3):
    pi K rho D0^3 = 5063.9 kg, worked by hand to 0.1 kg."""
    assert mass.apparent_mass_k(1.225, 0.035, 33.5) == pytest.approx(5063.9, abs=0.1)


def test_half_sphere_form_is_c_hs_times_the_air_in_a_hemisphere():
    """m_A = C_HS rho (2/3) pi (d_p/2)^3: C_HS times the mass of air in a hemisphere of
    diameter d_p. Reference: the hemisphere's volume integrated numerically (discs of area
    pi (r^2 - z^2)), independent of the closed form; 1e-10 relative."""
    from scipy.integrate import quad

    dp, rho, c_hs = 0.7 * 33.5, 1.225, 2.5
    r = dp / 2
    volume, _ = quad(lambda z: math.pi * (r * r - z * z), 0.0, r, epsabs=0, epsrel=1e-13)
    np.testing.assert_allclose(mass.apparent_mass_half_sphere(rho, c_hs, dp),
                               c_hs * rho * volume, rtol=1e-10)


def test_forms_agree_when_k_equals_c_hs_dp_cubed_over_12():
    """pi K D0^3 = C_HS (2/3) pi (d_p/2)^3 = C_HS (pi/12) d_p^3, so the forms agree when
    K = C_HS (d_p/D0)^3 / 12."""
    dp_ratio, c_hs = 0.7, 2.5
    k = c_hs * dp_ratio**3 / 12.0
    rho = np.array([1e-5, 0.1, 1.2])
    np.testing.assert_allclose(mass.apparent_mass_k(rho, k, 33.5),
                               mass.apparent_mass_half_sphere(rho, c_hs, dp_ratio * 33.5),
                               rtol=1e-14)


def test_cg_split_limits_and_balance():
    # no apparent mass: CG of m_p and m_c alone
    l_p, l_c, frac = mass.cg_split(1300.0, 150.0, 0.0, 60.0)
    assert l_p == pytest.approx(60.0 * 150.0 / 1450.0)
    assert 1300.0 * l_p == pytest.approx((150.0) * l_c)  # moment balance about the CG
    assert frac == pytest.approx(l_c / 60.0)
    # huge apparent mass: CG moves to the canopy
    _, l_c, frac = mass.cg_split(1300.0, 150.0, 1e12, 60.0)
    assert frac < 1e-8
    # the seed's "25-30% of the trailing distance" corresponds to m_tot = m_p / fraction
    _, _, frac = mass.cg_split(1300.0, 150.0, 1300.0 / 0.275 - 1450.0, 60.0)
    assert frac == pytest.approx(0.275)


def test_total_inertia_about_the_cg_from_point_masses():
    """Reference: the second moment of the point masses about their own centre of mass,
    found from positions (payload at 0, canopy and its apparent mass at L = 60 m), plus the
    bodies' own inertias; independent of cg_split's distances. 1e-12 relative."""
    m_p, m_c, m_app, L = 1300.0, 150.0, 500.0, 60.0
    x = np.array([0.0, L])
    m = np.array([m_p, m_c + m_app])
    x_cg = np.sum(m * x) / np.sum(m)
    expected = 1600.0 + 10500.0 + np.sum(m * (x - x_cg) ** 2)
    l_p, l_c, _ = mass.cg_split(m_p, m_c, m_app, L)
    i = mass.total_inertia(m_p, 1600.0, m_c, 10500.0, m_app, l_p, l_c)
    assert i == pytest.approx(expected, rel=1e-12)
    # and it is the least second moment: about the payload it is larger by m_tot L_p^2
    about_payload = 1600.0 + 10500.0 + np.sum(m * x**2)
    assert about_payload - i == pytest.approx(np.sum(m) * x_cg**2, rel=1e-12)
