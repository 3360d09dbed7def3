"""The mTSP GA (§5.3.2–5.3.7): optimality on small instances, constraints, seeds, errors."""

import itertools
import json
import math
import pickle
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from planning.assignment.chromosome import decode
from planning.assignment.distances import distance_matrix
from planning.assignment.mtsp import (
    MtspGaParams,
    MtspResult,
    settings_from_scenario,
    solve_mtsp,
)
from planning.assignment.problem import (
    InfeasibleAssignmentError,
    MtspProblem,
    check_feasibility,
    problem_from_scenario,
    scenario_points,
    turn_angles,
)

ROOT = Path(__file__).resolve().parents[3]
SMALL = MtspGaParams(population=30, max_generations=300, same_result_limit=40)


def make_problem(n_drs, n_uavs, seed, turn_weight=0.0, limit=math.inf, lo=0, hi=None,
                 shared_depot=False):
    rng = np.random.default_rng(seed)
    depots = 1 if shared_depot else 2 * n_uavs
    coords = rng.uniform(0, 10000, size=(depots + n_drs, 2))
    dist = np.linalg.norm(coords[:, None] - coords[None], axis=-1)
    starts = (0,) * n_uavs if shared_depot else tuple(range(n_uavs))
    finals = (0,) * n_uavs if shared_depot else tuple(range(n_uavs, 2 * n_uavs))
    return MtspProblem(
        distance_ft=dist, starts=starts, finals=finals,
        min_drs=(lo,) * n_uavs, max_drs=((hi or n_drs),) * n_uavs,
        max_length_ft=(limit,) * n_uavs, dr_indices=tuple(range(depots, depots + n_drs)),
        coords=coords, turn_weight=turn_weight,
    )


def brute_force(problem):
    """Exact optimum of a 2-UAV instance: every split, every order (vectorized)."""
    n, d, t = problem.n_drs, problem.distance_ft, problem.turn
    drs = np.array(problem.dr_indices)
    best = {}
    for j in range(2):
        s, f, limit = problem.starts[j], problem.finals[j], problem.max_length_ft[j]
        for mask in range(1 << n):
            members = drs[[k for k in range(n) if mask >> k & 1]]
            if not problem.min_drs[j] <= len(members) <= problem.max_drs[j]:
                best[j, mask] = math.inf
                continue
            perms = np.array(list(itertools.permutations(members)), dtype=np.int64)
            perms = perms.reshape(len(perms), len(members))
            seq = np.hstack([np.full((len(perms), 1), s), perms, np.full((len(perms), 1), f)])
            length = d[seq[:, :-1], seq[:, 1:]].sum(axis=1)
            cost = length.copy()
            if problem.turn_weight > 0:
                theta = t[seq[:, :-2], seq[:, 1:-1], seq[:, 2:]].sum(axis=1)
                cost = length * (1 + problem.turn_weight * theta / np.pi)
            ok = length <= limit
            best[j, mask] = cost[ok].min() if ok.any() else math.inf
    full = (1 << n) - 1
    return min(best[0, m] + best[1, full ^ m] for m in range(1 << n))


def assert_feasible(problem, result):
    seen = []
    for j, u in enumerate(result.uavs):
        assert problem.min_drs[j] <= len(u.dr_indices) <= problem.max_drs[j]
        assert u.path_length_ft <= problem.max_length_ft[j] + 1e-9
        length, _ = problem.tour(j, u.dr_indices)
        assert length == pytest.approx(u.path_length_ft)
        seen += u.dr_indices
    assert sorted(seen) == sorted(problem.dr_indices)


@pytest.mark.parametrize(
    ("n_drs", "seed", "alpha", "limit", "lo"),
    [
        (6, 0, 0.0, math.inf, 0),
        (7, 1, 0.0, math.inf, 2),
        (8, 2, 0.0, math.inf, 1),
        (7, 3, 0.3, math.inf, 1),
        (8, 4, 0.1, 32000.0, 2),
        (8, 5, 0.0, 17000.0, 3),
    ],
)
def test_exact_optimum_on_small_instances(n_drs, seed, alpha, limit, lo):
    problem = make_problem(n_drs, 2, seed, turn_weight=alpha, limit=limit, lo=lo)
    optimum = brute_force(problem)
    result = solve_mtsp(problem, SMALL, np.random.default_rng(seed))
    assert result.cost == pytest.approx(optimum, rel=1e-9)
    assert_feasible(problem, result)


