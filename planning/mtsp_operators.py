"""Chromosome and GA operators of the mTSP step (paper §5.3.3–5.3.7), plus our local search.

Chromosome (Fig. 5): a 1-D integer array of labels. Label ``1`` opens the sub-path of the next
UAV (it stands for that UAV's start point); label ``x + 1`` is DR-x, i.e. the DR at position
``x - 1`` of :attr:`MtspProblem.dr_indices`. UAV-j gets the labels between its ``1`` and the
next one; the last UAV gets those after the right-most ``1``. A chromosome is *valid* when it
starts with ``1``, holds exactly one ``1`` per UAV and every DR label exactly once; the count
bounds ``min_drs``/``max_drs`` are constraints of the problem, which the operators keep
(they never move a DR out of a UAV at its minimum or into one at its maximum).

Each paper operator is a plain function ``(chromosome, problem, rng) -> chromosome`` that
returns a new array; :data:`OPERATORS` maps their names to them.

The memetic local search (:func:`local_search`) is *our* addition, not the paper's: intra-UAV
2-opt and or-opt, inter-UAV relocate, swap and 2-opt* (tail exchange), first improvement, on
the penalized cost. Its kernel is compiled by numba; ``_local_search_kernel.py_func`` is the
pure-Python twin the tests compare it with.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numba
import numpy as np

if TYPE_CHECKING:
    from planning.mtsp import MtspProblem

__all__ = [
    "OPERATORS",
    "Operator",
    "change_dr_count",
    "change_sequence",
    "decode",
    "encode",
    "is_valid",
    "local_search",
    "random_chromosome",
    "swap_drs",
    "tsp_subpaths",
]

Operator = Callable[[np.ndarray, "MtspProblem", np.random.Generator], np.ndarray]
START_LABEL = 1


# --------------------------------------------------------------------------- chromosome


def decode(chromosome: np.ndarray) -> list[np.ndarray]:
    """Split a chromosome into one array of DR labels per UAV (Fig. 5).

    Parameters
    ----------
    chromosome : numpy.ndarray
        Labels, starting with ``1``.

    Returns
    -------
    list of numpy.ndarray
        ``routes[j]`` holds UAV-j's DR labels in visiting order.

    Raises
    ------
    ValueError
        If the chromosome does not start with the start label ``1``.
    """
    c = np.asarray(chromosome)
    if len(c) == 0 or c[0] != START_LABEL:
        raise ValueError("a chromosome starts with the start label 1")
    cuts = np.flatnonzero(c == START_LABEL)
    return [c[a + 1 : b].copy() for a, b in zip(cuts, [*cuts[1:], len(c)], strict=True)]


def encode(routes: list[np.ndarray]) -> np.ndarray:
    """Join per-UAV label arrays into a chromosome, each behind a ``1`` (inverse of decode)."""
    parts = []
    for r in routes:
        parts.append([START_LABEL])
        parts.append(np.asarray(r, dtype=np.int64))
    return np.concatenate(parts).astype(np.int64)


def is_valid(chromosome: np.ndarray, n_drs: int, n_uavs: int) -> bool:
    """Whether ``chromosome`` is a well-formed chromosome for ``n_drs`` DRs and ``n_uavs``."""
    c = np.asarray(chromosome)
    if c.ndim != 1 or len(c) != n_drs + n_uavs or len(c) == 0 or c[0] != START_LABEL:
        return False
    if int(np.count_nonzero(c == START_LABEL)) != n_uavs:
        return False
    labels = np.sort(c[c != START_LABEL])
    return bool(np.array_equal(labels, np.arange(2, n_drs + 2)))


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


OPERATORS: dict[str, Operator] = {
    "change_dr_count": change_dr_count,
    "change_sequence": change_sequence,
    "swap_drs": swap_drs,
    "tsp_subpaths": tsp_subpaths,
}


# --------------------------------------------------------------------------- local search
# Our addition (memetic step), not in the paper. Routes are point indices into the distance
# matrix; UAV j's tour is starts[j] -> routes[j, :lens[j]] -> finals[j].


@numba.njit(cache=True)
def _route_eval(dist, turn, use_turn, s, f, r, n):
    """Path length and summed turn angle of the tour ``s -> r[:n] -> f``."""
    if n == 0:
        return dist[s, f], 0.0
    length = dist[s, r[0]] + dist[r[n - 1], f]
    for i in range(n - 1):
        length += dist[r[i], r[i + 1]]
    theta = 0.0
    if use_turn:
        prev = s
        for i in range(n):
            nxt = f if i == n - 1 else r[i + 1]
            theta += turn[prev, r[i], nxt]
            prev = r[i]
    return length, theta


@numba.njit(cache=True)
def _tour_cost(length, theta, alpha, max_len, penalty):
    """Eq. 7 cost of one UAV, ``L (1 + alpha theta / pi)``, plus the length-excess penalty."""
    cost = length * (1.0 + alpha * theta / np.pi)
    if length > max_len:
        cost += penalty * (length - max_len)
    return cost


@numba.njit(cache=True)
def _eval_cost(dist, turn, use_turn, alpha, penalty, s, f, max_len, r, n):
    length, theta = _route_eval(dist, turn, use_turn, s, f, r, n)
    return _tour_cost(length, theta, alpha, max_len, penalty)


@numba.njit(cache=True)
def _invert(src, dst, n, u, v):
    """``dst = src`` with the stretch ``[a, b)`` reversed, ``a, b`` drawn from ``u, v``."""
    a, b = int(u * (n + 1)), int(v * (n + 1))
    if a > b:
        a, b = b, a
    for t in range(n):
        dst[t] = src[a + b - 1 - t] if a <= t < b else src[t]


@numba.njit(cache=True)
def _evolve_order_kernel(dist, turn, use_turn, alpha, penalty, s, f, max_len, order, n, draws):
    """The small TSP GA of *TSP for sub-paths* (§5.3.7) on ``order[:n]``, in place.

    ``draws`` ``(G + 1, 3 * pool, 6)`` uniform numbers: generation 0 seeds the pool with
    inversion mutants; each later generation makes ``pool`` one-point crossover children
    (invalid ones disposed of), mutates half of them, adds ``pool // 2`` mutants and keeps the
    ``pool`` cheapest distinct orderings.
    """
    gens, width, _ = draws.shape
    pool = width // 3
    size = 3 * pool
    cand = np.empty((size, n), dtype=np.int64)
    cost = np.empty(size)
    cand[0] = order[:n]
    for r in range(1, pool):
        _invert(order, cand[r], n, draws[0, r, 0], draws[0, r, 1])
    for r in range(pool):
        cost[r] = _eval_cost(dist, turn, use_turn, alpha, penalty, s, f, max_len, cand[r], n)
    seen = np.zeros(dist.shape[0], dtype=np.bool_)
    child = np.empty(n, dtype=np.int64)
    for g in range(1, gens):
        m = pool
        for k in range(pool):
            d = draws[g, k]
            pa, pb = int(d[0] * pool), int(d[1] * pool)
            cut = 1 + int(d[2] * (n - 1))
            child[:cut] = cand[pa, :cut]
            child[cut:] = cand[pb, cut:]
            seen[:] = False
            valid = True
            for t in range(n):
                if seen[child[t]]:
                    valid = False  # repeats a DR: invalid child, disposed of (§5.3.7)
                    break
                seen[child[t]] = True
            if not valid:
                continue
            if d[3] < 0.5:
                _invert(child, cand[m], n, d[4], d[5])
            else:
                cand[m] = child
            m += 1
        for k in range(pool // 2):
            d = draws[g, pool + k]
            _invert(cand[int(d[0] * pool)], cand[m], n, d[4], d[5])
            m += 1
        for r in range(pool, m):
            cost[r] = _eval_cost(dist, turn, use_turn, alpha, penalty, s, f, max_len, cand[r], n)
        _keep_best_distinct(cand, cost, m, pool)
    order[:n] = cand[0]


@numba.njit(cache=True)
def _keep_best_distinct(cand, cost, m, pool):
    """Move the ``pool`` cheapest distinct rows of ``cand[:m]`` to the front, sorted.

    Duplicates fill the remaining front rows when fewer than ``pool`` are distinct.
    """
    idx = np.argsort(cost[:m], kind="mergesort")
    chosen = np.empty(pool, dtype=np.int64)
    used = np.zeros(m, dtype=np.bool_)
    c = 0
    for i in idx:
        if c == pool:
            break
        dup = False
        for q in range(c):
            if np.array_equal(cand[chosen[q]], cand[i]):
                dup = True
                break
        if not dup:
            chosen[c] = i
            used[i] = True
            c += 1
    for i in idx:
        if c == pool:
            break
        if not used[i]:
            chosen[c] = i
            used[i] = True
            c += 1
    rows = cand[chosen].copy()
    vals = cost[chosen].copy()
    cand[:pool] = rows
    cost[:pool] = vals


@numba.njit(cache=True)
def _two_opt(dist, turn, use_turn, alpha, penalty, s, f, max_len, r, n, cur, buf):
    """Intra-UAV 2-opt: reverse ``r[i..k]``; returns the (possibly improved) cost."""
    for i in range(n - 1):
        for k in range(i + 1, n):
            buf[:n] = r[:n]
            buf[i : k + 1] = r[i : k + 1][::-1]
            c = _eval_cost(dist, turn, use_turn, alpha, penalty, s, f, max_len, buf, n)
            if c < cur - 1e-9:
                r[:n] = buf[:n]
                cur = c
    return cur


@numba.njit(cache=True)
def _or_opt(dist, turn, use_turn, alpha, penalty, s, f, max_len, r, n, cur, buf, rest):
    """Intra-UAV or-opt: move a run of 1–3 DRs elsewhere in the tour, maybe reversed."""
    for q in range(1, 4):
        for i in range(n - q + 1):
            m = 0
            for t in range(n):
                if t < i or t >= i + q:
                    rest[m] = r[t]
                    m += 1
            for p in range(m + 1):
                if p == i:
                    continue
                for rev in range(2):
                    buf[:p] = rest[:p]
                    for t in range(q):
                        buf[p + t] = r[i + q - 1 - t] if rev else r[i + t]
                    buf[p + q : n] = rest[p:m]
                    c = _eval_cost(dist, turn, use_turn, alpha, penalty, s, f, max_len, buf, n)
                    if c < cur - 1e-9:
                        r[:n] = buf[:n]
                        return c, True
    return cur, False


@numba.njit(cache=True)
def _relocate(prob, routes, lens, costs, j1, j2, buf1, buf2):
    """Move one DR of UAV ``j1`` into UAV ``j2`` at its best place, if that improves."""
    dist, turn, use_turn, alpha, penalty, starts, finals, mins, maxs, max_len = prob
    n1, n2 = lens[j1], lens[j2]
    if n1 <= mins[j1] or n2 >= maxs[j2]:
        return False
    for i in range(n1):
        buf1[: n1 - 1] = np.concatenate((routes[j1, :i], routes[j1, i + 1 : n1]))
        c1 = _eval_cost(dist, turn, use_turn, alpha, penalty, starts[j1], finals[j1],
                        max_len[j1], buf1, n1 - 1)
        u = routes[j1, i]
        for p in range(n2 + 1):
            buf2[:p] = routes[j2, :p]
            buf2[p] = u
            buf2[p + 1 : n2 + 1] = routes[j2, p:n2]
            c2 = _eval_cost(dist, turn, use_turn, alpha, penalty, starts[j2], finals[j2],
                            max_len[j2], buf2, n2 + 1)
            if c1 + c2 < costs[j1] + costs[j2] - 1e-9:
                routes[j1, : n1 - 1] = buf1[: n1 - 1]
                routes[j2, : n2 + 1] = buf2[: n2 + 1]
                lens[j1], lens[j2] = n1 - 1, n2 + 1
                costs[j1], costs[j2] = c1, c2
                return True
    return False


@numba.njit(cache=True)
def _swap(prob, routes, lens, costs, j1, j2, buf1, buf2):
    """Exchange one DR of UAV ``j1`` with one of UAV ``j2``, if that improves."""
    dist, turn, use_turn, alpha, penalty, starts, finals, _mins, _maxs, max_len = prob
    n1, n2 = lens[j1], lens[j2]
    improved = False
    for i in range(n1):
        for k in range(n2):
            buf1[:n1] = routes[j1, :n1]
            buf2[:n2] = routes[j2, :n2]
            buf1[i], buf2[k] = routes[j2, k], routes[j1, i]
            c1 = _eval_cost(dist, turn, use_turn, alpha, penalty, starts[j1], finals[j1],
                            max_len[j1], buf1, n1)
            c2 = _eval_cost(dist, turn, use_turn, alpha, penalty, starts[j2], finals[j2],
                            max_len[j2], buf2, n2)
            if c1 + c2 < costs[j1] + costs[j2] - 1e-9:
                routes[j1, :n1] = buf1[:n1]
                routes[j2, :n2] = buf2[:n2]
                costs[j1], costs[j2] = c1, c2
                improved = True
    return improved


@numba.njit(cache=True)
def _two_opt_star(prob, routes, lens, costs, j1, j2, buf1, buf2):
    """Exchange the tails of UAV ``j1`` and ``j2`` after positions ``i`` and ``k``."""
    dist, turn, use_turn, alpha, penalty, starts, finals, mins, maxs, max_len = prob
    n1, n2 = lens[j1], lens[j2]
    for i in range(n1 + 1):
        for k in range(n2 + 1):
            m1, m2 = i + n2 - k, k + n1 - i
            if (i == n1 and k == n2) or m1 < mins[j1] or m1 > maxs[j1]:
                continue
            if m2 < mins[j2] or m2 > maxs[j2]:
                continue
            buf1[:i] = routes[j1, :i]
            buf1[i:m1] = routes[j2, k:n2]
            buf2[:k] = routes[j2, :k]
            buf2[k:m2] = routes[j1, i:n1]
            c1 = _eval_cost(dist, turn, use_turn, alpha, penalty, starts[j1], finals[j1],
                            max_len[j1], buf1, m1)
            c2 = _eval_cost(dist, turn, use_turn, alpha, penalty, starts[j2], finals[j2],
                            max_len[j2], buf2, m2)
            if c1 + c2 < costs[j1] + costs[j2] - 1e-9:
                routes[j1, :m1] = buf1[:m1]
                routes[j2, :m2] = buf2[:m2]
                lens[j1], lens[j2] = m1, m2
                costs[j1], costs[j2] = c1, c2
                return True
    return False


@numba.njit(cache=True)
def _local_search_kernel(dist, turn, use_turn, alpha, penalty, starts, finals, mins, maxs,
                         max_len, routes, lens, max_passes):
    """First-improvement descent over all neighbourhoods until none improves (in place)."""
    prob = (dist, turn, use_turn, alpha, penalty, starts, finals, mins, maxs, max_len)
    m, width = routes.shape
    buf1 = np.empty(width, dtype=np.int64)
    buf2 = np.empty(width, dtype=np.int64)
    costs = np.empty(m)
    for j in range(m):
        costs[j] = _eval_cost(dist, turn, use_turn, alpha, penalty, starts[j], finals[j],
                              max_len[j], routes[j], lens[j])
    for _ in range(max_passes):
        improved = False
        for j in range(m):
            c = _two_opt(dist, turn, use_turn, alpha, penalty, starts[j], finals[j],
                         max_len[j], routes[j], lens[j], costs[j], buf1)
            moved = True
            while moved:
                c, moved = _or_opt(dist, turn, use_turn, alpha, penalty, starts[j], finals[j],
                                   max_len[j], routes[j], lens[j], c, buf1, buf2)
            if c < costs[j] - 1e-9:
                improved = True
            costs[j] = c
        for j1 in range(m):
            for j2 in range(m):
                if j1 == j2:
                    continue
                while _relocate(prob, routes, lens, costs, j1, j2, buf1, buf2):
                    improved = True
                if j1 < j2:
                    if _swap(prob, routes, lens, costs, j1, j2, buf1, buf2):
                        improved = True
                    if _two_opt_star(prob, routes, lens, costs, j1, j2, buf1, buf2):
                        improved = True
        if not improved:
            break
    return costs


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
