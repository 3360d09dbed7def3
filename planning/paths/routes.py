"""Coverage routes flown by the 6-DOF: survey grids over DRs, transits, a timed final leg.

The engine under the survey-grid planner (:mod:`planning.paths.survey`, SPEC §11) and the
final stage's information operators (:mod:`planning.paths.final.operators.replan`): given
where a path is at some second of its mission (its start, or its flown state at ``t0``), the
DRs to cover in order, and the cells already imaged, build a route —

- per DR, lanes along its longest extent (or across it, where turns beside an FR or the ROI's
  edge would cut them short), spaced by the outer footprint's width at the route's AGL less
  an overlap, outside the keep-out area (FRs grown by the margin, the ROI's edge strip), ends
  pulled back so the turn beyond them stays clear, an optional turnaround distance outside
  the DR, and only where the cells under the swath are not yet imaged;
- flown in skip order (consecutive lanes a turn diameter apart where possible), from the
  entry corner that makes the transits shortest;
- FR-free transits (the detour graph of :mod:`planning.paths.final.detours`);
- the final leg at the final point's altitude with *time to go*, after loiter loops where it
  would otherwise arrive early;

fit it to the time left (whole lanes dropped fairly across DRs when too long, denser passes
added when time is left), and fly it with the 6-DOF route follower
(:mod:`planning.flight.guidance`) into a final-stage genome that the decoder keeps as it is.
A plan that starts at ``t0`` continues the exact flown state there
(:func:`planning.flight.simulator.state_after`) and keeps the parent's commands before it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planning.flight.commands import COMMAND_PERIOD_S, TERRAIN_MARGIN_FT
from planning.flight.guidance import (
    LEAD_S,
    LOOKAHEAD_S,
    Route,
    RouteFlight,
    _climb_fps,
    fly_route,
)
from planning.flight.wind import Wind, ground_speed
from planning.objective.task import UavTask
from planning.paths.entries import grid_pattern, grid_patterns, route_patterns, transit_path
from planning.paths.final.chromosome import FinalLayout, decode, repair
from planning.paths.final.kinematics import KinState, TurnModel, steer
from planning.paths.lanes import Lane, lane_lines, sweep_direction
from planning.paths.loops import loops_at
from planning.paths.survey_area import SurveyArea
from planning.world.arrays import ScenarioArrays
from planning.world.scenario import SurveySettings

__all__ = ["GAIN_SHARE", "LOITER_RADIUS_TURNS", "DrSpec", "RouteContext", "RouteSpec",
           "RouteStart", "fit_grids", "fits_full_grid", "lane_agl_ft", "lanes_flown",
           "plan_genome", "route_of", "to_gain"]

#: Denser passes, in the order they are added: lanes halfway between the first pass's (a
#: footprint's best ring over the cells the first pass saw at its edge), then at the quarters.
#: A UAV with time to spare after the first (one DR in a long mission) flies them rather than
#: loiter loops.
_DENSER_PHASES = (1.0, 0.75, 1.25)
#: Loiter loops and the circle after the last waypoint, in tightest-turn radii.
LOITER_RADIUS_TURNS = 1.3
_MORE_AREA = 0.03  # a sweep direction covering this much more area wins
_REFIT = 4  # rounds of fitting a grid to the time
_FLOOR_ROUNDS = 6  # rounds of raising altitude floors until the decoder keeps them
_NEW_SHARE = 0.3  # a lane is flown where this share of the cells under its swath are new
#: A DR with at least this share of its cells still to gain (:func:`to_gain`) is worth a visit.
GAIN_SHARE = 0.15


@dataclass(frozen=True, eq=False)
class RouteStart:
    """Where a route begins: the mission's start, or a parent path's flown state at ``t0``.

    Attributes
    ----------
    t0 : int
        Mission second (a multiple of 5).
    position : numpy.ndarray
        ``(east, north)`` there.
    state : numpy.ndarray or None
        The 6-DOF's SI state there (None at the mission's start: trimmed flight).
    head : numpy.ndarray or None
        The parent genome whose commands before ``t0`` are kept (None at the start).
    covered : numpy.ndarray or None
        ``(M,)`` best value per DR cell imaged so far (the parent's, the team's); lanes are
        flown only where it leaves cells to improve.
    """

    t0: int
    position: np.ndarray
    state: np.ndarray | None = None
    head: np.ndarray | None = None
    covered: np.ndarray | None = None


def lane_agl_ft(min_agl_ft: float) -> float:
    """Lowest AGL a route's lanes hold: min AGL + the decoder's terrain margin + 20 ft.

    The final genome's decoder raises any altitude command lower than min AGL plus its
    terrain margin (:data:`planning.flight.commands.TERRAIN_MARGIN_FT`); 20 ft more keeps the
    lanes clear of that.
    """
    return min_agl_ft + TERRAIN_MARGIN_FT + 20.0


@dataclass(frozen=True, eq=False)
class RouteContext:
    """What every route of one UAV shares.

    Attributes
    ----------
    task : UavTask
    layout : FinalLayout
    area : SurveyArea
    turn : TurnModel
    flight_model : planning.flight.autopilot.ClosedLoopModel
    arrays : ScenarioArrays
    terrain : planning.world.terrain.Terrain
    settings : SurveySettings
    start : RouteStart
    """

    task: UavTask
    layout: FinalLayout
    area: SurveyArea
    turn: TurnModel
    flight_model: object
    arrays: ScenarioArrays
    terrain: object
    settings: SurveySettings
    start: RouteStart

    @property
    def agl_min(self) -> float:
        """Lowest route AGL (:func:`lane_agl_ft` of the layout's min AGL)."""
        return lane_agl_ft(self.layout.min_agl_ft)

    @property
    def typical_ground_ft(self) -> float:
        """Median terrain height (what a route's height is counted above)."""
        cached = self.__dict__.get("_ground")
        if cached is None:
            cached = float(np.median(self.arrays.heights_ft[::8, ::8]))
            object.__setattr__(self, "_ground", cached)
        return cached

    @property
    def tan_outer(self) -> float:
        """``tan`` of the outer ring's half angle."""
        return float(self.arrays.tan_half[-1])

    @property
    def wind(self) -> Wind:
        """The scenario's mean wind: routes are flown, timed and fitted in it."""
        return Wind(self.arrays.wind_east_fps, self.arrays.wind_north_fps)

    @property
    def wind_fps(self) -> tuple[float, float]:
        """The mean wind ``(east, north)`` [ft/s]."""
        return (self.arrays.wind_east_fps, self.arrays.wind_north_fps)

    @property
    def still(self) -> bool:
        """True in still air (every figure is today's, bit for bit)."""
        return self.arrays.wind_east_fps == 0.0 and self.arrays.wind_north_fps == 0.0

    def lane_s(self, lane: Lane, d: np.ndarray, speed: float) -> float:
        """Seconds of one lane and the U-turn after it, over the ground (:func:`_lane_s`)."""
        return _lane_s(self, lane.length_ft, len(lane.pieces), d, speed)

    def radius(self, speed: float) -> float:
        """Tightest turn radius at an airspeed (measured on the 6-DOF)."""
        return self.turn.turn_radius_ft(speed)

    def spacing(self, agl: float, factor: float = 1.0) -> float:
        """Lane spacing at an AGL: the outer footprint's width less the overlap.

        Times ``factor`` (:attr:`RouteSpec.spacing_factor`).
        """
        return 2.0 * agl * self.tan_outer * (1.0 - self.settings.overlap) * factor


@dataclass(frozen=True)
class RouteSpec:
    """How one route covers its DRs: airspeed, height, turnaround distance.

    Attributes
    ----------
    speed : float
        Airspeed of lanes (ft/s), and of transits unless ``transit_speed`` is given.
    agl : float
        Height above the terrain over lanes and transits (ft).
    lead : float
        Turnaround distance in turn radii (lanes begin and end that far outside the DR).
    transit_speed : float, optional
        Airspeed of the transits to each DR (ft/s). No information is gathered there, so a
        transit flown at the top of the range frees seconds for lanes (SPEC §15) whatever
        airspeed the lanes take. ``None``: ``speed``.
    spacing_factor : float
        Lanes this share of the outer footprint's spacing apart (:meth:`RouteContext.spacing`),
        in (0, 1]. Where the time allows more than one pass, one grid at a finer spacing
        gives more information than a first pass and part of a denser one in the same
        seconds: every cell is nearer a lane's centre line (SPEC §15).
    climb_share : float
        Share, in [0, 1], of the climb to the final point's altitude flown over the last
        lanes instead of on the final leg. Over new DR area the information per second does
        not depend on the height (SPEC §11), so lanes flown climbing still image while the
        seconds a final leg would spend circling to climb go to lanes; the cells under the
        climbing lanes hold less value (their cap falls as ``1 / agl``).
    efficient_drop : bool
        When the grids do not fit the time, drop the lanes with the least DR area per second
        first (of each DR's outermost two) rather than fairly across DRs
        (:func:`_drop_fairly`).
    route_entries : bool
        Every grid's entry corner chosen for the whole route's transits and turns
        (:func:`planning.paths.entries.route_patterns`) instead of DR by DR.
    """

    speed: float
    agl: float
    lead: float = 0.0
    transit_speed: float | None = None
    spacing_factor: float = 1.0
    climb_share: float = 0.0
    efficient_drop: bool = False
    route_entries: bool = False

    @property
    def transit(self) -> float:
        """The transits' airspeed (ft/s)."""
        return self.speed if self.transit_speed is None else self.transit_speed


# --------------------------------------------------------------------------- grids


@dataclass(frozen=True)
class DrSpec:
    """How one DR's lanes are flown, where it differs from the route's :class:`RouteSpec`.

    Attributes
    ----------
    speed : float
        The lanes' airspeed (ft/s).
    spacing_factor : float
        Lane spacing as a share of the outer footprint's (:attr:`RouteSpec.spacing_factor`).
    direction : int
        Which candidate lane direction (:func:`_directions`: 0 along the DR's longest
        extent, 1 across it, then along and across the mean wind); -1: the engine's choice.
    """

    speed: float
    spacing_factor: float = 1.0
    direction: int = -1


@dataclass
class _Grid:
    """One DR's lanes at one spacing, and which of them are flown."""

    k: int  # DR index (scenario order)
    spec: RouteSpec  # the lanes' airspeed, AGL and spacing
    d: np.ndarray  # unit lane direction (east, north)
    lanes: list[Lane]  # first pass, across-track order
    extra: list[Lane]  # denser passes (between the first pass's lanes), by _DENSER_PHASES
    keep: list[bool]
    keep_extra: list[bool]

    def flown(self) -> list[Lane]:
        first = [ln for ln, k in zip(self.lanes, self.keep, strict=True) if k]
        second = [ln for ln, k in zip(self.extra, self.keep_extra, strict=True) if k]
        return first + second

    @property
    def share(self) -> float:
        return sum(self.keep) / max(1, len(self.keep))


def _grid(ctx: RouteContext, k: int, spec: RouteSpec, direction: int = -1) -> _Grid:
    """DR ``k``'s lanes: along its longest extent, or across it where that covers more.

    Lane ends are pulled back where the turn beyond them would meet the keep-out area (an FR
    beside the DR, the ROI's edge): lanes across the DR keep their length there and may
    cover more of it, for more turns. The direction covering the larger area wins when it
    covers at least :data:`_MORE_AREA` more; otherwise the one with more area per second of
    lanes and turns. With cells imaged already, lanes keep only the stretches where the cells
    under their swath can still gain (:func:`_trim_to_new`). ``direction`` (an index into
    :func:`_directions`) fixes the direction instead.
    """
    area = ctx.area
    poly = area.dr_polygons[k]
    spacing = ctx.spacing(spec.agl, spec.spacing_factor)
    radius = ctx.radius(spec.speed)
    reach = radius + area.margin_ft
    lead = spec.lead * radius
    best = None
    d0 = sweep_direction(poly)
    candidates = _directions(ctx, d0)
    if direction >= 0:
        candidates = [candidates[direction % len(candidates)]]
    for d in candidates:
        first = lane_lines(poly, d, spacing, keep_out=area.keep_out, turn_reach_ft=reach,
                           lead_ft=lead)
        covered = sum(ln.length_ft for ln in first) * spacing
        if ctx.still:  # lane and turn lengths at one speed
            time = sum(ln.length_ft + math.pi * radius * len(ln.pieces) for ln in first)
        else:  # seconds over the ground, as feet at the airspeed
            time = spec.speed * sum(ctx.lane_s(ln, d, spec.speed) for ln in first)
        key = (covered, covered / max(time, 1.0))
        if best is None or _better_cover(key, best[0]):
            best = (key, d, first)
    _key, d, first = best
    if not first:  # the DR is too small or too close to the keep-out area: one lane anyway
        first = lane_lines(poly, d0, spacing, keep_out=area.keep_out, turn_reach_ft=0.0)
        d = d0
    extra = [ln for phase in _DENSER_PHASES
             for ln in lane_lines(poly, d, spacing, keep_out=area.keep_out, turn_reach_ft=reach,
                                  phase=phase, lead_ft=lead)]
    if ctx.start.covered is not None:
        first = _trim_to_new(ctx, first, d, spacing, spec.agl)
        extra = _trim_to_new(ctx, extra, d, spacing, spec.agl)
    return _Grid(k, spec, d, first, extra, [True] * len(first), [False] * len(extra))


def _directions(ctx: RouteContext, d0: np.ndarray) -> list[np.ndarray]:
    """Candidate lane directions: along the DR's longest extent and across it.

    In a mean wind also along the wind and across it, where those differ from the first two
    by 5° or more.
    """
    out = [d0, np.array([-d0[1], d0[0]])]
    if not ctx.still:
        w = np.asarray(ctx.wind_fps, dtype=np.float64)
        dw = w / np.hypot(*w)
        for d in (dw, np.array([-dw[1], dw[0]])):
            if all(abs(float(d @ c)) < math.cos(math.radians(5.0)) for c in out):
                out.append(d)
    return out


def _lane_s(ctx: RouteContext, length_ft: float, pieces: int, d: np.ndarray,
            speed: float) -> float:
    """Seconds of a lane flown either way along ``d`` and of its U-turns, in the mean wind.

    Lanes alternate direction, so a lane takes its length over the mean of the two ground
    speeds' inverses (the wind triangle, :func:`planning.flight.wind.ground_speed`). A U-turn
    takes ``π r / V`` through the air, during which the air carries the aircraft ``w_along π
    r / V`` along the lanes: beyond the downwind end (flown back against the wind) or back
    over the upwind one (a shorter way on); half of each, per turn. In still air: ``(length +
    π r · pieces) / V``.
    """
    r = ctx.radius(speed)
    turn = math.pi * r / speed
    if ctx.still:
        return (length_ft + math.pi * r * pieces) / speed
    e, n = ctx.wind_fps
    up, down = (ground_speed(speed, e, n, *d), ground_speed(speed, e, n, *(-d)))
    slow, fast = min(up, down), max(up, down)
    if slow <= 0.0:
        return math.inf
    drift = abs(e * d[0] + n * d[1]) * turn
    lane = 0.5 * length_ft * (1.0 / up + 1.0 / down)
    return lane + pieces * (turn + 0.5 * drift * (1.0 / slow - 1.0 / fast))


def _better_cover(a, b) -> bool:
    """Whether lanes covering ``a = (area, area per second)`` beat ``b``."""
    if a[0] > (1.0 + _MORE_AREA) * b[0]:
        return True
    if b[0] > (1.0 + _MORE_AREA) * a[0]:
        return False
    return a[1] > b[1]


def _trim_to_new(ctx: RouteContext, lanes: list[Lane], d: np.ndarray, spacing: float,
                 agl: float) -> list[Lane]:
    """Lanes cut to the stretches where the cells under the swath can still gain.

    A cell can gain when it holds less than half the inner ring's value at ``agl``. Along each
    piece, every cell's length is tested across the swath; a piece is kept from its first to
    its last stretch where at least :data:`_NEW_SHARE` of those cells can gain.
    """
    arr = ctx.arrays
    cov = ctx.start.covered
    rows, cols = arr.shape
    cell = arr.cell_ft
    want = _gain_below(arr, agl)
    n = np.array([-d[1], d[0]])
    across = np.linspace(-0.5 * spacing, 0.5 * spacing, max(3, int(spacing / cell) + 1))
    out = []
    for ln in lanes:
        pieces = []
        for p, q in ln.pieces:
            length = float(np.hypot(*(q - p)))
            m = max(2, int(length / cell) + 1)
            u = np.linspace(0.0, 1.0, m)
            pts = (p + u[:, None] * (q - p))[:, None, :] + across[None, :, None] * n
            i = np.clip((pts[..., 1] / cell).astype(np.int64), 0, rows - 1)
            j = np.clip((pts[..., 0] / cell).astype(np.int64), 0, cols - 1)
            idx = arr.dr_cell_index[i, j]
            inside = idx >= 0
            gain = inside & (cov[np.maximum(idx, 0)] < want)
            share = gain.sum(axis=1) / np.maximum(inside.sum(axis=1), 1)
            ok = np.flatnonzero(share >= _NEW_SHARE)
            if len(ok):
                pieces.append((p + u[ok[0]] * (q - p), p + u[ok[-1]] * (q - p)))
        pieces = [(a, b) for a, b in pieces if np.hypot(*(b - a)) > cell]
        if pieces:
            out.append(Lane(ln.offset_ft, np.asarray(pieces, dtype=np.float64)))
    return out


def _gain_below(arrays: ScenarioArrays, agl: float) -> float:
    """A cell holding less than this can still gain from a pass at ``agl``.

    Half the inner ring's value there.
    """
    return 0.5 * arrays.ring_weights[0] / max(agl, arrays.min_agl_ft)


def to_gain(arrays: ScenarioArrays, covered: np.ndarray, agl: float) -> np.ndarray:
    """``(K,)`` share of each DR's cells that a pass at ``agl`` would still improve.

    ``covered`` is the ``(M,)`` best value per DR cell imaged so far (a team map).
    """
    gain = np.bincount(arrays.dr_cell_region,
                       weights=(covered < _gain_below(arrays, agl)).astype(np.float64),
                       minlength=arrays.n_dr)
    return gain / np.maximum(arrays.dr_cell_counts, 1)


# --------------------------------------------------------------------------- routes


def _route(ctx: RouteContext, grids: list[_Grid], spec: RouteSpec, loops: int,
           timed: bool) -> tuple[Route, np.ndarray, int]:
    """The route of the grids flown in order, then the final leg; ``(route, points, i_final)``.

    ``timed``: the final leg (from the last lane to the final point, loops included) flies
    time to go; otherwise everything at the route's airspeed (to measure its time).
    """
    area, task = ctx.area, ctx.task
    pos = np.asarray(ctx.start.position, dtype=np.float64)
    final = np.asarray(task.final[:2], dtype=np.float64)
    pts = [pos[None]]
    transit = [np.zeros(1, dtype=bool)]  # per vertex: the segment ending there is a transit
    lane_speed = [np.full(1, spec.speed)]  # per vertex: the airspeed of the segment there
    gaps = [max(1, math.ceil(2.0 * ctx.radius(g.spec.speed)
                             / ctx.spacing(g.spec.agl, g.spec.spacing_factor))) for g in grids]
    chosen = (route_patterns(pos, [grid_patterns(g.flown(), gap) for g, gap in zip(
        grids, gaps, strict=True)], final, ctx.radius(spec.transit)) if spec.route_entries
        else None)
    for j, g in enumerate(grids):
        nxt = (area.dr_polygons[grids[j + 1].k].mean(axis=0) if j + 1 < len(grids) else final)
        pat = chosen[j] if chosen is not None else grid_pattern(g.flown(), gaps[j], pos, nxt)
        if not len(pat):
            continue
        to_grid = transit_path(area, pos, pat[0])
        pts += [to_grid, pat[1:]]
        transit += [np.ones(len(to_grid), dtype=bool), np.zeros(len(pat) - 1, dtype=bool)]
        lane_speed += [np.full(len(to_grid), spec.speed), np.full(len(pat) - 1, g.spec.speed)]
        pos = pat[-1]
    i_final = sum(len(p) for p in pts) - 1  # the final leg starts at this vertex
    leg = np.vstack([pos[None], transit_path(area, pos, final)])
    if loops > 0:
        looped = loops_at(area.free, leg, LOITER_RADIUS_TURNS * _loop_radius(ctx, spec), loops)
        if looped is not None:
            leg = looped
    pts.append(leg[1:])
    transit.append(np.zeros(len(leg) - 1, dtype=bool))
    lane_speed.append(np.full(len(leg) - 1, spec.speed))
    points = np.vstack(pts)
    keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-6])
    # vertex indices shift when duplicates go; recount the final leg's start
    i_final = int(np.count_nonzero(keep[:i_final + 1])) - 1
    points = points[keep]
    transit = np.concatenate(transit)[keep][1:]
    lane_speed = np.concatenate(lane_speed)[keep][1:]
    if len(points) < 2:  # already on the final point
        points = np.vstack([points, points[-1] + 1.0])
        transit = np.zeros(1, dtype=bool)
        lane_speed = np.full(1, spec.speed)
    n_seg = len(points) - 1
    i_final = min(i_final, n_seg - 1)
    speed = np.where(transit, spec.transit, lane_speed)
    alt = np.full(n_seg, np.nan)
    agl = np.full(n_seg, spec.agl)
    if timed:
        speed[i_final:] = np.nan
    alt[i_final:] = task.final[2]
    agl[i_final:] = ctx.agl_min
    if spec.climb_share > 0.0:  # climb from the vertex that far back along the lanes
        alt[_climb_from(points, i_final, spec.climb_share * _climb_s(ctx, spec)
                        * spec.speed):i_final] = task.final[2]
    return (Route(points, speed, alt, agl, arrive_s=task.mission_time_s if timed else math.nan),
            points, i_final)


