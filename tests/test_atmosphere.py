"""Atmosphere models against the U.S. Standard Atmosphere 1976 table and the GRC Mars fit."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from conftest import four_significant_digits

from chuteviz.errors import AtmosphereRangeError, DataFileError
from chuteviz.physics import atmosphere as atm

# The US Standard Atmosphere 1976 (NOAA/NASA/USAF, 1976) every 5 km, 0-85 km; the file's
# header says which columns are tabulated and which recomputed from the layer definitions.
REFERENCE = Path(__file__).parent / "data" / "ussa1976.csv"


def _reference_rows():
    with open(REFERENCE) as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    header, data = rows[0], rows[1:]
    return [dict(zip(header, map(float, r))) for r in data]


@pytest.mark.parametrize("row", _reference_rows(), ids=lambda r: f"{r['altitude_m']:.0f}m")
def test_us1976_matches_standard_table_to_4_significant_digits(row):
    """Reference: tests/data/ussa1976.csv (the standard's table every 5 km).

    Its temperature column is the molecular-scale temperature T_M (it says it was recomputed
    from the layer definitions): at 85 km T_M = 188.893 K while the kinetic temperature is
    T_M M/M0 = 188.835 K. Both are checked, the kinetic one against Table 8's M/M0.
    """
    model = atm.US1976()
    z = row["altitude_m"]
    s = model(z)
    tm = model.molecular_temperature(z)
    assert abs(tm - row["temperature_K"]) <= four_significant_digits(row["temperature_K"])
    assert abs(s.pressure_pa - row["pressure_Pa"]) <= four_significant_digits(row["pressure_Pa"])
    assert abs(s.density_kg_m3 - row["density_kg_m3"]) <= four_significant_digits(
        row["density_kg_m3"])
    if z <= 80000:
        assert s.temperature_k == pytest.approx(tm, rel=1e-12)


def test_us1976_kinetic_temperature_and_sea_level_properties():
    """USSA-1976: M/M0 = 0.999694 at 85 km (Table 8); a0 = 340.294 m/s and
    mu0 = 1.7894e-5 Pa s at sea level (Table 1 values, also in the standard's check list)."""
    model = atm.US1976()
    assert float(model(85000.0).temperature_k) == pytest.approx(188.893 * 0.999694, abs=2e-3)
    s = model(0.0)
    assert float(s.speed_of_sound_m_s) == pytest.approx(340.294, abs=0.001)
    assert float(s.viscosity_pa_s) == pytest.approx(1.7894e-5, abs=1e-9)
    assert float(s.temperature_k) == 288.15 and float(s.pressure_pa) == 101325.0


def test_us1976_is_vectorised_and_refuses_out_of_range():
    h = np.linspace(0, 86000, 7).reshape(7, 1)
    s = atm.US1976()(h)
    assert s.density_kg_m3.shape == (7, 1)
    assert np.all(np.diff(s.pressure_pa.ravel()) < 0)
    for bad in (-1.0, 86000.5, np.nan):
        with pytest.raises(AtmosphereRangeError, match="us1976"):
            atm.US1976()(bad)


def _grc_by_hand(h):
    """The NASA GRC Mars equations exactly as printed on the GRC page (T in C, p in kPa)."""
    t_c = -31.0 - 0.000998 * h if h < 7000.0 else -23.4 - 0.00222 * h
    p_kpa = 0.699 * np.exp(-0.00009 * h)
    return t_c + 273.1, p_kpa * 1000.0, p_kpa / (0.1921 * (t_c + 273.1))


@pytest.mark.parametrize("h", [-5000.0, 0.0, 3000.0, 6999.0, 7000.0, 12000.0, 30000.0, 50000.0])
def test_mars_glenn_against_its_formulas(h):
    """Reference: the GRC formulas re-typed here (tolerance 1e-12 relative)."""
    t, p, rho = _grc_by_hand(h)
    s = atm.MarsGlenn()(h)
    assert float(s.temperature_k) == pytest.approx(t, rel=1e-12)
    assert float(s.pressure_pa) == pytest.approx(p, rel=1e-12)
    assert float(s.density_kg_m3) == pytest.approx(rho, rel=1e-12)
    # CO2 properties: a = sqrt(gamma R T) with R = 192.1 J/(kg K), gamma = 1.32
    assert float(s.speed_of_sound_m_s) == pytest.approx(np.sqrt(1.32 * 192.1 * t), rel=1e-12)


def test_mars_glenn_sample_values_and_range():
    """Sample values computed by hand from the NASA Glenn Mars model
    (https://www.grc.nasa.gov/WWW/k-12/BGP/atmosmrm.html): rho(0) = 1.503e-2,
    rho(10 km) = 6.503e-3, rho(20 km) = 2.930e-3 kg/m^3, printed to 4 digits (hence 6e-4)."""
    s = atm.MarsGlenn()(np.array([0.0, 10000.0, 20000.0]))
    np.testing.assert_allclose(s.density_kg_m3, [1.503e-2, 6.503e-3, 2.930e-3], rtol=6e-4)
    with pytest.raises(AtmosphereRangeError, match="mars-glenn"):
        atm.MarsGlenn()(50001.0)
    with pytest.raises(AtmosphereRangeError):
        atm.MarsGlenn()(-8001.0)


def test_integrator_grid_matches_model():
    """The 5 m table the integrator interpolates linearly. Away from layer boundaries the
    density is within 1e-6 relative of the model (analytic bound (dh)^2 / (8 H^2) ~ 1e-7).
    Within one cell of a USSA-1976 lapse-rate change the slope of density jumps and the error
    is at most ~ (dh / 4)(dT/dh jump)/T < 5e-5. The GRC Mars fit has a 0.95 K temperature
    step at 7 km, which the table spreads over one 5 m cell."""
    rng = np.random.default_rng(7)
    kinks = {"us1976": atm._R0 * atm._HB / (atm._R0 - atm._HB), "mars-glenn": np.array([7000.0])}
    for model in (atm.US1976(), atm.MarsGlenn()):
        h0, dh, table = atm.sample_grid(model, *model.altitude_range_m)
        h = rng.uniform(*model.altitude_range_m, 40000)
        direct = model(h)
        x = (h - h0) / dh
        i = np.minimum(x.astype(int), len(table) - 2)
        f = x - i
        rho = (1 - f) * table[i, 0] + f * table[i + 1, 0]
        a = (1 - f) * table[i, 1] + f * table[i + 1, 1]
        near = np.min(np.abs(h[:, None] - kinks[model.name][None, :]), axis=1) <= dh
        np.testing.assert_allclose(rho[~near], direct.density_kg_m3[~near], rtol=1e-6)
        np.testing.assert_allclose(a[~near], direct.speed_of_sound_m_s[~near], rtol=1e-6)
        if model.name == "us1976":
            np.testing.assert_allclose(rho[near], direct.density_kg_m3[near], rtol=5e-5)


def test_tabulated_profile_interpolates_and_refuses_extrapolation(tmp_path):
    """A 1 km table of USSA-1976 values, read back between its rows: log-linear pressure and
    density agree with the standard to 2e-3 relative (the temperature kinks between rows)."""
    model = atm.US1976()
    h = np.arange(0.0, 30001.0, 1000.0)
    s = model(h)
    path = tmp_path / "sounding.csv"
    lines = ["# source: USSA-1976 sampled every km", "altitude_m,temperature_k,pressure_pa"]
    lines += [f"{a},{float(t)!r},{float(p)!r}"
              for a, t, p in zip(h, s.temperature_k, s.pressure_pa)]
    path.write_text("\n".join(lines) + "\n")
    tab = atm.TabulatedAtmosphere.from_csv(path, atm.AIR)
    mid = h[:-1] + 500.0
    np.testing.assert_allclose(tab(mid).pressure_pa, model(mid).pressure_pa, rtol=2e-3)
    np.testing.assert_allclose(tab(mid).density_kg_m3, model(mid).density_kg_m3, rtol=2e-3)
    assert tab.source == "USSA-1976 sampled every km"
    with pytest.raises(AtmosphereRangeError):
        tab(30001.0)


@pytest.mark.parametrize("body,match", [
    ("altitude_m,temperature_k\n0,288\n1000,281\n", "missing column 'pressure_pa'"),
    ("altitude_m,temperature_k,pressure_pa\n0,288,101325\n1000,x,89876\n",
     "column 'temperature_k', line 3: 'x' is not a number"),
    ("altitude_m,temperature_k,pressure_pa\n0,288,101325\n0,281,89876\n",
     "column 'altitude_m', line 3: values must be strictly monotonic"),
    ("altitude_m,temperature_k,pressure_pa\n0,288,101325\n1000,-2,89876\n",
     "'temperature_k' must be positive"),
])
def test_tabulated_bad_csv_names_column_and_row(tmp_path, body, match):
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(DataFileError, match=match):
        atm.TabulatedAtmosphere.from_csv(path, atm.AIR)
