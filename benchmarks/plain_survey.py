"""A plain lane-by-lane survey of a finished run's assignment, flown by the product's 6-DOF.

Issue [16/18]: the product's survey grid (``--planner survey``) should never collect less than
a plain survey of the same assignment. This module writes that plain survey from the geometry
alone — it does not import :mod:`planning.paths.survey`, :mod:`planning.paths.routes` or
:mod:`planning.paths.lanes` — and flies and scores it with the product's own machinery, so the
two are compared on equal terms:

- **Lanes.** Per DR polygon, along the long side of its minimum-area bounding rectangle
  (``shapely`` ``minimum_rotated_rectangle``). Lane spacing ``s = 2 agl tan(a_outer / 2) (1 -
  OVERLAP)``; ``n = ceil(width / s)`` lanes centred across the polygon's width; each lane is
  the chord of the polygon on its line, from the first to the last crossing (a concave
  polygon's gaps are flown through).
- **Order.** Boustrophedon: consecutive lanes, alternating direction. Of the four ways in
  (first or last lane, either direction) the one with the shortest transit in plus the
  distance from the exit to the next DR's centroid (or the final point).
- **Transits.** Straight where the segment stays out of every FR grown by
  ``regions.fr_margin_ft`` (mitred); otherwise the shortest path over the vertices of the
  convex hulls of the grown FRs grown by :data:`HULL_PAD_FT` more (room for the follower's
  cut of a corner; a visibility graph, Dijkstra). The final point is approached from its
  nearest point at least :data:`EDGE_PAD_FT` beyond the ROI's edge strip (a final point on
  the ROI's border is otherwise approached along the edge).
- **Height and airspeed.** AGL = ``aircraft.min_agl_ft + 120 ft`` (the decoder's terrain
  margin of 100 ft + 20 ft: the lowest AGL the final decoder leaves as it is), terrain
  following; lanes and transits at one airspeed, ``lo + f (hi - lo)`` for each ``f`` in
  :data:`SPEED_FRACTIONS`; the best feasible by information is kept per UAV (the best
  infeasible one when none is feasible).
- **Final leg.** From the last lane to the final point at the final altitude with *time to
  go* (the follower's NaN airspeed and ``arrive_s`` = the mission time). When the route does
  not fit the mission time (timed on the 6-DOF at the airspeed, plus the climb to the final
  altitude at :data:`CLIMB_SHARE` of the autopilot's climb limit, plus
  :data:`RESERVE_S`), lanes are dropped from the end of the DR keeping the most lanes (each
  DR keeps one). When it is early (the leg would take less than the time left at the middle
  airspeed), loiter circles of radius :data:`LOITER_TURNS` tightest turns at the top airspeed
  are flown at the start of the final leg (either side, where clear of the grown FRs and the
  ROI's edge strip). If the flown plan is infeasible, up to :data:`DROP_RETRIES` more lanes
  are dropped, one at a time.
- **Flight and score.** :func:`planning.flight.guidance.fly_route` on the product's closed
  loop model in the scenario's mean wind; the commands become a final-stage genome
  (:func:`planning.paths.final.chromosome.repair`), re-flown with altitude floors until the
  final decoder changes nothing; scored by :meth:`planning.paths.tasks.FinalPathTask.fly`
  (the task built as ``orchestrator.setups.final_tasks`` builds it, from the scenario),
  the team by :func:`planning.objective.team.combine_team` and the seconds ledger by
  :func:`orchestrator.tables.stage_ledger`. (Importing :mod:`planning.paths.tasks` loads the
  survey and route modules with it; nothing here calls them. A run that split large DRs is
  split again by :func:`planning.assignment.shares.split_large_drs`, as the run did.)

``python -m benchmarks.plain_survey RUN_DIR`` prints JSON: per UAV the plain survey's figures
next to the product's ``survey`` stage ``summary`` row, and the team ratio product / plain;
under ``dense`` the same for a variant that may also fly the lanes at half the spacing (the
plain survey circles away the seconds a full grid leaves; this one spends them on lanes).
"""

from __future__ import annotations

import argparse
import heapq
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon, box
from shapely.prepared import prep

