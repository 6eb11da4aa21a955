"""Stratified seawater: temperature and salinity profiles, in-situ density (TEOS-10 via gsw)."""

from __future__ import annotations

from dataclasses import dataclass

import gsw
import numpy as np

from .schema import FieldError, check_fields, spec

# A South China Sea-like profile (warm mixed layer to 60 m, thermocline to ~4.5 C
# at 1000 m, salinity ~33.5 at the surface with the subsurface maximum near
# 150-200 m and the intermediate minimum near 500 m). Representative round values
# for a northern-SCS station, not a measured cast; override them per scenario.
DEFAULT_PROFILE_DEPTHS_M = (0.0, 60.0, 100.0, 150.0, 200.0, 300.0, 500.0, 750.0, 1000.0, 1500.0, 2000.0)
DEFAULT_PROFILE_TEMPERATURE_C = (28.5, 27.8, 23.0, 18.5, 15.5, 12.0, 8.5, 6.0, 4.5, 3.0, 2.4)
DEFAULT_PROFILE_PRACTICAL_SALINITY = (33.5, 33.6, 34.2, 34.55, 34.6, 34.5, 34.42, 34.48, 34.55, 34.6, 34.62)


@dataclass(frozen=True)
class StratifiedSeawater:
    """Depth profiles of temperature and practical salinity at one location.

    Profiles are piecewise linear in depth between the knots and held
    constant above the first knot and below the last (``numpy.interp``).

    Attributes
    ----------
    latitude_deg, longitude_deg : float
        Location [deg] (for pressure and the absolute-salinity anomaly).
    profile_depths_m : tuple of float
        Knot depths [m], strictly increasing, >= 0.
    profile_temperature_c : tuple of float
        In-situ temperature at the knots [deg C] (ITS-90).
    profile_practical_salinity : tuple of float
        Practical salinity (PSS-78, dimensionless) at the knots.
    """

    latitude_deg: float = spec(18.0, unit='deg', ge=-90.0, le=90.0, doc='latitude of the mission area')
    longitude_deg: float = spec(115.0, unit='deg', ge=-180.0, le=360.0, doc='longitude of the mission area')
    profile_depths_m: tuple[float, ...] = spec(DEFAULT_PROFILE_DEPTHS_M, unit='m', ge=0.0, le=11000.0,
                                       doc='profile knot depths, strictly increasing')
    profile_temperature_c: tuple[float, ...] = spec(DEFAULT_PROFILE_TEMPERATURE_C, unit='degC', ge=-2.5, le=40.0,
                                            doc='in-situ temperature at the knots (ITS-90)')
    profile_practical_salinity: tuple[float, ...] = spec(DEFAULT_PROFILE_PRACTICAL_SALINITY, ge=0.0, le=42.0,
                                                 doc='practical salinity (PSS-78) at the knots')

    def __post_init__(self) -> None:
        check_fields(self)
        depths = self.profile_depths_m
        if len(depths) < 1:
            raise FieldError('profile_depths_m', depths, 'at least one knot depth [m]', 'empty')
        if any(b <= a for a, b in zip(depths, depths[1:])):
            raise FieldError('profile_depths_m', depths, 'strictly increasing depths [m]', 'not increasing')
        for key in ('profile_temperature_c', 'profile_practical_salinity'):
            values = getattr(self, key)
            if len(values) != len(depths):
                raise FieldError(key, values, f'{len(depths)} values, one per entry of profile_depths_m',
                                 f'wrong length {len(values)}')

    def pressure_dbar(self, depth_m: np.ndarray | float) -> np.ndarray:
        """Sea pressure [dbar] at depth [m] (positive down), ``gsw.p_from_z(-depth, lat)``."""
        return gsw.p_from_z(-np.asarray(depth_m, dtype=float), self.latitude_deg)

    def temperature_c(self, depth_m: np.ndarray | float) -> np.ndarray:
        """In-situ temperature [deg C] at depth [m]; same shape as ``depth_m``."""
        return np.interp(np.asarray(depth_m, dtype=float), self.profile_depths_m, self.profile_temperature_c)

    def practical_salinity(self, depth_m: np.ndarray | float) -> np.ndarray:
        """Practical salinity (dimensionless) at depth [m]; same shape as ``depth_m``."""
        return np.interp(np.asarray(depth_m, dtype=float), self.profile_depths_m, self.profile_practical_salinity)

    def density_kg_m3(self, depth_m: np.ndarray | float) -> np.ndarray:
        """In-situ density [kg/m^3] at depth [m] (positive down); same shape as ``depth_m``.

        TEOS-10: SA = SA_from_SP(SP, p, lon, lat), CT = CT_from_t(SA, t, p), rho(SA, CT, p).
        """
        depth = np.asarray(depth_m, dtype=float)
        p = self.pressure_dbar(depth)
        sa = gsw.SA_from_SP(self.practical_salinity(depth), p, self.longitude_deg, self.latitude_deg)
        ct = gsw.CT_from_t(sa, self.temperature_c(depth), p)
        return np.asarray(gsw.rho(sa, ct, p))
