"""The reference rule: one order of "best" across islands and generations (SPEC §5).

Fitness values are comparable only under the same weights, and every island adapts its
weights on its own. Whatever picks or reports the best — the best path of a UAV, the progress
lines, the ``generations`` table's ``best_fitness_ref``, the summary — ranks paths by this
rule instead:

1. *feasible* first: no crash, 0 s inside FRs and 0 s outside the region of interest, and the
   end within the task's tolerances (SPEC §7: 200 ft horizontally, 100 ft in altitude);
2. then by the *reference fitness*: the fitness under the scenario's base weights (the
   initial ``planner.weights``), recomputed from the components.

Ties keep the lower index (the earlier island, the better-ranked individual), so the rule is
deterministic.
"""

from __future__ import annotations

import numpy as np

from planning.objective.rows import ROW, score_rows
from planning.objective.task import Tolerances

__all__ = ["feasible_rows", "reference_best", "reference_order", "reference_scores"]


def feasible_rows(rows: np.ndarray, tolerances: Tolerances) -> np.ndarray:
    """``(K,)`` bool: which components rows ``(K, C)`` are feasible (module docstring)."""
    c = np.atleast_2d(np.asarray(rows, dtype=np.float64))
    return ((c[:, ROW["crashed"]] < 0.5) & (c[:, ROW["forbidden_s"]] <= 0.0)
            & (c[:, ROW["outside_roi_s"]] <= 0.0)
            & tolerances.final_ok(c[:, ROW["final_horizontal_ft"]],
                                  c[:, ROW["final_alt_error_ft"]]))


def reference_scores(rows: np.ndarray, base_weights,
                     tolerances: Tolerances) -> tuple[np.ndarray, np.ndarray]:
    """``(feasible, fitness_ref)`` of every row: the two keys of the rule, ``(K,)`` each."""
    c = np.atleast_2d(np.asarray(rows, dtype=np.float64))
    return feasible_rows(c, tolerances), score_rows(c, base_weights)


def reference_order(feasible: np.ndarray, fitness_ref: np.ndarray) -> np.ndarray:
    """Indices best first under the rule: feasible first, then higher ``fitness_ref``.

    Non-finite reference fitness ranks last among its feasibility class; ties keep the lower
    index.
    """
    f = np.asarray(fitness_ref, dtype=np.float64)
    key = np.where(np.isfinite(f), -f, np.inf)
    return np.lexsort((np.arange(len(f)), key, ~np.asarray(feasible, dtype=bool)))


def reference_best(feasible: np.ndarray, fitness_ref: np.ndarray) -> int:
    """Index of the best under the rule (see :func:`reference_order`)."""
    return int(reference_order(feasible, fitness_ref)[0])
