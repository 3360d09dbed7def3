"""The survey-grid stage of a run (SPEC §11): one survey plan per UAV, on the evaluators.

Each UAV's survey grid (:mod:`planning.paths.survey`) is planned on an evaluator actor — every
candidate is flown by the 6-DOF and scored there — all UAVs at once. With ``--planner survey``
the plans are the run's result and this module also makes the rows of the GA tables the run
would otherwise have (one ``generations`` and one ``elites`` row per UAV, generation 0), so
that a survey run holds the same tables as a GA run; with ``--planner ga`` each plan joins
its UAV's final-stage population.
"""

from __future__ import annotations

import numpy as np

from planning.objective.reference import reference_scores
from planning.objective.rows import crash_counts
from planning.paths.survey import SurveyPlan
from planning.paths.tasks import FinalPathTask, SurveyTask
from results.schemas import COMPONENTS, WEIGHTS

__all__ = ["STAGE_SURVEY", "plan_surveys", "survey_ga_rows", "survey_picks"]

STAGE_SURVEY = "survey"


def plan_surveys(evaluators, final_tasks: list[FinalPathTask], area, turn, settings,
                 faults=None) -> list[SurveyPlan]:
    """Every UAV's survey plan, planned on the run's evaluators (one UAV per call).

    ``evaluators`` is the run's :class:`~orchestrator.recovery.EvaluatorSet`; a plan whose
    evaluator was lost is planned again on a live one (plans are deterministic).
    """
    import ray

    from orchestrator.recovery import retry_lost

    tasks = [ray.put(SurveyTask(t, area, turn, settings)) for t in final_tasks]

    def launch(j):
        handles = evaluators.handles
        return handles[j % len(handles)].survey.remote(tasks[j])

    plans = retry_lost(range(len(tasks)), launch, lambda failed: evaluators.check(faults))
    return [plans[j] for j in range(len(tasks))]


def survey_picks(plans: list[SurveyPlan], weights0, tolerances,
                 min_agl_ft: float) -> dict[str, dict]:
    """The plans as a stage's picks, keyed by UAV (the shape of ``orchestrator.stage.best_of``).

    Feasibility and fitness by the reference rule (SPEC §5) under the base weights.
    """
    out = {}
    for p in plans:
        row = np.asarray(p.row, dtype=np.float64)
        ok, ref = reference_scores(row[None], weights0, tolerances, min_agl_ft)
        out[p.uav_id] = {"island": 0, "index": 0, "fitness": float(ref[0]),
                         "fitness_ref": float(ref[0]), "feasible": bool(ok[0]),
                         "genome": np.asarray(p.genome), "components": row, "generation": 0}
    return out


def survey_ga_rows(plans: list[SurveyPlan], picks: dict[str, dict], weights0,
                   wall_s: float) -> tuple[list[dict], list[dict]]:
    """``generations`` and ``elites`` rows of a survey-only run: generation 0, one per UAV.

    The plan is the one individual: best, mean and worst fitness are its fitness under the
    base weights (``picks``, :func:`survey_picks`); ``evaluations`` the candidates flown for
    it; ``wall_s`` the stage's time.
    """
    gens, elites = [], []
    for plan in plans:
        pick = picks[plan.uav_id]
        f = pick["fitness_ref"]
        row = pick["components"]
        comps = {c: float(row[k]) for k, c in enumerate(COMPONENTS)}
        gens.append({"stage": STAGE_SURVEY, "uav_id": plan.uav_id, "island": 0,
                     "generation": 0, "best_fitness": f, "mean_fitness": f, "std_fitness": 0.0,
                     "worst_fitness": f, "best_fitness_ref": f, "best_feasible": pick["feasible"],
                     "evaluations": len(plan.candidates), "immigrants": 0,
                     **crash_counts(row[None]), "wall_s": float(wall_s), **comps,
                     **{"w_" + w: float(getattr(weights0, w)) for w in WEIGHTS}})
        elites.append({"stage": STAGE_SURVEY, "uav_id": plan.uav_id, "island": 0,
                       "generation": 0, "rank": 0, "fitness": f, **comps,
                       "genome": np.asarray(plan.genome, dtype=np.float32)})
    return gens, elites
