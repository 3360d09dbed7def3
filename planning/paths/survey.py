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
  grown by the margin, :mod:`planning.paths.final.detours`), every grid's entry corner and
  direction chosen together for the shortest transits and turns of the whole route
  (:func:`planning.paths.entries.route_patterns`);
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
- transits at the top airspeed (no information is gathered there: every second saved goes
  to lanes, SPEC §15), lanes at the candidate's airspeed;
- lane airspeed, height and spacing per UAV by the information they give: every candidate
  (airspeed × AGL, and at the lowest AGL × lane spacing — a finer single grid beats a first
  pass plus part of a denser one in the same seconds;
  :class:`~planning.world.scenario.SurveySettings`, the scenario's ``planner.survey``) is
  flown and scored; then the best few again (:attr:`SurveySettings.refine`) with part of the
  climb to the final altitude flown over their last lanes where their final leg circles to
  climb, and with lanes dropped by DR area per second where lanes were dropped
  (:func:`_refinements`); the plan is the best feasible one (the reference rule's
  tolerances), by information.

The result's genome is a final-stage genome (heading per 1 s, airspeed and altitude per 5 s),
flown and scored like any other path. The grid's geometry, its fit to the time and its flight
are the route engine's (:mod:`planning.paths.routes`), which the final stage's information
operators also use.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from planning.objective.reference import feasible_rows, reference_best
from planning.objective.rows import ROW, ROW_COLUMNS, evaluation_row, score_rows
from planning.objective.task import UavTask
from planning.paths.final.kinematics import TurnModel
from planning.paths.routes import (
    RouteContext,
    RouteSpec,
    RouteStart,
    fit_grids,
    fits_full_grid,
    lanes_flown,
    plan_genome,
    route_of,
)
from planning.paths.survey_area import SurveyArea, build_survey_area
from planning.world.scenario import SurveySettings

__all__ = ["SurveyArea", "SurveyPlan", "SurveySettings", "build_survey_area", "plan_survey",
           "survey_context"]

_BISECTIONS = 7  # of the AGL at which a full grid just fits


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
        Every candidate tried: its settings, information and the tolerances' figures.
    spec : RouteSpec
        The chosen route parameters (where a route search starts,
        :mod:`planning.paths.route_search`).
    densify : bool
        Whether denser-pass lanes were added where time was left.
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
    spec: RouteSpec
    densify: bool


def survey_context(final_task, area: SurveyArea, turn: TurnModel, resources,
                   settings: SurveySettings, start: RouteStart | None = None) -> RouteContext:
    """The route engine's context of one UAV (from the mission's start by default)."""
    task = final_task.uav_task
    start = start or RouteStart(0, np.asarray(task.start[:2], dtype=np.float64))
    return RouteContext(task, final_task.layout, area, turn, resources.flight_model,
                        resources.arrays, resources.terrain, settings, start)


def _agl_for_full_grid(ctx: RouteContext, speed: float, lead: float, top: float) -> float:
    """The lowest AGL at which a full first-pass grid fits the time (bisection)."""
    lo_agl, hi_agl = ctx.agl_min, max(ctx.agl_min * 8.0, 4000.0)
    drs = ctx.task.dr_order

    def fits(agl: float) -> bool:
        spec = RouteSpec(speed, agl, lead, top, route_entries=ctx.settings.route_entries)
        return fits_full_grid(ctx, drs, spec)

    if fits(lo_agl):
        return lo_agl
    if not fits(hi_agl):
        return hi_agl
    for _ in range(_BISECTIONS):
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
    ctx = survey_context(final_task, area, turn, resources, settings)
    lo, hi = layout.airspeed_fps
    tried = []
    for frac, lead in itertools.product(settings.speed_fractions, settings.lead_turns):
        speed = lo + frac * (hi - lo)
        full = _agl_for_full_grid(ctx, speed, lead, hi)
        agls = sorted({max(ctx.agl_min, full * f) for f in settings.agl_factors}
                      | {ctx.agl_min})
        grids_tried = [(agl, 1.0) for agl in agls]  # (AGL, spacing factor)
        grids_tried += [(ctx.agl_min, f) for f in settings.spacing_factors if f < 1.0]
        for agl, factor in grids_tried:
            # transits at the top airspeed; at the lowest AGL a denser pass where time is left
            spec = RouteSpec(speed, agl, lead, hi, factor,
                             route_entries=settings.route_entries)
            densify = agl <= ctx.agl_min + 1e-6 and factor == 1.0
            tried.append(_candidate(ctx, final_task, resources, spec, densify))
    rows = np.stack([t.row for t in tried])
    ok = feasible_rows(rows, task.tolerances, task.min_agl_ft)
    for spec, densify in _refinements(tried, ok, settings):
        got = _candidate(ctx, final_task, resources, spec, densify, tried)
        if got is not None:
            tried.append(got)
    rows = np.stack([t.row for t in tried])
    ok = feasible_rows(rows, task.tolerances, task.min_agl_ft)
    info = rows[:, ROW["info"]]
    best = int(np.argmax(np.where(ok, info, -np.inf))) if ok.any() else reference_best(
        ok, score_rows(rows, weights))
    chosen = tried[best]
    spec = chosen.spec
    kept, total = lanes_flown(chosen.grids)
    return SurveyPlan(
        uav_id=task.uav_id, genome=chosen.genome, row=chosen.row, airspeed_fps=spec.speed,
        agl_ft=spec.agl, spacing_ft=ctx.spacing(spec.agl, spec.spacing_factor),
        lanes_kept=kept, lanes_total=total, loops=chosen.loops, route_ft=chosen.points,
        candidates=tuple(_candidate_record(ctx, c, f, task)
                         for c, f in zip(tried, ok, strict=True)),
        spec=spec, densify=chosen.densify)


@dataclass(frozen=True, eq=False)
class _Candidate:
    """One survey candidate: its route's parameters, the fitted grids and route, its score.

    Attributes
    ----------
    spec : RouteSpec
    grids : list
        The fitted lanes per DR (:func:`planning.paths.routes.fit_grids`).
    loops : int
        Loiter loops before the final point.
    points : numpy.ndarray
        The route's points (ft).
    genome : numpy.ndarray
        The route as a final-stage genome.
    row : numpy.ndarray
        Its components row.
    densify : bool
        Whether a denser pass was added where time was left.
    """

    spec: RouteSpec
    grids: list
    loops: int
    points: np.ndarray
    genome: np.ndarray
    row: np.ndarray
    densify: bool

    def flies(self, points: np.ndarray, loops: int, spec: RouteSpec, densify: bool) -> bool:
        """Whether a route of these points, loops and settings is this one's (not flown again)."""
        return (self.densify == densify and self.loops == loops
                and np.array_equal(self.points, points)
                and self.spec.climb_share == spec.climb_share)


def _candidate(ctx: RouteContext, final_task, resources, spec: RouteSpec, densify: bool,
               tried: list[_Candidate] | None = None) -> _Candidate | None:
    """One candidate fitted, flown and scored; None when its route is one of ``tried``'s."""
    task = final_task.uav_task
    grids, loops = fit_grids(ctx, task.dr_order, spec, densify=densify)
    route, points = route_of(ctx, grids, spec, loops)
    if tried is not None and any(t.flies(points, loops, spec, densify) for t in tried):
        return None
    genome = plan_genome(ctx, route)
    ev = final_task.fly(resources, genome)
    return _Candidate(spec, grids, loops, points, genome, evaluation_row(ev, task.dr_order),
                      densify)


def _refinements(tried: list[_Candidate], ok: np.ndarray, settings: SurveySettings):
    """Variants of the best :attr:`SurveySettings.refine` feasible candidates (by information).

    Each with the climb to the final altitude partly over its last lanes
    (:attr:`SurveySettings.climb_shares`, where the final leg circles to climb:
    :attr:`~planning.paths.routes.RouteSpec.climb_share`) and with lanes dropped by area per
    second instead of fairly (where lanes were dropped:
    :attr:`~planning.paths.routes.RouteSpec.efficient_drop`).
    """
    info = np.array([t.row[ROW["info"]] for t in tried])
    order = [i for i in np.argsort(-info, kind="stable") if ok[i]][:settings.refine]
    out = []
    for i in order:
        t = tried[i]
        kept, total = lanes_flown(t.grids)
        dropped = any(k < n for k, n in zip(kept, total, strict=True))
        drops = (False, True) if dropped else (False,)
        shares = [0.0] + ([c for c in settings.climb_shares if c > 0.0] if t.loops > 0 else [])
        for share, efficient in itertools.product(shares, drops):
            if share == 0.0 and not efficient:
                continue
            out.append((replace(t.spec, climb_share=share, efficient_drop=efficient), t.densify))
    return out


def _candidate_record(ctx: RouteContext, candidate: _Candidate, feasible: bool,
                      task: UavTask) -> dict:
    """What a candidate gave: its settings, information and the tolerances' figures."""
    spec, loops, row = candidate.spec, candidate.loops, candidate.row
    return {"airspeed_fps": spec.speed, "agl_ft": spec.agl,
            "spacing_ft": ctx.spacing(spec.agl, spec.spacing_factor),
            "lead_turns": spec.lead, "climb_share": spec.climb_share,
            "efficient_drop": spec.efficient_drop, "loops": loops, "info": float(row[ROW["info"]]),
            "feasible": bool(feasible),
            "forbidden_s": float(row[ROW["forbidden_s"]]),
            "outside_roi_s": float(row[ROW["outside_roi_s"]]),
            "final_horizontal_ft": float(row[ROW["final_horizontal_ft"]]),
            "final_alt_error_ft": float(row[ROW["final_alt_error_ft"]]),
            "min_agl_ft": float(row[ROW["min_agl_ft"]]),
            "visited": int(np.sum(row[len(ROW_COLUMNS):] > 0.5)),
            "assigned": len(task.dr_order)}
