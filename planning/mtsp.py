"""DR assignment and visiting order as a multiple-TSP solved by a GA (paper §5.3.2–5.3.7).

The multi-UAV problem is reduced to one single-UAV problem per UAV: which UAV visits which DR,
and in which order. Objective (eq. 7, our reading of its turn term, see ``docs/decisions.md``)::

    cost = sum_j  L_j * (1 + alpha * theta_j / pi)

where ``L_j`` is UAV j's path length (start -> its DRs -> final, FR-aware distances) and
``theta_j`` the sum of its turn angles at the DR centers it visits (Fig. 4; 0 = straight on,
pi = U-turn; the start and final points carry no turn). ``alpha`` is the turn weight as a
fraction of the path length: one U-turn costs ``alpha * L_j``. Constraints: each DR to exactly
one UAV, ``min_drs_j <= |DRs_j| <= max_drs_j`` and ``L_j <= max_length_ft_j``.

The GA works on the paper's chromosome (Fig. 5) with the paper's four operators
(:mod:`planning.mtsp_operators`), Deb's feasible-first binary tournament, and a (mu + lambda)
survivor selection that keeps the best distinct individuals (elitism). Our addition: a memetic
local search on the best offspring of every generation (see :func:`local_search`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from planning.mtsp_operators import (
    OPERATORS,
    _local_search_kernel,
    _route_eval,
    decode,
    encode,
    local_search,
    random_chromosome,
)

__all__ = [
    "GenerationStats",
    "InfeasibleAssignmentError",
    "MtspGaParams",
    "MtspProblem",
    "MtspResult",
    "UavAssignment",
    "check_feasibility",
    "cruise_airspeed_fps",
    "problem_from_scenario",
    "scenario_points",
    "settings_from_scenario",
    "solve_mtsp",
    "turn_angles",
]


class InfeasibleAssignmentError(ValueError):
    """The assignment problem has no solution; the message names the reason."""


def _frozen(a, dtype) -> np.ndarray:
    arr = np.array(a, dtype=dtype)
    arr.flags.writeable = False
    return arr


def turn_angles(coords: np.ndarray, waypoints=None) -> np.ndarray:
    """Turn angle ``T[a, k, b]`` at point ``k`` when arriving from ``a`` and leaving to ``b``.

    The angle between the incoming and the outgoing leg (Fig. 4), in [0, pi]; 0 is straight
    on. Legs are straight lines between the points, or, with ``waypoints``, the last and first
    segment of the FR-avoiding polylines. A zero-length leg has no direction and gives 0.

    Parameters
    ----------
    coords : numpy.ndarray
        ``(P, 2)`` point coordinates.
    waypoints : nested sequence of numpy.ndarray, optional
        ``waypoints[i][j]`` the ``(k, 2)`` polyline from ``i`` to ``j``.

    Returns
    -------
    numpy.ndarray
        ``(P, P, P)`` angles in radians.
    """
    pts = np.asarray(coords, dtype=np.float64)
    p = len(pts)
    arrive = pts[None, :, :] - pts[:, None, :]  # arrive[a, k]: direction a -> k
    depart = arrive.copy()  # depart[k, b]: direction k -> b
    if waypoints is not None:
        for i in range(p):
            for j in range(p):
                w = np.asarray(waypoints[i][j])
                if len(w) >= 2:
                    depart[i, j] = w[1] - w[0]
                    arrive[i, j] = w[-1] - w[-2]
    arrive = _unit(arrive)
    depart = _unit(depart)
    dots = np.einsum("akx,kbx->akb", arrive, depart)
    valid = (np.abs(arrive).sum(-1)[:, :, None] > 0) & (np.abs(depart).sum(-1)[None] > 0)
    return np.where(valid, np.arccos(np.clip(dots, -1.0, 1.0)), 0.0)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(norm > 1e-12, v / np.where(norm > 1e-12, norm, 1.0), 0.0)


@dataclass(frozen=True, eq=False)
class MtspProblem:
    """One mTSP instance (eq. 7), independent of the scenario file.

    Parameters
    ----------
    distance_ft : numpy.ndarray
        ``(P, P)`` symmetric, finite, non-negative distances between all points.
    starts, finals : sequence of int
        Per UAV, the point index of its start and final point.
    min_drs, max_drs : sequence of int
        Per UAV, the bounds on its number of DRs.
    max_length_ft : sequence of float
        Per UAV, the path-length limit, already ``min(max_path_length_ft, mission_time *
        cruise airspeed)``; ``inf`` for none.
    dr_indices : sequence of int
        Point indices of the DR centers; DR-x (label ``x + 1``) is ``dr_indices[x - 1]``.
    coords : numpy.ndarray
        ``(P, 2)`` point coordinates, for the turn angles.
    turn_weight : float
        alpha of eq. 7, as a fraction of the path length per pi of turning.
    point_ids, uav_ids : sequence of str, optional
        Names; default ``P0, P1, ...`` and ``UAV1, UAV2, ...``.
    waypoints : nested sequence, optional
        Polylines between the points; if given, turn angles use their end segments.
    penalty : float
        Cost per foot over a length limit inside the GA (feasibility is still ranked first).

    Raises
    ------
    ValueError
        If shapes, indices or values are inconsistent.
    """

    distance_ft: np.ndarray
    starts: tuple[int, ...]
    finals: tuple[int, ...]
    min_drs: tuple[int, ...]
    max_drs: tuple[int, ...]
    max_length_ft: tuple[float, ...]
    dr_indices: tuple[int, ...]
    coords: np.ndarray
    turn_weight: float = 0.0
    point_ids: tuple[str, ...] | None = None
    uav_ids: tuple[str, ...] | None = None
    waypoints: object = field(default=None, repr=False, compare=False)
    penalty: float = 100.0
    turn: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        d = _frozen(self.distance_ft, np.float64)
        object.__setattr__(self, "distance_ft", d)
        object.__setattr__(self, "coords", _frozen(self.coords, np.float64))
        for name in ("starts", "finals", "min_drs", "max_drs", "dr_indices"):
            object.__setattr__(self, name, tuple(int(v) for v in getattr(self, name)))
        object.__setattr__(self, "max_length_ft", tuple(float(v) for v in self.max_length_ft))
        object.__setattr__(self, "turn_weight", float(self.turn_weight))
        self._validate()
        p, m = len(d), len(self.starts)
        if self.point_ids is None:
            object.__setattr__(self, "point_ids", tuple(f"P{i}" for i in range(p)))
        if self.uav_ids is None:
            object.__setattr__(self, "uav_ids", tuple(f"UAV{j + 1}" for j in range(m)))
        object.__setattr__(self, "point_ids", tuple(self.point_ids))
        object.__setattr__(self, "uav_ids", tuple(self.uav_ids))
        if len(self.point_ids) != p or len(self.uav_ids) != m:
            raise ValueError("point_ids must name every point and uav_ids every UAV")
        turn = turn_angles(self.coords, self.waypoints) if self.turn_weight > 0 else np.zeros(
            (1, 1, 1))
        object.__setattr__(self, "turn", _frozen(turn, np.float64))

    def _validate(self):
        d = self.distance_ft
        p = len(d)
        if d.ndim != 2 or d.shape != (p, p):
            raise ValueError(f"distance_ft must be square, got shape {d.shape}")
        if not np.all(np.isfinite(d)) or np.any(d < 0):
            raise ValueError("distance_ft must be finite and non-negative")
        if not np.allclose(d, d.T, rtol=1e-9, atol=1e-9):
            raise ValueError("distance_ft must be symmetric")
        if self.coords.shape != (p, 2):
            raise ValueError(f"coords must be ({p}, 2), got {self.coords.shape}")
        m = len(self.starts)
        if m == 0:
            raise ValueError("at least one UAV is needed")
        for name in ("finals", "min_drs", "max_drs", "max_length_ft"):
            if len(getattr(self, name)) != m:
                raise ValueError(f"{name} must have one entry per UAV ({m})")
        idx = np.array(self.starts + self.finals + self.dr_indices, dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= p):
            raise ValueError("point indices out of range")
        drs = set(self.dr_indices)
        if len(drs) != len(self.dr_indices):
            raise ValueError("dr_indices must be distinct")
        if drs & (set(self.starts) | set(self.finals)):
            raise ValueError("a DR cannot also be a start or final point")
        for j in range(m):
            if not 0 <= self.min_drs[j] <= self.max_drs[j]:
                raise ValueError(f"UAV {j}: need 0 <= min_drs <= max_drs")
            if not self.max_length_ft[j] > 0:
                raise ValueError(f"UAV {j}: max_length_ft must be positive")
        if not (np.isfinite(self.turn_weight) and self.turn_weight >= 0):
            raise ValueError("turn_weight must be >= 0")
        if not self.penalty > 0:
            raise ValueError("penalty must be positive")

    # ----------------------------------------------------------------- sizes and encodings

    @property
    def n_uavs(self) -> int:
        """Number of UAVs (salesmen)."""
        return len(self.starts)

    @property
    def n_drs(self) -> int:
        """Number of DRs (cities)."""
        return len(self.dr_indices)

    def labels_to_points(self, labels: np.ndarray) -> np.ndarray:
        """Point indices of DR labels (label ``x + 1`` is DR-x, Fig. 5)."""
        return np.asarray(self.dr_indices, dtype=np.int64)[np.asarray(labels) - 2]

    def to_routes(self, chromosome: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Chromosome -> ``(routes (m, #DR), lens (m,))`` of point indices, for the kernels."""
        parts = decode(chromosome)
        if len(parts) != self.n_uavs:
            raise ValueError(f"chromosome has {len(parts)} UAVs, problem has {self.n_uavs}")
        routes = np.zeros((self.n_uavs, max(self.n_drs, 1)), dtype=np.int64)
        lens = np.zeros(self.n_uavs, dtype=np.int64)
        for j, r in enumerate(parts):
            routes[j, : len(r)] = self.labels_to_points(r)
            lens[j] = len(r)
        return routes, lens

    def from_routes(self, routes: np.ndarray, lens: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_routes`."""
        label_of = np.zeros(len(self.distance_ft), dtype=np.int64)
        label_of[list(self.dr_indices)] = np.arange(2, self.n_drs + 2)
        return encode([label_of[routes[j, : lens[j]]] for j in range(self.n_uavs)])

    def kernel_args(self) -> tuple:
        """Arguments of the compiled kernels, in their order."""
        return (
            self.distance_ft,
            self.turn,
            self.turn_weight > 0,
            self.turn_weight,
            self.penalty,
            np.asarray(self.starts, dtype=np.int64),
            np.asarray(self.finals, dtype=np.int64),
            np.asarray(self.min_drs, dtype=np.int64),
            np.asarray(self.max_drs, dtype=np.int64),
            np.asarray(self.max_length_ft, dtype=np.float64),
        )

    # ----------------------------------------------------------------- objective (eq. 7)

    def tour(self, j: int, points: Sequence[int]) -> tuple[float, float]:
        """``(L_j, theta_j)`` of UAV ``j`` flying ``start -> points -> final``."""
        r = np.asarray(points, dtype=np.int64)
        length, theta = _route_eval(
            self.distance_ft, self.turn, self.turn_weight > 0, self.starts[j], self.finals[j],
            r, len(r))
        return float(length), float(theta)

    def evaluate(self, chromosome: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
        """Score a chromosome.

        Returns
        -------
        cost : float
            Eq. 7 objective (path lengths plus turn penalty), no constraint terms.
        violation : float
            Total length excess in ft plus, per missing or extra DR, the largest length limit
            (0 when feasible).
        lengths, thetas : numpy.ndarray
            Per UAV path length and summed turn angle.
        """
        parts = decode(chromosome)
        lengths = np.empty(self.n_uavs)
        thetas = np.empty(self.n_uavs)
        violation = 0.0
        for j, r in enumerate(parts):
            lengths[j], thetas[j] = self.tour(j, self.labels_to_points(r))
            violation += max(lengths[j] - self.max_length_ft[j], 0.0)
            bad = max(self.min_drs[j] - len(r), 0) + max(len(r) - self.max_drs[j], 0)
            violation += bad * (1.0 + float(np.max(self.distance_ft)))
        cost = float(np.sum(lengths + self.turn_cost(lengths, thetas)))
        return cost, violation, lengths, thetas

    def turn_cost(self, length, theta):
        """Turn term of eq. 7 for path length(s) ``L`` and summed turn angle(s) ``theta``.

        ``alpha * L * theta / pi``: alpha is a fraction of the path length per pi of turning.
        """
        return self.turn_weight * np.asarray(length) * np.asarray(theta) / np.pi


# --------------------------------------------------------------------------- settings/results


@dataclass(frozen=True)
class MtspGaParams:
    """GA parameters of the mTSP step.

    Parameters
    ----------
    population : int
        Population size (>= 4); also the number of offspring per generation.
    max_generations : int
        Generation cap (>= 1).
    same_result_limit : int
        Stop when the best cost has not improved for this many generations (>= 1).
    time_limit_s : float, optional
        Wall-clock cap. With a cap the result may depend on the machine's speed; without
        one, the same seed gives the same result.
    operators : tuple of str
        Names in :data:`planning.mtsp_operators.OPERATORS`.
    max_operator_chain : int
        Each offspring is its parent after 1..this many random operator applications.
    local_search_fraction : float
        Share of each generation's offspring (the best ones) improved by the memetic local
        search (our addition); 0 turns it off.

    Raises
    ------
    ValueError
        If a value is out of range or an operator name is unknown.
    """

    population: int = 100
    max_generations: int = 2000
    same_result_limit: int = 200
    time_limit_s: float | None = None
    operators: tuple[str, ...] = tuple(OPERATORS)
    max_operator_chain: int = 3
    local_search_fraction: float = 0.3

    def __post_init__(self):
        if self.population < 4:
            raise ValueError("population must be >= 4")
        if self.max_generations < 1 or self.same_result_limit < 1:
            raise ValueError("max_generations and same_result_limit must be >= 1")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise ValueError("time_limit_s must be positive")
        unknown = [n for n in self.operators if n not in OPERATORS]
        if unknown or not self.operators:
            raise ValueError(f"unknown mTSP operators {unknown}; known: {sorted(OPERATORS)}")
        if self.max_operator_chain < 1:
            raise ValueError("max_operator_chain must be >= 1")
        if not 0.0 <= self.local_search_fraction <= 1.0:
            raise ValueError("local_search_fraction must be in [0, 1]")
        object.__setattr__(self, "operators", tuple(self.operators))


@dataclass(frozen=True)
class UavAssignment:
    """One UAV's share of the assignment."""

    uav_id: str
    dr_indices: tuple[int, ...]
    dr_ids: tuple[str, ...]
    path_length_ft: float
    turn_angle_rad: float
    turn_cost: float
    max_length_ft: float


@dataclass(frozen=True)
class GenerationStats:
    """Per-generation GA statistics (the ``mtsp_generations`` table of SPEC §9).

    ``best_cost`` is the best feasible eq. 7 cost (NaN while none is feasible); ``mean_cost``
    the population's mean eq. 7 cost (constraint terms excluded).
    """

    generation: int
    best_cost: float
    mean_cost: float
    feasible_fraction: float


@dataclass(frozen=True, eq=False)
class MtspResult:
    """Solution of :func:`solve_mtsp`."""

    uavs: tuple[UavAssignment, ...]
    cost: float
    chromosome: np.ndarray
    generations: tuple[GenerationStats, ...]
    wall_s: float

    def to_json(self) -> dict:
        """``{"uavs": [{uav_id, dr_order, path_length_ft, turn_cost}, ...], "cost": ...}``."""
        return {
            "uavs": [
                {
                    "uav_id": u.uav_id,
                    "dr_order": list(u.dr_ids),
                    "path_length_ft": u.path_length_ft,
                    "turn_cost": u.turn_cost,
                }
                for u in self.uavs
            ],
            "cost": self.cost,
        }

    def assignment_rows(self) -> list[dict]:
        """Rows of the ``assignment`` table (SPEC §9)."""
        return [
            {
                "uav_id": u.uav_id,
                "dr_order": list(u.dr_ids),
                "path_length_ft": u.path_length_ft,
                "turn_cost": u.turn_cost,
                "mtsp_generations": len(self.generations),
            }
            for u in self.uavs
        ]

    def generation_rows(self) -> list[dict]:
        """Rows of the ``mtsp_generations`` table (SPEC §9)."""
        return [vars(g).copy() for g in self.generations]


# --------------------------------------------------------------------------- feasibility


def check_feasibility(problem: MtspProblem) -> None:
    """Reject problems that provably have no feasible assignment.

    Raises
    ------
    InfeasibleAssignmentError
        Naming the first reason found: count bounds that cannot add up to ``#DR``, a UAV
        that cannot fly start -> final within its limit, a UAV that cannot reach ``min_drs``
        DRs, or a DR that no UAV can reach within its limit.
    """
    n, d = problem.n_drs, problem.distance_ft
    lo, hi = sum(problem.min_drs), sum(problem.max_drs)
    if lo > n:
        raise InfeasibleAssignmentError(
            f"sum of min_drs ({lo}) exceeds the number of DRs ({n})")
    if hi < n:
        raise InfeasibleAssignmentError(
            f"sum of max_drs ({hi}) is less than the number of DRs ({n})")
    drs = np.asarray(problem.dr_indices, dtype=np.int64)
    reach = np.zeros((problem.n_uavs, n), dtype=bool)
    for j, uav in enumerate(problem.uav_ids):
        s, f, limit = problem.starts[j], problem.finals[j], problem.max_length_ft[j]
        if d[s, f] > limit:
            raise InfeasibleAssignmentError(
                f"{uav} cannot fly from its start to its final point within its path limit "
                f"({d[s, f]:.0f} ft > {limit:.0f} ft)")
        reach[j] = d[s, drs] + d[drs, f] <= limit
        if reach[j].sum() < problem.min_drs[j]:
            raise InfeasibleAssignmentError(
                f"{uav} can reach only {int(reach[j].sum())} DRs within its path limit "
                f"({limit:.0f} ft), fewer than its min_drs ({problem.min_drs[j]})")
    for x in range(n):
        if not reach[:, x].any():
            raise InfeasibleAssignmentError(
                f"{problem.point_ids[drs[x]]} cannot be reached by any UAV within its path "
                "limit")


# --------------------------------------------------------------------------- the GA


@dataclass
class _Population:
    chromosomes: list[np.ndarray]
    cost: np.ndarray
    violation: np.ndarray

    def rank_key(self) -> np.ndarray:
        """Deb's rules as one sort order: feasible by cost, then infeasible by violation."""
        return np.lexsort((self.cost, self.violation))


def _score(problem: MtspProblem, chromosomes: list[np.ndarray]) -> _Population:
    scores = [problem.evaluate(c)[:2] for c in chromosomes]
    cost = np.array([s[0] for s in scores])
    violation = np.array([s[1] for s in scores])
    return _Population(list(chromosomes), cost, violation)


def _deb_better(pop: _Population, a: int, b: int) -> bool:
    """Deb's feasibility rules: feasible beats infeasible, then less violation, then cost."""
    va, vb = pop.violation[a], pop.violation[b]
    if va != vb:
        return va < vb
    return pop.cost[a] <= pop.cost[b]


def _tournament(pop: _Population, rng: np.random.Generator) -> np.ndarray:
    a, b = rng.integers(len(pop.chromosomes), size=2)
    return pop.chromosomes[a if _deb_better(pop, a, b) else b]


def _offspring(pop: _Population, problem: MtspProblem, settings: MtspGaParams,
               rng: np.random.Generator) -> list[np.ndarray]:
    kids = []
    for _ in range(settings.population):
        child = _tournament(pop, rng)
        for _ in range(int(rng.integers(1, settings.max_operator_chain + 1))):
            op = OPERATORS[settings.operators[int(rng.integers(len(settings.operators)))]]
            child = op(child, problem, rng)
        kids.append(child)
    return kids


def _educate(kids: _Population, problem: MtspProblem, fraction: float) -> _Population:
    """Memetic step (our addition): local search on the best ``fraction`` of the offspring."""
    count = math.ceil(fraction * len(kids.chromosomes)) if fraction > 0 else 0
    if count == 0:
        return kids
    chosen = kids.rank_key()[:count]
    improved = [local_search(kids.chromosomes[i], problem) for i in chosen]
    better = _score(problem, improved)
    for k, i in enumerate(chosen):
        kids.chromosomes[i] = better.chromosomes[k]
        kids.cost[i], kids.violation[i] = better.cost[k], better.violation[k]
    return kids


def _survivors(pop: _Population, kids: _Population, size: int) -> _Population:
    """(mu + lambda): the best ``size`` distinct individuals of parents and offspring."""
    allc = pop.chromosomes + kids.chromosomes
    cost = np.concatenate([pop.cost, kids.cost])
    viol = np.concatenate([pop.violation, kids.violation])
    order = np.lexsort((cost, viol))
    keep, seen = [], set()
    for i in order:
        key = (round(float(cost[i]), 6), round(float(viol[i]), 6))
        if key not in seen:
            seen.add(key)
            keep.append(int(i))
        if len(keep) == size:
            break
    chosen = set(keep)
    for i in order:  # too few distinct ones: fill with duplicates, best first
        if len(keep) == size:
            break
        if int(i) not in chosen:
            keep.append(int(i))
    return _Population([allc[i] for i in keep], cost[keep], viol[keep])


def _stats(gen: int, pop: _Population) -> GenerationStats:
    feasible = pop.violation == 0
    best = float(pop.cost[feasible].min()) if feasible.any() else math.nan
    return GenerationStats(gen, best, float(pop.cost.mean()), float(feasible.mean()))


def solve_mtsp(problem: MtspProblem, settings: MtspGaParams | None = None,
               rng: np.random.Generator | None = None) -> MtspResult:
    """Assign DRs to UAVs and order them by the GA of §5.3.2–5.3.7.

    Parameters
    ----------
    problem : MtspProblem
        The instance.
    settings : MtspGaParams, optional
        GA parameters (defaults as SPEC §3).
    rng : numpy.random.Generator
        The only source of randomness; the same seed gives the same result (unless a
        ``time_limit_s`` stops the run).

    Returns
    -------
    MtspResult

    Raises
    ------
    InfeasibleAssignmentError
        If the problem is provably infeasible, or the GA found no assignment within the
        length limits (the message names the UAV whose limit is exceeded).
    """
    settings = settings or MtspGaParams()
    if rng is None:
        raise ValueError("solve_mtsp needs an explicit numpy Generator (rng)")
    check_feasibility(problem)
    _warm_up_kernels(problem)
    t0 = time.perf_counter()
    deadline = None if settings.time_limit_s is None else t0 + settings.time_limit_s
    pop = _score(problem, [random_chromosome(problem, rng) for _ in range(settings.population)])
    pop = _educate(pop, problem, settings.local_search_fraction)
    pop = _survivors(pop, _Population([], np.zeros(0), np.zeros(0)), settings.population)
    history = [_stats(0, pop)]
    best, stale = (pop.violation[0], pop.cost[0]), 0
    last = 0.0  # duration of the last generation: do not start one that would overrun
    for gen in range(1, settings.max_generations + 1):
        started = time.perf_counter()
        if deadline is not None and started + last >= deadline:
            break
        kids = _score(problem, _offspring(pop, problem, settings, rng))
        kids = _educate(kids, problem, settings.local_search_fraction)
        pop = _survivors(pop, kids, settings.population)
        history.append(_stats(gen, pop))
        last = time.perf_counter() - started
        head = (pop.violation[0], pop.cost[0])
        if head < (best[0], best[1] - 1e-9):
            best, stale = head, 0
        else:
            stale += 1
            if stale >= settings.same_result_limit:
                break
    return _result(problem, pop.chromosomes[0], history, time.perf_counter() - t0)


def _warm_up_kernels(problem: MtspProblem) -> None:
    """Compile (or load from numba's cache) the kernels for this problem's argument types.

    Done before the clock starts so a time limit measures search, not compilation.
    """
    problem.tour(0, [])
    everything = encode([np.arange(2, problem.n_drs + 2)] + [[]] * (problem.n_uavs - 1))
    routes, lens = problem.to_routes(everything)
    _local_search_kernel(*problem.kernel_args(), routes, lens, 0)


def _result(problem: MtspProblem, chromosome: np.ndarray, history: list[GenerationStats],
            wall_s: float) -> MtspResult:
    cost, violation, lengths, thetas = problem.evaluate(chromosome)
    if violation > 0:
        raise InfeasibleAssignmentError(_violation_message(problem, chromosome, lengths))
    uavs = []
    for j, labels in enumerate(decode(chromosome)):
        pts = problem.labels_to_points(labels)
        turn_cost = float(problem.turn_cost(lengths[j], thetas[j]))
        uavs.append(UavAssignment(
            uav_id=problem.uav_ids[j],
            dr_indices=tuple(int(p) for p in pts),
            dr_ids=tuple(problem.point_ids[p] for p in pts),
            path_length_ft=float(lengths[j]),
            turn_angle_rad=float(thetas[j]),
            turn_cost=turn_cost,
            max_length_ft=problem.max_length_ft[j],
        ))
    chrom = np.array(chromosome, dtype=np.int64)
    chrom.flags.writeable = False
    return MtspResult(tuple(uavs), cost, chrom, tuple(history), wall_s)


def _violation_message(problem: MtspProblem, chromosome: np.ndarray,
                       lengths: np.ndarray) -> str:
    for j, r in enumerate(decode(chromosome)):
        if lengths[j] > problem.max_length_ft[j]:
            return (f"no feasible assignment found: the best one needs {lengths[j]:.0f} ft for "
                    f"{problem.uav_ids[j]} ({len(r)} DRs), over its path limit of "
                    f"{problem.max_length_ft[j]:.0f} ft")
    return "no feasible assignment found within the DR count bounds"


# --------------------------------------------------------------------------- scenario adapter


def cruise_airspeed_fps(scenario) -> float:
    """Cruise airspeed for the mission-time limit: the middle of ``aircraft.airspeed_fps``."""
    lo, hi = scenario.aircraft.airspeed_fps
    return 0.5 * (float(lo) + float(hi))


def scenario_points(scenario) -> tuple[np.ndarray, tuple[str, ...]]:
    """Points of the distance matrix: every UAV's start, then every DR center, then finals.

    Ids are ``<uav>.start``, the DR ids, and ``<uav>.final``.
    """
    ids, pts = [], []
    for u in scenario.uavs:
        ids.append(f"{u.id}.start")
        pts.append(u.start[:2])
    for r in scenario.regions.desired:
        ids.append(r.id)
        pts.append(r.center[:2])
    for u in scenario.uavs:
        ids.append(f"{u.id}.final")
        pts.append(u.final[:2])
    return np.asarray(pts, dtype=np.float64), tuple(ids)


def problem_from_scenario(scenario, table, turn_weight: float | None = None) -> MtspProblem:
    """Build the mTSP of a scenario from its distance table.

    Parameters
    ----------
    scenario : planning.scenario.Scenario
        Uses ``uavs`` (start, final, min/max_drs, max_path_length_ft, mission_time_s),
        ``regions.desired`` (ids), ``aircraft.airspeed_fps`` and ``planner.mtsp.turn_weight``.
    table : planning.distances.DistanceTable
        Distances over the points of :func:`scenario_points` (any order; matched by id).
    turn_weight : float, optional
        Overrides ``planner.mtsp.turn_weight``.

    Returns
    -------
    MtspProblem
        With ``max_length_ft_j = min(max_path_length_ft_j, mission_time_s_j * cruise)``,
        cruise being :func:`cruise_airspeed_fps`.
    """
    cruise = cruise_airspeed_fps(scenario)
    index = {pid: i for i, pid in enumerate(table.ids)}
    uavs = scenario.uavs
    coords = np.array([table.waypoints[i][i][0] for i in range(len(table.ids))])
    alpha = scenario.planner.mtsp.turn_weight if turn_weight is None else turn_weight
    return MtspProblem(
        distance_ft=table.distance_ft,
        starts=tuple(index[f"{u.id}.start"] for u in uavs),
        finals=tuple(index[f"{u.id}.final"] for u in uavs),
        min_drs=tuple(u.min_drs for u in uavs),
        max_drs=tuple(u.max_drs for u in uavs),
        max_length_ft=tuple(min(float(u.max_path_length_ft), float(u.mission_time_s) * cruise)
                            for u in uavs),
        dr_indices=tuple(index[r.id] for r in scenario.regions.desired),
        coords=coords,
        turn_weight=float(alpha),
        point_ids=table.ids,
        uav_ids=tuple(u.id for u in uavs),
        waypoints=table.waypoints,
    )


def settings_from_scenario(scenario, time_limit_s: float | None = None) -> MtspGaParams:
    """GA settings from ``planner.mtsp``: population, generations, stall limit.

    Parameters
    ----------
    scenario : planning.scenario.Scenario
        Uses ``planner.mtsp``.
    time_limit_s : float, optional
        Wall-clock cap; ``None`` (default) means none, so the same seed gives the same
        assignment on any machine. The scenario has no such setting on purpose.
    """
    cfg = scenario.planner.mtsp
    return MtspGaParams(
        population=int(cfg.population),
        max_generations=int(cfg.max_generations),
        same_result_limit=int(cfg.same_result_limit),
        time_limit_s=time_limit_s,
    )