__all__ = ["CLIMB_SHARE", "DROP_RETRIES", "EDGE_PAD_FT", "HULL_PAD_FT", "LOITER_TURNS",
           "OVERLAP", "RESERVE_S", "SPEED_FRACTIONS", "PlainContext", "PlainPlan",
           "build_context", "compare_run", "dr_lanes", "main", "plan_uav", "transit"]

#: Lane overlap: the spacing is the outer footprint's width less this share.
OVERLAP = 0.1
#: Airspeeds tried, as shares of the commandable range.
SPEED_FRACTIONS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
#: AGL above the scenario's minimum: the decoder's terrain margin (100 ft) + 20 ft.
AGL_ABOVE_MIN_FT = 120.0
#: Transit nodes: the vertices of the convex hull of each grown FR grown by this much more,
#: so that the route follower's cut of a corner (its carrot runs ahead) stays out of it.
HULL_PAD_FT = 150.0
#: The final point is approached from this far inside the ROI's edge strip.
EDGE_PAD_FT = 150.0
#: Share of the autopilot's climb limit counted on for the climb to the final altitude.
CLIMB_SHARE = 0.8
#: Seconds kept free at the end of the mission when fitting lanes.
RESERVE_S = 10.0
#: Loiter circles' radius in tightest-turn radii at the top airspeed.
LOITER_TURNS = 1.5
#: Extra lanes dropped one at a time when the flown plan is infeasible.
DROP_RETRIES = 4
_CIRCLE_VERTICES = 24
_FLOOR_ROUNDS = 6


# --------------------------------------------------------------------------- geometry


