"""Twelve-state nonlinear rigid-body equations of motion of a fixed-wing aircraft (SI).

State ``x`` (Beard & McLain's order, NED, paper §4): north, east, down [m]; body velocities
u, v, w [m/s]; Euler angles phi, theta, psi [rad]; body rates p, q, r [rad/s].
Inputs ``delta``: throttle [0..1], elevator, aileron, rudder [rad] (layout ``I_*``).

Assumptions (paper §4): rigid body, flat non-rotating earth as inertial frame, constant mass,
plane of symmetry (only Jxz couples). In wind (:mod:`planning.flight.wind`, SPEC §13) ``u, v,
w`` are the velocity over the ground and the forces come from the velocity relative to the air
(:func:`_eom_held_wind`); the functions without ``wind`` are the still-air model, the one a
still-air flight runs. Forces and
moments:

- aerodynamics from the stability and control derivatives, lift and drag rotated from the
  stability to the body frame by alpha, with the stall-blended lift
  ``C_L(alpha) = (1 - sigma) (C_L0 + C_La alpha) + sigma * 2 sign(alpha) sin^2(alpha) cos(alpha)``,
  ``sigma(alpha) = (1 + e^{-M(alpha-a0)} + e^{M(alpha+a0)}) /
  ((1 + e^{-M(alpha-a0)}) (1 + e^{M(alpha+a0)}))`` and the parabolic drag polar
  ``C_D(alpha) = C_Dp + (C_L0 + C_La alpha)^2 / (pi e AR)``;
- propeller thrust and torque from the motor/propeller fit: the prop speed Omega solves the
  torque balance of a DC motor driven at ``V_in = V_max * throttle`` against the propeller's
  ``C_Q(J)`` (quadratic in Omega, positive root, clamped at 0), then
  ``T = rho n^2 D^4 C_T(J)``, ``Q = rho n^2 D^5 C_Q(J)`` with ``n = Omega/2pi``,
  ``J = V_a/(n D)``, written in the polynomial form that has no singularity at Omega = 0;
  the torque reaction ``-Q`` acts about the roll axis;
- gravity; air density from the ISA ratio at the current altitude.

The scalar functions here are ``@njit(inline="always")``: numba inlines them into the compiled
kernels, and :func:`python_twin` gives the same source as plain Python (the reference used with
``scipy.integrate.solve_ivp`` and in tests). They accept any indexable (numpy arrays or Python
lists) and write into ``out``; nothing allocates.
"""

from __future__ import annotations

import math
import types

import numpy as np
from numba import njit

from planning.flight.aircraft import (
    P_B,
    P_C,
    P_CD_IND,
    P_CDDE,
    P_CDP,
    P_CDQ,
    P_CL0,
    P_CL_0,
    P_CL_B,
    P_CL_DA,
    P_CL_DR,
    P_CL_P,
    P_CL_R,
    P_CLA,
    P_CLDE,
    P_CLQ,
    P_CM0,
    P_CMA,
    P_CMDE,
    P_CMQ,
    P_CN0,
    P_CNB,
    P_CNDA,
    P_CNDR,
    P_CNP,
    P_CNR,
    P_CY0,
    P_CYB,
    P_CYDA,
    P_CYDR,
    P_CYP,
    P_CYR,
    P_DA_MAX,
    P_DE_MAX,
    P_DR_MAX,
    P_G,
    P_GAM1,
    P_GAM2,
    P_GAM3,
    P_GAM4,
    P_GAM5,
    P_GAM6,
    P_GAM7,
    P_GAM8,
    P_JY,
    P_KSTALL,
    P_M,
    P_MASS,
    P_PA,
    P_PB0,
    P_PB1,
    P_PC0,
    P_PC1,
    P_PC2,
    P_PT0,
    P_PT1,
    P_PT2,
    P_RHO,
    P_S,
    P_THR_MAX,
    P_THR_MIN,
    AircraftParams,
)
from planning.flight.atmosphere import _EXPONENT, _H_TROPOPAUSE, _K_H, _density_ratio
from planning.flight.wind import _body_wind

__all__ = [
    "INPUT_NAMES",
    "STATE_NAMES",
    "air_data",
    "derivatives",
    "forces_moments",
    "propeller",
    "python_twin",
    "saturate_inputs",
]

