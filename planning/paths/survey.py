"""The survey grid: what an operator flies without this planner, as a planner (SPEC §11).

A ground station's survey grid: fly to each assigned DR in the mTSP order, mow it in
parallel lanes, go on to the next, then fly to the final point. :func:`plan_survey` builds it
for one UAV from the geometry alone, flies it with the project's 6-DOF and scores it with the
project's objective, so it is a plan like any other — the baseline the final GA must beat,
and a member of the final GA's initial population.

How the grid is made:

- lanes along each DR's longest extent (:func:`planning.paths.lanes.sweep_direction`), spaced
  by the outer footprint's width at the survey AGL less :attr:`SurveySettings.overlap`
  (``2 agl tan(a_3 / 2)``, SPEC §5), inside the DR and outside the keep-out area (FRs grown by
  the margin, the ROI's edge strip), ends pulled back so the turn beyond them stays clear;
- flown in skip order, consecutive lanes at least one turn diameter apart where the grid
  allows (:func:`~planning.paths.lanes.skip_order`): the turn radius is the one measured on
  the 6-DOF (the calibrated turn model);
- FR-free transits between DRs and to the final point (the visibility graph around the FRs
  grown by the margin, :mod:`planning.paths.final.detours`), the grid's entry corner and
  direction chosen for the shortest transits;
- the route flown by the 6-DOF route follower (:mod:`planning.flight.guidance`): lanes and
  transits at the survey airspeed, terrain-following at the survey AGL, the last leg at the
  final point's altitude with *time to go*, so the path ends on the final point at the end
  of the mission; where that leg is shorter than the time left, the aircraft first circles
  near the final point (loiter loops);
- time budget: when the grid does not fit, whole lanes are dropped fairly across the DRs
  (always from the DR keeping the largest share of its lanes, its outermost lane; every DR
  keeps one); when time is left, denser passes (lanes half a spacing between the first
  pass's) are added while they fit; the survey AGL itself is chosen so that a full grid just
  fits (higher: fewer lanes, the same information per second, SPEC §11);
- speed and height per UAV by the information they give: every candidate (airspeed × AGL,
  :class:`~planning.world.scenario.SurveySettings`, the scenario's ``planner.survey``) is
  flown and scored; the plan is the best feasible one (the reference rule's tolerances), by
  information.

The result's genome is a final-stage genome (heading per 1 s, airspeed and altitude per 5 s),
flown and scored like any other path.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box

from planning.flight.guidance import Route, RouteFlight, fly_route
from planning.objective.evaluation import Evaluation
from planning.objective.reference import reference_best
from planning.objective.rows import evaluation_row, score_rows
from planning.objective.task import UavTask
from planning.paths.final.chromosome import FinalLayout, decode, repair
from planning.paths.final.detours import DetourGraph, build_detour_graph
from planning.paths.final.kinematics import TurnModel
from planning.paths.lanes import Lane, lane_lines, lane_pattern, skip_order, sweep_direction
from planning.paths.seed_path import TERRAIN_MARGIN_FT
from planning.world.scenario import SurveySettings

__all__ = ["SurveyArea", "SurveyPlan", "SurveySettings", "build_survey_area", "plan_survey"]

_MORE_AREA = 0.03  # a sweep direction covering this much more area wins
_LOOP_VERTICES = 24  # a loiter loop's polygon
_REFIT = 4  # rounds of fitting a grid to the time
_FLOOR_ROUNDS = 6  # rounds of raising altitude floors until the decoder keeps them


@dataclass(frozen=True, eq=False)
class SurveyArea:
    """The scenario's geometry as the survey sees it (shared by every UAV).

    Attributes
    ----------
    dr_polygons : tuple of numpy.ndarray
        DR polygons, scenario order.
    roi_ft : tuple of float
        ``(width, height)``.
    margin_ft : float
        How far lanes, turns and transits keep from FRs and the ROI's edge.
    keep_out : shapely geometry
        FRs grown by the margin and the strip of the ROI within the margin of its edge (and
        everything outside it).
    detours : DetourGraph
        FR-free transits with the same margin.
    """

    dr_polygons: tuple[np.ndarray, ...]
    roi_ft: tuple[float, float]
    margin_ft: float
    keep_out: object = field(repr=False)
    detours: DetourGraph = field(repr=False)

    def free(self, geometry) -> bool:
        """Whether a shapely geometry stays out of the keep-out area."""
        return not self.keep_out.intersects(geometry)


def build_survey_area(dr_polygons, fr_polygons, roi_ft: tuple[float, float], margin_ft: float,
                      cell_ft: float) -> SurveyArea:
    """The :class:`SurveyArea` of a scenario's regions.

    Parameters
    ----------
    dr_polygons, fr_polygons : sequence of array_like
        ``(k, 2)`` polygons, scenario order.
    roi_ft : tuple of float
        ``(width, height)`` of the region of interest.
    margin_ft : float
        Clearance from FRs and the ROI's edge (the final stage's detour margin).
    cell_ft : float
        Raster cell (the detour graph's sight-line raster).
    """
    w, h = float(roi_ft[0]), float(roi_ft[1])
    m = float(margin_ft)
    grown = [Polygon(np.asarray(p, dtype=np.float64)).buffer(m, join_style="mitre",
                                                              mitre_limit=4.0)
             for p in fr_polygons]
    outside = box(-1e6, -1e6, w + 1e6, h + 1e6).difference(box(m, m, w - m, h - m))
    keep_out = shapely.union_all([outside, *grown])
    detours = build_detour_graph([np.asarray(p, dtype=np.float64) for p in fr_polygons],
                                 (w, h), m, cell_ft)
    return SurveyArea(tuple(np.asarray(p, dtype=np.float64) for p in dr_polygons), (w, h), m,
                      keep_out, detours)


@dataclass(frozen=True, eq=False)
class SurveyPlan:
    """One UAV's survey grid, flown and scored.

    Attributes
    ----------
    uav_id : str
    genome : numpy.ndarray
        The final-stage genome (float32).
    row : numpy.ndarray
        Its components row (:func:`planning.objective.rows.evaluation_row`).
    airspeed_fps, agl_ft, spacing_ft : float
        The chosen survey airspeed, AGL and lane spacing.
    lanes_kept, lanes_total : tuple of int
        Per assigned DR (visiting order): lanes flown (both passes) and lanes of a full first
        pass.
    loops : int
        Loiter loops before the final point.
    route_ft : numpy.ndarray
        ``(k, 2)`` the route's waypoints.
    candidates : tuple of dict
        Every candidate tried: airspeed, AGL, info, feasible.
    """

    uav_id: str
    genome: np.ndarray
    row: np.ndarray
    airspeed_fps: float
    agl_ft: float
    spacing_ft: float
    lanes_kept: tuple[int, ...]
    lanes_total: tuple[int, ...]
    loops: int
    route_ft: np.ndarray
    candidates: tuple[dict, ...]


# --------------------------------------------------------------------------- one grid


@dataclass
class _Grid:
    """One DR's lanes at one spacing, and which of them are flown."""

    k: int  # DR index (scenario order)
    lanes: list[Lane]  # first pass, across-track order
    extra: list[Lane]  # denser pass (between the first pass's lanes)
    keep: list[bool]
    keep_extra: list[bool]

    def flown(self) -> list[Lane]:
        first = [ln for ln, k in zip(self.lanes, self.keep, strict=True) if k]
        second = [ln for ln, k in zip(self.extra, self.keep_extra, strict=True) if k]
        return first + second

    @property
    def share(self) -> float:
        return sum(self.keep) / max(1, len(self.keep))


@dataclass(frozen=True)
class _Candidate:
    speed: float
    agl: float
    spacing: float
    lead: float = 0.0  # turnaround distance in turn radii


def _swath_ft(tan_outer: float, agl: float, overlap: float) -> float:
    return 2.0 * agl * tan_outer * (1.0 - overlap)


def _grid(area: SurveyArea, k: int, spacing: float, reach: float, lead: float,
          radius: float) -> _Grid:
    """DR ``k``'s lanes: along its longest extent, or across it where that covers more.

    Lane ends are pulled back where the turn beyond them would meet the keep-out area (an FR
    beside the DR, the ROI's edge): lanes across the DR keep their length there and may
    cover more of it, for more turns. The direction covering the larger area wins when it
    covers at least :data:`_MORE_AREA` more; otherwise the one with more area per second of
    lanes and turns. ``lead`` is the turnaround distance: lanes start and end that far
    outside the DR, so the aircraft is straight on them over the DR.
    """
    poly = area.dr_polygons[k]
    best = None
    d0 = sweep_direction(poly)
    for d in (d0, np.array([-d0[1], d0[0]])):
        first = lane_lines(poly, d, spacing, keep_out=area.keep_out, turn_reach_ft=reach,
                           lead_ft=lead)
        covered = sum(ln.length_ft for ln in first) * spacing
        time = sum(ln.length_ft + math.pi * radius * len(ln.pieces) for ln in first)
        key = (covered, covered / max(time, 1.0))
        if best is None or _better_cover(key, best[0]):
            best = (key, d, first)
    _key, d, first = best
    if not first:  # the DR is too small or too close to the keep-out area: one lane anyway
        first = lane_lines(poly, d0, spacing, keep_out=area.keep_out, turn_reach_ft=0.0)
        d = d0
    extra = lane_lines(poly, d, spacing, keep_out=area.keep_out, turn_reach_ft=reach,
                       phase=1.0, lead_ft=lead)
    return _Grid(k, first, extra, [True] * len(first), [False] * len(extra))


def _better_cover(a, b) -> bool:
    """Whether lanes covering ``a = (area, area per second)`` beat ``b``."""
    if a[0] > (1.0 + _MORE_AREA) * b[0]:
        return True
    if b[0] > (1.0 + _MORE_AREA) * a[0]:
        return False
    return a[1] > b[1]


def _pattern(grid: _Grid, skip: int, entry: np.ndarray, exit_to: np.ndarray) -> np.ndarray:
    """The grid's waypoints from the entry side that makes the transits shortest."""
    lanes = grid.flown()
    if not lanes:
        return np.zeros((0, 2))
    lanes.sort(key=lambda ln: ln.offset_ft)
    best, best_cost = None, math.inf
    for reverse in (False, True):
        seq = lanes[::-1] if reverse else lanes
        order = skip_order(len(seq), skip)
        for forward in (True, False):
            pts = lane_pattern(seq, order, forward)
            cost = float(np.hypot(*(pts[0] - entry)) + np.hypot(*(pts[-1] - exit_to)))
            if cost < best_cost:
                best, best_cost = pts, cost
    return best


def _transit(area: SurveyArea, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """FR-free polyline ``p -> q`` without ``p`` (straight if no detour is found)."""
    path = area.detours.path(area.detours.clamp(p), area.detours.clamp(q))
    if path is None:
        return q[None]
    return np.vstack([path[1:-1], q[None]])


def _loop_at(area: SurveyArea, final: np.ndarray, before: np.ndarray, radius: float,
             loops: int) -> np.ndarray | None:
    """Loiter loops tangent to the final approach ``before -> final``, or None if none fits.

    The loops start and end at a point ``Q`` of the approach and lie to one side of it; a
    side and a distance from the final point are tried until the circle stays clear.
    """
    d = final - before
    length = float(np.hypot(*d))
    if length < 1e-6 or loops <= 0:
        return None
    u = d / length
    n = np.array([-u[1], u[0]])
    for back in (2.0 * radius, 3.5 * radius, 1.2 * radius, 5.0 * radius):
        if back > length:
            continue
        q = final - back * u
        for side in (1.0, -1.0):
            c = q + side * radius * n
            if not area.free(Point(c).buffer(radius, quad_segs=8)):
                continue
            # the circle from q, counter-clockwise for side=+1 (left), clockwise for right
            a0 = math.atan2(q[1] - c[1], q[0] - c[0])
            t = np.arange(1, _LOOP_VERTICES + 1) / _LOOP_VERTICES * 2 * math.pi
            ang = a0 + side * t
            circle = c + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
            return np.vstack([q[None], np.tile(circle, (loops, 1))])
    return None


@dataclass(frozen=True, eq=False)
class _Context:
    """What every candidate of one UAV shares."""

    task: UavTask
    layout: FinalLayout
    area: SurveyArea
    turn: TurnModel
    resources: object  # planning.paths.tasks.EvalResources
    tan_outer: float
    settings: SurveySettings

    @property
    def agl_min(self) -> float:
        # the decoder keeps commands min AGL + margin above the terrain under the track
        return self.layout.min_agl_ft + TERRAIN_MARGIN_FT + 20.0

    def radius(self, speed: float) -> float:
        return self.turn.turn_radius_ft(speed)


def _route(ctx: _Context, grids: list[_Grid], cand: _Candidate, loops: int,
           timed: bool) -> tuple[Route, np.ndarray, int]:
    """The route of the grids flown in order, then the final leg; ``(route, points, i_final)``.

    ``timed``: the final leg (from the last lane to the final point, loops included) flies
    time to go; otherwise everything at the survey airspeed (to measure the route's time).
    """
    area, task = ctx.area, ctx.task
    radius = ctx.radius(cand.speed)
    skip = max(1, math.ceil(2.0 * radius / cand.spacing))
    pos = np.asarray(task.start[:2], dtype=np.float64)
    final = np.asarray(task.final[:2], dtype=np.float64)
    pts = [pos[None]]
    for j, g in enumerate(grids):
        nxt = (area.dr_polygons[grids[j + 1].k].mean(axis=0) if j + 1 < len(grids) else final)
        pat = _pattern(g, skip, pos, nxt)
        if not len(pat):
            continue
        pts.append(_transit(area, pos, pat[0]))
        pts.append(pat[1:])
        pos = pat[-1]
    i_final = sum(len(p) for p in pts) - 1  # the final leg starts at this vertex
    leg = _transit(area, pos, final)
    if loops > 0:
        before = leg[-2] if len(leg) >= 2 else pos
        ring = _loop_at(area, final, before, LOITER_RADIUS_TURNS * radius, loops)
        if ring is not None:
            leg = np.vstack([leg[:-1], ring, final[None]])
    pts.append(leg)
    points = np.vstack(pts)
    keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-6])
    # vertex indices shift when duplicates go; recount the final leg's start
    i_final = int(np.count_nonzero(keep[:i_final + 1])) - 1
    points = points[keep]
    n_seg = len(points) - 1
    speed = np.full(n_seg, cand.speed)
    alt = np.full(n_seg, np.nan)
    agl = np.full(n_seg, cand.agl)
    if timed:
        speed[i_final:] = np.nan
    alt[i_final:] = task.final[2]
    agl[i_final:] = ctx.agl_min
    return (Route(points, speed, alt, agl, arrive_s=task.mission_time_s if timed else math.nan),
            points, i_final)


