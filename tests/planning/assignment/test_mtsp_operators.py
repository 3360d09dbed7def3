"""The mTSP chromosome (Fig. 5), the paper's operators (§5.3.4–5.3.7) and our local search."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planning.assignment.chromosome import decode, encode, is_valid
from planning.assignment.kernels import _local_search_kernel
from planning.assignment.operators import (
    change_dr_count,
    change_sequence,
    local_search,
    random_chromosome,
    swap_drs,
    tsp_subpaths,
)
from planning.assignment.problem import MtspProblem
from planning.ga.registry import KIND_MTSP, OPERATORS

FIG5 = np.array([1, 12, 5, 6, 10, 1, 8, 7, 4, 1, 11, 3, 9, 2])


def make_problem(n_drs, n_uavs, seed, turn_weight=0.0, slack=1.0, bounds=None):
    """Random instance: every UAV starts and ends at its own depot point."""
    rng = np.random.default_rng(seed)
    coords = rng.uniform(0, 10000, size=(2 * n_uavs + n_drs, 2))
    dist = np.linalg.norm(coords[:, None] - coords[None], axis=-1)
    if bounds is None:
        lo = [0] * n_uavs
        hi = [n_drs] * n_uavs
    else:
        lo, hi = bounds
    return MtspProblem(
        distance_ft=dist,
        starts=tuple(range(n_uavs)),
        finals=tuple(range(n_uavs, 2 * n_uavs)),
        min_drs=tuple(lo), max_drs=tuple(hi),
        max_length_ft=(slack * 60000.0,) * n_uavs,
        dr_indices=tuple(range(2 * n_uavs, 2 * n_uavs + n_drs)),
        coords=coords, turn_weight=turn_weight,
    )


@st.composite
def problems(draw):
    n_uavs = draw(st.integers(1, 4))
    n_drs = draw(st.integers(1, 12))
    lo = [draw(st.integers(0, 3)) for _ in range(n_uavs)]
    while sum(lo) > n_drs:
        lo[int(np.argmax(lo))] -= 1
    hi = [draw(st.integers(max(lo[j], 1), n_drs)) for j in range(n_uavs)]
    if sum(hi) < n_drs:
        hi[0] = n_drs
    alpha = draw(st.sampled_from([0.0, 0.2]))
    return make_problem(n_drs, n_uavs, draw(st.integers(0, 2**16)), alpha, bounds=(lo, hi))


def counts_ok(chromosome, problem):
    counts = [len(r) for r in decode(chromosome)]
    return all(problem.min_drs[j] <= c <= problem.max_drs[j] for j, c in enumerate(counts))


def test_decoding_fig5():
    routes = decode(FIG5)
    assert [r.tolist() for r in routes] == [[12, 5, 6, 10], [8, 7, 4], [11, 3, 9, 2]]
    assert is_valid(FIG5, n_drs=11, n_uavs=3)
    np.testing.assert_array_equal(encode(routes), FIG5)


def test_fig5_labels_map_to_drs():
    problem = make_problem(11, 3, seed=0)
    routes, lens = problem.to_routes(FIG5)
    # label x + 1 is DR-x, the DR at position x - 1 of dr_indices
    dr = problem.dr_indices
    assert routes[0, : lens[0]].tolist() == [dr[10], dr[3], dr[4], dr[8]]
    assert lens.tolist() == [4, 3, 4]
    np.testing.assert_array_equal(problem.from_routes(routes, lens), FIG5)


@pytest.mark.parametrize(
    "bad",
    [[2, 1, 3, 1], [1, 2, 2, 1], [1, 2, 3, 2], [1, 2, 1, 4], [1, 2, 1]],
    ids=["no-leading-1", "repeated-dr", "one-uav-short", "unknown-label", "missing-dr"],
)
def test_invalid_chromosomes_are_recognized(bad):
    assert not is_valid(np.array(bad), n_drs=2, n_uavs=2)


def test_decode_rejects_a_missing_start_label():
    with pytest.raises(ValueError, match="start label"):
        decode(np.array([2, 1, 3]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problem=problems(), seed=st.integers(0, 2**32 - 1),
       name=st.sampled_from(OPERATORS.keys(KIND_MTSP)))
def test_every_operator_keeps_a_valid_chromosome(problem, seed, name):
    rng = np.random.default_rng(seed)
    parent = random_chromosome(problem, rng)
    assert is_valid(parent, problem.n_drs, problem.n_uavs) and counts_ok(parent, problem)
    before = parent.copy()
    child = OPERATORS[name].func(parent, problem, rng)
    assert is_valid(child, problem.n_drs, problem.n_uavs)
    assert counts_ok(child, problem)
    np.testing.assert_array_equal(parent, before)  # operators do not mutate their input


@settings(max_examples=30, deadline=None)
@given(problem=problems(), seed=st.integers(0, 2**32 - 1))
def test_local_search_keeps_validity_and_never_worsens(problem, seed):
    rng = np.random.default_rng(seed)
    parent = random_chromosome(problem, rng)
    child = local_search(parent, problem)
    assert is_valid(child, problem.n_drs, problem.n_uavs) and counts_ok(child, problem)
    assert _penalized(problem, child) <= _penalized(problem, parent) + 1e-6


def _penalized(problem, chromosome):
    cost, _, lengths, _thetas = problem.evaluate(chromosome)
    excess = np.maximum(lengths - np.array(problem.max_length_ft), 0)
    return cost + problem.penalty * excess.sum()


def test_change_dr_count_moves_one_dr_between_uavs():
    problem = make_problem(11, 3, seed=1, bounds=([3] * 3, [5] * 3))
    child = change_dr_count(FIG5, problem, np.random.default_rng(0))
    before = sorted(len(r) for r in decode(FIG5))
    after = sorted(len(r) for r in decode(child))
    assert sum(abs(a - b) for a, b in zip(sorted(before), sorted(after), strict=True)) in (0, 2)
    assert [len(r) for r in decode(child)] != [4, 3, 4]


def test_change_dr_count_respects_the_bounds_when_stuck():
    problem = make_problem(11, 3, seed=1, bounds=([4, 3, 4], [4, 3, 4]))
    np.testing.assert_array_equal(change_dr_count(FIG5, problem, np.random.default_rng(0)), FIG5)


def test_change_sequence_swaps_inside_every_uav():
    problem = make_problem(11, 3, seed=1)
    child = change_sequence(FIG5, problem, np.random.default_rng(2))
    for old, new in zip(decode(FIG5), decode(child), strict=True):
        assert sorted(old) == sorted(new)
        assert np.count_nonzero(old != new) == 2


def test_swap_drs_exchanges_between_two_uavs():
    problem = make_problem(11, 3, seed=1)
    child = swap_drs(FIG5, problem, np.random.default_rng(3))
    old, new = decode(FIG5), decode(child)
    assert [len(r) for r in new] == [4, 3, 4]
    changed = [j for j in range(3) if sorted(old[j]) != sorted(new[j])]
    assert len(changed) == 2


def test_tsp_subpaths_never_worsens_a_uav():
    problem = make_problem(11, 3, seed=4, turn_weight=0.1)
    child = tsp_subpaths(FIG5, problem, np.random.default_rng(5))
    for j, (old, new) in enumerate(zip(decode(FIG5), decode(child), strict=True)):
        assert sorted(old) == sorted(new)
        assert _uav_cost(problem, j, new) <= _uav_cost(problem, j, old) + 1e-9


def _uav_cost(problem, j, labels):
    length, theta = problem.tour(j, problem.labels_to_points(labels))
    return length * (1 + problem.turn_weight * theta / np.pi)


def test_compiled_local_search_matches_its_python_twin():
    problem = make_problem(9, 3, seed=6, turn_weight=0.15, slack=0.5)
    chromosome = random_chromosome(problem, np.random.default_rng(7))
    out = []
    for kernel in (_local_search_kernel, _local_search_kernel.py_func):
        routes, lens = problem.to_routes(chromosome)
        costs = kernel(*problem.kernel_args(), routes, lens, 50)
        out.append((routes.copy(), lens.copy(), costs))
    np.testing.assert_array_equal(out[0][0], out[1][0])
    np.testing.assert_array_equal(out[0][1], out[1][1])
    np.testing.assert_allclose(out[0][2], out[1][2])