def _climb_from(points: np.ndarray, i_final: int, distance_ft: float) -> int:
    """The vertex ``distance_ft`` back along the route from vertex ``i_final`` (or the start)."""
    seg = np.hypot(*np.diff(points[:i_final + 1], axis=0).T)
    back = np.cumsum(seg[::-1])
    return int(i_final - min(len(seg), int(np.searchsorted(back, distance_ft)) + 1))


def _fly(ctx: RouteContext, route: Route, duration: int, floor=None,
         stop_at_end: bool = False) -> RouteFlight:
    lo, hi = ctx.layout.airspeed_fps
    arr = ctx.arrays
    e, n, a = ctx.task.start
    start = ctx.start
    cmd0 = None
    if start.head is not None and start.t0 > 0:
        cmd0 = float(ctx.layout.heading(start.head)[start.t0 - 1])
    return fly_route(ctx.flight_model, route, east_ft=e, north_ft=n, alt_ft=a,
                     heading_rad=ctx.task.start_heading_rad,
                     airspeed_fps=ctx.task.start_airspeed_fps, duration_s=duration,
                     heights_ft=arr.heights_ft, cell_ft=arr.cell_ft, airspeed_range_fps=(lo, hi),
                     loiter_radius_ft=LOITER_RADIUS_TURNS * ctx.radius(hi), alt_floor_ft=floor,
                     stop_at_end=stop_at_end, state=start.state, t0_s=start.t0,
                     heading_cmd0_rad=cmd0, wind=ctx.wind)


