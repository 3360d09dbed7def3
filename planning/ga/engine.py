"""The one generational GA loop of the three GAs (§5.3.7, §5.4, §5.5.7), and its parts.

The loop (:func:`evolve`: :func:`initialize`, then :func:`generation` after generation) is
the same for the mTSP, the seed-path and the final stage; each GA supplies a
:class:`Strategy`: its genome, operators and scoring. One generation follows the paper's
pseudo-code (§5.5.7, lines 11-49): the strategy's survivors (elitism) and its evaluated brood
form the next population, which the strategy ranks best first; the SameResult counter is
reset if the best improved and incremented otherwise; when the strategy adapts its ranking
(a path island's weights, SPEC §5) the population is ranked again and the SameResult
reference restarts from its best; every generation gives one record (a table row). The loop
stops at the strategy's generation cap, and where asked at its SameResult limit or a
deadline. The whole population is one picklable :class:`IslandState` (genomes, components,
fitnesses, weights, RNG state, generation, SameResult counter), so a checkpoint is a pickle
of it and a restarted island continues bit-for-bit.

The path GAs' parts live here too (their strategy is :class:`planning.ga.island.IslandGA`):

- genomes as rows of a ``float32`` array (so a genome stored in the ``elites`` table as
  ``list<float32>`` is bit-identical to the one that was flown);
- operators, plain functions with one signature (PyVRP style)::

      operator(parents: Sequence[Parent], problem, rng: numpy.random.Generator)
          -> list[numpy.ndarray]

  looked up by name in the one operator table, :data:`planning.ga.registry.OPERATORS`
  (kind ``engine``); a stage's *operations* are pipelines of operator names with a
  selection weight (``(("seed_crossover", "seed_mutation"), 1.0)``): the first operator
  takes ``arity`` parents chosen in proportion to fitness (:func:`roulette`), every later one
  is applied to each child in turn (:func:`breed`, :func:`classical_breeder`);
- a :class:`FitnessModel` turning the evaluator's components into a fitness under the island's
  current weights, adapting those weights (SPEC §5 adaptive weights), and ranking paths by the
  reference rule (feasible first, then fitness under the scenario's base weights, SPEC §5);
  the best ``elites`` (three) survive, and with them the population's best under the
  reference rule (:func:`survivors`), so the island's reference best never decreases although
  its weights adapt;
- an evaluation callback ``evaluate(genomes (K, G)) -> Evaluations``.

All randomness comes from the state's :class:`numpy.random.Generator`, whose
``bit_generator.state`` lives in the state; no function here touches ``numpy.random``'s global
state.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from planning.ga.registry import KIND_ENGINE, OPERATORS
from planning.objective.reference import reference_best, reference_order

if TYPE_CHECKING:
    from planning.objective.weights import Weights

__all__ = [
    "GENOME_DTYPE",
    "Breeder",
    "Brood",
    "Evaluations",
    "FitnessModel",
    "GaParams",
    "IslandState",
    "Operation",
    "Parent",
    "Strategy",
    "better",
    "breed",
    "classical_breeder",
    "elite_rows",
    "evolve",
    "feasible_rows",
    "generation",
    "generation_record",
    "initialize",
    "new_state",
    "next_generation",
    "rank_order",
    "reevaluate",
    "reference_index",
    "roulette",
    "same_result",
    "stopped",
    "survivors",
    "tally",
]

GENOME_DTYPE = np.float32


# --------------------------------------------------------------------------- operators


@dataclass(frozen=True)
class Parent:
    """What an operator sees of an individual.

    Parameters
    ----------
    genome : numpy.ndarray
        ``(G,)`` float32 genome (do not modify in place; return new arrays).
    fitness : float
        Fitness under the island's current weights (``nan`` if not evaluated yet).
    components : numpy.ndarray or None
        ``(C,)`` fitness components.
    summary : object or None
        The evaluator's trajectory summary (what the final-stage operators need).
    """

    genome: np.ndarray
    fitness: float = math.nan
    components: np.ndarray | None = None
    summary: object = None


Operator = Callable[[Sequence[Parent], object, np.random.Generator], list[np.ndarray]]


@dataclass(frozen=True)
class Operation:
    """A pipeline of operator names chosen with probability proportional to ``weight``."""

    operators: tuple[str, ...]
    weight: float = 1.0


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class GaParams:
    """Parameters of one GA stage.

    Parameters
    ----------
    population : int
        Individuals per island (50 in the paper).
    elites : int
        Best individuals copied unchanged into the next generation (3, §5.5.7 line 17).
    max_generations : int
        Hard stop.
    same_result_limit : int
        Stop when the best has not improved for this many generations (SameResult).
    operations : tuple of Operation
        The operation list of :func:`breed` (the classical breeder, §5.5.7 line 10); empty
        for a stage whose breeder chooses its own operators (the final stage's
        :func:`planning.paths.final.breeder.final_breeder`).

    Raises
    ------
    ValueError
        If a count is out of range, a weight is not positive or an operation names an
        operator that is not an ``engine`` operator of the table, or starts with a later one
        of arity > 1.
    """

    population: int
    elites: int
    max_generations: int
    same_result_limit: int
    operations: tuple[Operation, ...]

    def __post_init__(self):
        problems = []
        if self.population < 2:
            problems.append(f"population must be >= 2, got {self.population}")
        if not 0 <= self.elites < self.population:
            problems.append(f"elites must be in [0, population), got {self.elites}")
        if self.max_generations < 0 or self.same_result_limit < 1:
            problems.append("max_generations must be >= 0 and same_result_limit >= 1")
        for op in self.operations:
            if not op.operators or op.weight <= 0:
                problems.append(f"operation {op}: needs operators and a positive weight")
                continue
            for k, name in enumerate(op.operators):
                try:
                    spec = OPERATORS.get(name, KIND_ENGINE)
                except KeyError as exc:
                    problems.append(exc.args[0])
                    continue
                if k > 0 and spec.arity != 1:
                    problems.append(f"{name!r} (arity {spec.arity}) must come first")
        if problems:
            raise ValueError("; ".join(problems))


class FitnessModel(Protocol):
    """Turns fitness components into fitness under a set of weights, and adapts the weights.

    ``feasible_first`` chooses how an island ranks its population: by fitness alone, or
    feasible paths (the first key of :meth:`reference`) before infeasible ones and by fitness
    within each class — the reference rule with the island's weights in place of the base
    weights (:func:`rank_order`).
    """

    feasible_first: bool

    def score(self, components: np.ndarray, weights: Weights) -> np.ndarray:
        """Fitness ``(K,)`` of components ``(K, C)`` under ``weights``."""

    def adapt(self, weights: Weights, best_components: np.ndarray, generation: int) -> Weights:
        """Weights after generation ``generation`` whose best has ``best_components``."""

    def weight_values(self, weights: Weights) -> dict[str, float]:
        """Weights as ``{name: value}`` for the tables."""

    def reference(self, components: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(feasible, fitness_ref)`` ``(K,)`` each: the reference rule's two keys."""

    def counts(self, components: np.ndarray) -> dict[str, int]:
        """Counts of a population's rows for the ``generations`` table (crashes by reason)."""


