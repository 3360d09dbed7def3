"""The assignment of a scenario: FR-aware distances, then the mTSP (§5.3, SPEC §6, §11).

:func:`assign` is what ``uavplan run`` and ``uavplan assign`` both do: the distance matrix of
the scenario's points (§5.3.1), the mTSP instance (eq. 7) with each DR's imaging workload in
its path lengths (:mod:`planning.assignment.shares`), solved by the paper's GA; if no
assignment fits the UAVs' time with the workload, the paper's distances alone.
"""

from __future__ import annotations

from dataclasses import dataclass

from planning.assignment.distances import distance_matrix
from planning.assignment.mtsp import MtspResult, rescored, settings_from_scenario, solve_mtsp
from planning.assignment.problem import (
    InfeasibleAssignmentError,
    MtspProblem,
    check_feasibility,
    problem_from_scenario,
    scenario_points,
)
from planning.assignment.shares import service_lengths, with_service

__all__ = ["Assignment", "assign"]


@dataclass(frozen=True, eq=False)
class Assignment:
    """A scenario's distances and mTSP solution.

    Attributes
    ----------
    table : planning.assignment.distances.DistanceTable
    problem : MtspProblem
        The instance on the plain distances (what the result's lengths are measured on).
    result : planning.assignment.mtsp.MtspResult
    workload : {"imaging", "distance"}
        Whether the mTSP weighed the DRs' imaging workload or the distances alone.
    distances_s, mtsp_s : float
        Seconds each took.
    """

    table: object
    problem: MtspProblem
    result: MtspResult
    workload: str
    distances_s: float
    mtsp_s: float


def assign(scenario, rng_factory) -> Assignment:
    """Distances and the workload-aware mTSP of a (configured) scenario.

    Parameters
    ----------
    scenario : planning.world.scenario.Scenario
    rng_factory : callable
        ``rng_factory() -> numpy.random.Generator``: the mTSP's stream, fresh for each solve
        (the fallback solves again from the same stream).

    Raises
    ------
    InfeasibleAssignmentError
        If no assignment satisfies the constraints even on the plain distances.
    ValueError
        If a point lies inside an (inflated) FR.
    """
    import time

    t0 = time.perf_counter()
    pts, ids = scenario_points(scenario)
    forbidden = [r.polygon for r in scenario.regions.forbidden]
    table = distance_matrix(pts, ids, forbidden, scenario.planner.distance_method)
    t1 = time.perf_counter()
    problem = problem_from_scenario(scenario, table)
    check_feasibility(problem)
    # no wall-clock limit: it would make the assignment depend on the machine's speed
    settings = settings_from_scenario(scenario)
    try:
        workload = with_service(problem, service_lengths(scenario))
        result = rescored(solve_mtsp(workload, settings, rng_factory()), problem)
        kind = "imaging"
    except InfeasibleAssignmentError:
        result = solve_mtsp(problem, settings, rng_factory())
        kind = "distance"
    return Assignment(table, problem, result, kind, t1 - t0, time.perf_counter() - t1)