def _assemble(ctx: RouteContext, flight: RouteFlight) -> np.ndarray:
    """The genome: the parent's commands before ``t0`` (if any), the flight's after."""
    layout, start = ctx.layout, ctx.start
    h, v, a = flight.heading_cmd_rad, flight.airspeed_cmd_fps, flight.alt_cmd_ft
    if start.head is not None and start.t0 > 0:
        b0 = start.t0 // COMMAND_PERIOD_S
        head = np.asarray(start.head, dtype=np.float64)
        h = np.concatenate([layout.heading(head)[:start.t0], h])
        v = np.concatenate([layout.airspeed(head)[:b0], v])
        a = np.concatenate([layout.altitude(head)[:b0], a])
    return repair(np.concatenate([h, v, a]), layout)


def plan_genome(ctx: RouteContext, route: Route) -> np.ndarray:
    """The final genome of ``route`` flown by the 6-DOF, kept as is by the decoder.

    The final stage's decoder raises altitude commands over the terrain under the
    dead-reckoned track (:func:`planning.paths.final.chromosome.decode`); heading commands
    are open loop, so a raised altitude would move the rest of the path. The route is flown
    again with those raised altitudes as floors until the decoder changes nothing (the floors
    only grow, a few rounds).
    """
    layout, t0 = ctx.layout, ctx.start.t0
    b0 = t0 // COMMAND_PERIOD_S
    floor = None
    for _ in range(_FLOOR_ROUNDS):
        flight = _fly(ctx, route, layout.n_steps - t0, floor)
        genome = _assemble(ctx, flight)
        decoded = decode(genome, layout, ctx.terrain).alt_cmd_ft
        raised = decoded > layout.altitude(genome)
        raised[:b0] = False  # the parent's own commands are not changed
        if not raised.any():
            break
        want = np.where(raised, decoded + 0.5, -np.inf)[b0:]
        floor = want if floor is None else np.maximum(floor, want)
    return genome


