"""A path GA's island on the one loop: the seed and final stages' strategy, and migration.

:class:`IslandGA` is what the seed-path stage (§5.4) and the final stage (§5.5.7) give the
one generational loop of :mod:`planning.ga.engine` (:func:`~planning.ga.engine.evolve`): float32
genomes, the elites and the reference best as survivors (:func:`~planning.ga.engine.survivors`),
the stage's breeder (the classical one of roulette and operations, or the final stage's
:func:`planning.paths.final.breeder.final_breeder`), fitness under the island's weights ranked
by :func:`~planning.ga.engine.rank_order`, SameResult on the best's fitness, and adaptive
weights (SPEC §5). :func:`evaluate_initial`, :func:`advance` and :func:`run_generations` run
one island serially; :class:`Migrants`, :func:`emigrants` and :func:`immigrate` move the best
individuals between islands (SPEC §8).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from planning.ga.engine import (
    Breeder,
    Brood,
    Evaluations,
    FitnessModel,
    GaParams,
    IslandState,
    classical_breeder,
    evolve,
    feasible_rows,
    generation_record,
    initialize,
    next_generation,
    rank_order,
    same_result,
    survivors,
)

__all__ = [
    "IslandGA",
    "Migrants",
    "advance",
    "emigrants",
    "evaluate_initial",
    "immigrate",
    "run_generations",
]


@dataclass(frozen=True, eq=False)
class IslandGA:
    """The path GAs' :class:`~planning.ga.engine.Strategy` (seed §5.4, final §5.5.7) on an island.

    Parameters
    ----------
    params : GaParams
        The stage's parameters (``None`` is enough for generation 0 alone).
    model : FitnessModel
        Scores components under the island's weights, adapts them, ranks by the reference rule.
    problem : object
        The operators' ``problem`` (the seed stage's layout, the final stage's problem).
    evaluate : callable
        ``evaluate(genomes (K, G)) -> Evaluations``.
    adapt_every : int, optional
        Weight adaptation period in generations (``None`` = never).
    breeder : Breeder
        How children are bred and evaluated (:func:`classical_breeder`, or the final
        stage's :func:`planning.paths.final.breeder.final_breeder`).
    """

    params: GaParams | None
    model: FitnessModel
    problem: object = None
    evaluate: Callable[[np.ndarray], Evaluations] | None = None
    adapt_every: int | None = None
    breeder: Breeder = classical_breeder

    @property
    def max_generations(self) -> int:
        """The stage's hard stop."""
        return self.params.max_generations

    @property
    def same_result_limit(self) -> int:
        """The stage's SameResult limit."""
        return self.params.same_result_limit

    def initial(self, state: IslandState) -> Brood:
        """The island's population as it stands, evaluated."""
        return Brood(state.genomes, self.evaluate(state.genomes))

    def survivors(self, state: IslandState) -> np.ndarray:
        """The best ``elites`` and the reference best (:func:`survivors`)."""
        return survivors(state, self.params, self.model)

    def brood_size(self, kept: int) -> int:
        """The rest of the population."""
        return self.params.population - kept

    def breed(self, state: IslandState, n_children: int) -> Brood:
        """The stage's breeder."""
        return self.breeder(state, self.params, self.problem, self.model, n_children,
                            self.evaluate)

    def rank(self, state: IslandState) -> None:
        """Fitness under the island's weights; sorted by :func:`rank_order`."""
        state.fitness = np.asarray(self.model.score(state.components, state.weights),
                                   dtype=np.float64)
        order = rank_order(self.model, state.components, state.fitness)
        state.genomes = state.genomes[order]
        state.components = state.components[order]
        state.fitness = state.fitness[order]
        if state.summaries is not None:
            state.summaries = [state.summaries[i] for i in order]

    def improved(self, state: IslandState) -> bool:
        """:func:`same_result` on the best's fitness.

        Under feasible-first ranking the first feasible best is an improvement, and the
        fitness reference restarts from it.
        """
        feasible = _top_feasible(state, self.model)
        if feasible and not state.best_feasible:
            state.best_fitness, counter = float(state.fitness[0]), 0
        else:  # counted from 0: 0 again on an improvement
            state.best_fitness, counter = same_result(state.best_fitness,
                                                      float(state.fitness[0]), 0)
        state.best_feasible = feasible
        return counter == 0

    def restart(self, state: IslandState) -> None:
        """The reference is the present best's fitness (and feasibility)."""
        state.best_fitness = float(state.fitness[0])
        state.best_feasible = _top_feasible(state, self.model)

    def adapt(self, state: IslandState) -> bool:
        """Every ``adapt_every`` generations the weights adapt to the best (SPEC §5)."""
        if not (self.adapt_every and state.generation % self.adapt_every == 0):
            return False
        new_weights = self.model.adapt(state.weights, state.components[0], state.generation)
        if new_weights != state.weights:
            state.weights = new_weights
            return True
        return False

    def record(self, state: IslandState, brood: Brood | None) -> dict:
        """:func:`generation_record`, with the brood's ``operators`` statistics."""
        rec = generation_record(state, self.model)
        if brood is not None:
            rec["operators"] = brood.operator_stats
        return rec


def _top_feasible(state: IslandState, model: FitnessModel) -> bool:
    """Whether the island's best is feasible (always ``False`` unless feasible first)."""
    return bool(feasible_rows(model, state.components[:1])[0])


def evaluate_initial(state: IslandState, model: FitnessModel,
                     evaluate: Callable[[np.ndarray], Evaluations]) -> dict:
    """Evaluate a path island's initial population (generation 0) and return its record."""
    return initialize(state, IslandGA(None, model, evaluate=evaluate))


def advance(state: IslandState, params: GaParams, model: FitnessModel, children: np.ndarray,
            ev: Evaluations, adapt_every: int | None = None) -> dict:
    """One generation of a path island whose children are bred and evaluated already.

    The survivors (:func:`~planning.ga.engine.survivors`) and ``children`` form the next
    population, as in :func:`~planning.ga.engine.generation`; returns its record.
    """
    strategy = IslandGA(params, model, adapt_every=adapt_every)
    keep = strategy.survivors(state)
    return next_generation(state, strategy, keep, Brood(np.asarray(children), ev))


def run_generations(state: IslandState, params: GaParams, model: FitnessModel, problem: object,
                    evaluate: Callable[[np.ndarray], Evaluations], n: int,
                    adapt_every: int | None = None,
                    breeder: Breeder = classical_breeder) -> list[dict]:
    """Run a path island for up to ``n`` generations of :func:`~planning.ga.engine.evolve`.

    Stops early at ``params.max_generations``; the SameResult rule is left to the caller (the
    island driver applies it per UAV at epoch boundaries).
    """
    return evolve(state, IslandGA(params, model, problem, evaluate, adapt_every, breeder), n)


# --------------------------------------------------------------------------- migration


@dataclass
class Migrants:
    """Best individuals sent from one island to a neighbour (SPEC §8)."""

    source: int
    genomes: np.ndarray
    components: np.ndarray
    summaries: list | None = None

    def __len__(self) -> int:
        return len(self.genomes)


def emigrants(state: IslandState, k: int) -> Migrants:
    """Return copies of the best ``k`` individuals of ``state``."""
    k = min(k, len(state.genomes))
    return Migrants(
        source=state.island,
        genomes=state.genomes[:k].copy(),
        components=state.components[:k].copy(),
        summaries=None if state.summaries is None else list(state.summaries[:k]),
    )


def immigrate(state: IslandState, model: FitnessModel, arrivals: Sequence[Migrants]) -> int:
    """Replace the worst individuals of ``state`` by ``arrivals``; return how many came in.

    Arrivals are re-scored under the receiver's own weights. With several senders (fully
    connected topology) they are taken in the order given and replace the worst, second worst,
    ... individuals; never more than ``population - 1``, so the receiver keeps its best.
    """
    genomes = [g for m in arrivals for g in m.genomes]
    if not genomes:
        return 0
    comps = [c for m in arrivals for c in m.components]
    has_summaries = state.summaries is not None and all(m.summaries is not None for m in arrivals)
    sums = [s for m in arrivals for s in m.summaries] if has_summaries else None
    n = min(len(genomes), len(state.genomes) - 1)
    p = len(state.genomes)
    slots = np.arange(p - 1, p - 1 - n, -1)  # worst first (population is sorted best first)
    for j, slot in enumerate(slots):
        state.genomes[slot] = genomes[j]
        state.components[slot] = comps[j]
        if sums is not None:
            state.summaries[slot] = sums[j]
    if sums is None:
        state.summaries = None
    IslandGA(None, model).rank(state)
    # the SameResult reference is not reset: an immigrant better than the island's best is an
    # improvement the next generation's comparison will count.
    state.immigrants += n
    return n
