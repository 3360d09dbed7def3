"""RIDR, roam in a DR (SPEC §7): sweep its cells with a lawn-mower pattern.

Called when the path enters a DR. RIDR takes the time the parent spends over one assigned DR
(from its first entry to its last exit — the seed path's loiter laps included) and replaces
that stretch by parallel lanes along the DR's long axis, flown back and forth, rejoining the
parent where it left the DR, at the same time. The lane spacing is what the time allows: the
DR's area over the length the aircraft can fly in that time (less a turn allowance), kept
between the width of the footprint's inner square (the best resolution, §3.1) and its outer
square (full coverage) at the stretch's mean AGL, and never below 90 % of the aircraft's turn
diameter (a U-turn it can fly). When even the outer width does not fit, the lanes cover only
the cells the parent's own footprints missed. Further passes between the first pass's lanes
follow while there is time; the pattern is cut where the aircraft (the kinematic model, at
cruise speed) must leave it to reach the rejoin point in time, and lanes that would bring the
path into an FR are dropped. The sweep is kept when it rejoins the parent within 6 s of the
parent's own exit second (its lanes are discrete; the airspeed absorbs most of the rest).
"""

from __future__ import annotations

import itertools

import numpy as np

from planning.objective.information import collect_information
from planning.paths.final.chromosome import repair
from planning.paths.final.kinematics import steer
from planning.paths.final.operators.common import unchanged
from planning.paths.final.problem import FinalProblem, principal_frame
from planning.paths.final.splice import splice
from planning.paths.final.summary import KIND_DR, FlightSummary

__all__ = ["lanes", "ridr"]

_MIN_STAY_S = 20  # a shorter stay leaves no room for a sweep
_TURN_ALLOWANCE = 0.95  # share of the stretch's time the planned lanes may take
_MIN_SPACING_TURNS = 0.9  # lanes at least this many turn diameters apart
_PHASES = (0.5, 0.25, 0.75)  # offsets of the later passes, in lane spacings
_LATE_S = 6  # a sweep may rejoin the parent this many seconds early or late


def lanes(cells: np.ndarray, spacing_ft: float, start, phase: float = 0.0,
          frame=None) -> np.ndarray:
    """Lane end points over ``cells`` ``(C, 2)``: ``(2 L, 2)``, flown in order.

    Lanes run along the cells' long axis, ``spacing_ft`` apart across it; each spans the
    cells within half a spacing of its centre line; they alternate direction, beginning at the
    end nearest ``start``. ``phase`` shifts the lanes across by that fraction of the spacing
    (a second pass at ``phase=0.5`` flies between the first pass's lanes). ``frame`` is the
    cells' principal frame if known (:func:`~planning.paths.final.problem.principal_frame`).
    """
    centre, rot = principal_frame(cells) if frame is None else frame
    local = (cells - centre) @ rot.T  # (along, across)
    lo, hi = local[:, 1].min(), local[:, 1].max()
    count = max(1, int(np.ceil((hi - lo) / spacing_ft)))
    offsets = np.minimum(hi, lo + (np.arange(count) + 0.5 + phase) * (hi - lo) / count)
    ends = []
    for y in offsets:
        band = local[np.abs(local[:, 1] - y) <= 0.5 * spacing_ft + 1e-9]
        if len(band):
            ends.append(((band[:, 0].min(), y), (band[:, 0].max(), y)))
    if not ends:
        return np.zeros((0, 2))
    s = (np.asarray(start, dtype=np.float64) - centre) @ rot.T
    if abs(s[1] - ends[-1][0][1]) < abs(s[1] - ends[0][0][1]):
        ends = ends[::-1]
    forward = abs(s[0] - ends[0][0][0]) <= abs(s[0] - ends[0][1][0])
    pts = []
    for a, b in ends:
        pts.extend([a, b] if forward else [b, a])
        forward = not forward
    return np.asarray(pts) @ rot + centre


def _uncovered(summary: FlightSummary, problem: FinalProblem, k: int, t0: int,
               t1: int) -> np.ndarray:
    """Which cells of DR ``k`` none of the parent's footprints over ``[t0, t1]`` reached.

    The objective's footprint kernel (:func:`planning.objective.information.
    collect_information`) on the per-second samples: a cell is reached when its centre lies
    in a footprint's outer square. Its cost grows with the footprints, not the DR's cells.
    """
    sl = slice(t0, t1 + 1)
    cov, _counts = collect_information(problem.arrays, summary.east[sl], summary.north[sl],
                                       np.maximum(summary.agl[sl], 0.0), summary.course[sl])
    return cov[problem.dr_cell_ids[k]] <= 0.0