def test_length_limit_binds_and_is_respected():
    free = make_problem(8, 2, 5, lo=3)
    tight = make_problem(8, 2, 5, lo=3, limit=17000.0)
    assert brute_force(tight) > brute_force(free)  # the limit changes the optimum
    result = solve_mtsp(tight, SMALL, np.random.default_rng(0))
    assert_feasible(tight, result)


@pytest.mark.parametrize("seed", range(4))
def test_constraints_always_respected(seed):
    rng = np.random.default_rng(100 + seed)
    m = int(rng.integers(2, 5))
    n = int(rng.integers(m * 2, 16))
    problem = make_problem(n, m, seed, turn_weight=float(rng.choice([0.0, 0.2])),
                           limit=45000.0, lo=2, hi=n // 2 + 1)
    result = solve_mtsp(problem, MtspGaParams(population=20, same_result_limit=15),
                        np.random.default_rng(seed))
    assert_feasible(problem, result)
    assert result.cost == pytest.approx(problem.evaluate(result.chromosome)[0])


def test_same_seed_same_result():
    problem = make_problem(12, 3, 9, turn_weight=0.1, lo=2)
    settings = MtspGaParams(population=20, same_result_limit=10)
    a = solve_mtsp(problem, settings, np.random.default_rng(42))
    b = solve_mtsp(problem, settings, np.random.default_rng(42))
    np.testing.assert_array_equal(a.chromosome, b.chromosome)
    assert a.generations == b.generations
    assert a.uavs == b.uavs


def test_generation_statistics():
    problem = make_problem(10, 2, 3, lo=1)
    result = solve_mtsp(problem, MtspGaParams(population=20, same_result_limit=10),
                        np.random.default_rng(1))
    gens = result.generations
    assert [g.generation for g in gens] == list(range(len(gens)))
    best = [g.best_cost for g in gens]
    assert all(b2 <= b1 + 1e-9 for b1, b2 in itertools.pairwise(best))  # elitism
    assert best[-1] == pytest.approx(result.cost)
    assert all(0.0 <= g.feasible_fraction <= 1.0 and g.mean_cost >= g.best_cost for g in gens)
    rows = result.generation_rows()
    assert set(rows[0]) == {"generation", "best_cost", "mean_cost", "feasible_fraction"}


def test_turn_weight_trades_length_for_straighter_paths():
    plain = make_problem(14, 2, 11, turn_weight=0.0, lo=3)
    turned = make_problem(14, 2, 11, turn_weight=1.0, lo=3)
    a = solve_mtsp(plain, SMALL, np.random.default_rng(0))
    b = solve_mtsp(turned, SMALL, np.random.default_rng(0))
    turn_a = sum(turned.tour(j, u.dr_indices)[1] for j, u in enumerate(a.uavs))
    assert sum(u.turn_angle_rad for u in b.uavs) <= turn_a + 1e-9
    assert sum(u.path_length_ft for u in b.uavs) >= a.cost - 1e-6
    assert all(u.turn_cost == 0.0 for u in a.uavs)


def test_turn_angles_follow_fig4():
    coords = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]])
    t = turn_angles(coords)
    assert t[0, 1, 2] == pytest.approx(0.0)  # straight on
    assert t[0, 1, 3] == pytest.approx(np.pi / 2)  # left turn
    assert t[0, 1, 0] == pytest.approx(np.pi)  # U-turn
    assert t[1, 1, 2] == 0.0  # zero-length leg: no direction, no turn
    waypoints = [[np.array([coords[i], coords[j]]) for j in range(4)] for i in range(4)]
    waypoints[0][1] = np.array([coords[0], [0.5, -1.0], coords[1]])  # arrive heading north-east
    assert turn_angles(coords, waypoints)[0, 1, 2] == pytest.approx(np.arctan2(2.0, 1.0))


# ------------------------------------------------------------------------- infeasibility