def _fly(ctx: _Context, route: Route, duration: int, floor=None,
         stop_at_end: bool = False) -> RouteFlight:
    lo, hi = ctx.layout.airspeed_fps
    arr = ctx.resources.arrays
    e, n, a = ctx.task.start
    return fly_route(ctx.resources.flight_model, route, east_ft=e, north_ft=n, alt_ft=a,
                     heading_rad=ctx.task.start_heading_rad,
                     airspeed_fps=ctx.task.start_airspeed_fps, duration_s=duration,
                     heights_ft=arr.heights_ft, cell_ft=arr.cell_ft, airspeed_range_fps=(lo, hi),
                     loiter_radius_ft=LOITER_RADIUS_TURNS * ctx.radius(hi), alt_floor_ft=floor,
                     stop_at_end=stop_at_end)


def _genome(ctx: _Context, route: Route) -> np.ndarray:
    """The final genome of the route flown by the 6-DOF, kept as is by the decoder.

    The final stage's decoder raises altitude commands over the terrain under the
    dead-reckoned track (:func:`planning.paths.final.chromosome.decode`); heading commands
    are open loop, so a raised altitude would move the rest of the path. The route is flown
    again with those raised altitudes as floors until the decoder changes nothing (the floors
    only grow, a few rounds).
    """
    layout = ctx.layout
    floor = None
    for _ in range(_FLOOR_ROUNDS):
        flight = _fly(ctx, route, layout.n_steps, floor)
        genome = repair(np.concatenate([flight.heading_cmd_rad, flight.airspeed_cmd_fps,
                                        flight.alt_cmd_ft]), layout)
        decoded = decode(genome, layout, ctx.resources.terrain).alt_cmd_ft
        raised = decoded > layout.altitude(genome)
        if not raised.any():
            break
        want = np.where(raised, decoded + 0.5, -np.inf)
        floor = want if floor is None else np.maximum(floor, want)
    return genome