def ridr(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
         rng: np.random.Generator, target: int | None = None) -> np.ndarray:
    """Sweep one assigned DR the path enters with lanes (module docstring).

    ``target`` picks the DR (its position in the order); by default one of the DRs the path
    stays over long enough for a sweep and has not collected in full, the more area left the
    more likely.
    """
    arr = problem.arrays
    order = problem.task.dr_order
    over = []
    for j, k in enumerate(order):
        seg = summary.segments_of(KIND_DR, k)
        if (len(seg) and summary.dr_collected[k] < 0.97 and (target is None or j == target)
                and seg[:, 3].max() - seg[:, 2].min() >= _MIN_STAY_S):
            over.append(int(k))
    if not over or summary.crashed:
        return unchanged(genome)
    w = (1.0 - summary.dr_collected[over].astype(np.float64)) * arr.dr_areas_ft2[over]
    k = over[int(rng.choice(len(over), p=w / w.sum()))] if w.sum() > 0 else over[0]
    seg = summary.segments_of(KIND_DR, k)
    t0, t1 = int(seg[:, 2].min()), int(seg[:, 3].max())
    cells = problem.dr_cells[k]
    agl = max(float(np.mean(summary.agl[t0:t1 + 1])), arr.min_agl_ft)
    speed = float(np.mean(summary.airspeed[t0:t1 + 1]))
    budget = _TURN_ALLOWANCE * speed * (t1 - t0)
    inner, outer = 2 * agl * arr.tan_half[0], 2 * agl * arr.tan_half[2]
    radius = problem.turn_radius_ft(speed)
    spacing = float(np.clip(1.1 * arr.dr_areas_ft2[k] / max(budget, 1.0), inner, outer))
    spacing = max(spacing, _MIN_SPACING_TURNS * 2 * radius)  # U-turns the aircraft can fly
    frame = problem.dr_frames[k]
    if arr.dr_areas_ft2[k] / outer > budget:  # cannot cover it all: sweep what was missed
        missed = _uncovered(summary, problem, k, max(0, t0 - 10), min(len(summary) - 1, t1 + 10))
        if missed.sum() < 3:
            return unchanged(genome)
        cells = cells[missed]
        frame = principal_frame(cells)
    start = summary.position(t0)
    via = lanes(cells, spacing, start, frame=frame)
    for phase in _PHASES:  # more passes between the lanes, while there is time for them
        if len(_fitting(problem, summary, t0, t1, via)) < len(via):
            break
        via = np.vstack([via, lanes(cells, spacing, via[-1], phase=phase, frame=frame)])
    via = _fitting(problem, summary, t0, t1, via)
    det = problem.detours
    while len(via) >= 2 and not (det.free(start, via[:1])[0] and all(
            det.segment_free(a, b) for a, b in itertools.pairwise(via))):
        via = via[:-2]  # a lane that would bring the path into an FR
    if len(via) < 2:
        return unchanged(genome)
    cut = splice(genome, summary, problem, t0, via, rejoin=t1, rejoin_limit=t1 + 60)
    if cut is None or abs(cut.late_s) > _LATE_S:
        return unchanged(genome)
    return repair(cut.genome, problem.layout, summary, problem.terrain)


def _fitting(problem: FinalProblem, summary: FlightSummary, t0: int, t1: int,
             via: np.ndarray) -> np.ndarray:
    """The part of the lane pattern ``via`` that fits in ``[t0, t1]``.

    One pursuit of the whole pattern at cruise speed (:func:`steer`) tells how far along it
    the aircraft gets in time to still fly from there to the rejoin point; the pattern is cut
    there (mid-lane if need be), so what is left to time is a few seconds that the splice's
    airspeed absorbs.
    """
    cruise = problem.cruise_fps
    end = summary.position(t1)
    poly = np.vstack([summary.position(t0), via])
    st = steer(problem.turn, problem.state_at(summary, t0), poly, cruise, 3 * (t1 - t0),
               wind_fps=problem.wind_fps)
    cum = st.vertex_s
    budget = _TURN_ALLOWANCE * (t1 - t0)
    for t in range(len(st.progress) - 1, -1, -1):
        s = st.progress[t]
        k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(poly) - 2))
        u = (s - cum[k]) / max(cum[k + 1] - cum[k], 1e-9)
        point = poly[k] + u * (poly[k + 1] - poly[k])
        if t + float(np.hypot(*(end - point))) / cruise <= budget:
            return np.vstack([via[:k], point]) if k < len(via) else via
    return via[:0]
