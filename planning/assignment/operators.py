"""The paper's mTSP operators (§5.3.4–5.3.7) and our local search, by name.

Each paper operator is a plain function ``(chromosome, problem, rng) -> chromosome`` that
returns a new array; they are rows of the one operator table
(:data:`planning.ga.registry.OPERATORS`, kind ``mtsp``). The count bounds
``min_drs``/``max_drs`` are constraints of the problem, which the operators keep (they never
move a DR out of a UAV at its minimum or into one at its maximum). :func:`local_search` is
our memetic step (:mod:`planning.assignment.kernels`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planning.assignment.chromosome import decode, encode
from planning.assignment.kernels import _evolve_order_kernel, _local_search_kernel
from planning.assignment.problem import MtspProblem

__all__ = [
    "Operator",
    "change_dr_count",
    "change_sequence",
    "local_search",
    "random_chromosome",
    "swap_drs",
    "tsp_subpaths",
]

Operator = Callable[[np.ndarray, MtspProblem, np.random.Generator], np.ndarray]


def _counts_with_bounds(problem: MtspProblem, rng: np.random.Generator) -> np.ndarray:
    """Random per-UAV DR counts within ``[min_drs, max_drs]`` summing to ``#DR``."""
    counts = np.array(problem.min_drs, dtype=np.int64)
    cap = np.array(problem.max_drs, dtype=np.int64) - counts
    for _ in range(problem.n_drs - int(counts.sum())):
        open_ = np.flatnonzero(cap > 0)
        j = open_[rng.integers(len(open_))]
        counts[j] += 1
        cap[j] -= 1
    return counts


def random_chromosome(problem: MtspProblem, rng: np.random.Generator) -> np.ndarray:
    """A uniformly shuffled chromosome whose counts respect ``min_drs``/``max_drs``."""
    counts = _counts_with_bounds(problem, rng)
    labels = rng.permutation(problem.n_drs) + 2
    return encode(np.split(labels, np.cumsum(counts)[:-1]))


# --------------------------------------------------------------------------- paper operators


def change_dr_count(chromosome: np.ndarray, problem: MtspProblem,
                    rng: np.random.Generator) -> np.ndarray:
    """Move one DR to another UAV: *changing the assigned number of DRs* (§5.3.4, Fig. 6).

    A random (donor, receiver) pair of UAVs, the donor above its ``min_drs`` and the receiver
    below its ``max_drs``: a random DR of the donor moves to a random place in the receiver's
    sequence. Returns a copy if no such pair exists.
    """
    routes = decode(chromosome)
    counts = np.array([len(r) for r in routes])
    can_give = counts > np.asarray(problem.min_drs)
    can_take = counts < np.asarray(problem.max_drs)
    pairs = np.argwhere(can_give[:, None] & can_take[None, :] & ~np.eye(len(routes), dtype=bool))
    if len(pairs) == 0:
        return np.array(chromosome, copy=True)
    j, k = (int(v) for v in pairs[rng.integers(len(pairs))])
    i = int(rng.integers(len(routes[j])))
    label = routes[j][i]
    routes[j] = np.delete(routes[j], i)
    routes[k] = np.insert(routes[k], int(rng.integers(len(routes[k]) + 1)), label)
    return encode(routes)


def change_sequence(chromosome: np.ndarray, problem: MtspProblem,
                    rng: np.random.Generator) -> np.ndarray:
    """Swap two DRs inside every UAV's sequence at once (§5.3.5, Fig. 8–9)."""
    routes = decode(chromosome)
    for r in routes:
        if len(r) >= 2:
            a, b = rng.choice(len(r), size=2, replace=False)
            r[a], r[b] = r[b], r[a]
    return encode(routes)


def swap_drs(chromosome: np.ndarray, problem: MtspProblem,
             rng: np.random.Generator) -> np.ndarray:
    """Swap two DRs that belong to different UAVs (§5.3.6, Fig. 10–11); counts unchanged."""
    routes = decode(chromosome)
    busy = [j for j, r in enumerate(routes) if len(r) > 0]
    if len(busy) < 2:
        return np.array(chromosome, copy=True)
    j, k = rng.choice(busy, size=2, replace=False)
    a, b = rng.integers(len(routes[j])), rng.integers(len(routes[k]))
    routes[j][a], routes[k][b] = routes[k][b], routes[j][a]
    return encode(routes)


def tsp_subpaths(chromosome: np.ndarray, problem: MtspProblem, rng: np.random.Generator,
                 pool: int = 6, generations: int = 3) -> np.ndarray:
    """Improve each UAV's sequence by a small TSP GA: *TSP for sub-paths* (§5.3.7).

    Per UAV, a pool of orderings (the current one and inversion mutants) evolves for a few
    generations by classical one-point crossover and inversion mutation. Crossover is
    *controlled*: a child that repeats a DR is invalid and is disposed of, as the paper
    prescribes. The pool keeps the best distinct orderings (eq. 7 cost of that UAV, with the
    length-limit penalty); the best one replaces the sub-path, so the cost never increases.
    The random draws are made here and handed to the compiled kernel, which has none.
    """
    routes, lens = problem.to_routes(chromosome)
    args = problem.kernel_args()
    for j in range(problem.n_uavs):
        if lens[j] >= 3:
            draws = rng.random((generations + 1, 3 * pool, 6))
            _evolve_order_kernel(*args[:5], args[5][j], args[6][j], args[9][j],
                                 routes[j], lens[j], draws)
    return problem.from_routes(routes, lens)





def local_search(chromosome: np.ndarray, problem: MtspProblem,
                 max_passes: int = 50) -> np.ndarray:
    """Descend to a local optimum of the penalized eq. 7 cost (our memetic step).

    Neighbourhoods: 2-opt and or-opt within a UAV; relocate, swap and tail exchange (2-opt*)
    between UAVs. Moves never break ``min_drs``/``max_drs``; an excess over a UAV's length
    limit costs ``problem.penalty`` per foot. Deterministic.

    Parameters
    ----------
    chromosome : numpy.ndarray
        A valid chromosome (Fig. 5).
    problem : MtspProblem
        The problem.
    max_passes : int
        Cap on full sweeps over the neighbourhoods.

    Returns
    -------
    numpy.ndarray
        The improved chromosome (a new array).
    """
    routes, lens = problem.to_routes(chromosome)
    _local_search_kernel(*problem.kernel_args(), routes, lens, max_passes)
    return problem.from_routes(routes, lens)
