"""Trim of straight, wings-level, constant-altitude flight and the trimmed envelope.

Level trim at airspeed Va and altitude h: unknowns ``z = (alpha, beta, throttle, elevator,
aileron, rudder)``; the state is ``u = Va cos(alpha) cos(beta)``, ``v = Va sin(beta)``,
``w = Va sin(alpha) cos(beta)``, ``phi = 0``, ``theta = alpha`` (zero flight-path angle with
wings level), ``p = q = r = 0``; the residual is the six accelerations
``(du, dv, dw, dp, dq, dr)/dt``. Wings level (rather than zero sideslip) is chosen so that the
small propeller-torque reaction is balanced by aileron, rudder and sideslip.

A trim exists at (Va, h) when the bounded least-squares problem (inputs inside their
saturation limits, alpha below the stall-blend angle) drives the residual to ~0. The envelope
is the airspeed interval where it does (:func:`trim_envelope`).

The residual is an inlined numba scalar function shared by the scipy design path and a
small compiled Newton solver (:func:`_trim_newton`) that the simulator uses to start every
flight exactly trimmed at its own altitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from planning.flight.aircraft import (
    P_ALPHA0,
    P_DA_MAX,
    P_DE_MAX,
    P_DR_MAX,
    P_THR_MAX,
    P_THR_MIN,
    AircraftParams,
)
from planning.flight.dynamics import N_INPUT, N_STATE, _eom_call, python_twin

__all__ = ["TrimPoint", "trim_envelope", "trim_grid", "trim_level"]

N_TRIM = 6
_RES_TOL = 1e-8  # residual norm [m/s^2, rad/s^2] accepted as "trimmed"


@njit(inline="always")
def _trim_state(z, va, h, x, delta):
    """Fill state ``x`` and inputs ``delta`` from trim unknowns ``z`` at (va, h)."""
    alpha = z[0]
    beta = z[1]
    cb = math.cos(beta)
    for i in range(N_STATE):
        x[i] = 0.0
    x[2] = -h
    x[3] = va * math.cos(alpha) * cb
    x[4] = va * math.sin(beta)
    x[5] = va * math.sin(alpha) * cb
    x[7] = alpha
    delta[0] = z[2]
    delta[1] = z[3]
    delta[2] = z[4]
    delta[3] = z[5]


@njit(inline="always")
def _trim_residual(z, va, h, P, x, delta, fm, f, res):
    """Six-acceleration residual of level trim into ``res`` (scratch ``x, delta, fm, f``)."""
    _trim_state(z, va, h, x, delta)
    _eom_call(x, delta, P, fm, f)
    res[0] = f[3]
    res[1] = f[4]
    res[2] = f[5]
    res[3] = f[9]
    res[4] = f[10]
    res[5] = f[11]


@njit(cache=True, error_model="numpy")
def _trim_residual_nb(z, va, h, P):
    x = np.empty(N_STATE)
    delta = np.empty(N_INPUT)
    fm = np.empty(6)
    f = np.empty(N_STATE)
    res = np.empty(N_TRIM)
    _trim_residual(z, va, h, P, x, delta, fm, f, res)
    return res


@njit(cache=True, error_model="numpy")
def _trim_newton(va, h, z, P, max_iter):
    """Newton iterations on the level-trim residual, in place on ``z``; returns the norm.

    Forward-difference Jacobian; a step is halved until the residual decreases. No bounds:
    the caller checks the result against the limits.
    """
    x = np.empty(N_STATE)
    delta = np.empty(N_INPUT)
    fm = np.empty(6)
    f = np.empty(N_STATE)
    r0 = np.empty(N_TRIM)
    r1 = np.empty(N_TRIM)
    jac = np.empty((N_TRIM, N_TRIM))
    zt = np.empty(N_TRIM)
    _trim_residual(z, va, h, P, x, delta, fm, f, r0)
    norm = math.sqrt(np.sum(r0 * r0))
    for _it in range(max_iter):
        if norm < 1e-12:
            break
        for j in range(N_TRIM):
            for i in range(N_TRIM):
                zt[i] = z[i]
            hj = 1e-7
            zt[j] += hj
            _trim_residual(zt, va, h, P, x, delta, fm, f, r1)
            for i in range(N_TRIM):
                jac[i, j] = (r1[i] - r0[i]) / hj
        step = np.linalg.solve(jac, -r0)
        lam = 1.0
        improved = False
        for _ls in range(20):
            for i in range(N_TRIM):
                zt[i] = z[i] + lam * step[i]
            _trim_residual(zt, va, h, P, x, delta, fm, f, r1)
            n1 = math.sqrt(np.sum(r1 * r1))
            if n1 < norm:
                improved = True
                break
            lam *= 0.5
        if not improved:
            break
        for i in range(N_TRIM):
            z[i] = zt[i]
            r0[i] = r1[i]
        norm = n1
    return norm


@dataclass(frozen=True)
class TrimPoint:
    """A level-flight trim.

    Attributes
    ----------
    airspeed_mps, altitude_m : float
        Operating point.
    x : ndarray of shape (12,)
        Trimmed state (north = east = 0, psi = 0).
    delta : ndarray of shape (4,)
        Trimmed inputs (throttle, elevator, aileron, rudder).
    alpha, beta : float
        Angle of attack and sideslip [rad].
    residual : float
        Norm of the six accelerations at the solution.
    feasible : bool
        True when the residual is below tolerance with every input inside its limits.
    """

    airspeed_mps: float
    altitude_m: float
    x: np.ndarray
    delta: np.ndarray
    alpha: float
    beta: float
    residual: float
    feasible: bool


def _bounds(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a_max = P[P_ALPHA0] - 0.05
    lo = np.array([-0.3, -0.3, P[P_THR_MIN], -P[P_DE_MAX], -P[P_DA_MAX], -P[P_DR_MAX]])
    hi = np.array([a_max, 0.3, P[P_THR_MAX], P[P_DE_MAX], P[P_DA_MAX], P[P_DR_MAX]])
    return lo, hi


def trim_level(
    params: AircraftParams | np.ndarray,
    airspeed_mps: float,
    altitude_m: float = 0.0,
    guess: np.ndarray | None = None,
) -> TrimPoint:
    """Trim straight, wings-level, level flight with ``scipy.optimize.least_squares``.

    Parameters
    ----------
    params : AircraftParams or ndarray
        Aircraft (or its flat parameter vector).
    airspeed_mps : float
        Airspeed.
    altitude_m : float, optional
        Altitude for the ISA density (default sea level).
    guess : ndarray of shape (6,), optional
        Starting ``(alpha, beta, throttle, elevator, aileron, rudder)``.

    Returns
    -------
    TrimPoint
        Check ``feasible``: outside the envelope the bounded solution leaves a residual.
    """
    P = params.to_array() if isinstance(params, AircraftParams) else np.asarray(params, float)
    lo, hi = _bounds(P)
    z0 = np.array([0.05, 0.0, 0.5, 0.0, 0.0, 0.0]) if guess is None else np.array(guess, float)
    z0 = np.clip(z0, lo + 1e-9, hi - 1e-9)
    va, h = float(airspeed_mps), float(altitude_m)
    from scipy.optimize import least_squares  # scipy's import is 0.2-0.6 s: only where used
    sol = least_squares(
        lambda z: _trim_residual_nb(z, va, h, P), z0, bounds=(lo, hi),
        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=400,
    )
    z = sol.x.copy()
    # Polish without bounds (quadratic convergence); keep it only if it stays inside.
    zp = z.copy()
    norm = _trim_newton(va, h, zp, P, 8)
    res = float(np.linalg.norm(_trim_residual_nb(z, va, h, P)))
    if norm < res and np.all(zp >= lo) and np.all(zp <= hi):
        z, res = zp, float(norm)
    x = np.empty(N_STATE)
    delta = np.empty(N_INPUT)
    python_twin(_trim_state)(z, va, h, x, delta)
    return TrimPoint(va, h, x, delta, float(z[0]), float(z[1]), res, bool(res < _RES_TOL))


def trim_envelope(
    params: AircraftParams | np.ndarray,
    altitude_m: float = 0.0,
    search_mps: tuple[float, float] = (5.0, 60.0),
    tol_mps: float = 1e-3,
) -> tuple[float, float]:
    """Airspeed interval in which level trim exists.

    Scans ``search_mps`` in 0.5 m/s steps for feasible trims, then bisects both edges.

    Parameters
    ----------
    params : AircraftParams or ndarray
        Aircraft.
    altitude_m : float, optional
        Altitude (ISA density).
    search_mps : tuple of float, optional
        Airspeed range searched.
    tol_mps : float, optional
        Bisection tolerance.

    Returns
    -------
    tuple of float
        ``(v_min, v_max)`` in m/s; both ends are feasible trims.

    Raises
    ------
    ValueError
        If no airspeed in the search range trims, or the feasible set is not an interval.
    """
    grid = np.arange(search_mps[0], search_mps[1] + 1e-9, 0.5)
    ok = np.array([trim_level(params, v, altitude_m).feasible for v in grid])
    if not ok.any():
        raise ValueError(f"no level trim in {search_mps} m/s at altitude {altitude_m} m")
    idx = np.flatnonzero(ok)
    if idx[-1] - idx[0] + 1 != idx.size:
        raise ValueError("feasible trim airspeeds do not form one interval")
    if idx[0] == 0 or idx[-1] == grid.size - 1:
        raise ValueError(f"trim envelope reaches the search range {search_mps}; widen it")

    def edge(v_in: float, v_out: float) -> float:
        while abs(v_out - v_in) > tol_mps:
            mid = 0.5 * (v_in + v_out)
            if trim_level(params, mid, altitude_m).feasible:
                v_in = mid
            else:
                v_out = mid
        return v_in

    lo = edge(float(grid[idx[0]]), float(grid[idx[0] - 1]))
    hi = edge(float(grid[idx[-1]]), float(grid[idx[-1] + 1]))
    return lo, hi


def trim_grid(
    params: AircraftParams | np.ndarray, airspeeds_mps: np.ndarray, altitude_m: float = 0.0
) -> list[TrimPoint]:
    """Trim at each airspeed, each solve started from the previous solution.

    Parameters
    ----------
    params : AircraftParams or ndarray
        Aircraft.
    airspeeds_mps : ndarray
        Airspeeds (ascending).
    altitude_m : float, optional
        Altitude.

    Returns
    -------
    list of TrimPoint
    """
    out: list[TrimPoint] = []
    guess = None
    for v in np.asarray(airspeeds_mps, float):
        tp = trim_level(params, float(v), altitude_m, guess)
        out.append(tp)
        guess = np.array([tp.alpha, tp.beta, *tp.delta])
    return out
