"""Closed-loop flight simulation: numba fixed-step kernel and a solve_ivp reference.

The aircraft (:mod:`planning.flight.dynamics`) under its gain-scheduled LQR autopilot
(:mod:`planning.flight.autopilot`) is flown along piecewise-constant commands (zero-order hold):
heading every 1 s (paper §5.1), airspeed and altitude every 5 s (§5.2).

The autopilot is digital (sampled-data) and runs at the integration rate
``steps_per_second`` (default :data:`DEFAULT_STEPS_PER_SECOND` = 20 Hz): at the start of every
step the control law is evaluated once (gain interpolation, control law, saturation,
anti-windup decision, reference-filter rates), and the four inputs and the five
controller-state rates are held over the step while a fixed-step Runge-Kutta method
integrates the aircraft. By default Ralston's three-stage third-order scheme
(``method="rk3"``); classical RK4 and the five-stage low-storage RK4 of Carpenter & Kennedy
(1994) are options. ``dt = 1 / steps_per_second`` divides the command grid, so command
discontinuities fall on step boundaries. The rate and scheme were chosen by measurement: a
10 Hz autopilot is unstable at the top of the envelope (the one-step map of the sampled-data
roll loop has an eigenvalue of modulus 1.24), 20 Hz is stable everywhere, and rk3 at 0.05 s
stays within ~0.01 ft of ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-9) on the same
sampled-data loop over a 600 s manoeuvring flight (see ``docs/decisions.md``, Flight model).

Units: SI inside, feet at this boundary (inputs converted once on entry, samples written in
feet by the kernel). Ground frame East-North-Up; heading clockwise from North.

The kernel evaluates the same held-input derivative and control law
(``@njit(inline="always")`` functions) that the Python reference (:func:`simulate_reference`)
runs as plain Python through :func:`planning.flight.dynamics.python_twin`.
:func:`simulate_reference_continuous` is a speed reference only: one ``solve_ivp`` call over
the whole mission with the control law inside the derivative (a continuous-time loop, not the
20 Hz sampled-data loop of the kernel).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from planning.flight.aircraft import P_ETA, P_G, P_MASS
from planning.flight.autopilot import (
    A_DVA,
    A_ENV_HI,
    A_ENV_LO,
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
    _closed_loop_rhs,
    _closed_loop_rhs_call,
    _control_call,
    _control_step,
    _control_step_call,
    _control_step_wind,
    _control_step_wind_call,
    _held_rhs,
    _held_rhs_call,
    _held_rhs_wind,
    _held_rhs_wind_call,
    _scheduled,
)
from planning.flight.commands import COMMAND_PERIOD_S
from planning.flight.dryden import _dryden_coefficients, _dryden_step, _stationary_start
from planning.flight.dynamics import (
    I_DA,
    I_DE,
    I_DR,
    I_DT,
    N_HOLD,
    N_INPUT,
    X_P,
    X_PD,
    X_PE,
    X_PHI,
    X_PN,
    X_PSI,
    X_Q,
    X_R,
    X_THETA,
    X_U,
    X_V,
    X_W,
    _relative_velocity,
    _step_expansion,
    python_twin,
)
from planning.flight.trim import N_TRIM, _trim_newton, _trim_state
from planning.flight.wind import (
    N_NOISE,
    W_LEVEL,
    W_ON,
    Wind,
    _body_wind,
    _ground_wind,
    _heading_for_course,
)
from planning.world.terrain import bilinear_height

__all__ = [
    "COLUMNS",
    "DEFAULT_STEPS_PER_SECOND",
    "METHODS",
    "STATUS_DIVERGED",
    "STATUS_OK",
    "Trajectory",
    "initial_state",
    "manoeuvre_commands",
    "simulate",
    "simulate_into",
    "simulate_reference",
    "simulate_reference_continuous",
    "state_after",
]

M_PER_FT = 0.3048
FT_PER_M = 1.0 / M_PER_FT
J_TO_FTLBF = 0.7375621492772654
DEFAULT_STEPS_PER_SECOND = 20  # dt = 0.05 s, also the autopilot's rate; see module docstring
DEFAULT_METHOD = "rk3"

STATUS_OK = 0
STATUS_DIVERGED = 1

COLUMNS = (
    "t_s", "east_ft", "north_ft", "alt_ft", "airspeed_fps", "heading_rad",
    "roll_rad", "pitch_rad", "yaw_rad", "u_fps", "v_fps", "w_fps",
    "p_rad_s", "q_rad_s", "r_rad_s", "alpha_rad", "beta_rad",
    "throttle", "elevator", "aileron", "rudder",
    "heading_cmd_rad", "airspeed_cmd_fps", "alt_cmd_ft", "energy_ft_lbf",
    "alt_ref_ft", "airspeed_ref_fps",
    "wind_east_fps", "wind_north_fps", "ground_speed_fps", "air_course_rad",
)
N_COL = len(COLUMNS)
_COL = {c: i for i, c in enumerate(COLUMNS)}

_TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------------------------------
# Kernels (private; the public wrappers below validate and convert units).
# ---------------------------------------------------------------------------------------------
@njit(error_model="numpy")
def _write_sample(row, t, x, dx, delta, va, alpha, beta, chi_c, v_c, h_c, energy_j, P, wind,
                  windy):
    """Fill one output row (feet, radians) from the state, its derivative and the inputs.

    ``heading_rad`` is the course over the ground; ``air_course_rad`` the direction of the
    velocity through the air (yaw plus sideslip; the camera's footprint follows it), which is
    the course in still air; ``wind_*`` the wind at the aircraft (mean plus gust; ``wind`` is
    read only when ``windy``).
    """
    row[0] = t
    row[1] = x[X_PE] * FT_PER_M
    row[2] = x[X_PN] * FT_PER_M
    row[3] = -x[X_PD] * FT_PER_M
    row[4] = va * FT_PER_M
    chi = math.atan2(dx[X_PE], dx[X_PN])  # course over ground, clockwise from North
    if chi < 0.0:
        chi += _TWO_PI
    row[5] = chi
    row[6] = x[X_PHI]
    row[7] = x[X_THETA]
    row[8] = x[X_PSI] - _TWO_PI * math.floor(x[X_PSI] / _TWO_PI)
    row[9] = x[X_U] * FT_PER_M
    row[10] = x[X_V] * FT_PER_M
    row[11] = x[X_W] * FT_PER_M
    row[12] = x[X_P]
    row[13] = x[X_Q]
    row[14] = x[X_R]
    row[15] = alpha
    row[16] = beta
    row[17] = delta[I_DT]
    row[18] = delta[I_DE]
    row[19] = delta[I_DA]
    row[20] = delta[I_DR]
    row[21] = chi_c
    row[22] = v_c * FT_PER_M
    row[23] = h_c * FT_PER_M
    row[24] = energy_j * J_TO_FTLBF / P[P_ETA]
    row[25] = x[R_H] * FT_PER_M
    row[26] = x[R_V] * FT_PER_M
    row[29] = math.sqrt(dx[X_PN] * dx[X_PN] + dx[X_PE] * dx[X_PE]) * FT_PER_M
    if windy:
        wn, we = _ground_wind(wind, x[X_PHI], x[X_THETA], x[X_PSI])
        row[27] = we * FT_PER_M
        row[28] = wn * FT_PER_M
        air = math.atan2(dx[X_PE] - we, dx[X_PN] - wn)
        if air < 0.0:
            air += _TWO_PI
        row[30] = air
    else:
        row[27] = 0.0
        row[28] = 0.0
        row[30] = chi


# Carpenter & Kennedy (1994), "Fourth-order 2N-storage Runge-Kutta schemes", NASA TM-109112,
# solution 3: five stages, fourth order, real-axis stability to about -4.66 (classical RK4:
# -2.79). The extra stage buys a step twice as long on this stiff-ish closed loop (roll
# subsidence up to ~30 1/s at the top of the envelope).
_LSRK_A = np.array([
    0.0,
    -567301805773.0 / 1357537059087.0,
    -2404267990393.0 / 2016746695238.0,
    -3550918686646.0 / 2091501179385.0,
    -1275806237668.0 / 842570457699.0,
])
_LSRK_B = np.array([
    1432997174477.0 / 9575080441755.0,
    5161836677717.0 / 13612068292357.0,
    1720146321549.0 / 2090206949498.0,
    3134564353537.0 / 4481467310338.0,
    2277821191437.0 / 14882151754819.0,
])
# Explicit RK schemes whose Butcher matrix is a sub-diagonal (stage s+1 evaluates at
# x + C[s+1] dt k_s): classical RK4 (weights 1/6, 1/3, 1/3, 1/6) and Ralston's third-order
# method (1975; minimum error bound among 3-stage third-order schemes; weights 2/9, 1/3, 4/9).
_RK4_B = np.array([1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0])
_RK4_C = np.array([0.0, 0.5, 0.5, 1.0])
_RK3_B = np.array([2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0])
_RK3_C = np.array([0.0, 0.5, 0.75, 0.0])
METHODS = ("lsrk45", "rk4", "rk3")


@njit(inline="always")
def _rk_stages(x, xt, kk, dy, acc, dt, method, P, delta, zdot, hold, wind, windy, fm):
    """Advance ``x`` by one step of ``dt`` with the autopilot outputs held.

    On entry ``kk`` holds the derivative at ``x`` (stage 0, already evaluated by the caller for
    the bookkeeping); the remaining stages evaluate :func:`_held_rhs` with the same ``delta``,
    ``zdot`` and gust (the mean wind is rotated into the body frame at every stage; ``windy``
    False: still air, :func:`_held_rhs` as before wind existed).
    ``method`` 0 = Carpenter-Kennedy 5-stage low-storage RK4, 1 = classical RK4, 2 = Ralston's
    RK3.
    """
    nx = x.shape[0]
    n_stage = 5 if method == 0 else (4 if method == 1 else 3)
    for st in range(n_stage):
        if st > 0:
            # One call site for the (inlined) derivative keeps the kernel small. (No array
            # variables are re-bound inside the loop: that would cost NRT reference-count
            # updates at every stage.)
            if method == 0:
                for i in range(nx):
                    xt[i] = x[i]
            if windy:  # a constant where the simulator inlines this: one branch compiled
                _held_rhs_wind(xt, delta, zdot, hold, P, wind, fm, kk)
            else:
                _held_rhs(xt, delta, zdot, hold, P, fm, kk)
        if method == 0:
            # 2N-storage update: dy = A_s dy + dt f; x += B_s dy.
            a_s = _LSRK_A[st]
            b_s = _LSRK_B[st]
            if st == 0:
                for i in range(nx):
                    dy[i] = dt * kk[i]
                    x[i] += b_s * dy[i]
            else:
                for i in range(nx):
                    dy[i] = a_s * dy[i] + dt * kk[i]
                    x[i] += b_s * dy[i]
        else:
            # Classical RK4 or Ralston RK3, written stage by stage.
            w_s = _RK4_B[st] if method == 1 else _RK3_B[st]
            if st == 0:
                for i in range(nx):
                    acc[i] = w_s * kk[i]
            else:
                for i in range(nx):
                    acc[i] += w_s * kk[i]
            if st < n_stage - 1:
                c_n = (_RK4_C[st + 1] if method == 1 else _RK3_C[st + 1]) * dt
                for i in range(nx):
                    xt[i] = x[i] + c_n * kk[i]
            else:
                for i in range(nx):
                    x[i] += dt * acc[i]


@njit(inline="always")
def _gust_second(x, wind, heights, cell_ft, dt):
    """Start of a second in gusts: Dryden coefficients for the current airspeed and height.

    Returns ``(va, agl_ft)``: the airspeed [m/s] through the air and the height above the
    terrain (``heights`` on cells of ``cell_ft``; a flat datum where the caller has none).
    """
    ur, vr, wr = _relative_velocity(x, wind)
    va = math.sqrt(ur * ur + vr * vr + wr * wr)
    agl = (-x[X_PD] - bilinear_height(heights, cell_ft, x[X_PE] * FT_PER_M,
                                      x[X_PN] * FT_PER_M) * M_PER_FT) * FT_PER_M
    _dryden_coefficients(va, agl, dt, wind)
    return va, agl


@njit(inline="always")
def _second_body(x, chi_c, v_c, h_c, P, A, S, wind, windy, noise, heights, cell_ft, n_sub,
                 sample_every, method, out, clock, work):
    """One second of the sampled-data closed loop under held commands, in place.

    The loop body of :func:`_run`, shared with the route follower of
    :mod:`planning.flight.guidance` so that a guided flight and the replay of its commands
    take the same steps. ``chi_c`` is the course command: the lateral loop holds the heading
    that makes it good in the mean wind (:func:`planning.flight.wind._heading_for_course`,
    ``chi_c`` itself in still air). ``wind`` is the wind vector (updated in place: the Dryden
    filters advance one step per step on ``noise[step]``, :mod:`planning.flight.dryden`);
    ``heights``/``cell_ft`` the terrain the turbulence's height above ground is taken over.
    ``windy`` must be a constant at the call site (:func:`_second_still`,
    :func:`_second_wind`, the compiled units every flight kernel calls): False compiles to the
    still-air step of before wind existed (the wind code is folded away), True to the step in
    wind.
    ``clock`` is ``[row, step, countdown, energy, e_prev]`` (float64, updated in place);
    ``work`` the scratch arrays ``(xt, kk, acc, dy, delta, zdot, hold, fm)``. Returns True
    when the flight left the envelope (the sample before is written).
    """
    xt, kk, acc, dy, delta, zdot, hold, fm = work
    dt = 1.0 / n_sub
    mass = P[P_MASS]
    g = P[P_G]
    v_lo = 0.5 * A[A_ENV_LO]
    v_hi = 1.5 * A[A_ENV_HI]
    row = int(clock[0])
    step = int(clock[1])
    countdown = int(clock[2])
    energy = clock[3]
    e_prev = clock[4]
    diverged = False
    psi_c = chi_c
    gusty = False
    va_g = 0.0
    agl_g = 0.0
    if windy:
        psi_c = _heading_for_course(chi_c, x[R_V], wind)
        gusty = wind[W_LEVEL] > 0.0
        if gusty:
            va_g, agl_g = _gust_second(x, wind, heights, cell_ft, dt)
    for _s in range(n_sub):
        # The digital autopilot: once per step, outputs held until the next step.
        if windy:
            if gusty:  # the gust of this step, held over it
                if step == 0:
                    _stationary_start(wind, noise, va_g, agl_g)
                else:
                    _dryden_step(wind, noise, step)
            _control_step_wind(x, psi_c, v_c, h_c, P, A, S, wind, delta, zdot)
            _step_expansion(x, P, hold)
            va, alpha, beta = _held_rhs_wind(x, delta, zdot, hold, P, wind, fm, kk)
        else:
            _control_step(x, psi_c, v_c, h_c, P, A, S, delta, zdot)
            _step_expansion(x, P, hold)
            va, alpha, beta = _held_rhs(x, delta, zdot, hold, P, fm, kk)
        # Step start: energy bookkeeping, sample, divergence check.
        e_now = mass * (g * (-x[X_PD]) + 0.5 * va * va)
        if step > 0 and e_now > e_prev:
            energy += e_now - e_prev
        e_prev = e_now
        if countdown == 0:
            _write_sample(out[row], step * dt, x, kk, delta, va, alpha, beta,
                          chi_c, v_c, h_c, energy, P, wind, windy)
            row += 1
            countdown = sample_every
        countdown -= 1
        if ((not (va > v_lo and va < v_hi)) or abs(x[X_PHI]) > 1.5
                or abs(x[X_THETA]) > 1.4):
            diverged = True
            break
        _rk_stages(x, xt, kk, dy, acc, dt, method, P, delta, zdot, hold, wind, windy, fm)
        step += 1
    clock[0] = row
    clock[1] = step
    clock[2] = countdown
    clock[3] = energy
    clock[4] = e_prev
    return diverged


@njit(inline="always")
def _finish_body(x, chi_c, v_c, h_c, P, A, S, wind, windy, noise, n_sub, sample_every, out,
                 clock, work):
    """The last sample after the final step; ``(rows_written, status)`` of the flight.

    ``windy`` a constant at the call site, as for :func:`_second_body`.
    """
    _xt, kk, _acc, _dy, delta, zdot, hold, fm = work
    dt = 1.0 / n_sub
    row = int(clock[0])
    step = int(clock[1])
    energy = clock[3]
    e_prev = clock[4]
    if windy:
        psi_c = _heading_for_course(chi_c, x[R_V], wind)
        if wind[W_LEVEL] > 0.0 and step > 0:
            _dryden_step(wind, noise, step)
        _control_step_wind(x, psi_c, v_c, h_c, P, A, S, wind, delta, zdot)
        _step_expansion(x, P, hold)
        va, alpha, beta = _held_rhs_wind(x, delta, zdot, hold, P, wind, fm, kk)
    else:
        _control_step_call(x, chi_c, v_c, h_c, P, A, S, delta, zdot)
        _step_expansion(x, P, hold)
        va, alpha, beta = _held_rhs_call(x, delta, zdot, hold, P, fm, kk)
    e_now = P[P_MASS] * (P[P_G] * (-x[X_PD]) + 0.5 * va * va)
    if step > 0 and e_now > e_prev:
        energy += e_now - e_prev
    status = 0
    if not (va > 0.5 * A[A_ENV_LO] and va < 1.5 * A[A_ENV_HI]):
        status = 1
    if step % sample_every == 0 and row < out.shape[0]:
        _write_sample(out[row], step * dt, x, kk, delta, va, alpha, beta,
                      chi_c, v_c, h_c, energy, P, wind, windy)
        row += 1
    return row, status


# The compiled units of a flight. Every flight kernel (the replay of a genome, the state after
# a second, the route follower; each in still air and in wind) calls these instead of inlining
# the step body, so numba types and lowers the 6-DOF step twice (still air, wind), not once per
# kernel: on a cold cache that is most of the compile time. One call per second of flight; the
# floating-point operations are those of the inlined body (tables bit for bit).
@njit(cache=True, error_model="numpy")
def _second_still(x, chi_c, v_c, h_c, P, A, S, wind, noise, heights, cell_ft, n_sub,
                  sample_every, method, out, clock, work):
    """:func:`_second_body` in still air."""
    return _second_body(x, chi_c, v_c, h_c, P, A, S, wind, False, noise, heights, cell_ft,
                        n_sub, sample_every, method, out, clock, work)


@njit(cache=True, error_model="numpy")
def _second_wind(x, chi_c, v_c, h_c, P, A, S, wind, noise, heights, cell_ft, n_sub,
                 sample_every, method, out, clock, work):
    """:func:`_second_body` in wind (compiled on first use)."""
    return _second_body(x, chi_c, v_c, h_c, P, A, S, wind, True, noise, heights, cell_ft,
                        n_sub, sample_every, method, out, clock, work)


@njit(inline="always")
def _fly_second(x, chi_c, v_c, h_c, P, A, S, wind, windy, noise, heights, cell_ft, n_sub,
                sample_every, method, out, clock, work):
    """One second of flight (:func:`_second_body`): the still-air or the wind unit.

    ``windy`` a constant at the call site: the other branch is pruned, so a still-air kernel
    never compiles the wind unit. The scalars are passed as float64/int64 whatever the caller
    holds (the route follower's float32 heading gene, :func:`_after`'s literal sample period),
    so that every kernel calls one compiled signature of each unit (a float32 ``chi_c`` enters
    the body's arithmetic only against float64 values: the same results).
    """
    chi_c = np.float64(chi_c)
    sample_every = int(sample_every)
    if windy:
        return _second_wind(x, chi_c, v_c, h_c, P, A, S, wind, noise, heights, cell_ft, n_sub,
                            sample_every, method, out, clock, work)
    return _second_still(x, chi_c, v_c, h_c, P, A, S, wind, noise, heights, cell_ft, n_sub,
                         sample_every, method, out, clock, work)


@njit(cache=True, error_model="numpy")
def _finish_still(x, chi_c, v_c, h_c, P, A, S, wind, noise, n_sub, sample_every, out, clock,
                  work):
    """:func:`_finish_body` in still air."""
    return _finish_body(x, chi_c, v_c, h_c, P, A, S, wind, False, noise, n_sub, sample_every,
                        out, clock, work)


@njit(cache=True, error_model="numpy")
def _finish_wind(x, chi_c, v_c, h_c, P, A, S, wind, noise, n_sub, sample_every, out, clock,
                 work):
    """:func:`_finish_body` in wind."""
    return _finish_body(x, chi_c, v_c, h_c, P, A, S, wind, True, noise, n_sub, sample_every,
                        out, clock, work)


@njit(inline="always")
def _finish(x, chi_c, v_c, h_c, P, A, S, wind, windy, noise, n_sub, sample_every, out, clock,
            work):
    """The flight's last sample (:func:`_finish_body`); ``windy`` as for :func:`_fly_second`."""
    chi_c = np.float64(chi_c)
    sample_every = int(sample_every)
    if windy:
        return _finish_wind(x, chi_c, v_c, h_c, P, A, S, wind, noise, n_sub, sample_every, out,
                            clock, work)
    return _finish_still(x, chi_c, v_c, h_c, P, A, S, wind, noise, n_sub, sample_every, out,
                         clock, work)


@njit(inline="always")
def _workspace(nx):
    """Scratch arrays of :func:`_fly_second` and a fresh clock."""
    work = (np.empty(nx), np.empty(nx), np.empty(nx), np.empty(nx), np.empty(N_INPUT),
            np.empty(5), np.empty(N_HOLD), np.empty(6))
    return work, np.zeros(5)


@njit(inline="always")
def _fly(x0, chi_cmd, v_cmd, h_cmd, P, A, S, wind0, windy, noise, heights, cell_ft, n_sub,
         sample_every, method, out):
    """The body of :func:`_run` and :func:`_run_wind` (``windy`` the constant of each)."""
    x = x0.copy()
    wind = wind0.copy()
    work, clock = _workspace(x0.shape[0])
    chi_c = chi_cmd[0]
    v_c = v_cmd[0]
    h_c = h_cmd[0]
    for k in range(chi_cmd.shape[0]):
        chi_c = chi_cmd[k]
        v_c = v_cmd[k // COMMAND_PERIOD_S]
        h_c = h_cmd[k // COMMAND_PERIOD_S]
        if _fly_second(x, chi_c, v_c, h_c, P, A, S, wind, windy, noise, heights, cell_ft,
                       n_sub, sample_every, method, out, clock, work):
            return int(clock[0]), 1
    return _finish(x, chi_c, v_c, h_c, P, A, S, wind, windy, noise, n_sub, sample_every, out,
                   clock, work)


@njit(cache=True, error_model="numpy")
def _run(x0, chi_cmd, v_cmd, h_cmd, P, A, S, wind0, noise, heights, cell_ft, n_sub,
         sample_every, method, out):
    """Fly the sampled-data closed loop at a fixed step in still air; fill ``out``.

    Returns ``(rows, status)``. ``chi_cmd`` has one heading per second [rad],
    ``v_cmd``/``h_cmd`` one value per 5 s [m/s, m]; ``n_sub`` steps per second, which is
    also the autopilot's rate: at the start of every step the control law is evaluated once
    (gain interpolation, saturation, anti-windup) and its four outputs and three integrator
    rates are held over the step while the Runge-Kutta stages integrate the aircraft and the
    reference filters. ``method`` indexes :data:`METHODS`: 0 = 5-stage fourth-order
    low-storage RK (Carpenter-Kennedy), 1 = classical RK4, 2 = Ralston's 3-stage third-order
    RK (the default). A sample every ``sample_every`` steps, the first at t = 0 and the last
    at the end (unless the flight diverges first). Energy (SPEC 3.4) is the sum of positive
    increments of m g h + m Va^2 / 2 between steps (``Va`` through the air).

    This kernel is the still-air flight of before wind existed: ``wind0`` (the wind vector,
    all zero), ``noise``, ``heights`` and ``cell_ft`` are not read. :func:`_run_wind` is the
    same flight in wind.
    """
    return _fly(x0, chi_cmd, v_cmd, h_cmd, P, A, S, wind0, False, noise, heights, cell_ft,
                n_sub, sample_every, method, out)


@njit(cache=True, error_model="numpy")
def _run_wind(x0, chi_cmd, v_cmd, h_cmd, P, A, S, wind0, noise, heights, cell_ft, n_sub,
              sample_every, method, out):
    """:func:`_run` in wind; compiled on first use only.

    ``wind0`` is the wind vector (:mod:`planning.flight.wind`, copied), ``noise`` the gusts'
    white noise (``N * n_sub + 1`` rows of :data:`~planning.flight.wind.N_NOISE`; any shape
    without gusts), ``heights`` and ``cell_ft`` the terrain for the gusts' height above
    ground.
    """
    return _fly(x0, chi_cmd, v_cmd, h_cmd, P, A, S, wind0, True, noise, heights, cell_ft,
                n_sub, sample_every, method, out)


def _kernel(wind: np.ndarray):
    """The flight kernel for a wind vector: :func:`_run` in still air, else :func:`_run_wind`."""
    return _run_wind if wind[W_ON] != 0.0 else _run


@njit(inline="always")
def _after(x0, chi_cmd, v_cmd, h_cmd, P, A, S, wind0, windy, noise, heights, cell_ft, n_sub,
           method, n_sec):
    """The closed-loop state after the first ``n_sec`` seconds of :func:`_fly`'s flight.

    The same steps (one :func:`_fly_second` per second); no samples kept. Returns
    ``(state, status)``.
    """
    x = x0.copy()
    wind = wind0.copy()
    work, clock = _workspace(x0.shape[0])
    out = np.empty((1, N_COL))
    clock[2] = 0.0
    big = 1 << 62
    for k in range(n_sec):
        clock[0] = 0.0  # the one sample row is overwritten, never grown
        b = k // COMMAND_PERIOD_S
        if _fly_second(x, chi_cmd[k], v_cmd[b], h_cmd[b], P, A, S, wind, windy, noise,
                       heights, cell_ft, n_sub, big, method, out, clock, work):
            return x, 1
    return x, 0


@njit(cache=True, error_model="numpy")
def _state_after(x0, chi_cmd, v_cmd, h_cmd, P, A, S, wind0, noise, heights, cell_ft, n_sub,
                 method, n_sec):
    """:func:`_after` in still air (:func:`_run`'s steps)."""
    return _after(x0, chi_cmd, v_cmd, h_cmd, P, A, S, wind0, False, noise, heights, cell_ft,
                  n_sub, method, n_sec)


@njit(cache=True, error_model="numpy")
def _state_after_wind(x0, chi_cmd, v_cmd, h_cmd, P, A, S, wind0, noise, heights, cell_ft,
                      n_sub, method, n_sec):
    """:func:`_after` in wind (:func:`_run_wind`'s steps)."""
    return _after(x0, chi_cmd, v_cmd, h_cmd, P, A, S, wind0, True, noise, heights, cell_ft,
                  n_sub, method, n_sec)


@njit(cache=True, error_model="numpy")
def _step_nb(x0, chi_c, v_c, h_c, P, A, S, wind, dt, method):
    """One sampled-data step from ``x0`` (allocating), for tests (discrete closed loop)."""
    nx = x0.shape[0]
    x = x0.copy()
    xt = np.empty(nx)
    kk = np.empty(nx)
    acc = np.empty(nx)
    dy = np.empty(nx)
    delta = np.empty(N_INPUT)
    zdot = np.empty(5)
    hold = np.empty(N_HOLD)
    fm = np.empty(6)
    if wind[W_ON] != 0.0:
        _control_step_wind(x, chi_c, v_c, h_c, P, A, S, wind, delta, zdot)
        _step_expansion(x, P, hold)
        _held_rhs_wind(x, delta, zdot, hold, P, wind, fm, kk)
        _rk_stages(x, xt, kk, dy, acc, dt, method, P, delta, zdot, hold, wind, True, fm)
    else:
        _control_step(x, chi_c, v_c, h_c, P, A, S, delta, zdot)
        _step_expansion(x, P, hold)
        _held_rhs(x, delta, zdot, hold, P, fm, kk)
        _rk_stages(x, xt, kk, dy, acc, dt, method, P, delta, zdot, hold, wind, False, fm)
    return x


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


@njit(cache=True, error_model="numpy")
def _rhs_nb(x, chi_c, v_c, h_c, P, A, S):
    """Compiled closed-loop derivative (allocating), for solve_ivp with a compiled rhs."""
    out = np.empty(x.shape[0])
    delta = np.empty(N_INPUT)
    zdot = np.empty(3)
    fm = np.empty(6)
    _closed_loop_rhs_call(x, chi_c, v_c, h_c, P, A, S, delta, zdot, fm, out)
    return out


@njit(cache=True, error_model="numpy")
def _held_nb(x, delta, zdot, hold, P, wind):
    """Compiled held-input derivative (allocating), for solve_ivp with a compiled rhs."""
    out = np.empty(x.shape[0])
    fm = np.empty(6)
    if wind[W_ON] != 0.0:
        _held_rhs_wind_call(x, delta, zdot, hold, P, wind, fm, out)
    else:
        _held_rhs_call(x, delta, zdot, hold, P, fm, out)
    return out


# ---------------------------------------------------------------------------------------------
# Public API.
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Trajectory:
    """Sampled closed-loop flight.

    Attributes
    ----------
    data : ndarray of shape (n_samples, n_columns)
        Samples, row 0 at t = 0, in the units of ``columns`` (ft, ft/s, rad, ft*lbf).
    columns : tuple of str
        Column names (:data:`COLUMNS`), e.g. ``traj["east_ft"]``.
    status : int
        :data:`STATUS_OK`, or :data:`STATUS_DIVERGED` if the closed loop left the flight
        envelope (airspeed below half / above 1.5x the envelope, |roll| > 86 deg,
        |pitch| > 80 deg, or non-finite); the samples then stop early.
    dt_s : float
        Integrator step.
    """

    data: np.ndarray
    columns: tuple[str, ...] = COLUMNS
    status: int = STATUS_OK
    dt_s: float = 1.0 / DEFAULT_STEPS_PER_SECOND

    @property
    def diverged(self) -> bool:
        """True when the flight was stopped because the closed loop blew up."""
        return self.status == STATUS_DIVERGED

    @property
    def energy_ft_lbf(self) -> float:
        """Total dissipated energy (§3.4, SPEC §5) at the last sample."""
        return float(self.data[-1, _COL["energy_ft_lbf"]]) if len(self.data) else 0.0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def __len__(self) -> int:
        return self.data.shape[0]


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
        SI state for :func:`simulate_into`.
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


def _method_id(method: str) -> int:
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    return METHODS.index(method)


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


def simulate_into(
    model: ClosedLoopModel, x0: np.ndarray, heading_cmd_rad: np.ndarray,
    airspeed_cmd_mps: np.ndarray, alt_cmd_m: np.ndarray, out: np.ndarray, *,
    steps_per_second: int = DEFAULT_STEPS_PER_SECOND, sample_every: int = 1,
    method: str = DEFAULT_METHOD, wind: Wind | None = None,
    gust_noise: np.ndarray | None = None, terrain=None,
) -> tuple[int, int]:
    """Low-level entry for hot loops: no validation, SI commands, preallocated output.

    Parameters
    ----------
    model : ClosedLoopModel
        Aircraft and autopilot.
    x0 : ndarray of shape (17,)
        Initial closed-loop state from :func:`initial_state`.
    heading_cmd_rad : ndarray of shape (N,)
        Heading command per second (float64, contiguous).
    airspeed_cmd_mps, alt_cmd_m : ndarray of shape (ceil(N/5),)
        Airspeed [m/s] and altitude [m] commands per 5 s, already validated.
    out : ndarray of shape (>= N*steps_per_second/sample_every + 1, len(COLUMNS))
        Filled with samples in the :data:`COLUMNS` units.
    steps_per_second : int, optional
        Integrator steps per second.
    sample_every : int, optional
        Steps between samples.
    method : {"rk3", "rk4", "lsrk45"}, optional
        Integrator of the aircraft over each step (the autopilot's outputs held): Ralston's
        third-order three-stage scheme (default, :data:`DEFAULT_METHOD`), classical RK4, or
        the five-stage fourth-order low-storage scheme of Carpenter & Kennedy.
    wind, gust_noise, terrain : optional
        As :func:`simulate` (``x0`` must come from :func:`initial_state` in the same wind).

    Returns
    -------
    tuple of int
        ``(rows_written, status)``.
    """
    w, noise, heights, cell = flight_wind(wind, gust_noise, terrain, len(heading_cmd_rad),
                                          steps_per_second)
    n, status = _kernel(w)(x0, heading_cmd_rad, airspeed_cmd_mps, alt_cmd_m, model.p, model.ap,
                           model.schedule_flat, w, noise, heights, cell, int(steps_per_second),
                           int(sample_every), _method_id(method), out)
    return int(n), int(status)


def state_after(
    model: ClosedLoopModel, *, east_ft: float, north_ft: float, alt_ft: float,
    heading_rad: float, airspeed_fps: float, heading_cmd_rad: np.ndarray,
    airspeed_cmd_fps: np.ndarray, alt_cmd_ft: np.ndarray, t_s: int,
    steps_per_second: int = DEFAULT_STEPS_PER_SECOND, method: str = DEFAULT_METHOD,
    wind: Wind | None = None,
) -> np.ndarray:
    """The closed-loop state at second ``t_s`` of :func:`simulate`'s flight of the commands.

    Parameters
    ----------
    model, east_ft, north_ft, alt_ft, heading_rad, airspeed_fps, heading_cmd_rad,
    airspeed_cmd_fps, alt_cmd_ft, steps_per_second, method
        As :func:`simulate`.
    t_s : int
        Whole seconds flown, ``0 <= t_s <= N``.
    wind : Wind, optional
        Mean wind, as :func:`simulate` (no gusts: a gusty flight's state would need its
        turbulence's state too).

    Returns
    -------
    ndarray of shape (17,)
        The SI state (aircraft, integrators, reference filters) at ``t_s``: the same steps as
        :func:`simulate` takes, so a flight continued from it (the route follower of
        :mod:`planning.flight.guidance`) is the flight of the commands continued.

    Raises
    ------
    ValueError
        As :func:`simulate`, or if ``t_s`` is out of range, the wind has gusts, or the flight
        diverges before it.
    """
    chi, vc, hc = _check_commands(model, heading_cmd_rad, airspeed_cmd_fps, alt_cmd_ft,
                                  float(airspeed_fps), float(alt_ft))
    n = int(t_s)
    if not 0 <= n <= chi.size:
        raise ValueError(f"t_s = {t_s} is outside [0, {chi.size}]")
    _steps(model, steps_per_second, 1.0 / steps_per_second)
    if wind is not None and wind.gusty:
        raise ValueError("state_after: a mean wind only (no gusts)")
    x0 = initial_state(model, east_ft=east_ft, north_ft=north_ft, alt_ft=alt_ft,
                       heading_rad=heading_rad, airspeed_fps=airspeed_fps, wind=wind)
    w, noise, heights, cell = flight_wind(wind, None, None, chi.size, steps_per_second)
    after = _state_after_wind if w[W_ON] != 0.0 else _state_after
    x, status = after(x0, chi, vc, hc, model.p, model.ap, model.schedule_flat, w, noise,
                      heights, cell, int(steps_per_second), _method_id(method), n)
    if status:
        raise ValueError(f"the flight diverged before t = {n} s")
    return x


def simulate(
    model: ClosedLoopModel, *, east_ft: float, north_ft: float, alt_ft: float,
    heading_rad: float, airspeed_fps: float, heading_cmd_rad: np.ndarray,
    airspeed_cmd_fps: np.ndarray, alt_cmd_ft: np.ndarray, sample_dt_s: float = 0.1,
    steps_per_second: int = DEFAULT_STEPS_PER_SECOND, method: str = DEFAULT_METHOD,
    out: np.ndarray | None = None, wind: Wind | None = None,
    gust_noise: np.ndarray | None = None, terrain=None,
) -> Trajectory:
    """Fly one closed-loop mission from trimmed level flight.

    Parameters
    ----------
    model : ClosedLoopModel
        Aircraft and autopilot (:func:`planning.flight.autopilot.closed_loop_model`).
    east_ft, north_ft, alt_ft : float
        Start position (ENU, ft).
    heading_rad : float
        Initial heading, clockwise from North.
    airspeed_fps : float
        Initial (trimmed) airspeed, inside ``model.envelope_fps``.
    heading_cmd_rad : array_like of shape (N,)
        Heading command for each 1 s interval; N is the mission time in seconds.
    airspeed_cmd_fps, alt_cmd_ft : array_like of shape (ceil(N/5),)
        Airspeed and altitude commands for each 5 s interval.
    sample_dt_s : float, optional
        Output sampling interval, a multiple of the step (default 0.1 s).
    steps_per_second : int, optional
        Integrator steps per second (default :data:`DEFAULT_STEPS_PER_SECOND`).
    method : {"rk3", "rk4", "lsrk45"}, optional
        Fixed-step integrator (see :func:`simulate_into`).
    out : ndarray of shape (n_rows, len(COLUMNS)), optional
        Preallocated float64 sample buffer, reused when it has at least
        ``N / sample_dt_s + 1`` rows (C-contiguous); the returned trajectory's ``data`` is
        then a *view* of its first rows, overwritten by the next call with the same buffer
        (copy it to keep it). Default (or too small): a fresh array.
    wind : Wind, optional
        Mean wind and gust level (:mod:`planning.flight.wind`); default still air, which
        flies exactly as before wind existed. ``heading_cmd_rad`` and ``heading_rad`` are
        courses.
    gust_noise : ndarray, optional
        The gusts' white noise, ``(N * steps_per_second + 1, N_NOISE)`` standard normals
        (:meth:`Wind.noise` from the flight's own Generator); required with gusts.
    terrain : planning.world.terrain.Terrain or ScenarioArrays, optional
        Anything with ``heights_ft`` and ``cell_ft``: the gusts' height above ground is taken
        over it (default: a flat datum at 0 ft).

    Returns
    -------
    Trajectory
        ``N / sample_dt_s + 1`` samples unless the flight diverged (then fewer, and
        ``status == STATUS_DIVERGED``).

    Raises
    ------
    ValueError
        If a command or the initial condition is non-finite or outside the trimmed envelope
        (the message names the offending array, index and value), or gusts come without
        noise.
    """
    chi, vc, hc = _check_commands(model, heading_cmd_rad, airspeed_cmd_fps, alt_cmd_ft,
                                  float(airspeed_fps), float(alt_ft))
    every = _steps(model, steps_per_second, sample_dt_s)
    x0 = initial_state(model, east_ft=east_ft, north_ft=north_ft, alt_ft=alt_ft,
                       heading_rad=heading_rad, airspeed_fps=airspeed_fps, wind=wind)
    n_rows = chi.size * steps_per_second // every + 1
    if not (out is not None and out.ndim == 2 and out.shape[0] >= n_rows
            and out.shape[1] == N_COL and out.dtype == np.float64
            and out.flags.c_contiguous and out.flags.writeable):
        out = np.empty((n_rows, N_COL))
    n, status = simulate_into(model, x0, chi, vc, hc, out, steps_per_second=steps_per_second,
                              sample_every=every, method=method, wind=wind,
                              gust_noise=gust_noise, terrain=terrain)
    return Trajectory(out[:n], COLUMNS, status, 1.0 / steps_per_second)


def simulate_reference(
    model: ClosedLoopModel, *, east_ft: float, north_ft: float, alt_ft: float,
    heading_rad: float, airspeed_fps: float, heading_cmd_rad: np.ndarray,
    airspeed_cmd_fps: np.ndarray, alt_cmd_ft: np.ndarray, sample_dt_s: float = 1.0,
    method: str = "DOP853", rtol: float = 1e-9, atol: float | None = None,
    python: bool = True, steps_per_second: int = DEFAULT_STEPS_PER_SECOND,
    wind: Wind | None = None, gust_noise: np.ndarray | None = None, terrain=None,
) -> Trajectory:
    """The same sampled-data closed loop integrated by ``scipy.integrate.solve_ivp``.

    The autopilot runs at ``steps_per_second`` as in the fixed-step kernel: at the start of
    every control step the control law is evaluated once and its outputs (inputs and
    integrator rates) are held while ``solve_ivp`` integrates the aircraft and the reference
    filters over that step, one ``solve_ivp`` call per control step. The command and
    control discontinuities are thus honoured exactly as in the kernel, and only the
    integration of the plant differs. The energy column is accumulated from the samples only
    (coarser than the kernel's per-step sum). In wind the loop is the kernel's too: the same
    course-to-heading conversion once per second, the mean wind rotated into the body frame
    inside the derivative, and the gusts advanced once per control step from the same noise
    (their coefficients from this integration's own airspeed and height).

    Parameters
    ----------
    model : ClosedLoopModel
        Aircraft and autopilot.
    east_ft, north_ft, alt_ft, heading_rad, airspeed_fps : float
        Initial condition, as for :func:`simulate`.
    heading_cmd_rad, airspeed_cmd_fps, alt_cmd_ft : array_like
        Commands, as for :func:`simulate`.
    sample_dt_s : float, optional
        Sampling interval; must divide 1 s and be a multiple of the control step
        (default 1 s).
    method : str, optional
        ``solve_ivp`` method (default DOP853).
    rtol : float, optional
        Relative tolerance.
    atol : float, optional
        Absolute tolerance in SI units (default ``rtol * 1e-2``).
    python : bool, optional
        True (default): the derivative and control law run as plain Python (lists and the
        ``math`` module); False: the numba-compiled functions are called instead.
    steps_per_second : int, optional
        Autopilot rate (control steps per second), default :data:`DEFAULT_STEPS_PER_SECOND`;
        compare with a kernel flown at the same rate.
    wind, gust_noise, terrain : optional
        As :func:`simulate`.

    Returns
    -------
    Trajectory
    """
    from scipy.integrate import solve_ivp

    chi, vc, hc = _check_commands(model, heading_cmd_rad, airspeed_cmd_fps, alt_cmd_ft,
                                  float(airspeed_fps), float(alt_ft))
    sps = int(steps_per_second)
    every = _steps(model, sps, sample_dt_s)
    if sps % every:
        raise ValueError("sample_dt_s must divide 1 s")
    x = initial_state(model, east_ft=east_ft, north_ft=north_ft, alt_ft=alt_ft,
                      heading_rad=heading_rad, airspeed_fps=airspeed_fps, wind=wind)
    wv, noise, heights, cell = flight_wind(wind, gust_noise, terrain, chi.size, sps)
    still, gusty = wv[W_ON] == 0.0, wv[W_LEVEL] > 0.0
    atol = rtol * 1e-2 if atol is None else atol
    if still:  # the still-air loop, as the kernel compiles it; the wind vector is not read
        held_twin, control_twin = python_twin(_held_rhs), python_twin(_control_step)

        def held_py(y, delta, zdot, hold, P, _w, fm, out):
            return held_twin(y, delta, zdot, hold, P, fm, out)

        def control_py(y, chi_c, v_c, h_c, P, A, S, _w, delta, zdot):
            control_twin(y, chi_c, v_c, h_c, P, A, S, delta, zdot)

        def control_nb(y, chi_c, v_c, h_c, P, A, S, _w, delta, zdot):
            _control_step_call(y, chi_c, v_c, h_c, P, A, S, delta, zdot)
    else:
        held_py = python_twin(_held_rhs_wind)
        control_py = python_twin(_control_step_wind)
        control_nb = _control_step_wind_call
    expand_py = python_twin(_step_expansion)
    if python:
        P, A, S = model.p.tolist(), model.ap.tolist(), model.schedule_flat.tolist()
        fm = [0.0] * 6

        def control(y, chi_c, v_c, h_c):
            delta, zdot, hold = [0.0] * N_INPUT, [0.0] * 5, [0.0] * N_HOLD
            yl = y.tolist()
            control_py(yl, chi_c, v_c, h_c, P, A, S, wv.tolist(), delta, zdot)
            expand_py(yl, P, hold)
            return delta, zdot, hold

        def rhs(_t, y, delta, zdot, hold, wl):
            out = [0.0] * N_CL
            held_py(y.tolist(), delta, zdot, hold, P, wl, fm, out)
            return out
    else:
        P, A, S = model.p, model.ap, model.schedule_flat

        def control(y, chi_c, v_c, h_c):
            delta, zdot, hold = np.empty(N_INPUT), np.empty(5), np.empty(N_HOLD)
            control_nb(y, chi_c, v_c, h_c, P, A, S, wv, delta, zdot)
            expand_py(y, P, hold)
            return delta, zdot, hold

        def rhs(_t, y, delta, zdot, hold, wl):
            return _held_nb(y, delta, zdot, hold, P, wl)

    heading_py = python_twin(_heading_for_course)
    gust_second_py = python_twin(_gust_second)
    start_py = python_twin(_stationary_start)
    gust_step_py = python_twin(_dryden_step)

    write_py = python_twin(_write_sample)
    rows = []
    dx = np.empty(N_CL)
    fm2 = np.empty(6)
    energy = 0.0
    e_prev = None
    mass, g = model.p[P_MASS], model.p[P_G]
    status = STATUS_OK
    dt = 1.0 / sps

    def sample(t, y, delta, zdot, hold, chi_c, v_c, h_c):
        nonlocal energy, e_prev
        va, al, be = held_py(y, delta, zdot, hold, model.p, wv, fm2, dx)
        e_now = mass * (g * (-y[X_PD]) + 0.5 * va * va)
        if e_prev is not None and e_now > e_prev:
            energy += e_now - e_prev
        e_prev = e_now
        row = np.empty(N_COL)
        write_py(row, t, y, dx, delta, va, al, be, chi_c, v_c, h_c, energy, model.p, wv,
                 not still)
        rows.append(row)

    x = np.asarray(x, dtype=np.float64)
    step = 0
    psi_c = 0.0
    for k in range(chi.size):
        b = k // COMMAND_PERIOD_S
        chi_c, v_c, h_c = float(chi[k]), float(vc[b]), float(hc[b])
        psi_c = chi_c if still else heading_py(chi_c, x[R_V], wv)
        if gusty:
            va_g, agl_g = gust_second_py(x, wv, heights, cell, dt)
        for j in range(sps):
            if gusty:
                if step == 0:
                    start_py(wv, noise, va_g, agl_g)
                else:
                    gust_step_py(wv, noise, step)
            wl = wv.tolist() if python else wv.copy()
            delta, zdot, hold = control(x, psi_c, v_c, h_c)
            if j % every == 0:
                sample(k + j * dt, x, delta, zdot, hold, chi_c, v_c, h_c)
            t0 = k + j * dt
            t1 = k + 1.0 if j == sps - 1 else k + (j + 1) * dt
            sol = solve_ivp(rhs, (t0, t1), x, method=method, rtol=rtol, atol=atol,
                            args=(delta, zdot, hold, wl))
            if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
                status = STATUS_DIVERGED
                break
            x = sol.y[:, -1].copy()
            step += 1
        if status != STATUS_OK:
            break
    if status == STATUS_OK:
        if not still:
            psi_c = heading_py(chi_c, x[R_V], wv)
        if gusty:
            gust_step_py(wv, noise, step)
        delta, zdot, hold = control(x, psi_c, v_c, h_c)
        sample(float(chi.size), x, delta, zdot, hold, chi_c, v_c, h_c)
    return Trajectory(np.array(rows), COLUMNS, status, float("nan"))


def _samples_per_second(sample_dt_s: float) -> int:
    """Samples per second for a sampling interval that divides 1 s (else ``ValueError``)."""
    per_s = round(1.0 / sample_dt_s) if sample_dt_s > 0.0 else 0
    if per_s < 1 or abs(1.0 / per_s - sample_dt_s) > 1e-9:
        raise ValueError(f"sample_dt_s = {sample_dt_s} must divide 1 s")
    return per_s


def _continuous_rhs(model: ClosedLoopModel, chi, vc, hc, python: bool):
    """``rhs(t, y)`` of the continuous closed loop, commands held by ``floor(t)``.

    ``chi`` has one heading per second [rad], ``vc``/``hc`` one airspeed [m/s] and altitude
    [m] per 5 s; at ``t = N`` (the end) the last command applies. ``python`` selects the
    plain-Python twin of :func:`planning.flight.autopilot._closed_loop_rhs` (lists and
    ``math``) or the compiled, allocating :func:`_rhs_nb`.
    """
    last = chi.size - 1
    chi_l, vc_l, hc_l = chi.tolist(), vc.tolist(), hc.tolist()
    if python:
        loop_py = python_twin(_closed_loop_rhs)
        P, A, S = model.p.tolist(), model.ap.tolist(), model.schedule_flat.tolist()
        delta, zdot, fm = [0.0] * N_INPUT, [0.0] * 3, [0.0] * 6

        def rhs(t, y):
            k = min(int(t), last)
            out = [0.0] * N_CL
            b = k // COMMAND_PERIOD_S
            loop_py(y.tolist(), chi_l[k], vc_l[b], hc_l[b], P, A, S, delta, zdot,
                    fm, out)
            return out
    else:
        P, A, S = model.p, model.ap, model.schedule_flat

        def rhs(t, y):
            k = min(int(t), last)
            b = k // COMMAND_PERIOD_S
            return _rhs_nb(y, chi_l[k], vc_l[b], hc_l[b], P, A, S)
    return rhs


def _continuous_rows(model: ClosedLoopModel, t, y, chi, vc, hc) -> np.ndarray:
    """Trajectory rows (:data:`COLUMNS`) of the continuous loop at times ``t``, states ``y``.

    The inputs and rates at each sample come from the plain-Python closed-loop derivative,
    the columns from the plain-Python twin of :func:`_write_sample` (as in
    :func:`simulate_reference`); energy is accumulated from the samples only.
    """
    loop_py = python_twin(_closed_loop_rhs)
    write_py = python_twin(_write_sample)
    P, A, S = model.p, model.ap, model.schedule_flat
    still = Wind().state()  # the continuous loop is the still-air design loop
    mass, g = P[P_MASS], P[P_G]
    rows = np.empty((len(t), N_COL))
    delta, zdot, fm, dx = np.empty(N_INPUT), np.empty(3), np.empty(6), np.empty(N_CL)
    last = chi.size - 1
    energy = 0.0
    e_prev = None
    for i in range(len(t)):
        ti, yi = float(t[i]), y[i]
        k = min(int(ti), last)
        b = k // COMMAND_PERIOD_S
        chi_c, v_c, h_c = float(chi[k]), float(vc[b]), float(hc[b])
        va, alpha, beta = loop_py(yi, chi_c, v_c, h_c, P, A, S, delta, zdot, fm, dx)
        e_now = mass * (g * (-yi[X_PD]) + 0.5 * va * va)
        if e_prev is not None and e_now > e_prev:
            energy += e_now - e_prev
        e_prev = e_now
        write_py(rows[i], ti, yi, dx, delta, va, alpha, beta, chi_c, v_c, h_c, energy, P, still,
                 False)
    return rows


def simulate_reference_continuous(
    model: ClosedLoopModel, *, east_ft: float, north_ft: float, alt_ft: float,
    heading_rad: float, airspeed_fps: float, heading_cmd_rad: np.ndarray,
    airspeed_cmd_fps: np.ndarray, alt_cmd_ft: np.ndarray, sample_dt_s: float = 1.0,
    method: str = "DOP853", rtol: float = 1e-9, atol: float | None = None,
    python: bool = True,
) -> Trajectory:
    """The mission as a continuous-time closed loop, in one ``solve_ivp`` call.

    The control law is evaluated inside the right-hand side
    (:func:`planning.flight.autopilot._closed_loop_rhs`), at every stage of the solver, and
    one ``solve_ivp`` call integrates the whole mission over ``[0, N]``, as
    ``control.input_output_response`` does for a continuous system. The commands are the same
    zero-order hold as elsewhere (heading per 1 s, airspeed and altitude per 5 s, indexed by
    ``floor(t)``); the adaptive step control has to find their discontinuities by itself.

    This is **not** the 20 Hz sampled-data loop of the kernel (:func:`simulate`) and of
    :func:`simulate_reference`, whose autopilot holds its outputs over each 0.05 s step: it is
    a speed reference only, for racing the kernel against ``solve_ivp`` without the per-call
    overhead of one call per control step. Its trajectory differs from the kernel's by the
    sampled-data effect (measure it; it is not an accuracy reference for the kernel).

    Parameters
    ----------
    model : ClosedLoopModel
        Aircraft and autopilot.
    east_ft, north_ft, alt_ft, heading_rad, airspeed_fps : float
        Initial condition, as for :func:`simulate`.
    heading_cmd_rad, airspeed_cmd_fps, alt_cmd_ft : array_like
        Commands, as for :func:`simulate`.
    sample_dt_s : float, optional
        Sampling interval (``t_eval`` of ``solve_ivp``); must divide 1 s (default 1 s).
    method : str, optional
        ``solve_ivp`` method (default DOP853).
    rtol : float, optional
        Relative tolerance.
    atol : float, optional
        Absolute tolerance in SI units (default ``rtol * 1e-2``).
    python : bool, optional
        True (default): the derivative and control law run as plain Python (lists and the
        ``math`` module); False: the numba-compiled closed-loop derivative is called instead.
        The samples are filled by the plain-Python twins either way.

    Returns
    -------
    Trajectory
        ``N / sample_dt_s + 1`` samples, row 0 at t = 0; fewer, with
        ``status == STATUS_DIVERGED``, if the solver fails or the state goes non-finite.
        ``dt_s`` is NaN (adaptive steps). Energy is accumulated from the samples only.

    Raises
    ------
    ValueError
        On bad commands or initial condition (as :func:`simulate`), or a ``sample_dt_s`` that
        does not divide 1 s.
    """
    from scipy.integrate import solve_ivp

    chi, vc, hc = _check_commands(model, heading_cmd_rad, airspeed_cmd_fps, alt_cmd_ft,
                                  float(airspeed_fps), float(alt_ft))
    per_s = _samples_per_second(sample_dt_s)
    x0 = initial_state(model, east_ft=east_ft, north_ft=north_ft, alt_ft=alt_ft,
                       heading_rad=heading_rad, airspeed_fps=airspeed_fps)
    n = chi.size
    t_eval = np.arange(n * per_s + 1) / per_s
    atol = rtol * 1e-2 if atol is None else atol
    sol = solve_ivp(_continuous_rhs(model, chi, vc, hc, python), (0.0, float(n)), x0,
                    method=method, t_eval=t_eval, rtol=rtol, atol=atol)
    y = sol.y.T
    finite = np.all(np.isfinite(y), axis=1)
    n_ok = len(y) if finite.all() else int(np.argmin(finite))
    status = STATUS_OK if sol.success and n_ok == t_eval.size else STATUS_DIVERGED
    rows = _continuous_rows(model, sol.t[:n_ok], y[:n_ok], chi, vc, hc)
    return Trajectory(rows, COLUMNS, status, float("nan"))


def manoeuvre_commands(
    duration_s: int = 600, *, airspeed_fps: tuple[float, float] = (60.0, 95.0),
    alt_ft: float = 2000.0, seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A deterministic, realistic command schedule with turns, climbs and speed changes.

    Every 20–60 s a new heading (steps of 30–150 deg, sometimes as a per-second ramp like the
    GA's heading genes), every 25–60 s a new airspeed inside ``airspeed_fps`` (steps of at most
    20 ft/s) and a new altitude within +-300 ft of ``alt_ft`` (steps of at most 200 ft).

    Parameters
    ----------
    duration_s : int, optional
        Mission length in seconds.
    airspeed_fps : tuple of float, optional
        Airspeed command range.
    alt_ft : float, optional
        Base altitude.
    seed : int, optional
        Random seed.

    Returns
    -------
    heading_cmd_rad, airspeed_cmd_fps, alt_cmd_ft : ndarray
        Per-second headings and per-5-s airspeeds and altitudes.
    """
    rng = np.random.default_rng(seed)
    n = int(duration_s)
    n5 = -(-n // 5)
    chi = np.empty(n)
    t, h = 0, 0.0
    while t < n:
        leg = int(rng.integers(20, 61))
        turn = math.radians(rng.uniform(30.0, 150.0)) * rng.choice((-1.0, 1.0))
        ramp = int(rng.integers(1, 16)) if rng.random() < 0.5 else 1
        for j in range(min(leg, n - t)):
            chi[t + j] = h + turn * min(1.0, (j + 1) / ramp)
        h += turn
        t += leg
    v = np.empty(n5)
    a = np.empty(n5)
    lo, hi = airspeed_fps
    cur_v, cur_a = 0.5 * (lo + hi), alt_ft
    i = 0
    while i < n5:
        blk = int(rng.integers(5, 13))
        cur_v = float(np.clip(cur_v + rng.uniform(-20.0, 20.0), lo, hi))
        cur_a = float(np.clip(cur_a + rng.uniform(-200.0, 200.0), alt_ft - 300, alt_ft + 300))
        v[i:i + blk] = cur_v
        a[i:i + blk] = cur_a
        i += blk
    return np.mod(chi, 2 * math.pi), v, a