def _route_time(ctx: RouteContext, grids: list[_Grid], spec: RouteSpec,
                kinematic: bool) -> tuple[float, float]:
    """``(end, final-leg start)``: mission seconds of the grids flown at the route's airspeed.

    Measured on the 6-DOF route follower, or (``kinematic``) predicted with the calibrated
    kinematic model's pursuit (:func:`planning.paths.final.kinematics.steer`), a hundred
    times cheaper.
    """
    route, points, i_final = _route(ctx, grids, spec, 0, timed=False)
    t0 = ctx.start.t0
    span = int(2.5 * (ctx.task.mission_time_s - t0)) + 60
    if kinematic:
        st = ctx.start
        course = float(ctx.layout.heading(st.head)[t0 - 1]) if st.head is not None and t0 else (
            ctx.task.start_heading_rad)
        run = steer(ctx.turn, KinState(float(st.position[0]), float(st.position[1]), course,
                                       0.0, spec.speed), points, spec.speed, span,
                    lookahead_s=LOOKAHEAD_S, lead_s=LEAD_S, wind_fps=ctx.wind_fps)
        reach = np.searchsorted(run.progress, run.vertex_s - 1e-6)
        end = t0 + (run.seconds if run.arrived else math.inf)
        leg = t0 + float(reach[i_final]) if reach[i_final] < len(run.progress) else math.inf
        return float(end), float(leg)
    flight = _fly(ctx, route, span, stop_at_end=True)
    end = flight.vertex_s[-1]
    leg = flight.vertex_s[i_final]
    return (float(end) if np.isfinite(end) else math.inf,
            float(leg) if np.isfinite(leg) else math.inf)


