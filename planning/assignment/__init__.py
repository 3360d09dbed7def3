"""Which UAV visits which DR, and in what order (paper §5.3, SPEC §6).

- :mod:`~planning.assignment.distances` — FR-aware distances between start, DR centres and
  final points (visibility graph, or the paper's pattern search), with their polylines;
- :mod:`~planning.assignment.problem` — the mTSP instance (eq. 7) and its feasibility;
- :mod:`~planning.assignment.chromosome` — the paper's chromosome (Fig. 5);
- :mod:`~planning.assignment.operators` — the paper's four operators and our local search;
- :mod:`~planning.assignment.kernels` — their compiled kernels;
- :mod:`~planning.assignment.mtsp` — the GA.
"""

from planning.assignment.distances import DistanceTable, distance_matrix
from planning.assignment.mtsp import (
    GenerationStats,
    MtspGaParams,
    MtspResult,
    UavAssignment,
    settings_from_scenario,
    solve_mtsp,
)
from planning.assignment.operators import local_search
from planning.assignment.problem import (
    InfeasibleAssignmentError,
    MtspProblem,
    check_feasibility,
    cruise_airspeed_fps,
    problem_from_scenario,
    scenario_points,
    turn_angles,
)

__all__ = [
    "DistanceTable",
    "GenerationStats",
    "InfeasibleAssignmentError",
    "MtspGaParams",
    "MtspProblem",
    "MtspResult",
    "UavAssignment",
    "check_feasibility",
    "cruise_airspeed_fps",
    "distance_matrix",
    "local_search",
    "problem_from_scenario",
    "scenario_points",
    "settings_from_scenario",
    "solve_mtsp",
    "turn_angles",
]
