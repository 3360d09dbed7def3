"""The route search of a run (SPEC §15): each UAV's survey grid searched at the route level.

Between the survey grid and the final GA, each UAV's route search
(:mod:`planning.paths.route_search`) starts from its survey grid's choice and flies
``planner.final.route_evaluations`` candidates on an evaluator, every UAV at once, each
under the team map of the other UAVs' survey plans (what its route *adds* to them). The
searches of one round step together (Jacobi), so the driver then takes the found routes in
as a team, UAV by UAV in scenario order: a UAV's route replaces its survey plan only where
the team's standing under one consistent map (:func:`planning.objective.coordination.team_standing`:
feasible first, then the team's information) rises and the team's reference fitness does not
fall. The kept routes join their UAVs' final-stage populations unperturbed; the rest of the
run is the paper's final GA.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.objective.coordination import team_maps_without_each, team_standing
from planning.objective.rows import evaluation_row
from planning.paths.route_search import RouteChoice
from planning.paths.tasks import RouteSearchTask, SurveyTask

__all__ = ["RouteStageResult", "search_routes"]


@dataclass(frozen=True, eq=False)
class RouteStageResult:
    """The route stage's outcome: per UAV a kept route (or None) and the record.

    Attributes
    ----------
    genomes : list of numpy.ndarray or None
        Per UAV (scenario order): the kept route's genome, None where the survey plan stays.
    flights : list
        Per UAV: the kept route's flight (trajectory and coverage kept), or None.
    rows : list
        Per UAV: the kept route's components row (on its own map), or None.
    record : dict
        ``run.json``'s ``route_search``: per UAV the start and found information on the team
        map, evaluations, moves kept, whether the team kept it and the choice; and the team's
        information before and after.
    """

    genomes: list
    flights: list
    rows: list
    record: dict


def search_routes(evaluators, tasks, surveys, survey_flights, area, turn, settings,
                  evaluations: int, rngs, models, arrays, faults=None) -> RouteStageResult:
    """Every UAV's route search on the evaluators, then the team's acceptance (module docstring).

    Parameters
    ----------
    evaluators : orchestrator.recovery.EvaluatorSet
    tasks : list of planning.paths.tasks.FinalPathTask
    surveys : list of planning.paths.survey.SurveyPlan
    survey_flights : list of planning.objective.evaluation.Evaluation
        The survey plans flown with coverage kept.
    area, turn, settings
        The survey area, turn model and survey settings (as for the survey stage).
    evaluations : int
        Candidates per UAV (``planner.final.route_evaluations``).
    rngs : list of numpy.random.Generator
        Per UAV: its route-search stream (:func:`orchestrator.streams.route_streams`).
    models : list
        Per UAV: its reference rule (``reference(rows)``), as the team turns use.
    arrays : planning.world.arrays.ScenarioArrays
    faults : optional
        The run's fault injection (tests).
    """
    import ray

    from orchestrator.session import reflown
    from orchestrator.survey_stage import longest_first

    n = len(tasks)
    coverages = [f.coverage for f in survey_flights]
    teams = team_maps_without_each(coverages)
    search = []
    for j in range(n):
        team = teams[j]
        start = RouteChoice.uniform(surveys[j].spec, tasks[j].uav_task.dr_order,
                                    surveys[j].densify)
        search.append(ray.put(RouteSearchTask(SurveyTask(tasks[j], area, turn, settings),
                                              start, evaluations, rngs[j], team)))

    found = evaluators.spread(longest_first(tasks),
                              lambda h, j: h.route_search.remote(search[j]), faults)
    results = [found[j] for j in range(n)]
    flights = reflown(evaluators, [ray.put(t) for t in tasks], [r.genome for r in results],
                      faults)
    found_rows = [evaluation_row(f, t.uav_task.dr_order)
                  for f, t in zip(flights, tasks, strict=True)]
    rows = [np.asarray(s.row, dtype=np.float64) for s in surveys]
    covs = list(coverages)
    before = team_standing(arrays, models, rows, covs)
    standing, kept = before, []
    for j in range(n):
        trial_rows, trial_covs = list(rows), list(covs)
        trial_rows[j] = found_rows[j]
        trial_covs[j] = flights[j].coverage
        trial = team_standing(arrays, models, trial_rows, trial_covs)
        ok = ((trial.feasible, trial.info) > (standing.feasible, standing.info)
              and trial.fitness_ref >= standing.fitness_ref)
        kept.append(ok)
        if ok:
            rows, covs, standing = trial_rows, trial_covs, trial
    record = {
        "evaluations_per_uav": int(evaluations),
        "team_info_before": before.info, "team_info_after": standing.info,
        "team_fitness_ref_before": before.fitness_ref,
        "team_fitness_ref_after": standing.fitness_ref,
        "uavs": {tasks[j].uav_task.uav_id: {
            "start_info": float(r.start_row[0]), "info": float(r.row[0]),
            "evaluations": int(r.evaluations), "moves_kept": int(r.accepted),
            "kept": bool(kept[j]), "choice": r.choice.describe()}
            for j, r in enumerate(results)},
    }
    return RouteStageResult([r.genome if k else None for r, k in zip(results, kept, strict=True)],
                            [f if k else None for f, k in zip(flights, kept, strict=True)],
                            [r if k else None for r, k in zip(found_rows, kept, strict=True)],
                            record)