def dr_lanes(polygon, spacing_ft: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Lanes over one DR, along the long side of its minimum-area bounding rectangle.

    Parameters
    ----------
    polygon : array_like
        ``(k, 2)`` DR polygon ``(east, north)``.
    spacing_ft : float
        Distance between neighbouring lanes.

    Returns
    -------
    list of tuple of numpy.ndarray
        ``(a, b)`` end points of each lane, all in the same direction, in across-track order.
    """
    poly = Polygon(np.asarray(polygon, dtype=np.float64))
    rect = np.asarray(poly.minimum_rotated_rectangle.exterior.coords)[:4]
    e1, e2 = rect[1] - rect[0], rect[2] - rect[1]
    d = e1 if np.hypot(*e1) >= np.hypot(*e2) else e2
    d = d / np.hypot(*d)
    nrm = np.array([-d[1], d[0]])
    pts = np.asarray(poly.exterior.coords)
    across, along = pts @ nrm, pts @ d
    c0, c1 = across.min(), across.max()
    a0, a1 = along.min() - 10.0, along.max() + 10.0
    n = max(1, math.ceil((c1 - c0) / spacing_ft))
    first = 0.5 * (c0 + c1) - 0.5 * (n - 1) * spacing_ft
    lanes = []
    for i in range(n):
        c = first + i * spacing_ft
        line = LineString([a0 * d + c * nrm, a1 * d + c * nrm])
        cut = poly.intersection(line)
        if cut.is_empty:
            continue
        s = np.asarray([q for g in getattr(cut, "geoms", [cut]) for q in g.coords]) @ d
        if s.max() - s.min() < 1.0:
            continue
        lanes.append((s.min() * d + c * nrm, s.max() * d + c * nrm))
    if not lanes:  # a sliver: one lane through the centroid
        cen = np.asarray(poly.centroid.coords[0])
        lanes.append((cen + (along.min() - cen @ d) * d, cen + (along.max() - cen @ d) * d))
    return lanes


@dataclass(frozen=True, eq=False)
class _Obstacles:
    """FRs grown by the margin, and the transit nodes around them."""

    grown: object  # shapely union of the grown FRs, shrunk by 1 ft (a touch is no crossing)
    nodes: np.ndarray  # (m, 2) hull vertices of the grown FRs, pushed out
    free_node: np.ndarray  # (m,) bool: a node outside every grown FR

    def clear(self, a, b) -> bool:
        """Whether the segment ``a``-``b`` stays out of every grown FR."""
        return not self.grown.intersects(LineString([a, b]))


def _obstacles(fr_polygons, margin_ft: float) -> _Obstacles:
    grown = [Polygon(np.asarray(p, dtype=np.float64)).buffer(margin_ft, join_style="mitre",
                                                              mitre_limit=4.0)
             for p in fr_polygons]
    if not grown:
        return _Obstacles(prep(Polygon()), np.zeros((0, 2)), np.zeros(0, dtype=bool))
    union = shapely.union_all([g.buffer(-1.0) for g in grown])
    nodes = np.vstack([np.asarray(g.buffer(HULL_PAD_FT, join_style="mitre", mitre_limit=4.0)
                                  .convex_hull.exterior.coords)[:-1] for g in grown])
    free = np.array([not union.contains(Point(p)) for p in nodes])
    return _Obstacles(prep(union), nodes, free)


def transit(a, b, obstacles: _Obstacles) -> np.ndarray:
    """A transit from ``a`` to ``b`` that keeps out of the grown FRs (module docstring).

    Returns
    -------
    numpy.ndarray
        ``(k, 2)`` polyline, both ends included; straight (``k = 2``) when clear, the shortest
        path over the hull nodes otherwise (straight anyway when no such path exists).
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if obstacles.clear(a, b):
        return np.stack([a, b])
    idx = np.flatnonzero(obstacles.free_node)
    pts = np.vstack([a[None], obstacles.nodes[idx], b[None]])
    n = len(pts)
    dist = np.full(n, math.inf)
    prev = np.full(n, -1)
    dist[0] = 0.0
    heap = [(0.0, 0)]
    done = np.zeros(n, dtype=bool)
    while heap:
        du, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        if u == n - 1:
            break
        for v in range(1, n):
            if done[v]:
                continue
            w = float(np.hypot(*(pts[v] - pts[u])))
            if du + w < dist[v] and obstacles.clear(pts[u], pts[v]):
                dist[v] = du + w
                prev[v] = u
                heapq.heappush(heap, (dist[v], v))
    if not math.isfinite(dist[-1]):
        return np.stack([a, b])
    path, u = [], n - 1
    while u >= 0:
        path.append(pts[u])
        u = prev[u]
    return np.asarray(path[::-1])


# --------------------------------------------------------------------------- context


@dataclass(frozen=True, eq=False)
class PlainContext:
    """What every UAV's plain survey of one run shares.

    Attributes
    ----------
    scenario : planning.world.scenario.Scenario
        The run's resolved scenario (large DRs split as the run split them).
    arrays : planning.world.arrays.ScenarioArrays
    resources : planning.paths.tasks.EvalResources
    turn : planning.paths.final.kinematics.TurnModel
        The calibrated turn model (loiter radius, the seconds ledger).
    weights : planning.objective.Weights
        The scenario's base weights.
    tasks : list of planning.paths.tasks.FinalPathTask
        One per UAV, scenario order.
    obstacles : _Obstacles
    keep_out : shapely geometry
        Grown FRs and the ROI's edge strip (where loiter circles may not go).
    """

    scenario: object
    arrays: object
    resources: object
    turn: object
    weights: object
    tasks: list
    obstacles: _Obstacles = field(repr=False)
    keep_out: object = field(repr=False)


def _read_run(run_dir: Path):
    """The run's scenario (split as the run split it) and each UAV's DR order."""
    import results
    from scenarios import load_scenario

    scenario = load_scenario(run_dir / "scenario.resolved.yaml")
    info = json.loads((run_dir / "run.json").read_text())
    if info.get("shared_drs"):
        from planning.assignment.shares import split_large_drs

        scenario, _ = split_large_drs(scenario)
    assignment = results.load(run_dir, "assignment")
    orders = {r.uav_id: [str(k) for k in r.dr_order] for r in assignment.itertuples()}
    return scenario, orders


def build_context(scenario, orders: dict) -> PlainContext:
    """The shared context of a scenario and its assignment (``{uav_id: [DR ids]}``).

    The final tasks are built as ``orchestrator.setups.final_tasks`` builds them: the UAV's
    :func:`planning.objective.task_from_scenario` task and a
    :class:`~planning.paths.final.FinalLayout` of the seed stage's envelope (airspeed range,
    lowest altitude = terrain minimum + minimum AGL, ROI, the final stage's mutation rate).
    """
    from orchestrator.setups import turn_model
    from planning.objective import Weights, task_from_scenario
    from planning.paths.final import FinalLayout
    from planning.paths.tasks import FinalPathTask, build_resources
    from planning.world.arrays import build_scenario_arrays

    arrays = build_scenario_arrays(scenario)
    resources = build_resources(arrays)
    weights = Weights.from_settings(scenario.planner.weights, arrays)
    roi = (float(scenario.roi.width_ft), float(scenario.roi.height_ft))
    lo, hi = (float(v) for v in scenario.aircraft.airspeed_fps)
    tasks = []
    for j, uav in enumerate(scenario.uavs):
        task = task_from_scenario(scenario, j, orders[uav.id], arrays=arrays)
        layout = FinalLayout(
            uav_id=uav.id, start=tuple(float(v) for v in task.start),
            start_heading_rad=float(task.start_heading_rad),
            start_airspeed_fps=float(task.start_airspeed_fps),
            final=tuple(float(v) for v in task.final), airspeed_fps=(lo, hi),
            min_alt_ft=float(resources.terrain.min_ft) + float(scenario.aircraft.min_agl_ft),
            min_agl_ft=float(scenario.aircraft.min_agl_ft), roi_ft=roi,
            mutation_rate=scenario.planner.final.mutation_rate,
            n_steps=task.n_heading_commands)
        tasks.append(FinalPathTask(layout, task, weights))
    margin = float(scenario.regions.fr_margin_ft)
    frs = [r.polygon for r in scenario.regions.forbidden]
    obstacles = _obstacles(frs, margin)
    edge = float(scenario.roi.edge_margin_ft)
    outside = box(-1e6, -1e6, roi[0] + 1e6, roi[1] + 1e6).difference(
        box(edge, edge, roi[0] - edge, roi[1] - edge))
    keep_out = shapely.union_all([outside, *[Polygon(np.asarray(p)).buffer(margin)
                                            for p in frs]])
    return PlainContext(scenario, arrays, resources, turn_model(arrays), weights, tasks,
                        obstacles, prep(keep_out))


# --------------------------------------------------------------------------- one UAV


@dataclass(frozen=True, eq=False)
class PlainPlan:
    """One UAV's plain survey, flown and scored.

    Attributes
    ----------
    uav_id : str
    genome : numpy.ndarray
        Final-stage genome.
    evaluation : planning.objective.evaluation.Evaluation
        Its score (trajectory and coverage kept).
    feasible : bool
        Under the task's tolerances and the scenario's minimum AGL.
    airspeed_fps, agl_ft, spacing_ft : float
    lanes_kept, lanes_total : tuple of int
        Per assigned DR (visiting order).
    loops : int
        Loiter circles before the final leg.
    route_ft : numpy.ndarray
        ``(k, 2)`` waypoints.
    candidates : tuple of dict
        Every airspeed tried: its figures.
    """

    uav_id: str
    genome: np.ndarray
    evaluation: object
    feasible: bool
    airspeed_fps: float
    agl_ft: float
    spacing_ft: float
    lanes_kept: tuple
    lanes_total: tuple
    loops: int
    route_ft: np.ndarray
    candidates: tuple


def _dr_index(ctx: PlainContext) -> dict:
    return {r.id: k for k, r in enumerate(ctx.scenario.regions.desired)}


def _orient(lanes, pos, nxt) -> list[np.ndarray]:
    """The DR's lanes as a boustrophedon point sequence, entered the cheapest way."""
    best = None
    for rev_lanes in (False, True):
        seq = lanes[::-1] if rev_lanes else lanes
        for flip in (False, True):
            pts = []
            for i, (a, b) in enumerate(seq):
                fwd = (i % 2 == 0) != flip
                pts += [a, b] if fwd else [b, a]
            cost = np.hypot(*(pts[0] - pos)) + np.hypot(*(pts[-1] - nxt))
            if best is None or cost < best[0]:
                best = (cost, pts)
    return best[1]


def _drop(kept: list[int], m: int) -> list[int]:
    """Lanes kept per DR after dropping ``m`` lanes (from the DR keeping most; each keeps 1)."""
    kept = list(kept)
    for _ in range(m):
        k = max(range(len(kept)), key=lambda i: (kept[i], -i))
        if kept[k] <= 1:
            break
        kept[k] -= 1
    return kept


def _circle(ctx: PlainContext, q: np.ndarray, u: np.ndarray, radius: float,
            loops: int) -> np.ndarray | None:
    """``loops`` circles from ``q`` (tangent to direction ``u``), either side, or None."""
    nrm = np.array([-u[1], u[0]])
    t = np.arange(1, _CIRCLE_VERTICES + 1) / _CIRCLE_VERTICES * 2 * math.pi
    for side in (1.0, -1.0):
        c = q + side * radius * nrm
        if ctx.keep_out.intersects(Point(c).buffer(radius + 20.0, quad_segs=8)):
            continue
        a0 = math.atan2(q[1] - c[1], q[0] - c[0])
        ang = a0 + side * t
        ring = c + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        return np.tile(ring, (loops, 1))
    return None


def _route(ctx: PlainContext, j: int, lanes: list, kept: list[int], speed: float, agl: float,
           loops: int, timed: bool):
    """The route: ``(Route, points, i_final, loops placed)``."""
    from planning.flight.guidance import Route

    task = ctx.tasks[j].uav_task
    polys = ctx.scenario.regions.desired
    final = np.asarray(task.final[:2], dtype=np.float64)
    pos = np.asarray(task.start[:2], dtype=np.float64)
    pts = [pos[None]]
    for i in range(len(task.dr_order)):
        nxt = (np.asarray(Polygon(polys[task.dr_order[i + 1]].polygon).centroid.coords[0])
               if i + 1 < len(task.dr_order) else final)
        seq = np.asarray(_orient(lanes[i][:kept[i]], pos, nxt))
        pts += [transit(pos, seq[0], ctx.obstacles)[1:], seq[1:]]
        pos = seq[-1]
    i_final = sum(len(p) for p in pts) - 1
    placed = 0
    roi = ctx.tasks[j].layout.roi_ft
    inner = float(ctx.scenario.roi.edge_margin_ft) + EDGE_PAD_FT
    approach = np.clip(final, inner, np.asarray(roi) - inner)
    leg = transit(pos, approach, ctx.obstacles)
    if np.hypot(*(approach - final)) > 1e-6:
        leg = np.vstack([leg, final[None]])
    if loops > 0 and len(leg) >= 2:
        u = leg[1] - leg[0]
        u = u / max(np.hypot(*u), 1e-9)
        ring = _circle(ctx, leg[0], u, LOITER_TURNS * ctx.turn.turn_radius_ft(
            ctx.tasks[j].layout.airspeed_fps[1]), loops)
        if ring is not None:
            pts.append(ring)
            placed = loops
    pts.append(leg[1:])
    points = np.vstack(pts)
    keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-6])
    i_final = int(np.count_nonzero(keep[:i_final + 1])) - 1
    points = points[keep]
    if len(points) < 2:
        points = np.vstack([points, points[-1] + 1.0])
    n_seg = len(points) - 1
    i_final = min(i_final, n_seg - 1)
    v = np.full(n_seg, speed)
    alt = np.full(n_seg, np.nan)
    agls = np.full(n_seg, agl)
    alt[i_final:] = task.final[2]
    if timed:
        v[i_final:] = np.nan
    return (Route(points, v, alt, agls, arrive_s=task.mission_time_s if timed else math.nan),
            points, i_final, placed)


