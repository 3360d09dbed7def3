"""The genetic-algorithm machinery every stage shares (§5.3.7, §5.4, §5.5.7), paths aside.

- :mod:`~planning.ga.engine` — the one generational loop all three GAs run (mTSP, seed path,
  final), each supplying a :class:`~planning.ga.engine.Strategy`; elitism, SameResult,
  re-ranking after adaptation and one record per generation in one place; picklable
  population state, and the path GAs' operations by name;
- :mod:`~planning.ga.island` — the path GAs' strategy on one island
  (:class:`~planning.ga.island.IslandGA`) and migration;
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
    Operation,
    Parent,
    Strategy,
    evolve,
)
from planning.ga.island import IslandGA, Migrants
from planning.ga.registry import OPERATORS, OperatorRegistry, OperatorSpec

__all__ = [
    "GENOME_DTYPE",
    "OPERATORS",
    "Brood",
    "Evaluations",
    "FitnessModel",
    "GaParams",
    "IslandGA",
    "IslandState",
    "Migrants",
    "Operation",
    "OperatorRegistry",
    "OperatorSpec",
    "Parent",
    "Strategy",
    "evolve",
]
