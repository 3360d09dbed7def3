"""The mTSP genetic algorithm: DR assignment and visiting order (paper §5.3.2–5.3.7).

The GA works on the paper's chromosome (Fig. 5, :mod:`planning.assignment.chromosome`) with
the paper's four operators (:mod:`planning.assignment.operators`), Deb's feasible-first binary
tournament, and a (mu + lambda) survivor selection that keeps the best distinct individuals
(elitism). Our addition: a memetic local search on the best offspring of every generation
(:func:`planning.assignment.operators.local_search`). The instance and its objective are
:class:`planning.assignment.problem.MtspProblem`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from planning.assignment.chromosome import decode, encode
from planning.assignment.kernels import _local_search_kernel
from planning.assignment.operators import local_search, random_chromosome
from planning.assignment.problem import InfeasibleAssignmentError, MtspProblem, check_feasibility
from planning.ga.registry import KIND_MTSP, OPERATORS

__all__ = [
    "GenerationStats",
    "MtspGaParams",
    "MtspResult",
    "UavAssignment",
    "rescored",
    "settings_from_scenario",
    "solve_mtsp",
]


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
        Names (or aliases) of ``mtsp`` operators of :data:`planning.ga.registry.OPERATORS`.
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
    operators: tuple[str, ...] = tuple(s.name for s in OPERATORS.of_kind(KIND_MTSP))
    max_operator_chain: int = 3
    local_search_fraction: float = 0.3

    def __post_init__(self):
        if self.population < 4:
            raise ValueError("population must be >= 4")
        if self.max_generations < 1 or self.same_result_limit < 1:
            raise ValueError("max_generations and same_result_limit must be >= 1")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise ValueError("time_limit_s must be positive")
        unknown = [n for n in self.operators
                   if n not in OPERATORS or OPERATORS[n].kind != KIND_MTSP]
        if unknown or not self.operators:
            raise ValueError(f"unknown mTSP operators {unknown}; "
                             f"known: {OPERATORS.keys(KIND_MTSP)}")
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
            op = OPERATORS[settings.operators[int(rng.integers(len(settings.operators)))]].func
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


def rescored(result: MtspResult, problem: MtspProblem) -> MtspResult:
    """``result``'s assignment with its lengths, turn costs and cost under ``problem``.

    The assignment is solved on the imaging-workload instance
    (:func:`planning.assignment.shares.with_service`); its path lengths are reported on the
    plain distances.
    """
    return _result(problem, result.chromosome, list(result.generations), result.wall_s)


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


def settings_from_scenario(scenario, time_limit_s: float | None = None) -> MtspGaParams:
    """GA settings from ``planner.mtsp``: population, generations, stall limit.

    Parameters
    ----------
    scenario : planning.world.scenario.Scenario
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