def _fly(ctx: PlainContext, j: int, route, duration: int, floor=None, stop_at_end=False):
    from planning.flight.guidance import fly_route
    from planning.flight.wind import Wind

    ftask = ctx.tasks[j]
    task, layout = ftask.uav_task, ftask.layout
    lo, hi = layout.airspeed_fps
    e, n, a = task.start
    arr = ctx.arrays
    return fly_route(ctx.resources.flight_model, route, east_ft=e, north_ft=n, alt_ft=a,
                     heading_rad=task.start_heading_rad, airspeed_fps=task.start_airspeed_fps,
                     duration_s=duration, heights_ft=arr.heights_ft, cell_ft=arr.cell_ft,
                     airspeed_range_fps=(lo, hi),
                     loiter_radius_ft=LOITER_TURNS * ctx.turn.turn_radius_ft(hi),
                     alt_floor_ft=floor, stop_at_end=stop_at_end,
                     wind=Wind(arr.wind_east_fps, arr.wind_north_fps))


def _genome(ctx: PlainContext, j: int, route) -> np.ndarray:
    """The route flown into a final genome that the final decoder keeps as it is."""
    from planning.paths.final.chromosome import decode, repair

    layout = ctx.tasks[j].layout
    floor = None
    genome = None
    for _ in range(_FLOOR_ROUNDS):
        fl = _fly(ctx, j, route, layout.n_steps, floor)
        genome = repair(np.concatenate([fl.heading_cmd_rad, fl.airspeed_cmd_fps,
                                        fl.alt_cmd_ft]), layout)
        decoded = decode(genome, layout, ctx.resources.terrain).alt_cmd_ft
        raised = decoded > layout.altitude(genome)
        if not raised.any():
            break
        want = np.where(raised, decoded + 0.5, -np.inf)
        floor = want if floor is None else np.maximum(floor, want)
    return genome


