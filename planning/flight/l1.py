"""Fly the 6-DOF along waypoints with L1 nonlinear guidance that anticipates the turns.

The pursuit follower (:mod:`planning.flight.guidance`) aims at a carrot on the polyline and
so starts a turn only once the carrot has gone round the corner; at the top airspeed it
overshoots every corner it meets. This follower flies the same missions with the lateral
guidance of Park, Deyst & How (2004, "A new nonlinear guidance logic for trajectory
tracking", AIAA GNC), in the form ArduPlane's L1 controller gives it:

- **L1 distance** from a period and a damping: ``L1 = damping * period * V_g / pi`` (the
  linearised cross-track loop then has that natural period and damping ratio), at least
  :attr:`L1Gains.min_l1_ft`;
- **lateral acceleration** ``a = 4 damping² V_g² / L1 * sin(eta)`` (``2 V_g² / L1 sin(eta)``
  at the damping 1/sqrt(2) of Park et al.), ``eta`` the angle between the velocity over the
  ground and the line to the reference point: on a straight segment ``eta = eta1 + eta2``
  with ``eta2`` the velocity's angle to the segment and ``eta1 = asin(xtrack / L1)``
  (clipped to 45°, ArduPlane's capture angle), clipped to ±90°;
- **turn anticipation**: the segment tracked is the next one as soon as the aircraft is within
  ``R tan(delta / 2) + V (1 / gain + turn_lag_s)`` of the waypoint along the current one (the
  tangent point of an arc of radius ``R`` that joins the two segments, ``delta`` the turn
  angle there, plus the flight during the heading loop's time constant and roll-in), ``R``
  the plan's turn radius — the tightest steady turn of the calibrated turn model at the
  commanded airspeed (:class:`planning.paths.final.kinematics.TurnModel`, ``V / rate_max``)
  times :attr:`L1Gains.turn_margin` — capped at half of the next segment. Measured on a 90°
  corner (tests/planning/flight/test_l1.py): 11 ft beyond the second leg at 60 ft/s, 18 ft at
  95 ft/s (without the lag term 124 ft and 269 ft; the export check's pursuit follower 100 ft
  and 224 ft), the corner cut by 0.68 R and 0.63 R (an arc of radius R: 0.41 R);
- **the command**: the autopilot takes a course every second (SPEC §4), so the lateral
  acceleration becomes a course rate ``omega = a / V_g`` (clipped to the turn model's
  ``rate_max``) and the course command is the one the heading loop turns at ``omega`` from:
  ``chi_c = chi + omega (1 / gain + hold / 2)`` (the turn model's first-order heading loop
  ``rate = gain (chi_c - chi)``, held for the second). The geometry is evaluated at the
  position :attr:`L1Gains.lead_s` seconds of flight ahead (the command's hold and lag), as the
  pursuit follower's lead.

Everything else is the pursuit follower's, exactly: the forward-only projection that counts
the waypoints passed and the arrival (:func:`planning.flight.pursuit._project`), the per-5 s
airspeed (a segment's own, or time to go, made good in the mean wind) and altitude (the
segment's, terrain following, the floor per block), the circle after the last waypoint, the
``float32`` commands, and one second of flight by the simulator's compiled step units
(:func:`planning.flight.simulator._fly_second`), in still air, the mean wind and Dryden gusts.
The result is a :class:`planning.flight.guidance.RouteFlight`, replayable by
:func:`planning.flight.simulator.simulate` as any path.

Used by the exported mission's check (:mod:`results.export.check`) and the robustness study
(:mod:`orchestrator.robustness`), which fly a plan as an autopilot flies its waypoints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from planning.flight.autopilot import ClosedLoopModel
from planning.flight.commands import COMMAND_PERIOD_S
from planning.flight.dynamics import X_PE, X_PN, X_PSI, X_U, X_V, X_W
from planning.flight.guidance import (
    LOITER_TURNS,
    TERRAIN_AHEAD_S,
    Route,
    RouteFlight,
    _block_commands,
    _body_to_ne,
    _climb_fps,
    _Grid,
    _hold_commands,
    _progress,
    _wind_estimate,
)
from planning.flight.pursuit import _project, _wrap
from planning.flight.simulator import (
    COLUMNS,
    DEFAULT_METHOD,
    DEFAULT_STEPS_PER_SECOND,
    FT_PER_M,
    M_PER_FT,
    N_COL,
    Trajectory,
    _finish,
    _fly_second,
    _method_id,
    _steps,
    _workspace,
    flight_wind,
    initial_state,
)
from planning.flight.wind import W_E, W_N, W_ON, Wind

__all__ = ["L1_DAMPING", "L1_LEAD_S", "L1_PERIOD_S", "L1_TURN_LAG_S", "L1Gains", "fly_l1"]

#: Period of the cross-track loop [s] (ArduPlane's NAVL1_PERIOD; its default is 17-20 s for
#: a larger airframe; chosen by measurement, docs/decisions.md "L1 follower").
L1_PERIOD_S = 12.0
#: Damping ratio of the cross-track loop (ArduPlane's NAVL1_DAMPING default).
L1_DAMPING = 0.75
#: The geometry is evaluated this many seconds of flight ahead of the aircraft.
L1_LEAD_S = 1.0
#: The turn's anticipation adds ``V (1 / gain + L1_TURN_LAG_S)`` of flight to the arc's
#: tangent distance: the heading loop's time constant and the command's hold and roll-in
#: (measured on a 90° corner: without it the aircraft overshoots by 2-3 s of flight).
L1_TURN_LAG_S = 1.0
#: After the last waypoint: the carrot on the circle runs this many seconds ahead (the export
#: check's pursuit carrot).
LOITER_CARROT_S = 2.0


@dataclass(frozen=True)
class L1Gains:
    """Gains of the L1 follower (module docstring).

    Parameters
    ----------
    period_s : float
        Period of the cross-track loop, > 0.
    damping : float
        Damping ratio, in (0, 2].
    lead_s : float
        Seconds of flight ahead the geometry is evaluated at, >= 0.
    turn_margin : float
        The anticipation's turn radius over the calibrated tightest turn, > 0.
    min_l1_ft : float
        Smallest L1 distance, > 0.
    turn_lag_s : float
        Seconds of roll-in the anticipation adds to the heading loop's time constant, >= 0.

    Raises
    ------
    ValueError
        On a value out of its range.
    """

    period_s: float = L1_PERIOD_S
    damping: float = L1_DAMPING
    lead_s: float = L1_LEAD_S
    turn_margin: float = 1.0
    min_l1_ft: float = 50.0
    turn_lag_s: float = L1_TURN_LAG_S

    def __post_init__(self):
        checks = {"period_s": self.period_s > 0, "damping": 0 < self.damping <= 2,
                  "lead_s": self.lead_s >= 0, "turn_margin": self.turn_margin > 0,
                  "min_l1_ft": self.min_l1_ft > 0, "turn_lag_s": self.turn_lag_s >= 0}
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and ok):
                raise ValueError(f"L1Gains.{name}: out of range, got {value!r}")

    def l1_ft(self, ground_speed_fps: float) -> float:
        """The L1 distance at a ground speed."""
        return max(self.damping * self.period_s * float(ground_speed_fps) / math.pi,
                   self.min_l1_ft)


@njit(inline="always")
def _ground_velocity(x):
    """``(east, north)`` velocity over the ground [m/s] of the state (body -> NED)."""
    return _body_to_ne(x, x[X_U], x[X_V], x[X_W])


@njit(inline="always")
def _turn_at(speeds, gains, rates, v):
    """``(gain, rate_max)`` of the turn model at airspeed ``v`` (linear, held beyond)."""
    n = speeds.shape[0]
    if n == 1 or v <= speeds[0]:
        return gains[0], rates[0]
    if v >= speeds[n - 1]:
        return gains[n - 1], rates[n - 1]
    k = 0
    while speeds[k + 1] < v:
        k += 1
    u = (v - speeds[k]) / (speeds[k + 1] - speeds[k])
    return gains[k] + u * (gains[k + 1] - gains[k]), rates[k] + u * (rates[k + 1] - rates[k])


@njit(inline="always")
def _l1_rate(x, y, cum, seg, s_proj, pe, pn, ve, vn, l1, k_l1, turn_r, lag_ft):
    """L1 course rate [rad/s, clockwise] toward the segment tracked (module docstring).

    ``seg`` is the segment of the projection ``s_proj``; the next segment is tracked once the
    aircraft is within the anticipation distance of its start (``turn_r tan(delta / 2) +
    lag_ft``, at most half of the next segment).
    """
    nv = x.shape[0]
    a = seg
    if a + 2 < nv:
        e0 = x[a + 1] - x[a]
        n0 = y[a + 1] - y[a]
        e1 = x[a + 2] - x[a + 1]
        n1 = y[a + 2] - y[a + 1]
        len1 = math.hypot(e1, n1)
        if math.hypot(e0, n0) > 1e-9 and len1 > 1e-9:
            delta = abs(_wrap(math.atan2(e1, n1) - math.atan2(e0, n0)))
            d = min(turn_r * math.tan(min(0.5 * delta, 1.5)) + lag_ft, 0.5 * len1)
            if cum[a + 1] - s_proj <= d:
                a += 1
    te = x[a + 1] - x[a]
    tn = y[a + 1] - y[a]
    length = math.hypot(te, tn)
    if length <= 1e-9:
        return 0.0
    te /= length
    tn /= length
    re = pe - x[a]
    rn = pn - y[a]
    xtrack = re * tn - rn * te  # right of the segment > 0
    v_cross = ve * tn - vn * te
    v_along = ve * te + vn * tn
    nu2 = math.atan2(v_cross, v_along)
    s1 = min(max(xtrack / l1, -0.7071067811865476), 0.7071067811865476)
    nu = min(max(math.asin(s1) + nu2, -0.5 * math.pi), 0.5 * math.pi)
    vg = math.hypot(ve, vn)
    return -k_l1 * vg * math.sin(nu) / l1


@njit(inline="always")
def _l1_body(x0, path, n_sec, heights, limits, l1p, turn, start, P, A, S, wind0, windy, noise,
             n_sub, sample_every, method, outs):
    """Kernel body of :func:`fly_l1`; returns ``(rows, status, arrived)``.

    ``path`` ``(x, y, cum, seg_v, seg_alt, seg_agl, h_floor)``, ``limits`` ``(arrive_s,
    cell_ft, v_lo, v_hi, terrain_s, climb, capture_ft, loiter_ft)``, ``l1p`` ``(period_s,
    damping, lead_s, turn_margin, min_l1_ft)``, ``turn`` ``(speeds, gains, rates)`` of the turn
    model, ``start`` ``(stop_at_end, t0, cmd0)``, ``outs`` ``(out, chi_out, v_out, h_out,
    vertex_s)``. The speed and altitude commands, the arrival and the circle after it are
    those of :func:`planning.flight.guidance._route`; the course command is the L1 law's.
    """
    x, y, cum = path[0], path[1], path[2]
    arrive_s, cell_ft, v_lo, v_hi, terrain_s, climb, capture_ft, loiter_ft = limits
    period_s, damping, lead_s, turn_margin, min_l1, turn_lag_s = l1p
    speeds, gains, rates = turn
    stop_at_end, t0, cmd0 = start
    out, chi_out, v_out, h_out, vertex_s = outs
    k_l1 = 4.0 * damping * damping
    state = x0.copy()
    wind = wind0.copy()
    work, clock = _workspace(x0.shape[0])
    clock[1] = t0 * n_sub
    if t0 > 0:  # the energy of the first step counts from the state's own (no jump from 0)
        clock[4] = math.inf
    nv = x.shape[0]
    total = cum[nv - 1]
    seg = 0
    s_proj = 0.0
    arrived = False
    for i in range(nv):
        vertex_s[i] = math.nan
    vertex_s[0] = t0
    passed = 0
    cmd = cmd0
    chi_c = cmd
    v_c = 0.0
    h_c = 0.0
    v_ft = 0.5 * (v_lo + v_hi)
    track = np.zeros(6)  # _progress's
    track[5] = 1.0
    wind_ne = np.array([wind0[W_E] * FT_PER_M, wind0[W_N] * FT_PER_M])
    gusty = windy and noise.shape[0] > 0
    for k in range(n_sec):
        east = state[X_PE] * FT_PER_M
        north = state[X_PN] * FT_PER_M
        _wind_estimate(wind_ne, state, wind, gusty and k > 0)
        ve, vn = _ground_velocity(state)
        ve *= FT_PER_M
        vn *= FT_PER_M
        course = math.atan2(ve, vn)
        speed = max(v_ft, 1.0)
        vg = max(math.hypot(ve, vn), 1.0)
        # lead: the geometry from where the aircraft will be when the command takes hold
        pe = east + lead_s * ve
        pn = north + lead_s * vn
        if not arrived:
            s_proj, seg = _project(x, y, cum, seg, pe, pn, s_proj, 3.0 * speed + capture_ft)
            while passed + 1 < nv and cum[passed + 1] <= s_proj:
                passed += 1
                vertex_s[passed] = t0 + k
            if total - s_proj <= capture_ft:
                arrived = True
                vertex_s[nv - 1] = t0 + k
                if not math.isnan(arrive_s):  # early on a timed route: circle as tight as
                    loiter_ft *= min(1.0, (speed / v_hi) ** 2)  # the airspeed allows
                if stop_at_end and k > 0:  # timing a route: the rest repeats the last commands
                    _hold_commands(chi_out, v_out, h_out, cmd, k, n_sec,
                                   (k - 1) // COMMAND_PERIOD_S)
                    rows, status = _finish(state, chi_c, v_c, h_c, P, A, S, wind, windy,
                                           noise, n_sub, sample_every, out, clock, work)
                    return rows, status, arrived
        if arrived:  # circle the last waypoint as the pursuit follower does (clockwise)
            cx0 = x[nv - 1]
            cy0 = y[nv - 1]
            theta = math.atan2(pe - cx0, pn - cy0)
            theta += LOITER_CARROT_S * speed / loiter_ft
            tx = cx0 + loiter_ft * math.sin(theta)
            ty = cy0 + loiter_ft * math.cos(theta)
            bearing = math.atan2(tx - pe, ty - pn)
            cmd = np.float32(cmd + _wrap(bearing - cmd))
        else:
            gain, rate_max = _turn_at(speeds, gains, rates, speed)
            l1 = max(damping * period_s * vg / math.pi, min_l1)
            turn_r = turn_margin * speed / rate_max
            lag_ft = speed * (1.0 / gain + turn_lag_s)
            omega = _l1_rate(x, y, cum, seg, s_proj, pe, pn, ve, vn, l1, k_l1, turn_r, lag_ft)
            omega = min(max(omega, -rate_max), rate_max)
            target = course + omega * (1.0 / gain + 0.5)
            cmd = np.float32(cmd + _wrap(target - cmd))
        chi_out[k] = cmd
        chi_c = cmd
        progress = _progress(track, k, s_proj, state[X_PE] * FT_PER_M,
                             state[X_PN] * FT_PER_M, arrived)
        if k % COMMAND_PERIOD_S == 0:
            v_ft, h_ft = _block_commands(k, seg, s_proj, cmd, east, north, speed, path,
                                         (arrive_s, cell_ft, v_lo, v_hi, terrain_s, climb, t0,
                                          lead_s * vg, progress),
                                         wind_ne, windy, heights, v_out, h_out)
            v_c = v_ft * M_PER_FT
            h_c = h_ft * M_PER_FT
        if _fly_second(state, chi_c, v_c, h_c, P, A, S, wind, windy, noise, heights, cell_ft,
                       n_sub, sample_every, method, out, clock, work):
            _hold_commands(chi_out, v_out, h_out, cmd, k + 1, n_sec, k // COMMAND_PERIOD_S)
            return int(clock[0]), 1, arrived
    rows, status = _finish(state, chi_c, v_c, h_c, P, A, S, wind, windy, noise, n_sub,
                           sample_every, out, clock, work)
    return rows, status, arrived


@njit(cache=True, error_model="numpy")
def _fly_l1_still(x0, path, n_sec, heights, limits, l1p, turn, start, P, A, S, wind0, noise,
                  n_sub, sample_every, method, outs):
    """:func:`_l1_body` in still air (the simulator's still-air step unit)."""
    return _l1_body(x0, path, n_sec, heights, limits, l1p, turn, start, P, A, S, wind0, False,
                    noise, n_sub, sample_every, method, outs)


@njit(cache=True, error_model="numpy")
def _fly_l1_wind(x0, path, n_sec, heights, limits, l1p, turn, start, P, A, S, wind0, noise,
                 n_sub, sample_every, method, outs):
    """:func:`_l1_body` in wind and gusts (compiled on first use)."""
    return _l1_body(x0, path, n_sec, heights, limits, l1p, turn, start, P, A, S, wind0, True,
                    noise, n_sub, sample_every, method, outs)


def fly_l1(model: ClosedLoopModel, route: Route, turn_model, *, east_ft: float,
           north_ft: float, alt_ft: float, heading_rad: float, airspeed_fps: float,
           duration_s: int, heights_ft: np.ndarray, cell_ft: float,
           airspeed_range_fps: tuple[float, float] | None = None,
           gains: L1Gains | None = None, terrain_ahead_s: float = TERRAIN_AHEAD_S,
           loiter_radius_ft: float | None = None, capture_ft: float | None = None,
           alt_floor_ft: np.ndarray | None = None, stop_at_end: bool = False,
           state: np.ndarray | None = None, t0_s: int = 0,
           heading_cmd0_rad: float | None = None, sample_dt_s: float = 0.1,
           steps_per_second: int = DEFAULT_STEPS_PER_SECOND, method: str = DEFAULT_METHOD,
           wind: Wind | None = None, gust_noise: np.ndarray | None = None) -> RouteFlight:
    """Fly ``route`` with the L1 follower for ``duration_s`` seconds (module docstring).

    Parameters
    ----------
    model : ClosedLoopModel
    route : planning.flight.guidance.Route
    turn_model : planning.paths.final.kinematics.TurnModel
        The calibrated heading loop (``speeds_fps``, ``gain``, ``rate_max``): the turn radius
        of the anticipation and the command's conversion (module docstring).
    east_ft, north_ft, alt_ft, heading_rad, airspeed_fps : float
        Start state (trimmed level flight).
    duration_s : int
        Length of the flight (course commands).
    heights_ft : numpy.ndarray
        ``(rows, cols)`` terrain at cell centres.
    cell_ft : float
    airspeed_range_fps : tuple of float, optional
        Commandable airspeeds (default: the model's trimmed envelope).
    gains : L1Gains, optional
        Default :class:`L1Gains` ().
    terrain_ahead_s : float
        Terrain-following look-ahead in seconds of flight.
    loiter_radius_ft : float, optional
        Radius of the circle after the last waypoint (default
        :data:`~planning.flight.guidance.LOITER_TURNS` tightest turns at the top airspeed).
    capture_ft, alt_floor_ft, stop_at_end, state, t0_s, heading_cmd0_rad
        As :func:`planning.flight.guidance.fly_route`.
    sample_dt_s, steps_per_second, method, wind, gust_noise
        As :func:`planning.flight.simulator.simulate`.

    Returns
    -------
    planning.flight.guidance.RouteFlight

    Raises
    ------
    ValueError
        On a non-positive duration, a bad airspeed range, a bad turn model, a continued flight
        in gusts or a misaligned ``t0_s``.
    """
    gains = L1Gains() if gains is None else gains
    if not isinstance(gains, L1Gains):
        raise TypeError(f"gains: expected L1Gains, got {type(gains).__name__}")
    n_sec = int(duration_s)
    if n_sec < 1:
        raise ValueError(f"duration_s: must be >= 1, got {duration_s}")
    lo, hi = model.envelope_fps if airspeed_range_fps is None else airspeed_range_fps
    env_lo, env_hi = model.envelope_fps
    if not (env_lo - 1e-6 <= lo <= hi <= env_hi + 1e-6):
        raise ValueError(f"airspeed_range_fps {lo, hi} is outside the envelope "
                         f"[{env_lo:.2f}, {env_hi:.2f}] ft/s")
    turn = tuple(np.ascontiguousarray(getattr(turn_model, name), dtype=np.float64).copy()
                 for name in ("speeds_fps", "gain", "rate_max"))
    if (turn[0].ndim != 1 or not turn[0].size or any(t.shape != turn[0].shape for t in turn)
            or not all(np.isfinite(t).all() for t in turn) or (turn[1] <= 0).any()
            or (turn[2] <= 0).any() or (np.diff(turn[0]) <= 0).any()):
        raise ValueError("turn_model: speeds_fps increasing, gain and rate_max > 0, "
                         "one of each per speed")
    every = _steps(model, steps_per_second, sample_dt_s)
    t0 = int(t0_s)
    if t0 < 0 or t0 % COMMAND_PERIOD_S:
        raise ValueError(f"t0_s: must be a multiple of {COMMAND_PERIOD_S} s, got {t0_s}")
    if wind is not None and wind.gusty and (state is not None or t0 > 0):
        raise ValueError("fly_l1: gusts only from the start (a continued flight would need "
                         "its turbulence's state)")
    if state is None:
        x0 = initial_state(model, east_ft=east_ft, north_ft=north_ft, alt_ft=alt_ft,
                           heading_rad=heading_rad, airspeed_fps=airspeed_fps, wind=wind)
    else:
        x0 = np.ascontiguousarray(state, dtype=np.float64).copy()
    cmd0 = float(x0[X_PSI]) if heading_cmd0_rad is None else float(heading_cmd0_rad)
    pts = route.points_ft
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    capture = float(hi) if capture_ft is None else float(capture_ft)
    if loiter_radius_ft is None:
        _g, rate_hi = (float(v) for v in _turn_table_at(turn, float(hi)))
        loiter_radius_ft = LOITER_TURNS * float(hi) / rate_hi
    loiter = float(loiter_radius_ft)
    if not loiter > 0:
        raise ValueError(f"loiter_radius_ft: must be > 0, got {loiter_radius_ft}")
    n_rows = n_sec * steps_per_second // every + 1
    out = np.empty((n_rows, N_COL))
    chi = np.empty(n_sec)
    n5 = -(-n_sec // COMMAND_PERIOD_S)
    v_out = np.empty(n5)
    h_out = np.empty(n5)
    vertex_s = np.empty(len(pts))
    w, noise, heights, cell = flight_wind(wind, gust_noise, _Grid(heights_ft, float(cell_ft)),
                                          n_sec, steps_per_second)
    floor = (np.full(0, -np.inf) if alt_floor_ft is None
             else np.nan_to_num(np.asarray(alt_floor_ft, dtype=np.float64), nan=-np.inf))
    kernel = _fly_l1_still if w[W_ON] == 0.0 else _fly_l1_wind
    path = (np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]), cum,
            route.airspeed_fps, route.alt_ft, route.agl_ft, floor)
    limits = (float(route.arrive_s), cell, float(lo), float(hi), float(terrain_ahead_s),
              _climb_fps(model), capture, loiter)
    l1p = (float(gains.period_s), float(gains.damping), float(gains.lead_s),
           float(gains.turn_margin), float(gains.min_l1_ft), float(gains.turn_lag_s))
    rows, status, arrived = kernel(
        x0, path, n_sec, heights, limits, l1p, turn, (bool(stop_at_end), t0, cmd0), model.p,
        model.ap, model.schedule_flat, w, noise, int(steps_per_second), int(every),
        _method_id(method), (out, chi, v_out, h_out, vertex_s))
    traj = Trajectory(out[:rows], COLUMNS, int(status), 1.0 / steps_per_second)
    return RouteFlight(chi, v_out, h_out, traj, vertex_s, bool(arrived))


def _turn_table_at(turn, v: float) -> tuple[float, float]:
    """``(gain, rate_max)`` of the turn arrays at ``v`` (the kernel's interpolation)."""
    speeds, gains, rates = (t.tolist() for t in turn)
    if len(speeds) == 1 or v <= speeds[0]:
        return gains[0], rates[0]
    if v >= speeds[-1]:
        return gains[-1], rates[-1]
    k = 0
    while speeds[k + 1] < v:
        k += 1
    u = (v - speeds[k]) / (speeds[k + 1] - speeds[k])
    return gains[k] + u * (gains[k + 1] - gains[k]), rates[k] + u * (rates[k + 1] - rates[k])
