"""Re-planning the rest of a mission from flown states when regions pop up (SPEC §14).

The pieces :mod:`planning.objective.replan` puts together at each event time:

- :func:`world_at`: the regions as they are after the events up to a time, as a scenario of
  their own (``dataclasses.replace`` on the frozen scenario's regions) with its arrays (DR
  cell rasters, FR rasters) and its :class:`~planning.paths.survey_area.SurveyArea` (the keep-out
  area and detour graph of the FRs present);
- :func:`reassign`: which DRs each UAV still images (the rule below);
- :func:`replan_route`: a route-engine route from a UAV's state (lanes over area still to
  gain, FR-free transits, the final point on time), led by an escape leg where the UAV is
  inside an FR;
- :func:`splice_route`: the flown mission up to the switch followed by the new route, one
  :class:`~planning.flight.guidance.Route` for the follower.

Re-assignment rule (deterministic): a DR is *open* while less than :data:`DONE_SHARE` of its
cells hold any image in the team's executed coverage; a removed DR is dropped, a DR imaged
already is dropped. Each UAV keeps its own open DRs in their order (the mTSP's balance made
at the start). Each pop-up DR (in event order) then goes where it leaves the most slack: for
every UAV, the cheapest insertion into its list is found (the added straight-line distance
at the transit airspeed plus the DR's imaging time, ``area / (spacing · lane airspeed)``),
and the UAV whose remaining time less its estimated route time is largest after the
insertion takes it (ties: the UAV first in scenario order). Then, while a UAV given a pop-up
has an estimate above its remaining time, its last open DR moves to the UAV that keeps the
most slack after taking it, if that slack is positive (at most once per DR). A UAV given no
pop-up keeps its DRs as they are: the estimate is coarse, the run's plan made them fit. The
route engine fits whatever is assigned to the time left (lanes dropped fairly, loiter loops
dropped where the route would end late), so an over-full UAV still aims to end on time.

A UAV whose DRs did not change and whose old plan's rest, flown from its state in the mean
wind, keeps out of the FRs present and ends on its final point keeps that plan
(:meth:`planning.objective.replan.FlyTask._still_good`); the others are re-planned.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import nearest_points

from planning.flight.guidance import Route

__all__ = ["DONE_SHARE", "World", "reassign", "replan_route", "rest_of", "splice_route",
           "wider", "world_at"]

#: A DR counts as imaged when this share of its cells hold an image in the team's coverage.
DONE_SHARE = 0.9
_ESCAPE_EXTRA_FT = 50.0  # the escape point lies this far beyond the FR's grown outline
_FIT_TRIES = 3  # fits of a route that ends late
_LOOP_TRIES = 4  # loiter-loop counts tried per fit
_ON_TIME_SHARE = 0.75  # of the final tolerance a re-planned route may miss in the mean wind


@dataclass(frozen=True, eq=False)
class World:
    """The regions as they are from ``t_s`` on (after every event up to it).

    Attributes
    ----------
    t_s : float
        The event time (0 for the scenario's own regions).
    scenario : planning.world.scenario.Scenario
        The scenario with those regions.
    arrays : planning.world.arrays.ScenarioArrays
    area : planning.paths.survey_area.SurveyArea
    dr_ids, fr_ids : tuple of str
        Region ids in the arrays' order.
    popups : tuple of str
        Ids of the regions that popped up at ``t_s``.
    """

    t_s: float
    scenario: object
    arrays: object
    area: object
    dr_ids: tuple
    fr_ids: tuple
    popups: tuple = ()

    @property
    def fr_polygons(self) -> tuple:
        """The FR polygons present, arrays' order."""
        return tuple(r.polygon for r in self.scenario.regions.forbidden)


def world_at(scenario, schedule, t_s: float, turn, *, popups=()) -> World:
    """The :class:`World` of ``scenario`` after the events of ``schedule`` up to ``t_s``.

    Parameters
    ----------
    scenario : planning.world.scenario.Scenario
    schedule : scenarios.events.EventSchedule
    t_s : float
    turn : planning.paths.final.kinematics.TurnModel
        The calibrated turn model (the detour margin's pursuit share).
    popups : sequence of str
        Ids of the regions added at ``t_s`` (reported).
    """
    from planning.paths.final.problem import detour_margin_ft
    from planning.paths.survey_area import build_survey_area
    from planning.world.arrays import build_scenario_arrays

    desired, forbidden = schedule.regions_at(scenario, t_s)
    regions = dataclasses.replace(scenario.regions, desired=tuple(desired),
                                  forbidden=tuple(forbidden))
    sc = dataclasses.replace(scenario, regions=regions)
    arrays = build_scenario_arrays(sc)
    lo, hi = arrays.airspeed_range_fps
    margin = detour_margin_ft(turn, arrays, 0.5 * (lo + hi))
    area = build_survey_area([r.polygon for r in desired], [r.polygon for r in forbidden],
                             (sc.roi.width_ft, sc.roi.height_ft), margin, arrays.cell_ft)
    return World(float(t_s), sc, arrays, area, tuple(r.id for r in desired),
                 tuple(r.id for r in forbidden), tuple(popups))


def wider(world: World, extra_ft: float) -> World:
    """``world`` with its route engine's keep-out margin ``extra_ft`` wider.

    The FRs' and the ROI's edge keep-out area and the detour graph are built again with the
    margin plus ``extra_ft``; the regions, arrays and the objective's margins are unchanged.
    A re-planned route whose flight, predicted in the mean wind, comes too close to an FR or
    the ROI's edge is made again in a wider world
    (:meth:`planning.objective.replan.FlyTask._fit`).
    """
    from planning.paths.survey_area import build_survey_area

    sc = world.scenario
    area = build_survey_area([r.polygon for r in sc.regions.desired], list(world.fr_polygons),
                             (sc.roi.width_ft, sc.roi.height_ft),
                             world.area.margin_ft + float(extra_ft), world.arrays.cell_ft)
    return dataclasses.replace(world, area=area)


# --------------------------------------------------------------------------- assignment


def dr_done(arrays, covered: np.ndarray) -> np.ndarray:
    """``(n_dr,)`` whether each DR holds an image on :data:`DONE_SHARE` of its cells."""
    region = arrays.dr_cell_region
    imaged = np.bincount(region, weights=(np.asarray(covered) > 0).astype(float),
                         minlength=arrays.n_dr)
    return imaged >= DONE_SHARE * np.maximum(arrays.dr_cell_counts, 1)


@dataclass(frozen=True)
class UavNow:
    """What the re-assignment knows of one UAV at the switch time.

    Attributes
    ----------
    position : numpy.ndarray
        ``(east, north)``.
    final : numpy.ndarray
        ``(east, north)`` of its final point.
    left_s : float
        Mission seconds left.
    drs : tuple of str
        Its DRs still to image, in order (ids).
    """

    position: np.ndarray
    final: np.ndarray
    left_s: float
    drs: tuple


def _route_s(now: UavNow, drs, centres: dict, imaging_s: dict, transit_fps: float) -> float:
    pts = [now.position, *[centres[d] for d in drs], now.final]
    length = float(sum(np.hypot(*(b - a)) for a, b in itertools.pairwise(pts)))
    return length / transit_fps + sum(imaging_s[d] for d in drs)


def _best_insertion(now: UavNow, dr: str, centres, imaging_s, transit_fps):
    best = None
    for i in range(len(now.drs) + 1):
        drs = (*now.drs[:i], dr, *now.drs[i:])
        s = _route_s(now, drs, centres, imaging_s, transit_fps)
        if best is None or s < best[0]:
            best = (s, drs)
    return best


def reassign(uavs: list[UavNow], popup_drs, centres: dict, imaging_s: dict,
             transit_fps: float) -> list[tuple]:
    """Each UAV's DRs to image from now on, in order (the module's rule).

    Parameters
    ----------
    uavs : list of UavNow
        Each UAV's state; ``drs`` its own open DRs in its current order.
    popup_drs : sequence of str
        Open pop-up DRs no UAV holds yet, in event order.
    centres : dict of str to numpy.ndarray
        DR id -> centre ``(east, north)``.
    imaging_s : dict of str to float
        DR id -> estimated seconds of lanes over it.
    transit_fps : float
        Transit airspeed of the distance estimate.

    Returns
    -------
    list of tuple of str
        Per UAV, its DRs in visiting order.
    """
    now = list(uavs)

    def slack(j, drs=None):
        return now[j].left_s - _route_s(now[j], now[j].drs if drs is None else drs, centres,
                                        imaging_s, transit_fps)

    given: set[int] = set()
    for dr in popup_drs:
        options = []
        for j, u in enumerate(now):
            s, drs = _best_insertion(u, dr, centres, imaging_s, transit_fps)
            options.append((u.left_s - s, -j, drs))
        left, neg_j, drs = max(options, key=lambda o: (o[0], o[1]))
        now[-neg_j] = dataclasses.replace(now[-neg_j], drs=drs)
        given.add(-neg_j)
    moved = set()
    for j in sorted(given):
        while slack(j) < 0 and len(now[j].drs) > 1 and now[j].drs[-1] not in moved:
            dr = now[j].drs[-1]
            options = []
            for i, u in enumerate(now):
                if i == j:
                    continue
                s, drs = _best_insertion(u, dr, centres, imaging_s, transit_fps)
                options.append((u.left_s - s, -i, drs))
            if not options:
                break
            left, neg_i, drs = max(options, key=lambda o: (o[0], o[1]))
            if left <= 0:
                break
            moved.add(dr)
            now[-neg_i] = dataclasses.replace(now[-neg_i], drs=drs)
            now[j] = dataclasses.replace(now[j], drs=now[j].drs[:-1])
    return [u.drs for u in now]


# --------------------------------------------------------------------------- routes


@dataclass(frozen=True)
class _Envelope:
    """The two layout fields the route engine reads without a parent genome."""

    airspeed_fps: tuple
    min_agl_ft: float


def escape_point(position, fr_polygons, margin_ft: float) -> np.ndarray | None:
    """The nearest point outside every FR grown by ``margin_ft`` (None if outside already).

    The point lies :data:`_ESCAPE_EXTRA_FT` beyond the grown outline: the shortest way out.
    """
    p = Point(float(position[0]), float(position[1]))
    grown = [Polygon(np.asarray(f, dtype=np.float64)).buffer(margin_ft) for f in fr_polygons]
    if not any(g.contains(p) for g in grown):
        return None
    outline = shapely.union_all(grown).buffer(_ESCAPE_EXTRA_FT).boundary
    q = nearest_points(outline, p)[0]
    return np.array([q.x, q.y], dtype=np.float64)


def _turn_about(area, position: np.ndarray, course_rad: float, target: np.ndarray,
                radius_ft: float) -> list[np.ndarray]:
    """Waypoints of a turn about toward ``target`` when it lies behind the course (or none).

    A point ``1.5 r`` ahead and ``r`` to the target's side, then ``2 r`` beside the position:
    the follower turns about in two steps instead of chasing a point behind it. Where that
    meets the keep-out area, the other side, then both at ``0.7 r``.
    """
    c = np.array([math.sin(course_rad), math.cos(course_rad)])
    d = target - position
    dist = float(np.hypot(*d))
    if dist < 1e-6 or float(d @ c) >= -0.2 * dist:
        return []
    n = np.array([c[1], -c[0]])  # right of the course
    if float(d @ n) < 0:
        n = -n
    for side, scale in ((n, 1.0), (-n, 1.0), (n, 0.7), (-n, 0.7)):
        r = scale * radius_ft
        a = position + 1.5 * r * c + r * side
        b = position + 2.0 * r * side
        if area.free(LineString([position, a, b, target])):
            return [a, b]
    return []


def replan_route(world: World, task, start_state: np.ndarray, t0: int, position,
                 drs, covered: np.ndarray, turn, flight_model, terrain, *,
                 course_rad: float, speed_fraction: float = 0.7,
                 check=None, agl_floor_ft: float | None = None) -> tuple[Route, bool]:
    """The route of the rest of a mission from a flown state; ``(route, escaping)``.

    Lanes over the DRs ``drs`` (ids, in order) where ``covered`` leaves cells to gain, at
    the lowest route AGL and ``speed_fraction`` of the airspeed range (transits at the top),
    fitted to the time left (6-DOF timing); FR-free transits; the final leg with time to go.
    Where the route's first leg lies behind the course, two waypoints make the turn about
    (:func:`_turn_about`). With ``check`` (``route -> (end's distance from the final point,
    arrived early)``, the route flown in the mean wind by the mission's follower) a route that
    ends more than :data:`_ON_TIME_SHARE` of the final tolerance off gets one more loiter loop
    (early) or one fewer (late), and when late without loops is fitted again with that many
    more seconds of reserve (up to :data:`_FIT_TRIES` fits); the best route tried is kept. A
    UAV
    inside an FR of ``world`` (grown by the area's margin) first flies to
    the nearest point outside (:func:`escape_point`): the route's first segment.

    Parameters
    ----------
    world : World
    task : planning.objective.task.UavTask
        The UAV's task from its state (start = the state's position, heading, airspeed).
    start_state : numpy.ndarray
        The 6-DOF SI state at ``t0`` the route is timed from.
    t0 : int
        Mission second (a multiple of 5).
    position : array_like
        ``(east, north)`` at ``t0``.
    drs : sequence of str
    covered : numpy.ndarray
        ``(M,)`` the team's coverage on ``world.arrays``.
    turn, flight_model, terrain
        The turn model, closed-loop model and terrain.
    course_rad : float
        The course at ``t0``.
    speed_fraction : float
    check : callable, optional
    agl_floor_ft : float, optional
        An autopilot's terrain floor (:meth:`~planning.flight.guidance.Route.above`) every
        route tried carries, so that ``check`` times the route as it will be flown.
    """
    from planning.paths.routes import RouteContext, RouteSpec, RouteStart, fit_grids, route_of

    arrays = world.arrays
    lo, hi = arrays.airspeed_range_fps
    radius = turn.turn_radius_ft(float(hi))
    pos = np.asarray(position, dtype=np.float64)[:2]
    out = escape_point(pos, world.fr_polygons, world.area.margin_ft)
    begin = pos if out is None else out
    ids = list(world.dr_ids)
    order = tuple(ids.index(d) for d in drs if d in ids)
    t = dataclasses.replace(task, dr_order=order)
    settings = world.scenario.planner.survey
    lane_v = lo + speed_fraction * (hi - lo)
    spec = RouteSpec(lane_v, 0.0, 0.0, lane_v)  # transits too: tighter corners past FRs
    best = None
    for _ in range(_FIT_TRIES):
        ctx = RouteContext(t, _Envelope((float(lo), float(hi)), float(arrays.min_agl_ft)),
                           world.area, turn, flight_model, arrays, terrain, settings,
                           RouteStart(int(t0), begin, start_state, None, covered))
        spec = dataclasses.replace(spec, agl=ctx.agl_min)
        grids, loops = fit_grids(ctx, order, spec, densify=False)
        n_loops, step, tried = loops, 0, set()
        while n_loops >= 0 and n_loops not in tried and len(tried) < _LOOP_TRIES:
            tried.add(n_loops)
            route, _points = route_of(ctx, grids, spec, n_loops)
            if out is not None:  # the escape first, then the route from the escape point
                route = _prepend(route, [pos], float(hi))
            else:  # from the position, a turn about where the first leg lies behind
                turn_pts = _turn_about(world.area, pos, course_rad, route.points_ft[1], radius)
                route = _prepend(route, [], float(lo), after_first=turn_pts)  # tightest turn
            if agl_floor_ft is not None:
                route = route.above(agl_floor_ft)
            miss, early = (0.0, False) if check is None else check(route)
            if best is None or miss < best[0]:
                best = (miss, route)
            if miss <= _ON_TIME_SHARE * task.tolerances.final_horizontal_ft:
                return route, out is not None
            step = step or (1 if early else -1)  # early: one more loop; late: one fewer
            if (step > 0) != early:
                break
            n_loops += step
        if not (best[0] > 0 and step < 0 and n_loops < 0):
            break  # loops were not the trouble: more reserve would not help
        late = best[0] / float(hi)
        settings = dataclasses.replace(settings, reserve_s=settings.reserve_s + late + 10.0)
    return best[1], out is not None


def _prepend(route: Route, head, speed: float, after_first=()) -> Route:
    """``route`` led by the waypoints ``head``, with ``after_first`` after its first point.

    The added waypoints are flown at ``speed`` and the first leg's heights.
    """
    p = route.points_ft
    pts = np.vstack([np.asarray(head, dtype=np.float64).reshape(-1, 2), p[:1],
                     np.asarray(after_first, dtype=np.float64).reshape(-1, 2), p[1:]])
    extra = len(pts) - len(p)

    def first(a):
        return np.concatenate([np.repeat(a[:1], extra), a])

    return Route(pts, np.concatenate([np.full(extra, speed), route.airspeed_fps]),
                 first(route.alt_ft), first(route.agl_ft),
                 arrive_s=route.arrive_s)


def rest_of(old: Route, vertex_s: np.ndarray, t_s: float, position) -> Route:
    """The rest of ``old`` from ``position`` at ``t_s``: the waypoints not yet passed."""
    passed = np.flatnonzero(np.isfinite(vertex_s) & (vertex_s <= t_s))
    i = int(passed[-1]) if len(passed) else 0
    j = min(i, len(old.points_ft) - 2)
    pts = np.vstack([np.asarray(position, dtype=np.float64)[None, :2], old.points_ft[j + 1:]])
    return Route(pts, old.airspeed_fps[j:], old.alt_ft[j:], old.agl_ft[j:],
                 arrive_s=old.arrive_s)


def splice_route(old: Route, vertex_s: np.ndarray, t_s: float, position, new: Route) -> Route:
    """The old route's waypoints passed by ``t_s``, the position there, then ``new``.

    ``vertex_s`` is the second each of ``old``'s waypoints was passed in its flight (NaN if
    never). The old segment the aircraft was on is kept up to ``position``'s projection on
    it, then joined to ``position`` (both with that segment's settings), so the follower
    flies the old mission up to the switch: joined straight from the last waypoint passed,
    a long segment became a chord the follower took from that waypoint on (on paper-s1-wind
    a UAV came to its switch 600 ft from where the re-plan had it, turned toward the new
    route's first leg and crossed an FR). ``new`` starts at ``position``.
    """
    passed = np.flatnonzero(np.isfinite(vertex_s) & (vertex_s <= t_s))
    i = int(passed[-1]) if len(passed) else 0
    j = min(i, len(old.points_ft) - 2)
    a, b = old.points_ft[j], old.points_ft[j + 1]
    here = np.asarray(position, dtype=np.float64)[:2]
    ab = b - a
    u = float(np.clip((here - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0))
    on_old = (a + u * ab)[None] if i == j else old.points_ft[:0]
    pts = [old.points_ft[:i + 1], on_old, new.points_ft]
    same = (old.airspeed_fps[j:j + 1], old.alt_ft[j:j + 1], old.agl_ft[j:j + 1])
    segs = [(old.airspeed_fps[:i], old.alt_ft[:i], old.agl_ft[:i]),
            *([same] if len(on_old) else []), same,
            (new.airspeed_fps, new.alt_ft, new.agl_ft)]
    points = np.vstack(pts)
    v, alt, agl = (np.concatenate([s[c] for s in segs]) for c in range(3))
    keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-3])
    seg_keep = keep[1:]
    return Route(points[keep], v[seg_keep], alt[seg_keep], agl[seg_keep],
                 arrive_s=new.arrive_s if math.isfinite(new.arrive_s) else old.arrive_s)
