"""International Standard Atmosphere (troposphere) air density.

The flight model works in SI. The density at altitude is the aircraft set's sea-level density
(the Aerosonde table publishes 1.2682 kg/m^3) times the ISA density ratio

    sigma(h) = (1 - L h / T0) ** (g / (R L) - 1),

with lapse rate L = 0.0065 K/m, T0 = 288.15 K, g = 9.80665 m/s^2, R = 287.053 J/(kg K), valid in
the troposphere (below 11 km). Below sea level the same law is continued (a few hundred metres
of negative altitude are harmless); above the tropopause the value is held constant, which the
planner never reaches.

The scalar kernel ``_density_ratio`` is ``@njit(inline="always")``, inlined into the flight
model's kernels; ``planning.flight.dynamics.python_twin`` gives its plain-Python original.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "FT_PER_M",
    "M_PER_FT",
    "density",
    "density_ratio",
]

M_PER_FT = 0.3048
FT_PER_M = 1.0 / M_PER_FT

_T0 = 288.15  # K, ISA sea-level temperature
_LAPSE = 0.0065  # K/m, tropospheric lapse rate
_G0 = 9.80665  # m/s^2
_R_AIR = 287.053  # J/(kg K)
_H_TROPOPAUSE = 11000.0  # m
# Coefficients of sigma(h) = (1 - _K_H h) ** _EXPONENT.
_K_H = _LAPSE / _T0
_EXPONENT = _G0 / (_R_AIR * _LAPSE) - 1.0


@njit(inline="always")
def _density_ratio(h_m):
    """ISA density ratio rho(h)/rho(0) at geometric altitude ``h_m`` (m), scalar."""
    if h_m > _H_TROPOPAUSE:
        h_m = _H_TROPOPAUSE
    return (1.0 - _K_H * h_m) ** _EXPONENT


def density_ratio(altitude_m: float | np.ndarray) -> float | np.ndarray:
    """ISA density ratio sigma = rho(h) / rho(0).

    Parameters
    ----------
    altitude_m : float or ndarray
        Altitude above sea level in metres (troposphere; clamped at 11 km).

    Returns
    -------
    float or ndarray
        Dimensionless density ratio, 1 at sea level.
    """
    h = np.minimum(np.asarray(altitude_m, dtype=np.float64), _H_TROPOPAUSE)
    out = (1.0 - _K_H * h) ** _EXPONENT
    return float(out) if out.ndim == 0 else out


def density(altitude_m: float | np.ndarray, rho_sea_level: float = 1.225) -> float | np.ndarray:
    """Air density in kg/m^3 at altitude.

    Parameters
    ----------
    altitude_m : float or ndarray
        Altitude above sea level in metres.
    rho_sea_level : float, optional
        Sea-level density in kg/m^3 (ISA 1.225 by default; the aircraft sets carry their own).

    Returns
    -------
    float or ndarray
        Density in kg/m^3.
    """
    return rho_sea_level * density_ratio(altitude_m)