# ---------------------------------------------------------------------------------------------
# Plain-Python twins. The scalar helpers are ``@njit(inline="always")``: numba inlines them
# into the kernels before type inference (fast to compile, no call overhead). Their pure-Python
# originals stay available: :func:`python_twin` rebinds a function and, recursively, every
# numba function it calls to the ``py_func`` originals, so the same source runs as plain Python.
# ---------------------------------------------------------------------------------------------
_TWINS: dict = {}


def python_twin(fn):
    """Plain-Python version of a numba-compiled function and of every numba function it calls.

    Parameters
    ----------
    fn : numba dispatcher or function
        A function of the flight model (e.g. ``planning.flight.dynamics._eom``).

    Returns
    -------
    function
        The same source, executed by the Python interpreter with ``math`` on floats; works on
        numpy arrays and on plain lists.
    """
    from numba.core.registry import CPUDispatcher

    if not isinstance(fn, CPUDispatcher):
        return fn
    if fn in _TWINS:
        return _TWINS[fn]
    py = fn.py_func
    ns = dict(py.__globals__)
    twin = types.FunctionType(py.__code__, ns, py.__name__, py.__defaults__, py.__closure__)
    twin.__doc__ = py.__doc__
    _TWINS[fn] = twin
    for name in py.__code__.co_names:
        v = ns.get(name)
        if isinstance(v, CPUDispatcher):
            ns[name] = python_twin(v)
    return twin


# State layout.
X_PN = 0
X_PE = 1
X_PD = 2
X_U = 3
X_V = 4
X_W = 5
X_PHI = 6
X_THETA = 7
X_PSI = 8
X_P = 9
X_Q = 10
X_R = 11
N_STATE = 12
STATE_NAMES = ("north", "east", "down", "u", "v", "w", "phi", "theta", "psi", "p", "q", "r")

# Input layout.
I_DT = 0  # throttle delta_t
I_DE = 1  # elevator delta_e
I_DA = 2  # aileron delta_a
I_DR = 3  # rudder delta_r
N_INPUT = 4
INPUT_NAMES = ("throttle", "elevator", "aileron", "rudder")

_VA_FLOOR = 0.1  # m/s, keeps the non-dimensional rates finite at rest


@njit(inline="always")
def _propeller(va, dt, rho, P):
    """Thrust T [N], torque Q [N m] and speed Omega [rad/s] at airspeed ``va``, throttle ``dt``.

    The DC motor torque ``KQ ((V_in - KV Omega)/R - i0)`` balances the propeller torque
    ``rho D^5/(4 pi^2) (C_Q2 (2 pi Va/D)^2 + C_Q1 (2 pi Va/D) Omega + C_Q0 Omega^2)``: a
    quadratic ``a Omega^2 + b Omega + c = 0`` solved for its positive root (constant products
    are precomputed in ``P``, see :meth:`AircraftParams.to_array`).
    """
    a = rho * P[P_PA]
    b = rho * P[P_PB1] * va + P[P_PB0]
    c = rho * P[P_PC2] * va * va - P[P_PC1] * dt + P[P_PC0]
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        disc = 0.0
    omega = (math.sqrt(disc) - b) / (2.0 * a)
    if omega < 0.0:
        omega = 0.0
    # rho n^2 D^4 C_T(J), J = 2 pi Va / (Omega D), multiplied out (finite at Omega = 0).
    thrust = rho * (P[P_PT2] * va * va + P[P_PT1] * va * omega + P[P_PT0] * omega * omega)
    torque = a * omega * omega + rho * (P[P_PB1] * va * omega + P[P_PC2] * va * va)
    return thrust, torque, omega


@njit(inline="always")
def _fm_core(x, delta, P, fm, sphi, cphi, sth, cth):
    """Forces and moments given the attitude trigonometry; returns ``(va, alpha, beta)``."""
    return _fm_core_rho(x, delta, P, P[P_RHO] * _density_ratio(-x[X_PD]), fm, sphi, cphi,
                        sth, cth)


@njit(inline="always")
def _fm_core_rho(x, delta, P, rho, fm, sphi, cphi, sth, cth):
    """:func:`_fm_core` with the air density ``rho`` [kg/m^3] given (still air)."""
    return _fm_air(x[X_U], x[X_V], x[X_W], x, delta, P, rho, fm, sphi, cphi, sth, cth)