def _climb_s(ctx: PlainContext, j: int, agl: float) -> float:
    from planning.flight.autopilot import A_CLIMB
    from planning.flight.simulator import FT_PER_M

    rate = CLIMB_SHARE * float(ctx.resources.flight_model.ap[A_CLIMB]) * FT_PER_M
    ground = float(np.median(ctx.arrays.heights_ft[::8, ::8]))
    return max(0.0, ctx.tasks[j].uav_task.final[2] - ground - agl) / rate


def _timing(ctx: PlainContext, j: int, lanes, kept, speed, agl) -> tuple[float, float, float]:
    """``(need, leg start, leg length)``: mission seconds the route needs at the airspeed."""
    route, points, i_final, _ = _route(ctx, j, lanes, kept, speed, agl, 0, timed=False)
    task = ctx.tasks[j].uav_task
    fl = _fly(ctx, j, route, int(2.5 * task.mission_time_s) + 60, stop_at_end=True)
    end, leg = fl.vertex_s[-1], fl.vertex_s[i_final]
    end = float(end) if np.isfinite(end) else math.inf
    leg = float(leg) if np.isfinite(leg) else math.inf
    leg_len = float(np.hypot(*np.diff(points[i_final:], axis=0).T).sum())
    return max(end, leg + _climb_s(ctx, j, agl)), leg, leg_len


