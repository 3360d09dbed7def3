"""Small helpers the final stage's operators share."""

from __future__ import annotations

import math

import numpy as np

from planning.ga.engine import GENOME_DTYPE
from planning.paths.final.problem import FinalProblem
from planning.paths.final.summary import KIND_DR, KIND_FR, KIND_OUT, FlightSummary

__all__ = ["bearing", "incursions", "last_visit_exit", "unchanged", "visit_window"]


def unchanged(genome: np.ndarray) -> np.ndarray:
    """The parent's genome as the operator's (new) result."""
    return np.array(genome, dtype=GENOME_DTYPE)


def bearing(a, b) -> float:
    """Course from ``a`` to ``b``, clockwise from North."""
    return math.atan2(float(b[0] - a[0]), float(b[1] - a[1]))


def incursions(summary: FlightSummary) -> np.ndarray:
    """Segments inside an FR or outside the ROI, ``(s, 4)`` in time order."""
    seg = summary.segments
    return seg[(seg[:, 0] == KIND_FR) | (seg[:, 0] == KIND_OUT)]


def _first_stay(summary: FlightSummary, k: int, after: int = 0) -> np.ndarray | None:
    seg = summary.segments_of(KIND_DR, k)
    seg = seg[seg[:, 3] >= after]
    return seg[0] if len(seg) else None


def visit_window(summary: FlightSummary, problem: FinalProblem, j: int) -> tuple[int, int]:
    """Seconds between the visits of the DRs before and after position ``j`` of the order.

    The part of the path where DR ``order[j]`` should be visited: from the exit of the last
    earlier DR of the order the parent visited (else the start) to the entry of the next later
    one it visited (else the end).
    """
    order = problem.task.dr_order
    lo, hi = 0, len(summary) - 1
    for k in reversed(order[:j]):
        if summary.dr_visited[k]:
            s = _first_stay(summary, int(k))
            if s is not None:
                lo = int(s[3])
            break
    for k in order[j + 1:]:
        if summary.dr_visited[k]:
            s = _first_stay(summary, int(k), lo)
            if s is not None:
                hi = int(s[2])
            break
    return lo, max(lo, hi)


def last_visit_exit(summary: FlightSummary, problem: FinalProblem) -> int:
    """Exit second of the last visit to an assigned DR (0 if none)."""
    order = set(int(k) for k in problem.task.dr_order)
    seg = summary.segments
    ok = (seg[:, 0] == KIND_DR) & np.isin(seg[:, 1], list(order)) if order else seg[:, 0] < 0
    return int(seg[ok, 3].max()) if ok.any() else 0
