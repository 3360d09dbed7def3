"""RIDR, roam in a DR (SPEC §7): sweep its cells with a lawn-mower pattern.

Called when the path enters a DR. RIDR takes the time the parent spends over one assigned DR
(from its first entry to its last exit — the seed path's loiter laps included) and replaces
that stretch by parallel lanes along the DR's long axis, flown back and forth, rejoining the
parent where it left the DR, at the same time. The lane spacing is what the time allows: the
DR's area over the length the aircraft can fly in that time (less a turn allowance), kept
between the width of the footprint's inner square (the best resolution, §3.1) and its outer
square (full coverage) at the stretch's mean AGL. When even the outer width does not fit, the
lanes cover only the cells the parent's own footprints missed. The U-turns between lanes are
left to the guidance: the aircraft's turn radius rounds them. Lanes that would bring the path
into an FR are dropped.
"""

from __future__ import annotations

import itertools

import numpy as np

from planning.paths.final.chromosome import repair
from planning.paths.final.operators.common import unchanged
from planning.paths.final.problem import FinalProblem
from planning.paths.final.registry import register
from planning.paths.final.splice import splice
from planning.paths.final.summary import KIND_DR, FlightSummary

__all__ = ["lanes", "ridr"]

_MIN_STAY_S = 20  # a shorter stay leaves no room for a sweep
_TURN_ALLOWANCE = 0.8  # share of the stretch's length available for lanes


def _principal_frame(cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre and rotation (rows: long axis, short axis) of a set of points."""
    centre = cells.mean(axis=0)
    cov = np.cov((cells - centre).T) if len(cells) > 2 else np.eye(2)
    _vals, vecs = np.linalg.eigh(cov)
    return centre, vecs[:, ::-1].T  # long axis first


def lanes(cells: np.ndarray, spacing_ft: float, start) -> np.ndarray:
    """Lane end points over ``cells`` ``(C, 2)``: ``(2 L, 2)``, flown in order.

    Lanes run along the cells' long axis, ``spacing_ft`` apart across it; each spans the
    cells within half a spacing of its centre line; they alternate direction, beginning at the
    end nearest ``start``.
    """
    centre, rot = _principal_frame(cells)
    local = (cells - centre) @ rot.T  # (along, across)
    lo, hi = local[:, 1].min(), local[:, 1].max()
    count = max(1, int(np.ceil((hi - lo) / spacing_ft)))
    offsets = lo + (np.arange(count) + 0.5) * (hi - lo) / count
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


def _uncovered(summary: FlightSummary, problem: FinalProblem, cells: np.ndarray, t0: int,
               t1: int) -> np.ndarray:
    """Which ``cells`` none of the parent's footprints over ``[t0, t1]`` reached (outer ring)."""
    e = summary.east[t0:t1 + 1].astype(np.float64)
    n = summary.north[t0:t1 + 1].astype(np.float64)
    s, c = np.sin(summary.course[t0:t1 + 1]), np.cos(summary.course[t0:t1 + 1])
    reach = np.maximum(summary.agl[t0:t1 + 1], 0.0) * problem.arrays.tan_half[2]
    out = np.ones(len(cells), dtype=bool)
    for k in range(0, len(cells), 4096):
        dx = cells[k:k + 4096, 0:1] - e
        dy = cells[k:k + 4096, 1:2] - n
        cheb = np.maximum(np.abs(dx * s + dy * c), np.abs(dx * c - dy * s))
        out[k:k + 4096] = ~(cheb <= reach).any(axis=1)
    return out


@register("RIDR")
def ridr(genome: np.ndarray, summary: FlightSummary, problem: FinalProblem,
         rng: np.random.Generator) -> np.ndarray:
    """Sweep one assigned DR the path enters with lanes (module docstring)."""
    arr = problem.arrays
    over = [int(k) for k in problem.task.dr_order if len(summary.segments_of(KIND_DR, k))
            and summary.dr_collected[k] < 0.97]
    if not over or summary.crashed:
        return unchanged(genome)
    w = (1.0 - summary.dr_collected[over].astype(np.float64)) * arr.dr_areas_ft2[over]
    k = over[int(rng.choice(len(over), p=w / w.sum()))] if w.sum() > 0 else over[0]
    seg = summary.segments_of(KIND_DR, k)
    t0, t1 = int(seg[:, 2].min()), int(seg[:, 3].max())
    if t1 - t0 < _MIN_STAY_S:
        return unchanged(genome)
    cells = problem.dr_cells[k]
    agl = max(float(np.mean(summary.agl[t0:t1 + 1])), arr.min_agl_ft)
    speed = float(np.mean(summary.airspeed[t0:t1 + 1]))
    budget = _TURN_ALLOWANCE * speed * (t1 - t0)
    inner, outer = 2 * agl * arr.tan_half[0], 2 * agl * arr.tan_half[2]
    spacing = float(np.clip(1.1 * arr.dr_areas_ft2[k] / max(budget, 1.0), inner, outer))
    if arr.dr_areas_ft2[k] / outer > budget:  # cannot cover it all: sweep what was missed
        missed = _uncovered(summary, problem, cells, max(0, t0 - 10),
                            min(len(summary) - 1, t1 + 10))
        if missed.sum() < 3:
            return unchanged(genome)
        cells = cells[missed]
    via = lanes(cells, spacing, summary.position(t0))
    start, end = summary.position(t0), summary.position(t1)
    hi = problem.layout.airspeed_fps[1]
    while len(via) > 2 and _length(start, via, end) > _TURN_ALLOWANCE * hi * (t1 - t0):
        via = via[:-2]  # the lanes must fit in the time, at the top airspeed
    det = problem.detours
    for _ in range(3):
        if len(via) < 2:
            break
        ok = det.free(start, via[:1])[0] and all(
            det.segment_free(a, b) for a, b in itertools.pairwise(via))
        if ok:
            cut = splice(genome, summary, problem, t0, via, rejoin=t1)
            if cut is not None and cut.on_time:
                return repair(cut.genome, problem.layout, summary, problem.terrain)
        via = via[:-2]  # drop the last lane and try again
    return unchanged(genome)


def _length(start, via, end) -> float:
    pts = np.vstack([start, via, end])
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())