@dataclass
class Evaluations:
    """What the evaluator returns for a batch of ``K`` genomes.

    Parameters
    ----------
    components : numpy.ndarray
        ``(K, C)`` float64 fitness components.
    summaries : list or None
        One trajectory summary per genome, or ``None`` when the stage needs none.
    busy_s : float
        Wall seconds the evaluator spent on the batch (for the runtime's overhead figures).
    cpu_s : float
        CPU seconds of the evaluator's thread on the batch (``busy_s - cpu_s`` is the time
        other processes took the core).
    """

    components: np.ndarray
    summaries: list | None = None
    busy_s: float = 0.0
    cpu_s: float = 0.0

    def __len__(self) -> int:
        return len(self.components)

    @staticmethod
    def concat(parts: Sequence[Evaluations]) -> Evaluations:
        """Join batches in order (``busy_s`` and ``cpu_s`` add up)."""
        comps = np.concatenate([p.components for p in parts], axis=0)
        busy = float(sum(p.busy_s for p in parts))
        cpu = float(sum(p.cpu_s for p in parts))
        summaries = (None if any(p.summaries is None for p in parts)
                     else [s for p in parts for s in p.summaries])
        return Evaluations(comps, summaries, busy, cpu)


# --------------------------------------------------------------------------- island state