def test_sum_of_min_drs_above_dr_count():
    problem = make_problem(11, 3, 0, lo=4)
    with pytest.raises(InfeasibleAssignmentError,
                       match=r"sum of min_drs \(12\) exceeds the number of DRs \(11\)"):
        solve_mtsp(problem, SMALL, np.random.default_rng(0))


def test_sum_of_max_drs_below_dr_count():
    with pytest.raises(InfeasibleAssignmentError, match=r"sum of max_drs \(6\) is less"):
        check_feasibility(make_problem(7, 2, 0, hi=3))


def test_unreachable_dr_is_named():
    base = make_problem(8, 2, 0, limit=40000.0)
    coords = np.array(base.coords)
    coords[-2] = [90000.0, 90000.0]  # the 7th DR, far away
    dist = np.linalg.norm(coords[:, None] - coords[None], axis=-1)
    ids = tuple(f"UAV{j}.start" for j in (1, 2)) + tuple(f"UAV{j}.final" for j in (1, 2)) + \
        tuple(f"DR{k}" for k in range(1, 9))
    problem = MtspProblem(dist, base.starts, base.finals, base.min_drs, base.max_drs,
                          base.max_length_ft, base.dr_indices, coords, point_ids=ids)
    with pytest.raises(InfeasibleAssignmentError,
                       match="DR7 cannot be reached by any UAV within its path limit"):
        solve_mtsp(problem, SMALL, np.random.default_rng(0))


def test_start_to_final_beyond_limit():
    problem = make_problem(4, 2, 0, limit=1.0)
    with pytest.raises(InfeasibleAssignmentError, match="UAV1 cannot fly from its start"):
        check_feasibility(problem)


def test_too_few_reachable_drs_for_min_drs():
    coords = np.array([[0, 0], [5000, 0], [0, 5000], [30000, 0], [0, 30000]], dtype=float)
    dist = np.linalg.norm(coords[:, None] - coords[None], axis=-1)
    problem = MtspProblem(dist, (0, 0), (0, 0), (3, 0), (4, 4), (12000.0, 70000.0),
                          (1, 2, 3, 4), coords)
    with pytest.raises(InfeasibleAssignmentError, match="UAV1 can reach only 2 DRs"):
        check_feasibility(problem)


def test_no_feasible_combination_is_reported():
    coords = np.array([[0, 0], [5000, 0], [-5000, 0], [0, 5000], [0, -5000]], dtype=float)
    dist = np.linalg.norm(coords[:, None] - coords[None], axis=-1)
    problem = MtspProblem(dist, (0, 0), (0, 0), (2, 2), (2, 2), (10500.0, 10500.0),
                          (1, 2, 3, 4), coords)
    check_feasibility(problem)  # every DR alone is reachable ...
    with pytest.raises(InfeasibleAssignmentError, match="no feasible assignment found"):
        solve_mtsp(problem, MtspGaParams(population=10, same_result_limit=5),
                   np.random.default_rng(0))  # ... but no two together


def test_invalid_problems_and_settings():
    good = make_problem(4, 2, 0)
    with pytest.raises(ValueError, match="symmetric"):
        MtspProblem(np.triu(good.distance_ft), good.starts, good.finals, good.min_drs,
                    good.max_drs, good.max_length_ft, good.dr_indices, good.coords)
    with pytest.raises(ValueError, match="min_drs <= max_drs"):
        MtspProblem(good.distance_ft, good.starts, good.finals, (3, 0), (2, 4),
                    good.max_length_ft, good.dr_indices, good.coords)
    with pytest.raises(ValueError, match="start or final"):
        MtspProblem(good.distance_ft, good.starts, good.finals, good.min_drs, good.max_drs,
                    good.max_length_ft, (0, 5, 6, 7), good.coords)
    with pytest.raises(ValueError, match="unknown mTSP operators"):
        MtspGaParams(operators=("two_opt",))
    with pytest.raises(ValueError, match="Generator"):
        solve_mtsp(good, SMALL, None)