@njit(inline="always")
def _fm_air(u, v, w, x, delta, P, rho, fm, sphi, cphi, sth, cth):
    """Forces and moments for the velocity relative to the air ``(u, v, w)`` (body axes).

    The body rates come from ``x``; returns ``(va, alpha, beta)`` of the relative wind.
    """
    p = x[X_P]
    q = x[X_Q]
    r = x[X_R]
    dt = delta[I_DT]
    de = delta[I_DE]
    da = delta[I_DA]
    dr = delta[I_DR]

    uw2 = u * u + w * w
    va2 = uw2 + v * v
    va = math.sqrt(va2)
    if va < _VA_FLOOR:
        va = _VA_FLOOR
        va2 = va * va
    alpha = math.atan2(w, u)
    sb = v / va
    if sb > 1.0:
        sb = 1.0
    elif sb < -1.0:
        sb = -1.0
    beta = math.asin(sb)
    if uw2 > 0.0:
        inv_uw = 1.0 / math.sqrt(uw2)
        ca = u * inv_uw
        sa = w * inv_uw
    else:
        ca = 1.0
        sa = 0.0

    qbar_s = 0.5 * rho * va2 * P[P_S]
    b = P[P_B]
    c = P[P_C]
    half_inv_va = 0.5 / va
    pn = p * b * half_inv_va  # non-dimensional rates p b/(2Va), q c/(2Va), r b/(2Va)
    qn = q * c * half_inv_va
    rn = r * b * half_inv_va

    # Stall blending sigma(alpha) = (1 + e1 + e2)/((1 + e1)(1 + e2)) with
    # e1 = exp(-M(alpha - a0)), e2 = exp(M(alpha + a0)); since e1 e2 = K^2, K = exp(M a0),
    # it equals (1 + 2K cosh(M alpha)) / (1 + K^2 + 2K cosh(M alpha)): one exp, no overflow
    # at ordinary angles.
    kk = P[P_KSTALL]
    em = math.exp(P[P_M] * alpha)
    two_k_cosh = kk * (em + 1.0 / em)
    sigma = (1.0 + two_k_cosh) / (1.0 + kk * kk + two_k_cosh)
    cl_lin = P[P_CL0] + P[P_CLA] * alpha
    sgn = 1.0 if alpha >= 0.0 else -1.0
    cl_alpha = (1.0 - sigma) * cl_lin + sigma * (2.0 * sgn * sa * sa * ca)
    cd_alpha = P[P_CDP] + cl_lin * cl_lin * P[P_CD_IND]

    lift = qbar_s * (cl_alpha + P[P_CLQ] * qn + P[P_CLDE] * de)
    drag = qbar_s * (cd_alpha + P[P_CDQ] * qn + P[P_CDDE] * de)

    thrust, torque, _omega = _propeller(va, dt, rho, P)

    mg = P[P_MASS] * P[P_G]
    fm[0] = -mg * sth - ca * drag + sa * lift + thrust
    fm[1] = mg * cth * sphi + qbar_s * (
        P[P_CY0] + P[P_CYB] * beta + P[P_CYP] * pn + P[P_CYR] * rn
        + P[P_CYDA] * da + P[P_CYDR] * dr
    )
    fm[2] = mg * cth * cphi - sa * drag - ca * lift
    fm[3] = qbar_s * b * (
        P[P_CL_0] + P[P_CL_B] * beta + P[P_CL_P] * pn + P[P_CL_R] * rn
        + P[P_CL_DA] * da + P[P_CL_DR] * dr
    ) - torque
    fm[4] = qbar_s * c * (P[P_CM0] + P[P_CMA] * alpha + P[P_CMQ] * qn + P[P_CMDE] * de)
    fm[5] = qbar_s * b * (
        P[P_CN0] + P[P_CNB] * beta + P[P_CNP] * pn + P[P_CNR] * rn
        + P[P_CNDA] * da + P[P_CNDR] * dr
    )
    return va, alpha, beta


