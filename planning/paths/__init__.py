"""Path optimization (paper §5.4, §5.5): the two stages and their tasks.

- :mod:`~planning.paths.seed_path` — the SEED_PATH stage (§5.4): chromosome, population,
  operators, decoding;
- :mod:`~planning.paths.final` — the final stage (§5.5): its chromosome, kinematic model,
  detours, operators and breeder;
- :mod:`~planning.paths.tasks` — what an evaluator runs: decode, fly, score;
- :mod:`~planning.paths.survey`, :mod:`~planning.paths.lanes`, :mod:`~planning.paths.routes`
  — the survey grid to beat (SPEC §11).

The GA engine both stages run on, and the one operator table, are :mod:`planning.ga`.
"""

from planning.paths.seed_path import (
    SeedLayout,
    build_layout,
    initial_population,
    route_legs,
    seed_operations,
)
from planning.paths.tasks import (
    EvalResources,
    FinalPathTask,
    SeedPathTask,
    build_resources,
    refine_seed_task,
)

__all__ = [
    "EvalResources",
    "FinalPathTask",
    "SeedLayout",
    "SeedPathTask",
    "build_layout",
    "build_resources",
    "initial_population",
    "refine_seed_task",
    "route_legs",
    "seed_operations",
]