#: Loiter loops and the circle after the last waypoint, in tightest-turn radii.
LOITER_RADIUS_TURNS = 1.3


def _route_time(ctx: _Context, grids: list[_Grid], cand: _Candidate) -> tuple[float, float]:
    """``(end, final-leg start)`` seconds of the grids flown at the survey airspeed."""
    route, _pts, i_final = _route(ctx, grids, cand, 0, timed=False)
    flight = _fly(ctx, route, int(2.5 * ctx.task.mission_time_s), stop_at_end=True)
    end = flight.vertex_s[-1]
    leg = flight.vertex_s[i_final]
    return (float(end) if np.isfinite(end) else math.inf,
            float(leg) if np.isfinite(leg) else math.inf)


def _climb_s(ctx: _Context, cand: _Candidate) -> float:
    """Time the final leg needs to climb from the survey height to the final altitude."""
    from planning.flight.guidance import _climb_fps

    arr = ctx.resources.arrays
    low = float(np.percentile(arr.heights_ft, 50)) + cand.agl
    return max(0.0, ctx.task.final[2] - low) / _climb_fps(ctx.resources.flight_model)


def _drop_fairly(grids: list[_Grid], seconds: float, speed: float, radius: float) -> bool:
    """Drop whole lanes worth ``seconds`` of flight, fairly across DRs; False if none left."""
    saved = 0.0
    while saved < seconds:
        extra = [(g, i) for g in grids for i, k in enumerate(g.keep_extra) if k]
        if extra:  # a denser pass goes before any lane of the first
            g, i = max(extra, key=lambda gi: (sum(gi[0].keep_extra), -gi[0].k))
            g.keep_extra[i] = False
            saved += (g.extra[i].length_ft + math.pi * radius) / speed
            continue
        open_ = [g for g in grids if sum(g.keep) > 1]
        if not open_:
            return False
        g = max(open_, key=lambda g: (g.share, -g.k))
        kept = [i for i, k in enumerate(g.keep) if k]
        # outermost lane, from the side with more lanes left
        i = kept[-1] if len(kept) % 2 == 0 else kept[0]
        g.keep[i] = False
        saved += (g.lanes[i].length_ft + math.pi * radius) / speed
    return True