@njit(inline="always")
def _forces_moments(x, delta, P, fm):
    """Body-frame forces (fx, fy, fz) [N] and moments (l, m, n) [N m] into ``fm[0:6]``.

    Returns ``(va, alpha, beta)``. ``delta`` is used as given (saturate beforehand).
    """
    phi = x[X_PHI]
    theta = x[X_THETA]
    return _fm_core(x, delta, P, fm, math.sin(phi), math.cos(phi), math.sin(theta),
                    math.cos(theta))


@njit(inline="always")
def _eom(x, delta, P, fm, out):
    """Twelve state derivatives into ``out[0:12]`` (``fm`` is a 6-element scratch buffer).

    Returns ``(va, alpha, beta)``.
    """
    return _eom_rho(x, delta, P, P[P_RHO] * _density_ratio(-x[X_PD]), fm, out)


N_HOLD = 5  # length of the step-start expansion vector (_step_expansion)


@njit(inline="always")
def _step_expansion(x, P, hold):
    """Cubic Taylor expansion of the ISA density about the step-start altitude, into ``hold``.

    ``hold = (h0, rho(h0), c1, c2, c3)`` with ``h0 = -x[down]`` and
    ``rho(h) = rho(h0) (1 + c1 d + c2 d^2 + c3 d^3)``, ``d = h - h0``. For
    ``sigma = (1 - K h)^n`` the relative truncation error is
    ``C(n, 4) (K d / (1 - K h0))^4`` ~ 1e-18 (d / 1 m)^4, so over one integration step (an
    aircraft climbs or sinks well under a metre in 0.05 s) it is the exact density to machine
    precision, for one power per step instead of one per derivative evaluation. Constant above
    the tropopause.
    """
    h0 = -x[X_PD]
    hold[0] = h0
    hold[1] = P[P_RHO] * _density_ratio(h0)
    if h0 > _H_TROPOPAUSE:
        hold[2] = 0.0
        hold[3] = 0.0
        hold[4] = 0.0
    else:
        e = _K_H / (1.0 - _K_H * h0)
        n = _EXPONENT
        hold[2] = -n * e
        hold[3] = 0.5 * n * (n - 1.0) * e * e
        hold[4] = -n * (n - 1.0) * (n - 2.0) / 6.0 * e * e * e


@njit(inline="always")
def _density_at(h, hold):
    """Density [kg/m^3] at ``h`` [m] from :func:`_step_expansion`'s ``hold``."""
    d = h - hold[0]
    return hold[1] * (1.0 + d * (hold[2] + d * (hold[3] + d * hold[4])))


@njit(inline="always")
def _eom_held(x, delta, P, hold, fm, out):
    """:func:`_eom` with the density from :func:`_step_expansion` (simulator stages)."""
    return _eom_rho(x, delta, P, _density_at(-x[X_PD], hold), fm, out)


@njit(inline="always")
def _eom_rho(x, delta, P, rho, fm, out):
    """:func:`_eom` with the air density ``rho`` [kg/m^3] given."""
    phi = x[X_PHI]
    theta = x[X_THETA]
    psi = x[X_PSI]
    return _eom_trig(x, delta, P, rho, math.sin(phi), math.cos(phi), math.sin(theta),
                     math.cos(theta), math.sin(psi), math.cos(psi), fm, out)


@njit(inline="always")
def _eom_trig(x, delta, P, rho, sphi, cphi, sth, cth, spsi, cpsi, fm, out):
    """:func:`_eom` given the density and the sines/cosines of the Euler angles."""
    va, alpha, beta = _fm_core_rho(x, delta, P, rho, fm, sphi, cphi, sth, cth)
    _rigid_body(x, P, sphi, cphi, sth, cth, spsi, cpsi, fm, out)
    return va, alpha, beta


