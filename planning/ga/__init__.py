"""The genetic-algorithm machinery every stage shares (§5.3.7, §5.4, §5.5.7), paths aside.

- :mod:`~planning.ga.engine` — the generational GA engine of the seed-path and final stages:
  operations by name, elitism, SameResult, adaptive weights, migration, picklable island
  state;
- :mod:`~planning.ga.registry` — the one operator table of all three GAs (mTSP, seed path,
  final), with descriptive names and the paper's acronyms as aliases.

It knows nothing of paths, Ray or files: :mod:`planning.assignment` and :mod:`planning.paths`
build on it, never the other way round.
"""

from planning.ga.engine import (
    GENOME_DTYPE,
    Brood,
    Evaluations,
    FitnessModel,
    GaParams,
    IslandState,
    Migrants,
    Operation,
    Parent,
)
from planning.ga.registry import OPERATORS, OperatorRegistry, OperatorSpec

__all__ = [
    "GENOME_DTYPE",
    "OPERATORS",
    "Brood",
    "Evaluations",
    "FitnessModel",
    "GaParams",
    "IslandState",
    "Migrants",
    "Operation",
    "OperatorRegistry",
    "OperatorSpec",
    "Parent",
]
