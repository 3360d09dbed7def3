"""Fixed-step Runge-Kutta integration of the aircraft over one step of the digital autopilot.

The autopilot (:mod:`planning.flight.autopilot`) runs once at the start of every step of
``dt = 1 / steps_per_second``; its four inputs and the controller-state rates are held while
one of these explicit schemes integrates the aircraft and the reference filters over the step
(:func:`_rk_stages`, inlined into the one-second step of :mod:`planning.flight.closed_loop`):
Ralston's three-stage third-order scheme (``"rk3"``, :data:`DEFAULT_METHOD`), classical RK4
(``"rk4"``), or the five-stage fourth-order low-storage scheme of Carpenter & Kennedy (1994,
``"lsrk45"``). :data:`METHODS` numbers them as the kernels do (:func:`_method_id`);
:func:`_step_nb` is one allocating sampled-data step, for the tests.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planning.flight.autopilot import _control_step, _control_step_wind, _held_rhs, _held_rhs_wind
from planning.flight.dynamics import N_HOLD, N_INPUT, _step_expansion
from planning.flight.wind import W_ON

__all__ = ["DEFAULT_METHOD", "METHODS"]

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
DEFAULT_METHOD = "rk3"  # chosen by measurement (planning.flight.simulator)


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


def _method_id(method: str) -> int:
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    return METHODS.index(method)
