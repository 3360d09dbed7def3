"""One second of the sampled-data closed loop: the step every flight kernel takes.

:func:`_second_body` flies one second under held commands (heading every 1 s, airspeed and
altitude every 5 s): at every step the digital autopilot once (:mod:`planning.flight.autopilot`;
in wind the course command turned into a heading and the Dryden gusts advanced,
:mod:`planning.flight.dryden`), the energy bookkeeping, a sample
(:func:`planning.flight.trajectory._write_sample`), the envelope check, and the Runge-Kutta
stages (:mod:`planning.flight.integrators`). :func:`_finish_body` writes the flight's last
sample. Each is one compiled unit (``cache=True``), specialised on ``windy`` (still air never
compiles the wind code), and every flight kernel — the replay of commands and the state after
a second (:mod:`planning.flight.simulator`), the route followers
(:mod:`planning.flight.guidance`, :mod:`planning.flight.l1`) — calls them through
:func:`_fly_second` and :func:`_finish` with scratch arrays from :func:`_workspace`, so a
guided flight and the replay of its commands take the same steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import literally, njit

from planning.flight.aircraft import P_G, P_MASS
from planning.flight.autopilot import (
    A_ENV_HI,
    A_ENV_LO,
    R_V,
    _control_step,
    _control_step_call,
    _control_step_wind,
    _held_rhs,
    _held_rhs_call,
    _held_rhs_wind,
)
from planning.flight.dryden import _dryden_coefficients, _dryden_step, _stationary_start
from planning.flight.dynamics import (
    N_HOLD,
    N_INPUT,
    X_PD,
    X_PE,
    X_PHI,
    X_PN,
    X_THETA,
    _relative_velocity,
    _step_expansion,
)
from planning.flight.integrators import _rk_stages
from planning.flight.trajectory import FT_PER_M, M_PER_FT, _write_sample
from planning.flight.wind import W_LEVEL, _heading_for_course
from planning.world.terrain import bilinear_height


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


# The compiled units of a flight. Every flight kernel (the replay of a genome, the state after
# a second, the route follower; each in still air and in wind) calls these instead of inlining
# the step body: numba types and lowers the 6-DOF step once, not once per kernel. One call per
# second of flight; the floating-point operations are those of the inlined body (tables bit for
# bit). They are real calls, not ``inline="always"`` into wrappers of their own: numba's IR
# inliner deep-copies an inlined callee block by block, each block with the callee's whole
# variable scope, so inlining this body anywhere cost ~45 s of a ~50 s compile
# (docs/decisions.md, kernel warm-up).
@njit(cache=True, error_model="numpy")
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
    ``windy`` is made a literal (``numba.literally``): numba compiles one specialisation per
    value and prunes the other branch, so False is the still-air step of before wind existed
    (the wind code folded away) and True the step in wind, compiled on first use.
    ``clock`` is ``[row, step, countdown, energy, e_prev]`` (float64, updated in place);
    ``work`` the scratch arrays ``(xt, kk, acc, dy, delta, zdot, hold, fm)``. Returns True
    when the flight left the envelope (the sample before is written).
    """
    literally(windy)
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


@njit(cache=True, error_model="numpy")
def _finish_body(x, chi_c, v_c, h_c, P, A, S, wind, windy, noise, n_sub, sample_every, out,
                 clock, work):
    """The last sample after the final step; ``(rows_written, status)`` of the flight.

    ``windy`` as for :func:`_second_body`.
    """
    literally(windy)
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


@njit(inline="always")
def _fly_second(x, chi_c, v_c, h_c, P, A, S, wind, windy, noise, heights, cell_ft, n_sub,
                sample_every, method, out, clock, work):
    """One second of flight: :func:`_second_body`, the compiled unit.

    ``windy`` a constant of the calling kernel (its value picks the unit's specialisation).
    The scalars are passed as float64/int64 whatever the caller holds (the route follower's
    float32 heading gene, :func:`_after`'s literal sample period), so that every kernel calls
    one compiled signature per ``windy`` (a float32 ``chi_c`` enters the body's arithmetic
    only against float64 values: the same results).
    """
    return _second_body(x, np.float64(chi_c), v_c, h_c, P, A, S, wind, windy, noise,
                        heights, cell_ft, n_sub, int(sample_every), method, out, clock, work)


@njit(inline="always")
def _finish(x, chi_c, v_c, h_c, P, A, S, wind, windy, noise, n_sub, sample_every, out, clock,
            work):
    """The flight's last sample (:func:`_finish_body`), arguments as for :func:`_fly_second`."""
    return _finish_body(x, np.float64(chi_c), v_c, h_c, P, A, S, wind, windy, noise,
                        n_sub, int(sample_every), out, clock, work)


@njit(inline="always")
def _workspace(nx):
    """Scratch arrays of :func:`_fly_second` and a fresh clock."""
    work = (np.empty(nx), np.empty(nx), np.empty(nx), np.empty(nx), np.empty(N_INPUT),
            np.empty(5), np.empty(N_HOLD), np.empty(6))
    return work, np.zeros(5)