@njit(inline="always")
def _eom_held_wind(x, delta, P, hold, wind, fm, out):
    """:func:`_eom_held` in wind (:mod:`planning.flight.wind`): forces from the relative wind.

    ``u, v, w`` of ``x`` are the velocity over the ground in body axes; the forces and
    ``(va, alpha, beta)`` use ``(u, v, w)`` minus the body-frame wind (mean wind rotated by
    this stage's attitude, plus the step's gust). The simulator calls it only in wind; still
    air runs :func:`_eom_held`, today's model (``docs/decisions.md``, Wind).
    """
    phi = x[X_PHI]
    theta = x[X_THETA]
    psi = x[X_PSI]
    sphi = math.sin(phi)
    cphi = math.cos(phi)
    sth = math.sin(theta)
    cth = math.cos(theta)
    spsi = math.sin(psi)
    cpsi = math.cos(psi)
    rho = _density_at(-x[X_PD], hold)
    uw, vw, ww = _body_wind(wind, sphi, cphi, sth, cth, spsi, cpsi)
    va, alpha, beta = _fm_air(x[X_U] - uw, x[X_V] - vw, x[X_W] - ww, x, delta, P, rho, fm,
                              sphi, cphi, sth, cth)
    _rigid_body(x, P, sphi, cphi, sth, cth, spsi, cpsi, fm, out)
    return va, alpha, beta


@njit(inline="always")
def _relative_velocity(x, wind):
    """Body-frame velocity relative to the air in the wind vector ``wind``, ``(u_r, v_r, w_r)``."""
    phi = x[X_PHI]
    theta = x[X_THETA]
    psi = x[X_PSI]
    uw, vw, ww = _body_wind(wind, math.sin(phi), math.cos(phi), math.sin(theta),
                            math.cos(theta), math.sin(psi), math.cos(psi))
    return x[X_U] - uw, x[X_V] - vw, x[X_W] - ww


@njit(inline="always")
def _rigid_body(x, P, sphi, cphi, sth, cth, spsi, cpsi, fm, out):
    """Navigation, force, kinematic and moment equations given the forces ``fm``."""
    u = x[X_U]
    v = x[X_V]
    w = x[X_W]
    p = x[X_P]
    q = x[X_Q]
    r = x[X_R]
    inv_m = 1.0 / P[P_MASS]

    # Navigation equations: body velocity rotated to NED.
    out[X_PN] = (cth * cpsi * u + (sphi * sth * cpsi - cphi * spsi) * v
                 + (cphi * sth * cpsi + sphi * spsi) * w)
    out[X_PE] = (cth * spsi * u + (sphi * sth * spsi + cphi * cpsi) * v
                 + (cphi * sth * spsi - sphi * cpsi) * w)
    out[X_PD] = -sth * u + sphi * cth * v + cphi * cth * w
    # Force equations in the body frame.
    out[X_U] = r * v - q * w + fm[0] * inv_m
    out[X_V] = p * w - r * u + fm[1] * inv_m
    out[X_W] = q * u - p * v + fm[2] * inv_m
    # Kinematic equations for the Euler angles.
    inv_cth = 1.0 / cth
    qs_rc = q * sphi + r * cphi
    out[X_PHI] = p + qs_rc * sth * inv_cth
    out[X_THETA] = q * cphi - r * sphi
    out[X_PSI] = qs_rc * inv_cth
    # Moment equations (Gamma constants, plane of symmetry).
    ml = fm[3]
    mn = fm[5]
    out[X_P] = P[P_GAM1] * p * q - P[P_GAM2] * q * r + P[P_GAM3] * ml + P[P_GAM4] * mn
    out[X_Q] = P[P_GAM5] * p * r - P[P_GAM6] * (p * p - r * r) + fm[4] / P[P_JY]
    out[X_R] = P[P_GAM7] * p * q - P[P_GAM1] * q * r + P[P_GAM4] * ml + P[P_GAM8] * mn


@njit(error_model="numpy")
def _eom_call(x, delta, P, fm, out):
    """:func:`_eom` behind a real call (not inlined), for kernels that call it often."""
    return _eom(x, delta, P, fm, out)


@njit(inline="always")
def _clip(v, lo, hi):
    """Clamp ``v`` to [lo, hi]."""
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


@njit(inline="always")
def _saturate(delta, P, out):
    """Saturate the four inputs to the aircraft's limits into ``out``."""
    out[I_DT] = _clip(delta[I_DT], P[P_THR_MIN], P[P_THR_MAX])
    out[I_DE] = _clip(delta[I_DE], -P[P_DE_MAX], P[P_DE_MAX])
    out[I_DA] = _clip(delta[I_DA], -P[P_DA_MAX], P[P_DA_MAX])
    out[I_DR] = _clip(delta[I_DR], -P[P_DR_MAX], P[P_DR_MAX])