def _add_passes(grids: list[_Grid], seconds: float, speed: float, radius: float) -> float:
    """Add denser-pass lanes worth at most ``seconds``, fairly; the seconds used."""
    used = 0.0
    while True:
        todo = [g for g in grids if not all(g.keep_extra)]
        if not todo:
            return used
        g = min(todo, key=lambda g: (sum(g.keep_extra) / max(1, len(g.extra)), g.k))
        i = g.keep_extra.index(False)
        cost = (g.extra[i].length_ft + math.pi * radius) / speed
        if used + cost > seconds:
            return used
        g.keep_extra[i] = True
        used += cost


def _fit(ctx: _Context, cand: _Candidate, *, densify: bool) -> tuple[list[_Grid], int]:
    """The grids of ``cand`` fitted to the mission time; ``(grids, loiter loops)``."""
    radius = ctx.radius(cand.speed)
    reach = radius + ctx.area.margin_ft
    grids = [_grid(ctx.area, k, cand.spacing, reach, cand.lead * radius, radius)
             for k in ctx.task.dr_order]
    budget = ctx.task.mission_time_s - ctx.settings.reserve_s
    for _ in range(_REFIT):
        end, leg = _route_time(ctx, grids, cand)
        need = max(end, leg + _climb_s(ctx, cand))
        if need > budget:
            if not _drop_fairly(grids, need - budget, cand.speed, radius):
                break
        elif densify and budget - need > 60.0 and _add_passes(
                grids, budget - need - 20.0, cand.speed, radius) > 0:
            continue
        else:
            break
    end, leg = _route_time(ctx, grids, cand)
    lo, hi = ctx.layout.airspeed_fps
    left = ctx.task.mission_time_s - leg
    leg_len = max(1.0, (end - leg) * cand.speed)
    loops = 0
    target = 0.5 * (lo + hi)
    ring = 2 * math.pi * LOITER_RADIUS_TURNS * radius
    while leg_len / max(left, 1.0) < 0.9 * target and loops < 50:  # too early: circle first
        loops += 1
        leg_len += ring
    return grids, loops


