"""Each stage's setups: per UAV, what its islands need (SPEC §7, §11).

:func:`seed_setups` builds the seed-path stage's (§5.4) from the mTSP's DR orders;
:func:`final_setups` the final stage's (§5.5) from each UAV's best seed path (and its survey
grid, SPEC §11). :func:`stage_params` turns a stage's settings into the GA engine's
parameters; the helpers below compute what both stages and the survey grid share once per
run (information bounds, the calibrated turn model, the survey area).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from orchestrator.islands import UavSetup
from orchestrator.options import STAGE_FINAL, STAGE_SEED
from orchestrator.streams import STREAM_FINAL, STREAM_SEED
from planning.ga import engine as ga
from planning.world.terrain import Terrain

__all__ = [
    "DecoderTerrain",
    "Stage",
    "final_layout",
    "final_population",
    "final_setups",
    "final_stage",
    "final_tasks",
    "info_bounds",
    "seed_setup",
    "seed_setups",
    "seed_stage",
    "stage_params",
    "survey_area",
    "turn_model",
]


@dataclass(frozen=True)
class Stage:
    """A GA stage as the driver runs it: per UAV its setup, and what breeds every island.

    Parameters
    ----------
    name : str
        ``seed`` or ``final`` (the tables' ``stage``).
    stream : int
        The stage's random stream (:mod:`orchestrator.streams`).
    setups : list of UavSetup
        One per UAV, in scenario order.
    params : planning.ga.engine.GaParams
        Population, elites, stop rules and the classical breeder's operations.
    breeder : callable
        ``breeder(state, params, problem, model, n_children, evaluate)``
        (:data:`planning.ga.engine.Breeder`).
    problems : list, optional
        The operators' problems, put in the object store once (the final stage's); without
        them each setup's ``problem`` travels with its islands.
    team_aware : bool
        Whether each UAV's information counts against the others' plans (SPEC §11).
    coordination : Coordination, optional
        A team-aware stage's conflict classes (SPEC §15).
    """

    name: str
    stream: int
    setups: list[UavSetup]
    params: ga.GaParams
    breeder: ga.Breeder = ga.classical_breeder
    problems: list | None = None
    team_aware: bool = False
    coordination: Coordination | None = None


@dataclass(frozen=True, eq=False)
class Coordination:
    """Who steps with whom in a team-aware stage (:mod:`planning.objective.coordination`).

    Parameters
    ----------
    arrays : planning.world.arrays.ScenarioArrays
    classes : list of list of int
        UAV indices (scenario order) per class, in turn order.
    """

    arrays: object
    classes: list[list[int]]


def stage_params(settings, operations: tuple[ga.Operation, ...] = ()) -> ga.GaParams:
    """The GA engine's parameters of a stage's settings (``planner.seed_path`` / ``.final``)."""
    return ga.GaParams(population=settings.population, elites=settings.elites,
                       max_generations=settings.max_generations,
                       same_result_limit=settings.same_result_limit, operations=operations)


def seed_stage(scenario, setups: list[UavSetup]) -> Stage:
    """The seed-path stage (§5.4): the classical breeder with crossover then mutation."""
    from planning.paths import seed_operations

    return Stage(STAGE_SEED, STREAM_SEED, setups,
                 stage_params(scenario.planner.seed_path, seed_operations()))


def final_stage(scenario, setups: list[UavSetup], problems: list, arrays) -> Stage:
    """The final stage (§5.5.7): its breeder chooses the operators itself (no operations).

    A team-aware stage steps its UAVs by the conflict classes of :func:`team_coordination`.
    """
    from planning.paths.final import final_breeder

    cfg = scenario.planner.final
    coordination = None
    if cfg.team_aware:
        coordination = team_coordination(scenario, arrays, [s.task.uav_task for s in setups])
    return Stage(STAGE_FINAL, STREAM_FINAL, setups, stage_params(cfg), final_breeder,
                 problems, cfg.team_aware, coordination)


def team_coordination(scenario, arrays, uav_tasks) -> Coordination:
    """The conflict classes of the UAVs: which may reach a common DR cell (SPEC §15).

    Reach at the top airspeed plus the mean wind's speed, grown by the outer view cone at
    :data:`~planning.objective.coordination.FOOTPRINT_AGL_FACTOR` times the minimum AGL.
    """
    from planning.objective.coordination import (
        FOOTPRINT_AGL_FACTOR,
        conflict_classes,
        reach_mask,
    )

    wind = math.hypot(arrays.wind_east_fps, arrays.wind_north_fps)
    v = float(arrays.airspeed_range_fps[1]) + wind
    footprint = float(arrays.tan_half[-1]) * FOOTPRINT_AGL_FACTOR * float(arrays.min_agl_ft)
    reach = [reach_mask(arrays, t.start, t.final, t.mission_time_s, v, footprint)
             for t in uav_tasks]
    return Coordination(arrays, conflict_classes(reach))


def seed_setups(scenario, table, mtsp_result, arrays, terrain) -> list[UavSetup]:
    """Per UAV: the seed-path stage's task, layout, fitness model and initial population."""
    from planning.objective import ObjectiveFitness, Weights, task_from_scenario
    from planning.paths import SeedPathTask, seed_path

    weights0 = Weights.from_settings(scenario.planner.weights, arrays)
    dr_ids = {u.uav_id: list(u.dr_ids) for u in mtsp_result.uavs}
    population = scenario.planner.seed_path.population
    out = []
    for j, uav in enumerate(scenario.uavs):
        order = dr_ids[uav.id]
        legs = seed_path.route_legs(table, [f"{uav.id}.start", *order, f"{uav.id}.final"])
        task = task_from_scenario(scenario, j, order, arrays=arrays)
        layout = seed_path.build_layout(
            uav, scenario.aircraft, legs, roi_ft=(scenario.roi.width_ft, scenario.roi.height_ft),
            mutation_rate=scenario.planner.seed_path.mutation_rate, terrain=terrain,
            dr_areas_ft2=[float(arrays.dr_areas_ft2[k]) for k in task.dr_order])
        model = ObjectiveFitness(task, scenario.planner.weights, arrays.n_dr, weights0)
        out.append(seed_setup(SeedPathTask(layout, task, weights0), model, weights0,
                               population))
    return out


