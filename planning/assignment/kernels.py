"""Compiled kernels of the mTSP step: tour costs, the TSP-for-sub-paths GA, local search.

Routes are point indices into the distance matrix; UAV j's tour is
``starts[j] -> routes[j, :lens[j]] -> finals[j]``. The kernels have no randomness of their
own: the TSP-for-sub-paths kernel receives its draws as an argument. The memetic local search
(``_local_search_kernel``) is *our* addition, not the paper's: intra-UAV 2-opt and or-opt,
inter-UAV relocate, swap and 2-opt* (tail exchange), first improvement, on the penalized
cost; ``_local_search_kernel.py_func`` is the pure-Python twin the tests compare it with.
"""

from __future__ import annotations

import numba
import numpy as np

__all__: list[str] = []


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
