"""LQR gain-scheduled autopilot (paper §4): design, schedule, cache, and the control law.

Design (offline, once per aircraft parameter set)
-------------------------------------------------
1. Trimmed envelope ``[V_lo, V_hi]`` of level flight at the design altitude
   (:func:`planning.flight.trim.trim_envelope`) and level trims on a grid spanning it, about every
   5 ft/s.
2. Numerical (central-difference) linearization of the twelve-state model at each trim.
3. Two LQR designs per grid point with ``control.lqr`` and Bryson's-rule weights (aircraft
   file, ``autopilot`` section):

   - longitudinal, states ``(du, dw, q, dtheta, dh, int dh, int dVa)``, inputs
     ``(elevator, throttle)``: altitude hold by elevator *and* throttle (the paper's coupling of
     the two altitude-hold loops is the off-diagonal part of one MIMO design) and airspeed hold
     by throttle (and elevator), each with integral action;
   - lateral, states ``(v, p, r, phi, dpsi, int dpsi)``, inputs ``(aileron, rudder)``: heading
     hold/turn with integral action on the heading error.

4. Gains and trims are tabulated against airspeed and interpolated linearly at run time.

The tables are cached in a JSON file keyed by the SHA-256 of the parameter set and
``DESIGN_VERSION``: first the package's ``planning/data`` (the Aerosonde table ships there),
then ``$UAVPLAN_CACHE`` or ``~/.cache/uavplan``; a missing table is designed (a few seconds)
and written atomically to the user cache.

Control law (designed in continuous time, flown as a digital autopilot)
----------------------------------------------------------------------
Controller states: ``int dpsi``, ``int dh``, ``int dVa`` and two reference states, ``h_ref``
and ``V_ref``. The references follow the piecewise-constant commands through first-order,
rate-limited filters (``dh_ref/dt = sat(k_h (h_cmd - h_ref), max climb rate)``, likewise for
airspeed), so a 200 ft altitude step becomes a bounded climb instead of an elevator saturation
into stall. Gains and trims are scheduled on ``V_ref``. The heading error
``wrap(psi - chi_cmd)`` in (-pi, pi] and the altitude error are limited before the LQR sees
them, which bounds bank angle and pitch in large manoeuvres. Outputs are saturated.

Anti-windup is conditional integration: an integrator fades out as its error approaches its
limit, and as an actuator it pushes further into saturation goes past that limit (sign test on
``-K[k, j] * e_j``). All limiters and gates are smooth (``sat(e, L) = e / sqrt(1 + (e/L)^2)``,
C1 fades) rather than hard switches.

In wind the lateral loop is a course loop: the simulator turns each course command into the
heading that makes it good in the mean wind (the wind-triangle crab angle,
:func:`planning.flight.wind._heading_for_course`, zero in still air), and the control law is
fed the velocity relative to the air (:func:`_control_step_wind`). A still-air flight runs the
functions without ``_wind``, today's.

The simulator runs it as a sampled-data (digital) autopilot at the integration rate
(``planning.flight.simulator.DEFAULT_STEPS_PER_SECOND``): :func:`_control_step` once at the start of
every step, its outputs and the controller-state rates held over the step
(:func:`_held_rhs`). :func:`_closed_loop_rhs` is the continuous-time loop of the design
(linearization tests).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from planning.flight.aircraft import (
    P_DA_MAX,
    P_DE_MAX,
    P_DR_MAX,
    P_THR_MAX,
    P_THR_MIN,
    AircraftParams,
    load_aircraft,
)
from planning.flight.dynamics import (
    I_DA,
    I_DE,
    I_DR,
    I_DT,
    X_P,
    X_PD,
    X_PHI,
    X_PSI,
    X_Q,
    X_R,
    X_THETA,
    X_U,
    X_V,
    X_W,
    _eom,
    _eom_held,
    _eom_held_wind,
    _relative_velocity,
)
from planning.flight.linearize import central_jacobian, linearize
from planning.flight.trim import TrimPoint, trim_envelope, trim_grid

__all__ = [
    "DESIGN_VERSION",
    "ClosedLoopModel",
    "cache_dir",
    "central_jacobian",
    "closed_loop_model",
    "design",
    "linearize",
    "write_package_table",
]

DESIGN_VERSION = 1
FPS_PER_MPS = 1.0 / 0.3048

# Closed-loop state layout: the twelve aircraft states, then the controller states.
Z_PSI = 12  # integral of the heading error
Z_H = 13  # integral of the altitude error
Z_V = 14  # integral of the airspeed error
R_H = 15  # altitude reference h_ref [m]
R_V = 16  # airspeed reference V_ref [m/s]
N_CL = 17

# Autopilot scalar vector layout.
A_VA0 = 0
A_DVA = 1
A_NG = 2
A_CLIMB = 3
A_KH = 4
A_ACC = 5
A_KV = 6
A_EPSI = 7
A_EH = 8
A_EV = 9
A_ENV_LO = 10
A_ENV_HI = 11
A_DESIGN_H = 12
N_AP = 13

# Schedule table columns (one row per grid airspeed).
S_VA = 0
S_U = 1
S_V = 2
S_W = 3
S_THETA = 4
S_PHI = 5
S_DT = 6
S_DE = 7
S_DA = 8
S_DR = 9
S_KLON = 10  # 2 x 7, row-major: elevator row, then throttle row
S_KLAT = 24  # 2 x 6, row-major: aileron row, then rudder row
N_SCHED = 36

_TWO_PI = 2.0 * math.pi
_LON_X = (X_U, X_W, X_Q, X_THETA, X_PD)  # PD is negated into h
_LON_U = (I_DE, I_DT)
_LAT_X = (X_V, X_P, X_R, X_PHI, X_PSI)
_LAT_U = (I_DA, I_DR)


# ---------------------------------------------------------------------------------------------
# Control law (njit inline="always": compiled into the kernels; plain Python via python_twin).
# ---------------------------------------------------------------------------------------------
@njit(inline="always")
def _wrap_pi(a):
    """Wrap an angle to (-pi, pi]."""
    return a - _TWO_PI * math.ceil((a - math.pi) / _TWO_PI)


@njit(inline="always")
def _soft_clip(e, lim):
    """Smooth saturation ``e / sqrt(1 + (e/lim)^2)``: slope 1 at 0, asymptotes +-lim."""
    s = e / lim
    return e / math.sqrt(1.0 + s * s)


@njit(inline="always")
def _fade(e, lim):
    """C1 integrator gate: ``(1 - (e/lim)^2)^2`` inside +-lim, 0 outside."""
    s = e / lim
    s2 = s * s
    if s2 >= 1.0:
        return 0.0
    g = 1.0 - s2
    return g * g


_AW_WIDTH = 0.05  # rad or throttle fraction over which a saturated integrator fades out


@njit(inline="always")
def _push_gate(u_unsat, lo, hi, rate):
    """1 unless ``u_unsat`` is beyond a limit and ``rate`` pushes it further out.

    Fades linearly from 1 at the limit to 0 at ``_AW_WIDTH`` beyond it.
    """
    if u_unsat > hi and rate > 0.0:
        g = 1.0 - (u_unsat - hi) / _AW_WIDTH
    elif u_unsat < lo and rate < 0.0:
        g = 1.0 - (lo - u_unsat) / _AW_WIDTH
    else:
        return 1.0
    return g if g > 0.0 else 0.0


@njit(inline="always")
def _scheduled(S, o0, o1, f0, f1, j):
    """Entry ``j`` of the schedule, interpolated between grid rows at ``o0`` and ``o1``."""
    return f0 * S[o0 + j] + f1 * S[o1 + j]


@njit(inline="always")
def _gain_row(S, o0, o1, f0, f1, k, err):
    """A scheduled LQR gain row times the state error: ``sum_i K[k + i] err[i]``.

    ``k`` is the row's first entry in the schedule, ``err`` a tuple; summed left to right (the
    order of the sum written out, so the floating-point result is that one's).
    """
    acc = _scheduled(S, o0, o1, f0, f1, k) * err[0]
    for i in range(1, len(err)):
        acc += _scheduled(S, o0, o1, f0, f1, k + i) * err[i]
    return acc


@njit(inline="always")
def _control(x, chi_c, P, A, S, delta, zdot):
    """Autopilot outputs ``delta[0:4]`` (saturated) and integrator rates ``zdot[0:3]``.

    ``x`` is the closed-loop state (aircraft, integrators, references), ``chi_c`` the heading
    command [rad]; ``S`` is the schedule table flattened row-major (any indexable). Still air:
    the body velocities of ``x`` are the air-relative ones.
    """
    _control_rel(x, x[X_U], x[X_V], x[X_W], chi_c, P, A, S, delta, zdot)


@njit(inline="always")
def _control_rel(x, u, v, w, chi_c, P, A, S, delta, zdot):
    """:func:`_control` given the body velocity relative to the air ``(u, v, w)``.

    The trims and gains are air-relative (designed in still air), so in wind the autopilot
    is fed the relative velocity (what its air-data sensors measure).
    """
    # Gain schedule on the airspeed reference: linear interpolation between grid rows.
    ng = int(A[A_NG])
    s = min(max((x[R_V] - A[A_VA0]) / A[A_DVA], 0.0), ng - 1.0)
    i = min(int(s), ng - 2)
    f1 = s - i
    f0 = 1.0 - f1
    o0 = i * N_SCHED
    o1 = o0 + N_SCHED

    va = math.sqrt(u * u + v * v + w * w)

    # Longitudinal state error x_lon = (du, dw, q, dtheta, dh (clamped), int dh, int dVa) and
    # the scheduled LQR gains: row k_elev of K_lon (elevator) and row k_thr (throttle), each
    # interpolated between grid rows o0 and o1; delta = trim - K x_lon.
    eh_max = A[A_EH]
    eh_raw = -x[X_PD] - x[R_H]
    eh = _soft_clip(eh_raw, eh_max)
    err_u = u - _scheduled(S, o0, o1, f0, f1, S_U)
    err_w = w - _scheduled(S, o0, o1, f0, f1, S_W)
    err_q = x[X_Q]
    err_theta = x[X_THETA] - _scheduled(S, o0, o1, f0, f1, S_THETA)
    err_lon = (err_u, err_w, err_q, err_theta, eh, x[Z_H], x[Z_V])
    k_elev = S_KLON  # row offsets in the schedule entry
    k_thr = k_elev + 7
    de_u = _scheduled(S, o0, o1, f0, f1, S_DE) - _gain_row(S, o0, o1, f0, f1, k_elev, err_lon)
    dt_u = _scheduled(S, o0, o1, f0, f1, S_DT) - _gain_row(S, o0, o1, f0, f1, k_thr, err_lon)

    # Lateral state error x_lat = (v, p, r, dphi, dpsi (wrapped, clamped), int dpsi) and
    # the gains: row k_ail of K_lat (aileron) and row k_rud (rudder).
    epsi_max = A[A_EPSI]
    epsi_raw = _wrap_pi(x[X_PSI] - chi_c)
    epsi = _soft_clip(epsi_raw, epsi_max)
    err_v = v - _scheduled(S, o0, o1, f0, f1, S_V)
    err_phi = x[X_PHI] - _scheduled(S, o0, o1, f0, f1, S_PHI)
    err_lat = (err_v, x[X_P], x[X_R], err_phi, epsi, x[Z_PSI])
    k_ail = S_KLAT
    k_rud = k_ail + 6
    da_u = _scheduled(S, o0, o1, f0, f1, S_DA) - _gain_row(S, o0, o1, f0, f1, k_ail, err_lat)
    dr_u = _scheduled(S, o0, o1, f0, f1, S_DR) - _gain_row(S, o0, o1, f0, f1, k_rud, err_lat)

    # Saturation.
    de_max = P[P_DE_MAX]
    da_max = P[P_DA_MAX]
    dr_max = P[P_DR_MAX]
    t_lo = P[P_THR_MIN]
    t_hi = P[P_THR_MAX]
    delta[I_DT] = min(max(dt_u, t_lo), t_hi)
    delta[I_DE] = min(max(de_u, -de_max), de_max)
    delta[I_DA] = min(max(da_u, -da_max), da_max)
    delta[I_DR] = min(max(dr_u, -dr_max), dr_max)

    # Integrator rates with conditional integration (anti-windup), made continuous so that
    # the fixed-step integrator keeps its order: an integrator fades out (C1) as its error
    # approaches the clamp, and fades out linearly over _AW_WIDTH as an actuator it pushes
    # further into saturation goes past its limit (the sign test only flips where e = 0).
    ev = _soft_clip(va - x[R_V], A[A_EV])
    # heading
    zp = epsi_raw * _fade(epsi_raw, epsi_max)
    ga = -_scheduled(S, o0, o1, f0, f1, k_ail + 5) * zp
    gr = -_scheduled(S, o0, o1, f0, f1, k_rud + 5) * zp
    zp *= _push_gate(da_u, -da_max, da_max, ga) * _push_gate(dr_u, -dr_max, dr_max, gr)
    # altitude
    zh = eh_raw * _fade(eh_raw, eh_max)
    ge = -_scheduled(S, o0, o1, f0, f1, k_elev + 5) * zh
    gt = -_scheduled(S, o0, o1, f0, f1, k_thr + 5) * zh
    zh *= _push_gate(de_u, -de_max, de_max, ge) * _push_gate(dt_u, t_lo, t_hi, gt)
    # airspeed
    zv = ev
    ge = -_scheduled(S, o0, o1, f0, f1, k_elev + 6) * zv
    gt = -_scheduled(S, o0, o1, f0, f1, k_thr + 6) * zv
    zv *= _push_gate(de_u, -de_max, de_max, ge) * _push_gate(dt_u, t_lo, t_hi, gt)
    zdot[0] = zp
    zdot[1] = zh
    zdot[2] = zv


@njit(inline="always")
def _control_step(x, chi_c, v_c, h_c, P, A, S, delta, zdot):
    """The digital autopilot's update at the start of a step.

    :func:`_control` plus the rates of the two reference filters into ``zdot[3:5]``
    (``zdot`` has five elements). Commands: heading ``chi_c`` [rad], airspeed ``v_c``
    [m/s], altitude ``h_c`` [m].
    """
    _control(x, chi_c, P, A, S, delta, zdot)
    _reference_rates(x, v_c, h_c, A, zdot)


@njit(inline="always")
def _control_step_wind(x, chi_c, v_c, h_c, P, A, S, wind, delta, zdot):
    """:func:`_control_step` in wind: the control law on the velocity relative to the air.

    ``wind`` is the wind vector of :mod:`planning.flight.wind`; ``chi_c`` the heading the
    simulator made of the course command (the crab angle).
    """
    u, v, w = _relative_velocity(x, wind)
    _control_rel(x, u, v, w, chi_c, P, A, S, delta, zdot)
    _reference_rates(x, v_c, h_c, A, zdot)


@njit(inline="always")
def _reference_rates(x, v_c, h_c, A, zdot):
    """Rate-limited first-order reference filters for altitude and airspeed, ``zdot[3:5]``."""
    zdot[3] = _soft_clip(A[A_KH] * (h_c - x[R_H]), A[A_CLIMB])
    zdot[4] = _soft_clip(A[A_KV] * (v_c - x[R_V]), A[A_ACC])


@njit(inline="always")
def _held_rhs(x, delta, zdot, hold, P, fm, out):
    """Closed-loop derivative with the autopilot outputs held (one sampled-data step).

    ``delta`` (saturated inputs) and ``zdot`` (rates of the three integrators and the two
    reference filters) come from :func:`_control_step` at the start of the step and are
    constant over it (a digital autopilot: its states advance by ``dt * zdot`` per step);
    the aircraft evolves continuously. ``hold`` holds the expansions of the density and the
    attitude trigonometry about the step-start state
    (:func:`planning.flight.dynamics._step_expansion`, exact to machine precision over a step).
    Writes all 17 rates into ``out``; returns ``(va, alpha, beta)``.
    """
    va, alpha, beta = _eom_held(x, delta, P, hold, fm, out)
    _controller_rates(zdot, out)
    return va, alpha, beta


@njit(inline="always")
def _held_rhs_wind(x, delta, zdot, hold, P, wind, fm, out):
    """:func:`_held_rhs` in wind: ``wind`` is the wind vector (mean wind, the step's gust).

    Returns ``(va, alpha, beta)`` of the relative wind.
    """
    va, alpha, beta = _eom_held_wind(x, delta, P, hold, wind, fm, out)
    _controller_rates(zdot, out)
    return va, alpha, beta


@njit(inline="always")
def _controller_rates(zdot, out):
    """The held rates of the integrators and reference filters into ``out``."""
    out[Z_PSI] = zdot[0]
    out[Z_H] = zdot[1]
    out[Z_V] = zdot[2]
    out[R_H] = zdot[3]
    out[R_V] = zdot[4]


@njit(inline="always")
def _closed_loop_rhs(x, chi_c, v_c, h_c, P, A, S, delta, zdot, fm, out):
    """Continuous-time closed-loop derivative of the 17-element state into ``out``.

    The controller evaluated at ``x`` itself (the continuous design the LQR assumes; used for
    the linearization tests). The simulator flies the sampled-data loop instead
    (:func:`_control` once per step, then :func:`_held_rhs`). Commands: heading ``chi_c``
    [rad], airspeed ``v_c`` [m/s], altitude ``h_c`` [m]. Returns ``(va, alpha, beta)``.
    """
    _control(x, chi_c, P, A, S, delta, zdot)
    va, alpha, beta = _eom(x, delta, P, fm, out)
    out[Z_PSI] = zdot[0]
    out[Z_H] = zdot[1]
    out[Z_V] = zdot[2]
    out[R_H] = _soft_clip(A[A_KH] * (h_c - x[R_H]), A[A_CLIMB])
    out[R_V] = _soft_clip(A[A_KV] * (v_c - x[R_V]), A[A_ACC])
    return va, alpha, beta


@njit(error_model="numpy")
def _control_call(x, chi_c, P, A, S, delta, zdot):
    """:func:`_control` behind a real call (not inlined), for code off the hot path."""
    _control(x, chi_c, P, A, S, delta, zdot)


@njit(error_model="numpy")
def _held_rhs_call(x, delta, zdot, hold, P, fm, out):
    """:func:`_held_rhs` behind a real call (not inlined), for code off the hot path."""
    return _held_rhs(x, delta, zdot, hold, P, fm, out)


@njit(error_model="numpy")
def _control_step_call(x, chi_c, v_c, h_c, P, A, S, delta, zdot):
    """:func:`_control_step` behind a real call (not inlined), for code off the hot path."""
    _control_step(x, chi_c, v_c, h_c, P, A, S, delta, zdot)


@njit(error_model="numpy")
def _held_rhs_wind_call(x, delta, zdot, hold, P, wind, fm, out):
    """:func:`_held_rhs_wind` behind a real call (not inlined), for code off the hot path."""
    return _held_rhs_wind(x, delta, zdot, hold, P, wind, fm, out)


@njit(error_model="numpy")
def _control_step_wind_call(x, chi_c, v_c, h_c, P, A, S, wind, delta, zdot):
    """:func:`_control_step_wind` behind a real call (not inlined), for code off the hot path."""
    _control_step_wind(x, chi_c, v_c, h_c, P, A, S, wind, delta, zdot)


@njit(error_model="numpy")
def _closed_loop_rhs_call(x, chi_c, v_c, h_c, P, A, S, delta, zdot, fm, out):
    """:func:`_closed_loop_rhs` behind a real call (not inlined), for code off the hot path."""
    return _closed_loop_rhs(x, chi_c, v_c, h_c, P, A, S, delta, zdot, fm, out)


# ---------------------------------------------------------------------------------------------
# Design.
# ---------------------------------------------------------------------------------------------
def _split(a: np.ndarray, b: np.ndarray, tp: TrimPoint):
    """Augmented longitudinal and lateral design models from the full Jacobians."""
    sgn = np.array([1.0, 1.0, 1.0, 1.0, -1.0])  # down -> h
    ix = list(_LON_X)
    a_lon = sgn[:, None] * a[np.ix_(ix, ix)] * sgn[None, :]
    b_lon = sgn[:, None] * b[np.ix_(ix, list(_LON_U))]
    va = tp.airspeed_mps
    al = np.zeros((7, 7))
    al[:5, :5] = a_lon
    al[5, 4] = 1.0  # d(int dh)/dt = dh
    al[6, 0] = tp.x[X_U] / va  # d(int dVa)/dt = dVa ~ (u du + w dw)/Va
    al[6, 1] = tp.x[X_W] / va
    bl = np.zeros((7, 2))
    bl[:5] = b_lon
    jx = list(_LAT_X)
    ar = np.zeros((6, 6))
    ar[:5, :5] = a[np.ix_(jx, jx)]
    ar[5, 4] = 1.0  # d(int dpsi)/dt = dpsi
    br = np.zeros((6, 2))
    br[:5] = b[np.ix_(jx, list(_LAT_U))]
    return al, bl, ar, br


@dataclass(frozen=True)
class ClosedLoopModel:
    """Everything the simulator needs for one aircraft: parameters, trims, gains, envelope.

    Build with :func:`closed_loop_model`. Arrays are read-only.

    Attributes
    ----------
    params : AircraftParams
        The aircraft.
    p : ndarray of shape (N_PARAMS,)
        Flat parameter vector for the kernels.
    ap : ndarray of shape (13,)
        Autopilot scalars (schedule grid origin/step/size, reference limits, clamps, envelope).
    schedule : ndarray of shape (n_grid, 36)
        Per grid airspeed: trim (Va, u, v, w, theta, phi, throttle, elevator, aileron, rudder),
        K_lon (2 x 7) and K_lat (2 x 6) row-major.
    envelope_mps : tuple of float
        Trimmed level-flight airspeed range at the design altitude [m/s].
    lon_models, lat_models : ndarray
        Augmented design models per grid point: ``(n, 7, 7)``/``(n, 7, 2)`` and
        ``(n, 6, 6)``/``(n, 6, 2)`` (A then B, stacked in a tuple).
    digest : str
        Cache key (parameter-set hash and design version).
    schedule_flat : ndarray
        ``schedule`` flattened row-major (what the kernels index), derived.
    """

    params: AircraftParams
    p: np.ndarray
    ap: np.ndarray
    schedule: np.ndarray
    envelope_mps: tuple[float, float]
    lon_models: tuple[np.ndarray, np.ndarray]
    lat_models: tuple[np.ndarray, np.ndarray]
    digest: str
    schedule_flat: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        flat = np.ascontiguousarray(self.schedule, dtype=np.float64).ravel()
        object.__setattr__(self, "schedule_flat", flat)
        for arr in (self.p, self.ap, self.schedule, flat, *self.lon_models, *self.lat_models):
            arr.setflags(write=False)

    @property
    def envelope_fps(self) -> tuple[float, float]:
        """Trimmed level-flight airspeed range in ft/s (scenario validation uses it)."""
        return (self.envelope_mps[0] * FPS_PER_MPS, self.envelope_mps[1] * FPS_PER_MPS)

    @property
    def grid_mps(self) -> np.ndarray:
        """Scheduled design airspeeds [m/s]."""
        return self.schedule[:, S_VA]

    @property
    def k_lon(self) -> np.ndarray:
        """Longitudinal gains, shape (n_grid, 2, 7)."""
        return self.schedule[:, S_KLON:S_KLON + 14].reshape(-1, 2, 7)

    @property
    def k_lat(self) -> np.ndarray:
        """Lateral gains, shape (n_grid, 2, 6)."""
        return self.schedule[:, S_KLAT:S_KLAT + 12].reshape(-1, 2, 6)

    def closed_loop_eigenvalues(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Eigenvalues of ``A - B K`` of every scheduled design, ``[(lon, lat), ...]``."""
        out = []
        for i in range(self.schedule.shape[0]):
            al, bl = self.lon_models[0][i], self.lon_models[1][i]
            ar, br = self.lat_models[0][i], self.lat_models[1][i]
            out.append((np.linalg.eigvals(al - bl @ self.k_lon[i]),
                        np.linalg.eigvals(ar - br @ self.k_lat[i])))
        return out

    def __reduce__(self):
        return (_rebuild, (self.params, self.to_json_dict()))

    def to_json_dict(self) -> dict:
        """Serialisable form (the cache file's content)."""
        return {
            "design_version": DESIGN_VERSION,
            "aircraft": self.params.name,
            "digest": self.digest,
            "envelope_mps": list(self.envelope_mps),
            "ap": self.ap.tolist(),
            "schedule": self.schedule.tolist(),
            "lon_a": self.lon_models[0].tolist(),
            "lon_b": self.lon_models[1].tolist(),
            "lat_a": self.lat_models[0].tolist(),
            "lat_b": self.lat_models[1].tolist(),
        }


def _rebuild(params: AircraftParams, d: dict) -> ClosedLoopModel:
    return ClosedLoopModel(
        params=params,
        p=params.to_array(),
        ap=np.array(d["ap"], dtype=np.float64),
        schedule=np.array(d["schedule"], dtype=np.float64),
        envelope_mps=(float(d["envelope_mps"][0]), float(d["envelope_mps"][1])),
        lon_models=(np.array(d["lon_a"], float), np.array(d["lon_b"], float)),
        lat_models=(np.array(d["lat_a"], float), np.array(d["lat_b"], float)),
        digest=str(d["digest"]),
    )


def _model_digest(params: AircraftParams) -> str:
    h = hashlib.sha256(f"{params.digest()}:v{DESIGN_VERSION}".encode())
    return h.hexdigest()


def design(params: AircraftParams) -> ClosedLoopModel:
    """Design the gain-scheduled autopilot from scratch (no cache).

    Parameters
    ----------
    params : AircraftParams
        Aircraft.

    Returns
    -------
    ClosedLoopModel

    Raises
    ------
    ValueError
        If the aircraft has no level trim or a design is not stabilizing.
    """
    import control

    s = params.autopilot
    h0 = s.design_altitude_m
    lo, hi = trim_envelope(params, h0)
    n = max(2, math.ceil((hi - lo) / s.grid_step_mps) + 1)
    grid = np.linspace(lo, hi, n)
    trims = trim_grid(params, grid, h0)
    bad = [t.airspeed_mps for t in trims if not t.feasible]
    if bad:
        raise ValueError(f"level trim failed at grid airspeeds {bad} m/s")
    q_lon = np.diag(1.0 / np.asarray(s.lon_state_max) ** 2)
    r_lon = np.diag(1.0 / np.asarray(s.lon_input_max) ** 2)
    q_lat = np.diag(1.0 / np.asarray(s.lat_state_max) ** 2)
    r_lat = np.diag(1.0 / np.asarray(s.lat_input_max) ** 2)
    sched = np.zeros((n, N_SCHED))
    lon_a, lon_b, lat_a, lat_b = [], [], [], []
    for i, tp in enumerate(trims):
        a, b = linearize(params, tp.x, tp.delta)
        al, bl, ar, br = _split(a, b, tp)
        k_lon, _, e_lon = control.lqr(al, bl, q_lon, r_lon)
        k_lat, _, e_lat = control.lqr(ar, br, q_lat, r_lat)
        if np.max(np.real(e_lon)) >= 0 or np.max(np.real(e_lat)) >= 0:
            raise ValueError(f"LQR design not stabilizing at {tp.airspeed_mps} m/s")
        row = sched[i]
        row[S_VA] = tp.airspeed_mps
        row[S_U], row[S_V], row[S_W] = tp.x[X_U], tp.x[X_V], tp.x[X_W]
        row[S_THETA], row[S_PHI] = tp.x[X_THETA], tp.x[X_PHI]
        row[S_DT], row[S_DE], row[S_DA], row[S_DR] = tp.delta
        row[S_KLON:S_KLON + 14] = np.asarray(k_lon).ravel()
        row[S_KLAT:S_KLAT + 12] = np.asarray(k_lat).ravel()
        lon_a.append(al)
        lon_b.append(bl)
        lat_a.append(ar)
        lat_b.append(br)
    ap = np.zeros(N_AP)
    ap[A_VA0] = grid[0]
    ap[A_DVA] = grid[1] - grid[0]
    ap[A_NG] = n
    ap[A_CLIMB] = s.max_climb_rate_mps
    ap[A_KH] = s.altitude_ref_gain
    ap[A_ACC] = s.max_accel_mps2
    ap[A_KV] = s.airspeed_ref_gain
    ap[A_EPSI] = s.heading_error_clamp_rad
    ap[A_EH] = s.altitude_error_clamp_m
    ap[A_EV] = s.airspeed_error_clamp_mps
    ap[A_ENV_LO] = lo
    ap[A_ENV_HI] = hi
    ap[A_DESIGN_H] = h0
    return ClosedLoopModel(
        params=params, p=params.to_array(), ap=ap, schedule=sched, envelope_mps=(lo, hi),
        lon_models=(np.array(lon_a), np.array(lon_b)),
        lat_models=(np.array(lat_a), np.array(lat_b)),
        digest=_model_digest(params),
    )


# ---------------------------------------------------------------------------------------------
# Cache.
# ---------------------------------------------------------------------------------------------
_PACKAGE_DIR = Path(__file__).resolve().parent / "data"
_MEMO: dict[str, ClosedLoopModel] = {}
_LOCK = threading.Lock()


def cache_dir() -> Path:
    """User cache directory for gain tables: ``$UAVPLAN_CACHE`` or ``~/.cache/uavplan``."""
    env = os.environ.get("UAVPLAN_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "uavplan"


def _file_name(params: AircraftParams, digest: str) -> str:
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in params.name)
    return f"autopilot-{safe}-{digest[:16]}.json"


def _read(path: Path, params: AircraftParams, digest: str) -> ClosedLoopModel | None:
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if d.get("digest") != digest or d.get("design_version") != DESIGN_VERSION:
        return None
    return _rebuild(params, d)


def _write_atomic(path: Path, d: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(d, fh)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def closed_loop_model(
    params: AircraftParams | str = "aerosonde", *, use_cache: bool = True
) -> ClosedLoopModel:
    """Closed-loop model (trims, gains, envelope) of an aircraft, designed once and cached.

    Lookup order: in-process memo, the package's ``planning/data``, the user cache
    (:func:`cache_dir`); otherwise design (:func:`design`) and store in the user cache.

    Parameters
    ----------
    params : AircraftParams or str, optional
        Aircraft, or a name/path for :func:`planning.flight.aircraft.load_aircraft`.
    use_cache : bool, optional
        False forces a fresh design (nothing read or written).

    Returns
    -------
    ClosedLoopModel
    """
    if not isinstance(params, AircraftParams):
        params = load_aircraft(params)
    digest = _model_digest(params)
    if not use_cache:
        return design(params)
    with _LOCK:
        if digest in _MEMO:
            return _MEMO[digest]
        name = _file_name(params, digest)
        model = None
        for d in (_PACKAGE_DIR, cache_dir()):
            if (d / name).is_file():
                model = _read(d / name, params, digest)
                if model is not None:
                    break
        if model is None:
            model = design(params)
            try:
                _write_atomic(cache_dir() / name, model.to_json_dict())
            except OSError:
                pass  # read-only home: keep the in-memory design
        _MEMO[digest] = model
        return model


def write_package_table(params: AircraftParams | str = "aerosonde") -> Path:
    """Design and write the gain table into the package data (maintainers' tool).

    Parameters
    ----------
    params : AircraftParams or str, optional
        Aircraft.

    Returns
    -------
    Path
        The written file.
    """
    if not isinstance(params, AircraftParams):
        params = load_aircraft(params)
    model = design(params)
    path = _PACKAGE_DIR / _file_name(params, model.digest)
    for old in _PACKAGE_DIR.glob(f"{_file_name(params, model.digest)[:-22]}-*.json"):
        if old != path:
            old.unlink()
    _write_atomic(path, model.to_json_dict())
    return path