@dataclass
class IslandState:
    """Everything an island is, as plain picklable data (the checkpoint of [7/8]).

    Rows of ``genomes``, ``components`` and ``fitness`` are kept sorted best first after
    every evaluation.
    """

    stage: str
    uav_id: str
    island: int
    genomes: np.ndarray  # (P, G) float32
    components: np.ndarray | None = None  # (P, C) float64
    fitness: np.ndarray | None = None  # (P,) float64, under ``weights``
    summaries: list | None = None
    weights: Weights | None = None
    rng_state: dict = field(default_factory=dict)  # Generator.bit_generator.state
    generation: int = -1  # last evaluated generation; -1 = not evaluated yet
    best_fitness: float = -math.inf  # SameResult reference (Best_Objective_Value)
    best_feasible: bool = False  # whether it is a feasible path's (feasible-first ranking)
    same_result: int = 0  # SameResult counter
    evaluations: int = 0  # evaluations this island requested so far
    immigrants: int = 0  # received since the last generation record

    def rng(self) -> np.random.Generator:
        """Return a Generator continuing this island's stream (store it back with :meth:`keep`)."""
        bg = getattr(np.random, self.rng_state["bit_generator"])()
        bg.state = self.rng_state
        return np.random.Generator(bg)

    def keep(self, rng: np.random.Generator) -> None:
        """Store ``rng``'s state as this island's stream position."""
        self.rng_state = rng.bit_generator.state

    @property
    def best_genome(self) -> np.ndarray:
        """Genome of the current best individual."""
        return self.genomes[0]

    def copy(self) -> IslandState:
        """Deep copy (arrays copied)."""
        return dataclasses.replace(
            self,
            genomes=self.genomes.copy(),
            components=None if self.components is None else self.components.copy(),
            fitness=None if self.fitness is None else self.fitness.copy(),
            summaries=None if self.summaries is None else list(self.summaries),
            rng_state=dict(self.rng_state),
        )


def new_state(
    stage: str,
    uav_id: str,
    island: int,
    genomes: np.ndarray,
    weights: Weights,
    rng: np.random.Generator,
) -> IslandState:
    """Create an island with an unevaluated initial population and its random stream."""
    g = np.ascontiguousarray(genomes, dtype=GENOME_DTYPE)
    if g.ndim != 2 or len(g) < 2:
        raise ValueError(f"genomes must be (P >= 2, G), got shape {g.shape}")
    return IslandState(stage, uav_id, island, g, weights=weights,
                       rng_state=rng.bit_generator.state)


# --------------------------------------------------------------------------- selection


