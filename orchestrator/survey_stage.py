"""The survey-grid stage of a run (SPEC §11): one survey plan per UAV, on the evaluators.

Each UAV's survey grid (:mod:`planning.paths.survey`) is planned on an evaluator actor — every
candidate is flown by the 6-DOF and scored there — all UAVs at once. With ``--planner survey``
the plans are the run's result (their GA-table rows: :func:`orchestrator.tables.survey_ga_rows`);
with ``--planner ga`` each plan joins its UAV's final-stage population.
"""

from __future__ import annotations

import numpy as np

from planning.objective.reference import reference_scores
from planning.paths.survey import SurveyPlan
from planning.paths.tasks import FinalPathTask, SurveyTask

__all__ = ["STAGE_SURVEY", "longest_first", "plan_surveys", "survey_picks"]

STAGE_SURVEY = "survey"


def plan_surveys(evaluators, final_tasks: list[FinalPathTask], area, turn, settings,
                 faults=None) -> list[SurveyPlan]:
    """Every UAV's survey plan, planned on the run's evaluators (one UAV per call).

    ``evaluators`` is the run's :class:`~orchestrator.recovery.EvaluatorSet`: the UAVs go to
    every evaluator as it becomes free (:meth:`~orchestrator.recovery.EvaluatorSet.spread`),
    and a plan whose evaluator was lost is planned again on a live one (plans are
    deterministic).
    """
    import ray

    tasks = [ray.put(SurveyTask(t, area, turn, settings)) for t in final_tasks]
    plans = evaluators.spread(longest_first(final_tasks),
                              lambda h, j: h.survey.remote(tasks[j]), faults)
    return [plans[j] for j in range(len(tasks))]


def longest_first(final_tasks: list[FinalPathTask]) -> list[int]:
    """UAV indices by mission time, longest first: the order per-UAV work is handed out.

    On fewer evaluators than UAVs the longest pieces start first, so none is left for last.
    """
    return sorted(range(len(final_tasks)),
                  key=lambda j: (-final_tasks[j].uav_task.mission_time_s, j))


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
