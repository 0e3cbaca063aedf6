"""Mass properties against hand calculations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chuteviz.physics import mass


def test_apparent_mass_both_forms_by_hand():
    """Seed Table 1 canopy at sea level (rho = 1.225 kg/m^3)."""
    k_form = mass.apparent_mass_k(1.225, 0.035, 33.5)
    assert k_form == pytest.approx(math.pi * 0.035 * 1.225 * 33.5**3, rel=1e-15)
    assert k_form == pytest.approx(5064.0, abs=1.0)
    hs = mass.apparent_mass_half_sphere(1.225, 2.5, 0.7 * 33.5)
    assert hs == pytest.approx(2.5 * 1.225 * 2 / 3 * math.pi * (0.7 * 33.5 / 2) ** 3, rel=1e-15)


def test_forms_agree_when_k_equals_c_hs_dp_cubed_over_12():
    """pi K D0^3 = C_HS (pi/12) d_p^3 (shared/notes/physics-reference.md section 2)."""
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


def test_total_inertia_is_the_parallel_axis_sum():
    l_p, l_c, _ = mass.cg_split(1300.0, 150.0, 500.0, 60.0)
    i = mass.total_inertia(1300.0, 1600.0, 150.0, 10500.0, 500.0, l_p, l_c)
    assert i == pytest.approx(1600 + 10500 + 1300 * l_p**2 + 650 * l_c**2, rel=1e-15)
