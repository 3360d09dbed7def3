"""The final stage (§5.5, SPEC §7): the paper's proposed operators on the flown trajectory.

- :mod:`~planning.paths.final.chromosome` — the final genome (heading per 1 s, airspeed and
  altitude per 5 s), its population from the best seed path, decoding and repair;
- :mod:`~planning.paths.final.summary` — the per-second flight summary the operators read;
- :mod:`~planning.paths.final.kinematics` — the aircraft's response as a kinematic model, and
  pursuit guidance along a polyline;
- :mod:`~planning.paths.final.detours` — shortest FR-free polylines;
- :mod:`~planning.paths.final.problem` — what the operators read besides the parent;
- :mod:`~planning.paths.final.splice` — replace a stretch, rejoining the parent in place and
  in time;
- :mod:`~planning.paths.final.operators` — PFFR, PTDR, PTDR2, SRDR, ATES, CALT, RIDR, PTFP,
  the information operators, crossover and mutation (rows of the one operator table,
  :data:`planning.ga.registry.OPERATORS`);
- :mod:`~planning.paths.final.breeder` — the main loop of the paper's pseudo-code.
"""

from planning.paths.final.breeder import defects, final_breeder, propose
from planning.paths.final.chromosome import FinalLayout, initial_population, seed_genome
from planning.paths.final.problem import FinalProblem, build_problem
from planning.paths.final.summary import FlightSummary, summarize

__all__ = [
    "FinalLayout",
    "FinalProblem",
    "FlightSummary",
    "build_problem",
    "defects",
    "final_breeder",
    "initial_population",
    "propose",
    "seed_genome",
    "summarize",
]
