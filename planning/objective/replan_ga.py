"""The final GA warm-started from a re-planned route, within a wall budget (SPEC §14).

At an event time :class:`~planning.objective.replan.FlyTask` gives each re-planned UAV a
route-engine route from its executed state (:func:`planning.paths.online.replan_route`). This
module then runs the final stage's GA (§5.5.7) on the rest of that UAV's mission, in this
process (no Ray), and keeps its result only where it is safe and better
(:func:`warm_start_event`):

1. **The rest as a task of its own** (:func:`rest_task`): start = the executed position,
   altitude, course and airspeed at the switch ``t0`` (trimmed flight there), mission time =
   the time left less the route engine's reserve (the slack of its route's arrival), the
   UAV's DRs on the regions as they are then (``world.arrays``).
2. **Its final problem** (:func:`planning.paths.final.problem.build_problem`): the run's
   final-stage operators and repeats, the regions then, the team map (below) as
   ``team_coverage``; evaluated by :class:`planning.paths.tasks.FinalPathTask` on those
   regions and the team map (team-aware information, SPEC §11).
3. **The population** (:func:`warm_population`): the route flown by the 6-DOF into a final
   genome (:func:`planning.paths.routes.plan_genome`, from the same trimmed start the
   evaluator flies: the warm start, evaluated exactly as the route was flown) and its §5.5.1
   perturbations (:func:`planning.paths.final.chromosome.initial_population`).
4. **The GA** (:func:`evolve_rest`): the final breeder, the fitness model of the final stage
   (feasible first, the scenario's weights, adapted every ``weights.adapt_every``), the run's
   final-stage population, elites and SameResult limit; it stops at the first of the
   generation cap (:attr:`ReplanGa.generations`, else the run's ``final.max_generations``),
   SameResult, or the wall deadline (a generation is not started when the longest so far
   would overrun it; the first is taken as twice generation 0). All its randomness comes
   from one Generator per draw, event time and UAV spawned from the study's seed
   (:meth:`ReplanGa.generator`).
5. **Acceptance** (:func:`predict`, :func:`accepted`): the GA's best path (the reference
   rule's best) becomes a waypoint route by the export's simplification
   (:attr:`ReplanGa.to_route`), and a second one holding the route engine's lane height up
   to its last DR (:func:`lane_height`); flown from the executed state in the mean wind by the
   mission's follower, it must keep every tolerance the route-engine route's own prediction
   keeps (final point, FRs and their clearance, ROI, AGL, each DR the route visits) and
   gather strictly more information on the team map (the better of the two that does).
   Otherwise the route-engine route stays.

The team map of a UAV is the team's executed coverage up to ``t0`` and the predicted rests
(flown from their states in the mean wind) of the other UAVs: a kept plan's rest, a new
route, or a GA result kept earlier in the same event (UAVs in scenario order).

The wall budget is the event's, route engine included: each UAV left gets an equal share of
what remains. With :attr:`ReplanGa.generations` set the wall budget is not applied, so a
study is the same on every machine (the figures of a wall-bound GA depend on the machine's
speed and load).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["MIN_REST_S", "NO_GA", "GaResult", "ReplanGa", "UavRest", "accepted", "evolve_rest",
           "lane_height", "predict", "rest_task", "warm_population", "warm_start_event",
           "world_resources"]

#: No GA on a rest shorter than this (s): too little mission left to change.
MIN_REST_S = 60.0
#: Seconds of the event's wall budget kept for each GA UAV's acceptance flights.
_FINISH_S = 0.3
#: The first generation's duration, estimated as this many times generation 0's.
_FIRST_GENERATION = 2.0


@dataclass(frozen=True)
class ReplanGa:
    """How the GA after a re-plan runs (module docstring).

    Parameters
    ----------
    wall_s : float
        The event's wall budget, s, route engine included (``--replan-s``); 0: no GA.
    generations : int or None
        Generation cap; given, the wall budget is not applied (reproducible studies). None:
        the run's ``final.max_generations`` and the wall budget.
    entropy : int
    spawn_key : tuple of int
        The GA streams' place in the study seed's spawn tree
        (:func:`orchestrator.streams.replan_spawn_key`).
    to_route : callable
        ``to_route(path, task, world) -> Route``: the waypoint route of a flown path
        (``t_s, east_ft, north_ft, alt_ft``) of the rest of ``task`` on ``world``'s regions
        (the export's simplification and timing, :func:`orchestrator.missions.rest_route`).

    Raises
    ------
    ValueError
        If the budget is negative or not finite, the cap negative, or the GA is on without
        ``to_route``.
    """

    wall_s: float = 0.0
    generations: int | None = None
    entropy: int = 0
    spawn_key: tuple = ()
    to_route: Callable | None = None

    def __post_init__(self):
        if not (math.isfinite(self.wall_s) and self.wall_s >= 0):
            raise ValueError(f"replan GA: wall_s must be finite and >= 0, got {self.wall_s}")
        if self.generations is not None and self.generations < 0:
            raise ValueError(f"replan GA: generations must be >= 0, got {self.generations}")
        if self.on and self.to_route is None:
            raise ValueError("replan GA: to_route is needed when the GA is on")

    @property
    def on(self) -> bool:
        """Whether the GA runs at all."""
        return self.wall_s > 0

    @property
    def timed(self) -> bool:
        """Whether the wall budget stops the GA (no generation cap given)."""
        return self.generations is None

    def generator(self, draw: int, event: int, uav: int) -> np.random.Generator:
        """The GA's Generator of UAV ``uav`` at event time ``event`` of draw ``draw``."""
        seq = np.random.SeedSequence(self.entropy, spawn_key=(*self.spawn_key, int(draw),
                                                              int(event), int(uav)))
        return np.random.Generator(np.random.PCG64(seq))


#: The GA off (``--replan-s 0``): the re-plan is the route engine's alone.
NO_GA = ReplanGa()


@dataclass(frozen=True)
class GaResult:
    """What the GA did for one UAV at one event time (the ``replans`` table's ``ga_*``).

    Attributes
    ----------
    generations : int
        Generations run after generation 0 (0: none, or no GA).
    wall_s : float
        Wall seconds of the GA and its acceptance flights.
    kept : bool
        Whether the GA's route replaced the route engine's.
    info_before, info_after : float
        Predicted information on the team map of the route engine's route and of the GA's
        route (NaN where the GA did not run, ``info_after`` NaN where it found nothing better
        than its warm start).
    """

    generations: int = 0
    wall_s: float = 0.0
    kept: bool = False
    info_before: float = math.nan
    info_after: float = math.nan

    def row(self) -> dict:
        """The ``replans`` columns."""
        return {"ga_generations": int(self.generations), "ga_wall_s": float(self.wall_s),
                "ga_kept": bool(self.kept), "ga_info_before": float(self.info_before),
                "ga_info_after": float(self.info_after)}


# --------------------------------------------------------------------------- the rest


def rest_task(task, world, drs, start_task, t0: int):
    """The rest of ``task`` from the switch ``t0`` as a task of its own.

    ``start_task`` is ``task`` with its start at the executed state (position, altitude,
    course, airspeed at ``t0``); the DR order is ``drs`` (ids) on ``world``'s DRs; the
    mission time is what is left less the route engine's reserve (``survey.reserve_s``): the
    GA's path ends on the final point that much early, and its route flies the rest of its
    arrival window to the mission's end (:meth:`~planning.flight.guidance.Route.on_time`),
    the slack gusts take (without it a GA route flown at the top airspeed to the end arrived
    9 s late in light gusts, 830 ft off).
    """
    from planning.objective.after_event import world_task

    rest = world_task(start_task, world, drs)
    left = task.mission_time_s - t0 - world.scenario.planner.survey.reserve_s
    return dataclasses.replace(rest, mission_time_s=float(max(left, 1.0)))


def _layout(rest, world, terrain, mutation_rate: float):
    """The final genome layout of ``rest`` (one heading per second of the time left)."""
    from planning.paths.final.chromosome import FinalLayout

    arrays, roi = world.arrays, world.scenario.roi
    lo, hi = arrays.airspeed_range_fps
    return FinalLayout(uav_id=rest.uav_id, start=rest.start,
                       start_heading_rad=rest.start_heading_rad,
                       start_airspeed_fps=rest.start_airspeed_fps, final=rest.final,
                       airspeed_fps=(float(lo), float(hi)),
                       min_alt_ft=float(arrays.min_agl_ft) + float(terrain.min_ft),
                       min_agl_ft=float(arrays.min_agl_ft),
                       roi_ft=(float(roi.width_ft), float(roi.height_ft)),
                       mutation_rate=float(mutation_rate),
                       n_steps=max(1, math.ceil(rest.mission_time_s - 1e-9)))


def world_resources(world, resources):
    """``resources`` with an objective evaluator on ``world``'s regions (same terrain, model)."""
    from planning.objective.evaluator import Evaluator
    from planning.paths.tasks import EvalResources

    return EvalResources(world.arrays, resources.terrain, resources.flight_model,
                         Evaluator(world.arrays, resources.flight_model))


def warm_population(world, res, rest, route, offset_s: float, team, turn, rng):
    """``(layout, warm-start genome, population)`` of the rest (module docstring, 3).

    ``offset_s``: the route's arrival time less the rest's (mission seconds): the switch and
    the reserve (:func:`rest_task`), so that the route, flown on the rest's clock, ends when
    the rest does.
    """
    from planning.paths.final.chromosome import initial_population
    from planning.paths.routes import RouteContext, RouteStart, plan_genome

    sc = world.scenario
    layout = _layout(rest, world, res.terrain, sc.planner.final.mutation_rate)
    ctx = RouteContext(rest, layout, world.area, turn, res.flight_model, world.arrays,
                       res.terrain, sc.planner.survey,
                       RouteStart(0, np.asarray(rest.start[:2], dtype=np.float64), None, None,
                                  team))
    shifted = dataclasses.replace(route, arrive_s=route.arrive_s - offset_s)
    g0 = plan_genome(ctx, shifted)
    return layout, g0, initial_population(g0, layout, sc.planner.final.population, rng)


def evolve_rest(world, res, rest, route, offset_s: float, team, turn, rng, generations: int,
                deadline: float | None):
    """The GA on the rest (module docstring, 2-4): ``(best genome or None, generations, task)``.

    The best is the reference rule's best of the last population, None where it is the warm
    start itself (nothing better found). ``offset_s`` as :func:`warm_population`'s;
    ``deadline`` is a :func:`time.perf_counter` time.
    """
    from planning.ga.engine import GaParams, evolve, new_state, reference_index, stopped
    from planning.ga.island import IslandGA
    from planning.objective.fitness import ObjectiveFitness
    from planning.objective.weights import Weights
    from planning.paths.final.breeder import final_breeder
    from planning.paths.final.problem import build_problem
    from planning.paths.tasks import FinalPathTask

    sc = world.scenario
    cfg = sc.planner.final
    weights0 = Weights.from_settings(sc.planner.weights, world.arrays)
    layout, g0, pop = warm_population(world, res, rest, route, offset_s, team, turn, rng)
    task = FinalPathTask(layout, rest, weights0)
    first = task.evaluate(res, g0[None], team)
    problem = dataclasses.replace(build_problem(
        layout=layout, task=rest, arrays=world.arrays, forbidden=world.fr_polygons,
        flight_model=res.flight_model, seed_summary=first.summaries[0], base_weights=weights0,
        proposed=cfg.operators, operator_repeats=cfg.operator_repeats, turn=turn,
        desired=[r.polygon for r in sc.regions.desired], survey_settings=sc.planner.survey),
        team_coverage=team)
    model = ObjectiveFitness(rest, sc.planner.weights, world.arrays.n_dr, weights0,
                             feasible_first=True)
    params = GaParams(population=cfg.population, elites=cfg.elites,
                      max_generations=int(generations),
                      same_result_limit=cfg.same_result_limit, operations=())
    state = new_state("replan", rest.uav_id, 0, pop, weights0, rng)
    strategy = IslandGA(params, model, problem, lambda g: task.evaluate(res, g, team),
                        sc.planner.weights.adapt_every, final_breeder)
    started = time.perf_counter()
    evolve(state, strategy, 0)  # generation 0: the warm start and its perturbations
    # a generation's duration, estimated: the longest so far, the first at twice generation
    # 0's (a brood is the population less the elites, and the proposed children are flown up
    # to operator_repeats times)
    longest = _FIRST_GENERATION * (time.perf_counter() - started)
    while not stopped(state, params):
        started = time.perf_counter()
        if deadline is not None and started + longest >= deadline:
            break
        evolve(state, strategy, 1)
        longest = max(longest, time.perf_counter() - started)
    best = state.genomes[reference_index(state, model)]
    if np.array_equal(best, g0):
        return None, state.generation, task
    return best, state.generation, task


# --------------------------------------------------------------------------- acceptance


def predict(world, task, drs, flight, team, weights) -> tuple[dict, float, object]:
    """A predicted rest's tolerances, its information on the team map, its evaluation.

    ``flight`` is the rest flown from the executed state in the mean wind (a
    :class:`~planning.flight.guidance.RouteFlight`); the tolerances are the ``replans``
    table's, on ``world``'s regions: ``final``, ``fr`` (no second in an FR grown by its
    margin, positive clearance to the FR polygons), ``roi``, ``agl`` (no crash) and one
    ``dr:<id>`` per DR of ``drs`` (visited).
    """
    from planning.objective.after_event import world_task
    from planning.objective.clearance import fr_clearance_ft
    from planning.objective.kernel import objective_from_trajectory

    traj = flight.trajectory
    wt = world_task(task, world, drs)
    ev = objective_from_trajectory(world.arrays, wt, weights, traj, keep_coverage=True,
                                   base_coverage=team)
    clear = (fr_clearance_ft(traj["east_ft"], traj["north_ft"], world.fr_polygons)
             if world.fr_polygons else math.inf)
    ok = {"final": bool(task.tolerances.final_ok(ev.final_horizontal_ft,
                                                 ev.final_alt_error_ft)),
          "fr": bool(ev.forbidden_s <= 0.0 and clear > 0.0),
          "roi": bool(ev.outside_roi_s <= 0.0),
          "agl": bool(ev.min_agl_ft >= world.arrays.min_agl_ft and not ev.crashed
                      and not traj.diverged)}
    ids = list(world.dr_ids)
    for d in drs:
        if d in ids:
            ok[f"dr:{d}"] = bool(ev.dr_visited[ids.index(d)])
    return ok, float(ev.components.info), ev


def accepted(before: dict, info_before: float, after: dict, info_after: float) -> bool:
    """Every tolerance ``before`` keeps kept ``after``, and strictly more information."""
    return all(after.get(k, False) for k, v in before.items() if v) and (
        info_after > info_before)


# --------------------------------------------------------------------------- one event


@dataclass(frozen=True, eq=False)
class UavRest:
    """One UAV's rest at an event time, as :func:`warm_start_event` reads it.

    Attributes
    ----------
    task : planning.objective.task.UavTask
        The UAV's own task (final point, tolerances, mission time).
    start_task : planning.objective.task.UavTask
        ``task`` started at the executed state at the switch.
    drs : tuple of str
        Its DRs from now on.
    route : planning.flight.guidance.Route
        What it would fly from the switch: the kept plan's rest or the route engine's route.
    fly : callable
        ``fly(route) -> RouteFlight``: a route flown from the executed state in the mean wind
        by the mission's follower (to the mission's end).
    ga : bool
        Whether the GA runs for it (re-planned, not escaping an FR, time left).
    """

    task: object
    start_task: object
    drs: tuple
    route: object
    fly: Callable
    ga: bool


def warm_start_event(ga: ReplanGa, world, resources, rests: list, covered, t0: int, turn,
                     draw: int, event: int, deadline: float | None):
    """The GA after the re-plan of one event time (module docstring), UAV by UAV.

    Parameters
    ----------
    ga : ReplanGa
    world : planning.paths.online.World
    resources : planning.paths.tasks.EvalResources
    rests : list of UavRest or None
        Per UAV (scenario order); None: no state or no time left.
    covered : numpy.ndarray
        ``(M,)`` the team's executed coverage up to ``t0`` on ``world.arrays``.
    t0 : int
        The switch.
    turn : planning.paths.final.kinematics.TurnModel
    draw, event : int
        The draw and event time (the GA's streams).
    deadline : float or None
        :func:`time.perf_counter` time by which the event's re-plan ends (None: no wall
        budget).

    Returns
    -------
    list
        Per UAV ``(route or None, GaResult)``: the GA's route where it was kept.
    """
    from planning.objective.information import team_coverage
    from planning.objective.weights import Weights

    weights = Weights.from_settings(world.scenario.planner.weights, world.arrays)
    flown = {j: r.fly(r.route) for j, r in enumerate(rests) if r is not None}
    cover = {j: predict(world, rests[j].task, rests[j].drs, f, covered, weights)[2].coverage
             for j, f in flown.items()}
    res = world_resources(world, resources)
    cap = ga.generations if ga.generations is not None else world.scenario.planner.final.\
        max_generations
    out = [(None, GaResult(), None) for _ in rests]
    todo = [j for j, r in enumerate(rests) if r is not None and r.ga
            and r.task.mission_time_s - t0 >= MIN_REST_S]
    for n_left, j in zip(range(len(todo), 0, -1), todo, strict=True):
        r = rests[j]
        team = team_coverage([covered, *[c for i, c in cover.items() if i != j]])
        until = None
        if deadline is not None:
            until = time.perf_counter() + (deadline - time.perf_counter()) / n_left - _FINISH_S
        out[j] = _one(ga, world, res, r, flown[j], team, t0, turn,
                      ga.generator(draw, event, j), cap, until, weights)
        if out[j][0] is not None:  # the others' team maps see the GA's rest from now on
            cover[j] = predict(world, r.task, r.drs, out[j][2], covered, weights)[2].coverage
    return [(route, result) for route, result, _flight in out]


def _one(ga, world, res, r: UavRest, flown, team, t0, turn, rng, cap, until, weights):
    """One UAV's GA and acceptance: ``(route or None, GaResult, its flight or None)``.

    ``flown`` is the route engine's route flown from the executed state.
    """
    started = time.perf_counter()
    before, info_before, _ev = predict(world, r.task, r.drs, flown, team, weights)
    if until is not None and time.perf_counter() >= until:
        return None, GaResult(0, time.perf_counter() - started, False, info_before), None
    rest = rest_task(r.task, world, r.drs, r.start_task, t0)
    offset = r.route.arrive_s - rest.mission_time_s if math.isfinite(r.route.arrive_s) else t0
    best, gens, task = evolve_rest(world, res, rest, r.route, offset, team, turn, rng, cap,
                                   until)
    if best is None:
        return None, GaResult(gens, time.perf_counter() - started, False, info_before), None
    path = task.fly(res, best, keep=True).trajectory
    route = ga.to_route(path, r.task, world)
    tried = []  # (kept, information, route, flight), best last
    for cand in (route, lane_height(route, world)):
        if cand is not None:
            flight = r.fly(cand)
            after, info_after, _ev = predict(world, r.task, r.drs, flight, team, weights)
            tried.append((accepted(before, info_before, after, info_after), info_after, cand,
                          flight))
    kept, info_after, route, flight = max(tried, key=lambda c: c[:2])
    result = GaResult(gens, time.perf_counter() - started, kept, info_before, info_after)
    return (route, result, flight) if kept else (None, result, None)


def lane_height(route, world):
    """``route`` at the route engine's lane height up to its last DR (or None: no DR).

    The final genome's decoder keeps its altitude commands clear of the highest terrain
    under the dead-reckoned track of two 5 s windows (:func:`planning.flight.commands.
    clear_terrain`), so a GA path flies higher than the follower needs to, holding a height
    over the terrain ahead: on paper-s1 some 120 ft higher than the route engine's route, 12 %
    less information over the same lanes. As the route engine's routes do, the segments up to
    the last one over a DR hold its lowest route AGL
    (:attr:`planning.paths.routes.RouteContext.agl_min`) over the terrain ahead; the rest
    (the way home) keeps the GA path's altitudes.
    """
    from planning.flight.guidance import Route
    from planning.objective.kernel import sample_regions
    from planning.paths.routes import lane_agl_ft

    p = route.points_ft
    dr, _fr = sample_regions(world.arrays, p[:, 0], p[:, 1])
    over = np.flatnonzero((dr[:-1] >= 0) | (dr[1:] >= 0))
    if not len(over):
        return None
    lanes = np.arange(len(p) - 1) <= over[-1]
    lane = lane_agl_ft(float(world.arrays.min_agl_ft))
    agl = np.where(lanes, np.fmax(route.agl_ft, lane), route.agl_ft)
    return Route(p, route.airspeed_fps, np.where(lanes, np.nan, route.alt_ft), agl,
                 arrive_s=route.arrive_s)
