"""Benchmark of the mTSP GA (§5.3) against Google OR-Tools routing (``uavplan bench mtsp``).

Instances: the three paper scenarios (FR-aware visibility distances, the scenarios' own count
and length limits) and the public mTSP instance eil51 with m = 3 and m = 5 (single depot =
node 1, minsum, at least one city per salesman, unrounded Euclidean distances; best known
445.99 and 471.69 from the LKH-3 mTSP results). With alpha = 0 both solvers optimize the same
objective under the same time budget; OR-Tools uses guided local search. For the paper
scenarios a second row per scenario runs the GA with the scenario's turn weight alpha > 0 and
re-scores OR-Tools' (turn-blind) routes under the same alpha.

OR-Tools is a test/bench dependency only; it is imported here, lazily.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from planning.assignment.chromosome import encode
from planning.assignment.distances import distance_matrix
from planning.assignment.mtsp import MtspGaParams, solve_mtsp
from planning.assignment.problem import MtspProblem, problem_from_scenario, scenario_points
from scenarios import shipped

__all__ = ["eil51_problem", "main", "ortools_routes", "paper_problems", "rescore", "run"]

EIL51 = Path(__file__).resolve().parent / "data" / "eil51.tsp"  # TSPLIB, public
PAPER = ("paper-s1", "paper-s2", "paper-s3")
BEST_KNOWN = {3: 445.99, 5: 471.69}


def read_tsplib(path: Path) -> np.ndarray:
    """Node coordinates ``(n, 2)`` of a TSPLIB ``EUC_2D`` file."""
    coords, inside = [], False
    for line in path.read_text().splitlines():
        word = line.strip()
        if word.startswith("NODE_COORD_SECTION"):
            inside = True
        elif word == "EOF":
            break
        elif inside and word:
            _, x, y = word.split()[:3]
            coords.append((float(x), float(y)))
    return np.array(coords)


def eil51_problem(m: int, path: Path = EIL51) -> MtspProblem:
    """eil51 as an ``m``-salesman minsum mTSP: depot node 1, >= 1 city each, no length limit."""
    xy = read_tsplib(path)
    dist = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1)
    n = len(xy) - 1
    return MtspProblem(
        distance_ft=dist, starts=(0,) * m, finals=(0,) * m, min_drs=(1,) * m,
        max_drs=(n,) * m, max_length_ft=(math.inf,) * m, dr_indices=tuple(range(1, n + 1)),
        coords=xy, turn_weight=0.0,
        point_ids=("depot", *(f"city{i + 2}" for i in range(n))),
    )


def paper_problems(name: str) -> tuple[MtspProblem, MtspProblem]:
    """The mTSP of a paper scenario with alpha = 0 and with its own ``turn_weight``.

    Visibility distances over ``scenarios/<name>.yaml``, computed once for both.
    """
    from scenarios.loader import load_scenario

    scenario = load_scenario(shipped(name), check_environment=False)
    points, ids = scenario_points(scenario)
    forbidden = [r.polygon for r in scenario.regions.forbidden]
    table = distance_matrix(points, ids, forbidden, method=scenario.planner.distance_method)
    return (problem_from_scenario(scenario, table, turn_weight=0.0),
            problem_from_scenario(scenario, table))


def ortools_routes(problem: MtspProblem, time_limit_s: float) -> list[list[int]]:
    """Solve the alpha = 0 problem with OR-Tools routing (guided local search).

    Same constraints: per-UAV start and final node, ``min_drs``/``max_drs`` by a count
    dimension, ``max_length_ft`` by a distance dimension. Distances are scaled to integers
    (about 1e6 for the longest arc); the returned routes are re-scored exactly by the caller.

    Returns
    -------
    list of list of int
        Per UAV its DR point indices in order.
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    dist = problem.distance_ft
    scale = 1e6 / max(float(dist.max()), 1e-9)
    arcs = np.rint(dist * scale).astype(np.int64)
    m = problem.n_uavs
    manager = pywrapcp.RoutingIndexManager(len(dist), m, list(problem.starts),
                                           list(problem.finals))
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(arcs.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    caps = [int(min(lim * scale, 2**62)) if math.isfinite(lim) else 2**62
            for lim in problem.max_length_ft]
    routing.AddDimensionWithVehicleCapacity(transit, 0, caps, True, "length")
    is_dr = np.zeros(len(dist), dtype=np.int64)
    is_dr[list(problem.dr_indices)] = 1
    counter = routing.RegisterUnaryTransitVector(is_dr.tolist())
    routing.AddDimensionWithVehicleCapacity(counter, 0, list(problem.max_drs), True, "count")
    count = routing.GetDimensionOrDie("count")
    for v in range(m):
        count.CumulVar(routing.End(v)).SetMin(problem.min_drs[v])
    depots = set(problem.starts) | set(problem.finals)
    for node in range(len(dist)):  # points that are neither DR nor depot: optional, free
        if not is_dr[node] and node not in depots:
            routing.AddDisjunction([manager.NodeToIndex(node)], 0)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
    params.time_limit.FromMilliseconds(int(time_limit_s * 1000))
    solution = routing.SolveWithParameters(params)
    if solution is None:
        raise RuntimeError("OR-Tools found no solution")
    routes = []
    for v in range(m):
        index, route = solution.Value(routing.NextVar(routing.Start(v))), []
        while not routing.IsEnd(index):
            route.append(manager.IndexToNode(index))
            index = solution.Value(routing.NextVar(index))
        routes.append(route)
    return routes


def rescore(problem: MtspProblem, routes: list[list[int]]) -> tuple[float, float]:
    """Eq. 7 cost and total turn cost of given routes under ``problem.turn_weight``."""
    label = {p: k + 2 for k, p in enumerate(problem.dr_indices)}
    chromosome = encode([[label[p] for p in r] for r in routes])
    cost, violation, lengths, thetas = problem.evaluate(chromosome)
    if violation > 0:
        raise RuntimeError("OR-Tools routes violate the constraints")
    turn = float(np.sum(problem.turn_cost(lengths, thetas)))
    return cost, turn


def _ga(problem: MtspProblem, budget_s: float, seed: int):
    settings = MtspGaParams(population=100, max_generations=100_000, same_result_limit=200,
                            time_limit_s=budget_s)
    return solve_mtsp(problem, settings, np.random.default_rng(np.random.SeedSequence(seed)))


def _row(instance: str, problem: MtspProblem, budget_s: float, seed: int,
         best_known: float | None, ortools: tuple[list[list[int]], float] | None = None
         ) -> dict:
    """One benchmark row; ``ortools`` = (routes, seconds) to re-score instead of solving."""
    result = _ga(problem, budget_s, seed)
    if ortools is None:
        t0 = time.perf_counter()
        routes = ortools_routes(problem, budget_s)
        ort_s = time.perf_counter() - t0
    else:
        routes, ort_s = ortools
    ort_cost, ort_turn = rescore(problem, routes)
    row = {
        "instance": instance,
        "ga_cost": round(result.cost, 4),
        "ga_s": round(result.wall_s, 3),
        "ga_generations": len(result.generations) - 1,
        "ortools_cost": round(ort_cost, 4),
        "gap_pct": round(100.0 * (result.cost - ort_cost) / ort_cost, 4),
        "best_known": best_known,
        "alpha": problem.turn_weight,
        "ortools_s": round(ort_s, 3),
    }
    if best_known is not None:
        row["gap_best_known_pct"] = round(100.0 * (result.cost - best_known) / best_known, 4)
    if problem.turn_weight > 0:
        row["ga_turn_cost"] = round(sum(u.turn_cost for u in result.uavs), 4)
        row["ortools_turn_cost"] = round(ort_turn, 4)
    row["_ortools"] = (routes, ort_s)
    return row


def run(paper_s: float = 2.0, eil51_s: float = 10.0, seed: int = 1,
        instances: tuple[str, ...] | None = None) -> list[dict]:
    """Run the benchmark; one dict per (instance, alpha).

    Parameters
    ----------
    paper_s, eil51_s : float
        Time budget per solver on the paper scenarios and on eil51.
    seed : int
        GA seed.
    instances : tuple of str, optional
        Subset of ``paper-s1, paper-s2, paper-s3, eil51-m3, eil51-m5``.

    Returns
    -------
    list of dict
        Keys ``instance, ga_cost, ga_s, ortools_cost, gap_pct, best_known`` and extras
        (``ga_generations``, ``alpha``, ``ortools_s`` (for an alpha > 0 row: that of the
        re-scored alpha = 0 solve), ``gap_best_known_pct``, turn costs for alpha > 0).
    """
    wanted = instances or (*PAPER, "eil51-m3", "eil51-m5")
    rows = []
    for name in PAPER:
        if name not in wanted:
            continue
        flat, turning = paper_problems(name)
        plain = _row(name, flat, paper_s, seed, None)
        turned = _row(f"{name} alpha={turning.turn_weight:g}", turning, paper_s, seed, None,
                      ortools=plain["_ortools"])
        rows += [plain, turned]
    for m in (3, 5):
        if f"eil51-m{m}" in wanted:
            rows.append(_row(f"eil51-m{m}", eil51_problem(m), eil51_s, seed, BEST_KNOWN[m]))
    for row in rows:
        row.pop("_ortools")
    return rows


def main(argv: list[str] | None = None) -> int:
    """Command line: print the benchmark as a JSON list."""
    parser = argparse.ArgumentParser(prog="uavplan bench mtsp", description=__doc__.split("\n")[0])
    parser.add_argument("--paper-s", type=float, default=2.0, help="budget per paper scenario")
    parser.add_argument("--eil51-s", type=float, default=10.0, help="budget per eil51 instance")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--instances", nargs="*", default=None,
                        help="subset: paper-s1 paper-s2 paper-s3 eil51-m3 eil51-m5")
    args = parser.parse_args(argv)
    rows = run(args.paper_s, args.eil51_s, args.seed,
               tuple(args.instances) if args.instances else None)
    print(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
