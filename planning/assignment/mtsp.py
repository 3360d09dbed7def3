"""The mTSP genetic algorithm: DR assignment and visiting order (paper §5.3.2–5.3.7).

The GA works on the paper's chromosome (Fig. 5, :mod:`planning.assignment.chromosome`) with
the paper's four operators (:mod:`planning.assignment.operators`), Deb's feasible-first binary
tournament, and a (mu + lambda) survivor selection that keeps the best distinct individuals
(elitism). Our addition: a memetic local search on the best offspring of every generation
(:func:`planning.assignment.operators.local_search`). The instance and its objective are
:class:`planning.assignment.problem.MtspProblem`.

It runs the one generational loop of the path GAs (:func:`planning.ga.engine.evolve`), with
:class:`MtspStrategy` supplying the genome (the chromosomes as int64 rows, their eq. 7 cost
and constraint violation as the two component columns), the operators and Deb's ranking.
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
from planning.ga.engine import Brood, Evaluations, IslandState, evolve
from planning.ga.registry import KIND_MTSP, OPERATORS

__all__ = [
    "GenerationStats",
    "MtspGaParams",
    "MtspResult",
    "MtspStrategy",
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

_COST, _VIOLATION = 0, 1  # the component columns of a chromosome


@dataclass
class _Population:
    chromosomes: list[np.ndarray]
    cost: np.ndarray
    violation: np.ndarray

    @classmethod
    def of(cls, state: IslandState) -> _Population:
        """The population of ``state`` (rows of its arrays)."""
        return cls(list(state.genomes), state.components[:, _COST],
                   state.components[:, _VIOLATION])

    def rank_key(self) -> np.ndarray:
        """Deb's rules as one sort order: feasible by cost, then infeasible by violation."""
        return np.lexsort((self.cost, self.violation))

    def brood(self) -> Brood:
        """The chromosomes as a brood of the loop: int64 rows, (cost, violation) columns."""
        return Brood(np.stack(self.chromosomes),
                     Evaluations(np.stack([self.cost, self.violation], axis=1)))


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


def _offspring(pop: _Population, problem: MtspProblem, settings: MtspGaParams, n: int,
               rng: np.random.Generator) -> list[np.ndarray]:
    kids = []
    for _ in range(n):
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


def _distinct_best(cost: np.ndarray, viol: np.ndarray, size: int) -> list[int]:
    """(mu + lambda): indices of the best ``size`` distinct individuals by Deb's rules."""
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
    return keep


class MtspStrategy:
    """The mTSP GA as a :class:`planning.ga.engine.Strategy` of the one loop (§5.3.7).

    Generation 0 is ``population`` random chromosomes; each generation breeds ``population``
    children, each a Deb tournament winner after 1..``max_operator_chain`` random operators,
    and improves the best ``local_search_fraction`` of them (memetic, our addition). Every
    parent survives into the pool (mu + lambda), and the best ``population`` distinct ones by
    Deb's rules stay. SameResult counts generations whose best ``(violation, cost)`` is not
    lower than the best so far (by more than 1e-9 in cost); no adaptation. The records are
    :class:`GenerationStats` rows. The reference is kept here, not in the state: the mTSP is
    solved in one call and never checkpointed.

    Parameters
    ----------
    problem : MtspProblem
        The instance.
    settings : MtspGaParams
        GA parameters.
    """

    def __init__(self, problem: MtspProblem, settings: MtspGaParams):
        self.problem = problem
        self.settings = settings
        self.max_generations = settings.max_generations
        self.same_result_limit = settings.same_result_limit
        self.best: tuple[float, float] | None = None  # (violation, cost) of the best so far

    def initial(self, state: IslandState) -> Brood:
        """``population`` random chromosomes, the best of them educated."""
        rng = state.rng()
        pop = _score(self.problem, [random_chromosome(self.problem, rng)
                                    for _ in range(self.settings.population)])
        state.keep(rng)
        return _educate(pop, self.problem, self.settings.local_search_fraction).brood()

    def survivors(self, state: IslandState) -> np.ndarray:
        """Every parent (mu + lambda)."""
        return np.arange(len(state.genomes))

    def brood_size(self, kept: int) -> int:
        """``population`` children (lambda = mu)."""
        return self.settings.population

    def breed(self, state: IslandState, n_children: int) -> Brood:
        """Tournament winners through operator chains, the best of them educated."""
        rng = state.rng()
        kids = _offspring(_Population.of(state), self.problem, self.settings, n_children, rng)
        state.keep(rng)
        kids = _score(self.problem, kids)
        return _educate(kids, self.problem, self.settings.local_search_fraction).brood()

    def rank(self, state: IslandState) -> None:
        """The best ``population`` distinct individuals, best first by Deb's rules."""
        keep = _distinct_best(state.components[:, _COST], state.components[:, _VIOLATION],
                              self.settings.population)
        state.genomes, state.components = state.genomes[keep], state.components[keep]

    def improved(self, state: IslandState) -> bool:
        """Whether the best's ``(violation, cost)`` is below the best so far's."""
        head = (state.components[0, _VIOLATION], state.components[0, _COST])
        if head < (self.best[0], self.best[1] - 1e-9):
            self.best = head
            return True
        return False

    def restart(self, state: IslandState) -> None:
        """The reference is the present best's ``(violation, cost)``."""
        self.best = (state.components[0, _VIOLATION], state.components[0, _COST])

    def adapt(self, state: IslandState) -> bool:
        """No adaptation."""
        return False

    def record(self, state: IslandState, brood: Brood | None) -> dict:
        """The ``mtsp_generations`` row (:class:`GenerationStats`)."""
        cost = state.components[:, _COST].copy()
        feasible = state.components[:, _VIOLATION] == 0
        best = float(cost[feasible].min()) if feasible.any() else math.nan
        return {"generation": state.generation, "best_cost": best,
                "mean_cost": float(cost.mean()), "feasible_fraction": float(feasible.mean())}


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
        ``time_limit_s`` stops the run). It is left where the GA's draws end.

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
    genes = problem.n_drs + problem.n_uavs
    state = IslandState("mtsp", "", 0, np.zeros((0, genes), dtype=np.int64),
                        rng_state=rng.bit_generator.state)
    records = evolve(state, MtspStrategy(problem, settings), settings.max_generations,
                     until_same_result=True, deadline=deadline)
    rng.bit_generator.state = state.rng_state
    history = [GenerationStats(**r) for r in records]
    return _result(problem, state.genomes[0], history, time.perf_counter() - t0)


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
