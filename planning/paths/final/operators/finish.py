"""PTFP, pull to the final point (SPEC §7): re-aim the end of the path, time the arrival.

The mission time is fixed, so the path must *be* at the final point when the commands end,
not merely pass it. PTFP keeps the parent up to some second ``t0`` and replaces the rest by a
stretch to the final point (around FRs) whose airspeed makes the predicted arrival fall on the
last second. ``t0`` is the latest second — never before the parent leaves its last assigned DR
— from which the final point can be reached in the time left without exceeding 92 % of the top
airspeed. If even the lowest airspeed would arrive early, the stretch flies a dogleg: a turn
point off the straight line, on the side that stays inside the ROI and clear of FRs, placed so
the stretch is as long as the time left at cruise speed. A final point on the ROI's edge (the
paper's corner) is approached at a point slightly inside it, so an arrival a second early does
not leave the ROI. Altitude is CALT's (``focus="final"``).
"""

from __future__ import annotations

import math

import numpy as np

from planning.paths.final.chromosome import repair
from planning.paths.final.operators.common import bearing, last_visit_exit, unchanged
from planning.paths.final.problem import FinalProblem
from planning.paths.final.splice import splice
from planning.paths.final.summary import FlightSummary

__all__ = ["aim_point", "ptfp"]

_SPEED_MARGIN = 0.92  # plan the arrival at no more than this fraction of the top airspeed
_SCAN_STEP_S = 5


def aim_point(problem: FinalProblem) -> np.ndarray:
    """Where the path should end: the final point, moved inside the ROI if on its edge.

    The move is 40 % of the horizontal tolerance, toward the inside of the ROI shrunk by the
    detour margin.
    """
    final = np.asarray(problem.layout.final[:2], dtype=np.float64)
    det = problem.detours
    if det.inside_box(final):
        return final
    inward = det.clamp(final) - final
    norm = float(np.hypot(*inward))
    step = 0.4 * problem.task.tolerances.final_horizontal_ft
    return final + inward / norm * min(step, norm) if norm > 0 else final


def _required_speed(summary: FlightSummary, problem: FinalProblem, t: int, aim) -> float:
    """Airspeed a straight approach from second ``t`` needs (turn included) to end on time."""
    n = problem.layout.n_steps
    p = summary.position(t)
    turn = abs(math.remainder(bearing(p, aim) - float(summary.course[t]), 2 * math.pi))
    length = float(np.hypot(*(aim - p))) + problem.turn_radius_ft() * turn
    return length / max(1, n - t)


def _dogleg(problem: FinalProblem, a, b, length_ft: float) -> np.ndarray | None:
    """A turn point making ``a -> d -> b`` about ``length_ft`` long, clear of FRs, or ``None``."""
    chord = np.asarray(b, dtype=np.float64) - a
    c = float(np.hypot(*chord))
    if length_ft <= c or c == 0:
        return None
    h = math.sqrt(max(0.0, (0.5 * length_ft) ** 2 - (0.5 * c) ** 2))
    mid = a + 0.5 * chord
    normal = np.array([chord[1], -chord[0]]) / c
    det = problem.detours
    for side in (1.0, -1.0):
        for shrink in (1.0, 0.75, 0.5):
            d = mid + side * shrink * h * normal
            if det.inside_box(d) and not det.blocked(d) and det.segment_free(a, d) and (
                    det.segment_free(d, b)):
                return d
    return None


def ptfp(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
         rng: np.random.Generator) -> np.ndarray:
    """Re-aim the last part of the path at the final point, arriving at the end (docstring)."""
    layout = problem.layout
    n = layout.n_steps
    if summary.crashed or len(summary) < n + 1:
        return unchanged(genome)
    aim = aim_point(problem)
    lo, hi = layout.airspeed_fps
    first = min(max(1, last_visit_exit(summary, problem) + 1), n - 2)
    t0 = first
    for t in range(n - 10, first - 1, -_SCAN_STEP_S):
        if _required_speed(summary, problem, t, aim) <= _SPEED_MARGIN * hi:
            t0 = t
            break
    path = problem.detours.path(summary.position(t0), aim)
    via = path[1:] if path is not None else aim[None]
    cruise = problem.cruise_fps
    need = _required_speed(summary, problem, t0, aim)
    if need < lo:  # too much time even at the lowest airspeed: lengthen by a dogleg
        start = path[-2] if path is not None and len(path) > 2 else summary.position(t0)
        spent = float(np.hypot(*np.diff(np.vstack([summary.position(t0), via[:-1]]), axis=0).T
                               ).sum()) if len(via) > 1 else 0.0
        d = _dogleg(problem, start, aim, cruise * (n - t0) - spent)
        if d is not None:
            via = np.vstack([via[:-1], d, aim])
    cut = splice(genome, summary, problem, t0, via, arrive_s=n)
    if cut is None:
        return unchanged(genome)
    g = cut.genome
    if cut.t1 < n:  # arrived early: hold the arrival course to the end
        h = layout.heading(g)
        h[cut.t1:] = h[cut.t1 - 1]
    return repair(g, layout, summary, problem.terrain)
