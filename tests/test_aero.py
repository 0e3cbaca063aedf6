"""Canopy coefficient tables."""

from __future__ import annotations

import numpy as np
import pytest

from chuteviz.errors import DataFileError
from chuteviz.physics import aero


@pytest.mark.parametrize("name", aero.PRESETS)
def test_presets_load_with_source_and_span_0_to_180(name):
    table = aero.load(name)
    assert table.source and len(table.source) > 20
    assert table.alpha_deg[0] == 0 and table.alpha_deg[-1] == 180
    ct, cn = table.coefficients(np.radians([0.0, 180.0]))
    assert cn[0] == 0 and cn[1] == 0
    assert ct[0] > 0 > ct[1]  # drag reverses when the canopy flies apex-first


def test_dgb_resultant_stays_on_the_relative_wind():
    """Reference: the defining relations C_T = C_D0 cos(a), C_N = C_D0 sin(a) with
    C_D0 = 0.636 (Cruz et al. 2014). The 0.1 deg resampled grid reproduces them to 2e-6."""
    table = aero.load("dgb")
    a = np.radians(np.linspace(0, 180, 1237))
    ct, cn = table.coefficients(a)
    np.testing.assert_allclose(ct, 0.636 * np.cos(a), atol=2e-6)
    np.testing.assert_allclose(cn, 0.636 * np.sin(a), atol=2e-6)
    assert table.c_t0 == 0.636


def test_trim15_is_unstable_at_zero_and_trims_stably_at_15_deg():
    table = aero.load("trim15")
    trims = table.trim_angles_deg()
    assert len(trims) == 1
    angle, stable = trims[0]
    assert angle == pytest.approx(15.0, abs=0.05) and stable
    _, cn = table.coefficients(np.radians([2.0, 10.0, 20.0]))
    assert cn[0] < 0 and cn[1] < 0 and cn[2] > 0  # negative C_N = destabilising


def test_ringsail_is_stiffer_than_dgb_near_zero():
    a = np.radians(5.0)
    assert aero.load("ringsail").coefficients(a)[1] > 1.2 * aero.load("dgb").coefficients(a)[1]


@pytest.mark.parametrize("body,match", [
    ("alpha_deg,c_t,c_n\n0,0.6,0\n180,-0.6,0\n", "no '# source: ...' line"),
    ("# source: test\nalpha_deg,c_t,c_n\n0,0.6,0\n40,0.5,0.3\n", "must run from 0 to 180"),
    ("# source: test\nalpha_deg,c_t\n0,0.6\n180,-0.6\n", "missing column 'c_n'"),
    ("# source: test\nalpha_deg,c_t,c_n\n0,0.6,0\n1.5708,0.3,0.2\n3.14159,-0.6,0\n",
     "found 0 to 3.14159\\); it looks like radians: give the angles in degrees"),
    ("# source: test\nalpha_deg,c_t,c_n\n0,0.6,0\n90,abc,0\n180,-0.6,0\n",
     "column 'c_t', line 4: 'abc' is not a number"),
    # a thrusting canopy (a sign convention flipped): no steady descent
    ("# source: test\nalpha_deg,c_t,c_n\n0,-0.6,0\n180,0.6,0\n",
     r"column 'c_t' at alpha_deg 0 must be > 0 \(got -0.6\)"),
    # a normal force along the axis (its direction is undefined there)
    ("# source: test\nalpha_deg,c_t,c_n\n0,0.6,0.1\n180,-0.6,0\n",
     r"column 'c_n' at alpha_deg 0 must be 0 \(got 0.1\)"),
    ("# source: test\nmach,alpha_deg,c_t,c_n\n0,0,0.6,0\n0,180,-0.6,0\n0.5,0,0.6,0\n"
     "0.5,180,-0.6,-0.02\n", r"column 'c_n' at alpha_deg 180, Mach 0.5 must be 0"),
])
def test_bad_tables_are_refused_with_the_reason(tmp_path, body, match):
    path = tmp_path / "chute.csv"
    path.write_text(body)
    with pytest.raises(DataFileError, match=match):
        aero.load(str(path))


def test_the_axis_checks_pass_the_round_off_of_a_computed_table(tmp_path):
    """C_N = C_D0 sin(alpha) is 7.8e-17 at 180 deg in floating point: still zero."""
    alpha = np.array([0.0, 90.0, 180.0])
    rows = "".join(f"{a:g},{0.6 * np.cos(np.radians(a)):.17g},{0.6 * np.sin(np.radians(a)):.17g}\n"
                   for a in alpha)
    path = tmp_path / "computed.csv"
    path.write_text("# source: test\nalpha_deg,c_t,c_n\n" + rows)
    assert 0 < aero.load(str(path)).c_n[-1] <= aero.CN_AXIS_TOL


def test_pchip_is_scipys_pchip():
    """chuteviz's own PCHIP (so that loading a table does not import scipy) against
    scipy.interpolate.PchipInterpolator, the independent implementation: the preset tables
    to the bit, and random tables (monotone runs, extrema, flat stretches, uneven spacing,
    two points) to 1e-12 of the data's range."""
    from scipy.interpolate import PchipInterpolator

    grid = np.arange(0.0, 180.0 + 0.05, aero.GRID_STEP_DEG)
    for name in aero.PRESETS:
        tab = aero.load(name)
        for col in ("c_t", "c_n"):
            x, y = tab.alpha_deg, getattr(tab, col)
            assert np.array_equal(aero.pchip(x, y, grid), PchipInterpolator(x, y)(grid))
    rng = np.random.default_rng(7)
    for n in (2, 3, 5, 40):
        x = np.concatenate([[0.0], np.sort(rng.uniform(1.0, 179.0, n - 2)), [180.0]])
        y = rng.normal(size=n)
        y[n // 2:n // 2 + 2] = y[n // 2]  # a flat stretch
        np.testing.assert_allclose(aero.pchip(x, y, grid), PchipInterpolator(x, y)(grid),
                                   rtol=0, atol=1e-12 * np.ptp(y))
