"""Dryden turbulence (MIL-F-8785C): scales and intensities, spectra, seeding, and the run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

import chuteviz
from chuteviz import telemetry
from chuteviz.case import load_case
from chuteviz.errors import CaseError
from chuteviz.physics import turbulence as tb

FT = 0.3048


def test_scales_and_intensities_match_worked_values():
    """MIL-F-8785C 3.7.2, worked by hand to 4 digits (hence 0.1 %): at 500 ft, light
    (W20 = 15 kt = 25.32 ft/s), f = 0.177 + 0.000823 * 500 = 0.5885, L_u = 500 / f^1.2 =
    944.6 ft, L_w = 500 ft, sigma_w = 2.532 ft/s, sigma_u = sigma_w / f^0.4 = 3.129 ft/s.
    Above 2000 ft, L = 1750 ft and sigma is Fig. 7's: light 4.6 ft/s at 15,000 ft; severe
    5.1 ft/s at 80,000 ft, held above it; light is 0 from 45,000 ft."""
    su, sw, lu, lw = tb.dryden_scales([500 * FT], "light")
    assert lu[0] == pytest.approx(944.6 * FT, rel=1e-3)
    assert lw[0] == pytest.approx(500 * FT, rel=1e-3)
    assert sw[0] == pytest.approx(2.532 * FT, rel=1e-3)
    assert su[0] == pytest.approx(3.129 * FT, rel=1e-3)
    su, sw, lu, lw = tb.dryden_scales(np.array([15000, 45000, 80000, 150000]) * FT, "light")
    np.testing.assert_allclose(su, np.array([4.6, 0.0, 0.0, 0.0]) * FT, atol=1e-12)
    np.testing.assert_allclose(lu, 1750 * FT, rtol=1e-12)
    su, _, _, _ = tb.dryden_scales(np.array([80000, 150000]) * FT, "severe")
    np.testing.assert_allclose(su, 5.1 * FT, rtol=1e-12)
    # an explicit sigma replaces every intensity, the scales still follow the altitude
    su, sw, lu, _ = tb.dryden_scales(np.array([100.0, 30000.0]), "light", sigma_m_s=2.0)
    np.testing.assert_allclose([su, sw], 2.0, rtol=1e-12)
    assert lu[0] < lu[1]
    # continuous through the 1000-2000 ft blend
    h = np.linspace(900, 2100, 241) * FT
    su, sw, lu, lw = tb.dryden_scales(h, "moderate")
    for v in (su, sw, lu, lw):
        assert np.max(np.abs(np.diff(v))) < 0.02 * np.max(v)


def _dryden(omega, sigma, L, transverse):
    """The Dryden spectra as printed in MIL-F-8785C (spatial, one-sided in Omega)."""
    x = (L * omega) ** 2
    if transverse:
        return sigma**2 * L / math.pi * (1 + 3 * x) / (1 + x) ** 2
    return sigma**2 * 2 * L / math.pi / (1 + x)


@pytest.mark.parametrize("transverse", [True, False], ids=["transverse", "longitudinal"])
def test_generated_field_has_the_dryden_variance_and_spectrum(transverse):
    """Eight 4,200 km records at L = 533 m (the high-altitude scale), 2 m apart. Their mean
    variance is 1 within 2 % (one record's standard error is about 1-1.5 %, the mean's a
    third of that), and their mean Welch spectrum (segments of 246 L) follows the printed
    Dryden form within 10 % in every 1/3-decade band from Omega = 0.1/L to 10/L (the lowest
    band holds the fewest frequency bins, about 3 % scatter, plus the window's leakage)."""
    L, step, n = 1750 * FT, 2.0, 2**21
    variances, spectra = [], []
    for seed in range(8):
        x = tb.unit_series(n, step, L, np.random.default_rng(1000 + seed), transverse)
        variances.append(np.var(x))
        f, p = welch(x, fs=1.0 / step, nperseg=2**16)
        spectra.append(p)
    assert np.mean(variances) == pytest.approx(1.0, abs=0.02)
    omega = 2 * np.pi * f[1:]
    phi = np.mean(spectra, axis=0)[1:] / (2 * np.pi)   # per (rad/m), one-sided
    edges = np.logspace(-1, 1, 7) / L
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (omega >= lo) & (omega < hi)
        ratio = np.mean(phi[sel]) / np.mean(_dryden(omega[sel], 1.0, L, transverse))
        assert ratio == pytest.approx(1.0, abs=0.10), (lo * L, hi * L, ratio)


def test_a_varying_scale_keeps_the_variance():
    """The discretisation's stationary variance does not depend on L, so a scale that changes
    along the record (as it does below 2000 ft) leaves the intensity at 1 (3 %)."""
    n = 2**20
    scale = np.where(np.arange(n) % 20000 < 10000, 50.0, 500.0)
    for transverse in (True, False):
        x = tb.unit_series(n, 2.0, scale, np.random.default_rng(5), transverse)
        assert np.var(x) == pytest.approx(1.0, abs=0.03)


def test_one_seed_one_field_and_one_run():
    a = tb.path_field(5000.0, 3000.0, np.random.default_rng(3), "moderate")
    b = tb.path_field(5000.0, 3000.0, np.random.default_rng(3), "moderate")
    c = tb.path_field(5000.0, 3000.0, np.random.default_rng(4), "moderate")
    assert all(np.array_equal(u, v) for u, v in zip(a, b))
    assert not np.array_equal(a[1], c[1])
    short = {"initial.altitude_m": 3000.0, "initial.pitch_deg": 5.0,
             "wind.turbulence.intensity": "moderate", "wind.turbulence.seed": 3}
    r1 = chuteviz.simulate(load_case("baseline", short))
    r2 = chuteviz.simulate(load_case("baseline", short))
    r3 = chuteviz.simulate(load_case("baseline", {**short, "wind.turbulence.seed": 4}))
    assert all(np.array_equal(r1[k], r2[k]) for k in r1.names)
    assert not np.array_equal(r1.wind_east_m_s, r3.wind_east_m_s)
    # the canopy feels the field: wind / sigma(altitude) is the unit field at the air path
    # it has flown (the kernel's lookup, to the field's 2 m grid interpolation)
    s, east, north, up = tb.path_field(3.0 * 3060.0, 3000.0, np.random.default_rng(3),
                                       "moderate")
    su, sw, _, _ = tb.dryden_scales(r1.canopy_altitude_m, "moderate")
    # (sigma is interpolated linearly on the 2 m altitude grid: < 0.5 % of its largest value)
    np.testing.assert_allclose(r1.wind_up_m_s, sw * np.interp(r1.air_path_m, s, up),
                               rtol=0, atol=0.005 * sw.max() * np.abs(up).max())
    np.testing.assert_allclose(r1.wind_east_m_s, su * np.interp(r1.air_path_m, s, east),
                               rtol=0, atol=0.005 * su.max() * np.abs(east).max())
    # a held-up canopy keeps meeting new air: the path grows faster than the altitude drops
    assert r1.air_path_m[-1] > r1.altitude_m[0] - r1.altitude_m[-1]


def test_turbulence_streams_to_the_log(tmp_path):
    case = load_case("baseline", {"initial.altitude_m": 3000.0,
                                  "wind.turbulence.intensity": "light"})
    path = tmp_path / "turb.mcap"
    traj = chuteviz.simulate(case, sinks=[telemetry.McapWriter(path)])
    back = telemetry.read_mcap(path)
    assert np.any(traj.wind_up_m_s != 0.0)
    for name in ("wind_east_m_s", "wind_north_m_s", "wind_up_m_s"):
        np.testing.assert_allclose(back[name], traj[name], rtol=1e-12, atol=0)
    assert back.case.wind.turbulence.intensity == "light"
    assert "wind.turbulence.seed=0" in back.metadata["random_seed"]


def test_no_standard_levels_on_mars():
    with pytest.raises(CaseError, match="wind.turbulence.intensity: the MIL-F-8785C levels "
                                        "are Earth's; give wind.turbulence.sigma_m_s"):
        load_case("msl-mars", {"wind.turbulence.intensity": "light"})
    case = load_case("msl-mars", {"wind.turbulence.sigma_m_s": 1.0})
    assert case.wind.turbulence.enabled
