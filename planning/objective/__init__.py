"""The objective (paper §3, SPEC §5): what a flown path is worth.

- :mod:`~planning.objective.task` — one UAV's task after the mTSP, its commands, the
  tolerances of a good plan;
- :mod:`~planning.objective.information` — collected information CI (§3.1);
- :mod:`~planning.objective.kernel` — the one-pass kernel: CI, forces, FR penalty, final
  point, energy, clearance;
- :mod:`~planning.objective.evaluation` — components and evaluations;
- :mod:`~planning.objective.weights` — the weights, the fitness formula, their adaptation;
- :mod:`~planning.objective.evaluator` — fly and evaluate (one-off or with a reused buffer);
- :mod:`~planning.objective.team` — all UAVs on one shared coverage map;
- :mod:`~planning.objective.rows` — the components row an evaluator returns;
- :mod:`~planning.objective.reference` — the reference rule that ranks "best";
- :mod:`~planning.objective.fitness` — the objective as the GA engine's fitness model.
"""

from planning.objective.evaluation import COMPONENT_NAMES, Components, Evaluation, TeamEvaluation
from planning.objective.evaluator import Evaluator, default_model, default_weights, evaluate, fly
from planning.objective.fitness import ObjectiveFitness
from planning.objective.information import (
    collect_information,
    coverage_info,
    footprint_samples,
    new_coverage,
    reference_coverage,
    team_coverage,
)
from planning.objective.kernel import REPEL_RANGE, objective_from_trajectory, sample_regions
from planning.objective.reference import (
    feasible_rows,
    reference_best,
    reference_order,
    reference_scores,
)
from planning.objective.rows import ROW, ROW_COLUMNS, evaluation_row, row_outcome, score_rows
from planning.objective.task import VISIT_S, Commands, Tolerances, UavTask, task_from_scenario
from planning.objective.team import combine_team, evaluate_team
from planning.objective.weights import (
    WEIGHT_NAMES,
    Weights,
    adapt_weights,
    adaptation_due,
    fitness_of,
)

__all__ = [
    "COMPONENT_NAMES",
    "REPEL_RANGE",
    "ROW",
    "ROW_COLUMNS",
    "VISIT_S",
    "WEIGHT_NAMES",
    "Commands",
    "Components",
    "Evaluation",
    "Evaluator",
    "ObjectiveFitness",
    "TeamEvaluation",
    "Tolerances",
    "UavTask",
    "Weights",
    "adapt_weights",
    "adaptation_due",
    "collect_information",
    "combine_team",
    "coverage_info",
    "default_model",
    "default_weights",
    "evaluate",
    "evaluate_team",
    "evaluation_row",
    "feasible_rows",
    "fitness_of",
    "fly",
    "footprint_samples",
    "new_coverage",
    "objective_from_trajectory",
    "reference_best",
    "reference_coverage",
    "reference_order",
    "reference_scores",
    "row_outcome",
    "sample_regions",
    "score_rows",
    "task_from_scenario",
    "team_coverage",
]