def _climb_s(ctx: RouteContext, spec: RouteSpec) -> float:
    """Time the aircraft needs to climb from the route's height to the final altitude."""
    low = ctx.typical_ground_ft + spec.agl
    return max(0.0, ctx.task.final[2] - low) / _climb_fps(ctx.flight_model)


def _final_climb_s(ctx: RouteContext, spec: RouteSpec) -> float:
    """The part of that climb left to the final leg (:attr:`RouteSpec.climb_share`)."""
    return (1.0 - spec.climb_share) * _climb_s(ctx, spec)


def _drop_fairly(ctx: RouteContext, grids: list[_Grid], seconds: float,
                 efficient: bool = False) -> bool:
    """Drop whole lanes worth ``seconds`` of flight, fairly across DRs; False if none left.

    A lane is worth its seconds over the ground at its grid's airspeed, its U-turn included
    (:func:`_lane_s`). ``efficient`` (:attr:`RouteSpec.efficient_drop`): of every DR's two
    outermost lanes, the one with the least DR area per second goes first (a short lane is
    mostly its turn), wherever it is.
    """
    saved = 0.0
    while saved < seconds:
        extra = [(g, i) for g in grids for i, k in enumerate(g.keep_extra) if k]
        if extra:  # a denser pass goes before any lane of the first, the densest first
            g, _ = max(extra, key=lambda gi: (sum(gi[0].keep_extra), -gi[0].k))
            i = max(i for gg, i in extra if gg is g)
            g.keep_extra[i] = False
            saved += _lane_s(ctx, g.extra[i].length_ft, 1, g.d, g.spec.speed)
            continue
        open_ = [g for g in grids if sum(g.keep) > 1]
        if not open_:
            return False
        if efficient:
            g, i = min(((g, i) for g in open_ for i in _outermost(g)),
                       key=lambda gi: (_lane_rate(ctx, *gi), gi[0].k, gi[1]))
        else:
            g = max(open_, key=lambda g: (g.share, -g.k))
            kept = [i for i, k in enumerate(g.keep) if k]
            # outermost lane, from the side with more lanes left
            i = kept[-1] if len(kept) % 2 == 0 else kept[0]
        g.keep[i] = False
        saved += _lane_s(ctx, g.lanes[i].length_ft, 1, g.d, g.spec.speed)
    return True