def _fit(ctx: PlainContext, j: int, lanes, speed, agl) -> int:
    """Fewest lanes to drop so the route fits the mission time (bisection on the count)."""
    budget = ctx.tasks[j].uav_task.mission_time_s - RESERVE_S
    full = [len(ln) for ln in lanes]
    most = sum(full) - len(full)
    if _timing(ctx, j, lanes, full, speed, agl)[0] <= budget:
        return 0
    lo, hi = 0, most  # lo does not fit; hi is the most that can be dropped
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if _timing(ctx, j, lanes, _drop(full, mid), speed, agl)[0] <= budget:
            hi = mid
        else:
            lo = mid
    return hi


def _candidate(ctx: PlainContext, j: int, lanes, speed, agl):
    """The plan at one airspeed: ``(genome, evaluation, row, feasible, kept, loops, points)``."""
    from planning.objective.reference import feasible_rows
    from planning.objective.rows import evaluation_row

    ftask = ctx.tasks[j]
    task = ftask.uav_task
    full = [len(ln) for ln in lanes]
    lo, hi = ftask.layout.airspeed_fps
    m = _fit(ctx, j, lanes, speed, agl)
    out = None
    for extra in range(DROP_RETRIES + 1):
        kept = _drop(full, m + extra)
        if extra and kept == out[4]:
            break
        _need, leg, leg_len = _timing(ctx, j, lanes, kept, speed, agl)
        left = task.mission_time_s - leg
        ring = 2 * math.pi * LOITER_TURNS * ctx.turn.turn_radius_ft(hi)
        loops = 0
        while math.isfinite(left) and leg_len + loops * ring < 0.9 * 0.5 * (lo + hi) * left \
                and loops < 50:
            loops += 1
        route, points, _i, placed = _route(ctx, j, lanes, kept, speed, agl, loops, timed=True)
        genome = _genome(ctx, j, route)
        ev = ftask.fly(ctx.resources, genome, keep=True)
        row = evaluation_row(ev, task.dr_order)
        ok = bool(feasible_rows(row[None], task.tolerances, task.min_agl_ft)[0])
        out = (genome, ev, row, ok, kept, placed, points)
        if ok:
            break
    return out