def _agl_for_full_grid(ctx: _Context, speed: float, lead: float) -> float:
    """The lowest AGL at which a full first-pass grid fits the time (bisection)."""
    lo_agl, hi_agl = ctx.agl_min, max(ctx.agl_min * 8.0, 4000.0)
    budget = ctx.task.mission_time_s - ctx.settings.reserve_s

    def fits(agl):
        cand = _Candidate(speed, agl, _swath_ft(ctx.tan_outer, agl, ctx.settings.overlap), lead)
        radius = ctx.radius(speed)
        grids = [_grid(ctx.area, k, cand.spacing, radius + ctx.area.margin_ft,
                       cand.lead * radius, radius) for k in ctx.task.dr_order]
        end, leg = _route_time(ctx, grids, cand)
        return max(end, leg + _climb_s(ctx, cand)) <= budget

    if fits(lo_agl):
        return lo_agl
    if not fits(hi_agl):
        return hi_agl
    for _ in range(7):
        mid = math.sqrt(lo_agl * hi_agl)
        lo_agl, hi_agl = (lo_agl, mid) if fits(mid) else (mid, hi_agl)
    return hi_agl


def plan_survey(final_task, area: SurveyArea, turn: TurnModel, resources,
                settings: SurveySettings | None = None) -> SurveyPlan:
    """The survey grid of one UAV, flown and scored (module docstring).

    Parameters
    ----------
    final_task : planning.paths.tasks.FinalPathTask
        The UAV's final-stage task: its ``uav_task`` (start, final point, mission time,
        assigned DRs in visiting order), ``layout`` (the plan is one of its genomes) and
        ``weights`` (the scenario's base weights); its ``fly`` scores a candidate.
    area : SurveyArea
    turn : TurnModel
        The aircraft's measured turning (``planning.paths.final.kinematics``).
    resources : planning.paths.tasks.EvalResources
        Scenario arrays, terrain, flight model and objective evaluator of this process.
    settings : SurveySettings, optional

    Returns
    -------
    SurveyPlan
    """
    settings = settings or SurveySettings()
    task, layout, weights = final_task.uav_task, final_task.layout, final_task.weights
    ctx = _Context(task, layout, area, turn, resources,
                   float(resources.arrays.tan_half[-1]), settings)
    lo, hi = layout.airspeed_fps
    tried = []
    for frac, lead in itertools.product(settings.speed_fractions, settings.lead_turns):
        speed = lo + frac * (hi - lo)
        full = _agl_for_full_grid(ctx, speed, lead)
        agls = sorted({max(ctx.agl_min, full * f) for f in settings.agl_factors}
                      | {ctx.agl_min})
        for agl in agls:
            cand = _Candidate(speed, agl, _swath_ft(ctx.tan_outer, agl, settings.overlap), lead)
            grids, loops = _fit(ctx, cand, densify=agl <= ctx.agl_min + 1e-6)
            route, points, _ = _route(ctx, grids, cand, loops, timed=True)
            genome = _genome(ctx, route)
            ev: Evaluation = final_task.fly(resources, genome)
            tried.append((cand, grids, loops, points, genome,
                          evaluation_row(ev, task.dr_order)))
    rows = np.stack([t[5] for t in tried])
    from planning.objective.reference import feasible_rows

    ok = feasible_rows(rows, task.tolerances, task.min_agl_ft)
    info = rows[:, 0]
    best = int(np.argmax(np.where(ok, info, -np.inf))) if ok.any() else reference_best(
        ok, score_rows(rows, weights))
    cand, grids, loops, points, genome, row = tried[best]
    return SurveyPlan(
        uav_id=task.uav_id, genome=genome, row=row, airspeed_fps=cand.speed, agl_ft=cand.agl,
        spacing_ft=cand.spacing,
        lanes_kept=tuple(sum(g.keep) + sum(g.keep_extra) for g in grids),
        lanes_total=tuple(len(g.lanes) for g in grids), loops=loops, route_ft=points,
        candidates=tuple(_candidate_record(c, loops_, r, f, task)
                         for (c, _g, loops_, _p, _genome, r), f in zip(tried, ok, strict=True)))


def _candidate_record(cand: _Candidate, loops: int, row: np.ndarray, feasible: bool,
                      task: UavTask) -> dict:
    """What a candidate gave: its settings, information and the tolerances' figures."""
    from planning.objective.rows import ROW, ROW_COLUMNS

    return {"airspeed_fps": cand.speed, "agl_ft": cand.agl, "spacing_ft": cand.spacing,
            "lead_turns": cand.lead, "loops": loops, "info": float(row[ROW["info"]]),
            "feasible": bool(feasible),
            "forbidden_s": float(row[ROW["forbidden_s"]]),
            "outside_roi_s": float(row[ROW["outside_roi_s"]]),
            "final_horizontal_ft": float(row[ROW["final_horizontal_ft"]]),
            "final_alt_error_ft": float(row[ROW["final_alt_error_ft"]]),
            "min_agl_ft": float(row[ROW["min_agl_ft"]]),
            "visited": int(np.sum(row[len(ROW_COLUMNS):] > 0.5)),
            "assigned": len(task.dr_order)}