def seed_setup(task, model, weights0, population: int) -> UavSetup:
    """A UAV's seed-stage setup around ``task`` (its layout is the operators' problem)."""
    from planning.paths import initial_population

    layout = task.layout
    return UavSetup(layout.uav_id, task, layout, model, weights0,
                    lambda rng: initial_population(layout, population, rng),
                    len(task.uav_task.dr_order))


def final_layout(seed: UavSetup, cfg):
    """The final stage's genome layout of a UAV (the seed stage's bounds, §5.5)."""
    from planning.paths.final import FinalLayout

    seed_layout = seed.problem
    return FinalLayout(**{**seed_layout.envelope(), "mutation_rate": cfg.mutation_rate},
                       n_steps=seed_layout.n_steps)


def final_tasks(scenario, seed_setups: list[UavSetup], weights0) -> list:
    """Per UAV: the final stage's evaluation task (its layout, the UAV's task)."""
    from planning.paths import FinalPathTask

    cfg = scenario.planner.final
    return [FinalPathTask(final_layout(s, cfg), s.task.uav_task, weights0) for s in seed_setups]


def final_setups(scenario, arrays, seed_setups: list[UavSetup], seed_best: dict,
                  seed_flights, weights0, terrain, *, turn=None, surveys=None,
                  survey_flights=None, routes=None) -> tuple[list[UavSetup], list]:
    """Per UAV: the final stage's task, problem, model and population from its best seed path.

    With ``surveys`` (one :class:`~planning.paths.survey.SurveyPlan` per UAV, flown in
    ``survey_flights``) the survey grid joins the initial population unperturbed (SPEC §11);
    ``routes`` (an :class:`~orchestrator.route_stage.RouteStageResult`) adds each UAV's kept
    route the same way. The perturbed copies are made of whichever starting path ranks first
    under the reference rule, and the operators' schedule comes from that one's flight.

    Returns the setups and the operators' problems (put in the object store by the caller).
    """
    from planning.flight.autopilot import closed_loop_model
    from planning.paths.final import build_problem, seed_genome, summarize

    cfg = scenario.planner.final
    flight_model = closed_loop_model(arrays.aircraft_model)
    forbidden = [r.polygon for r in scenario.regions.forbidden]
    tasks = final_tasks(scenario, seed_setups, weights0)
    setups, problems = [], []
    for j, (s, flight) in enumerate(zip(seed_setups, seed_flights, strict=True)):
        ftask = tasks[j]
        layout, task = ftask.layout, ftask.uav_task
        commands = s.task.commands(DecoderTerrain(terrain), seed_best[s.uav_id]["genome"])
        starts = [(seed_genome(commands, layout), flight)]
        model = replace(s.model, feasible_first=True)
        rows = []  # the other starting paths' components rows
        if surveys is not None:
            starts.append((np.asarray(surveys[j].genome), survey_flights[j]))
            rows.append(surveys[j].row)
        if routes is not None and routes.genomes[j] is not None:
            starts.append((np.asarray(routes.genomes[j]), routes.flights[j]))
            rows.append(routes.rows[j])
        if rows:
            rows.insert(0, seed_best[s.uav_id]["components"])
            ok, ref = model.reference(np.stack(rows))
            first = int(np.lexsort((np.arange(len(rows)), -ref, ~np.asarray(ok, dtype=bool)))[0])
            starts.insert(0, starts.pop(first))
        (g0, first_flight), others = starts[0], [g for g, _ in starts[1:]]
        problem = build_problem(layout=layout, task=task, arrays=arrays, forbidden=forbidden,
                                flight_model=flight_model,
                                seed_summary=summarize(first_flight, first_flight.trajectory,
                                                       arrays),
                                base_weights=weights0, proposed=cfg.operators,
                                operator_repeats=cfg.operator_repeats, turn=turn,
                                desired=[r.polygon for r in scenario.regions.desired],
                                survey_settings=scenario.planner.survey)
        setups.append(UavSetup(s.uav_id, ftask, problem, model, weights0,
                               final_population(g0, layout, cfg.population, others),
                               s.n_assigned, s.references))
        problems.append(problem)
    return setups, problems


