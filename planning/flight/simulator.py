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

This module flies a schedule of commands — the flight kernels (:func:`_run`, :func:`_run_wind`,
the state after a second :func:`_state_after`) and their Python entries (:func:`simulate`,
:func:`simulate_into`, :func:`state_after`, :func:`manoeuvre_commands`) — from parts by
concept, whose names it re-exports (``from planning.flight.simulator import ...`` of any of them
keeps working):

- :mod:`planning.flight.trajectory` — units, the sample columns (:data:`COLUMNS`), the kernel
  that writes a sample, :class:`Trajectory`;
- :mod:`planning.flight.inputs` — the commands checked, the steps per sample, the trimmed
  start (:func:`initial_state`), the kernels' wind arguments (:func:`flight_wind`);
- :mod:`planning.flight.integrators` — the Runge-Kutta schemes over one autopilot step
  (:data:`METHODS`);
- :mod:`planning.flight.closed_loop` — one second of the sampled-data closed loop, the unit
  every flight kernel (and the route followers) calls (``_fly_second``, ``_finish``);
- :mod:`planning.flight.reference` — the ``solve_ivp`` references (:func:`simulate_reference`,
  :func:`simulate_reference_continuous`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planning.flight.autopilot import ClosedLoopModel
from planning.flight.closed_loop import _finish, _fly_second, _workspace
from planning.flight.commands import COMMAND_PERIOD_S
from planning.flight.inputs import _check_commands, _steps, flight_wind, initial_state
from planning.flight.inputs import _initial_state as _initial_state
from planning.flight.integrators import _LSRK_A as _LSRK_A
from planning.flight.integrators import _LSRK_B as _LSRK_B
from planning.flight.integrators import DEFAULT_METHOD, METHODS, _method_id
from planning.flight.integrators import _rk_stages as _rk_stages
from planning.flight.integrators import _step_nb as _step_nb
from planning.flight.reference import _held_nb as _held_nb
from planning.flight.reference import _rhs_nb as _rhs_nb
from planning.flight.reference import simulate_reference, simulate_reference_continuous
from planning.flight.trajectory import (
    COLUMNS,
    DEFAULT_STEPS_PER_SECOND,
    FT_PER_M,
    J_TO_FTLBF,
    M_PER_FT,
    N_COL,
    STATUS_DIVERGED,
    STATUS_OK,
    Trajectory,
)
from planning.flight.wind import W_ON, Wind

__all__ = [
    "COLUMNS",
    "DEFAULT_METHOD",
    "DEFAULT_STEPS_PER_SECOND",
    "FT_PER_M",
    "J_TO_FTLBF",
    "METHODS",
    "M_PER_FT",
    "N_COL",
    "STATUS_DIVERGED",
    "STATUS_OK",
    "Trajectory",
    "flight_wind",
    "initial_state",
    "manoeuvre_commands",
    "simulate",
    "simulate_into",
    "simulate_reference",
    "simulate_reference_continuous",
    "state_after",
]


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
