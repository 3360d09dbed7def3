"""Path optimization (paper §5.4, §5.5): the GA engine, its stages and their tasks.

- :mod:`~planning.paths.ga` — the generational GA engine shared by both stages: operators by
  name, elitism, SameResult, adaptive weights, migration, picklable island state;
- :mod:`~planning.paths.seed_path` — the SEED_PATH stage (§5.4): chromosome, population,
  operators, decoding;
- :mod:`~planning.paths.tasks` — what an evaluator runs: decode, fly, score.
"""

from planning.paths.ga import (
    OPERATORS,
    Evaluations,
    FitnessModel,
    GaParams,
    IslandState,
    Migrants,
    Operation,
    OperatorSpec,
    Parent,
    register_operator,
)
from planning.paths.seed_path import (
    SeedLayout,
    build_layout,
    initial_population,
    route_legs,
    seed_operations,
)
from planning.paths.tasks import EvalResources, SeedPathTask, build_resources, refine_seed_task

__all__ = [
    "OPERATORS",
    "EvalResources",
    "Evaluations",
    "FitnessModel",
    "GaParams",
    "IslandState",
    "Migrants",
    "Operation",
    "OperatorSpec",
    "Parent",
    "SeedLayout",
    "SeedPathTask",
    "build_layout",
    "build_resources",
    "initial_population",
    "refine_seed_task",
    "register_operator",
    "route_legs",
    "seed_operations",
]