def roulette(fitness: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Draw ``k`` indices with probability proportional to fitness (§5.4.2).

    Fitness may be negative (it is a sum of rewards and penalties), so it is shifted by its
    minimum first, plus 1 % of its range so the worst individual keeps a small chance;
    non-finite fitness gets probability zero, and equal fitness gives uniform draws.
    """
    f = np.asarray(fitness, dtype=np.float64)
    ok = np.isfinite(f)
    if not ok.any():
        return rng.integers(0, len(f), size=k)
    lo, hi = f[ok].min(), f[ok].max()
    w = np.where(ok, f - lo + 0.01 * (hi - lo), 0.0)
    total = w.sum()
    if not total > 0:
        w = ok.astype(np.float64)
        total = w.sum()
    return rng.choice(len(f), size=k, p=w / total)


def same_result(best_so_far: float, new_best: float, counter: int) -> tuple[float, int]:
    """SameResult rule (§5.5.7 lines 18-23): reset on strict improvement, else count."""
    if new_best > best_so_far:
        return float(new_best), 0
    return best_so_far, counter + 1


def stopped(state: IslandState, limits: GaParams | Strategy) -> bool:
    """Whether the population met its stopping rule (SameResult limit or max generations)."""
    return (state.generation >= limits.max_generations
            or state.same_result >= limits.same_result_limit)


def better(fitness: float, feasible: bool, than_fitness: float, than_feasible: bool,
           feasible_first: bool) -> bool:
    """Whether ``(fitness, feasible)`` ranks strictly above ``(than_fitness, than_feasible)``.

    By fitness alone, or — ``feasible_first`` — a feasible path above an infeasible one and by
    fitness within each class (:func:`rank_order`).
    """
    if feasible_first and feasible != than_feasible:
        return bool(feasible)
    return fitness > than_fitness


def feasible_rows(model: FitnessModel, rows: np.ndarray) -> np.ndarray:
    """``(K,)`` feasibility of component rows under the reference rule, as an island ranks.

    All ``False`` unless ``model.feasible_first`` (then feasibility is no part of the ranking).
    """
    if model.feasible_first:
        return np.asarray(model.reference(rows)[0], dtype=bool)
    return np.zeros(len(rows), dtype=bool)


def rank_order(model: FitnessModel, components: np.ndarray, fitness: np.ndarray) -> np.ndarray:
    """Indices best first: by fitness, or feasible first if ``model.feasible_first``.

    Non-finite fitness ranks last (within its class); ties keep their index order.
    """
    fitness = np.asarray(fitness, dtype=np.float64)
    if model.feasible_first:
        return reference_order(model.reference(components)[0], fitness)
    key = np.where(np.isfinite(fitness), -fitness, np.inf)
    return np.argsort(key, kind="stable")


def survivors(state: IslandState, params: GaParams, model: FitnessModel) -> np.ndarray:
    """Indices of the individuals kept unchanged in the next generation (elitism).

    The best ``params.elites`` under the island's current weights, and the best under the
    reference rule (:meth:`FitnessModel.reference`) if it is not among them: the weights adapt,
    so without it a path that is better by the reference rule could be lost.
    """
    keep = list(range(min(params.elites, len(state.genomes))))
    r = reference_index(state, model)
    if r not in keep:
        keep.append(r)
    return np.asarray(keep, dtype=np.int64)


def reference_index(state: IslandState, model: FitnessModel) -> int:
    """Index of the population's best under the reference rule (ties: the better-ranked)."""
    return reference_best(*model.reference(state.components))


# --------------------------------------------------------------------------- breeding


def breed(state: IslandState, params: GaParams, problem: object,
          n_children: int | None = None, lineage: list | None = None) -> np.ndarray:
    """Breed the non-surviving part of the next population: ``(n_children, G)`` float32.

    Each child comes from an operation drawn by weight; its first operator gets ``arity``
    parents drawn by :func:`roulette` from the whole current population. ``n_children``
    defaults to ``population - elites``; the loop passes ``population - len(survivors(...))``.
    If ``lineage`` is a list, one ``(operator names, best parent fitness)`` pair per child is
    appended to it.

    Raises
    ------
    ValueError
        If ``params`` has no operation.
    """
    if not params.operations:
        raise ValueError("the classical breeder needs at least one operation")
    rng = state.rng()
    if n_children is None:
        n_children = params.population - params.elites
    weights = np.array([op.weight for op in params.operations], dtype=np.float64)
    weights /= weights.sum()
    children: list[np.ndarray] = []
    while len(children) < n_children:
        op = params.operations[rng.choice(len(params.operations), p=weights)]
        first = OPERATORS.get(op.operators[0])
        idx = roulette(state.fitness, first.arity, rng)
        parents = [_parent(state, i) for i in idx]
        brood = list(first.func(parents, problem, rng))
        for name in op.operators[1:]:
            later = OPERATORS.get(name)
            brood = [out for g in brood for out in later.func([Parent(g)], problem, rng)]
        children.extend(np.asarray(g, dtype=GENOME_DTYPE) for g in brood)
        if lineage is not None:
            best_parent = max(p.fitness for p in parents)
            lineage.extend((op.operators, best_parent) for _ in brood)
    state.keep(rng)
    if lineage is not None:
        del lineage[n_children:]
    return np.stack(children[:n_children])


def _parent(state: IslandState, i: int) -> Parent:
    return Parent(
        genome=state.genomes[i],
        fitness=float(state.fitness[i]),
        components=state.components[i],
        summary=None if state.summaries is None else state.summaries[i],
    )


@dataclass
class Brood:
    """The evaluated children of one generation and what the operators did.

    Parameters
    ----------
    genomes : numpy.ndarray
        ``(K, G)`` children (float32 path genomes; the mTSP's int64 chromosomes).
    evaluations : Evaluations
        Their evaluation (components rows and, where the stage needs them, summaries).
    operator_stats : dict
        ``{operator name: [applications, improved]}``: how many children an operator made
        or changed, and how many of those beat their parent (the better parent of a
        crossover) under the island's weights after (re-)simulation — the ``operators``
        table of SPEC §9 (:func:`tally`).
    """

    genomes: np.ndarray
    evaluations: Evaluations
    operator_stats: dict[str, list[int]] = field(default_factory=dict)


def tally(stats: dict[str, list[int]], names: Sequence[str], improved: bool) -> None:
    """Count one child in ``stats`` for each of its operators ``names`` (:class:`Brood`)."""
    for name in names:
        s = stats.setdefault(name, [0, 0])
        s[0] += 1
        s[1] += int(improved)


#: A path stage's breeding step: ``breeder(state, params, problem, model, n_children,
#: evaluate)`` returns the evaluated children as a :class:`Brood`. :func:`classical_breeder`
#: breeds with :func:`breed` and evaluates once; the final stage's breeder re-simulates between
#: successive applications of its proposed operators (§5.5.7).
Breeder = Callable[..., Brood]


def classical_breeder(state: IslandState, params: GaParams, problem: object, model: FitnessModel,
                      n_children: int,
                      evaluate: Callable[[np.ndarray], Evaluations]) -> Brood:
    """Breed ``n_children`` with :func:`breed`, evaluate them once, count operator use."""
    lineage: list = []
    children = breed(state, params, problem, n_children, lineage)
    ev = evaluate(children)
    fitness = np.asarray(model.score(ev.components, state.weights), dtype=np.float64)
    stats: dict[str, list[int]] = {}
    for (names, parent_fitness), f in zip(lineage, fitness, strict=True):
        tally(stats, names, f > parent_fitness)
    return Brood(children, ev, stats)


# --------------------------------------------------------------------------- the one loop


class Strategy(Protocol):
    """What one GA supplies to the one generational loop (:func:`evolve`).

    The loop owns the order of a generation and what every GA shares: survivors and brood
    joined into the next population, the evaluation count, the SameResult counter and the
    stopping rules, ranking again after adaptation, one record per generation. The strategy
    owns its genome, operators and scoring:

    - mTSP (:class:`planning.assignment.mtsp.MtspStrategy`, §5.3.7): int64 chromosomes;
      every parent survives (mu + lambda); Deb's binary tournament, chains of the four
      operators and the memetic local search breed; Deb's rules rank, and the best distinct
      ``mu`` stay; no adaptation;
    - seed path (:class:`planning.ga.island.IslandGA` with :func:`classical_breeder`, §5.4):
      float32 genomes; the elites and the reference best survive; roulette, crossover then
      mutation breed; fitness under the island's weights ranks, and the weights adapt;
    - final path (:class:`~planning.ga.island.IslandGA` with
      :func:`planning.paths.final.breeder.final_breeder`, §5.5.7): as the seed path, but a
      random parent and operation per child, proposed operators re-simulated between uses,
      and feasible paths ranked first.
    """

    max_generations: int
    same_result_limit: int

    def initial(self, state: IslandState) -> Brood:
        """Generation 0, evaluated (a path island: its population as it stands)."""

    def survivors(self, state: IslandState) -> np.ndarray:
        """Indices of the current population that go into the next one unchanged."""

    def brood_size(self, kept: int) -> int:
        """Children to breed when ``kept`` individuals survive."""

    def breed(self, state: IslandState, n_children: int) -> Brood:
        """Select parents, apply operators and evaluate ``n_children`` children."""

    def rank(self, state: IslandState) -> None:
        """Score the population (survivors then brood) and sort it best first, cut to size."""

    def improved(self, state: IslandState) -> bool:
        """Whether the best beats the SameResult reference (which then moves to it)."""

    def restart(self, state: IslandState) -> None:
        """Restart the SameResult reference from the present best (its counter untouched)."""

    def adapt(self, state: IslandState) -> bool:
        """Adapt the ranking after a generation; whether the population needs re-ranking."""

    def record(self, state: IslandState, brood: Brood | None) -> dict:
        """The generation's row (``brood``: its children; ``None`` for generation 0)."""


_NONE = np.zeros(0, dtype=np.int64)


def _replace(state: IslandState, strategy: Strategy, keep: np.ndarray, brood: Brood,
             generation: int) -> None:
    """The next population: the survivors ``keep``, then the brood, ranked by the strategy."""
    ev = brood.evaluations
    children = np.asarray(brood.genomes, dtype=state.genomes.dtype)
    comps = np.asarray(ev.components, dtype=np.float64)
    if len(keep):
        state.genomes = np.concatenate([state.genomes[keep], children])
        comps = np.concatenate([state.components[keep], comps])
        if state.summaries is not None and ev.summaries is not None:
            state.summaries = [state.summaries[i] for i in keep] + list(ev.summaries)
        else:
            state.summaries = None
    else:
        state.genomes = children
        state.summaries = ev.summaries
    state.components = comps
    state.evaluations += len(children)
    state.generation = generation
    strategy.rank(state)


def initialize(state: IslandState, strategy: Strategy) -> dict:
    """Evaluate generation 0; SameResult starts from its best. Returns its record."""
    _replace(state, strategy, _NONE, strategy.initial(state), 0)
    strategy.restart(state)
    state.same_result = 0
    return strategy.record(state, None)


def generation(state: IslandState, strategy: Strategy) -> dict:
    """One generation (§5.5.7 lines 11-49): survivors, brood, next population, SameResult.

    Elitism: the strategy's survivors go into the next population unchanged. The SameResult
    counter is reset when the best beats the reference (:meth:`Strategy.improved`) and counts
    up otherwise. When the strategy adapts its ranking (a path island's weights, SPEC §5), the
    population is ranked again and the SameResult reference restarts from its new best.
    Returns the generation's record.
    """
    keep = strategy.survivors(state)
    brood = strategy.breed(state, strategy.brood_size(len(keep)))
    return next_generation(state, strategy, keep, brood)


def next_generation(state: IslandState, strategy: Strategy, keep: np.ndarray,
                    brood: Brood) -> dict:
    """The second half of :func:`generation`, from the survivors ``keep`` and an evaluated brood."""
    _replace(state, strategy, keep, brood, state.generation + 1)
    state.same_result = 0 if strategy.improved(state) else state.same_result + 1
    if strategy.adapt(state):
        strategy.rank(state)
        strategy.restart(state)
    return strategy.record(state, brood)


def evolve(state: IslandState, strategy: Strategy, n: int, *, until_same_result: bool = False,
           deadline: float | None = None,
           on_record: Callable[[dict], None] | None = None) -> list[dict]:
    """Run up to ``n`` generations (evaluating generation 0 first if needed): the one loop.

    Stops early at ``strategy.max_generations``; with ``until_same_result`` also at the
    SameResult limit (the mTSP; a path island leaves that rule to the driver, which applies
    it per UAV at epoch boundaries), and before a generation that would end after
    ``deadline`` (a :func:`time.perf_counter` time; the last generation's duration is the
    estimate). ``on_record(record)`` is called after each generation. Returns the records.
    """
    records = []

    def keep(rec):
        records.append(rec)
        if on_record is not None:
            on_record(rec)

    if state.generation < 0:
        keep(initialize(state, strategy))
    last = 0.0  # duration of the last generation: do not start one that would overrun
    for _ in range(n):
        if (stopped(state, strategy) if until_same_result
                else state.generation >= strategy.max_generations):
            break
        started = time.perf_counter()
        if deadline is not None and started + last >= deadline:
            break
        keep(generation(state, strategy))
        last = time.perf_counter() - started
    return records


def reevaluate(state: IslandState, strategy: Strategy) -> None:
    """Evaluate the population again: the objective changed under it (a new team map).

    The population is ranked again and SameResult's reference restarts from the new best (its
    counter is kept: a new team map is not an improvement of the path).
    """
    _replace(state, strategy, _NONE, strategy.initial(state), state.generation)
    strategy.restart(state)


# --------------------------------------------------------------------------- records


def generation_record(state: IslandState, model: FitnessModel) -> dict:
    """Statistics of the current generation: one ``generations`` row without stage/uav/wall."""
    f = state.fitness
    finite = f[np.isfinite(f)]
    feasible, fitness_ref = model.reference(state.components)
    r = reference_best(feasible, fitness_ref)
    rec = {
        "island": state.island,
        "generation": state.generation,
        "best_fitness": float(f[0]),
        "mean_fitness": float(finite.mean()) if len(finite) else -math.inf,
        "std_fitness": float(finite.std()) if len(finite) else math.nan,
        "worst_fitness": float(f[-1]),
        "components": state.components[0].copy(),
        "best_fitness_ref": float(fitness_ref[r]),
        "best_feasible": bool(feasible[r]),
        "ref_components": state.components[r].copy(),
        "ref_genome": state.genomes[r].copy(),
        "weights": dict(model.weight_values(state.weights)),
        "evaluations": state.evaluations,
        "immigrants": state.immigrants,
        **model.counts(state.components),
    }
    state.immigrants = 0
    return rec


def elite_rows(state: IslandState, n: int) -> list[dict]:
    """Return the best ``n`` individuals as ``elites`` rows without stage/uav."""
    return [
        {
            "island": state.island,
            "generation": state.generation,
            "rank": r,
            "fitness": float(state.fitness[r]),
            "components": state.components[r].copy(),
            "genome": state.genomes[r].copy(),
        }
        for r in range(min(n, len(state.genomes)))
    ]
