"""Dryden turbulence of MIL-F-8785C, as Beard & McLain use it (ch. 4.4), discretised exactly.

Gusts along the body axes are white noise through the Dryden shaping filters

    H_u(s) = sigma_u sqrt(2 V / (pi L_u)) / (s + V / L_u),
    H_v(s) = sigma_v sqrt(3 V / (pi L_v)) (s + V / (sqrt(3) L_v)) / (s + V / L_v)^2,
    H_w(s)  likewise with sigma_w, L_w,

so that the gust velocities have the one-sided power spectral densities (per rad/s)

    Phi_u(w) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u w / V)^2),
    Phi_v(w) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v w / V)^2) / (1 + (L_v w / V)^2)^2

(:func:`dryden_psd`) and variances ``sigma^2``; ``V`` is the airspeed. Scale lengths ``L`` and
intensities ``sigma`` follow MIL-F-8785C by height above the ground ``h`` (ft) and level
(:func:`turbulence_parameters`):

- low altitude, ``h <= 1000 ft``: ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``,
  ``sigma_w = 0.1 W_20``, ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``, with the
  wind at 20 ft ``W_20`` = 15 kt (light) or 30 kt (moderate); ``h`` is held at 10 ft or more;
- medium and high altitude, ``h >= 2000 ft``: ``L_u = L_v = L_w = 1750 ft`` and
  ``sigma_u = sigma_v = sigma_w`` from the specification's probability-of-exceedance curves
  (1e-2 light, 1e-3 moderate; table :data:`HIGH_ALTITUDE_SIGMA_FPS`, linear in altitude);
- in between, both linearly interpolated between their values at 1000 ft and 2000 ft.

As in Beard & McLain, the filters act along the body axes (the specification aligns the low-
altitude ones with the mean wind) and the rotational gusts are left out.

Discretisation: each filter is a linear stochastic system ``dx = A x dt + B dW`` (unit Wiener
process; the ``sqrt(pi)`` of the transfer functions above is that of the one-sided density in
rad/s), sampled *exactly* at the simulator's step ``dt``: ``x_{k+1} = e^{A dt} x_k + w_k`` with
``w_k ~ N(0, Q)``, ``Q = int_0^dt e^{A t} B B^T e^{A^T t} dt`` in closed form, drawn as
``chol(Q) n_k`` from standard normals ``n_k`` the caller supplies. With ``V`` and ``h`` held,
the samples are those of the continuous process, whatever ``dt``. ``V`` and ``h`` change during
a flight: the coefficients are recomputed once per second (:func:`_dryden_coefficients`) from
the airspeed and the height above the terrain at that moment. The first sample is drawn from
the stationary distribution, so a flight meets fully developed turbulence from its start.

The kernels are ``@njit(inline="always")`` (compiled into the simulator's step, plain Python
through :func:`planning.flight.dynamics.python_twin`); they read and write the wind vector of
:mod:`planning.flight.wind`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planning.flight.wind import (
    FT_PER_M,
    GUST_LEVELS,
    M_PER_FT,
    N_NOISE,
    N_WIND,
    W_CU,
    W_CV,
    W_CW,
    W_LEVEL,
    W_UG,
    W_VG,
    W_WG,
    W_XU,
    W_XV,
    W_XW,
)

__all__ = ["HIGH_ALTITUDE_FT", "HIGH_ALTITUDE_SIGMA_FPS", "W20_KNOTS", "dryden_psd",
           "dryden_series", "turbulence_parameters"]

_FPS_PER_KNOT = 1852.0 / 3600.0 * FT_PER_M
#: Wind at 20 ft of the low-altitude model, by level (MIL-F-8785C): light, moderate [kt].
W20_KNOTS = (15.0, 30.0)
#: Altitudes of the medium/high-altitude intensity table [ft].
HIGH_ALTITUDE_FT = np.array([500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0,
                             45000.0, 55000.0, 65000.0, 75000.0, 80000.0])
#: RMS turbulence [ft/s] at those altitudes, probability of exceedance 1e-2 (light) and 1e-3
#: (moderate): MIL-F-8785C Fig. 7 (also MIL-HDBK-1797).
HIGH_ALTITUDE_SIGMA_FPS = np.array([
    [6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
    [8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0],
])
_LOW_FT = 1000.0
_HIGH_FT = 2000.0
_MIN_H_FT = 10.0
_HIGH_L_FT = 1750.0
_SQRT3 = math.sqrt(3.0)
_SERIES_X = 0.5  # below this b*dt the filter integrals use their power series


@njit(inline="always")
def _low_altitude(h, w20):
    """``(sigma_u, sigma_w, L_u, L_w)`` [ft/s, ft] of the low-altitude model at ``h`` ft."""
    d = 0.177 + 0.000823 * h
    sigma_w = 0.1 * w20
    return sigma_w / d ** 0.4, sigma_w, h / d ** 1.2, h


@njit(inline="always")
def _high_altitude_sigma(h, row):
    """Medium/high-altitude RMS turbulence [ft/s] at ``h`` ft (linear, held at the ends)."""
    alt = HIGH_ALTITUDE_FT
    tab = HIGH_ALTITUDE_SIGMA_FPS
    n = alt.shape[0]
    if h <= alt[0]:
        return tab[row, 0]
    for i in range(1, n):
        if h <= alt[i]:
            f = (h - alt[i - 1]) / (alt[i] - alt[i - 1])
            return (1.0 - f) * tab[row, i - 1] + f * tab[row, i]
    return tab[row, n - 1]


@njit(inline="always")
def _parameters(agl_ft, level):
    """``(sigma_u, sigma_v, sigma_w, L_u, L_v, L_w)`` [ft/s, ft] at ``agl_ft``; level 1 or 2."""
    row = int(level) - 1
    w20 = W20_KNOTS[row] * _FPS_PER_KNOT
    h = max(agl_ft, _MIN_H_FT)
    if h <= _LOW_FT:
        su, sw, lu, lw = _low_altitude(h, w20)
        return su, su, sw, lu, lu, lw
    s_hi = _high_altitude_sigma(max(h, _HIGH_FT), row)
    if h >= _HIGH_FT:
        return s_hi, s_hi, s_hi, _HIGH_L_FT, _HIGH_L_FT, _HIGH_L_FT
    su0, sw0, lu0, lw0 = _low_altitude(_LOW_FT, w20)
    f = (h - _LOW_FT) / (_HIGH_FT - _LOW_FT)
    su = (1.0 - f) * su0 + f * s_hi
    sw = (1.0 - f) * sw0 + f * s_hi
    lu = (1.0 - f) * lu0 + f * _HIGH_L_FT
    lw = (1.0 - f) * lw0 + f * _HIGH_L_FT
    return su, su, sw, lu, lu, lw


@njit(inline="always")
def _integrals(b, h):
    """``I_n = int_0^h t^n e^{-b t} dt`` for n = 0, 1, 2 (series for small ``b h``)."""
    x = b * h
    if x < _SERIES_X:
        i0 = 0.0
        i1 = 0.0
        i2 = 0.0
        term = 1.0  # (-x)^k / k!
        for k in range(16):
            i0 += term / (k + 1.0)
            i1 += term / (k + 2.0)
            i2 += term / (k + 3.0)
            term *= -x / (k + 1.0)
        return i0 * h, i1 * h * h, i2 * h * h * h
    e = math.exp(-x)
    return ((1.0 - e) / b, (1.0 - e * (1.0 + x)) / (b * b),
            (2.0 - e * (2.0 + 2.0 * x + x * x)) / (b * b * b))


@njit(inline="always")
def _second_order(a, sigma, dt, wind, o):
    """Exact-sampling coefficients of ``sigma sqrt(3a) (s + a/sqrt3) / (s + a)^2`` at ``o``.

    State space ``x1' = x2``, ``x2' = -a^2 x1 - 2 a x2 + dW/dt``, output
    ``sigma sqrt(3a) (a/sqrt3 x1 + x2)``: transition ``e^{A dt}``, the Cholesky factor of the
    step's noise covariance and the two output gains.
    """
    e = math.exp(-a * dt)
    wind[o] = e * (1.0 + a * dt)
    wind[o + 1] = e * dt
    wind[o + 2] = -e * a * a * dt
    wind[o + 3] = e * (1.0 - a * dt)
    i0, i1, i2 = _integrals(2.0 * a, dt)
    q11 = i2
    q12 = i1 - a * i2
    q22 = i0 - 2.0 * a * i1 + a * a * i2
    l11 = math.sqrt(q11)
    l21 = q12 / l11
    r = q22 - l21 * l21
    wind[o + 4] = l11
    wind[o + 5] = l21
    wind[o + 6] = math.sqrt(r) if r > 0.0 else 0.0
    k = sigma * math.sqrt(3.0 * a)
    wind[o + 7] = k * a / _SQRT3
    wind[o + 8] = k


@njit(inline="always")
def _dryden_coefficients(va, agl_ft, dt, wind):
    """Refresh the filter coefficients for airspeed ``va`` [m/s] and height ``agl_ft``.

    ``wind[W_LEVEL]`` must be 1 (light) or 2 (moderate). The filter states are kept.
    """
    su, sv, sw, lu, lv, lw = _parameters(agl_ft, wind[W_LEVEL])
    v = max(va, 1.0)
    au = v / (lu * M_PER_FT)
    e = math.exp(-au * dt)
    wind[W_CU] = e
    wind[W_CU + 1] = su * M_PER_FT * math.sqrt(-math.expm1(-2.0 * au * dt))
    _second_order(v / (lv * M_PER_FT), sv * M_PER_FT, dt, wind, W_CV)
    _second_order(v / (lw * M_PER_FT), sw * M_PER_FT, dt, wind, W_CW)


@njit(inline="always")
def _stationary_start(wind, noise, va, agl_ft):
    """Draw the filter states from their stationary distribution (noise row 0).

    Longitudinal: ``N(0, sigma_u^2)``; two-state filters: ``x1 ~ N(0, 1/(4 a^3))``,
    ``x2 ~ N(0, 1/(4 a))``, independent (the solution of the Lyapunov equation).
    """
    su, _sv, _sw, _lu, lv, lw = _parameters(agl_ft, wind[W_LEVEL])
    v = max(va, 1.0)
    wind[W_XU] = su * M_PER_FT * noise[0, 0]
    a = v / (lv * M_PER_FT)
    wind[W_XV] = noise[0, 1] / math.sqrt(4.0 * a * a * a)
    wind[W_XV + 1] = noise[0, 2] / math.sqrt(4.0 * a)
    a = v / (lw * M_PER_FT)
    wind[W_XW] = noise[0, 3] / math.sqrt(4.0 * a * a * a)
    wind[W_XW + 1] = noise[0, 4] / math.sqrt(4.0 * a)
    _gust_output(wind)


@njit(inline="always")
def _advance_two(wind, o, s, n1, n2):
    """One exact step of the two-state filter with coefficients at ``o`` and states at ``s``."""
    x1 = wind[s]
    x2 = wind[s + 1]
    wind[s] = wind[o] * x1 + wind[o + 1] * x2 + wind[o + 4] * n1
    wind[s + 1] = wind[o + 2] * x1 + wind[o + 3] * x2 + wind[o + 5] * n1 + wind[o + 6] * n2


@njit(inline="always")
def _gust_output(wind):
    """The current gust ``(u_g, v_g, w_g)`` from the filter states."""
    wind[W_UG] = wind[W_XU]
    wind[W_VG] = wind[W_CV + 7] * wind[W_XV] + wind[W_CV + 8] * wind[W_XV + 1]
    wind[W_WG] = wind[W_CW + 7] * wind[W_XW] + wind[W_CW + 8] * wind[W_XW + 1]


@njit(inline="always")
def _dryden_step(wind, noise, k):
    """Advance the three filters by one step with noise row ``k``; update the gust."""
    wind[W_XU] = wind[W_CU] * wind[W_XU] + wind[W_CU + 1] * noise[k, 0]
    _advance_two(wind, W_CV, W_XV, noise[k, 1], noise[k, 2])
    _advance_two(wind, W_CW, W_XW, noise[k, 3], noise[k, 4])
    _gust_output(wind)


@njit(cache=True, error_model="numpy")
def _series(wind, noise, va, agl_ft, dt, out):
    """Gusts ``(n, 3)`` [m/s] of a flight at constant airspeed and height (tests, benchmarks)."""
    _dryden_coefficients(va, agl_ft, dt, wind)
    _stationary_start(wind, noise, va, agl_ft)
    for k in range(out.shape[0]):
        if k > 0:
            _dryden_step(wind, noise, k)
        out[k, 0] = wind[W_UG]
        out[k, 1] = wind[W_VG]
        out[k, 2] = wind[W_WG]


def _level(gusts: str) -> int:
    if gusts not in GUST_LEVELS[1:]:
        raise ValueError(f"gusts: must be one of {', '.join(GUST_LEVELS[1:])}, got {gusts!r}")
    return GUST_LEVELS.index(gusts)


def turbulence_parameters(agl_ft: float, gusts: str) -> dict[str, float]:
    """MIL-F-8785C intensities and scale lengths at a height above the ground.

    Parameters
    ----------
    agl_ft : float
        Height above the terrain [ft] (held at 10 ft or more).
    gusts : {"light", "moderate"}

    Returns
    -------
    dict
        ``sigma_u_fps, sigma_v_fps, sigma_w_fps, L_u_ft, L_v_ft, L_w_ft``.
    """
    from planning.flight.dynamics import python_twin

    values = python_twin(_parameters)(float(agl_ft), float(_level(gusts)))
    keys = ("sigma_u_fps", "sigma_v_fps", "sigma_w_fps", "L_u_ft", "L_v_ft", "L_w_ft")
    return {k: float(v) for k, v in zip(keys, values, strict=True)}


def dryden_psd(omega_rad_s, airspeed_fps: float, agl_ft: float, gusts: str) -> np.ndarray:
    """The model's one-sided gust PSDs ``(3, len(omega))`` [(ft/s)^2 per rad/s].

    Rows u, v, w (module docstring); ``int_0^inf Phi d omega = sigma^2``.
    """
    p = turbulence_parameters(agl_ft, gusts)
    w = np.asarray(omega_rad_s, dtype=np.float64)
    v = float(airspeed_fps)
    out = np.empty((3, w.size))
    for i, ax in enumerate("uvw"):
        sigma, length = p[f"sigma_{ax}_fps"], p[f"L_{ax}_ft"]
        s2 = (length * w / v) ** 2
        if ax == "u":
            out[i] = sigma**2 * 2.0 * length / (math.pi * v) / (1.0 + s2)
        else:
            out[i] = sigma**2 * length / (math.pi * v) * (1.0 + 3.0 * s2) / (1.0 + s2) ** 2
    return out


def dryden_series(n_steps: int, *, airspeed_fps: float, agl_ft: float, gusts: str,
                  dt_s: float, rng: np.random.Generator) -> np.ndarray:
    """Gust velocities ``(n_steps, 3)`` [ft/s] along the body axes at constant V and height.

    The same kernels the simulator runs at every step (stationary start, exact steps).

    Parameters
    ----------
    n_steps : int
        Samples, ``dt_s`` apart.
    airspeed_fps, agl_ft : float
        Airspeed and height above the terrain, held.
    gusts : {"light", "moderate"}
    dt_s : float
        Step.
    rng : numpy.random.Generator
        Source of the white noise.
    """
    if n_steps < 1 or not dt_s > 0 or not airspeed_fps > 0:
        raise ValueError("need n_steps >= 1, dt_s > 0 and airspeed_fps > 0")
    wind = np.zeros(N_WIND)
    wind[W_LEVEL] = float(_level(gusts))
    noise = rng.standard_normal((int(n_steps), N_NOISE))
    out = np.empty((int(n_steps), 3))
    _series(wind, noise, float(airspeed_fps) * M_PER_FT, float(agl_ft), float(dt_s), out)
    return out * FT_PER_M

