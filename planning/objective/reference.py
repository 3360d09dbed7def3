"""The reference rule: one order of "best" across islands and generations (SPEC §5).

Fitness values are comparable only under the same weights, and every island adapts its
weights on its own. Whatever picks or reports the best — the best path of a UAV, the progress
lines, the ``generations`` table's ``best_fitness_ref``, the summary — ranks paths by this
rule instead:

1. *feasible* first: the path meets every tolerance of a good plan (SPEC §7) — no crash,
   0 s inside FRs and 0 s outside the region of interest, the end within 200 ft horizontally
   and 100 ft in altitude of the final point (SPEC §5's list), and also every assigned DR
   visited and no clearance violation (AGL never below the minimum), the two tolerances of
   SPEC §7 that §5 does not repeat (``docs/decisions.md``);
2. then by the *reference fitness*: the fitness under the scenario's base weights (the
   initial ``planner.weights``), recomputed from the components.

Ties keep the lower index (the earlier island, the better-ranked individual), so the rule is
deterministic.
"""

from __future__ import annotations

import numpy as np

from planning.objective.rows import ROW, ROW_COLUMNS, score_rows
from planning.objective.task import Tolerances

__all__ = ["feasible_rows", "reference_best", "reference_order", "reference_scores"]


def feasible_rows(rows: np.ndarray, tolerances: Tolerances,
                  min_agl_ft: float = 0.0) -> np.ndarray:
    """``(K,)`` bool: which components rows ``(K, C)`` are feasible (module docstring).

    ``min_agl_ft`` is the scenario's minimum AGL; the rows' visited flags are the assigned
    DRs'.
    """
    c = np.atleast_2d(np.asarray(rows, dtype=np.float64))
    visited = c[:, len(ROW_COLUMNS):]
    return ((c[:, ROW["crashed"]] < 0.5) & (c[:, ROW["forbidden_s"]] <= 0.0)
            & (c[:, ROW["outside_roi_s"]] <= 0.0)
            & tolerances.final_ok(c[:, ROW["final_horizontal_ft"]],
                                  c[:, ROW["final_alt_error_ft"]])
            & np.all(visited > 0.5, axis=1) & (c[:, ROW["min_agl_ft"]] >= min_agl_ft))


def reference_scores(rows: np.ndarray, base_weights, tolerances: Tolerances,
                     min_agl_ft: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(feasible, fitness_ref)`` of every row: the two keys of the rule, ``(K,)`` each."""
    c = np.atleast_2d(np.asarray(rows, dtype=np.float64))
    return feasible_rows(c, tolerances, min_agl_ft), score_rows(c, base_weights)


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
