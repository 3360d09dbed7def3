"""What a flight kernel is given: checked commands, the step rate, the start state, the wind.

The Python side of every flight (:mod:`planning.flight.simulator`, the route followers of
:mod:`planning.flight.guidance` and :mod:`planning.flight.l1`, the references of
:mod:`planning.flight.reference`): the commands validated and converted to SI
(:func:`_check_commands`), the steps per sample (:func:`_steps`), the closed loop's start in
trimmed level flight with bumpless integrators (:func:`initial_state`, its compiled solver
:func:`_initial_state`), and the kernels' wind arguments (:func:`flight_wind`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planning.flight.autopilot import (
    A_DVA,
    A_NG,
    A_VA0,
    N_CL,
    R_H,
    R_V,
    S_DT,
    S_U,
    S_V,
    S_W,
    Z_H,
    Z_PSI,
    Z_V,
    ClosedLoopModel,
    _control_call,
    _scheduled,
)
from planning.flight.dynamics import (
    I_DA,
    I_DE,
    I_DR,
    I_DT,
    N_INPUT,
    X_PE,
    X_PHI,
    X_PN,
    X_PSI,
    X_THETA,
    X_U,
    X_V,
    X_W,
    python_twin,
)
from planning.flight.trajectory import M_PER_FT
from planning.flight.trim import N_TRIM, _trim_newton, _trim_state
from planning.flight.wind import N_NOISE, Wind, _body_wind, _heading_for_course

__all__ = ["flight_wind", "initial_state"]


def _check_commands(model: ClosedLoopModel, heading, airspeed, alt, airspeed0, alt0):
    chi = np.ascontiguousarray(heading, dtype=np.float64)
    vc = np.ascontiguousarray(airspeed, dtype=np.float64)
    hc = np.ascontiguousarray(alt, dtype=np.float64)
    if chi.ndim != 1 or chi.size == 0:
        raise ValueError("heading_cmd_rad: need a 1-D array with one value per second")
    n5 = -(-chi.size // 5)
    for name, arr in (("airspeed_cmd_fps", vc), ("alt_cmd_ft", hc)):
        if arr.ndim != 1 or arr.size != n5:
            raise ValueError(
                f"{name}: need one value per 5 s, i.e. {n5} values for {chi.size} s, "
                f"got shape {arr.shape}"
            )
    lo, hi = model.envelope_fps
    tol = 1e-6
    for name, arr in (("heading_cmd_rad", chi), ("airspeed_cmd_fps", vc), ("alt_cmd_ft", hc)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(f"{name}[{bad[0]}] = {arr[bad[0]]} is not finite")
    bad = np.flatnonzero((vc < lo - tol) | (vc > hi + tol))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"airspeed_cmd_fps[{i}] = {vc[i]:.6g} ft/s is outside the trimmed envelope "
            f"[{lo:.2f}, {hi:.2f}] ft/s of {model.params.name}"
        )
    bad = np.flatnonzero((hc < -1000.0) | (hc > 36000.0))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"alt_cmd_ft[{i}] = {hc[i]:.6g} ft is outside [-1000, 36000] ft")
    if not (math.isfinite(airspeed0) and lo - tol <= airspeed0 <= hi + tol):
        raise ValueError(
            f"airspeed_fps = {airspeed0} ft/s (initial) is outside the trimmed envelope "
            f"[{lo:.2f}, {hi:.2f}] ft/s of {model.params.name}"
        )
    if not (math.isfinite(alt0) and -1000.0 <= alt0 <= 36000.0):
        raise ValueError(f"alt_ft = {alt0} ft (initial) is outside [-1000, 36000] ft")
    return chi, np.clip(vc, lo, hi) * M_PER_FT, hc * M_PER_FT


def _steps(model: ClosedLoopModel, steps_per_second: int, sample_dt_s: float) -> int:
    if int(steps_per_second) != steps_per_second or steps_per_second < 1:
        raise ValueError(f"steps_per_second must be a positive integer, got {steps_per_second}")
    every = round(sample_dt_s * steps_per_second)
    if every < 1 or abs(every / steps_per_second - sample_dt_s) > 1e-9:
        raise ValueError(
            f"sample_dt_s = {sample_dt_s} must be a positive multiple of the step "
            f"1/{steps_per_second} s"
        )
    return every


@njit(cache=True, error_model="numpy")
def _initial_state(north, east, h, psi, va, P, A, S, x):
    """Trimmed level flight at (va, h) heading psi, with bumpless integrator states.

    Returns the trim residual norm (the table trim is used if Newton fails at this altitude).
    """
    # Seed from the schedule table (design altitude), then Newton at this altitude.
    ng = int(A[A_NG])
    ns = S.shape[0] // ng
    z = np.empty(N_TRIM)
    s = (va - A[A_VA0]) / A[A_DVA]
    i = min(max(int(s), 0), ng - 2)
    f1 = min(max(s - i, 0.0), 1.0)
    f0 = 1.0 - f1
    o0 = i * ns
    o1 = o0 + ns
    u_ = _scheduled(S, o0, o1, f0, f1, S_U)
    v_ = _scheduled(S, o0, o1, f0, f1, S_V)
    w_ = _scheduled(S, o0, o1, f0, f1, S_W)
    z[0] = math.atan2(w_, u_)
    z[1] = math.asin(v_ / math.sqrt(u_ * u_ + v_ * v_ + w_ * w_))
    for j in range(4):  # throttle, elevator, aileron, rudder
        z[2 + j] = _scheduled(S, o0, o1, f0, f1, S_DT + j)
    z_seed = z.copy()
    res = _trim_newton(va, h, z, P, 20)
    if not (res < 1e-8) or z[0] > 0.4 or abs(z[1]) > 0.3:
        z[:] = z_seed
    x12 = np.empty(12)
    dtrim = np.empty(N_INPUT)
    _trim_state(z, va, h, x12, dtrim)
    for k in range(12):
        x[k] = x12[k]
    x[X_PN] = north
    x[X_PE] = east
    x[X_PSI] = psi
    x[Z_PSI] = 0.0
    x[Z_H] = 0.0
    x[Z_V] = 0.0
    x[R_H] = h
    x[R_V] = va
    # Bumpless start: the controller output is affine in the integrator states; choose them so
    # that it reproduces the trim inputs (exact for the 2x2 longitudinal block, least squares
    # for the single lateral integrator).
    d0 = np.empty(N_INPUT)
    d1 = np.empty(N_INPUT)
    d2 = np.empty(N_INPUT)
    zd = np.empty(3)
    _control_call(x, psi, P, A, S, d0, zd)
    x[Z_H] = 1e-3
    _control_call(x, psi, P, A, S, d1, zd)
    x[Z_H] = 0.0
    x[Z_V] = 1e-3
    _control_call(x, psi, P, A, S, d2, zd)
    x[Z_V] = 0.0
    a11 = (d1[I_DE] - d0[I_DE]) / 1e-3
    a21 = (d1[I_DT] - d0[I_DT]) / 1e-3
    a12 = (d2[I_DE] - d0[I_DE]) / 1e-3
    a22 = (d2[I_DT] - d0[I_DT]) / 1e-3
    r1 = dtrim[I_DE] - d0[I_DE]
    r2 = dtrim[I_DT] - d0[I_DT]
    det = a11 * a22 - a12 * a21
    if abs(det) > 1e-12:
        x[Z_H] = (r1 * a22 - a12 * r2) / det
        x[Z_V] = (a11 * r2 - a21 * r1) / det
    x[Z_PSI] = 1e-3
    _control_call(x, psi, P, A, S, d1, zd)
    x[Z_PSI] = 0.0
    ga = (d1[I_DA] - d0[I_DA]) / 1e-3
    gr = (d1[I_DR] - d0[I_DR]) / 1e-3
    den = ga * ga + gr * gr
    if den > 1e-12:
        x[Z_PSI] = (ga * (dtrim[I_DA] - d0[I_DA]) + gr * (dtrim[I_DR] - d0[I_DR])) / den
    return res


def initial_state(
    model: ClosedLoopModel, *, east_ft: float, north_ft: float, alt_ft: float,
    heading_rad: float, airspeed_fps: float, wind: Wind | None = None,
) -> np.ndarray:
    """Closed-loop initial state: trimmed level flight, integrators set for a bumpless start.

    Parameters
    ----------
    model : ClosedLoopModel
        Aircraft and autopilot.
    east_ft, north_ft, alt_ft : float
        Position (ENU, ft).
    heading_rad : float
        Course, clockwise from North (the heading in still air).
    airspeed_fps : float
        Airspeed (inside ``model.envelope_fps``).
    wind : Wind, optional
        Mean wind (default still air): the aircraft is trimmed relative to the air, heads
        into the wind by the crab angle that makes good ``heading_rad``, and moves with the
        air mass.

    Returns
    -------
    ndarray of shape (17,)
        SI state for :func:`~planning.flight.simulator.simulate_into`.
    """
    lo, hi = model.envelope_fps
    if not (lo - 1e-6 <= airspeed_fps <= hi + 1e-6):
        raise ValueError(
            f"airspeed_fps = {airspeed_fps} ft/s (initial) is outside the trimmed envelope "
            f"[{lo:.2f}, {hi:.2f}] ft/s of {model.params.name}"
        )
    x0 = np.zeros(N_CL)
    va = min(max(airspeed_fps, lo), hi) * M_PER_FT
    psi = float(heading_rad)
    w = wind.mean().state() if wind is not None and not wind.still else None
    if w is not None:
        psi = python_twin(_heading_for_course)(psi, va, w)
    _initial_state(north_ft * M_PER_FT, east_ft * M_PER_FT, alt_ft * M_PER_FT,
                   psi, va, model.p, model.ap, model.schedule_flat, x0)
    if w is not None:  # trimmed through the air, carried by it
        phi, theta = x0[X_PHI], x0[X_THETA]
        uw, vw, ww = python_twin(_body_wind)(w, math.sin(phi), math.cos(phi), math.sin(theta),
                                             math.cos(theta), math.sin(psi), math.cos(psi))
        x0[X_U] += uw
        x0[X_V] += vw
        x0[X_W] += ww
    return x0


_FLAT = np.zeros((2, 2))
_FLAT.setflags(write=False)


def flight_wind(wind: Wind | None, gust_noise: np.ndarray | None, terrain, n_seconds: int,
                steps_per_second: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The kernels' wind arguments ``(wind vector, noise, heights, cell_ft)``, validated.

    Parameters
    ----------
    wind : Wind or None
        None: still air.
    gust_noise : numpy.ndarray or None
        Standard normals ``(n_seconds * steps_per_second + 1, N_NOISE)`` (or more rows), e.g.
        :meth:`Wind.noise`; required with gusts, ignored without.
    terrain : object with ``heights_ft`` and ``cell_ft``, or None
        What the gusts' height above ground is measured from (None: a flat datum at 0 ft).
    n_seconds, steps_per_second : int
        Length of the flight.

    Raises
    ------
    ValueError
        If gusts come without (enough, finite) noise.
    """
    w = Wind() if wind is None else wind
    if not isinstance(w, Wind):
        raise TypeError(f"wind: expected a planning.flight.wind.Wind, got {type(w).__name__}")
    need = int(n_seconds) * int(steps_per_second) + 1
    if w.gusty:
        if gust_noise is None:
            raise ValueError(f"wind.gusts = {w.gusts!r} needs gust_noise (Wind.noise(rng, ...))")
        noise = np.ascontiguousarray(gust_noise, dtype=np.float64)
        if noise.ndim != 2 or noise.shape[1] != N_NOISE or noise.shape[0] < need:
            raise ValueError(f"gust_noise: need ({need}, {N_NOISE}) standard normals, got shape "
                             f"{noise.shape}")
        if not np.isfinite(noise[:need]).all():
            raise ValueError("gust_noise: not finite")
    else:
        noise = np.empty((0, N_NOISE))
    if terrain is None:
        heights, cell = _FLAT, 1.0
    else:
        heights = np.ascontiguousarray(terrain.heights_ft, dtype=np.float64)
        if heights.flags.writeable:  # one compiled signature: read-only terrain everywhere
            heights = heights.view()
            heights.setflags(write=False)
        cell = float(terrain.cell_ft)
    return w.state(), noise, heights, cell
