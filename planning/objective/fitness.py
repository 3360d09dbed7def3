"""The objective as the GA engine sees it: score rows, adapt weights, rank by reference.

:class:`ObjectiveFitness` implements :class:`planning.ga.engine.FitnessModel` for the
objective of SPEC §5 on components rows (:mod:`planning.objective.rows`): the fitness under an
island's current weights, the adaptation of those weights (:func:`adapt_weights`), and the
reference rule (:mod:`planning.objective.reference`) under the scenario's base weights.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.objective.reference import reference_scores
from planning.objective.rows import crash_counts, row_outcome, score_rows
from planning.objective.task import UavTask
from planning.objective.weights import WEIGHT_NAMES, Weights, adapt_weights, adaptation_due

__all__ = ["ObjectiveFitness"]


@dataclass(frozen=True, eq=False)
class ObjectiveFitness:
    """The objective's fitness model for one UAV.

    Parameters
    ----------
    uav_task : UavTask
        Assigned DRs, tolerances and energy budget (weight adaptation, reference rule).
    settings : planning.world.scenario.WeightSettings
        ``adapt_every`` and ``adapt_factor``.
    n_dr : int
        Number of DRs of the scenario.
    base_weights : Weights
        The scenario's initial weights: the reference rule scores every path under them.
    feasible_first : bool
        Rank an island's population feasible first (the reference rule's first key), then by
        fitness (:func:`planning.ga.engine.rank_order`): the final stage, whose output must meet
        the tolerances of a good plan. ``False`` (the seed stage): by fitness alone.
    """

    uav_task: UavTask
    settings: object
    n_dr: int
    base_weights: Weights
    feasible_first: bool = False

    def score(self, components: np.ndarray, weights: Weights) -> np.ndarray:
        """Fitness ``(K,)`` of rows ``(K, C)`` under ``weights``."""
        return score_rows(components, weights)

    def adapt(self, weights: Weights, best_components: np.ndarray, generation: int) -> Weights:
        """Adapt ``weights`` to the best individual after ``generation`` (SPEC §5)."""
        if not adaptation_due(generation, self.settings):
            return weights
        best = row_outcome(best_components, self.uav_task.dr_order, self.n_dr)
        return adapt_weights(weights, best, self.settings, self.uav_task)

    def reference(self, components: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(feasible, fitness_ref)`` of rows ``(K, C)`` under the reference rule."""
        return reference_scores(components, self.base_weights, self.uav_task.tolerances,
                                self.uav_task.min_agl_ft)

    def counts(self, components: np.ndarray) -> dict[str, int]:
        """Crashes by reason among rows ``(K, C)`` (:func:`.rows.crash_counts`)."""
        return crash_counts(components)

    def weight_values(self, weights: Weights) -> dict[str, float]:
        """The five adaptable weights by name."""
        return {k: float(getattr(weights, k)) for k in WEIGHT_NAMES}