def plan_uav(ctx: PlainContext, j: int, spacing_factors=(1.0,)) -> PlainPlan:
    """UAV ``j``'s plain survey: every airspeed of :data:`SPEED_FRACTIONS`, the best kept.

    Parameters
    ----------
    ctx : PlainContext
    j : int
        UAV index (scenario order).
    spacing_factors : sequence of float
        Lane spacings tried, as shares of the plain spacing (1.0: the plain survey; 0.5: a
        grid twice as dense, the variant that spends spare seconds on lanes instead of
        circling).

    Returns
    -------
    PlainPlan
        The best feasible candidate by information (the best infeasible one if none is).
    """
    from planning.objective.rows import ROW

    ftask = ctx.tasks[j]
    task, layout = ftask.uav_task, ftask.layout
    lo, hi = layout.airspeed_fps
    agl = float(ctx.scenario.aircraft.min_agl_ft) + AGL_ABOVE_MIN_FT
    tan_outer = math.tan(0.5 * max(ctx.scenario.sensor.view_angles_rad))
    polys = ctx.scenario.regions.desired
    tried = []
    for factor in spacing_factors:
        spacing = 2.0 * agl * tan_outer * (1.0 - OVERLAP) * factor
        lanes = [dr_lanes(polys[k].polygon, spacing) for k in task.dr_order]
        for f in SPEED_FRACTIONS:
            speed = lo + f * (hi - lo)
            genome, ev, row, ok, kept, loops, points = _candidate(ctx, j, lanes, speed, agl)
            tried.append({"airspeed_fps": speed, "spacing_ft": spacing,
                          "info": float(ev.components.info), "feasible": ok,
                          "lanes_kept": kept, "lanes_total": [len(ln) for ln in lanes],
                          "loops": loops, "forbidden_s": float(ev.forbidden_s),
                          "outside_roi_s": float(ev.outside_roi_s),
                          "final_error_ft": float(ev.final_horizontal_ft),
                          "final_alt_error_ft": float(ev.final_alt_error_ft),
                          "min_agl_ft": float(ev.min_agl_ft),
                          "_plan": (genome, ev, points, float(row[ROW["info"]]))})
    feas = [t for t in tried if t["feasible"]]
    best = max(feas or tried, key=lambda t: t["info"])
    genome, ev, points, _info = best["_plan"]
    return PlainPlan(task.uav_id, genome, ev, best["feasible"], best["airspeed_fps"], agl,
                     best["spacing_ft"], tuple(best["lanes_kept"]), tuple(best["lanes_total"]),
                     best["loops"], points,
                     tuple({k: v for k, v in t.items() if k != "_plan"} for t in tried))


# --------------------------------------------------------------------------- the comparison


def _figures(ev, task) -> dict:
    return {"info": float(ev.components.info), "forbidden_s": float(ev.forbidden_s),
            "outside_roi_s": float(ev.outside_roi_s),
            "final_error_ft": float(ev.final_horizontal_ft),
            "final_alt_error_ft": float(ev.final_alt_error_ft),
            "min_agl_ft": float(ev.min_agl_ft),
            "dr_visited": int(sum(bool(ev.dr_visited[k]) for k in task.dr_order)),
            "dr_assigned": len(task.dr_order), "path_length_ft": float(ev.path_length_ft),
            "over_dr_s": float(ev.over_dr_s), "over_new_dr_s": float(ev.over_new_dr_s)}


def _product_rows(run_dir: Path) -> dict:
    import results

    summary = results.load(run_dir, "summary")
    rows = summary[summary.stage == "survey"]
    keep = ["info", "dr_visited", "dr_assigned", "forbidden_s", "outside_roi_s",
            "final_error_ft", "final_alt_error_ft", "min_agl_ft", "path_length_ft",
            "over_dr_s", "over_new_dr_s"] + [c for c in rows.columns if c.startswith("ledger_")]
    return {r["uav_id"]: {k: (float(r[k]) if isinstance(r[k], float) else int(r[k]))
                          for k in keep} for r in rows.to_dict("records")}


