"""Seawater: TEOS-10 density against gsw spot values and EOS-80 textbook check values."""

from __future__ import annotations

import gsw
import numpy as np
import pytest

from ocean_env.schema import FieldError
from ocean_env.seawater import StratifiedSeawater


def uniform_water(t_c, sp, lat=0.0, lon=0.0):
    return StratifiedSeawater(latitude_deg=lat, longitude_deg=lon, profile_depths_m=(0.0,),
                              profile_temperature_c=(t_c,), profile_practical_salinity=(sp,))


@pytest.mark.parametrize('t_c, sp, p_dbar, rho_eos80', [
    # UNESCO (1981) / Millero & Poisson check values of the EOS-80 equation of state.
    (5.0, 0.0, 0.0, 999.96675),
    (5.0, 35.0, 0.0, 1027.67547),
    (25.0, 35.0, 0.0, 1023.34306),
    (25.0, 35.0, 10000.0, 1062.53817),
    (5.0, 35.0, 10000.0, 1069.48914),
])
def test_density_matches_textbook_check_values(t_c, sp, p_dbar, rho_eos80):
    water = uniform_water(t_c, sp)
    depth = -gsw.z_from_p(p_dbar, 0.0)
    # TEOS-10 and EOS-80 differ by a few hundredths of kg/m^3 here.
    assert float(water.density_kg_m3(depth)) == pytest.approx(rho_eos80, abs=0.05)


def test_density_matches_gsw_spot_values():
    water = StratifiedSeawater()
    depth = np.array([0.0, 60.0, 100.0, 500.0, 1000.0])
    # Hand-read from the default profile knots (exact at knots).
    t = np.array([28.5, 27.8, 23.0, 8.5, 4.5])
    sp = np.array([33.5, 33.6, 34.2, 34.42, 34.55])
    p = gsw.p_from_z(-depth, 18.0)
    sa = gsw.SA_from_SP(sp, p, 115.0, 18.0)
    expected = gsw.rho(sa, gsw.CT_from_t(sa, t, p), p)
    assert np.allclose(water.density_kg_m3(depth), expected, rtol=0, atol=1e-9)
    assert water.pressure_dbar(1000.0) == pytest.approx(1008.47, abs=0.05)


def test_profiles_interpolate_linearly_and_hold_at_the_ends():
    water = StratifiedSeawater()
    assert water.temperature_c(30.0) == pytest.approx((28.5 + 27.8) / 2)
    assert water.practical_salinity(80.0) == pytest.approx((33.6 + 34.2) / 2)
    assert water.temperature_c(5000.0) == pytest.approx(2.4)
    assert water.temperature_c(np.zeros((2, 3))).shape == (2, 3)


def test_stratification_is_physically_sane():
    water = StratifiedSeawater()
    depth = np.linspace(0.0, 1200.0, 241)
    rho = water.density_kg_m3(depth)
    assert np.all(np.diff(rho) > 0)
    assert 1020.0 < rho[0] < 1023.0 and 1030.0 < rho[-1] < 1035.0
    # Statically stable too: potential density increases with depth.
    p = water.pressure_dbar(depth)
    sa = gsw.SA_from_SP(water.practical_salinity(depth), p, 115.0, 18.0)
    sigma0 = gsw.sigma0(sa, gsw.CT_from_t(sa, water.temperature_c(depth), p))
    assert np.all(np.diff(sigma0) >= 0)


def test_bad_profiles_are_named():
    with pytest.raises(FieldError, match='profile_depths_m'):
        StratifiedSeawater(profile_depths_m=(0.0, 100.0, 100.0), profile_temperature_c=(1.0, 2.0, 3.0),
                           profile_practical_salinity=(34.0, 34.0, 34.0))
    with pytest.raises(FieldError, match='profile_temperature_c.*3 values'):
        StratifiedSeawater(profile_depths_m=(0.0, 100.0, 200.0), profile_temperature_c=(1.0, 2.0),
                           profile_practical_salinity=(34.0, 34.0, 34.0))