def test_problem_and_result_pickle():
    problem = make_problem(6, 2, 0, turn_weight=0.1)
    result = solve_mtsp(problem, SMALL, np.random.default_rng(0))
    assert isinstance(pickle.loads(pickle.dumps(result)), MtspResult)
    back = pickle.loads(pickle.dumps(problem))
    np.testing.assert_array_equal(back.turn, problem.turn)
    assert back.evaluate(result.chromosome)[0] == pytest.approx(result.cost)


def test_json_output_shape():
    problem = make_problem(6, 2, 0, turn_weight=0.1)
    result = solve_mtsp(problem, SMALL, np.random.default_rng(0))
    obj = json.loads(json.dumps(result.to_json()))
    assert set(obj) == {"uavs", "cost"}
    assert [set(u) for u in obj["uavs"]] == [
        {"uav_id", "dr_order", "path_length_ft", "turn_cost"}] * 2
    total = sum(u["path_length_ft"] + u["turn_cost"] for u in obj["uavs"])
    assert total == pytest.approx(obj["cost"])
    assert [len(r) for r in decode(result.chromosome)] == [len(u["dr_order"]) for u in obj["uavs"]]


# ------------------------------------------------------------------------- scenario adapter


def _stand_in():
    square = np.array([[4000.0, 4000.0], [6000.0, 4000.0], [6000.0, 6000.0], [4000.0, 6000.0]])
    region = lambda rid, c: SimpleNamespace(id=rid, center=np.array(c))  # noqa: E731
    uav = lambda uid, t: SimpleNamespace(  # noqa: E731
        id=uid, start=(0.0, 0.0, 2000.0), final=(0.0, 0.0, 2400.0), mission_time_s=t,
        min_drs=1, max_drs=3, max_path_length_ft=60000.0)
    return SimpleNamespace(
        regions=SimpleNamespace(
            desired=(region("DR1", [8000.0, 8000.0]), region("DR2", [2000.0, 9000.0]),
                     region("DR3", [9000.0, 1000.0])),
            forbidden=(SimpleNamespace(id="FR1", polygon=square),)),
        uavs=(uav("UAV1", 1800.0), uav("UAV2", 500.0)),
        aircraft=SimpleNamespace(airspeed_fps=(55.0, 95.0)),
        planner=SimpleNamespace(seed=1, distance_method="visibility", mtsp=SimpleNamespace(
            population=20, max_generations=50, same_result_limit=10, turn_weight=0.1)),
    )


def test_adapter_with_a_stand_in_scenario():
    sc = _stand_in()
    pts, ids = scenario_points(sc)
    assert ids == ("UAV1.start", "UAV2.start", "DR1", "DR2", "DR3", "UAV1.final", "UAV2.final")
    table = distance_matrix(pts, ids, [r.polygon for r in sc.regions.forbidden])
    problem = problem_from_scenario(sc, table)
    # min(max_path_length_ft, mission_time * cruise), cruise = middle of the airspeed range
    assert problem.max_length_ft == (60000.0, 500.0 * 75.0)
    assert problem.turn_weight == 0.1 and problem.uav_ids == ("UAV1", "UAV2")
    assert [problem.point_ids[i] for i in problem.dr_indices] == ["DR1", "DR2", "DR3"]
    assert table.distance_ft[0, 2] > np.hypot(8000, 8000)  # around FR1
    settings = settings_from_scenario(sc)
    assert (settings.population, settings.time_limit_s) == (20, None)
    assert settings_from_scenario(sc, time_limit_s=5.0).time_limit_s == 5.0
    result = solve_mtsp(problem, settings, np.random.default_rng(0))
    assert_feasible(problem, result)
    assert sorted(d for u in result.uavs for d in u.dr_ids) == ["DR1", "DR2", "DR3"]


def test_adapter_with_the_real_loader():
    from scenarios.loader import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "paper-s2.yaml", check_environment=False)
    pts, ids = scenario_points(sc)
    table = distance_matrix(pts, ids, [r.polygon for r in sc.regions.forbidden])
    problem = problem_from_scenario(sc, table, turn_weight=0.0)
    assert (problem.n_uavs, problem.n_drs) == (2, 11)
    assert problem.min_drs == (3, 3)
    result = solve_mtsp(problem, MtspGaParams(population=30, same_result_limit=15),
                        np.random.default_rng(0))
    assert_feasible(problem, result)