def _side(ctx: PlainContext, plans: list, orders: dict, product: dict) -> dict:
    """One variant's figures: per UAV and the team, with the ratios product / plain."""
    from orchestrator.tables import stage_ledger
    from planning.objective.team import combine_team

    evals = [p.evaluation for p in plans]
    team = combine_team(ctx.arrays, evals, ctx.weights)
    ledger = stage_ledger([t.uav_task for t in ctx.tasks], evals, ctx.arrays, ctx.turn)
    uavs = {}
    for p, t, led in zip(plans, ctx.tasks, ledger.uavs, strict=True):
        plain = {**_figures(p.evaluation, t.uav_task), "feasible": p.feasible,
                 "airspeed_fps": p.airspeed_fps, "agl_ft": p.agl_ft,
                 "spacing_ft": p.spacing_ft, "lanes_kept": list(p.lanes_kept),
                 "lanes_total": list(p.lanes_total), "loops": p.loops,
                 "dr_order": orders[p.uav_id], **{k: float(v) for k, v in led.row().items()},
                 "candidates": list(p.candidates)}
        prod = product.get(p.uav_id, {})
        ratio = prod.get("info", math.nan) / plain["info"] if plain["info"] > 0 else math.nan
        uavs[p.uav_id] = {"plain": plain, "product": prod, "ratio": ratio}
    prod_team = product.get("team", {}).get("info", math.nan)
    return {"uavs": uavs,
            "team": {"plain_info": float(team.info), "product_info": prod_team,
                     "ratio": prod_team / float(team.info) if team.info > 0 else math.nan,
                     "plain_feasible": all(p.feasible for p in plans),
                     "plain_ledger": {k: float(v) for k, v in ledger.team_row().items()},
                     "product_ledger": {k: v for k, v in product.get("team", {}).items()
                                        if k.startswith("ledger_")},
                     "product_below": [u for u, r in uavs.items() if r["ratio"] < 1.0]}}


def _better(a: PlainPlan, b: PlainPlan) -> PlainPlan:
    """The feasible one, else the one with more information."""
    return max((a, b), key=lambda p: (p.feasible, p.evaluation.components.info))


def compare_run(run_dir, dense: bool = True) -> dict:
    """The plain survey of a finished run next to the product's survey (module docstring).

    Parameters
    ----------
    run_dir : path-like
        A finished ``uavplan run`` (a ``survey`` stage in its ``summary`` table).
    dense : bool
        Also the variant that may fly lanes at half the plain spacing (per UAV the better of
        the plain survey and the half-spaced one): a plain survey that does not circle away
        its spare seconds.

    Returns
    -------
    dict
        ``uavs``: per UAV ``plain`` (figures, feasibility, airspeed, lanes, ledger),
        ``product`` (its ``summary`` row) and ``ratio`` (product / plain information);
        ``team``: both team informations, their ratio and the ledgers; ``dense``: the same
        for the variant (with ``dense``).
    """
    run_dir = Path(run_dir)
    scenario, orders = _read_run(run_dir)
    ctx = build_context(scenario, orders)
    product = _product_rows(run_dir)
    plans = [plan_uav(ctx, j) for j in range(len(ctx.tasks))]
    out = {"run_dir": str(run_dir), "scenario": scenario.name,
           **_side(ctx, plans, orders, product)}
    if dense:
        fine = [_better(p, plan_uav(ctx, j, (0.5,))) for j, p in enumerate(plans)]
        out["dense"] = _side(ctx, fine, orders, product)
    return out


def main(argv=None) -> int:
    """``python -m benchmarks.plain_survey RUN_DIR [--out FILE]``: print the comparison."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.plain_survey",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--out", help="also write the JSON here")
    ap.add_argument("--no-dense", action="store_true",
                    help="the plain spacing only (no half-spaced variant)")
    args = ap.parse_args(argv)
    text = json.dumps(compare_run(args.run_dir, dense=not args.no_dense), indent=1,
                      default=float)
    if args.out:
        Path(args.out).write_text(text + "\n")
    sys.stdout.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
