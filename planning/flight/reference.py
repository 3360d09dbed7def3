"""The simulator's references: its sampled-data loop and the continuous loop by ``solve_ivp``.

:func:`simulate_reference` flies the kernel's own sampled-data closed loop (the 20 Hz digital
autopilot, its outputs held over each step) with ``scipy.integrate.solve_ivp`` integrating the
aircraft over every control step, the derivative and control law run as plain Python through
:func:`planning.flight.dynamics.python_twin` (or the compiled :func:`_held_nb`): the accuracy
reference of :func:`planning.flight.simulator.simulate`.
:func:`simulate_reference_continuous` is a speed reference only: one ``solve_ivp`` call over
the whole mission with the control law inside the derivative (a continuous-time loop, not the
20 Hz sampled-data loop of the kernel; compiled derivative :func:`_rhs_nb`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planning.flight.aircraft import P_G, P_MASS
from planning.flight.autopilot import (
    N_CL,
    R_V,
    ClosedLoopModel,
    _closed_loop_rhs,
    _closed_loop_rhs_call,
    _control_step,
    _control_step_call,
    _control_step_wind,
    _control_step_wind_call,
    _held_rhs,
    _held_rhs_call,
    _held_rhs_wind,
    _held_rhs_wind_call,
)
from planning.flight.closed_loop import _gust_second
from planning.flight.commands import COMMAND_PERIOD_S
from planning.flight.dryden import _dryden_step, _stationary_start
from planning.flight.dynamics import N_HOLD, N_INPUT, X_PD, _step_expansion, python_twin
from planning.flight.inputs import _check_commands, _steps, flight_wind, initial_state
from planning.flight.trajectory import (
    COLUMNS,
    DEFAULT_STEPS_PER_SECOND,
    N_COL,
    STATUS_DIVERGED,
    STATUS_OK,
    Trajectory,
    _write_sample,
)
from planning.flight.wind import W_LEVEL, W_ON, Wind, _heading_for_course

__all__ = ["simulate_reference", "simulate_reference_continuous"]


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
        Initial condition, as for :func:`~planning.flight.simulator.simulate`.
    heading_cmd_rad, airspeed_cmd_fps, alt_cmd_ft : array_like
        Commands, as for :func:`~planning.flight.simulator.simulate`.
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
        As :func:`~planning.flight.simulator.simulate`.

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

    This is **not** the 20 Hz sampled-data loop of the kernel
    (:func:`~planning.flight.simulator.simulate`) and of :func:`simulate_reference`, whose
    autopilot holds its outputs over each 0.05 s step: it is a speed reference only, for
    racing the kernel against ``solve_ivp`` without the per-call overhead of one call per
    control step. Its trajectory differs from the kernel's by the sampled-data effect
    (measure it; it is not an accuracy reference for the kernel).

    Parameters
    ----------
    model : ClosedLoopModel
        Aircraft and autopilot.
    east_ft, north_ft, alt_ft, heading_rad, airspeed_fps : float
        Initial condition, as for :func:`~planning.flight.simulator.simulate`.
    heading_cmd_rad, airspeed_cmd_fps, alt_cmd_ft : array_like
        Commands, as for :func:`~planning.flight.simulator.simulate`.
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
        On bad commands or initial condition (as
        :func:`~planning.flight.simulator.simulate`), or a ``sample_dt_s`` that does not
        divide 1 s.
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
