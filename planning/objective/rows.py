"""The components row: what an evaluator returns for one path, as one ``float64`` vector.

Evaluators never return fitness (it depends on the island's adapted weights, SPEC §5): they
return one row per path, scored on the island. The row holds the six fitness components
(:data:`~planning.objective.evaluation.COMPONENT_NAMES`, in the formula's order), then what
the reference rule, weight adaptation and the summary read (:data:`ROW_COLUMNS`), then one
*visited* flag per DR assigned to the UAV, in visiting order.

The ``crashed`` column holds why a path is infeasible by a crash: :data:`CRASH_NONE`,
:data:`CRASH_TERRAIN` (below the ground) or :data:`CRASH_DIVERGED` (the simulation failed
numerically: a state out of the envelope or non-finite); any non-zero value is a crash.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planning.objective.evaluation import COMPONENT_NAMES, Components, Evaluation

__all__ = [
    "CRASH_DIVERGED",
    "CRASH_NONE",
    "CRASH_TERRAIN",
    "N_COMPONENTS",
    "ROW",
    "ROW_COLUMNS",
    "RowOutcome",
    "crash_counts",
    "evaluation_row",
    "row_outcome",
    "score_rows",
]

#: Named columns of a components row, before the per-DR visited flags.
ROW_COLUMNS: tuple[str, ...] = (
    *COMPONENT_NAMES,
    "forbidden_s",
    "outside_roi_s",
    "crashed",
    "path_length_ft",
    "final_horizontal_ft",
    "final_alt_error_ft",
    "min_agl_ft",
)
#: Values of the ``crashed`` column: why a path crashed.
CRASH_NONE, CRASH_TERRAIN, CRASH_DIVERGED = 0.0, 1.0, 2.0
#: The fitness components are the first columns.
N_COMPONENTS = len(COMPONENT_NAMES)
#: Column index by name.
ROW = {name: k for k, name in enumerate(ROW_COLUMNS)}


def evaluation_row(ev: Evaluation, dr_order: Sequence[int]) -> np.ndarray:
    """The components row of one evaluation; visited flags for ``dr_order``."""
    c = ev.components
    head = [c.info, c.forces, c.forbidden, c.final_dist_ft, c.energy_ft_lbf, c.clearance,
            ev.forbidden_s, ev.outside_roi_s, _crash_code(ev), ev.path_length_ft,
            ev.final_horizontal_ft, ev.final_alt_error_ft, ev.min_agl_ft]
    visited = [float(bool(ev.dr_visited[k])) for k in dr_order]
    return np.asarray(head + visited, dtype=np.float64)


def _crash_code(ev: Evaluation) -> float:
    if not ev.crashed:
        return CRASH_NONE
    return CRASH_DIVERGED if getattr(ev, "diverged", False) else CRASH_TERRAIN


def crash_counts(rows: np.ndarray) -> dict[str, int]:
    """How many paths of rows ``(K, C)`` hit the terrain, and how many the simulation lost."""
    code = np.asarray(rows, dtype=np.float64)[:, ROW["crashed"]]
    return {"crashed_terrain": int(np.count_nonzero(code == CRASH_TERRAIN)),
            "diverged": int(np.count_nonzero(code == CRASH_DIVERGED))}


def score_rows(rows: np.ndarray, weights) -> np.ndarray:
    """Fitness ``(K,)`` of rows ``(K, C)`` under ``weights`` (``Weights.combine``)."""
    c = np.asarray(rows, dtype=np.float64)
    return np.asarray(weights.combine(*(c[:, k] for k in range(N_COMPONENTS))),
                      dtype=np.float64)


@dataclass(frozen=True)
class RowOutcome:
    """The fields of an :class:`~planning.objective.evaluation.Evaluation` a row carries.

    What :func:`planning.objective.weights.adapt_weights` reads, rebuilt from a row.
    """

    components: Components
    forbidden_s: float
    outside_roi_s: float
    final_horizontal_ft: float
    final_alt_error_ft: float
    dr_visited: np.ndarray


def row_outcome(row: np.ndarray, dr_order: Sequence[int], n_dr: int) -> RowOutcome:
    """Rebuild the adaptation-relevant fields of an evaluation from its row."""
    c = np.asarray(row, dtype=np.float64)
    visited = np.zeros(n_dr, dtype=bool)
    for j, k in enumerate(dr_order):
        visited[k] = c[len(ROW_COLUMNS) + j] > 0.5
    return RowOutcome(
        components=Components(*map(float, c[:N_COMPONENTS])),
        forbidden_s=float(c[ROW["forbidden_s"]]),
        outside_roi_s=float(c[ROW["outside_roi_s"]]),
        final_horizontal_ft=float(c[ROW["final_horizontal_ft"]]),
        final_alt_error_ft=float(c[ROW["final_alt_error_ft"]]),
        dr_visited=visited,
    )