def _outermost(g: _Grid) -> list[int]:
    kept = [i for i, k in enumerate(g.keep) if k]
    return sorted({kept[0], kept[-1]})


def _lane_rate(ctx: RouteContext, g: _Grid, i: int) -> float:
    """DR area per second of lane ``i`` of grid ``g``, its U-turn included."""
    ln = g.lanes[i]
    return (ln.length_ft * ctx.spacing(g.spec.agl, g.spec.spacing_factor)
            / _lane_s(ctx, ln.length_ft, 1, g.d, g.spec.speed))


def _add_passes(ctx: RouteContext, grids: list[_Grid], seconds: float) -> float:
    """Add denser-pass lanes worth at most ``seconds``, fairly; the seconds used.

    Only to grids at the full spacing (a finer grid is a denser pass already).
    """
    used = 0.0
    while True:
        todo = [g for g in grids if not all(g.keep_extra) and g.spec.spacing_factor == 1.0]
        if not todo:
            return used
        g = min(todo, key=lambda g: (sum(g.keep_extra) / max(1, len(g.extra)), g.k))
        i = g.keep_extra.index(False)
        cost = _lane_s(ctx, g.extra[i].length_ft, 1, g.d, g.spec.speed)
        if used + cost > seconds:
            return used
        g.keep_extra[i] = True
        used += cost


