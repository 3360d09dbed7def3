"""Fly the 6-DOF along a route of waypoints: a pursuit guidance law on the autopilot.

An autopilot in the field (ArduPilot, PX4) is given waypoints, not a heading per second; it
tracks the line between them with a lateral guidance law (L1 / pure pursuit) and holds the
altitude and airspeed each waypoint asks for. :func:`fly_route` does the same on this
project's aircraft and autopilot: every second it projects the simulated aircraft on the
route (forward only, :mod:`planning.flight.pursuit`) and commands the course toward a carrot
:data:`LOOKAHEAD_S` seconds of flight ahead; every 5 s it sets the airspeed and altitude
commands of the segment it is on. The commands are exactly those of a path of the GA stages
(one heading per 1 s, airspeed and altitude per 5 s, §5.1-5.2), rounded to the genome's
``float32``, and the flight is the one :func:`planning.flight.simulator.simulate` gives for
them (the per-second step is the simulator's own), so a route becomes a path that is flown
and scored like any other.

A segment's altitude is ``max(alt_ft, terrain floor + agl_ft)`` (either may be NaN): terrain
following, or an absolute altitude (the final point's), or both. The terrain floor looks
:data:`TERRAIN_AHEAD_S` seconds of flight ahead along the route and counts on
:data:`CLIMB_SHARE` of the altitude loop's climb rate: a hill ahead is met at the AGL
because the climb starts early enough (``_terrain_floor``). A segment's airspeed is its own,
or, where it is NaN, *time to go*: the length left to the end of the route over the time left to
``arrive_s`` (clipped to the commandable range), so the route ends on time; in a mean wind
that length over time is a ground speed, and the airspeed command is the one that makes it
good along the commanded course (``|g c - w|``, the wind triangle solved for the air speed).
After the last waypoint the aircraft circles it (radius :data:`LOITER_TURNS` of its tightest
turn) until the flight ends; on a timed route (``arrive_s``) the circle is drawn for the
airspeed it arrived at (the radius scaled by ``(v / v_max)^2``): an early arrival has flown
time to go at the bottom of the range, and circles as close to the final point as it can.

Used by the survey-grid planner (:mod:`planning.paths.survey`) and by the exported mission's
check, which re-flies a ground station's waypoint list.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from planning.flight.autopilot import ClosedLoopModel
from planning.flight.commands import COMMAND_PERIOD_S
from planning.flight.dynamics import (
    X_PE,
    X_PHI,
    X_PN,
    X_PSI,
    X_THETA,
    X_U,
    X_V,
    X_W,
    _relative_velocity,
)
from planning.flight.pursuit import _point_at, _project, _wrap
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
from planning.world.terrain import bilinear_height

__all__ = ["CLIMB_SHARE", "LEAD_S", "LOITER_TURNS", "LOOKAHEAD_S", "TERRAIN_AHEAD_S", "Route",
           "RouteFlight", "fly_route"]

#: The carrot runs this many seconds of flight ahead of the aircraft's projection.
LOOKAHEAD_S = 3.0
#: Guidance plans from the position this many seconds ahead (the command's hold and lag).
LEAD_S = 1.0
#: Terrain following looks this far ahead along the route (the altitude loop climbs slowly).
TERRAIN_AHEAD_S = 60.0
#: Share of the altitude loop's climb rate the terrain following counts on.
CLIMB_SHARE = 0.8
#: After the last waypoint the aircraft circles it at this many tightest-turn radii.
LOITER_TURNS = 1.2
#: Time constant of the wind estimate that time to go flies in gusts (:func:`_wind_estimate`).
WIND_ESTIMATE_S = 5.0


@dataclass(frozen=True, eq=False)
class Route:
    """Waypoints and what to hold between them.

    Parameters
    ----------
    points_ft : array_like
        ``(k, 2)`` waypoints ``(east, north)``, ``k >= 2``, flown in order.
    airspeed_fps : array_like
        ``(k - 1,)`` airspeed on each segment; NaN = time to go (module docstring).
    alt_ft : array_like
        ``(k - 1,)`` altitude (above the datum) to hold on each segment, or a floor under the
        terrain following; NaN = none.
    agl_ft : array_like
        ``(k - 1,)`` height above the terrain ahead to hold on each segment; NaN = none.
    arrive_s : float
        When the route should end (the time-to-go segments aim at it); NaN = no time.

    Raises
    ------
    ValueError
        On a wrong shape, non-finite waypoints, a segment with neither altitude nor AGL, or
        a time-to-go segment without ``arrive_s``.
    """

    points_ft: np.ndarray
    airspeed_fps: np.ndarray
    alt_ft: np.ndarray
    agl_ft: np.ndarray
    arrive_s: float = math.nan

    def __post_init__(self):
        p = np.ascontiguousarray(self.points_ft, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2 or not np.isfinite(p).all():
            raise ValueError("route: points_ft must be (k >= 2, 2) finite (east, north)")
        segs = []
        for name in ("airspeed_fps", "alt_ft", "agl_ft"):
            a = np.ascontiguousarray(np.broadcast_to(getattr(self, name), (len(p) - 1,)),
                                     dtype=np.float64).copy()
            if np.isinf(a).any():
                raise ValueError(f"route: {name} must be finite or NaN")
            segs.append(a)
        v, alt, agl = segs
        if (np.isnan(alt) & np.isnan(agl)).any():
            k = int(np.flatnonzero(np.isnan(alt) & np.isnan(agl))[0])
            raise ValueError(f"route: segment {k} has neither an altitude nor an AGL")
        if np.isnan(v).any() and not math.isfinite(self.arrive_s):
            raise ValueError("route: a time-to-go segment (NaN airspeed) needs arrive_s")
        object.__setattr__(self, "points_ft", p)
        object.__setattr__(self, "airspeed_fps", v)
        object.__setattr__(self, "alt_ft", alt)
        object.__setattr__(self, "agl_ft", agl)
        object.__setattr__(self, "arrive_s", float(self.arrive_s))

    @property
    def length_ft(self) -> float:
        """Length of the polyline."""
        return float(np.hypot(*np.diff(self.points_ft, axis=0).T).sum())

    def above(self, agl_ft: float) -> Route:
        """The route with a floor of ``agl_ft`` over the terrain ahead on every segment.

        An autopilot's minimum height above the terrain (terrain following as a floor): the
        segments' altitudes are held where they are higher, so a mission planned close to
        its lowest AGL keeps a guard against the altitude loop's excursions in gusts.
        """
        agl = np.where(np.isnan(self.agl_ft), agl_ft, np.maximum(self.agl_ft, agl_ft))
        return Route(self.points_ft, self.airspeed_fps, self.alt_ft, agl, arrive_s=self.arrive_s)

    def on_time(self, arrive_s: float, window_s: float) -> Route:
        """The route whose last ``window_s`` of flight fly time to go to ``arrive_s``.

        A required time of arrival, as a flight management system flies one: the segments
        that begin within ``window_s`` of the end (timed at their own airspeeds; the last one
        at least) take the airspeed that makes the rest of the route good by ``arrive_s``, so
        the along-track error gusts pile up over a long mission is flown off before the final
        point rather than found there.
        """
        v = self.airspeed_fps.copy()
        seg = np.hypot(*np.diff(self.points_ft, axis=0).T)
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = np.where(np.isnan(v), 0.0, seg / v)
        from_end = np.cumsum(dt[::-1])[::-1]  # seconds from each segment's start to the end
        late = from_end <= window_s
        late[-1] = True
        v[late] = np.nan
        return Route(self.points_ft, v, self.alt_ft, self.agl_ft, arrive_s=arrive_s)


@dataclass(frozen=True, eq=False)
class RouteFlight:
    """A route flown by the 6-DOF.

    Attributes
    ----------
    heading_cmd_rad : numpy.ndarray
        ``(N,)`` heading command per second (continuous; float32 values).
    airspeed_cmd_fps, alt_cmd_ft : numpy.ndarray
        ``(ceil(N / 5),)`` commands per 5 s (float32 values).
    trajectory : Trajectory
        The flight (same samples as :func:`~planning.flight.simulator.simulate` of the
        commands).
    vertex_s : numpy.ndarray
        ``(k,)`` second at which each waypoint was passed (NaN if never).
    arrived : bool
        Whether the last waypoint was reached.
    """

    heading_cmd_rad: np.ndarray
    airspeed_cmd_fps: np.ndarray
    alt_cmd_ft: np.ndarray
    trajectory: Trajectory
    vertex_s: np.ndarray
    arrived: bool


@njit(cache=True, error_model="numpy")
def _terrain_floor(heights, cell_ft, x, y, cum, seg, s, reach, east, north, climb_per_ft):
    """Lowest altitude from which the terrain ahead can still be cleared, less the AGL.

    Over the aircraft and the route from arc length ``s`` to ``s + reach``: the highest
    ``terrain(p) - climb_per_ft * d(p)``, with ``d`` the distance along the route to ``p``
    and ``climb_per_ft`` the climb the altitude loop makes per foot flown. Holding this
    (plus the AGL) reaches every point ahead at the AGL or above.
    """
    top = bilinear_height(heights, cell_ft, east, north)
    n = int(reach / max(cell_ft, reach / 400.0)) + 1
    for i in range(n + 1):
        d = reach * i / n
        px, py = _point_at(x, y, cum, seg, s + d)
        h = bilinear_height(heights, cell_ft, px, py) - climb_per_ft * d
        if h > top:
            top = h
    return top


@njit(inline="always")
def _block_commands(k, seg, s_proj, cmd, east, north, speed, path, limits, wind_ne, windy,
                    heights, v_out, h_out):
    """The airspeed and altitude commands of the 5 s block starting at second ``k``.

    The segment's airspeed, or time to go (the rest of the route in the time left, made good
    in the mean wind), clipped to the range; the altitude the terrain ahead plus the
    segment's AGL, or its altitude, or the block's floor, whichever is highest; both rounded
    to ``float32`` feet as the genome holds them, written to ``v_out``/``h_out`` and returned.
    ``path`` is the route's ``(x, y, cum, seg_v, seg_alt, seg_agl, h_floor)``, ``limits``
    ``(arrive_s, cell_ft, v_lo, v_hi, terrain_s, climb, t0, ahead_ft, progress)``;
    ``east``/``north`` where the terrain ahead is looked for. ``s_proj`` is the projection of
    the point the follower steers from, ``ahead_ft`` ahead of the aircraft: time to go counts
    the route left from the aircraft itself, so that it is the aircraft, not that point,
    which reaches the route's end at ``arrive_s``; and it counts it as flown: ``progress`` is
    the route's length made per foot of flight lately (:func:`_progress`; above 1 where the
    aircraft flies loops inside their polygon). ``wind_ne`` is the wind ``(east, north)`` [ft/s]
    the ground speed is made good in (:func:`_wind_estimate`).
    """
    x, y, cum, seg_v, seg_alt, seg_agl, h_floor = path
    arrive_s, cell_ft, v_lo, v_hi, terrain_s, climb, t0, ahead_ft, progress = limits
    nv = x.shape[0]
    j = min(seg, nv - 2)
    v = seg_v[j]
    if math.isnan(v):  # time to go: the rest of the route, as it is flown, in the time left
        left = arrive_s - (t0 + k)
        v = v_hi if left <= 1.0 else ((cum[nv - 1] - s_proj) / progress + ahead_ft) / left
        if windy and left > 1.0:  # that is a ground speed: the airspeed making it good
            v = math.hypot(v * math.sin(cmd) - wind_ne[0], v * math.cos(cmd) - wind_ne[1])
    v = min(max(v, v_lo), v_hi)
    alt = seg_alt[j]
    agl = seg_agl[j]
    h = -math.inf
    if not math.isnan(agl):
        h = agl + _terrain_floor(heights, cell_ft, x, y, cum, seg, s_proj,
                                 terrain_s * speed, east, north, climb / speed)
    if not math.isnan(alt) and alt > h:
        h = alt
    b = k // COMMAND_PERIOD_S
    if b < h_floor.shape[0] and h_floor[b] > h:
        h = h_floor[b]
    v_ft = np.float32(v)
    h_ft = np.float32(h)
    v_out[b] = v_ft
    h_out[b] = h_ft
    return v_ft, h_ft


@njit(inline="always")
def _wind_estimate(est, x, wind, gusty):
    """The wind ``(east, north)`` [ft/s] time to go makes its ground speed good in; updates ``est``.

    In still air and a steady mean wind ``est`` holds the mean wind as it was set. In gusts it
    is what an autopilot's wind estimator gives: the velocity over the ground (GPS) less the
    velocity through the air (air data, rotated to the ground by the attitude), low-passed
    with a :data:`WIND_ESTIMATE_S` time constant — so a gust that lasts (Dryden gusts are
    correlated over tens of seconds) is flown off by the required time of arrival at once
    instead of being found at the final point.
    """
    if gusty:
        ur, vr, wr = _relative_velocity(x, wind)
        we, wn = _body_to_ne(x, x[X_U] - ur, x[X_V] - vr, x[X_W] - wr)
        a = 1.0 / WIND_ESTIMATE_S
        est[0] += a * (we * FT_PER_M - est[0])
        est[1] += a * (wn * FT_PER_M - est[1])
    return est


@njit(inline="always")
def _body_to_ne(x, u, v, w):
    """``(east, north)`` components of the body-axes vector ``(u, v, w)`` of the state ``x``."""
    sp, cp = math.sin(x[X_PHI]), math.cos(x[X_PHI])
    st, ct = math.sin(x[X_THETA]), math.cos(x[X_THETA])
    ss, cs = math.sin(x[X_PSI]), math.cos(x[X_PSI])
    vn = ct * cs * u + (sp * st * cs - cp * ss) * v + (cp * st * cs + sp * ss) * w
    ve = ct * ss * u + (sp * st * ss + cp * cs) * v + (cp * st * ss - sp * cs) * w
    return ve, vn


@njit(inline="always")
def _progress(track, k, s_proj, east, north, arrived):
    """The route's length made per foot flown (smoothed over the 5 s blocks); updates ``track``.

    ``track`` is ``(odometer, last east, last north, s at the block's start, odometer
    there, ratio)``; called every second before the block's commands, it returns the ratio
    the time to go divides the route left by (1 at the start and where nothing was flown).
    """
    if k > 0:
        track[0] += math.hypot(east - track[1], north - track[2])
    track[1] = east
    track[2] = north
    if k % COMMAND_PERIOD_S == 0 and not arrived:
        flown = track[0] - track[4]
        if k > 0 and flown > 1.0:
            r = min(max((s_proj - track[3]) / flown, 0.5), 2.0)
            track[5] = 0.5 * (track[5] + r)
        track[3] = s_proj
        track[4] = track[0]
    return track[5]


@njit(inline="always")
def _hold_commands(chi_out, v_out, h_out, cmd, k_from, n_sec, block):
    """The flight stops at second ``k_from``: later commands repeat the last ones."""
    for q in range(k_from, n_sec):
        chi_out[q] = cmd
    for q in range(block + 1, v_out.shape[0]):
        v_out[q] = v_out[block]
        h_out[q] = h_out[block]


@njit(inline="always")
def _route(x0, path, n_sec, heights, limits, start, P, A, S, wind0, windy, noise, n_sub,
           sample_every, method, outs):
    """Kernel body of :func:`fly_route`; returns ``(rows, status, arrived)``.

    ``path`` is ``(x, y, cum, seg_v, seg_alt, seg_agl, h_floor)``, ``limits`` ``(arrive_s,
    cell_ft, v_lo, v_hi, lookahead_s, lead_s, terrain_s, climb, capture_ft, loiter_ft)``,
    ``start`` ``(stop_at_end, t0, cmd0)``, ``outs`` ``(out, chi_out, v_out, h_out,
    vertex_s)`` (grouped: an inlined call takes few arguments).

    Every second: position and course of the aircraft, forward-only projection, carrot,
    heading command (continuous, rounded to float32); every 5 s the segment's airspeed (or
    time to go) and altitude (terrain ahead + AGL, or the segment's altitude, whichever is
    higher), rounded to float32 in feet as the genome holds them; then one second of the
    simulator's closed loop (in the wind ``wind0``, gusts from ``noise``; the course commands
    are made good in the mean wind by the simulator's course loop). The flight starts at
    second ``t0`` (a multiple of 5) of a mission: its samples carry the mission's time, and
    time to go counts from there; ``cmd0`` is the heading command before it (continuity).
    """
    x, y, cum = path[0], path[1], path[2]
    (arrive_s, cell_ft, v_lo, v_hi, lookahead_s, lead_s, terrain_s, climb, capture_ft,
     loiter_ft) = limits
    stop_at_end, t0, cmd0 = start
    out, chi_out, v_out, h_out, vertex_s = outs
    state = x0.copy()
    wind = wind0.copy()
    work, clock = _workspace(x0.shape[0])
    clock[1] = t0 * n_sub
    if t0 > 0:  # the energy of the first step counts from the state's own (no jump from 0)
        clock[4] = math.inf
    kk = work[1]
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
        if k == 0:
            course = cmd0 if t0 > 0 else state[X_PSI]
        else:
            course = math.atan2(kk[X_PE], kk[X_PN])
        speed = max(v_ft, 1.0)
        # lead: plan from where the aircraft will be when the command takes hold
        east += lead_s * speed * math.sin(course)
        north += lead_s * speed * math.cos(course)
        if not arrived:
            s_proj, seg = _project(x, y, cum, seg, east, north, s_proj, 3.0 * speed + capture_ft)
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
        if arrived:  # circle the last waypoint: carrot ahead on the circle, clockwise
            cx0 = x[nv - 1]
            cy0 = y[nv - 1]
            theta = math.atan2(east - cx0, north - cy0)
            theta += lookahead_s * speed / loiter_ft
            tx = cx0 + loiter_ft * math.sin(theta)
            ty = cy0 + loiter_ft * math.cos(theta)
        else:
            tx, ty = _point_at(x, y, cum, seg, s_proj + lookahead_s * speed)
        bearing = math.atan2(tx - east, ty - north)
        cmd = np.float32(cmd + _wrap(bearing - cmd))
        chi_out[k] = cmd
        chi_c = cmd
        progress = _progress(track, k, s_proj, state[X_PE] * FT_PER_M,
                             state[X_PN] * FT_PER_M, arrived)
        if k % COMMAND_PERIOD_S == 0:
            v_ft, h_ft = _block_commands(k, seg, s_proj, cmd, east, north, speed, path,
                                         (arrive_s, cell_ft, v_lo, v_hi, terrain_s, climb, t0,
                                          lead_s * speed, progress),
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
def _fly_route(x0, x, y, cum, seg_v, seg_alt, seg_agl, arrive_s, n_sec, heights, cell_ft,
               v_lo, v_hi, lookahead_s, lead_s, terrain_s, climb, capture_ft, loiter_ft, P, A,
               S, wind0, noise, n_sub, sample_every, method, h_floor, stop_at_end, t0, cmd0,
               out, chi_out, v_out, h_out, vertex_s):
    """:func:`_route` in still air (the simulator's still-air step)."""
    return _route(x0, (x, y, cum, seg_v, seg_alt, seg_agl, h_floor), n_sec, heights,
                  (arrive_s, cell_ft, v_lo, v_hi, lookahead_s, lead_s, terrain_s, climb,
                   capture_ft, loiter_ft), (stop_at_end, t0, cmd0), P, A, S, wind0, False,
                  noise, n_sub, sample_every, method, (out, chi_out, v_out, h_out, vertex_s))


@njit(cache=True, error_model="numpy")
def _fly_route_wind(x0, x, y, cum, seg_v, seg_alt, seg_agl, arrive_s, n_sec, heights,
                    cell_ft, v_lo, v_hi, lookahead_s, lead_s, terrain_s, climb, capture_ft,
                    loiter_ft, P, A, S, wind0, noise, n_sub, sample_every, method, h_floor,
                    stop_at_end, t0, cmd0, out, chi_out, v_out, h_out, vertex_s):
    """:func:`_route` in wind (compiled on first use)."""
    return _route(x0, (x, y, cum, seg_v, seg_alt, seg_agl, h_floor), n_sec, heights,
                  (arrive_s, cell_ft, v_lo, v_hi, lookahead_s, lead_s, terrain_s, climb,
                   capture_ft, loiter_ft), (stop_at_end, t0, cmd0), P, A, S, wind0, True,
                  noise, n_sub, sample_every, method, (out, chi_out, v_out, h_out, vertex_s))


def fly_route(model: ClosedLoopModel, route: Route, *, east_ft: float, north_ft: float,
              alt_ft: float, heading_rad: float, airspeed_fps: float, duration_s: int,
              heights_ft: np.ndarray, cell_ft: float,
              airspeed_range_fps: tuple[float, float] | None = None,
              lookahead_s: float = LOOKAHEAD_S, lead_s: float = LEAD_S,
              terrain_ahead_s: float = TERRAIN_AHEAD_S,
              loiter_radius_ft: float, capture_ft: float | None = None,
              alt_floor_ft: np.ndarray | None = None, stop_at_end: bool = False,
              state: np.ndarray | None = None, t0_s: int = 0,
              heading_cmd0_rad: float | None = None, sample_dt_s: float = 0.1,
              steps_per_second: int = DEFAULT_STEPS_PER_SECOND,
              method: str = DEFAULT_METHOD, wind: Wind | None = None,
              gust_noise: np.ndarray | None = None) -> RouteFlight:
    """Fly ``route`` from trimmed level flight for ``duration_s`` seconds (module docstring).

    Parameters
    ----------
    model : ClosedLoopModel
    route : Route
    east_ft, north_ft, alt_ft, heading_rad, airspeed_fps : float
        Start state (trimmed level flight, as :func:`~planning.flight.simulator.simulate`).
    duration_s : int
        Length of the flight (heading commands).
    heights_ft : numpy.ndarray
        ``(rows, cols)`` terrain at cell centres, for the terrain following.
    cell_ft : float
    airspeed_range_fps : tuple of float, optional
        Commandable airspeeds (default: the model's trimmed envelope).
    lookahead_s : float
        Carrot distance in seconds of flight.
    terrain_ahead_s : float
        Terrain-following look-ahead in seconds of flight.
    capture_ft : float, optional
        The last waypoint counts as reached this far before it along the route (default one
        second of flight at the top speed).
    loiter_radius_ft : float
        Radius of the circle flown after the last waypoint (e.g. :data:`LOITER_TURNS` times
        the tightest turn at the top speed, as the calibrated turn model gives it); on a timed
        route scaled to the airspeed of the arrival (module docstring).
    alt_floor_ft : numpy.ndarray, optional
        ``(ceil(N / 5),)`` lowest altitude command per 5 s block (NaN: none); e.g. what a
        decoder's terrain check would raise the commands to, so that the commands are kept
        as they are.
    stop_at_end : bool
        Stop the flight when the last waypoint is reached (to time a route; the commands
        after it repeat the last ones).
    state : numpy.ndarray, optional
        Continue a flight from this SI closed-loop state
        (:func:`planning.flight.simulator.state_after`) instead of trimmed level flight at
        the start position (which is then ignored).
    t0_s : int
        Mission second of ``state`` (a multiple of 5, so the 5 s commands keep their blocks);
        samples carry the mission's time and ``route.arrive_s`` is a mission time.
    heading_cmd0_rad : float, optional
        The heading command before ``t0_s`` (default: the state's yaw); the new commands
        continue it without a jump of 2π.
    sample_dt_s, steps_per_second, method
        As :func:`~planning.flight.simulator.simulate`.
    wind, gust_noise : optional
        As :func:`~planning.flight.simulator.simulate` (the gusts' height above ground over
        ``heights_ft``; gusts only for a flight from the start). A continued flight's
        ``state`` must come from the same mean wind.

    Returns
    -------
    RouteFlight

    Raises
    ------
    ValueError
        On a start outside the envelope, a non-positive duration or a bad airspeed range.

    Notes
    -----
    The guidance and the flight run in one numba kernel (``_fly_route``).
    """
    n_sec = int(duration_s)
    if n_sec < 1:
        raise ValueError(f"duration_s: must be >= 1, got {duration_s}")
    lo, hi = model.envelope_fps if airspeed_range_fps is None else airspeed_range_fps
    env_lo, env_hi = model.envelope_fps
    if not (env_lo - 1e-6 <= lo <= hi <= env_hi + 1e-6):
        raise ValueError(f"airspeed_range_fps {lo, hi} is outside the envelope "
                         f"[{env_lo:.2f}, {env_hi:.2f}] ft/s")
    every = _steps(model, steps_per_second, sample_dt_s)
    t0 = int(t0_s)
    if t0 < 0 or t0 % COMMAND_PERIOD_S:
        raise ValueError(f"t0_s: must be a multiple of {COMMAND_PERIOD_S} s, got {t0_s}")
    if wind is not None and wind.gusty and (state is not None or t0 > 0):
        raise ValueError("fly_route: gusts only from the start (a continued flight would need "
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
    kernel = _fly_route if w[W_ON] == 0.0 else _fly_route_wind
    rows, status, arrived = kernel(
        x0, np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]), cum,
        route.airspeed_fps, route.alt_ft, route.agl_ft, float(route.arrive_s), n_sec, heights,
        cell, float(lo), float(hi), float(lookahead_s), float(lead_s),
        float(terrain_ahead_s), _climb_fps(model), capture, float(loiter), model.p, model.ap,
        model.schedule_flat, w, noise, int(steps_per_second), int(every), _method_id(method),
        floor, bool(stop_at_end), t0, cmd0, out, chi, v_out, h_out, vertex_s)
    traj = Trajectory(out[:rows], COLUMNS, int(status), 1.0 / steps_per_second)
    return RouteFlight(chi, v_out, h_out, traj, vertex_s, bool(arrived))



@dataclass(frozen=True)
class _Grid:
    """Terrain heights and cell size in the shape :func:`flight_wind` reads."""

    heights_ft: np.ndarray
    cell_ft: float


def _climb_fps(model: ClosedLoopModel) -> float:
    """The climb rate the terrain following counts on (a share of the altitude loop's limit)."""
    from planning.flight.autopilot import A_CLIMB

    return CLIMB_SHARE * float(model.ap[A_CLIMB]) * FT_PER_M