@dataclass(frozen=True)
class DecoderTerrain:
    """The one field of :class:`planning.paths.tasks.EvalResources` a decoder reads."""

    terrain: Terrain


def final_population(g0, layout, size: int, others=()):
    """``population(rng)`` of the final stage: ``g0`` perturbed, ``others`` as they are."""
    from planning.paths.final import initial_population

    return lambda rng: initial_population(g0, layout, size, rng, others)


def info_bounds(scenario, arrays, uav_tasks) -> tuple[list[float], float]:
    """Each UAV's information bound and the team's (SPEC §11)."""
    from planning.objective.bound import info_bound, team_info_bound

    polygons = [r.polygon for r in scenario.regions.desired]
    v_max = float(scenario.aircraft.airspeed_fps[1])
    return ([info_bound(arrays, t, polygons, v_max) for t in uav_tasks],
            team_info_bound(arrays, uav_tasks, polygons, v_max))


def turn_model(arrays):
    """The aircraft's kinematic response, calibrated on the 6-DOF once per run."""
    from planning.flight.autopilot import closed_loop_model
    from planning.paths.final.kinematics import calibrate_turn_model

    lo, hi = arrays.airspeed_range_fps
    return calibrate_turn_model(closed_loop_model(arrays.aircraft_model),
                                (lo, 0.5 * (lo + hi), hi))


def survey_area(scenario, arrays, turn):
    """The survey grid's view of the regions, with the final stage's detour margin."""
    from planning.paths.final.problem import detour_margin_ft
    from planning.paths.survey import build_survey_area

    lo, hi = arrays.airspeed_range_fps
    margin = detour_margin_ft(turn, arrays, 0.5 * (lo + hi))
    return build_survey_area([r.polygon for r in scenario.regions.desired],
                             [r.polygon for r in scenario.regions.forbidden],
                             (scenario.roi.width_ft, scenario.roi.height_ft), margin,
                             arrays.cell_ft)