def fit_grids(ctx: RouteContext, drs, spec: RouteSpec, *, densify: bool,
              kinematic: bool = False,
              per_dr: dict[int, DrSpec] | None = None) -> tuple[list[_Grid], int]:
    """The grids of ``drs`` (in order) fitted to the time left; ``(grids, loiter loops)``.

    When the route is too long, whole lanes are dropped fairly (:func:`_drop_fairly`); with
    ``densify`` and a minute or more to spare, denser-pass lanes are added
    (:func:`_add_passes`). Then loiter loops make the final leg long enough for the time left
    at the middle of the airspeed range. ``kinematic`` times the route with the kinematic
    model instead of the 6-DOF (:func:`_route_time`). ``per_dr`` sets a DR's own lane airspeed,
    spacing and direction (:class:`DrSpec`; the others take ``spec``'s).
    """
    grids = [_grid_of(ctx, k, spec, (per_dr or {}).get(k)) for k in drs]
    budget = ctx.task.mission_time_s - ctx.settings.reserve_s
    for _ in range(_REFIT):
        end, leg = _route_time(ctx, grids, spec, kinematic)
        need = max(end, leg + _final_climb_s(ctx, spec))
        if need > budget:
            if not _drop_fairly(ctx, grids, need - budget, spec.efficient_drop):
                break
        elif densify and budget - need > 60.0 and _add_passes(
                ctx, grids, budget - need - 20.0) > 0:
            continue
        else:
            break
    end, leg = _route_time(ctx, grids, spec, kinematic)
    lo, hi = ctx.layout.airspeed_fps
    left = ctx.task.mission_time_s - leg
    leg_len = max(1.0, (end - leg) * spec.speed)
    loops = 0
    target = 0.5 * (lo + hi)
    ring = 2 * math.pi * LOITER_RADIUS_TURNS * _loop_radius(ctx, spec)
    while leg_len / max(left, 1.0) < 0.9 * target and loops < 50:  # too early: circle first
        loops += 1
        leg_len += ring
    return grids, loops