# ---------------------------------------------------------------------------------------------
# Public, typed Python wrappers.
# ---------------------------------------------------------------------------------------------
def _as_p(params: AircraftParams | np.ndarray) -> np.ndarray:
    if isinstance(params, AircraftParams):
        return params.to_array()
    return np.asarray(params, dtype=np.float64)


def saturate_inputs(delta: np.ndarray, params: AircraftParams | np.ndarray) -> np.ndarray:
    """Clamp (throttle, elevator, aileron, rudder) to the aircraft's limits.

    Parameters
    ----------
    delta : ndarray of shape (4,)
        Inputs in the ``INPUT_NAMES`` order (throttle 0..1, surfaces in rad).
    params : AircraftParams or ndarray
        Aircraft, or its flat vector from :meth:`AircraftParams.to_array`.

    Returns
    -------
    ndarray of shape (4,)
    """
    out = np.empty(N_INPUT)
    python_twin(_saturate)(np.asarray(delta, dtype=np.float64), _as_p(params), out)
    return out


def derivatives(
    x: np.ndarray,
    delta: np.ndarray,
    params: AircraftParams | np.ndarray,
    *,
    saturate: bool = True,
) -> np.ndarray:
    """Time derivative of the twelve-state model (plain Python; the numba kernels share it).

    Parameters
    ----------
    x : ndarray of shape (12,)
        State in the ``STATE_NAMES`` order (SI, NED).
    delta : ndarray of shape (4,)
        Inputs in the ``INPUT_NAMES`` order.
    params : AircraftParams or ndarray
        Aircraft, or its flat parameter vector.
    saturate : bool, optional
        Clamp the inputs to the aircraft's limits first (default True).

    Returns
    -------
    ndarray of shape (12,)
        dx/dt.
    """
    P = _as_p(params)
    d = np.asarray(delta, dtype=np.float64)
    if saturate:
        ds = np.empty(N_INPUT)
        python_twin(_saturate)(d, P, ds)
        d = ds
    fm = np.empty(6)
    out = np.empty(N_STATE)
    python_twin(_eom)(np.asarray(x, dtype=np.float64), d, P, fm, out)
    return out


def forces_moments(
    x: np.ndarray, delta: np.ndarray, params: AircraftParams | np.ndarray
) -> np.ndarray:
    """Body-frame forces and moments (fx, fy, fz [N], l, m, n [N m]) for state and inputs.

    Parameters
    ----------
    x : ndarray of shape (12,)
        State.
    delta : ndarray of shape (4,)
        Inputs, used unsaturated.
    params : AircraftParams or ndarray
        Aircraft.

    Returns
    -------
    ndarray of shape (6,)
    """
    fm = np.empty(6)
    python_twin(_forces_moments)(np.asarray(x, dtype=np.float64),
                                 np.asarray(delta, dtype=np.float64), _as_p(params), fm)
    return fm


def air_data(x: np.ndarray) -> tuple[float, float, float]:
    """Airspeed [m/s], angle of attack and sideslip [rad] of a state (no wind).

    Parameters
    ----------
    x : ndarray of shape (12,)
        State.

    Returns
    -------
    tuple of float
        ``(va, alpha, beta)``.
    """
    u, v, w = float(x[X_U]), float(x[X_V]), float(x[X_W])
    va = math.sqrt(u * u + v * v + w * w)
    return va, math.atan2(w, u), math.asin(max(-1.0, min(1.0, v / max(va, _VA_FLOOR))))


def propeller(
    airspeed_mps: float, throttle: float, params: AircraftParams | np.ndarray,
    altitude_m: float = 0.0,
) -> tuple[float, float, float]:
    """Propeller thrust [N], torque [N m] and speed [rad/s] at an operating point.

    Parameters
    ----------
    airspeed_mps : float
        Airspeed.
    throttle : float
        Throttle in [0, 1] (not clamped here).
    params : AircraftParams or ndarray
        Aircraft.
    altitude_m : float, optional
        Altitude for the ISA density (default sea level).

    Returns
    -------
    tuple of float
        ``(thrust, torque, omega)``.
    """
    P = _as_p(params)
    rho = P[P_RHO] * python_twin(_density_ratio)(float(altitude_m))
    t, q, om = python_twin(_propeller)(float(airspeed_mps), float(throttle), float(rho), P)
    return float(t), float(q), float(om)