def _loop_radius(ctx: RouteContext, spec: RouteSpec) -> float:
    """The tightest turn radius at the airspeed loiter loops are flown at.

    The final leg flies time to go at about the middle of the airspeed range or faster
    (:func:`fit_grids` adds loops until it does), so loops drawn for slow lanes' tighter
    turns would be flown too fast to follow.
    """
    lo, hi = ctx.layout.airspeed_fps
    return ctx.radius(max(spec.speed, 0.5 * (lo + hi)))


def _grid_of(ctx: RouteContext, k: int, spec: RouteSpec, own: DrSpec | None) -> _Grid:
    """DR ``k``'s grid under the route's spec, or under its own lane settings."""
    if own is None:
        return _grid(ctx, k, spec)
    return _grid(ctx, k, RouteSpec(own.speed, spec.agl, spec.lead, spec.transit,
                                   own.spacing_factor), own.direction)


def fits_full_grid(ctx: RouteContext, drs, spec: RouteSpec) -> bool:
    """Whether every first-pass lane of ``drs`` fits the time left (6-DOF timing)."""
    grids = [_grid(ctx, k, spec) for k in drs]
    end, leg = _route_time(ctx, grids, spec, kinematic=False)
    return (max(end, leg + _final_climb_s(ctx, spec))
            <= ctx.task.mission_time_s - ctx.settings.reserve_s)


def route_of(ctx: RouteContext, grids: list[_Grid], spec: RouteSpec, loops: int):
    """The timed route of fitted grids: ``(route, waypoints)``."""
    route, points, _ = _route(ctx, grids, spec, loops, timed=True)
    return route, points


def lanes_flown(grids: list[_Grid]) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """``(lanes flown, lanes of a full first pass)`` per grid."""
    return (tuple(sum(g.keep) + sum(g.keep_extra) for g in grids),
            tuple(len(g.lanes) for g in grids))
